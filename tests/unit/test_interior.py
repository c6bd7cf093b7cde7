"""The synthetic interior HDR: deterministic, dim, lit by a few small windows of luminance 20-50."""

import numpy as np
import pytest

from wgpu_cars.errors import AssetError
from wgpu_cars.scene.environment import equirect_directions
from wgpu_cars.scene.interior import LUMA, interior_room, room_layout, window_share


@pytest.fixture(scope="module")
def room():
    return interior_room(256, seed=7)


def test_same_arguments_same_pixels_other_seed_other_room(room):
    again = interior_room(256, seed=7)
    assert np.array_equal(room.image, again.image) and room.content_hash == again.content_hash
    assert not np.array_equal(room.image, interior_room(256, seed=8).image)


def test_windows_are_small_and_bright_the_room_dim(room):
    lum = room.image @ LUMA.astype(np.float32)
    bright = lum > 10.0
    share = window_share(bright)
    assert 0.005 < share < 0.02, share  # less than 2 % of the sphere
    # the windows' luminance is 20-50; texels are that or less (antialiased edges and mullions)
    wins, _ = room_layout(7)
    assert len(wins) == 4 and all(20.0 <= w.luminance <= 50.0 for w in wins)
    assert len({w.wall for w in wins}) == 4  # one window per wall
    assert lum.max() <= max(w.luminance for w in wins) * 1.001 and np.median(lum[bright]) >= 20.0
    # the room itself is dim and never black; everything brighter than it is window (edges included)
    assert window_share(lum >= 1.0) < 0.02
    assert lum[lum < 1.0].max() < 0.4 and lum.min() > 0.01
    # most of the light comes from the windows: small bright sources, as the measurement needs
    h, w = lum.shape
    omega = np.sin((np.arange(h) + 0.5) / h * np.pi)[:, None] * np.ones((1, w))
    assert (lum * omega)[bright].sum() / (lum * omega).sum() > 0.6


def test_window_power_hardly_depends_on_the_width():
    # supersampled edges: the windows' radiance x solid angle is the same at every resolution
    powers = []
    for w in (128, 256, 512):
        env = interior_room(w, seed=3)
        lum = env.image @ LUMA.astype(np.float32)
        h = w // 2
        omega = np.sin((np.arange(h) + 0.5) / h * np.pi)[:, None] * (np.pi / h) * (2 * np.pi / w)
        powers.append(float(np.sum(np.where(lum > 1.0, lum, 0.0) * omega)))
    assert max(powers) / min(powers) < 1.05, powers


def test_windows_are_where_the_room_geometry_puts_them(room):
    # every window texel looks at a wall (|y| small against the horizontal), none at the floor or ceiling
    h, w = room.image.shape[:2]
    d = equirect_directions(h, w)
    bright = (room.image @ LUMA.astype(np.float32)) > 10.0
    assert bright.any()
    assert np.all(d[bright][:, 1] > -0.2) and np.all(d[bright][:, 1] < 0.7)


def test_bad_arguments_raise_the_projects_error():
    with pytest.raises(AssetError, match="width"):
        interior_room(15)
    with pytest.raises(AssetError, match="windows"):
        interior_room(64, windows=0)
