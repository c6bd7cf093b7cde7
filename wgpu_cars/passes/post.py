"""Post filters (grayscale, inverse, sharpen), FXAA, and the resolve to output size.

Each reads the blackboard's current display image (``frame.board.ldr``: whichever pass before it ran last)
and, when it runs, replaces it with its own target.
"""

from __future__ import annotations

from ..frame import resources as R
from ..frame.data import GIVEN, Sampler, Uniform
from ..frame.graph import TextureDesc
from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from ..gpu.uniforms import Struct
from ..vocab import POST_FILTER, RESOLVE
from .base import Pass, draw_fullscreen

LDR = TextureDesc(R.LDR_FORMAT)
POST_GROUP = B.BindGroupSpec("post", [B.texture("t_ldr", sample="unfilterable-float", source=GIVEN)])
FXAA_GROUP = B.BindGroupSpec("fxaa", [B.texture("t_ldr", source=GIVEN), B.sampler("smp_linear", source=Sampler("linear"))])
RESOLVE_PARAMS = Struct("ResolveParams", [("scale", "vec2f"), ("display", "u32")])  # source px per output px; display: an 8-bit image


def _resolve_params(ctx) -> bytes:
    src, dst, fmt = ctx.data
    a, b = ctx.texture(src), ctx.texture(dst)
    return RESOLVE_PARAMS.pack(scale=(a.width / b.width, a.height / b.height), display=int(fmt == R.LDR_FORMAT))


RESOLVE_GROUP = B.BindGroupSpec("resolve", [B.uniform("u_resolve", RESOLVE_PARAMS, B.FS, source=Uniform(_resolve_params)),
                                            B.texture("t_src", source=GIVEN), B.sampler("smp_linear", source=Sampler("linear"))])


def post_program(name: str) -> RenderProgram:
    return RenderProgram.create("passes/post.wgsl", [None, POST_GROUP], constants={"FILTER": POST_FILTER[name]}, targets=[LDR.format],
                                vs_entry="vs_fullscreen")


def fxaa_program() -> RenderProgram:
    return RenderProgram.create("passes/fxaa.wgsl", [None, FXAA_GROUP], targets=[LDR.format], vs_entry="vs_fullscreen")


def resolve_program(fmt: str, mode: str) -> RenderProgram:
    return RenderProgram.create("passes/resolve.wgsl", [None, RESOLVE_GROUP], constants={"MODE": RESOLVE[mode]}, targets=[fmt],
                                vs_entry="vs_fullscreen")


def _post_off(b, f, key: str, value) -> bool:
    """Post passes do not run over a debug view, nor when their setting is off."""
    if f.debug_view is not None:
        b.off(f"debug view {f.debug_view.name}")
        return True
    if value in ("none", False):
        b.off(f"{key}={value}")
        return True
    return False


class PostFilterPass(Pass):
    """The original's screen-quad filters on the tone-mapped image: grayscale, inverse, sharpen."""

    name = "post_filter"
    sections = ("post",)

    def setup(self, b, f):
        off = _post_off(b, f, "post.filter", f.settings.post.filter)
        src = b.read(f.board.ldr)
        b.create(R.LDR_POST, LDR)
        if not off:
            f.board.ldr = R.LDR_POST
        return src

    @classmethod
    def variants(cls):
        return [post_program(n) for n in POST_FILTER]

    def record(self, ctx):
        prog = post_program(ctx.frame.settings.post.filter)
        draw_fullscreen(ctx, prog, ctx.view(R.LDR_POST), bind_group=ctx.bind(prog.groups[1], t_ldr=ctx.texture(ctx.data)))


class ResolvePass(Pass):
    """Render resolution -> output resolution (SSAA tent downsample, exact 2x, or Catmull-Rom upsample)."""

    name = "resolve"
    sections = ()  # render_scale

    def setup(self, b, f):
        if not f.scaled:
            b.off("render_scale=1")
        src = b.read(f.board.ldr)
        b.create(R.LDR_OUT, TextureDesc(LDR.format, size=f.output_size))
        if f.scaled:
            f.board.ldr = R.LDR_OUT
        return (src, R.LDR_OUT, LDR.format)

    @classmethod
    def variants(cls):
        return [resolve_program(f, m) for f in (R.LDR_FORMAT, R.HDR_FORMAT) for m in RESOLVE]

    def record(self, ctx):
        resolve_into(ctx, *ctx.data)


class ResolveHdrPass(ResolvePass):
    """The linear image at output size, when the frame's output is the HDR image (``render_hdr``)."""

    name = "resolve_hdr"

    def setup(self, b, f):
        if f.output != "hdr":
            b.off("the output is the display image")
        elif not f.scaled:
            b.off("render_scale=1")
        b.read(R.HDR)
        b.create(R.HDR_OUT, TextureDesc(R.HDR_FORMAT, size=f.output_size))
        if f.output == "hdr" and f.scaled:
            f.board.hdr = R.HDR_OUT
        return (R.HDR, R.HDR_OUT, R.HDR_FORMAT)


def resolve_into(ctx, src_id: R.ResourceId, dst_id: R.ResourceId, fmt: str) -> None:
    src = ctx.texture(src_id)
    dst = ctx.texture(dst_id)
    sx = src.width / dst.width
    if sx < 1.0:
        mode = "catmull_rom"
    elif src.width == 2 * dst.width and src.height == 2 * dst.height:
        mode = "half"
    else:
        mode = "tent"
    prog = resolve_program(fmt, mode)
    draw_fullscreen(ctx, prog, dst.create_view(), bind_group=ctx.bind(prog.groups[1], t_src=src))


class FxaaPass(Pass):
    name = "fxaa"
    sections = ()  # aa

    def setup(self, b, f):
        off = _post_off(b, f, "aa", f.settings.aa)
        src = b.read(f.board.ldr)
        b.create(R.LDR_AA, TextureDesc(LDR.format, size=f.output_size))
        if not off:
            f.board.ldr = R.LDR_AA
        return src

    @classmethod
    def variants(cls):
        return [fxaa_program()]

    def record(self, ctx):
        draw_fullscreen(ctx, fxaa_program(), ctx.view(R.LDR_AA), bind_group=ctx.bind(FXAA_GROUP, t_ldr=ctx.texture(ctx.data)))
