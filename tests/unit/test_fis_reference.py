"""The numpy mirror of ``ibl.mode = fis`` (wgpu_cars/qa/reference/fis.py) against independent integrals.

* Under a uniform environment its two halves are the directional albedo of the specular lobe, which
  ``reference/ibl.split_sum_ab`` integrates another way (plain GGX half-vector sampling, 16k samples): the
  visible-normal sampling, its density and the weights F G / G1 are then right, at every view and roughness;
  the self-normalised result is then the LUT's F0 A + B exactly.
* Under an environment with a small bright window near the horizon, with the lookup turned into a plain read
  of the environment, it converges on the Monte Carlo truth (``reference/groundtruth.py``: MIS of three other
  strategies), at grazing views where the split sum misses.
* The level a sample reads follows the prefiltered cube's layout: a sample whose spread solid angle equals
  level m's lobe reads lod m.
"""

import math

import numpy as np
import pytest

from wgpu_cars.passes.shading import FIS_SPREAD, LEVEL_EXPONENT
from wgpu_cars.qa.reference import fis as F
from wgpu_cars.qa.reference import groundtruth as GT
from wgpu_cars.qa.reference import ibl as RI


def views(n_dot_v):
    nv = np.asarray(n_dot_v, np.float64)
    n = np.tile([0.0, 0.0, 1.0], (len(nv), 1))
    v = np.stack([np.sqrt(1 - nv * nv), np.zeros_like(nv), nv], 1)
    return n, v


def uniform(dirs, lod):
    return np.ones((len(dirs), 3))


@pytest.mark.parametrize("roughness", [0.1, 0.3, 0.5, 1.0])
def test_uniform_environment_gives_the_directional_albedo(roughness):
    nv = np.array([0.05, 0.2, 0.5, 0.9])
    n, v = views(nv)
    # 16 samples a pixel, over 256 pixels: the per-pixel rotation makes the mean converge
    px = np.stack(np.meshgrid(np.arange(16) + 0.5, np.arange(16) + 0.5), -1).reshape(-1, 2)
    rep = len(px)
    sums = F.fis_sums(np.repeat(n, rep, 0), np.repeat(v, rep, 0), np.full(len(nv) * rep, roughness), uniform, 16, 5.0,
                      np.tile(px, (len(nv), 1)))
    a = sums.a[:, 0].reshape(len(nv), rep).mean(1)
    b = sums.b[:, 0].reshape(len(nv), rep).mean(1)
    ab = RI.split_sum_ab(nv, roughness, 16384)
    # the weights alone estimate the same integrals (the self-normalisation's denominators)
    assert np.allclose(sums.w_a, sums.a[:, 0]) and np.allclose(sums.w_b, sums.b[:, 0])
    # and the self-normalised result is the LUT's F0 A + B exactly, in every pixel, at 16 samples
    lut = np.repeat(ab, rep, 0)
    f0 = np.array([1.0, 0.78, 0.34])
    assert np.allclose(F.fis_specular(sums, f0, lut), f0 * lut[:, :1] + lut[:, 1:2])
    print(roughness, np.round(a / ab[:, 0], 4), np.round(b - ab[:, 1], 4))
    assert np.abs(a / ab[:, 0] - 1).max() < 0.01
    assert np.abs(b - ab[:, 1]).max() < 0.004


def test_one_pixel_without_rotation_is_the_hammersley_estimate_and_more_samples_converge():
    n, v = views([0.3])
    ab = RI.split_sum_ab([0.3], 0.5, 16384)[0]
    errs = []
    for samples in (4, 64, 1024):
        sums = F.fis_sums(n, v, [0.5], uniform, samples, 5.0)
        errs.append(abs(sums.a[0, 0] + sums.b[0, 0] - ab.sum()))
    print("furnace error by samples", errs)
    assert errs[2] < errs[0] and errs[2] < 2e-3


def window_environment():
    """32 x 64 texels, dim (0.05), one window of radiance 40 towards +z, from the horizon to 22 degrees up."""
    img = np.full((32, 64, 3), 0.05, np.float32)
    img[12:16, 46:50] = 40.0  # u 0.72-0.78: +z, 11 degrees either side; v 0.375-0.5: 0-22 degrees above the horizon
    return img


@pytest.mark.parametrize("roughness", [0.3, 0.5])
def test_converges_on_the_monte_carlo_truth_at_grazing_views(roughness):
    env = GT.EnvironmentSampler(window_environment())
    # a floor (n = +y) seen at grazing angles, n.v 0.15 and 0.35, looking towards +z: the mirror direction is
    # 9 and 20 degrees up towards +z, in the window
    nv = np.array([0.15, 0.35])
    n = np.tile([0.0, 1.0, 0.0], (2, 1))
    v = np.stack([np.zeros(2), nv, -np.sqrt(1 - nv * nv)], 1)
    truth, se = GT.reflected_radiance(env, n, v, np.ones((2, 3)), np.full(2, roughness), np.ones(2), samples=8192, seed=3,
                                      smith="schlick_ibl")
    px = np.stack(np.meshgrid(np.arange(8) + 0.5, np.arange(8) + 0.5), -1).reshape(-1, 2)
    sums = F.fis_sums(np.repeat(n, 64, 0), np.repeat(v, 64, 0), np.full(128, roughness), lambda d, lod: env.radiance(d), 256, 5.0,
                      np.tile(px, (2, 1)))
    est = (sums.a + sums.b).reshape(2, 64, 3).mean(1)  # metal, F0 = 1: F0 A + B, the plain estimate
    print(roughness, est[:, 0], truth[:, 0], se[:, 0])
    assert truth[:, 0].min() > 0.5  # the window is in the lobe: this is not a test of the dim walls
    assert np.all(np.abs(est[:, 0] - truth[:, 0]) <= 4 * se[:, 0] + 0.01 * truth[:, 0])


def test_a_sample_reads_the_level_whose_lobe_matches_its_spread_solid_angle():
    mips, samples = 6, 16
    for m in range(1, mips):
        r_m = (m / (mips - 1)) ** LEVEL_EXPONENT
        # spread / (N pdf) = 4 pi r_m^4
        for v_dot_h in (1.0, 0.25):
            # spread v.h / (N pdf) = 4 pi r_m^4
            pdf = FIS_SPREAD * v_dot_h / (samples * 4 * math.pi * r_m ** 4)
            lod = F.fis_lod(np.array([pdf]), v_dot_h, samples, np.array([1.0]), mips - 1, FIS_SPREAD, LEVEL_EXPONENT)
            assert lod[0] == pytest.approx(m, abs=1e-9)
            # never wider than the surface's own lobe: the split sum's level
            capped = min(m, 0.2 ** (1 / LEVEL_EXPONENT) * (mips - 1))
            assert F.fis_lod(np.array([pdf]), v_dot_h, samples, np.array([0.2]), mips - 1)[0] == pytest.approx(capped)


def test_edge_inputs_stay_finite():
    n = np.array([[0, 0, 1.0], [0, 0, -1.0], [0, 1.0, 0], [1.0, 0, 0], [0, 0, 1.0]])
    v = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, -1.0, 0], [0.6, 0.8, 0], [0, 0, 1.0]])  # tangent, head-on, below, ..
    for r in (0.0, 0.045, 1.0):
        sums = F.fis_sums(n, v, np.full(len(n), r), uniform, 8, 5.0, np.zeros((len(n), 2)))
        spec = F.fis_specular(sums, np.ones(3), np.full((len(n), 2), 0.5))
        for x in (sums.a, sums.b, sums.w_a, sums.w_b, spec):
            assert np.isfinite(x).all() and (x >= 0).all()
