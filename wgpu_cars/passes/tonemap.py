"""Tone mapping + display encoding: HDR (+ bloom) to display-encoded rgba8."""

from __future__ import annotations

from ..frame import resources as R
from ..frame.data import Sampler, Uniform
from ..frame.graph import TextureDesc
from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from ..gpu.uniforms import Struct
from ..vocab import ENCODING, TONEMAP
from .base import Pass, draw_fullscreen
from .shading import bloom_strength

LDR = TextureDesc(R.LDR_FORMAT)
TONEMAP_PARAMS = Struct("TonemapParams", [("exposure", "f32"), ("bloom_strength", "f32")])


def _params(ctx) -> bytes:
    s = ctx.frame.settings
    return TONEMAP_PARAMS.pack(exposure=s.tonemap.exposure, bloom_strength=bloom_strength(s))


def group(bloom: bool) -> B.BindGroupSpec:
    b = [B.uniform("u_tonemap", TONEMAP_PARAMS, B.FS, source=Uniform(_params)),
         B.texture("t_hdr", sample="unfilterable-float", source=R.HDR)]
    if bloom:
        b += [B.texture("t_bloom", source=R.BLOOM), B.sampler("smp_linear", source=Sampler("linear"))]
    return B.BindGroupSpec("tonemap" + ("+bloom" if bloom else ""), b)


def program(operator: str, encoding: str, bloom: bool, unlit: bool = False) -> RenderProgram:
    """``unlit``: the frame draws an unlit material, whose pixels (HDR alpha 0, from the lighting pass) keep their colour."""
    return RenderProgram.create("passes/tonemap.wgsl", [None, group(bloom)], flags={"BLOOM": bloom, "UNLIT": unlit},
                                constants={"OPERATOR": TONEMAP[operator], "ENCODING": ENCODING[encoding]},
                                targets=[LDR.format], vs_entry="vs_fullscreen")


def draws_unlit(f) -> bool:
    """Whether the G-buffer draws an unlit material this frame (the tone mapper's UNLIT variant; none: no cost)."""
    return any(b.model.has_unlit for b in f.main_draws.batches if b.instance_count)


class TonemapPass(Pass):
    """HDR (plus bloom) to the display image: exposure, operator, encoding."""

    name = "tonemap"
    sections = ("tonemap", "output")

    def setup(self, b, f):
        b.read(R.HDR)
        b.read(R.BLOOM, optional=True)
        b.create(R.LDR, LDR)
        f.board.ldr = R.LDR
        return draws_unlit(f)

    @classmethod
    def variants(cls):
        return [program(o, e, b, u) for o in TONEMAP for e in ENCODING for b in (False, True) for u in (False, True)]

    def record(self, ctx):
        s = ctx.frame.settings
        prog = program(s.tonemap.operator, s.output.encoding, ctx.has(R.BLOOM), bool(ctx.data))
        draw_fullscreen(ctx, prog, ctx.view(R.LDR))
