"""The stress run's oracle and bound (wgpu_cars/qa/reference/lighting.py), without a GPU."""

from __future__ import annotations

import numpy as np
import pytest

from wgpu_cars.qa.reference import brdf as RB
from wgpu_cars.qa.reference import lighting as RL
from wgpu_cars.scene.lights import Light


def random_surfaces(rng, n):
    n_ = rng.normal(size=(n, 3))
    n_ /= np.linalg.norm(n_, axis=-1, keepdims=True)
    p = rng.normal(size=(n, 3)) * 2.0
    p[:, 2] -= 4.0  # in front of the camera at the origin
    v = -p / np.linalg.norm(p, axis=-1, keepdims=True)
    n_ = np.where((RB.dot(n_, v) < 0)[..., None], -n_, n_)
    albedo = rng.uniform(0.0, 1.0, (n, 3))
    arm = np.stack([rng.uniform(0, 1, n), rng.choice([0.0, 0.05, 0.3, 1.0], n), rng.choice([0.0, 1.0], n)], -1)
    return p, n_, albedo, arm


LIGHTS = [
    Light("directional", color=(1.0, 0.9, 0.8), intensity=3.0, direction=(0.3, -1.0, -0.2)),
    Light("point", color=(0.5, 1.0, 0.7), intensity=40.0, position=(0.5, 1.0, -3.0), range=5.0),
    Light("spot", color=(1.0, 0.6, 0.2), intensity=80.0, position=(-1.0, 2.0, -2.0), direction=(0.3, -1.0, -0.5), range=9.0,
          inner_angle=10.0, outer_angle=35.0),
]


@pytest.mark.parametrize("model", ["pbr", "blinn_phong"])
def test_brdf_peak_bounds_every_light_direction_and_is_reached_at_the_mirror_direction(model):
    rng = np.random.default_rng(1)
    p, n, albedo, arm = random_surfaces(rng, 400)
    _, v, _, _, s = RL.surface(p, n, albedo, arm)
    peak = RL.brdf_peak(model, s)
    for _ in range(50):
        l = rng.normal(size=(400, 3))
        l /= np.linalg.norm(l, axis=-1, keepdims=True)
        assert np.all(np.max(RB.MODELS[model](s, l), axis=-1) <= peak * (1 + 1e-9))
    mirror = 2.0 * RB.dot(n, v)[..., None] * n - v
    for eps in (0.0, 1e-3, 1e-2, 0.1, 0.3):  # around the peak of every lobe, where random directions rarely land
        l = mirror + eps * rng.normal(size=(400, 3))
        l /= np.linalg.norm(l, axis=-1, keepdims=True)
        assert np.all(np.max(RB.MODELS[model](s, l), axis=-1) <= peak * (1 + 1e-9))
    # at the mirror direction a smooth white metal seen head-on comes within a factor 2 of the bound
    f = np.max(RB.MODELS[model](s, mirror), axis=-1)
    white_metal = (arm[:, 2] == 1.0) & (RB.dot(n, v) > 0.9) & (albedo.min(axis=-1) > 0.8)
    if white_metal.any():
        assert np.all(f[white_metal] >= 0.5 * peak[white_metal])


@pytest.mark.parametrize("model", ["pbr", "blinn_phong"])
def test_the_mirror_never_exceeds_the_bound(model):
    rng = np.random.default_rng(2)
    p, n, albedo, arm = random_surfaces(rng, 2000)
    lights = RL.packed_lights(LIGHTS, np.zeros(3))
    emissive = rng.uniform(0.0, 2.0, (2000, 3))
    ref, _ = RL.shade(model, p, n, albedo, arm, lights, ambient=(0.05, 0.1, 0.02), emissive=emissive)
    bound = RL.radiance_bound(model, p, n, albedo, arm, lights, emissive, ambient_peak=0.1)
    assert np.all(np.max(ref, axis=-1) <= bound * (1 + 1e-12))
    # the largest value of a smooth lobe is huge (1 / (pi alpha^2)): the bound is loose there, by design (a lobe that sharp
    # turns fp32 direction errors into large value errors); on rough materials it is within a small factor
    rough = arm[:, 1] >= 0.3
    ratio = np.max(ref, axis=-1) / bound
    print(f"{model}: value / bound, median over rough pixels {np.median(ratio[rough]):.3f}")  # shown with -s
    assert np.median(ratio[rough]) > 0.1


def test_light_irradiance_is_inverse_square_times_the_window_and_cone():
    lights = RL.packed_lights(LIGHTS, np.zeros(3))
    p = np.array([[0.5, 0.0, -3.0], [-1.0 + 0.3 * 0.5, 1.0, -2.0 - 0.5 * 0.5], [-1.0, 2.0, 1.0]])
    e = RL.light_irradiance(p, lights)
    assert np.allclose(e[:, 0], 3.0)
    d = 1.0
    assert np.isclose(e[0, 1], 40.0 * (1.0 - (d / 5.0) ** 4) ** 2 / d**2, rtol=1e-6)  # 1 m below the point light
    assert e[1, 2] > 0.0 and e[2, 2] == 0.0  # on the spot's axis / behind it


def test_fp16_step_and_the_direct_tolerance():
    assert RL.fp16_step(1.0) == 2.0**-10 and RL.fp16_step(1.999) == 2.0**-10 and RL.fp16_step(2.0) == 2.0**-9
    assert RL.fp16_step(1e-6) == 2.0**-24 and RL.fp16_step(65504.0) == 32.0
    s = RB.brdf_surface(np.array([[0.0, 0.0, 1.0]]), np.array([[0.0, 0.0, 1.0]]), np.array([[0.5, 0.5, 0.5]]), np.array([0.5]),
                        np.array([0.0]))
    ref = np.array([[1.7, 3e-7, 100.0]])
    truncated = np.floor(ref / RL.fp16_step(ref)) * RL.fp16_step(ref)  # lavapipe's round-toward-zero storage
    err, tol = RL.direct_errors(truncated, ref, "pbr", s)
    assert np.all(err <= tol)
    err, tol = RL.direct_errors(ref * 1.003, ref, "pbr", s)  # a 0.3% error is not storage
    assert np.all(err[0, [0, 2]] > tol[0, [0, 2]])
