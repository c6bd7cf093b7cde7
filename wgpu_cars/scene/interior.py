"""A synthetic interior HDR: a dim room lit by a few small, bright windows.

The environment that split-sum IBL finds hardest (DESIGN.md section 7): most
of the light comes from a small fraction of the sphere, so a prefiltered lobe
that is centred a little off, clipped, or averaged at the wrong scale shows as
a large error, where a smooth sky hides it.

The room is a box seen from a point inside it (the probe). Each texel of the
equirectangular image is the radiance of the wall, floor or ceiling its
direction meets: a dim, slightly textured surface (radiance 0.03-0.3), except
where that point lies inside a window, whose radiance (luminance 20-50, a sky
tint) is constant. Window edges are antialiased by supersampling every texel,
so the windows' power (radiance x solid angle) hardly depends on the width.
Everything is drawn from ``numpy.random.default_rng(seed)``: the same
arguments give the same pixels (the IBL cache and the ground-truth cache are
keyed by them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import AssetError
from .environment import Environment

LUMA = np.array([0.2126, 0.7152, 0.0722])
# the room: x in [-3, 3], y in [0, 3], z in [-2.5, 2.5] (metres); the probe at 1.2 m
ROOM_MIN = np.array([-3.0, 0.0, -2.5])
ROOM_MAX = np.array([3.0, 3.0, 2.5])
PROBE = np.array([0.0, 1.2, 0.0])
# wall index -> (axis, side): 0 = -x, 1 = +x, 2 = -z, 3 = +z; the floor and ceiling are the y faces
WALLS = ((0, 0), (0, 1), (2, 0), (2, 1))


@dataclass(frozen=True)
class Window:
    wall: int  # index into WALLS
    centre: tuple  # (along the wall, height) in metres, in the wall's own coordinates
    size: tuple  # (width, height) in metres
    luminance: float
    tint: tuple  # linear RGB, luminance 1


def _windows(rng: np.random.Generator, count: int) -> list[Window]:
    walls = rng.permutation(len(WALLS))[:count] if count <= len(WALLS) else rng.integers(0, len(WALLS), count)
    out = []
    for w in walls:
        axis, _side = WALLS[int(w)]
        half_len = (ROOM_MAX - ROOM_MIN)[2 if axis == 0 else 0] / 2
        size = (float(rng.uniform(0.45, 0.75)), float(rng.uniform(0.6, 0.9)))
        along = float(rng.uniform(-half_len + size[0], half_len - size[0]))
        height = float(rng.uniform(1.2 + size[1] / 2, 2.8 - size[1] / 2))
        tint = np.array([0.85, 0.95, 1.2]) * rng.uniform(0.95, 1.05, 3)
        tint = tint / float(tint @ LUMA)
        out.append(Window(int(w), (along, height), size, float(rng.uniform(20.0, 50.0)), tuple(float(t) for t in tint)))
    return out


def _bilinear(grid: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """grid (G, G) at coordinates a, b in [0, 1], bilinearly."""
    g = grid.shape[0] - 1
    x = np.clip(a, 0.0, 1.0) * g
    y = np.clip(b, 0.0, 1.0) * g
    x0 = np.minimum(x.astype(int), g - 1)
    y0 = np.minimum(y.astype(int), g - 1)
    fx, fy = x - x0, y - y0
    top = grid[x0, y0] * (1 - fy) + grid[x0, y0 + 1] * fy
    bottom = grid[x0 + 1, y0] * (1 - fy) + grid[x0 + 1, y0 + 1] * fy
    return top * (1 - fx) + bottom * fx


def _surface(d: np.ndarray, windows: list[Window], noise: np.ndarray):
    """Radiance (..., 3) and a window mask (...) for unit directions d from the probe."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t_hi = (ROOM_MAX - PROBE) / d
        t_lo = (ROOM_MIN - PROBE) / d
    t_exit = np.where(d > 0, t_hi, np.where(d < 0, t_lo, np.inf))
    axis = np.argmin(t_exit, axis=-1)
    t = np.take_along_axis(t_exit, axis[..., None], -1)[..., 0]
    p = PROBE + d * t[..., None]
    # dim diffuse surfaces: a warm floor, a light ceiling, grey walls brighter towards the top
    rad = np.empty(d.shape)
    floor = (axis == 1) & (d[..., 1] < 0)
    ceiling = (axis == 1) & (d[..., 1] > 0)
    wall = axis != 1
    rad[floor] = np.array([0.06, 0.045, 0.03])
    rad[ceiling] = np.array([0.22, 0.21, 0.2])
    h = np.clip(p[..., 1] / 3.0, 0.0, 1.0)
    rad[wall] = (np.array([0.09, 0.09, 0.085]) * (1.0 + 0.8 * h[..., None]))[wall]
    # a soft low-amplitude texture (+-15 %): a seeded grid, bilinearly interpolated over each surface
    q = (p - ROOM_MIN) / (ROOM_MAX - ROOM_MIN)
    a = np.where(axis == 0, q[..., 2], q[..., 0])
    b = np.where(axis == 1, q[..., 2], q[..., 1])
    rad *= (1.0 + 0.15 * _bilinear(noise, a, b))[..., None]
    mask = np.zeros(d.shape[:-1], bool)
    for win in windows:
        ax, side = WALLS[win.wall]
        on = (axis == ax) & ((d[..., ax] > 0) == bool(side))
        along = p[..., 2] if ax == 0 else p[..., 0]
        u = (along - win.centre[0]) / win.size[0]
        v = (p[..., 1] - win.centre[1]) / win.size[1]
        inside = on & (np.abs(u) < 0.5) & (np.abs(v) < 0.5)
        # a cross of mullions, 4 % of the width each: four panes
        inside &= (np.abs(u) > 0.02) & (np.abs(v) > 0.02 * win.size[0] / win.size[1])
        rad[inside] = np.asarray(win.tint) * win.luminance
        mask |= inside
    return rad, mask


def interior_room(width: int = 1024, seed: int = 7, windows: int = 4, supersample: int = 4) -> Environment:
    """The room as an equirectangular environment (``scene/environment.py`` convention), width x width / 2.

    ``windows`` windows (luminance 20-50) on different walls; each texel is
    the mean of ``supersample``^2 directions through it. The source string
    records the arguments and the windows' share of the sphere.
    """
    width = int(width)
    if width < 16 or width % 2:
        raise AssetError(f"interior room: width must be even and at least 16, got {width}")
    if not 1 <= windows <= 8:
        raise AssetError(f"interior room: windows must be 1-8, got {windows}")
    wins, noise = room_layout(seed, windows)
    h = width // 2
    s = max(1, int(supersample))
    img = np.zeros((h, width, 3))
    cover = np.zeros((h, width))
    for j in range(s):
        for i in range(s):
            u = (np.arange(width) + (i + 0.5) / s) / width
            v = (np.arange(h) + (j + 0.5) / s) / h
            phi = (u - 0.5) * 2 * math.pi
            theta = v * math.pi
            st = np.sin(theta)[:, None]
            d = np.stack([st * np.cos(phi)[None, :], np.repeat(np.cos(theta)[:, None], width, 1), st * np.sin(phi)[None, :]], axis=2)
            rad, mask = _surface(d, wins, noise)
            img += rad
            cover += mask
    img /= s * s
    share = window_share(cover / (s * s))
    source = f"interior-room(w={width}, seed={seed}, windows={windows}, share={share:.4f})"
    return Environment("equirect", source, image=img.astype(np.float32))


def room_layout(seed: int = 7, windows: int = 4) -> tuple[list[Window], np.ndarray]:
    """The windows and the wall texture grid that :func:`interior_room` draws for these arguments."""
    rng = np.random.default_rng(seed)
    wins = _windows(rng, windows)
    return wins, rng.uniform(-1.0, 1.0, (9, 9))


def window_share(coverage: np.ndarray) -> float:
    """Fraction of the sphere's solid angle covered, for an equirectangular (H, W) coverage map in [0, 1]."""
    h, w = coverage.shape
    theta = (np.arange(h) + 0.5) / h * math.pi
    omega = np.sin(theta)[:, None] * (math.pi / h) * (2 * math.pi / w)
    return float(np.sum(coverage * omega) / (4 * math.pi))

