"""Bloom: an isolated bright pixel gives a symmetric, energy-bounded halo; NaN/Inf do not spread."""

import numpy as np
import pytest

from wgpu_cars.passes import bloom as B
from wgpu_cars.qa.testing import PassHarness
from wgpu_cars.scene import Camera, Light, Material, Model, Scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.settings import SettingsError

N = 64


def run_gaussian(gpu, bright, iterations=10):
    h = PassHarness((N, N), gpu=gpu)
    out = h.run(B.BloomPass, {"bright": (bright, "rgba16float")}, {"bloom_ping": "rgba16float", "bloom": "rgba16float"},
                settings={"bloom.mode": "gaussian", "bloom.iterations": iterations, "bloom.resolution": "full"})
    return out["bloom"][..., :3]


def run_mips(gpu, hdr, levels=4, threshold=0.0):
    h = PassHarness((N, N), gpu=gpu)
    outs = {name: ("rgba16float", desc.extent((N, N))) for name, desc in B.mip_targets(levels).items()}
    out = h.run(B.BloomPass, {"hdr": (hdr, "rgba16float")}, outs, settings={
        "bloom.mode": "mips", "bloom.levels": levels, "bloom.threshold": threshold, "bloom.knee": 0.5, "bloom.radius": 1.0})
    return out


def spot(value=100.0, at=(N // 2, N // 2)):
    img = np.zeros((N, N, 4), np.float32)
    img[..., 3] = 1.0
    img[at[0], at[1], :3] = value
    return img


def test_gaussian_halo_is_symmetric_and_conserves_energy(gpu):
    # the pixel sits between texel centres of nothing: the 9-tap kernel is symmetric about it
    out = run_gaussian(gpu, spot(100.0, (31, 31)))[..., 0]
    assert out[31, 31] == out.max() and out[31, 31] < 100.0
    sub = out[:63, :63]  # centred on (31, 31)
    assert np.allclose(sub, sub[::-1, :], rtol=2e-3, atol=1e-4)
    assert np.allclose(sub, sub[:, ::-1], rtol=2e-3, atol=1e-4)
    assert np.allclose(sub, sub.T, rtol=2e-3, atol=1e-4)
    # the kernel's weights sum to 1: the halo carries the pixel's energy, no more
    assert out.sum() == pytest.approx(100.0, rel=0.01)
    assert (out > 1e-3).sum() > 80  # it did spread


def test_mip_halo_is_symmetric_and_bounded(gpu):
    # the chain halves the grid at every level, so a lone pixel cannot sit on a centre of
    # symmetry of all levels; instead: mirroring the input mirrors the output (exactly, for
    # symmetric filters on even sizes), for both axes and the diagonal
    p = (37, 21)
    out = run_mips(gpu, spot(100.0, p), levels=4)
    b = out["bloom"][..., 0]
    assert b.shape == (32, 32)
    flipped = run_mips(gpu, spot(100.0, (N - 1 - p[0], N - 1 - p[1])), levels=4)["bloom"][..., 0]
    assert np.allclose(flipped, b[::-1, ::-1], rtol=2e-3, atol=1e-5)
    transposed = run_mips(gpu, spot(100.0, (p[1], p[0])), levels=4)["bloom"][..., 0]
    assert np.allclose(transposed, b.T, rtol=2e-3, atol=1e-5)
    # energy: every filter is normalised, so level i (4^i times fewer pixels) holds the input
    # energy once per level accumulated into it; the output never exceeds levels x input
    energy_in = 100.0
    total = b.sum() * 4  # half resolution: each texel stands for 4 input pixels
    assert 0.5 * energy_in < total <= 4 * energy_in * 1.01
    for i in range(1, 5):
        level = out["bloom" if i == 1 else f"bloom_mip_{i}"]
        assert level[..., 0].sum() * 4 ** i <= 4 * energy_in * 1.01
    assert b.max() < 100.0 and (b > 1e-3).sum() > 20  # spread, not copied


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_nan_or_inf_pixel_does_not_spread(gpu, bad):
    img = spot(5.0)
    img[10, 10, :3] = bad
    out = run_mips(gpu, img, levels=5, threshold=1.0)
    for name, a in out.items():
        assert np.all(np.isfinite(a)), name
    g = run_gaussian(gpu, img)
    assert np.all(np.isfinite(g))
    # the blurred frame around the bad pixel is not swamped: it stays near the finite neighbourhood's level
    assert out["bloom"][..., :3].max() < 70000


def test_bloom_off_runs_nothing_and_allocates_nothing(renderer_factory):
    sc = Scene()
    sc.add("hot", Model.single("hot", P.sphere(0.5, 16, 8), Material(emissive=(10, 10, 10))))
    sc.camera = Camera(position=(0, 0, 3), target=(0, 0, 0))
    r = renderer_factory((32, 32), {"bloom.mode": "off"})
    r.render(sc)
    assert r.last_stats["passes"]["bloom"] == {"ran": False, "reason": "bloom.mode=off"}
    assert not any(n.startswith("bloom") for n in r.last_graph.slots)
    for mode in ("gaussian", "mips"):
        r = renderer_factory((32, 32), {"bloom.mode": mode})
        r.render(sc)
        assert r.last_stats["passes"]["bloom"]["ran"]


def test_bloom_level_debug_view_without_the_mip_chain_is_a_clear_error(renderer_factory):
    sc = Scene()
    sc.add("ball", Model.single("ball", P.sphere(0.5, 16, 8), Material()))
    sc.camera = Camera(position=(0, 0, 3), target=(0, 0, 0))
    r = renderer_factory((16, 16), {"bloom.mode": "off"})
    with pytest.raises(SettingsError, match="bloom_mip_1.*bloom.mode is not mips"):
        r.render(sc, debug_view="bloom_mip_1")


@pytest.mark.parametrize("view", ["lighting_direct", "light_count"])
def test_lighting_debug_views_render_with_gaussian_bloom(renderer_factory, view):
    # found by the stress run's direct-light check: with bloom.mode=gaussian the (culled) bloom pass read `bright`,
    # which no pass declares in a lighting debug view, and the graph refused the frame
    sc = Scene()
    sc.add("ball", Model.single("ball", P.sphere(0.5, 16, 8), Material()))
    sc.lights = [Light("directional", intensity=2.0, direction=(0.0, -1.0, -1.0))]
    sc.camera = Camera(position=(0, 0, 3), target=(0, 0, 0))
    r = renderer_factory((16, 16), {"bloom.mode": "gaussian"})
    img = r.render(sc, debug_view=view)
    assert r.last_stats["passes"]["bloom"]["ran"] is False and img[8, 8, :3].max() > 0
