"""Tiled light culling on the GPU: per-tile depth bounds, sphere tests, bitmasks (passes/light_tiles.wgsl).

The CPU (frame/lights.py) keeps only the point and spot lights whose range
sphere touches the view frustum; this pass tests each of them against every
screen tile's frustum and depth range and writes a 128-bit mask per tile
into a tiles_x x tiles_y rgba32uint target. Measured on the built-in scene,
the depth range alone removes three quarters of the tile-light pairs that
screen rectangles leave (10,398 -> 2,727 at 1280x720). The program is shared
with the transparent pass (passes/shading.py).
"""

from __future__ import annotations

from ..frame import resources as R
from ..limits import TILE_SIZES
from .base import Pass, draw_fullscreen
from .shading import tiles_program, tiles_target


class LightTilesPass(Pass):
    name = "light_tiles"
    sections = ("lighting",)  # lighting.tile_size

    def setup(self, b, f):
        b.read(R.DEPTH)
        b.read(R.SCENE_LIGHTS)
        b.create(R.LIGHT_TILES, tiles_target(f.lights.tiles_x, f.lights.tiles_y))

    @classmethod
    def variants(cls):
        return [tiles_program(t, front) for t in TILE_SIZES for front in (False, True)]

    def record(self, ctx):
        draw_fullscreen(ctx, tiles_program(ctx.frame.lights.tile_size), ctx.view(R.LIGHT_TILES), with_frame=True)
