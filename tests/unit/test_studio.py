"""The model-viewer default (studio environment, key light) and the procedural sky's lit ground (no GPU)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fixtures import write_text

from wgpu_cars.scene import builtin, load_scene
from wgpu_cars.scene import studio as S
from wgpu_cars.scene.camera import Camera
from wgpu_cars.scene.environment import GROUND_ALBEDO, equirect_directions, procedural_sky
from wgpu_cars.scene.lights import Light


def _solid_angles(h, w):
    theta = (np.arange(h) + 0.5) / h * math.pi
    return (math.pi / h) * (2 * math.pi / w) * np.sin(theta)[:, None] * np.ones((1, w))


def test_studio_is_deterministic_finite_and_neutral():
    S.studio_environment.cache_clear()
    a = S.studio_environment(128).image.copy()
    S.studio_environment.cache_clear()
    b = S.studio_environment(128).image
    assert a.shape == (64, 128, 3) and np.array_equal(a, b) and np.all(np.isfinite(a)) and a.min() > 0.0
    assert np.allclose(a[..., 0], a[..., 2], rtol=0.03)  # grey walls and boxes; only the floor is a touch warm


def test_studio_floor_reflects_the_room_and_the_key_light():
    env = S.studio_environment(256).image.astype(np.float64)
    h, w = env.shape[:2]
    d = equirect_directions(h, w)
    dw = _solid_angles(h, w)
    up = d[..., 1] > 0.0
    # what an upward-facing floor receives: the upper hemisphere, cosine-weighted, plus the key light
    e = (env * (np.clip(d[..., 1], 0, None) * dw * up)[..., None]).reshape(-1, 3).sum(0)
    e += S.KEY_INTENSITY * S._unit(S.KEY_DIRECTION)[1] * np.asarray(S.KEY_COLOR)
    floor = d[..., 1] < -0.2  # clear of the soft horizon
    cw = (-d[..., 1] * dw)[floor]
    mean = (env[floor] * cw[:, None]).sum(0) / cw.sum()
    # the pool's cosine-weighted mean is 1 over the lower hemisphere; over y < -0.2 slightly more
    a = 0.2  # int_a^1 (0.45 + 1.1 t^2) t dt / int_a^1 t dt, t = -y
    pool = (0.45 * (1 - a ** 2) / 2 + 1.1 * (1 - a ** 4) / 4) / ((1 - a ** 2) / 2)
    assert mean == pytest.approx(S.FLOOR_ALBEDO * e / math.pi * pool, rel=0.01)


def test_key_light_comes_from_the_key_softbox():
    env = S.studio_environment(512).image
    d = equirect_directions(*env.shape[:2])
    lum = env @ np.array([0.2126, 0.7152, 0.0722])
    bright = d[lum > 4.0]  # the key box (radiance 5 + walls) is the only region this bright
    centre = bright.mean(0) / np.linalg.norm(bright.mean(0))
    key = S.key_light()
    assert key.kind == "directional" and key.cast_shadows
    assert np.dot(centre, -np.asarray(key.direction)) > 0.99


def test_bare_model_gets_the_studio_its_lights_and_its_camera(tmp_path):
    write_text(tmp_path / "m.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    sc = load_scene(tmp_path / "m.obj")
    assert sc.environment is S.studio_environment() and [l.name for l in sc.lights] == ["studio_key"]
    model = sc.objects[0].model
    model.lights = [Light("point", position=(0, 2, 0), range=4.0, name="lamp")]
    model.cameras = [Camera(position=(0, 0, 5), target=(0, 0, 0))]
    sc2 = S.scene_for_model(model)
    assert [l.name for l in sc2.lights] == ["lamp"] and sc2.camera is model.cameras[0]
    assert builtin.scene_for_model(model).environment is builtin.default_environment()  # the outdoor look stays available


def test_procedural_sky_ground_is_lit_by_the_sky():
    sky = procedural_sky(128, sun_radiance=600.0)
    plain = procedural_sky(128, sun_radiance=0.0, ground=(0.0, 0.0, 0.0)).image.astype(np.float64)
    h, w = plain.shape[:2]
    d = equirect_directions(h, w)
    e = (plain * (np.clip(d[..., 1], 0, None) * _solid_angles(h, w))[..., None]).reshape(-1, 3).sum(0)
    lum = float(e @ np.array([0.2126, 0.7152, 0.0722]))
    ground = sky.image[d[..., 1] < -0.5]
    assert np.allclose(ground, np.asarray(GROUND_ALBEDO) * lum / math.pi, rtol=1e-5)
    assert ground.min() > 0.1  # not the old near-black lower half


def test_builtin_sky_keeps_its_own_ground():
    env = builtin.default_environment(128).image
    d = equirect_directions(*env.shape[:2])
    ground = env[d[..., 1] < -0.5]
    assert np.allclose(ground, np.float32(np.array([0.06, 0.055, 0.05]) * builtin.SKY_SCALE))
