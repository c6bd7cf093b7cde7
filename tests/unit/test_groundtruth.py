"""The IBL ground truth (Monte Carlo with multiple importance sampling) against independent answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wgpu_cars.reference import groundtruth as GT
from wgpu_cars.scene.environment import equirect_directions


def spotty_sky(h=32, w=64):
    """A smooth gradient sky with a bright 3x3-texel 'sun': both sampling strategies matter."""
    d = equirect_directions(h, w)
    img = np.stack([0.2 + 0.8 * np.clip(d[..., 1], 0, 1), 0.3 + 0.5 * np.clip(d[..., 1], 0, 1), 0.6 + 0.2 * d[..., 0]], -1)
    img[6:9, 20:23] = 200.0
    return img


def quadrature(img, n, v, albedo, rough, metal):
    """Sum of f L cos dOmega over every texel centre: accurate when the BRDF lobe spans many texels."""
    h, w = img.shape[:2]
    d = equirect_directions(h, w).reshape(-1, 3)
    theta = (np.arange(h) + 0.5) / h * math.pi
    omega = np.repeat((np.sin(theta) * (math.pi / h) * (2 * math.pi / w))[:, None], w, 1).reshape(-1)
    fc = GT.brdf_cos(n[:, None], v[:, None], d[None], albedo[:, None], rough[:, None], metal[:, None])
    return np.sum(fc * img.reshape(-1, 3)[None] * omega[None, :, None], axis=1)


def points(k, seed=3):
    rng = np.random.default_rng(seed)
    n = rng.normal(size=(k, 3))
    n[:, 1] = np.abs(n[:, 1]) + 0.3  # facing the sky, mostly
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    v = n + rng.normal(scale=0.6, size=(k, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v = np.where(np.sum(n * v, 1, keepdims=True) < 0.2, n, v)
    return n, v


@pytest.mark.parametrize("rough,metal", [(1.0, 0.0), (0.7, 1.0), (0.5, 0.0)])
def test_monte_carlo_matches_quadrature_for_rough_materials(rough, metal):
    img = spotty_sky()
    env = GT.EnvironmentSampler(img)
    n, v = points(6)
    albedo = np.tile([0.9, 0.6, 0.3], (6, 1))
    r = np.full(6, rough)
    m = np.full(6, metal)
    mc, se = GT.reflected_radiance(env, n, v, albedo, r, m, samples=2048, seed=1)
    q = quadrature(img, n, v, albedo, r, m)
    assert np.all(np.isfinite(mc)) and np.all(se >= 0)
    rel = np.abs(mc - q) / np.maximum(q, 1e-6)
    assert rel.max() < 0.03, (mc, q, se)
    # within the estimate's own noise, plus the quadrature's error (BRDF taken at texel centres)
    assert np.all(np.abs(mc - q) < 4 * se + 0.01 * q)


def test_a_near_mirror_reflects_the_environment():
    img = spotty_sky(64, 128)
    img[6:9, 20:23] = 1.0  # no sun: a smooth environment, where a mirror sees one direction
    env = GT.EnvironmentSampler(img)
    n, v = points(5, seed=8)
    albedo = np.ones((5, 3))
    mc, _ = GT.reflected_radiance(env, n, v, albedo, np.zeros(5), np.ones(5), samples=1024, seed=2)
    r = 2 * np.sum(n * v, 1, keepdims=True) * n - v
    expected = env.radiance(r)  # F = albedo = 1 for a white metal, G ~ 1 for roughness 0.045
    assert mc == pytest.approx(expected, rel=0.03)


def test_environment_sampling_density_integrates_to_one():
    env = GT.EnvironmentSampler(spotty_sky(), rotation_deg=30.0)
    d, pdf = env.sample(np.random.default_rng(0).random((200000, 3)))
    # E[1 / pdf] over the sampled directions is the sphere's solid angle
    assert np.mean(1.0 / pdf) == pytest.approx(4 * math.pi, rel=0.02)
    assert np.allclose(env.pdf(d), pdf, rtol=1e-6)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)


def test_rotation_matches_the_shader_convention():
    img = spotty_sky()
    a = GT.EnvironmentSampler(img)
    b = GT.EnvironmentSampler(img, rotation_deg=90.0)
    d = np.array([[1.0, 0.2, 0.0]]) / np.linalg.norm([1.0, 0.2, 0.0])
    # env_rotate(d, 90 deg) maps +X to -Z in the environment's frame
    assert np.allclose(b.radiance(d), a.radiance(np.array([[0.0, d[0, 1], -d[0, 0]]])))
