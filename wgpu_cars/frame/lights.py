"""Light packing and screen-tile light culling, in numpy.

Lights go to one uniform array (``u_lights``): directional lights first,
then the shadowed point and spot lights, then the unshadowed ones whose range
sphere touches the view frustum. The screen is cut into tiles; each
unshadowed local light is binned into the tiles its sphere's projected bounds
cover, and the lighting pass loops only over its tile's list (``sb_tiles``:
per tile an (offset, count) pair, then the light indices). Shadowed lights
(at most 16) are looped over directly: their shadow-map lookups must sit at
the top level of the shader, because lavapipe runs a texture sample inside
the per-light helper several times slower (measured: 364 vs 98 ms for the
sun's 16 Poisson taps at 720p). The projected bounds come from the sphere's view-space box, which
contains the sphere, so binning is conservative: a light is never missing
from a tile it lights. Spheres that cross the near plane cover every tile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..gpu.uniforms import Struct
from ..scene.lights import MAX_RADIANCE

MAX_LIGHTS = 256  # lights per frame after view culling (uniform array: 256 x 64 B = 16 KB)

LIGHT = Struct(
    "Light",
    [
        ("position_range", "vec4f"),  # camera-relative position, 1 / range (0: directional)
        ("direction_kind", "vec4f"),  # unit direction the light travels, kind (0 dir, 1 point, 2 spot)
        ("color_shadow", "vec4f"),  # rgb = colour * intensity, w = shadow slot (-1: none)
        ("spot", "vec4f"),  # cos(outer), 1 / (cos(inner) - cos(outer)), 0, 0
    ],
)
LIGHT_BLOCK = Struct("LightBlock", [("lights", f"array<Light, {MAX_LIGHTS}>")], structs={"Light": LIGHT})
KIND_INDEX = {"directional": 0.0, "point": 1.0, "spot": 2.0}


@dataclass
class PackedLights:
    data: np.ndarray  # MAX_LIGHTS LIGHT.dtype records (the LightBlock uniform)
    lights: list  # the Light objects, in buffer order
    num_directional: int
    num_shadowed_local: int  # lights [num_directional, num_directional + this) have shadow maps
    tiles: np.ndarray  # uint32: 2 per tile (offset, count), then indices
    tiles_x: int
    tiles_y: int
    tile_size: int
    culled: int  # local lights outside the view frustum

    @property
    def max_per_tile(self) -> int:
        n = self.tiles_x * self.tiles_y
        return int(self.tiles[1 : 2 * n : 2].max()) if n else 0

    def stats(self) -> dict:
        n = self.tiles_x * self.tiles_y
        counts = self.tiles[1 : 2 * n : 2]
        return {
            "lights": len(self.lights),
            "lights_directional": self.num_directional,
            "lights_shadowed_local": self.num_shadowed_local,
            "lights_culled": self.culled,
            "tiles": n,
            "tile_lights_mean": float(counts.mean()) if n else 0.0,
            "tile_lights_max": int(counts.max()) if n else 0,
        }


def pack(lights, origin, frustum, view_rot, proj, size, tile_size=16, shadow_slots=None) -> PackedLights:
    """``frustum`` and positions are camera-relative (world minus ``origin``)."""
    origin = np.asarray(origin, dtype=np.float64)
    shadow_slots = shadow_slots or {}
    # the shadowed directional light goes first: the lighting pass's debug views read slot 0
    directional = sorted((l for l in lights if l.kind == "directional"), key=lambda l: not l.cast_shadows)
    local = [l for l in lights if l.kind != "directional"]
    keep = []
    for l in local:
        p = np.asarray(l.position) - origin
        d = frustum.planes[:, :3] @ p + frustum.planes[:, 3]
        if np.all(d >= -l.range):
            keep.append(l)
    shadowed = [l for l in keep if id(l) in shadow_slots]
    keep = shadowed + [l for l in keep if id(l) not in shadow_slots]
    ordered = directional + keep
    if len(ordered) > MAX_LIGHTS:
        import warnings

        warnings.warn(f"{len(ordered)} lights in view; only the first {MAX_LIGHTS} are used", stacklevel=2)
        keep = keep[: MAX_LIGHTS - len(directional)]
        ordered = (directional + keep)[:MAX_LIGHTS]
    binned = keep[len(shadowed):]
    data = LIGHT.zeros(MAX_LIGHTS)
    for i, l in enumerate(ordered):
        p = np.asarray(l.position) - origin
        inv_range = 1.0 / l.range if l.kind != "directional" else 0.0
        cos_outer = math.cos(math.radians(l.outer_angle))
        cos_inner = math.cos(math.radians(l.inner_angle))
        span = cos_inner - cos_outer
        LIGHT.set(
            data, i,
            position_range=(*p, inv_range),
            direction_kind=(*l.direction, KIND_INDEX[l.kind]),
            color_shadow=(*np.minimum(l.radiance, MAX_RADIANCE), float(shadow_slots.get(id(l), -1))),
            spot=(cos_outer, 1.0 / span if span > 1e-6 else 1e6, 0.0, 0.0),
        )
    w, h = int(size[0]), int(size[1])
    tx = max(1, -(-w // tile_size))
    ty = max(1, -(-h // tile_size))
    ntiles = tx * ty
    local_idx = np.arange(len(directional) + len(shadowed), len(ordered))
    if len(binned):
        rects = _screen_rects(binned, origin, view_rot, proj, w, h)  # (L,4) pixel x0,y0,x1,y1
        x0 = np.clip(np.floor(rects[:, 0] / tile_size), 0, tx - 1).astype(int)
        x1 = np.clip(np.floor(rects[:, 2] / tile_size), 0, tx - 1).astype(int)
        y0 = np.clip(np.floor(rects[:, 1] / tile_size), 0, ty - 1).astype(int)
        y1 = np.clip(np.floor(rects[:, 3] / tile_size), 0, ty - 1).astype(int)
        xs = np.arange(tx)
        ys = np.arange(ty)
        inside = ((ys[None, :, None] >= y0[:, None, None]) & (ys[None, :, None] <= y1[:, None, None]) &
                  (xs[None, None, :] >= x0[:, None, None]) & (xs[None, None, :] <= x1[:, None, None]))
        mask = np.transpose(inside, (1, 2, 0)).reshape(ntiles, len(binned))  # (tile, light)
        counts = mask.sum(axis=1).astype(np.uint32)
        tile_ids, light_ids = np.nonzero(mask)
        indices = local_idx[light_ids].astype(np.uint32)
    else:
        counts = np.zeros(ntiles, np.uint32)
        indices = np.zeros(0, np.uint32)
    offsets = (2 * ntiles + np.concatenate([[0], np.cumsum(counts)[:-1]])).astype(np.uint32)
    header = np.stack([offsets, counts], axis=1).reshape(-1)
    tiles = np.concatenate([header, indices, np.zeros(1, np.uint32)]).astype(np.uint32)
    return PackedLights(data, ordered, len(directional), len(shadowed), tiles, tx, ty, tile_size, len(local) - len(keep))


def _screen_rects(lights, origin, view_rot, proj, w, h) -> np.ndarray:
    R = np.asarray(view_rot)[:3, :3]
    near = proj[2, 3] / (proj[2, 2] + 1.0) if abs(proj[2, 2] + 1.0) > 1e-12 else 1e-3  # reversed-Z: B / (A + 1) = n
    centers = np.array([R @ (np.asarray(l.position) - origin) for l in lights])
    radii = np.array([l.range for l in lights])
    out = np.empty((len(lights), 4))
    full = np.array([0.0, 0.0, w - 1.0, h - 1.0])
    for i, (c, r) in enumerate(zip(centers, radii)):
        zmax = c[2] + r  # nearest point (view looks down -z)
        if zmax > -near:
            out[i] = full
            continue
        xs = np.array([c[0] - r, c[0] + r])
        ys = np.array([c[1] - r, c[1] + r])
        zs = np.array([c[2] - r, c[2] + r])
        X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
        nx = proj[0, 0] * X / -Z
        ny = proj[1, 1] * Y / -Z
        px0 = (nx.min() * 0.5 + 0.5) * w
        px1 = (nx.max() * 0.5 + 0.5) * w
        py0 = (0.5 - ny.max() * 0.5) * h
        py1 = (0.5 - ny.min() * 0.5) * h
        out[i] = (px0, py0, px1, py1)
    return out
