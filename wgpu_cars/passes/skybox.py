"""Skybox pass: the environment cube behind the geometry, into the HDR target."""

from __future__ import annotations

from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from ..gpu.uniforms import Struct
from .base import FRAME_GROUP, Pass, draw_fullscreen
from .lighting import HDR

SKY = Struct("SkyParams", [("rotation", "vec2f"), ("intensity", "f32")])  # rotation: cos, sin of the angle about +Y
SKY_GROUP = B.BindGroupSpec("skybox", [B.uniform("u_sky", SKY, B.FS), B.texture("t_env_cube", dim="cube"), B.sampler("smp_linear")])


def program() -> RenderProgram:
    return RenderProgram.create(
        "passes/skybox.wgsl", [FRAME_GROUP, SKY_GROUP], targets=[HDR.format], vs_entry="vs_fullscreen",
        depth_format="depth32float", depth_compare="greater-equal",  # 0 >= stored: only where nothing was drawn (depth still 0)
    )


class SkyboxPass(Pass):
    name = "skybox"
    sections = ("environment",)

    def setup(self, b, f):
        if f.output_mode != "lit":
            b.off(f"debug view {f.debug_view.name}")
        b.read("depth")
        b.read("env_cube")
        b.write("hdr")

    @classmethod
    def variants(cls):
        return [program()]

    def record(self, ctx):
        f = ctx.frame
        ubuf = f.uniform("sky", SKY.pack(rotation=f.env_rotation, intensity=f.env_intensity))
        res = {"u_sky": ubuf, "t_env_cube": f.bind_groups.view(ctx.texture("env_cube"), dimension="cube"),
               "smp_linear": f.samplers["linear"]}
        draw_fullscreen(ctx, program(), res, ctx.view("hdr"), with_frame=True, load=True,
                        depth={"view": ctx.view("depth"), "depth_read_only": True})
