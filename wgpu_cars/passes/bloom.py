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

from ..frame import resources as R
from ..frame.data import GIVEN, Sampler, Uniform
from ..frame.graph import TextureDesc
from ..gpu import bindings as B
from ..gpu.pipelines import ADDITIVE, RenderProgram
from ..gpu.uniforms import Struct
from .base import Pass, draw_fullscreen
from .shading import bloom_chain_levels as chain_levels

FORMAT = R.HDR_FORMAT
# knee: fraction of threshold; radius: tent, texels
BLOOM = Struct("BloomParams", [("threshold", "f32"), ("knee", "f32"), ("radius", "f32")])
BLUR = Struct("BlurParams", [("spacing", "f32")])  # tap spacing in source texels


def _blur(ctx) -> bytes:
    return BLUR.pack(spacing=ctx.data[2])


def _bloom(ctx) -> bytes:
    return ctx.data[2]


BLUR_GROUP = B.BindGroupSpec("bloom_blur", [B.uniform("u_blur", BLUR, B.FS, source=Uniform(_blur)), B.texture("t_src", source=GIVEN),
                                            B.sampler("smp_linear", source=Sampler("linear"))])
MIPS_GROUP = B.BindGroupSpec("bloom_mips", [B.uniform("u_bloom", BLOOM, B.FS, source=Uniform(_bloom)), B.texture("t_src", source=GIVEN),
                                            B.sampler("smp_linear", source=Sampler("linear"))])
def gaussian_targets(resolution: str) -> dict:
    scale = 0.5 if resolution == "half" else 1.0
    return {R.BLOOM_PING: TextureDesc(FORMAT, scale=scale), R.BLOOM: TextureDesc(FORMAT, scale=scale)}


def mip_targets(levels: int) -> dict:
    # level 1 is the output itself: the chain accumulates into it (a separate
    # copy of level 1 cost two half-resolution passes, a third of the chain)
    out = {R.BLOOM: TextureDesc(FORMAT, scale=0.5)}
    out.update({R.bloom_mip(i): TextureDesc(FORMAT, scale=0.5 ** i) for i in range(2, levels + 1)})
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


class BloomPass(Pass):
    """Gaussian ping-pong from the lighting pass's bright target, or the mip chain from the HDR image."""

    name = "bloom"
    sections = ("bloom",)

    def setup(self, b, f):
        s = f.settings
        mode = s.bloom.mode
        if mode == "off":
            b.off("bloom.mode=off")
            b.read(R.HDR)
            b.fold(R.BLOOM, "folded away: bloom.mode=off")
            return None
        if mode == "gaussian":
            if f.output_mode != "lit":
                b.off(f"debug view {f.debug_view.name}: the lighting pass writes no bright target")
            # in a lighting debug view nobody writes `bright`: reading it made the graph refuse the frame
            b.read(R.BRIGHT if f.output_mode == "lit" else R.HDR)
            for rid, desc in gaussian_targets(s.bloom.resolution).items():
                b.create(rid, desc)
            spacing = s.render_scale * (0.5 if s.bloom.resolution == "half" else 1.0)
            return ("gaussian", s.bloom.iterations, spacing)
        levels, radius = chain_levels(s.bloom.levels, s.render_scale)
        b.read(R.HDR)
        for rid, desc in mip_targets(levels).items():
            b.create(rid, desc)
        return ("mips", levels, BLOOM.pack(threshold=s.bloom.threshold, knee=s.bloom.knee, radius=s.bloom.radius * radius))

    @classmethod
    def variants(cls):
        return [blur_program(h) for h in (False, True)] + [down_program(f) for f in (False, True)] + [up_program()]

    def record(self, ctx):
        mode, count, _ = ctx.data
        if mode == "gaussian":
            self._gaussian(ctx, count)
        else:
            self._mips(ctx, count)

    @staticmethod
    def _gaussian(ctx, iterations: int):
        ping, pong = ctx.texture(R.BLOOM_PING), ctx.texture(R.BLOOM)
        # ping-pong so that the last pass lands in "bloom"
        targets = [pong if (iterations - 1 - i) % 2 == 0 else ping for i in range(iterations)]
        src = ctx.texture(R.BRIGHT)
        for i, dst in enumerate(targets):
            prog = blur_program(i % 2 == 0)
            draw_fullscreen(ctx, prog, dst.create_view(), bind_group=ctx.bind(prog.groups[1], t_src=src))
            src = dst

    @staticmethod
    def _mips(ctx, levels: int):
        src = ctx.texture(R.HDR)
        mips = [ctx.texture(R.BLOOM)] + [ctx.texture(R.bloom_mip(i)) for i in range(2, levels + 1)]
        for i, dst in enumerate(mips):
            prog = down_program(i == 0)
            draw_fullscreen(ctx, prog, dst.create_view(), bind_group=ctx.bind(prog.groups[1], t_src=src))
            src = dst
        # upsample: add the tent-filtered smaller level into each level, smallest first, up to level 1
        up = up_program()
        for i in range(levels - 1, 0, -1):
            draw_fullscreen(ctx, up, mips[i - 1].create_view(), load=True, bind_group=ctx.bind(up.groups[1], t_src=mips[i]))
