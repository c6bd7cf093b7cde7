"""Resolve (render scale): the 2x downsample is the [1 3 3 1]/8 filter, Catmull-Rom upsampling reproduces ramps."""

import numpy as np

from wgpu_cars.passes.post import ResolveHdrPass
from wgpu_cars.qa.testing import PassHarness


def resolve(gpu, img, out_size):
    h = PassHarness((img.shape[1], img.shape[0]), gpu=gpu)
    out = {"hdr_out": ("rgba16float", out_size)}
    return h.run(ResolveHdrPass, {"hdr": (img, "rgba16float")}, out, output="hdr", output_size=out_size)["hdr_out"]


def ramp(n):
    x = np.linspace(0.0, 1.0, n, dtype=np.float32)
    img = np.ones((n, n, 4), np.float32)
    img[..., 0] = x[None, :]
    img[..., 1] = x[:, None]
    return img


def test_catmull_rom_upsampling_reproduces_a_linear_ramp(gpu):
    n = 32
    out = resolve(gpu, ramp(n), (64, 64))
    # output pixel centre (j + 0.5) / 2 in source pixels; the ramp value there, linear between texel centres
    src_pos = (np.arange(64) + 0.5) / 2 - 0.5
    expected = np.clip(src_pos / (n - 1), 0, 1)
    inner = slice(4, 60)  # away from the clamped border
    assert np.allclose(out[inner, inner, 0], expected[None, inner], atol=2e-3)
    assert np.allclose(out[inner, inner, 1], expected[inner, None], atol=2e-3)


def test_half_downsample_is_the_1331_filter(gpu):
    rng = np.random.default_rng(0)
    img = np.ones((32, 32, 4), np.float32)
    img[..., :3] = rng.uniform(0, 1, (32, 32, 3))
    out = resolve(gpu, img, (16, 16))
    k = np.array([1, 3, 3, 1], np.float64) / 8
    w = np.outer(k, k)
    pad = np.pad(img[..., 0].astype(np.float64), 1, mode="edge")
    ref = np.array([[np.sum(pad[2 * y : 2 * y + 4, 2 * x : 2 * x + 4] * w) for x in range(16)] for y in range(16)])
    assert np.abs(out[..., 0] - ref).max() < 2e-3


def test_constant_images_stay_constant_at_any_scale(gpu):
    img = np.full((24, 36, 4), 0.375, np.float32)
    for size in ((12, 8), (72, 48), (50, 30)):
        out = resolve(gpu, img, size)
        assert np.allclose(out[..., :3], 0.375, atol=1e-3), size
