"""Post filters (grayscale, inverse, sharpen), FXAA, and the resolve to output size."""

from __future__ import annotations

from ..frame.graph import TextureDesc
from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from ..gpu.uniforms import Enum, Struct
from .base import Pass, draw_fullscreen
from .lighting import HDR
from .tonemap import LDR

FILTERS = Enum("POST_FILTER", {"grayscale": 1, "inverse": 2, "sharpen": 3}, doc="the original's screen-quad filters")
POST_GROUP = B.BindGroupSpec("post", [B.texture("t_ldr", sample="unfilterable-float")])
FXAA_GROUP = B.BindGroupSpec("fxaa", [B.texture("t_ldr"), B.sampler("smp_linear")])
RESOLVE = Struct("ResolveParams", [("scale", "vec2f"), ("display", "u32")])  # source px per output px; display: an 8-bit display image
RESOLVE_GROUP = B.BindGroupSpec("resolve", [B.uniform("u_resolve", RESOLVE, B.FS), B.texture("t_src"), B.sampler("smp_linear")])


def post_program(name: str) -> RenderProgram:
    return RenderProgram.create("passes/post.wgsl", [None, POST_GROUP], constants={"FILTER": FILTERS[name]}, targets=[LDR.format],
                                vs_entry="vs_fullscreen")


def fxaa_program() -> RenderProgram:
    return RenderProgram.create("passes/fxaa.wgsl", [None, FXAA_GROUP], targets=[LDR.format], vs_entry="vs_fullscreen")


RESOLVE_MODES = Enum("RESOLVE", {"tent": 0, "catmull_rom": 1, "half": 2}, doc="downsample, upsample, exact 2x")


def resolve_program(fmt: str, mode: str) -> RenderProgram:
    return RenderProgram.create("passes/resolve.wgsl", [None, RESOLVE_GROUP], constants={"MODE": RESOLVE_MODES[mode]}, targets=[fmt],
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
        b.create("ldr_post", LDR)
        if not off:
            f.board.ldr = "ldr_post"
        return src

    @classmethod
    def variants(cls):
        return [post_program(n) for n in FILTERS]

    def record(self, ctx):
        draw_fullscreen(ctx, post_program(ctx.frame.settings.post.filter), {"t_ldr": ctx.texture(ctx.data)}, ctx.view("ldr_post"))


class ResolvePass(Pass):
    """Render resolution -> output resolution (SSAA tent downsample, exact 2x, or Catmull-Rom upsample)."""

    name = "resolve"
    sections = ()  # render_scale

    def setup(self, b, f):
        if not f.scaled:
            b.off("render_scale=1")
        src = b.read(f.board.ldr)
        b.create("ldr_out", TextureDesc(LDR.format, size=f.output_size))
        if f.scaled:
            f.board.ldr = "ldr_out"
        return src

    @classmethod
    def variants(cls):
        return [resolve_program(f, m) for f in ("rgba8unorm", "rgba16float") for m in RESOLVE_MODES]

    def record(self, ctx):
        resolve_into(ctx, ctx.data, "ldr_out", LDR.format, self.name)


class ResolveHdrPass(ResolvePass):
    """The linear image at output size, when the frame's output is the HDR image (``render_hdr``)."""

    name = "resolve_hdr"

    def setup(self, b, f):
        if f.output != "hdr":
            b.off("the output is the display image")
        elif not f.scaled:
            b.off("render_scale=1")
        b.read("hdr")
        b.create("hdr_out", TextureDesc(HDR.format, size=f.output_size))
        if f.output == "hdr" and f.scaled:
            f.board.hdr = "hdr_out"
        return "hdr"

    def record(self, ctx):
        resolve_into(ctx, "hdr", "hdr_out", HDR.format, self.name)


def resolve_into(ctx, src_name: str, dst_name: str, fmt: str, label: str) -> None:
    src = ctx.texture(src_name)
    dst = ctx.texture(dst_name)
    sx, sy = src.width / dst.width, src.height / dst.height
    if sx < 1.0:
        mode = "catmull_rom"
    elif src.width == 2 * dst.width and src.height == 2 * dst.height:
        mode = "half"
    else:
        mode = "tent"
    ubuf = ctx.frame.uniform(f"resolve:{label}", RESOLVE.pack(scale=(sx, sy), display=int(fmt == "rgba8unorm")))
    draw_fullscreen(ctx, resolve_program(fmt, mode), {"u_resolve": ubuf, "t_src": src, "smp_linear": ctx.frame.samplers["linear"]},
                    dst.create_view())


class FxaaPass(Pass):
    name = "fxaa"
    sections = ()  # aa

    def setup(self, b, f):
        off = _post_off(b, f, "aa", f.settings.aa)
        src = b.read(f.board.ldr)
        b.create("ldr_aa", TextureDesc(LDR.format, size=f.output_size))
        if not off:
            f.board.ldr = "ldr_aa"
        return src

    @classmethod
    def variants(cls):
        return [fxaa_program()]

    def record(self, ctx):
        res = {"t_ldr": ctx.texture(ctx.data), "smp_linear": ctx.frame.samplers["linear"]}
        draw_fullscreen(ctx, fxaa_program(), res, ctx.view("ldr_aa"))
