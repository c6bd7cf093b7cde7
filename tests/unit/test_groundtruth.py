"""The IBL ground truth (Monte Carlo with multiple importance sampling) against independent answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wgpu_cars.qa.reference import groundtruth as GT
from wgpu_cars.qa.reference import ibl as RI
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


def uniform(h=32, w=64, value=1.0):
    return np.full((h, w, 3), value)


@pytest.mark.parametrize("rough", [0.2, 0.5, 1.0])
def test_uniform_environment_gives_the_luts_directional_albedo(rough):
    # a white metal (F0 = 1) under L = 1 reflects exactly A + B of the split-sum LUT, whose G is the
    # Schlick-GGX k = r^2 / 2 of smith="schlick_ibl": an independent integral (Hammersley half vectors)
    size = 8
    lut = RI.brdf_lut(size, 8192)
    j = int(rough * size - 0.5) if rough < 1.0 else size - 1
    r = (j + 0.5) / size
    nv = (np.arange(size) + 0.5) / size
    n = np.tile([0.0, 0.0, 1.0], (size, 1))
    v = np.stack([np.sqrt(1 - nv * nv), np.zeros(size), nv], 1)
    env = GT.EnvironmentSampler(uniform())
    mc, se = GT.reflected_radiance(env, n, v, np.ones((size, 3)), np.full(size, r), np.ones(size), samples=2048, seed=4,
                                   smith="schlick_ibl")
    expected = lut[j].sum(axis=1)
    assert mc[:, 0] == pytest.approx(expected, rel=0.015, abs=0.004), (mc[:, 0], expected, se[:, 0])


def test_schlick_and_exact_smith_differ_where_they_should():
    # k = r^2 / 2 is Karis' fit of the exact Smith G: close at normal incidence, apart at grazing angles
    n = np.array([[0.0, 0.0, 1.0]])
    l = np.array([[[0.6, 0.0, 0.8]]])
    for nv, tol in ((1.0, 0.05), (0.1, None)):
        v = np.array([[np.sqrt(1 - nv * nv), 0.0, nv]])
        a = GT.brdf_cos(n[:, None], v[:, None], l, np.ones((1, 1, 3)), np.full((1, 1), 0.8), np.ones((1, 1)), "exact")
        b = GT.brdf_cos(n[:, None], v[:, None], l, np.ones((1, 1, 3)), np.full((1, 1), 0.8), np.ones((1, 1)), "schlick_ibl")
        rel = abs(float(a[0, 0, 0] / b[0, 0, 0]) - 1)
        assert rel < tol if tol else rel > 0.05, (nv, rel)
    with pytest.raises(ValueError, match="smith"):
        GT.brdf_cos(n[:, None], v[:, None], l, np.ones((1, 1, 3)), np.ones((1, 1)), np.ones((1, 1)), "beckmann")


@pytest.mark.parametrize("smith", GT.SMITH)
def test_dielectric_under_a_uniform_environment_matches_quadrature(smith):
    img = uniform(128, 256)
    env = GT.EnvironmentSampler(img)
    n, v = points(5, seed=11)
    albedo = np.tile([0.8, 0.1, 0.08], (5, 1))
    r = np.array([0.3, 0.5, 0.7, 0.9, 1.0])
    mc, se = GT.reflected_radiance(env, n, v, albedo, r, np.zeros(5), samples=1024, seed=3, smith=smith)
    h, w = img.shape[:2]
    d = equirect_directions(h, w).reshape(-1, 3)
    theta = (np.arange(h) + 0.5) / h * math.pi
    omega = np.repeat((np.sin(theta) * (math.pi / h) * (2 * math.pi / w))[:, None], w, 1).reshape(-1)
    fc = GT.brdf_cos(n[:, None], v[:, None], d[None], albedo[:, None], r[:, None], np.zeros((5, 1)), smith)
    q = np.sum(fc * omega[None, :, None], axis=1)
    assert mc == pytest.approx(q, rel=0.01)


def test_shifted_hammersley_is_unbiased_and_beats_independent_numbers():
    img = spotty_sky()
    env = GT.EnvironmentSampler(img)
    n, v = points(4, seed=5)
    albedo = np.tile([0.9, 0.6, 0.3], (4, 1))
    r, m = np.full(4, 0.6), np.full(4, 1.0)
    q = quadrature(img, n, v, albedo, r, m) @ GT.LUMA
    errs = {}
    for qmc in (False, True):
        est = np.array([GT.reflected_radiance(env, n, v, albedo, r, m, samples=128, seed=s, qmc=qmc)[0] @ GT.LUMA for s in range(12)])
        errs[qmc] = np.sqrt(np.mean((est - q) ** 2, axis=0)) / q
        assert np.abs(est.mean(axis=0) - q).max() / q.max() < 0.03  # both unbiased, within their spread
    assert np.mean(errs[True]) < 0.7 * np.mean(errs[False]), errs


def test_replicate_standard_error_tracks_the_actual_error():
    img = spotty_sky()
    env = GT.EnvironmentSampler(img)
    n, v = points(6, seed=9)
    albedo = np.tile([0.5, 0.5, 0.5], (6, 1))
    r, m = np.full(6, 0.8), np.full(6, 0.0)
    q = quadrature(img, n, v, albedo, r, m) @ GT.LUMA
    runs = [GT.reflected_radiance(env, n, v, albedo, r, m, samples=256, seed=s) for s in range(10)]
    actual = np.sqrt(np.mean([(L @ GT.LUMA - q) ** 2 for L, _ in runs], axis=0))
    claimed = np.sqrt(np.mean([(se @ GT.LUMA) ** 2 for _, se in runs], axis=0))
    # the quadrature has an error of its own (BRDF at texel centres): allow it
    assert np.all(claimed < 3 * actual + 0.01 * q) and np.all(actual < 3 * claimed + 0.01 * q), (actual, claimed)
