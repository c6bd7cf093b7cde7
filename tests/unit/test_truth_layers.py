"""The path tracer (wgpu_cars/qa/truth) shades the glTF material extensions as the raster does: a plane with a
clear coat, a sheen or a tinted specular under a directional light, its direct radiance at every pixel against the
numpy mirror of common/layers.wgsl (reference/brdf.py eval_layered, checked against the extensions in
tests/unit/test_reference_layers.py). The tracer takes Schlick's F90 as such where the raster splits the BRDF, so
this also checks that split from the other side. Transmission is the truth's fallback coverage (a note says so).
"""

from __future__ import annotations

import numpy as np
import pytest
from fixtures.rays import pixel_rays

from wgpu_cars.qa.reference import brdf as R
from wgpu_cars.qa.truth import export, resolved_settings
from wgpu_cars.qa.truth.export import ALPHA
from wgpu_cars.qa.truth.render import render
from wgpu_cars.scene import Camera, Material, Model, Scene, transform
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.lights import Light
from wgpu_cars.scene.material import Clearcoat, Sheen, SpecularColor, Transmission

BLACK = (0.0, 0.0, 0.0)
SIZE = (48, 32)
LIGHT = Light("directional", intensity=3.0, direction=(-0.3, -0.8, -0.4))
GLINT = Light("directional", intensity=3.0, direction=(0.0, -0.6, 0.8))  # its highlight at the middle of the view


def plane_scene(mat, light=LIGHT):
    sc = Scene("plane", ambient=BLACK, background=BLACK)
    sc.add("plane", Model.single("p", P.plane(), mat), transform(scale=(20.0, 1.0, 20.0)))
    sc.lights.append(light)
    sc.camera = Camera(position=(0.3, 2.0, 2.5), target=(0.0, 0.0, 0.0), fov_y=50.0, near=0.01, far=100.0)
    return sc


def expected(sc, layers: R.Layers):
    cam = sc.camera
    d = pixel_rays(cam, SIZE)
    eye = np.asarray(cam.position)
    t = -eye[1] / d[..., 1]
    p = eye + d * t[..., None]
    hit = (t > 0) & (np.abs(p[..., 0]) < 10) & (np.abs(p[..., 2]) < 10)
    n = np.broadcast_to([0.0, 1.0, 0.0], p.shape)
    m = sc.objects[0].model.materials[0]
    shape = p.shape[:2]
    b, g = R.layered_surface(n, -d, np.broadcast_to(np.asarray(m.base_color[:3]), p.shape), np.full(shape, m.roughness),
                             np.full(shape, m.metallic), m.specular, layers)
    light = sc.lights[0]
    out = R.eval_layered(b, g, np.broadcast_to(-np.asarray(light.direction) / np.linalg.norm(light.direction), p.shape))
    return np.where(hit[..., None], out * np.asarray(light.radiance), 0.0), hit


@pytest.mark.parametrize("mat, layers, light", [
    (Material(base_color=(0.5, 0.1, 0.05, 1.0), roughness=0.5, metallic=0.2, clearcoat=Clearcoat(1.0, 0.15)),
     R.Layers(clearcoat=1.0, clearcoat_roughness=0.15), LIGHT),
    (Material(base_color=(0.1, 0.3, 0.6, 1.0), roughness=0.7, sheen=Sheen((0.9, 0.6, 0.3), 0.4)),
     R.Layers(sheen_color=(0.9, 0.6, 0.3), sheen_roughness=0.4), LIGHT),
    (Material(base_color=(0.02, 0.05, 0.03, 1.0), roughness=0.4, specular_color=SpecularColor((2.0, 0.5, 0.5), 0.6)),
     R.Layers(specular_tint=(2.0, 0.5, 0.5), specular_weight=0.6), GLINT),
], ids=["clearcoat", "sheen", "specular_color"])
def test_the_truth_shades_the_layers_as_the_mirror(mat, layers, light):
    sc = plane_scene(mat, light)
    ts = export(sc, resolved_settings(sc, None), SIZE)
    assert ts.materials[0].layers is not None
    t = render(ts, spp=16, max_depth=1, use_cache=False)
    got = t.rgb("direct")
    want, hit = expected(sc, layers)
    bare, _ = expected(sc, R.Layers())
    lum = np.array([0.2126, 0.7152, 0.0722])
    lw, lg = want @ lum, got @ lum
    lit = hit & (lw > 0.05 * lw.max())
    gy, gx = np.gradient(lw)
    smooth = lit & (np.hypot(gx, gy) < 0.2 * np.maximum(lw, 1e-9))
    assert smooth.sum() > 30
    rel = np.abs(lg[smooth] - lw[smooth]) / lw[smooth]
    assert np.median(rel) < 0.01 and np.percentile(rel, 95) < 0.03, (np.median(rel), np.percentile(rel, 95))
    assert np.abs(bare[lit] - want[lit]).max() > 0.05 * want[lit].max()  # the layer shows (this test can fail)
    assert np.allclose(got[lit].mean(axis=0), want[lit].mean(axis=0), rtol=0.02)  # and per channel (the tint)


def test_a_scene_without_layers_keeps_its_truth_cache_key():
    sc = plane_scene(Material(base_color=(0.5, 0.5, 0.5, 1.0)))
    ts = export(sc, resolved_settings(sc, None), SIZE)
    assert ts.materials[0].layers is None
    key = ts.digest()
    ts.materials[0].layers = {"clearcoat": 1.0}
    assert ts.digest() != key  # a layer is part of the key; none leaves the key as it was before layers existed


def test_transmission_is_the_truths_fallback_coverage_and_says_so():
    glass = Material(base_color=(0.4, 0.4, 0.4, 1.0), transmission=Transmission(1.0))
    sc = plane_scene(glass)
    ts = export(sc, resolved_settings(sc, None), SIZE)
    md = ts.materials[0]
    assert md.alpha_mode == ALPHA["dither"] and md.opacity == pytest.approx(glass.fallback_opacity)
    assert any("transmissive" in n for n in ts.notes)


def test_a_coated_white_furnace_in_the_truth_loses_no_energy_and_gains_none():
    # white spheres under a uniform sky of radiance 1, with a coat, a sheen and their base's specular off (F0 = F90 = 0):
    # the base keeps 1 - (its layers' shares), the layers reflect at most those shares, nothing exceeds 1
    from wgpu_cars.scene.environment import Environment  # noqa: PLC0415

    env = Environment("equirect", "uniform", image=np.ones((16, 32, 3), np.float32))
    sc = Scene("furnace", environment=env)
    off = SpecularColor(factor=0.0)
    for i, mat in enumerate((Material(base_color=(1, 1, 1, 1), roughness=1.0, clearcoat=Clearcoat(1.0, 0.2), specular_color=off),
                             Material(base_color=(1, 1, 1, 1), roughness=1.0, sheen=Sheen((1.0, 1.0, 1.0), 0.5), specular_color=off))):
        sc.add(f"s{i}", Model.single("s", P.sphere(0.45), mat), transform(position=(i - 0.5, 0.0, 0.0)))
    sc.camera = Camera(position=(0.0, 0.0, 3.2), target=(0.0, 0.0, 0.0), fov_y=30.0)
    ts = export(sc, resolved_settings(sc, {"ibl.multiscatter": True}), (48, 24))
    t = render(ts, spp=32, max_depth=3, use_cache=False)
    hit = t.hit > 0.999
    lum = t.rgb("full")[hit] @ np.array([0.2126, 0.7152, 0.0722])
    assert np.all(np.isfinite(lum))
    assert 0.9 < float(np.mean(lum)) < 1.01, float(np.mean(lum))
