"""Regression goldens: every pass and every debug view of one small fixed scene, against tests/refs/.

These are NOT oracles: a golden only says "the image is what it was when the reference was made". The
oracles are elsewhere (numpy mirrors, analytic cases, Monte Carlo and ray-traced truths, the GLSL ES
differential; see docs/testing.md). A golden catches a change nobody meant to make, in
passes and views that have no oracle of their own (the debug views, the unwrapped cube maps, the order
of post passes).

The scene (96x64) has every feature: a directional light with 2 cascades, a point light and a spot
light, all three casting shadows; a textured, normal-mapped floor; a metal sphere, a rough box and an
emissive cube, a blended glass pane; SSAO, IBL from a small procedural sky, bloom, and a post filter. Three configurations:

* ``full``: mip bloom, the sharpen filter, FXAA and render scale 0.75 (so resolve and, for the HDR
  image, resolve_hdr run): the display image and the linear image (Reinhard-encoded to 8 bits);
* ``views``: render scale 1, no post: the display image and every debug view (``debug_view_names``);
* ``gaussian``: Gaussian bloom, Blinn-Phong, AgX, grayscale, 2x2 Poisson-free PCF and supersampling
  (render scale 1.25).

``golden_layers``: the ``views`` renderer on the scene with the glTF material extensions (a clear-coated, sheened box
with a tinted specular, the pane transmissive glass with a volume: the backdrop pass and the layer variants); the
other goldens' scene has none, so the extensions leave them byte-identical (their oracles: test_material_layers.py).

The render data (the data pass: depth, normals, instance ids, motion) of the ``views`` configuration is a golden
too, each output mapped to 8 bits by a fixed mapping (:func:`data8`); its oracles are in test_render_data.py.

Tolerance: lavapipe output differs by about 2 levels in 8 bits between CPU vendors (DESIGN.md), so a
pixel may be off by up to 3 levels; at most 0.5% of the pixels may be off by more, and the mean
difference must stay within 0.5 levels. A failure writes the image, the reference and a diff image
to tests/_failures/.

Regenerate after an intended change of the look (then look at the PNGs before committing):

    pytest tests/gpu/test_golden.py --regen-refs
"""

from __future__ import annotations

import numpy as np
import pytest

from wgpu_cars.renderer import PASSES, Renderer, debug_view_names
from wgpu_cars.scene import Camera, Light, Material, Model, Scene, TextureRef
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.environment import procedural_sky
from wgpu_cars.scene.material import Clearcoat, Sheen, SpecularColor, Transmission
from wgpu_cars.scene.scene import transform
from wgpu_cars.settings import RenderSettings

SIZE = (96, 64)
TOL = {"pixel_tol": 3, "max_pixel_fraction": 0.005, "max_mean": 0.5}

BASE = {
    "shadows.enabled": True, "shadows.filter": "pcf", "shadows.cascades": 2, "shadows.map_size": 256, "shadows.cube_size": 64,
    "shadows.spot_size": 128, "ssao.enabled": True, "ssao.samples": 16, "ssao.resolution": "full", "ssao.blur": "bilateral",
    "environment.cube_size": 32, "ibl.irradiance_size": 8, "ibl.irradiance_samples": 64, "ibl.prefilter_size": 16,
    "ibl.prefilter_samples": 64, "ibl.lut_size": 32, "ibl.lut_samples": 128, "bloom.mode": "mips", "bloom.threshold": 1.0,
    "tonemap.operator": "aces", "lighting.model": "pbr",
}
CONFIGS = {
    "full": {**BASE, "post.filter": "sharpen", "aa": "fxaa", "render_scale": 0.75},
    "views": dict(BASE),
    "gaussian": {**BASE, "bloom.mode": "gaussian", "bloom.iterations": 2, "lighting.model": "blinn_phong", "tonemap.operator": "agx",
                 "post.filter": "grayscale", "shadows.filter": "poisson", "render_scale": 1.25},
}


def golden_scene() -> Scene:
    sc = Scene(name="golden", ambient=(0.02, 0.02, 0.03))
    checker = ((np.indices((32, 32)) // 16).sum(axis=0) % 2).astype(np.uint8)
    albedo = np.stack([80 + 120 * checker, 90 + 100 * checker, 100 + 60 * checker, np.full_like(checker, 255)], -1).astype(np.uint8)
    bumps = np.zeros((32, 32, 4), np.uint8)
    y, x = np.mgrid[0:32, 0:32] / 32.0
    tn = np.stack([0.35 * np.sin(x * 12.0), 0.35 * np.cos(y * 10.0), np.ones_like(x)], -1)
    tn /= np.linalg.norm(tn, axis=-1, keepdims=True)
    bumps[..., :3] = np.clip((tn * 0.5 + 0.5) * 255 + 0.5, 0, 255).astype(np.uint8)
    bumps[..., 3] = 255
    floor = Material(base_color=(1.0, 1.0, 1.0, 1.0), roughness=0.7,
                     textures={"base_color": TextureRef("golden-checker", albedo), "normal": TextureRef("golden-bumps", bumps)})
    sc.add("floor", Model.single("floor", P.plane((8, 8), uv_repeat=(2.0, 2.0)), floor))
    sc.add("ball", Model.single("ball", P.sphere(0.6, 32, 16), Material(base_color=(0.95, 0.7, 0.3, 1.0), roughness=0.25, metallic=1.0)),
           transform((0.0, 0.6, 0.0)))
    sc.add("box", Model.single("box", P.box((0.7, 1.0, 0.7)), Material(base_color=(0.6, 0.15, 0.1, 1.0), roughness=0.6)),
           transform((1.4, 0.5, -0.6), (0, 25, 0)))
    sc.add("lamp", Model.single("lamp", P.box((0.25, 0.25, 0.25)), Material(base_color=(0.1, 0.1, 0.1, 1.0), emissive=(4.0, 2.5, 1.0))),
           transform((-1.3, 0.2, 0.8)))
    glass = Material(base_color=(0.3, 0.6, 0.9, 0.45), roughness=0.1, alpha_mode="blend")  # the transparent pass
    sc.add("pane", Model.single("pane", P.box((0.9, 0.9, 0.05)), glass), transform((0.6, 0.45, 1.1), (0, -20, 0)))
    sc.lights = [
        Light("directional", color=(1.0, 0.95, 0.85), intensity=2.5, direction=(-0.8, -0.7, -0.3), cast_shadows=True),
        Light("point", color=(0.4, 0.7, 1.0), intensity=12.0, position=(-1.4, 1.2, -1.0), range=7.0, cast_shadows=True),
        Light("spot", color=(1.0, 0.6, 0.3), intensity=30.0, position=(2.6, 2.0, 0.6), direction=(-0.5, -1.0, -0.5), range=8.0,
              inner_angle=20.0, outer_angle=35.0, cast_shadows=True),
    ]
    sc.environment = procedural_sky(64, sun_radiance=30.0)
    sc.camera = Camera(position=(3.0, 3.0, 3.6), target=(0.0, 0.2, 0.0), fov_y=50.0, near=0.1, far=40.0)
    return sc


def reinhard8(hdr: np.ndarray) -> np.ndarray:
    """Linear radiance to 8 bits for a golden: x / (1 + x), then 1/2.2 (a fixed mapping, not the tone mapper under test)."""
    c = np.clip(hdr[..., :3], 0.0, None)
    return np.clip((c / (1.0 + c)) ** (1.0 / 2.2) * 255.0 + 0.5, 0, 255).astype(np.uint8)


def layers_scene() -> Scene:
    """The golden scene with the material extensions: the box clear-coated, sheened and tinted, the pane transmissive."""
    sc = golden_scene()
    box = next(o for o in sc.objects if o.name == "box").model.materials[0]
    box.clearcoat, box.sheen, box.specular_color = Clearcoat(1.0, 0.08), Sheen((0.4, 0.6, 0.9), 0.5), SpecularColor((1.0, 0.7, 0.4))
    pane = next(o for o in sc.objects if o.name == "pane").model.materials[0]
    pane.base_color, pane.alpha_mode = (0.8, 0.9, 1.0, 1.0), "opaque"
    pane.transmission = Transmission(1.0, 1.5, 0.05, (0.5, 0.8, 0.9), 0.1)
    return sc


DATA = ("depth", "normal", "instance", "motion")


def data8(name: str, a: np.ndarray) -> np.ndarray:
    """One render-data output as an 8-bit image for a golden (a fixed mapping, not part of the code under test)."""
    a = np.asarray(a, np.float64)
    if a.ndim == 2 or a.shape[-1] == 1:
        a = np.repeat(a.reshape(a.shape[:2] + (1,)), 3, axis=-1)
    if name == "depth":  # camera z, 0 where nothing: 1 / (1 + z/4), nothing black
        v = np.where(a > 0, 1.0 / (1.0 + a / 4.0), 0.0)
    elif name == "normal":
        v = a[..., :3] * 0.5 + 0.5
    elif name == "instance":  # ids spread over the levels so that a changed id is many levels away
        v = (a * 53.0 % 256.0) / 255.0
    else:  # motion in pixels: 0.5 is still
        v = np.concatenate([np.clip(a[..., :2] / 16.0 + 0.5, 0, 1), np.zeros(a.shape[:2] + (1,))], -1)
    return np.clip(v * 255.0 + 0.5, 0, 255).astype(np.uint8)


def golden_data(r, scene) -> dict:
    moved = Camera(position=(3.2, 3.0, 3.4), target=(0.0, 0.2, 0.0), fov_y=50.0, near=0.1, far=40.0)
    return r.render_data(scene, outputs=DATA, previous=moved)


@pytest.fixture(scope="module")
def scene():
    return golden_scene()


@pytest.fixture(scope="module")
def renderers(gpu):
    return {name: Renderer(size=SIZE, settings=s, gpu=gpu, cache_dir=False) for name, s in CONFIGS.items()}


def _ran(r) -> set:
    return {n for n, p in r.last_stats["passes"].items() if p["ran"]}


@pytest.mark.parametrize("config", list(CONFIGS))
def test_golden_image(renderers, scene, reference_image, config):
    r = renderers[config]
    img = r.render(scene)
    reference_image(f"golden_{config}", img, **TOL)


def test_golden_hdr_after_resolve(renderers, scene, reference_image):
    r = renderers["full"]
    hdr = r.render_hdr(scene)
    assert "resolve_hdr" in _ran(r) and hdr.shape[:2] == (SIZE[1], SIZE[0])
    reference_image("golden_full_hdr", reinhard8(hdr), **TOL)


VIEWS = debug_view_names(RenderSettings().with_overrides(CONFIGS["views"]))


@pytest.mark.parametrize("view", VIEWS)
def test_golden_debug_view(renderers, scene, reference_image, view):
    r = renderers["views"]
    img = r.render(scene, debug_view=view)
    assert r.last_stats["passes"]["debug_view"]["ran"]
    reference_image(f"view_{view}", img, **TOL)


def test_golden_layers(renderers, reference_image):
    r = renderers["views"]
    img = r.render(layers_scene())
    assert {"backdrop", "transparent"} <= _ran(r) and "gb_clearcoat" in r.last_graph.describe()["resources"]
    reference_image("golden_layers", img, **TOL)


@pytest.mark.parametrize("output", DATA)
def test_golden_render_data(renderers, scene, reference_image, output):
    r = renderers["views"]
    out = golden_data(r, scene)
    assert r.last_stats["passes"]["data"]["ran"]
    reference_image(f"data_{output}", data8(output, out[output]), **TOL)


def test_the_goldens_cover_every_pass(gpu, scene):
    # the frames the goldens above render, on fresh renderers (shadow maps are made in a renderer's first frame)
    ran = set()
    for name, settings in CONFIGS.items():
        r = Renderer(size=SIZE, settings=settings, gpu=gpu, cache_dir=False)
        r.render(scene)
        ran |= _ran(r)
        if name == "full":
            r.render_hdr(scene)
            ran |= _ran(r)
        if name == "views":
            r.render(scene, debug_view="normal")
            ran |= _ran(r)
            golden_data(r, scene)
            ran |= _ran(r)
            r.render(layers_scene())
            ran |= _ran(r)
    missing = {cls.name for cls in PASSES} - ran
    assert not missing, f"passes no golden frame runs: {sorted(missing)}"
