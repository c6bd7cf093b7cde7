"""Tone mapping, display encoding and the post filters against the numpy mirrors.

The passes run on exact inputs uploaded through wgpu_cars.qa.testing.PassHarness
(an rgba16float HDR ramp, an rgba8 LDR image). Outputs are rgba8unorm, so the
comparison is in 8-bit steps: the GPU value must lie within 1 LSB of the
mirror's exact (float64, unrounded) value times 255. Measured on lavapipe:
at most 0.5 LSB for every operator (AgX's log2/pow included), i.e. the GPU
rounds the true value correctly.
"""

from __future__ import annotations

import numpy as np
import pytest

from wgpu_cars.passes.post import PostFilterPass
from wgpu_cars.passes.tonemap import TonemapPass
from wgpu_cars.qa.reference import filters as RF
from wgpu_cars.qa.reference import tonemap as RT
from wgpu_cars.qa.testing import PassHarness
from wgpu_cars.scene import Camera, Material, Model, Scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.lights import Light

N = 16
SPECIAL = [0.0, 1e-6, 1.0, 1e4, 65504.0]


@pytest.fixture(scope="module")
def harness(gpu):
    return PassHarness((N, N), gpu=gpu)


def tm(operator: str, encoding: str = "srgb", exposure: float = 1.0) -> dict:
    return {"tonemap.operator": operator, "output.encoding": encoding, "tonemap.exposure": exposure}


def hdr_ramp() -> np.ndarray:
    """(N, N, 4): the special values, a grey ramp over the whole half-float range, then coloured pixels."""
    rng = np.random.default_rng(0)
    grey = np.concatenate([SPECIAL, np.geomspace(1e-6, 65504.0, 150), np.linspace(0.0, 2.0, 45)])
    rgb = np.repeat(grey[:, None], 3, axis=1)
    colour = rng.uniform(0.0, 1.0, (N * N - len(grey), 3)) * np.geomspace(1e-3, 3e4, N * N - len(grey))[:, None]
    img = np.concatenate([rgb, colour]).reshape(N, N, 3)
    # what the rgba16float texture holds, so the mirror sees the same input
    return np.concatenate([img, np.ones((N, N, 1))], axis=-1).astype(np.float16).astype(np.float64)


def lsb_error(got_u8: np.ndarray, ref01: np.ndarray) -> float:
    return float(np.abs(got_u8[..., :3].astype(np.float64) - np.clip(ref01, 0.0, 1.0) * 255.0).max())


@pytest.mark.parametrize("encoding", RT.ENCODINGS)
@pytest.mark.parametrize("operator", RT.OPERATORS)
def test_tonemap_operator_matches_the_mirror(harness, operator, encoding):
    hdr = hdr_ramp()
    out = harness.run(TonemapPass, {"hdr": hdr}, settings=tm(operator, encoding))["ldr"]
    ref = RT.tonemap_pass(hdr, operator, encoding, 1.0)
    err = lsb_error(out, ref)
    print(f"tonemap {operator}/{encoding}: max error {err:.3f} LSB")  # shown with -s
    assert err <= 1.0
    assert np.all(out[..., 3] == 255)
    # the special values: 0 maps to 0, and the largest half float stays finite and in range
    assert np.all(out[0, 0, :3] == 0)
    assert np.all(out[0, 4, :3] == RT.to_unorm8(ref[0, 4]))


def test_tonemap_sanitises_non_finite_hdr(harness):
    # NaN -> 0, +Inf -> half max, negative -> 0, before the operator (passes/tonemap.wgsl)
    hdr = np.zeros((N, N, 4))
    hdr[..., 3] = 1.0
    hdr[0, :4, :3] = [[np.nan, np.inf, -np.inf], [-1.0, 1e5, 0.5], [np.inf] * 3, [np.nan] * 3]
    out = harness.run(TonemapPass, {"hdr": hdr}, settings=tm("aces"))["ldr"]
    with np.errstate(over="ignore"):  # 1e5 is +Inf as a half float, as the texture stores it
        ref = RT.tonemap_pass(hdr.astype(np.float16).astype(np.float64), "aces", "srgb", 1.0)
    assert lsb_error(out, ref) <= 1.0
    assert np.all(out[0, 2, :3] == 255) and np.all(out[0, 3, :3] == 0)


@pytest.mark.parametrize("operator", RT.OPERATORS)
def test_exposure_scales_the_input(harness, operator):
    hdr = hdr_ramp()
    hdr[..., :3] = np.minimum(hdr[..., :3], 30000.0)  # 2x stays a finite half float
    doubled = hdr.copy()
    doubled[..., :3] *= 2.0  # exact in half floats
    a = harness.run(TonemapPass, {"hdr": hdr}, settings=tm(operator, exposure=2.0))["ldr"]
    b = harness.run(TonemapPass, {"hdr": doubled}, settings=tm(operator))["ldr"]
    assert np.array_equal(a, b)  # x * 2 in the shader is exactly the doubled texel
    e = 0.37
    c = harness.run(TonemapPass, {"hdr": hdr}, settings=tm(operator, exposure=e))["ldr"]
    assert lsb_error(c, RT.tonemap_pass(hdr, operator, "srgb", e)) <= 1.0
    assert lsb_error(c, RT.tonemap_pass(hdr * np.array([e, e, e, 1.0]), operator, "srgb", 1.0)) <= 1.0


@pytest.mark.parametrize("name", RF.FILTERS)
def test_post_filter_matches_the_mirror(harness, name):
    rng = np.random.default_rng(1)
    ldr = rng.integers(0, 256, (N, N, 4), dtype=np.uint8)
    ldr[0, :4, :3] = [[0, 0, 0], [255, 255, 255], [255, 0, 0], [0, 0, 255]]  # saturating corners for sharpen
    out = harness.run(PostFilterPass, {"ldr": ldr}, settings={"post.filter": name})["ldr_post"]
    ref = RF.post_filter(name, ldr / 255.0)
    err = lsb_error(out, ref)
    print(f"post {name}: max error {err:.3f} LSB")  # shown with -s
    assert err <= 1.0
    assert np.all(out[..., 3] == 255)
    if name == "sharpen":
        assert (out[..., :3] == 0).any() and (out[..., :3] == 255).any()  # the clamp to [0, 1] was exercised


def sphere_scene():
    sc = Scene(ambient=(0.05, 0.05, 0.05))
    sc.add("sphere", Model.single("sphere", P.sphere(1.0, 32, 16), Material(base_color=(0.8, 0.3, 0.2, 1.0), roughness=0.3)))
    sc.lights = [Light("directional", intensity=40.0, direction=(-0.3, -0.5, -0.8))]
    sc.camera = Camera(position=(0.0, 0.0, 3.0), target=(0.0, 0.0, 0.0), fov_y=45.0, near=0.5, far=10.0)
    return sc


@pytest.mark.parametrize("settings", [
    {"tonemap.operator": "agx", "output.encoding": "gamma22", "tonemap.exposure": 0.5},
    {"tonemap.operator": "neutral", "post.filter": "sharpen"},
    {"tonemap.operator": "reinhard", "post.filter": "grayscale", "tonemap.exposure": 3.0},
])
def test_renderer_settings_reach_tonemap_and_post(renderer_factory, settings):
    # end to end through the frame graph: the LDR frame is the mirror applied to the HDR frame
    sc = sphere_scene()
    r = renderer_factory((32, 32), dict(settings, **{"bloom.mode": "off"}))  # bloom is added before tone mapping: not in render_hdr
    hdr = r.render_hdr(sc).astype(np.float64)
    ldr = r.render(sc)
    ref = RT.tonemap_pass(hdr, settings["tonemap.operator"], settings.get("output.encoding", "srgb"), settings.get("tonemap.exposure", 1.0))
    if "post.filter" in settings:
        # the filter reads the 8-bit tone-mapped image: quantise first, as the GPU's target does
        ref = RF.post_filter(settings["post.filter"], RT.to_unorm8(ref) / 255.0)
    assert lsb_error(ldr, ref) <= 1.0
    assert hdr[..., :3].max() > 1.0  # the light is bright enough for the operator to matter
