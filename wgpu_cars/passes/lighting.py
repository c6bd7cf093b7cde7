"""Deferred lighting pass: G-buffer in, linear HDR (rgba16float) out.

Optional inputs pick the shader variant, so a frame without them compiles no
code and declares no binding for them: ``gb_emissive`` (only when something
visible emits).
"""

from __future__ import annotations

from ..frame.graph import TextureDesc
from ..frame.lights import LIGHT_BLOCK
from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from ..gpu.uniforms import Struct
from .base import FRAME_GROUP, Pass, color_attachment

HDR = TextureDesc("rgba16float")
MODELS = {"pbr": 0, "blinn_phong": 1}
OUTPUT_MODES = {"lit": 0, "direct": 1, "light_count": 2}

LIGHTING = Struct(
    "LightingParams",
    [
        ("counts", "vec4u"),  # lights, directional lights, tiles in x, tile size
        ("tiles", "vec4u"),  # tiles in x, tiles in y, 0, 0
        ("ambient", "vec4f"),  # constant ambient radiance (no IBL)
    ],
)


def group(emissive: bool) -> B.BindGroupSpec:
    b = [
        B.uniform("u_lighting", LIGHTING, B.FS),
        B.texture("t_depth", sample="depth"),
        B.texture("t_gb_normal", sample="unfilterable-float"),
        B.texture("t_gb_albedo", sample="unfilterable-float"),
        B.texture("t_gb_arm", sample="unfilterable-float"),
    ]
    if emissive:
        b.append(B.texture("t_gb_emissive", sample="unfilterable-float"))
    b += [B.uniform("u_lights", LIGHT_BLOCK, B.FS), B.storage("sb_tiles", "array<u32>")]
    return B.BindGroupSpec("lighting" + ("+emissive" if emissive else ""), b)


def program(model: str, emissive: bool, output_mode: str = "lit") -> RenderProgram:
    return RenderProgram.create(
        "passes/lighting.wgsl",
        [FRAME_GROUP, group(emissive)],
        flags={"EMISSIVE": emissive},
        constants={"LIGHTING_MODEL": MODELS[model], "OUTPUT_MODE": OUTPUT_MODES[output_mode]},
        targets=[HDR.format],
        depth_format="depth32float",
        depth_compare="less",  # z = 0 triangle passes only over geometry (depth > 0)
        vs_entry="vs_fullscreen",
    )


class LightingPass(Pass):
    name = "lighting"

    def __init__(self, model: str, emissive: bool, output_mode: str = "lit"):
        self.model = model
        self.emissive = emissive
        self.output_mode = output_mode
        self.reads = ("depth", "gb_normal", "gb_albedo", "gb_arm", "scene_lights")
        self.optional = ("gb_emissive",) if emissive else ()
        self.writes = ("hdr",)

    @classmethod
    def variants(cls):
        return [program(m, e, o) for m in MODELS for e in (False, True) for o in OUTPUT_MODES]

    def record(self, ctx):
        frame = ctx.frame
        emissive = self.emissive and "gb_emissive" in ctx.present
        prog = program(self.model, emissive, self.output_mode)
        lp = frame.lights
        ubuf = frame.uniform("lighting", LIGHTING.pack(
            counts=(len(lp.lights), lp.num_directional, lp.tiles_x, lp.tile_size),
            tiles=(lp.tiles_x, lp.tiles_y, 0, 0),
            ambient=(*frame.ambient, 0.0),
        ))
        res = {
            "u_lighting": ubuf,
            "t_depth": ctx.texture("depth"),
            "t_gb_normal": ctx.texture("gb_normal"),
            "t_gb_albedo": ctx.texture("gb_albedo"),
            "t_gb_arm": ctx.texture("gb_arm"),
            "u_lights": frame.light_buffer,
            "sb_tiles": frame.tile_buffer,
        }
        if emissive:
            res["t_gb_emissive"] = ctx.texture("gb_emissive")
        bg = frame.bind_groups.get(prog.groups[1], res)
        rp = ctx.begin_render_pass(
            color_attachments=[color_attachment(ctx.view("hdr"), (*frame.background, 1.0))],
            depth_stencil_attachment={"view": ctx.view("depth"), "depth_read_only": True},
        )
        rp.set_pipeline(prog.pipeline(ctx.device))
        rp.set_bind_group(0, ctx.frame_group)
        rp.set_bind_group(1, bg)
        rp.draw(3)
        rp.end()
