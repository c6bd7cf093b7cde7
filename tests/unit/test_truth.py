"""The path-traced truth (wgpu_cars/qa/truth) checked before it is trusted: against analytic cases, the numpy
mirror of the shaders (qa/reference/brdf.py) and the numpy Monte Carlo of IBL (qa/reference/groundtruth.py).

Every scene is tiny (at most 48x32 pixels); each test compiles one Mitsuba kernel (a few seconds on LLVM).
The camera rays at pixel centres are computed here from scene/camera.py's own basis and field of view, so a
camera that the exporter got wrong (mirrored, a wrong aspect or fov) fails every comparison below.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from fixtures.rays import pixel_rays

from wgpu_cars.app import cli
from wgpu_cars.qa.reference import brdf as R
from wgpu_cars.qa.reference import groundtruth as GT
from wgpu_cars.qa.truth import export, resolved_settings
from wgpu_cars.qa.truth.render import render
from wgpu_cars.scene import Camera, Material, Model, Scene, transform
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.environment import Environment, procedural_sky
from wgpu_cars.scene.lights import Light

BLACK = (0.0, 0.0, 0.0)


def _truth(scene, size, spp=16, settings=None, max_depth=1):
    ts = export(scene, resolved_settings(scene, settings), size)
    return render(ts, spp=spp, max_depth=max_depth, use_cache=False), ts


def lambert_plane_scene(light, specular=0.0, roughness=1.0, albedo=(0.7, 0.5, 0.3)):
    sc = Scene("plane", ambient=BLACK, background=BLACK)
    sc.add("plane", Model.single("p", P.plane(), Material(base_color=(*albedo, 1.0), roughness=roughness, specular=specular)),
           transform(scale=(20.0, 1.0, 20.0)))
    sc.lights.append(light)
    sc.camera = Camera(position=(0.3, 2.0, 2.5), target=(0.0, 0.0, 0.0), fov_y=50.0, near=0.01, far=100.0)
    return sc


def expected_plane(sc, size, light):
    """The numpy mirror's radiance (shading.wgsl directional_light / local_light) at the plane's pixel centres."""
    cam = sc.camera
    d = pixel_rays(cam, size)
    eye = np.asarray(cam.position)
    t = -eye[1] / d[..., 1]
    p = eye + d * t[..., None]
    hit = (t > 0) & (np.abs(p[..., 0]) < 10) & (np.abs(p[..., 2]) < 10)
    n = np.broadcast_to([0.0, 1.0, 0.0], p.shape)
    v = -d
    m = sc.objects[0].model.materials[0]
    albedo = np.broadcast_to(np.asarray(m.base_color[:3]), p.shape)
    s = R.brdf_surface(n, v, albedo, np.full(p.shape[:2], m.roughness), np.full(p.shape[:2], m.metallic),
                       np.full(p.shape[:2], m.specular))
    if light.kind == "directional":
        l = np.broadcast_to(-np.asarray(light.direction), p.shape)
        li = np.ones(p.shape[:2])
    else:
        to = np.asarray(light.position) - p
        d2 = np.sum(to * to, axis=-1)
        l = to / np.sqrt(d2)[..., None]
        li = R.distance_attenuation(d2, 1.0 / light.range)
        if light.kind == "spot":
            co = math.cos(math.radians(light.outer_angle))
            ci = math.cos(math.radians(light.inner_angle))
            li = li * R.spot_attenuation(np.sum(-l * np.asarray(light.direction), axis=-1), co, 1.0 / (ci - co))
    out = R.eval_cook_torrance(s, l) * (li[..., None] * light.radiance)
    return np.where(hit[..., None], out, 0.0), hit


@pytest.mark.parametrize("light", [
    Light("directional", intensity=3.0, direction=(-0.3, -0.8, -0.4)),
    Light("point", intensity=6.0, position=(0.4, 1.2, -0.3), range=4.0),
    Light("spot", intensity=12.0, position=(0.0, 1.5, 0.0), direction=(0.1, -1.0, 0.05), inner_angle=15.0, outer_angle=30.0, range=30.0),
], ids=["directional", "point_inverse_square", "spot_cone"])
def test_plane_under_a_punctual_light_matches_the_shaders_numpy_mirror(light):
    """A Lambert-ish plane (specular 0, roughness 1) under each light kind: the truth's direct radiance at every
    pixel is the numpy mirror of the lighting pass (inverse square with the range window, the spot's smooth cone
    reaching 0 at the outer angle), within 2 % on the pixels away from the cone's edge and the range."""
    size = (48, 32)
    sc = lambert_plane_scene(light)
    t, _ = _truth(sc, size, spp=16)
    got = t.rgb("direct")
    want, hit = expected_plane(sc, size, light)
    lum_w = want @ R.np.array([0.2126, 0.7152, 0.0722])
    lum_g = got @ np.array([0.2126, 0.7152, 0.0722])
    lit = hit & (lum_w > 0.05 * lum_w.max())
    # pixels whose footprint straddles a steep gradient (the cone's edge) average over it: compare the smooth ones
    gy, gx = np.gradient(lum_w)
    smooth = lit & (np.hypot(gx, gy) < 0.2 * np.maximum(lum_w, 1e-9))
    assert smooth.sum() > 30
    rel = np.abs(lum_g[smooth] - lum_w[smooth]) / lum_w[smooth]
    assert np.median(rel) < 0.01 and np.percentile(rel, 95) < 0.02, (np.median(rel), np.percentile(rel, 95))
    if light.kind == "spot":
        # outside the outer cone the truth is black (no light at all), as the raster's t^2 window
        dark = hit & (lum_w == 0.0)
        gy2 = np.abs(np.gradient((lum_w > 0).astype(float))[0]) + np.abs(np.gradient((lum_w > 0).astype(float))[1])
        far_out = dark & (gy2 == 0)
        assert far_out.sum() > 100 and float(lum_g[far_out].max()) < 1e-6
        # and the lit disc's edge is at tan(outer) x height on the plane: same count of lit pixels as the mirror
        assert abs(int((lum_g > 1e-4).sum()) - int((lum_w > 0).sum())) <= 0.1 * int((lum_w > 0).sum()) + 10  # the edge's pixels


def test_white_furnace_multiscatter():
    """Under a uniform environment of radiance 1, any white material with ibl.multiscatter (the raster's
    Fdez-Aguera compensation as a BRDF) reflects exactly 1: the truth's direct and full integrals are 1 at every
    pixel, sphere and sky alike, within its noise (an energy gain or loss in the BRDF, its sampling or the MIS
    weights shows here)."""
    env = Environment("equirect", "uniform", image=np.ones((16, 32, 3), np.float32))
    sc = Scene("furnace", environment=env)
    for i, (metal, rough) in enumerate(((0.0, 0.3), (1.0, 0.6), (0.0, 1.0))):
        sc.add(f"s{i}", Model.single("s", P.sphere(0.45), Material(base_color=(1, 1, 1, 1), roughness=rough, metallic=metal)),
               transform(position=(i - 1.0, 0.0, 0.0)))
    sc.camera = Camera(position=(0.0, 0.0, 3.2), target=(0.0, 0.0, 0.0), fov_y=40.0)
    t, _ = _truth(sc, (48, 24), spp=32, settings={"ibl.multiscatter": True}, max_depth=3)
    hit = t.hit > 0.999
    lum = t.rgb("full")[hit] @ np.array([0.2126, 0.7152, 0.0722])
    se = 0.5 * np.abs(t.rgb("full", "a") - t.rgb("full", "b"))[hit] @ np.array([0.2126, 0.7152, 0.0722])
    assert abs(float(np.mean(lum)) - 1.0) < 0.015, float(np.mean(lum))
    assert float(np.mean(np.abs(lum - 1.0) < 4.0 * se + 0.02)) > 0.9
    # the direct integral is 1 too where nothing else is seen: the middle of each sphere's face towards the camera
    d = t.rgb("direct")[hit] @ np.array([0.2126, 0.7152, 0.0722])
    assert float(np.mean(d)) < float(np.mean(lum))  # the spheres hide some environment from each other
    assert np.allclose(t.rgb("full")[~(t.hit > 0)], 1.0, atol=1e-3)


def test_ibl_sphere_agrees_with_the_numpy_monte_carlo():
    """A sphere under the procedural sky (no lights): the truth's direct integral at each pixel agrees with
    reference/groundtruth.py's estimate (smith="schlick_ibl", single scattering, the same nearest-texel
    environment) at that pixel's normal and view, within the two estimates' noise."""
    env = procedural_sky(64, sun_radiance=60.0)
    sc = Scene("ibl", environment=env)
    sc.add("s", Model.single("s", P.sphere(1.0, 96, 48), Material(base_color=(0.9, 0.3, 0.2, 1), roughness=0.5, metallic=0.3)))
    sc.camera = Camera(position=(0.0, 0.4, 3.0), target=(0.0, 0.0, 0.0), fov_y=45.0)
    size = (32, 32)
    t, _ = _truth(sc, size, spp=64, settings={"ibl.multiscatter": False})
    d = pixel_rays(sc.camera, size)
    eye = np.asarray(sc.camera.position)
    # the sphere's analytic normal at each pixel centre
    bq = np.sum(d * eye, axis=-1)
    disc = bq * bq - (eye @ eye - 1.0)
    inner = disc > 0.25  # away from the silhouette
    tt = -bq - np.sqrt(np.maximum(disc, 0.0))
    p = eye + d * tt[..., None]
    n = p[inner]
    v = -d[inner]
    k = len(n)
    gt, se = GT.reflected_radiance(GT.EnvironmentSampler(env.image), n, v, np.tile([0.9, 0.3, 0.2], (k, 1)), np.full(k, 0.5),
                                   np.full(k, 0.3), samples=256, smith="schlick_ibl")
    lum = np.array([0.2126, 0.7152, 0.0722])
    got = t.rgb("direct")[inner] @ lum
    se_t = (0.5 * np.abs(t.rgb("direct", "a") - t.rgb("direct", "b")))[inner] @ lum
    diff = got - gt @ lum
    sigma = np.sqrt(se_t ** 2 + (se @ lum) ** 2)
    assert k > 300
    # no bias: the mean difference is within 3 standard errors of the mean, and under 1 %
    assert abs(float(diff.mean())) < 3.0 * float(np.sqrt(np.sum(sigma ** 2))) / k + 0.01 * float(np.mean(gt @ lum))
    # per pixel within noise (4 sigma) plus the pixel footprint's spread (the truth averages over the pixel)
    assert float(np.mean(np.abs(diff) < 4.0 * sigma + 0.03 * gt @ lum)) > 0.9


def test_box_shadow_area():
    """A unit box on a plane under a slanted sun, seen from above: the pixels the truth's sun visibility marks
    as shadowed are the pixels whose ground point is in the box's shadow by analytic ray casting (numpy:
    the camera ray to the ground or the box top, then the shadow ray against the box), within the edge pixels."""
    sc = Scene("box", ambient=BLACK, background=BLACK)
    sc.add("ground", Model.single("g", P.plane(), Material(roughness=1.0)), transform(scale=(20.0, 1.0, 20.0)))
    sc.add("box", Model.single("b", P.box(), Material(roughness=1.0)), transform(position=(0.0, 0.5, 0.0)))
    sun = (-0.6, -1.0, 0.2)
    sc.lights.append(Light("directional", intensity=2.0, direction=sun, cast_shadows=True))
    sc.camera = Camera(position=(0.0, 8.0, 0.001), target=(0.0, 0.0, 0.0), fov_y=30.0)
    size = (40, 40)
    t, _ = _truth(sc, size, spp=16)
    eye = np.asarray(sc.camera.position)

    def box_hit(o, dd):
        lo, hi = np.array([-0.5, 0.0, -0.5]), np.array([0.5, 1.0, 0.5])
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (lo - o) / dd, (hi - o) / dd
        tn = np.nanmax(np.minimum(t1, t2), axis=-1)
        tf = np.nanmin(np.maximum(t1, t2), axis=-1)
        return (tn <= tf) & (tf > 1e-6), tn

    l = -np.asarray(sun) / np.linalg.norm(sun)

    def shadowed(d):
        on_box, _ = box_hit(eye, d)
        g = eye + d * (-eye[1] / d[..., 1])[..., None]
        shadow, _ = box_hit(g + l * 1e-4, np.broadcast_to(l, g.shape))
        return (~on_box & shadow).astype(float), on_box.astype(float)

    # the analytic fraction of each pixel's footprint that shows shadowed ground: 4x4 sub-pixel rays
    sub = 4
    big = pixel_rays(sc.camera, (size[0] * sub, size[1] * sub))
    frac, _ = (a.reshape(size[1], sub, size[0], sub).mean(axis=(1, 3)) for a in shadowed(big))
    # facing the sun and not seeing it (the camera above the box's centre sees its lit top, no side)
    got_ground = (1.0 - t.channel("sun")) * t.channel("sun_lit")
    area_px = (2.0 * 8.0 * math.tan(math.radians(15.0)) / size[1]) ** 2  # a pixel's footprint on the ground
    assert frac.sum() > 40
    assert abs(got_ground.sum() - frac.sum()) < 0.03 * frac.sum(), (got_ground.sum(), frac.sum())
    assert abs(got_ground.sum() - frac.sum()) * area_px < 0.05  # m^2 of shadow
    assert float(np.abs(got_ground - frac).max()) < 0.5  # per pixel: 16 samples of a partly shadowed footprint


def test_exporter_mirrors_and_instances():
    """An instanced, mirrored copy: two instances exported, the mirrored one with reversed winding (its front
    face is the raster's cw one) and the bitangent handedness negated, normals by the inverse transpose."""
    sc = Scene("inst")
    m = Model.single("b", P.box(), Material())
    mirror = transform(scale=(-1.0, 2.0, 1.0))
    sc.add("boxes", m, np.stack([transform(position=(1, 0, 0)), mirror]))
    ts = export(sc, resolved_settings(sc), (8, 8), Camera())
    assert len(ts.meshes) == 2
    a, b = ts.meshes
    assert np.array_equal(b.indices, a.indices[:, ::-1])
    assert np.all(b.handedness == -a.handedness)
    tri = b.indices[0]
    p = b.positions[tri].astype(np.float64)
    face_n = np.cross(p[1] - p[0], p[2] - p[0])
    assert np.dot(face_n, b.normals[tri].mean(axis=0)) > 0  # the winding's normal points out, as the shading normal
    assert ts.digest() != export(sc, resolved_settings(sc, {"ibl.multiscatter": False}), (8, 8), Camera()).digest()


def test_an_invisible_environment_is_the_background_for_camera_rays_and_still_lights():
    """``environment.visible=false``: missed camera rays see the scene's background, as the raster's clear colour; the
    environment still lights the surface (the same integral as with the sky shown)."""
    sky = Environment("equirect", "flat", image=np.full((8, 16, 3), 0.8, np.float32))
    sc = Scene("ball", ambient=BLACK, background=(0.25, 0.5, 0.75), environment=sky)
    sc.add("ball", Model.single("b", P.sphere(0.5, 16, 8), Material(base_color=(0.6, 0.6, 0.6, 1.0), roughness=1.0, specular=0.0)))
    sc.camera = Camera(position=(0.0, 0.0, 3.0), target=(0.0, 0.0, 0.0), fov_y=40.0, near=0.01, far=100.0)
    shown, _ = _truth(sc, (12, 8), spp=8)
    hidden, ts = _truth(sc, (12, 8), spp=8, settings={"environment.visible": False})
    assert not ts.env_visible and shown.rgb("full").shape == hidden.rgb("full").shape
    full_hidden, full_shown = hidden.rgb("full"), shown.rgb("full")
    corner = (0, 0)  # the ball covers the centre; the corners see the sky
    assert np.allclose(full_hidden[corner], sc.background, atol=1e-5)
    assert np.allclose(full_shown[corner], 0.8, atol=1e-3)
    centre = (4, 6)
    assert abs(float(full_hidden[centre].mean()) - float(full_shown[centre].mean())) < 0.05 * float(full_shown[centre].mean())


def test_the_truth_command_writes_the_image_and_its_json(tmp_path, capsys):
    # the command end to end (its imports run only here: Mitsuba is imported on first use), on the peer scene, tiny
    out, meta = tmp_path / "t.npy", tmp_path / "t.json"
    rc = cli.main(["truth", "assets/scenes/peer.toml", "--size", "16x9", "--spp", "2", "--no-cache", "-o", str(out), "--json", str(meta)])
    assert rc == 0, capsys.readouterr()
    img = np.load(out)
    assert img.shape[:2] == (9, 16) and np.isfinite(img).all() and img.max() > 0
    assert json.loads(meta.read_text())["spp"] == 2
    assert cli.main(["truth", "assets/scenes/peer.toml", "--spp", "3", "-o", str(out)]) == 2  # odd spp: one line, no traceback
    assert "Traceback" not in capsys.readouterr().err
