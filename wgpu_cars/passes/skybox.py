"""Skybox pass: the environment cube behind the geometry, into the HDR target."""

from __future__ import annotations

from ..frame import resources as R
from ..frame.data import Sampler, Uniform
from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from ..gpu.uniforms import Struct
from .base import FRAME_GROUP, Pass, draw_fullscreen

SKY = Struct("SkyParams", [("rotation", "vec2f"), ("intensity", "f32")])  # rotation: cos, sin of the angle about +Y


def _sky(ctx) -> bytes:
    return SKY.pack(rotation=ctx.frame.env_rotation, intensity=ctx.frame.env_intensity)


SKY_GROUP = B.BindGroupSpec("skybox", [B.uniform("u_sky", SKY, B.FS, source=Uniform(_sky)),
                                       B.texture("t_env_cube", dim="cube", source=R.ENV_CUBE),
                                       B.sampler("smp_linear", source=Sampler("linear"))])


def program() -> RenderProgram:
    return RenderProgram.create(
        "passes/skybox.wgsl", [FRAME_GROUP, SKY_GROUP], targets=[R.HDR_FORMAT], vs_entry="vs_fullscreen",
        depth_format=R.DEPTH_FORMAT, depth_compare="greater-equal",  # 0 >= stored: only where nothing was drawn (depth still 0)
    )


class SkyboxPass(Pass):
    name = "skybox"
    sections = ("environment",)

    def setup(self, b, f):
        if f.output_mode != "lit":
            b.off(f"debug view {f.debug_view.name}")
        elif not f.settings.environment.visible:
            b.off("environment.visible=false")  # the lighting pass clears to the scene's background instead
        b.read(R.DEPTH)
        b.read(R.ENV_CUBE)
        b.write(R.HDR)

    @classmethod
    def variants(cls):
        return [program()]

    def record(self, ctx):
        draw_fullscreen(ctx, program(), ctx.view(R.HDR), with_frame=True, load=True,
                        depth={"view": ctx.view(R.DEPTH), "depth_read_only": True})
