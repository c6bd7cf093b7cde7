"""Debug views: a G-buffer target, the depth, an HDR buffer, a shadow map, an IBL map or a bloom level as an image.

Names with a number select a level: ``prefilter_mip0`` .. ``prefilter_mipN``
(roughness 0 .. 1) and ``bloom_mip_1`` .. ``bloom_mip_N``. Cube maps are shown
unwrapped as an equirectangular panorama.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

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
    "irradiance": (13, "ibl_irradiance"),
    "brdf_lut": (14, "brdf_lut"),
    "bloom": (6, "bloom"),
}
CUBES = {"ibl_irradiance", "ibl_prefilter"}


# debug views that the lighting pass renders itself (its OUTPUT_MODE), shown through the display chain
LIGHTING_MODES = {"lighting_direct": "direct", "light_count": "light_count", "shadow_factor": "shadow_factor", "cascades": "cascades"}


@dataclass(frozen=True)
class View:
    name: str
    index: int  # the shader's VIEW constant
    input: str | None  # resource shown
    lod: float = 0.0  # mip level, for cube maps

    @property
    def lighting_mode(self) -> str:
        return LIGHTING_MODES.get(self.name, "lit")


def resolve(name: str, prefilter_mips: int = 6, bloom_levels: int = 6) -> View:
    """The view for a debug-view name; numbered names pick a mip or a bloom level."""
    if name in VIEWS:
        return View(name, *VIEWS[name])
    m = re.fullmatch(r"prefilter_mip(\d+)", name)
    if m and int(m.group(1)) < prefilter_mips:
        return View(name, 13, "ibl_prefilter", float(m.group(1)))
    m = re.fullmatch(r"bloom_mip_(\d+)", name)
    if m and 1 <= int(m.group(1)) <= bloom_levels:
        level = int(m.group(1))
        # level 1 is the accumulated chain, the bloom that is added to the image
        return View(name, 6, "bloom" if level == 1 else f"bloom_mip_{level}")
    raise KeyError(name)


def names(prefilter_mips: int = 6, bloom_levels: int = 6) -> list[str]:
    return list(VIEWS) + [f"prefilter_mip{i}" for i in range(prefilter_mips)] + [f"bloom_mip_{i}" for i in range(1, bloom_levels + 1)]


def input_kind(resource: str | None) -> str:
    if resource is None:
        return "none"
    if resource == "shadow_dir_map":
        return "shadow_map"
    return "cube" if resource in CUBES else "texture"


def group(kind: str) -> B.BindGroupSpec:
    b = [B.texture("t_depth", sample="depth")]
    if kind == "texture":
        b.append(B.texture("t_input", sample="unfilterable-float"))
    elif kind == "shadow_map":
        b.append(B.texture("t_shadow_map", dim="2d-array", sample="depth"))
    elif kind == "cube":
        b += [B.texture("t_cube", dim="cube"), B.sampler("smp_linear")]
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
            b.create("debug_out", LDR)
            return None
        b.read("depth")
        if view.name.startswith("bloom_mip_") and f.settings.bloom.mode != "mips":
            b.off(f"bloom.mode is not mips (it is {f.settings.bloom.mode}): only the mip chain has levels")
        elif view.input and not b.graph.knows(view.input):
            b.off(f"no pass declares {view.input} with these settings")
        else:
            b.read(view.input) if view.input else None
        b.create("debug_out", LDR)
        f.board.ldr = "debug_out"
        return view

    @classmethod
    def variants(cls):
        return [program(v.index, input_kind(v.input), v.lod) for v in (resolve(n) for n in names())]

    def record(self, ctx):
        view = ctx.data
        kind = input_kind(view.input)
        res = {"t_depth": ctx.texture("depth")}
        if kind == "texture":
            res["t_input"] = ctx.texture(view.input)
        elif kind == "shadow_map":
            res["t_shadow_map"] = ctx.frame.bind_groups.view(ctx.texture(view.input), dimension="2d-array")
        elif kind == "cube":
            res["t_cube"] = ctx.frame.bind_groups.view(ctx.texture(view.input), dimension="cube")
            res["smp_linear"] = ctx.frame.samplers["linear"]
        draw_fullscreen(ctx, program(view.index, kind, view.lod), res, ctx.view("debug_out"), with_frame=True)
