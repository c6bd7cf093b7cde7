"""The debug view pass: one internal buffer as the image (``--debug-view NAME``); the views are frame/views.py."""

from __future__ import annotations

from ..frame import resources as R
from ..frame.data import GIVEN, Sampler
from ..frame.graph import TextureDesc
from ..frame.views import View, input_kind, names, resolve
from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from .base import FRAME_GROUP, Pass, draw_fullscreen

LDR = TextureDesc(R.LDR_FORMAT)
__all__ = ["DebugViewPass", "View", "names", "resolve"]


def group(kind: str) -> B.BindGroupSpec:
    """``kind``: how the view's input is bound (frame/views.input_kind); the input itself is given at the draw."""
    b = [B.texture("t_depth", sample="depth", source=R.DEPTH)]
    if kind == "texture":
        b.append(B.texture("t_input", sample="unfilterable-float", source=GIVEN))
    elif kind == "shadow_map":
        b.append(B.texture("t_shadow_map", dim="2d-array", sample="depth", source=GIVEN))
    elif kind == "cube":
        b += [B.texture("t_cube", dim="cube", source=GIVEN), B.sampler("smp_linear", source=Sampler("linear"))]
    return B.BindGroupSpec(f"debug+{kind}", b)


def program(view_index: int, kind: str, lod: float = 0.0) -> RenderProgram:
    return RenderProgram.create("passes/debug.wgsl", [FRAME_GROUP, group(kind)],
                                flags={"INPUT": kind == "texture", "SHADOW_MAP": kind == "shadow_map", "CUBE": kind == "cube"},
                                constants={"VIEW": view_index, "LOD": lod}, targets=[LDR.format], vs_entry="vs_fullscreen")


class DebugViewPass(Pass):
    """One internal buffer as the image (``--debug-view NAME``), in place of the post-processed frame."""

    name = "debug_view"

    def setup(self, b, f):
        view = f.debug_view
        if view is None:
            b.off("no debug view requested")
            b.create(R.DEBUG_OUT, LDR)
            return None
        b.read(R.DEPTH)
        if view.name.startswith("bloom_mip_") and f.settings.bloom.mode != "mips":
            b.off(f"bloom.mode is not mips (it is {f.settings.bloom.mode}): only the mip chain has levels")
        elif view.input and not b.graph.knows(view.input):
            b.off(f"no pass declares {view.input} with these settings")
        elif view.input:
            b.read(view.input)
        b.create(R.DEBUG_OUT, LDR)
        f.board.ldr = R.DEBUG_OUT
        return view

    @classmethod
    def variants(cls):
        return [program(v.index, input_kind(v.input), v.lod) for v in (resolve(n) for n in names())]

    def record(self, ctx):
        view: View = ctx.data
        kind = input_kind(view.input)
        given = {}
        if kind != "none":
            given = {{"texture": "t_input", "shadow_map": "t_shadow_map", "cube": "t_cube"}[kind]: ctx.texture(view.input)}
        prog = program(view.index, kind, view.lod)
        draw_fullscreen(ctx, prog, ctx.view(R.DEBUG_OUT), with_frame=True, bind_group=ctx.bind(prog.groups[1], **given))
