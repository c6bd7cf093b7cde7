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
gb_clearcoat   rgba16float         KHR_materials_clearcoat: factor, roughness, the
                                   coat's normal (octahedral); only when in view
gb_sheen       rgba8unorm          KHR_materials_sheen: colour, roughness; only when
                                   in view
gb_specular    rgba16float         KHR_materials_specular: F0 tint, strength (F90);
                                   only when in view
=============  ==================  ==========================================

The three layer targets follow gb_emissive's rule: a frame whose visible materials do not use a layer folds its
target away, and every pipeline of the frame is then the one it was before the layers existed (same targets,
same code); with a layer in view, every material writes its target (the neutral values where it has none).
They cost colour bytes per sample: a device whose ``max-color-attachment-bytes-per-sample`` cannot hold them
draws without the ones that do not fit (a note in --stats says which).

The original's fp16 position target is replaced by depth reconstruction:
fp16 keeps 11 bits of mantissa, so 100 m from the origin a position is only
good to 3 cm, and 10 km out to 4 m; reconstruction from reversed-Z float32
depth with camera-relative matrices does not depend on the distance to the
origin (see docs/techniques.md, "G-buffer").
"""

from __future__ import annotations

from dataclasses import dataclass

from ..frame import resources as R
from ..frame.graph import TextureDesc
from ..gpu import vertex
from ..gpu.deform import STATIC, Deformation
from ..gpu.pipelines import RenderProgram
from ..materials import GBUFFER_LAYER_BITS, GBUFFER_LAYERS, MATERIAL_GROUP, ext_flags, ext_index, forward, layer_flags, with_ext_group
from ..scene.material import EXT_SLOTS
from ..vocab import CULL_FACE, EXT_MAP, LAYER
from .base import FRAME_GROUP, Pass, color_attachment

TARGETS = {
    R.DEPTH: TextureDesc(R.DEPTH_FORMAT),
    R.GB_NORMAL: TextureDesc("rgba16float"),
    R.GB_ALBEDO: TextureDesc("rgba8unorm-srgb"),
    R.GB_ARM: TextureDesc("rgba8unorm"),
    R.GB_EMISSIVE: TextureDesc("rgba16float"),
    R.GB_CLEARCOAT: TextureDesc("rgba16float"),
    R.GB_SHEEN: TextureDesc("rgba8unorm"),
    R.GB_SPECULAR: TextureDesc("rgba16float"),
}
# each G-buffer layer's target, in the order they follow the base targets
LAYER_TARGETS = {"clearcoat": R.GB_CLEARCOAT, "sheen": R.GB_SHEEN, "specular_color": R.GB_SPECULAR}
_LOC_NAMES = {"clearcoat": "GB_LOC_CLEARCOAT", "sheen": "GB_LOC_SHEEN", "specular_color": "GB_LOC_SPECULAR"}
# WebGPU's render target pixel byte cost of each format (what max-color-attachment-bytes-per-sample counts)
TARGET_BYTES = {"rgba16float": 8, "rgba8unorm-srgb": 8, "rgba8unorm": 4}


def layer_targets(layers: int) -> list:
    """The layer targets of ``layers`` (LAYER bits), in order."""
    return [LAYER_TARGETS[n] for n in GBUFFER_LAYERS if layers & LAYER[n]]


def program(emissive: bool, cull: str, specular_aa: bool, maps: int = 0, alpha_mode: int = 0, extras: bool = False,
            front_face: str = "ccw", layers: int = 0, ext_maps: int = 0, deform: Deformation = STATIC) -> RenderProgram:
    """``maps`` and ``alpha_mode`` are the material permutation (pipeline constants MAPS, ALPHA_MODE); ``extras``:
    the model has the second vertex stream (vertex colours, second UV set); ``cull``: "none" for double-sided materials;
    ``front_face``: "cw" for mirrored instances (``Batch.mirrored``); ``layers``: the frame's layer targets (LAYER bits of
    GBUFFER_LAYERS); ``ext_maps``: the material's extension maps (EXT_MAP bits, its group: materials.ext_index);
    ``deform``: a skinned or morphed part's variant (gpu/deform.py: the skin stream and group 3), STATIC for everything else."""
    layers &= GBUFFER_LAYER_BITS
    targets = [TARGETS[R.GB_NORMAL].format, TARGETS[R.GB_ALBEDO].format, TARGETS[R.GB_ARM].format]
    if emissive:
        targets.append(TARGETS[R.GB_EMISSIVE].format)
    prelude = vertex.wgsl(extras=extras, skin=deform.skin)
    for name in GBUFFER_LAYERS:
        if layers & LAYER[name]:
            prelude += f"const {_LOC_NAMES[name]}: u32 = {len(targets)}u;\n"
            targets.append(TARGETS[LAYER_TARGETS[name]].format)
    groups = with_ext_group(deform.groups([FRAME_GROUP, None, MATERIAL_GROUP]), ext_maps)
    flags = {"EMISSIVE": emissive, "VERTEX_EXTRAS": extras, **layer_flags(layers), **ext_flags(ext_maps)}
    return RenderProgram.create(
        "passes/gbuffer.wgsl",
        groups,
        flags={**flags, **deform.flags()},
        constants={"SPECULAR_AA": specular_aa, "MAPS": maps, "ALPHA_MODE": alpha_mode},
        targets=targets,
        depth_format=R.DEPTH_FORMAT,
        depth_write=True,
        depth_compare="greater",
        cull_mode=cull,
        front_face=front_face,
        vertex_buffers=vertex.layouts(extras=extras, skin=deform.skin),
        prelude=prelude,
        fs_entry="fs_main",
    )


def opaque_in_gbuffer(features, transparency_mode: str) -> bool:
    """Whether the G-buffer draws a material: all but blended ones under ``transparency.mode=blend``
    (the transparent pass draws those)."""
    return not (features.blend and transparency_mode == "blend")


def gbuffer_layers(model, transparency_mode: str) -> int:
    """The G-buffer layers (LAYER bits of GBUFFER_LAYERS) of the materials of ``model`` that the G-buffer draws."""
    bits = 0
    for sm in model.submeshes:
        mat = model.materials[sm.material]
        if transparency_mode == "blend" and forward(mat):
            continue
        bits |= mat.layers
    return bits & GBUFFER_LAYER_BITS


@dataclass
class GBufferData:
    emissive: bool
    layers: int  # the layer targets written this frame (LAYER bits)


class GBufferPass(Pass):
    name = "gbuffer"
    sections = ("culling", "lighting", "transparency")  # face culling; lighting.specular_aa widens roughness here

    def __init__(self):
        self._layers: dict = {}  # (model uid, version, transparency mode) -> its G-buffer layers

    def frame_layers(self, f) -> int:
        mode = f.settings.transparency.mode
        bits = 0
        for bt in f.main_draws.batches:
            key = (bt.model.uid, bt.model.version, mode)
            got = self._layers.get(key)
            if got is None:
                got = self._layers[key] = gbuffer_layers(bt.model, mode)
            bits |= got
        return bits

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
        wanted = self.frame_layers(f)
        budget = int(f.device.limits.get("max-color-attachment-bytes-per-sample", 32))
        used = sum(TARGET_BYTES[TARGETS[r].format] for r in (R.GB_NORMAL, R.GB_ALBEDO, R.GB_ARM)) + (8 if emissive else 0)
        layers = 0
        for name in GBUFFER_LAYERS:
            rid = LAYER_TARGETS[name]
            if not wanted & LAYER[name]:
                why = f"folded away: no {name} material in view, so the G-buffer writes no {name} target"
            elif used + TARGET_BYTES[TARGETS[rid].format] > budget:
                why = (f"not drawn: the device allows {budget} colour bytes per sample and the G-buffer uses {used}; "
                       f"the {name} layer is left out")
            else:
                used += TARGET_BYTES[TARGETS[rid].format]
                layers |= LAYER[name]
                b.create(rid, TARGETS[rid])
                continue
            b.fold(rid, why)
            b.note(rid, why)
        return GBufferData(emissive, layers)

    @classmethod
    def variants(cls):
        # every structural flag and pipeline-state combination, the material
        # permutations at their extremes (no maps / all maps / packed ARM) per alpha mode, with and without
        # the second vertex stream
        out = [program(e, c, s, extras=x) for e in (False, True) for c in CULL_FACE for s in (False, True) for x in (False, True)]
        out += [program(e, "back", True, maps, a, x) for e in (False, True) for maps in (0, 255, 511, 128 | 64 | 7, 256 | 64 | 7)
                for a in (0, 1, 2) for x in (False, True)]
        out += [program(e, c, True, front_face="cw") for e in (False, True) for c in CULL_FACE]  # mirrored instances
        # the extension layers: each alone and all together, bare and with emission (the layer targets' locations
        # move), the second vertex stream and every extension map, per alpha mode
        every = sum(EXT_MAP[s] for s in EXT_SLOTS)
        for layers in [LAYER[n] for n in GBUFFER_LAYERS] + [GBUFFER_LAYER_BITS]:
            out += [program(e, "back", True, 511, a, e, layers=layers, ext_maps=every if e else 0) for e in (False, True) for a in (0, 2)]
        # skins and morph targets: every deformed variant, with and without the extras, plain and with every map
        out += [program(e, "back", True, maps, a, x, deform=d) for d in Deformation.all() for e in (False, True) for x in (False, True)
                for maps, a in ((0, 0), (511, 1))]
        # a deformed part with the extensions' maps (its maps in group 4, after the deform group)
        out += [program(True, "back", True, 511, 0, True, layers=GBUFFER_LAYER_BITS, ext_maps=every, deform=d) for d in Deformation.all()]
        return out

    def record(self, ctx):
        dev = ctx.device
        frame = ctx.frame
        data: GBufferData = ctx.data
        emissive, layers = data.emissive, data.layers
        s = frame.settings
        cull, specular_aa, mode = s.culling.face, s.lighting.specular_aa, s.transparency.mode
        colors = [color_attachment(ctx.view(R.GB_NORMAL), (0, 0, 1, 0)), color_attachment(ctx.view(R.GB_ALBEDO)),
                  color_attachment(ctx.view(R.GB_ARM), (1, 1, 0, 0))]
        if emissive:
            colors.append(color_attachment(ctx.view(R.GB_EMISSIVE)))
        for rid in layer_targets(layers):
            colors.append(color_attachment(ctx.view(rid), (0, 1, 0, 0) if rid == R.GB_CLEARCOAT else (0, 0, 0, 1)))
        rp = ctx.begin_render_pass(
            color_attachments=colors,
            depth_stencil_attachment={"view": ctx.view(R.DEPTH), "depth_clear_value": 0.0, "depth_load_op": "clear",
                                      "depth_store_op": "store"},
        )
        rp.set_bind_group(0, ctx.frame_group)
        # one pipeline per material permutation present (with the model's vertex streams); opaque ones first
        deforms = frame.deforms  # skinned and morphed parts (None: nothing deformed this frame)
        groups_max = int((getattr(dev, "limits", None) or {}).get("max-bind-groups", 4))
        perms = sorted({(f.maps, f.alpha, f.double_sided, frame.models[b.model].extras, b.mirrored,
                         deforms.variant(b.object_index) if deforms is not None else STATIC, f.ext_maps) for b in frame.main_draws.batches
                        for f in frame.models[b.model].material_features if opaque_in_gbuffer(f, mode)},
                       key=lambda p: (p[1], p[0], p[2], p[3], p[4], p[5].skin, p[5].morph, p[6]))
        for maps, alpha, double_sided, extras, mirrored, dv, ext_maps in perms:
            bound_maps = ext_maps if ext_index(bool(dv), ext_maps, groups_max) is not None else 0
            rp.set_pipeline(program(emissive, "none" if double_sided else cull, specular_aa, maps, alpha, extras,
                                    "cw" if mirrored else "ccw", layers, bound_maps, dv).pipeline(dev))
            draw_batches(rp, frame.main_draws, frame.models, frame.instance_buffer, with_materials=True,
                         material_filter=lambda gm, mi, p=(maps, alpha, double_sided, extras, ext_maps):
                         (gm.material_features[mi][:3], gm.extras, gm.material_features[mi].ext_maps) == (p[:3], p[3], p[4])
                         and opaque_in_gbuffer(gm.material_features[mi], mode),
                         mirrored=mirrored, deforms=deforms, deform=dv, ext_maps=bound_maps)
        rp.end()


def draw_batches(rp, drawlist, models, instance_buffer, with_materials: bool, base_instance_offset: int = 0, material_filter=None,
                 mirrored: bool | None = None, deforms=None, deform: Deformation | None = None, ext_maps: int = -1):
    """Issue one draw_indexed per (batch, sub-mesh) that ``material_filter(model_gpu, material)`` keeps, of the batches
    whose ``mirrored`` is the one given (None: every batch) and, with ``deform``, whose deformed variant is that one
    (``deforms``: the frame's gpu.deform.FrameDeforms, which binds each deformed draw's data); ``ext_maps`` 0: the
    program binds no extension maps (the default binds each material's); returns the draw count."""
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
                ext = gm.material_ext_groups[sm.material] if gm.material_ext_groups and ext_maps else None
                if ext is not None:  # the glTF extensions' maps (materials.ext_group), after the deform group when deformed
                    rp.set_bind_group(4 if dv else 3, ext)
            if dv:
                deforms.bind(rp, b, k, gm.extras)
            rp.draw_indexed(sm.index_count, b.instance_count, sm.first_index, sm.base_vertex, 0)
            draws += 1
    return draws
