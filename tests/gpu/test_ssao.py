"""SSAO: a flat plane is open, an inside corner is occluded, no NaN for any normal/noise."""

import numpy as np
import pytest

from wgpu_cars.scene import Camera, Light, Material, Model, Scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.scene import transform

SIZE = (96, 96)


def render_ao(renderer_factory, sc, resolution="full", blur="bilateral", noise=None, samples=32, radius=0.5):
    r = renderer_factory(SIZE, {"ssao.resolution": resolution, "ssao.blur": blur, "ssao.samples": samples, "shadows.enabled": False,
                                "ssao.radius": radius})
    if noise is not None:
        r.passes["ssao"].set_noise(noise)
    r.keep_resources = True
    r.render(sc)
    return r.read_resource("ssao_raw")[..., 0], r.read_resource("ssao")[..., 0], r.read_resource("depth")[..., 0]


def facing_plane():
    sc = Scene()
    sc.add("wall", Model.single("wall", P.plane((20, 20)), Material()), transform((0, 0, 0), (90, 0, 0)))
    sc.camera = Camera(position=(0, 0, 4), target=(0, 0, 0), fov_y=60, near=0.1, far=50)
    return sc


def corner():
    sc = Scene()
    sc.add("floor", Model.single("floor", P.plane((6, 6)), Material()))
    sc.add("wall", Model.single("wall", P.plane((6, 6)), Material()), transform((0, 3, -1), (90, 0, 0)))
    sc.camera = Camera(position=(0, 1.5, 3), target=(0, 0.3, -1), fov_y=60, near=0.1, far=50)
    return sc


@pytest.mark.parametrize("resolution", ["full", "half"])
def test_flat_plane_facing_the_camera_is_unoccluded(renderer_factory, resolution):
    raw, blurred, _ = render_ao(renderer_factory, facing_plane(), resolution)
    assert np.all(np.isfinite(raw)) and np.all(np.isfinite(blurred))
    assert blurred.mean() > 0.98 and blurred.min() > 0.9


@pytest.mark.parametrize("blur", ["box", "bilateral"])
def test_inside_corner_is_occluded(renderer_factory, blur):
    raw, ao, depth = render_ao(renderer_factory, corner(), "full", blur, radius=1.0)
    # the crease runs across the image: the darkest row is where floor meets wall
    rows = ao.mean(axis=1)
    crease = int(np.argmin(rows))
    assert rows[crease] < 0.85  # clearly occluded along the corner (occlusion > 0.15 after the blur)
    assert raw.mean(axis=1)[crease - 1 : crease + 2].min() < 0.75
    assert rows[-5:].mean() > 0.97 and rows[:5].mean() > 0.97  # open floor near the camera, open wall above
    assert np.all(np.isfinite(raw))


def test_noise_parallel_to_the_normal_or_zero_gives_no_nan(renderer_factory):
    # view-space normal of a plane facing the camera is (0, 0, 1): make every noise vector parallel to it
    parallel = np.tile([0.0, 0.0, 1.0, 0.0], (4, 4, 1))
    raw, blurred, _ = render_ao(renderer_factory, facing_plane(), "full", noise=parallel)
    assert np.all(np.isfinite(raw)) and np.all(np.isfinite(blurred))
    assert blurred.mean() > 0.98
    zero = np.zeros((4, 4, 4))
    raw, _, _ = render_ao(renderer_factory, facing_plane(), "full", noise=zero)
    assert np.all(np.isfinite(raw))


def test_every_normal_orientation_and_random_noise_is_finite(renderer_factory):
    sc = Scene()
    sc.add("ball", Model.single("ball", P.sphere(1.0, 32, 16), Material()))
    sc.add("floor", Model.single("floor", P.plane((6, 6)), Material()), transform((0, -1, 0)))
    sc.camera = Camera(position=(0, 0.5, 3), target=(0, 0, 0), fov_y=60, near=0.1, far=50)
    rng = np.random.default_rng(2)
    noise = rng.normal(size=(4, 4, 4))
    noise[0, 0] = 0.0
    for res in ("full", "half"):
        raw, blurred, _ = render_ao(renderer_factory, sc, res, noise=noise, samples=16)
        assert np.all(np.isfinite(raw)) and np.all(np.isfinite(blurred))
        assert blurred.min() >= 0.0 and blurred.max() <= 1.0


def test_ao_only_darkens_ambient(renderer_factory):
    sc = corner()
    sc.lights = [Light("directional", intensity=2.0, direction=(0, -1, -0.2))]
    sc.ambient = (0.0, 0.0, 0.0)
    a = renderer_factory(SIZE, {"ssao.enabled": True, "shadows.enabled": False}).render_hdr(sc)
    b = renderer_factory(SIZE, {"ssao.enabled": False, "shadows.enabled": False}).render_hdr(sc)
    assert np.allclose(a, b, atol=1e-6)  # no ambient: AO changes nothing
