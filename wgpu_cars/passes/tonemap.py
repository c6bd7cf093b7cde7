"""Tone mapping + display encoding: HDR (+ bloom) to display-encoded rgba8."""

from __future__ import annotations

from ..frame.graph import TextureDesc
from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from ..gpu.uniforms import Enum, Struct
from .base import Pass, draw_fullscreen
from .bloom import strength as bloom_strength

LDR = TextureDesc("rgba8unorm")
OPERATORS = Enum("TONEMAP", {"exposure": 0, "reinhard": 1, "aces": 2, "agx": 3, "neutral": 4}, doc="tone-mapping operators")
ENCODINGS = Enum("ENCODING", {"srgb": 0, "gamma22": 1}, doc="display encodings")
TONEMAP = Struct("TonemapParams", [("exposure", "f32"), ("bloom_strength", "f32")])


def group(bloom: bool) -> B.BindGroupSpec:
    b = [B.uniform("u_tonemap", TONEMAP, B.FS), B.texture("t_hdr", sample="unfilterable-float")]
    if bloom:
        b += [B.texture("t_bloom"), B.sampler("smp_linear")]
    return B.BindGroupSpec("tonemap" + ("+bloom" if bloom else ""), b)


def program(operator: str, encoding: str, bloom: bool, unlit: bool = False) -> RenderProgram:
    """``unlit``: the frame draws an unlit material, whose pixels (HDR alpha 0, from the lighting pass) keep their colour."""
    return RenderProgram.create("passes/tonemap.wgsl", [None, group(bloom)], flags={"BLOOM": bloom, "UNLIT": unlit},
                                constants={"OPERATOR": OPERATORS[operator], "ENCODING": ENCODINGS[encoding]},
                                targets=[LDR.format], vs_entry="vs_fullscreen")


def draws_unlit(f) -> bool:
    """Whether the G-buffer draws an unlit material this frame (the tone mapper's UNLIT variant; none: no cost)."""
    return any(b.model.has_unlit for b in f.main_draws.batches if b.instance_count)


class TonemapPass(Pass):
    """HDR (plus bloom) to the display image: exposure, operator, encoding."""

    name = "tonemap"
    sections = ("tonemap", "output")

    def setup(self, b, f):
        b.read("hdr")
        b.read("bloom", optional=True)
        b.create("ldr", LDR)
        f.board.ldr = "ldr"
        return draws_unlit(f)

    @classmethod
    def variants(cls):
        return [program(o, e, b, u) for o in OPERATORS for e in ENCODINGS for b in (False, True) for u in (False, True)]

    def record(self, ctx):
        f = ctx.frame
        s = f.settings
        bloom = "bloom" in ctx.present
        prog = program(s.tonemap.operator, s.output.encoding, bloom, bool(ctx.data))
        params = TONEMAP.pack(exposure=s.tonemap.exposure, bloom_strength=bloom_strength(s))
        res = {"u_tonemap": f.uniform("tonemap", params), "t_hdr": ctx.texture("hdr")}
        if bloom:
            res["t_bloom"] = ctx.texture("bloom")
            res["smp_linear"] = f.samplers["linear"]
        draw_fullscreen(ctx, prog, res, ctx.view("ldr"))
