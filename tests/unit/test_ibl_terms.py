"""Closed-form terms of common/ibl.wgsl against the integrals they stand for (numpy mirrors in reference/ibl.py)."""

import numpy as np
import pytest

from wgpu_cars.qa.reference import groundtruth as GT
from wgpu_cars.qa.reference import ibl as RI


@pytest.mark.parametrize("n_dot_v", [0.0, 0.05, 0.2, 0.5, 0.8, 1.0])
def test_diffuse_fresnel_fit_matches_its_integral(n_dot_v):
    assert float(RI.diffuse_fresnel(n_dot_v)) == pytest.approx(RI.diffuse_fresnel_integral(n_dot_v, 512), abs=6e-4)


def test_diffuse_fresnel_is_the_diffuse_share_of_the_material_model():
    # under a uniform environment, the ground truth's diffuse (specular removed: F0 = 0 is impossible,
    # so a black metal gives the specular alone and is subtracted) is albedo (1 - F0)(1 - c(n.v))
    env = GT.EnvironmentSampler(np.ones((64, 128, 3)))
    nv = np.array([0.05, 0.3, 0.9])
    n = np.tile([0.0, 0.0, 1.0], (3, 1))
    v = np.stack([np.sqrt(1 - nv * nv), np.zeros(3), nv], 1)
    r = np.full(3, 0.5)
    white, _ = GT.reflected_radiance(env, n, v, np.ones((3, 3)), r, np.zeros(3), samples=2048, seed=2, smith="schlick_ibl")
    black, _ = GT.reflected_radiance(env, n, v, np.zeros((3, 3)), r, np.zeros(3), samples=2048, seed=2, smith="schlick_ibl")
    diffuse = (white - black)[:, 0]
    assert diffuse == pytest.approx(0.96 * RI.diffuse_fresnel(nv), rel=0.01)


def test_dominant_direction_fit_is_close_to_the_l2_optimal_lean():
    # a few entries of the table tools/fit_ibl_dominant.py prints (L2-optimal t, coarse grid)
    table = {(0.05, 0.5): 0.370, (0.2, 0.3): 0.060, (0.5, 0.6): 0.244, (0.9, 0.8): 0.575, (0.1, 0.9): 0.926}
    for (nv, r), t in table.items():
        assert float(RI.dominant_t(nv, r * r, 1.0, 0.0)) == pytest.approx(t, abs=0.045), (nv, r)
    # mirror-like surfaces read (nearly) r itself, the roughest n itself, at every angle
    assert np.all(RI.dominant_t(np.linspace(0, 1, 11), 0.045 ** 2, 1.0, 0.0) < 0.04)
    assert np.allclose(RI.dominant_t(np.linspace(0, 1, 11), 1.0, 1.0, 0.0), 1.0)
    # the Fresnel-rise part stays at r: a dielectric at grazing angles (B >> F0 A) leans far less than a metal
    assert RI.dominant_t(0.1, 0.25, 0.04 * 0.3, 0.2) < 0.1 * RI.dominant_t(0.1, 0.25, 1.0 * 0.3, 0.2)
