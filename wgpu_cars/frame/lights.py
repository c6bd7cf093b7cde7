"""Light packing for the lighting pass, in numpy.

Lights go to one uniform array (``u_lights``): directional lights first,
then the shadowed point and spot lights, then the unshadowed ones whose range
sphere touches the view frustum. The unshadowed ones (at most 128) are the
candidates that the GPU culls per screen tile (passes/light_tiles.py, a
128-bit mask per tile);
the lighting pass loops over the tile's bits. Shadowed lights (at most 16)
are looped over directly: their shadow-map lookups must sit at the top level
of the shader, because lavapipe runs a texture sample inside the per-light
helper several times slower (measured: 364 vs 98 ms for the sun's 16 Poisson
taps at 720p).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..gpu.uniforms import Struct
from ..scene.lights import MAX_RADIANCE
from ..vocab import LIGHT_KIND

MAX_LIGHTS = 256  # lights per frame after view culling (uniform array: 256 x 64 B = 16 KB)
MAX_TILED = 128  # unshadowed point/spot lights per frame: one 128-bit mask per screen tile

# members in WGSL struct order: each vec3 + scalar pair fills one 16-byte row; the shader reads them one at a time
LIGHT = Struct(
    "Light",
    [
        ("position", "vec3f"),  # camera-relative
        ("inv_range", "f32"),  # 1 / range (0: directional)
        ("direction", "vec3f"),  # unit direction the light travels
        ("kind", "u32"),  # LIGHT_KIND
        ("color", "vec3f"),  # colour * intensity (radiance scale)
        ("shadow_slot", "i32"),  # -1: none
        ("cos_outer", "f32"),  # spot cone: cos(outer angle)
        ("inv_cone", "f32"),  # 1 / (cos(inner) - cos(outer))
    ],
)
LIGHT_BLOCK = Struct("LightBlock", [("lights", f"array<Light, {MAX_LIGHTS}>")], structs={"Light": LIGHT})


@dataclass
class PackedLights:
    data: np.ndarray  # MAX_LIGHTS LIGHT.dtype records (the LightBlock uniform)
    lights: list  # the Light objects, in buffer order
    num_directional: int
    num_shadowed_local: int  # lights [num_directional, num_directional + this) have shadow maps
    num_binned: int  # then this many unshadowed point/spot lights, culled per tile on the GPU
    tiles_x: int
    tiles_y: int
    tile_size: int
    culled: int  # local lights outside the view frustum

    def stats(self) -> dict:
        return {
            "lights": len(self.lights),
            "lights_directional": self.num_directional,
            "lights_shadowed_local": self.num_shadowed_local,
            "lights_tiled": self.num_binned,
            "lights_culled": self.culled,
            "tiles": self.tiles_x * self.tiles_y,
        }


def pack(lights, origin, frustum, size, tile_size=16, shadow_slots=None) -> PackedLights:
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
    unshadowed = [l for l in keep if id(l) not in shadow_slots]
    if len(unshadowed) > MAX_TILED:
        warnings.warn(f"{len(unshadowed)} point/spot lights in view; only the {MAX_TILED} nearest the camera are used", stacklevel=2)
        unshadowed = sorted(unshadowed, key=lambda l: float(np.linalg.norm(np.asarray(l.position) - origin)))[:MAX_TILED]
    keep = shadowed + unshadowed
    ordered = directional + keep
    if len(ordered) > MAX_LIGHTS:
        warnings.warn(f"{len(ordered)} lights in view; only the first {MAX_LIGHTS} are used", stacklevel=2)
        keep = keep[: MAX_LIGHTS - len(directional)]
        ordered = (directional + keep)[:MAX_LIGHTS]
    data = LIGHT.zeros(MAX_LIGHTS)
    for i, l in enumerate(ordered):
        p = np.asarray(l.position) - origin
        inv_range = 1.0 / l.range if l.kind != "directional" else 0.0
        cos_outer = math.cos(math.radians(l.outer_angle))
        cos_inner = math.cos(math.radians(l.inner_angle))
        span = cos_inner - cos_outer
        LIGHT.set(
            data, i,
            position=p, inv_range=inv_range, direction=l.direction, kind=LIGHT_KIND[l.kind],
            color=np.minimum(l.radiance, MAX_RADIANCE), shadow_slot=shadow_slots.get(id(l), -1),
            cos_outer=cos_outer, inv_cone=1.0 / span if span > 1e-6 else 1e6,
        )
    w, h = int(size[0]), int(size[1])
    tx = max(1, -(-w // tile_size))
    ty = max(1, -(-h // tile_size))
    binned = len(keep) - len(shadowed)
    return PackedLights(data, ordered, len(directional), len(shadowed), binned, tx, ty, tile_size, len(local) - len(keep))
