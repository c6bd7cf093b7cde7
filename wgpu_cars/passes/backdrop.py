"""The backdrop: a copy of the lit HDR image before the transparent pass, with a full mip chain.

What transmissive surfaces (KHR_materials_transmission) see through them: the transparent pass reads it at the
point where the refracted ray leaves the surface's volume, at a mip chosen by roughness and ior (three.js's
``transmissionSamplerMap``, there a fixed 1024^2 target; here the render size, so the blur is the same fraction
of the frame at any size). It holds the opaque frame and the sky (both are drawn before it), not the transparent
surfaces: what is seen through a transmissive surface is what the extension asks at least.

Runs only when a transmissive material is in view (``transparency.mode=blend``, the lit image); otherwise it is
culled with its reason and nothing reads or allocates it. Mip 0 is a copy of the HDR target; each level after is
the 2x2 box average of the one above (``passes/mipgen.wgsl``, as the material maps' mips).
"""

from __future__ import annotations

from ..frame import resources as R
from ..frame.data import GIVEN, Sampler
from ..frame.graph import TextureDesc
from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from ..gpu.textures import mip_count
from ..materials import forward
from ..vocab import LAYER
from .base import Pass, draw_fullscreen

MIP_GROUP = B.BindGroupSpec("backdrop_mips", [B.texture("t_src", source=GIVEN), B.sampler("smp_linear", source=Sampler("linear"))])


def mip_program() -> RenderProgram:
    return RenderProgram.create("passes/mipgen.wgsl", [MIP_GROUP], targets=[R.HDR_FORMAT], vs_entry="vs_fullscreen")


def backdrop_desc(render_size) -> TextureDesc:
    w, h = render_size
    return TextureDesc(R.HDR_FORMAT, mips=mip_count(int(w), int(h)), usage=("render", "sampled", "copy_dst"))


def transmissive(model) -> bool:
    """Whether a sub-mesh of ``model`` has a transmissive material (drawn by the transparent pass)."""
    return any(model.materials[sm.material].layers & LAYER["transmission"] and forward(model.materials[sm.material])
               for sm in model.submeshes)


class BackdropPass(Pass):
    name = "backdrop"
    sections = ("transparency",)

    def __init__(self):
        self._transmissive: dict = {}  # (model uid, version) -> whether it has a transmissive material

    def _has(self, model) -> bool:
        key = (model.uid, model.version)
        got = self._transmissive.get(key)
        if got is None:
            got = self._transmissive[key] = transmissive(model)
        return got

    def setup(self, b, f):
        if f.settings.transparency.mode != "blend":
            b.off("transparency.mode=dither: transmissive materials are drawn as screen-door dither in the G-buffer")
        elif f.output_mode != "lit":
            b.off(f"debug view {f.debug_view.name}")
        elif not any(bt.instance_count and self._has(bt.model) for bt in f.main_draws.batches):
            b.off("nothing transmissive in view")
        b.read(R.HDR)
        b.create(R.BACKDROP, backdrop_desc(f.render_size))
        return None

    @classmethod
    def variants(cls):
        return [mip_program()]

    def record(self, ctx):
        src, dst = ctx.texture(R.HDR), ctx.texture(R.BACKDROP)
        w, h = src.size[0], src.size[1]
        ctx.encoder.copy_texture_to_texture({"texture": src, "mip_level": 0, "origin": (0, 0, 0)},
                                            {"texture": dst, "mip_level": 0, "origin": (0, 0, 0)}, (w, h, 1))
        prog = mip_program()
        views = ctx.frame.bind_groups
        for level in range(1, dst.mip_level_count):
            above = views.view(dst, base_mip_level=level - 1, mip_level_count=1)
            target = views.view(dst, base_mip_level=level, mip_level_count=1)
            draw_fullscreen(ctx, prog, target, group=0, bind_group=ctx.bind(MIP_GROUP, t_src=above))
        ctx.stats["mips"] = dst.mip_level_count
