"""G-buffer pass: the original's geometry pass into MRT targets.

Targets (formats chosen for lavapipe's fill rate and for precision):

=============  ==================  ==========================================
resource       format              content
=============  ==================  ==========================================
depth          depth32float        reversed Z; positions are rebuilt from it
gb_normal      rgba16float         world-space shading normal
gb_albedo      rgba8unorm-srgb     base colour (linear in, sRGB-encoded store)
gb_arm         rgba8unorm          AO, roughness, metallic (the original's ARM)
gb_emissive    rgba16float         emission x strength (only when something emits)
=============  ==================  ==========================================

The original's fp16 position target is replaced by depth reconstruction:
fp16 keeps 11 bits of mantissa, so 100 m from the origin a position is only
good to 3 cm, and 10 km out to 4 m; reconstruction from reversed-Z float32
depth with camera-relative matrices does not depend on the distance to the
origin (see docs/techniques.md, "G-buffer").
"""

from __future__ import annotations

from ..frame import resources as R
from ..frame.graph import TextureDesc
from ..gpu import vertex
from ..gpu.deform import STATIC, Deformation
from ..gpu.pipelines import RenderProgram
from ..materials import MATERIAL_GROUP
from ..vocab import CULL_FACE
from .base import FRAME_GROUP, Pass, color_attachment

TARGETS = {
    R.DEPTH: TextureDesc(R.DEPTH_FORMAT),
    R.GB_NORMAL: TextureDesc("rgba16float"),
    R.GB_ALBEDO: TextureDesc("rgba8unorm-srgb"),
    R.GB_ARM: TextureDesc("rgba8unorm"),
    R.GB_EMISSIVE: TextureDesc("rgba16float"),
}


def program(emissive: bool, cull: str, specular_aa: bool, maps: int = 0, alpha_mode: int = 0, extras: bool = False,
            front_face: str = "ccw", deform: Deformation = STATIC) -> RenderProgram:
    """``maps`` and ``alpha_mode`` are the material permutation (pipeline constants MAPS, ALPHA_MODE); ``extras``:
    the model has the second vertex stream (vertex colours, second UV set); ``cull``: "none" for double-sided materials;
    ``front_face``: "cw" for mirrored instances (``Batch.mirrored``); ``deform``: a skinned or morphed part's variant
    (gpu/deform.py: the skin stream and group 3), STATIC for everything else."""
    targets = [TARGETS[R.GB_NORMAL].format, TARGETS[R.GB_ALBEDO].format, TARGETS[R.GB_ARM].format]
    if emissive:
        targets.append(TARGETS[R.GB_EMISSIVE].format)
    return RenderProgram.create(
        "passes/gbuffer.wgsl",
        deform.groups([FRAME_GROUP, None, MATERIAL_GROUP]),
        flags={"EMISSIVE": emissive, "VERTEX_EXTRAS": extras, **deform.flags()},
        constants={"SPECULAR_AA": specular_aa, "MAPS": maps, "ALPHA_MODE": alpha_mode},
        targets=targets,
        depth_format=R.DEPTH_FORMAT,
        depth_write=True,
        depth_compare="greater",
        cull_mode=cull,
        front_face=front_face,
        vertex_buffers=vertex.layouts(extras=extras, skin=deform.skin),
        prelude=vertex.wgsl(extras=extras, skin=deform.skin),
        fs_entry="fs_main",
    )


def opaque_in_gbuffer(features, transparency_mode: str) -> bool:
    """Whether the G-buffer draws a material: all but blended ones under ``transparency.mode=blend``
    (the transparent pass draws those)."""
    return not (features.blend and transparency_mode == "blend")


class GBufferPass(Pass):
    name = "gbuffer"
    sections = ("culling", "lighting", "transparency")  # face culling; lighting.specular_aa widens roughness here

    def setup(self, b, f):
        b.read(R.SCENE_GEOMETRY)
        for rid in (R.DEPTH, R.GB_NORMAL, R.GB_ALBEDO, R.GB_ARM):
            b.create(rid, TARGETS[rid])
        emissive = any(bt.model.emits for bt in f.main_draws.batches) or (f.debug_view is not None and f.debug_view.name == "emissive")
        if emissive:
            b.create(R.GB_EMISSIVE, TARGETS[R.GB_EMISSIVE])
        else:
            why = "folded away: no emissive material in view, so the G-buffer writes no emissive target"
            b.fold(R.GB_EMISSIVE, why)
            b.note(R.GB_EMISSIVE, why)
        return emissive

    @classmethod
    def variants(cls):
        # every structural flag and pipeline-state combination, the material
        # permutations at their extremes (no maps / all maps / packed ARM) per alpha mode, with and without
        # the second vertex stream
        out = [program(e, c, s, extras=x) for e in (False, True) for c in CULL_FACE for s in (False, True) for x in (False, True)]
        out += [program(e, "back", True, maps, a, x) for e in (False, True) for maps in (0, 255, 511, 128 | 64 | 7, 256 | 64 | 7)
                for a in (0, 1, 2) for x in (False, True)]
        out += [program(e, c, True, front_face="cw") for e in (False, True) for c in CULL_FACE]  # mirrored instances
        # skins and morph targets: every deformed variant, with and without the extras, plain and with every map
        out += [program(e, "back", True, maps, a, x, deform=d) for d in Deformation.all() for e in (False, True) for x in (False, True)
                for maps, a in ((0, 0), (511, 1))]
        return out

    def record(self, ctx):
        dev = ctx.device
        frame = ctx.frame
        emissive = ctx.data
        s = frame.settings
        cull, specular_aa, mode = s.culling.face, s.lighting.specular_aa, s.transparency.mode
        colors = [color_attachment(ctx.view(R.GB_NORMAL), (0, 0, 1, 0)), color_attachment(ctx.view(R.GB_ALBEDO)),
                  color_attachment(ctx.view(R.GB_ARM), (1, 1, 0, 0))]
        if emissive:
            colors.append(color_attachment(ctx.view(R.GB_EMISSIVE)))
        rp = ctx.begin_render_pass(
            color_attachments=colors,
            depth_stencil_attachment={"view": ctx.view(R.DEPTH), "depth_clear_value": 0.0, "depth_load_op": "clear",
                                      "depth_store_op": "store"},
        )
        rp.set_bind_group(0, ctx.frame_group)
        # one pipeline per material permutation present (with the model's vertex streams); opaque ones first
        deforms = frame.deforms  # skinned and morphed parts (None: nothing deformed this frame)
        perms = sorted({(f.maps, f.alpha, f.double_sided, frame.models[b.model].extras, b.mirrored,
                         deforms.variant(b.object_index) if deforms is not None else STATIC) for b in frame.main_draws.batches
                        for f in frame.models[b.model].material_features if opaque_in_gbuffer(f, mode)},
                       key=lambda p: (p[1], p[0], p[2], p[3], p[4], p[5].skin, p[5].morph))
        for maps, alpha, double_sided, extras, mirrored, dv in perms:
            rp.set_pipeline(program(emissive, "none" if double_sided else cull, specular_aa, maps, alpha, extras,
                                    "cw" if mirrored else "ccw", dv).pipeline(dev))
            draw_batches(rp, frame.main_draws, frame.models, frame.instance_buffer, with_materials=True,
                         material_filter=lambda gm, mi, p=(maps, alpha, double_sided, extras):
                         (gm.material_features[mi][:3], gm.extras) == (p[:3], p[3]) and opaque_in_gbuffer(gm.material_features[mi], mode),
                         mirrored=mirrored, deforms=deforms, deform=dv)
        rp.end()


def draw_batches(rp, drawlist, models, instance_buffer, with_materials: bool, base_instance_offset: int = 0, material_filter=None,
                 mirrored: bool | None = None, deforms=None, deform: Deformation | None = None):
    """Issue one draw_indexed per (batch, sub-mesh) that ``material_filter(model_gpu, material)`` keeps, of the batches
    whose ``mirrored`` is the one given (None: every batch) and, with ``deform``, whose deformed variant is that one
    (``deforms``: the frame's gpu.deform.FrameDeforms, which binds each deformed draw's data); returns the draw count."""
    draws = 0
    for b in drawlist.batches:
        if not b.instance_count or (mirrored is not None and b.mirrored != mirrored):
            continue
        dv = deforms.variant(b.object_index) if deforms is not None else STATIC
        if deform is not None and dv != deform:
            continue
        gm = models[b.model]
        subs = [(k, sm) for k, sm in enumerate(gm.submeshes) if material_filter is None or material_filter(gm, sm.material)]
        if not subs:
            continue
        gm.bind_vertices(rp, instance_buffer, base_instance_offset + b.first_instance, b.instance_count)
        for k, sm in subs:
            if with_materials:
                rp.set_bind_group(2, gm.material_groups[sm.material])
            if dv:
                deforms.bind(rp, b, k, gm.extras)
            rp.draw_indexed(sm.index_count, b.instance_count, sm.first_index, sm.base_vertex, 0)
            draws += 1
    return draws
