"""Tiled light culling on the GPU: per-tile depth bounds, sphere tests, bitmasks (passes/light_tiles.wgsl).

The CPU (frame/lights.py) keeps only the point and spot lights whose range
sphere touches the view frustum; this pass tests each of them against every
screen tile's frustum and depth range and writes a 128-bit mask per tile
into a tiles_x x tiles_y rgba32uint target. Measured on the built-in scene,
the depth range alone removes three quarters of the tile-light pairs that
screen rectangles leave (10,398 -> 2,727 at 1280x720).
"""

from __future__ import annotations

from ..frame.graph import TextureDesc
from ..frame.lights import LIGHT_BLOCK
from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from ..gpu.uniforms import Struct
from ..limits import TILE_SIZES
from .base import FRAME_GROUP, Pass, draw_fullscreen

FORMAT = "rgba32uint"
MAX_TILED = 128  # bits in one rgba32uint texel
TILES = Struct("TileParams", [("candidates", "u32"), ("first", "u32")])  # tiled lights, and the light index of the first
GROUP = B.BindGroupSpec("light_tiles", [
    B.uniform("u_tiles", TILES, B.FS),
    B.texture("t_depth", sample="depth"),
    B.uniform("u_lights", LIGHT_BLOCK, B.FS),
])


def target(tiles_x: int, tiles_y: int) -> TextureDesc:
    return TextureDesc(FORMAT, size=(tiles_x, tiles_y))


def program(tile: int) -> RenderProgram:
    return RenderProgram.create("passes/light_tiles.wgsl", [FRAME_GROUP, GROUP], constants={"TILE": tile},
                                targets=[FORMAT], vs_entry="vs_fullscreen")


class LightTilesPass(Pass):
    name = "light_tiles"
    sections = ("lighting",)  # lighting.tile_size

    def setup(self, b, f):
        b.read("depth")
        b.read("scene_lights")
        b.create("light_tiles", target(f.lights.tiles_x, f.lights.tiles_y))

    @classmethod
    def variants(cls):
        return [program(t) for t in TILE_SIZES]

    def record(self, ctx):
        f = ctx.frame
        lp = f.lights
        ubuf = f.uniform("light_tiles", TILES.pack(candidates=lp.num_binned, first=lp.num_directional + lp.num_shadowed_local))
        res = {"u_tiles": ubuf, "t_depth": ctx.texture("depth"), "u_lights": f.light_buffer}
        draw_fullscreen(ctx, program(lp.tile_size), res, ctx.view("light_tiles"), with_frame=True)
