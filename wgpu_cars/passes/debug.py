"""Debug views: a G-buffer target, the depth, or an HDR buffer as an image."""

from __future__ import annotations

from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from .base import FRAME_GROUP, Pass, draw_fullscreen
from .tonemap import LDR

# debug view name -> (shader VIEW index, input resource or None)
VIEWS = {
    "normal": (0, "gb_normal"),
    "albedo": (1, "gb_albedo"),
    "arm": (2, "gb_arm"),
    "emissive": (3, "gb_emissive"),
    "depth": (4, None),
    "position": (5, None),
    "lighting_direct": (6, "hdr"),
    "hdr_luminance": (7, "hdr"),
    "light_count": (8, "hdr"),
}


def group(has_input: bool) -> B.BindGroupSpec:
    b = [B.texture("t_depth", sample="depth")]
    if has_input:
        b.append(B.texture("t_input", sample="unfilterable-float"))
    return B.BindGroupSpec("debug" + ("+input" if has_input else ""), b)


def program(view_index: int, has_input: bool) -> RenderProgram:
    return RenderProgram.create("passes/debug.wgsl", [FRAME_GROUP, group(has_input)], flags={"INPUT": has_input},
                                constants={"VIEW": view_index}, targets=[LDR.format], vs_entry="vs_fullscreen")


class DebugViewPass(Pass):
    name = "debug_view"

    def __init__(self, view: str, dst: str = "debug_out"):
        self.view_name = view
        self.index, self.input = VIEWS[view]
        self.reads = ("depth",) + ((self.input,) if self.input else ())
        self.writes = (dst,)

    @classmethod
    def variants(cls):
        return [program(i, inp is not None) for i, inp in VIEWS.values()]

    def record(self, ctx):
        res = {"t_depth": ctx.texture("depth")}
        if self.input:
            res["t_input"] = ctx.texture(self.input)
        draw_fullscreen(ctx, program(self.index, self.input is not None), res, ctx.view(self.writes[0]), with_frame=True)
