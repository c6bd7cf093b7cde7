"""Bloom: the original's Gaussian ping-pong, or a mip chain (Jimenez 2014).

* ``bloom.mode=gaussian``: the lighting pass writes pixels brighter than
  ``bloom.threshold`` (luminance) to a second target, ``bright``; then
  ``bloom.iterations`` separable 9-tap Gaussian passes alternate horizontal
  and vertical between two targets. The original ran 10 at full resolution
  (about 500 ms at 720p on lavapipe).
* ``bloom.mode=mips``: ``bloom.levels`` 13-tap downsamples from the HDR image,
  soft threshold and Karis average on the first, then tent upsamples added
  back up the chain. Each level has a quarter of the pixels of the one above,
  so the whole chain costs about as much as two full-resolution passes.
* ``bloom.mode=off``: no bloom pass, no bloom target.

Either way the result is added to the HDR image before tone mapping.

Bloom is a property of the image, not of the internal resolution: with
``render_scale`` s the Gaussian taps are spaced s internal texels apart and the
mip chain gets log2(s) more levels (the tent radius takes the rest), so the
halo has the same size in output pixels at any render scale.
"""

from __future__ import annotations

import math

from ..frame.graph import TextureDesc
from ..gpu import bindings as B
from ..gpu.pipelines import ADDITIVE, RenderProgram
from ..gpu.uniforms import Struct
from .base import Pass, draw_fullscreen

FORMAT = "rgba16float"
# knee: fraction of threshold; radius: tent, texels
BLOOM = Struct("BloomParams", [("threshold", "f32"), ("knee", "f32"), ("radius", "f32")])
BLUR = Struct("BlurParams", [("spacing", "f32")])  # tap spacing in source texels
BLUR_GROUP = B.BindGroupSpec("bloom_blur", [B.uniform("u_blur", BLUR, B.FS), B.texture("t_src"), B.sampler("smp_linear")])
MIPS_GROUP = B.BindGroupSpec("bloom_mips", [B.uniform("u_bloom", BLOOM, B.FS), B.texture("t_src"), B.sampler("smp_linear")])


def chain_levels(levels: int, render_scale: float) -> tuple[int, float]:
    """(levels of the mip chain, tent radius factor) that keep the halo's size in output pixels."""
    extra = math.log2(render_scale)
    n = max(1, levels + int(round(extra)))
    return n, 2.0 ** (extra - round(extra))


def gaussian_targets(resolution: str) -> dict:
    scale = 0.5 if resolution == "half" else 1.0
    return {"bloom_ping": TextureDesc(FORMAT, scale=scale), "bloom": TextureDesc(FORMAT, scale=scale)}


def mip_targets(levels: int) -> dict:
    # level 1 is the output itself: the chain accumulates into it (a separate
    # copy of level 1 cost two half-resolution passes, a third of the chain)
    out = {"bloom": TextureDesc(FORMAT, scale=0.5)}
    out.update({f"bloom_mip_{i}": TextureDesc(FORMAT, scale=0.5 ** i) for i in range(2, levels + 1)})
    return out


def blur_program(horizontal: bool) -> RenderProgram:
    return RenderProgram.create("passes/bloom_blur.wgsl", [None, BLUR_GROUP], constants={"HORIZONTAL": horizontal},
                                targets=[FORMAT], vs_entry="vs_fullscreen")


def down_program(first: bool) -> RenderProgram:
    return RenderProgram.create("passes/bloom_mips.wgsl", [None, MIPS_GROUP], constants={"FIRST": first},
                                targets=[FORMAT], vs_entry="vs_fullscreen", fs_entry="fs_down")


def up_program() -> RenderProgram:
    """Tent upsample, added onto the level above by the blend state."""
    return RenderProgram.create("passes/bloom_mips.wgsl", [None, MIPS_GROUP], targets=[(FORMAT, ADDITIVE)],
                                vs_entry="vs_fullscreen", fs_entry="fs_up")


def strength(s) -> float:
    """What the tone mapper multiplies the bloom target by, for the settings ``s``."""
    b = s.bloom
    if b.mode == "gaussian":
        return b.intensity
    if b.mode == "mips":
        return b.intensity / chain_levels(b.levels, s.render_scale)[0]
    return 0.0


class BloomPass(Pass):
    """Gaussian ping-pong from the lighting pass's bright target, or the mip chain from the HDR image."""

    name = "bloom"
    sections = ("bloom",)

    def setup(self, b, f):
        s = f.settings
        mode = s.bloom.mode
        if mode == "off":
            b.off("bloom.mode=off")
            b.read("hdr")
            b.create("bloom", TextureDesc(FORMAT, scale=0.5))  # declared, never allocated
            return None
        if mode == "gaussian":
            if f.output_mode != "lit":
                b.off(f"debug view {f.debug_view.name}: the lighting pass writes no bright target")
            # in a lighting debug view nobody declares `bright`: reading it made the graph refuse the frame
            b.read("bright" if f.output_mode == "lit" else "hdr")
            for name, desc in gaussian_targets(s.bloom.resolution).items():
                b.create(name, desc)
            spacing = s.render_scale * (0.5 if s.bloom.resolution == "half" else 1.0)
            return ("gaussian", s.bloom.iterations, spacing)
        levels, radius = chain_levels(s.bloom.levels, s.render_scale)
        b.read("hdr")
        for name, desc in mip_targets(levels).items():
            b.create(name, desc)
        return ("mips", levels, BLOOM.pack(threshold=s.bloom.threshold, knee=s.bloom.knee, radius=s.bloom.radius * radius))

    @classmethod
    def variants(cls):
        return [blur_program(h) for h in (False, True)] + [down_program(f) for f in (False, True)] + [up_program()]

    def record(self, ctx):
        mode, count, param = ctx.data
        if mode == "gaussian":
            self._gaussian(ctx, count, param)
        else:
            self._mips(ctx, count, param)

    @staticmethod
    def _gaussian(ctx, iterations: int, spacing: float):
        smp = ctx.frame.samplers["linear"]
        ubuf = ctx.frame.uniform("bloom_blur", BLUR.pack(spacing=spacing))
        ping, pong = ctx.texture("bloom_ping"), ctx.texture("bloom")
        # ping-pong so that the last pass lands in "bloom"
        targets = [pong if (iterations - 1 - i) % 2 == 0 else ping for i in range(iterations)]
        src = ctx.texture("bright")
        for i, dst in enumerate(targets):
            draw_fullscreen(ctx, blur_program(i % 2 == 0), {"u_blur": ubuf, "t_src": src, "smp_linear": smp}, dst.create_view())
            src = dst

    @staticmethod
    def _mips(ctx, levels: int, params: bytes):
        f = ctx.frame
        smp = f.samplers["linear"]
        ubuf = f.uniform("bloom", params)
        src = ctx.texture("hdr")
        mips = [ctx.texture("bloom")] + [ctx.texture(f"bloom_mip_{i}") for i in range(2, levels + 1)]
        for i, dst in enumerate(mips):
            draw_fullscreen(ctx, down_program(i == 0), {"u_bloom": ubuf, "t_src": src, "smp_linear": smp}, dst.create_view())
            src = dst
        # upsample: add the tent-filtered smaller level into each level, smallest first, up to level 1
        for i in range(levels - 1, 0, -1):
            draw_fullscreen(ctx, up_program(), {"u_bloom": ubuf, "t_src": mips[i], "smp_linear": smp}, mips[i - 1].create_view(), load=True)
