"""Closed-form terms of common/ibl.wgsl against the integrals they stand for (numpy mirrors in reference/ibl.py)."""

import numpy as np
import pytest

from wgpu_cars.reference import groundtruth as GT
from wgpu_cars.reference import ibl as RI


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
