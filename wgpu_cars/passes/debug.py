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
    "shadow_factor": (9, "hdr"),
    "cascades": (10, "hdr"),
    "shadow_map": (11, "shadow_dir_map"),
    "ssao_raw": (12, "ssao_raw"),
    "ssao": (12, "ssao"),
}


def input_kind(resource: str | None) -> str:
    if resource is None:
        return "none"
    return "shadow_map" if resource == "shadow_dir_map" else "texture"


def group(kind: str) -> B.BindGroupSpec:
    b = [B.texture("t_depth", sample="depth")]
    if kind == "texture":
        b.append(B.texture("t_input", sample="unfilterable-float"))
    elif kind == "shadow_map":
        b.append(B.texture("t_shadow_map", dim="2d-array", sample="depth"))
    return B.BindGroupSpec(f"debug+{kind}", b)


def program(view_index: int, kind: str) -> RenderProgram:
    return RenderProgram.create("passes/debug.wgsl", [FRAME_GROUP, group(kind)], flags={"INPUT": kind == "texture", "SHADOW_MAP": kind == "shadow_map"},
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
        return [program(i, input_kind(inp)) for i, inp in VIEWS.values()]

    def record(self, ctx):
        kind = input_kind(self.input)
        res = {"t_depth": ctx.texture("depth")}
        if kind == "texture":
            res["t_input"] = ctx.texture(self.input)
        elif kind == "shadow_map":
            res["t_shadow_map"] = ctx.frame.bind_groups.view(ctx.texture(self.input), dimension="2d-array")
        draw_fullscreen(ctx, program(self.index, kind), res, ctx.view(self.writes[0]), with_frame=True)
