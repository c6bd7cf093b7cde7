"""Post filters (grayscale, inverse, sharpen), FXAA, and the resolve to output size."""

from __future__ import annotations

from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from ..gpu.uniforms import Struct
from .base import Pass, draw_fullscreen
from .tonemap import LDR

FILTERS = {"grayscale": 1, "inverse": 2, "sharpen": 3}
POST_GROUP = B.BindGroupSpec("post", [B.texture("t_ldr", sample="unfilterable-float")])
FXAA_GROUP = B.BindGroupSpec("fxaa", [B.texture("t_ldr"), B.sampler("smp_linear")])
RESOLVE = Struct("ResolveParams", [("scale", "vec4f")])  # source px per output px (x, y), ldr flag, 0
RESOLVE_GROUP = B.BindGroupSpec("resolve", [B.uniform("u_resolve", RESOLVE, B.FS), B.texture("t_src"), B.sampler("smp_linear")])


def post_program(name: str) -> RenderProgram:
    return RenderProgram.create("passes/post.wgsl", [None, POST_GROUP], constants={"FILTER": FILTERS[name]}, targets=[LDR.format], vs_entry="vs_fullscreen")


def fxaa_program() -> RenderProgram:
    return RenderProgram.create("passes/fxaa.wgsl", [None, FXAA_GROUP], targets=[LDR.format], vs_entry="vs_fullscreen")


RESOLVE_MODES = {"tent": 0, "catmull_rom": 1, "half": 2}


def resolve_program(fmt: str, mode: str) -> RenderProgram:
    return RenderProgram.create("passes/resolve.wgsl", [None, RESOLVE_GROUP], constants={"MODE": RESOLVE_MODES[mode]}, targets=[fmt], vs_entry="vs_fullscreen")


class PostFilterPass(Pass):
    name = "post_filter"

    def __init__(self, filter_name: str, src: str, dst: str):
        self.filter = filter_name
        self.reads, self.writes = (src,), (dst,)

    @classmethod
    def variants(cls):
        return [post_program(n) for n in FILTERS]

    def record(self, ctx):
        draw_fullscreen(ctx, post_program(self.filter), {"t_ldr": ctx.texture(self.reads[0])}, ctx.view(self.writes[0]))


class FxaaPass(Pass):
    name = "fxaa"

    def __init__(self, src: str, dst: str):
        self.reads, self.writes = (src,), (dst,)

    @classmethod
    def variants(cls):
        return [fxaa_program()]

    def record(self, ctx):
        res = {"t_ldr": ctx.texture(self.reads[0]), "smp_linear": ctx.frame.samplers["linear"]}
        draw_fullscreen(ctx, fxaa_program(), res, ctx.view(self.writes[0]))


class ResolvePass(Pass):
    """Render resolution -> output resolution (SSAA tent downsample or Catmull-Rom upsample)."""

    name = "resolve"

    def __init__(self, src: str, dst: str, fmt: str, name: str = "resolve"):
        self.name = name
        self.fmt = fmt
        self.reads, self.writes = (src,), (dst,)

    @classmethod
    def variants(cls):
        return [resolve_program(f, m) for f in ("rgba8unorm", "rgba16float") for m in RESOLVE_MODES]

    def record(self, ctx):
        src = ctx.texture(self.reads[0])
        dst = ctx.texture(self.writes[0])
        sx, sy = src.width / dst.width, src.height / dst.height
        if sx < 1.0:
            mode = "catmull_rom"
        elif src.width == 2 * dst.width and src.height == 2 * dst.height:
            mode = "half"
        else:
            mode = "tent"
        ubuf = ctx.frame.uniform(f"resolve:{self.name}", RESOLVE.pack(scale=(sx, sy, 1.0 if self.fmt == "rgba8unorm" else 0.0, 0.0)))
        draw_fullscreen(ctx, resolve_program(self.fmt, mode), {"u_resolve": ubuf, "t_src": src, "smp_linear": ctx.frame.samplers["linear"]}, dst.create_view())
