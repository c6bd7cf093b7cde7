"""Blended transparency: a forward pass after deferred lighting (and the sky), before bloom.

What it draws: the sub-meshes whose material is ``alpha_mode = "blend"`` (glTF
``BLEND``, MTL ``d`` < 1 or ``Tr`` > 0), when ``transparency.mode = blend``
(with ``dither`` the G-buffer draws them as screen-door transparency and this
pass is off). The G-buffer leaves them out.

How:

* sorted back to front on the CPU, per (instance, sub-mesh): the distance from
  the camera to the centre of the sub-mesh's box, so every instance of an
  instanced batch sorts on its own. Consecutive entries of one sub-mesh become
  one instanced draw (a GPU blends the instances of a draw in order). There is
  no order-independent transparency: surfaces that intersect, or one object's
  own overlapping triangles, can blend in the wrong order.
* premultiplied alpha over the lit HDR image: ``(c a, a)`` with
  ``one, one-minus-src-alpha``, the whole shaded colour times the coverage
  (glTF's "over"), coverage = base colour alpha x map x vertex colour x opacity.
* shaded by the lighting pass's own functions (``common/shading.wgsl``: the
  BRDF library, the light array, the tiled light masks, the shadow maps, the
  IBL maps) on the same material evaluation as the G-buffer
  (``common/material.wgsl``). No SSAO (it is the opaque surface's).
* depth-tested against the G-buffer's depth without writing it.
* the light tiles: the opaque pass's masks hold the lights of each tile's
  opaque depth range, which a surface in front of it can miss; this pass first
  makes its own (``light_tiles_front``: the lights from the near plane to the
  tile's farthest opaque depth, or the far plane where it shows sky), with the
  same program (passes/light_tiles.wgsl, ``FRONT``).

* transmissive surfaces (KHR_materials_transmission, whatever their alpha mode)
  are drawn here too, sorted with the blended ones: they refract the backdrop
  (``passes/backdrop.py``: the lit image before this pass, with mips), so what
  they show through them is the opaque frame and the sky, not other transparent
  or transmissive surfaces (as three.js; the extension's minimum).
* the glTF extensions' layers (clear coat, sheen, specular colour) are shaded
  per material, from its own maps (no G-buffer in between).

Off, with the reason in --stats, when the mode is ``dither``, in debug views,
and when nothing transparent is in view.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import numpy as np
import wgpu

from ..frame import resources as R
from ..frame.data import Sampler
from ..frame.graph import TextureDesc
from ..gpu import bindings as B
from ..gpu import vertex
from ..gpu.deform import STATIC, Deformation
from ..gpu.pipelines import RenderProgram, freeze
from ..gpu.uploads import StreamBuffer
from ..limits import IBL_MAX_SAMPLES
from ..materials import MATERIAL_GROUP, ext_flags, ext_index, forward, layer_flags, with_ext_group
from ..scene.material import EXT_SLOTS
from ..vocab import CULL_FACE, EXT_MAP, LAYER, LIGHTING_MODEL, SHADOW_FILTER
from .base import FRAME_GROUP, Pass, draw_fullscreen
from .shading import (
    OPTIONAL_INPUTS,
    Variant,
    lighting_binding,
    lights_bindings,
    shading_bindings,
    shading_constants,
    tiles_program,
    tiles_target,
)

HDR = TextureDesc(R.HDR_FORMAT)
# premultiplied alpha "over": dst = src + dst (1 - src alpha), for colour and alpha alike
PREMULTIPLIED = freeze({"color": {"operation": "add", "src_factor": "one", "dst_factor": "one-minus-src-alpha"},
                        "alpha": {"operation": "add", "src_factor": "one", "dst_factor": "one-minus-src-alpha"}})


@cache
def group(v: Variant, transmission: bool = False) -> B.BindGroupSpec:
    b = [lighting_binding()] + lights_bindings(R.LIGHT_TILES_FRONT)
    if transmission:  # what transmissive surfaces refract (passes/backdrop.py)
        b += [B.texture("t_backdrop", source=R.BACKDROP), B.sampler("smp_backdrop", source=Sampler("linear"))]
    return B.BindGroupSpec("transparent" + v.label + ("+transmission" if transmission else ""), b + shading_bindings(v))


def program(v: Variant, model: str = "pbr", maps: int = 0, cull: str = "back", extras: bool = False, shadow_filter: str = "poisson",
            cascaded: bool = False, multiscatter: bool = True, specular_aa: bool = True, front_face: str = "ccw", layers: int = 0,
            ext_maps: int = 0, deform: Deformation = STATIC, ibl_samples: int = 16) -> RenderProgram:
    """``v``: which shadow maps and IBL maps it binds (the lighting pass's Variant, without G-buffer inputs);
    ``maps``, ``cull`` (none for double-sided materials), ``extras``, ``front_face`` and ``deform`` as for the G-buffer;
    ``layers`` and ``ext_maps``: the material's glTF extension layers (LAYER bits; transmission only with the backdrop)
    and maps (their group after the deform group: materials.ext_index)."""
    constants = {"LIGHTING_MODEL": LIGHTING_MODEL[model], "MAPS": maps, "SPECULAR_AA": specular_aa,
                 **shading_constants(v, shadow_filter, cascaded, multiscatter, ibl_samples)}
    transmission = bool(layers & LAYER["transmission"])
    flags = layer_flags(layers)
    flags["LAYERED"] = flags["LAYERED"] or transmission  # transmission shades through the layers' F0 (layers.wgsl)
    groups = with_ext_group(deform.groups([FRAME_GROUP, group(v, transmission), MATERIAL_GROUP]), ext_maps)
    return RenderProgram.create(
        "passes/transparent.wgsl",
        groups,
        flags={**v.flags(), "EMISSIVE": True, "VERTEX_EXTRAS": extras, **flags, **ext_flags(ext_maps), **deform.flags()},
        constants=constants,
        targets=[(HDR.format, PREMULTIPLIED)],
        depth_format=R.DEPTH_FORMAT,
        depth_write=False,
        depth_compare="greater",  # reversed Z: in front of the opaque surface
        cull_mode=cull,
        front_face=front_face,
        vertex_buffers=vertex.layouts(extras=extras, skin=deform.skin),
        prelude=vertex.wgsl(extras=extras, skin=deform.skin),
    )


@dataclass
class Draw:
    batch: object  # frame.drawlist.Batch
    submesh: int  # index into the model's sub-meshes
    first: int  # first row of the sorted instance array
    count: int


@dataclass
class TransparentDraws:
    """What setup found: sorted draws, and their instance matrices in draw order."""

    draws: list = field(default_factory=list)
    instances: np.ndarray = field(default_factory=lambda: np.zeros((0, 16), np.float32))
    entries: int = 0  # (instance, sub-mesh) pairs sorted
    buffer: object = None  # the instances on the GPU (the upload stage's)


def blended_submeshes(model, mode: str) -> list:
    """Indices of the model's sub-meshes that this pass draws under ``transparency.mode`` ``mode``: blended and
    transmissive ones (materials.forward)."""
    if mode != "blend":
        return []
    return [i for i, sm in enumerate(model.submeshes) if forward(model.materials[sm.material])]


def sort_back_to_front(drawlist, mode: str, centres) -> TransparentDraws:
    """Every visible (instance, blended sub-mesh) of ``drawlist``, farthest first; runs of one sub-mesh merged.

    ``centres(model)``: the model-space centres of its sub-meshes' boxes. Positions are camera-relative,
    so the distance to the camera is the length of the transformed centre.
    """
    keys, rows, dist = [], [], []
    for bi, b in enumerate(drawlist.batches):
        subs = blended_submeshes(b.model, mode)
        if not subs or not b.instance_count:
            continue
        inst = drawlist.instances[b.first_instance: b.first_instance + b.instance_count]
        m = inst.reshape(-1, 4, 4).transpose(0, 2, 1).astype(np.float64)  # column-major rows -> (K, 4, 4) matrices
        c = centres(b.model)
        for si in subs:
            p = m[:, :3, :3] @ c[si] + m[:, :3, 3]
            dist.append(np.linalg.norm(p, axis=1))
            keys += [(bi, si)] * len(inst)
            rows.append(inst)
    out = TransparentDraws()
    if not keys:
        return out
    order = np.argsort(-np.concatenate(dist), kind="stable")
    out.instances = np.ascontiguousarray(np.concatenate(rows)[order])
    out.entries = len(order)
    for row, k in enumerate(order):
        key = keys[k]
        last = out.draws[-1] if out.draws else None
        if last is not None and (id(last.batch), last.submesh) == (id(drawlist.batches[key[0]]), key[1]):
            last.count += 1
        else:
            out.draws.append(Draw(drawlist.batches[key[0]], key[1], row, 1))
    return out


class TransparentPass(Pass):
    name = "transparent"
    sections = ("transparency", "lighting", "shadows", "ibl")

    def __init__(self):
        self._instances = None
        self._centres: dict = {}

    def _model_centres(self, model) -> np.ndarray:
        key = (model.uid, model.version)  # an edited mesh (mesh.touch()) sorts by its new centre
        c = self._centres.get(key)
        if c is None:
            c = np.array([np.add(*sm.mesh.aabb()) * 0.5 for sm in model.submeshes], np.float64).reshape(-1, 3)
            self._centres[key] = c
        return c

    def setup(self, b, f):
        mode = f.settings.transparency.mode
        if mode == "dither":
            b.off("transparency.mode=dither: blended materials are drawn as screen-door dither in the G-buffer")
        elif f.output_mode != "lit":
            b.off(f"debug view {f.debug_view.name}")
        todo = sort_back_to_front(f.main_draws, mode, self._model_centres) if mode == "blend" else TransparentDraws()
        if not todo.draws:
            b.off("nothing transparent in view")
        b.read(R.DEPTH)
        b.read(R.SCENE_LIGHTS)
        for r in OPTIONAL_INPUTS + (R.BACKDROP,):
            b.read(r, optional=True)
        b.create(R.LIGHT_TILES_FRONT, tiles_target(f.lights.tiles_x, f.lights.tiles_y))
        b.write(R.HDR)
        return todo

    @classmethod
    def variants(cls):
        out = [program(v, m) for m in LIGHTING_MODEL for v in Variant.all() if not (v.emissive or v.ssao or v.bright)]
        out += [program(Variant(dir_shadows=True), "pbr", shadow_filter=f, cascaded=c) for f in SHADOW_FILTER for c in (False, True)]
        out += [program(Variant(ibl=True), "pbr", multiscatter=False)]
        out += [program(Variant(dir_shadows=True, point_shadows=True, spot_shadows=True, ibl=True, fis=True), m, multiscatter=ms,
                        ibl_samples=n) for m in LIGHTING_MODEL for ms in (False, True) for n in (1, 16, IBL_MAX_SAMPLES)]
        out += [program(Variant(dir_shadows=True, ibl=True), "pbr", maps, cull, x, specular_aa=aa)
                for maps in (0, 255, 511, 256 | 64 | 7) for cull in CULL_FACE for x in (False, True) for aa in (False, True)]
        out += [program(Variant(dir_shadows=True, ibl=True), "pbr", cull=c, front_face="cw") for c in CULL_FACE]  # mirrored instances
        # the glTF extensions: each layer alone and all together, bare and with IBL, shadows, the second stream and every
        # extension map, both models
        every = sum(EXT_MAP[s] for s in EXT_SLOTS)
        for layers in [LAYER[n] for n in LAYER] + [sum(LAYER[n] for n in LAYER)]:
            out += [program(Variant(dir_shadows=full, ibl=full), m, 511, "back", full, layers=layers, ext_maps=every if full else 0)
                    for m in LIGHTING_MODEL for full in (False, True)]
        out += [program(Variant(dir_shadows=True, ibl=True), "pbr", maps, extras=x, deform=d) for d in Deformation.all()
                for maps in (0, 511) for x in (False, True)]  # skinned and morphed surfaces
        out += [program(Variant(dir_shadows=True, ibl=True), "pbr", 511, extras=True, layers=sum(LAYER[n] for n in LAYER), ext_maps=every,
                        deform=d) for d in Deformation.all()]  # ... with the extensions' maps (group 4)
        # ibl.mode = fis with every layer (transmission's ambient too)
        out += [program(Variant(dir_shadows=True, ibl=True, fis=True), m, 511, layers=sum(LAYER[n] for n in LAYER)) for m in LIGHTING_MODEL]
        return out

    def upload(self, f, todo: TransparentDraws):
        if self._instances is None:
            self._instances = StreamBuffer(f.device, wgpu.BufferUsage.VERTEX, f"instances:{self.name}")
        todo.buffer = self._instances.write(todo.instances)

    def record(self, ctx):
        f = ctx.frame
        s = f.settings
        dev = ctx.device
        todo: TransparentDraws = ctx.data
        v = Variant.present(ctx)
        backdrop = ctx.has(R.BACKDROP)
        # 1. the light masks of what lies in front of the opaque depth
        draw_fullscreen(ctx, tiles_program(f.lights.tile_size, front=True), ctx.view(R.LIGHT_TILES_FRONT), with_frame=True)
        # 2. the sorted surfaces, blended over the HDR image
        rp = ctx.begin_render_pass(color_attachments=[{"view": ctx.view(R.HDR), "load_op": "load", "store_op": "store"}],
                                   depth_stencil_attachment={"view": ctx.view(R.DEPTH), "depth_read_only": True})
        rp.set_bind_group(0, ctx.frame_group)
        bound = None
        current = None
        no_transmission = ~LAYER["transmission"]
        groups_max = int((getattr(dev, "limits", None) or {}).get("max-bind-groups", 4))
        for d in todo.draws:
            gm = f.models[d.batch.model]
            sm = gm.submeshes[d.submesh]
            feat = gm.material_features[sm.material]
            layers = feat.layers if backdrop else feat.layers & no_transmission  # without the backdrop: the fallback coverage
            transmission = bool(layers & LAYER["transmission"])
            if transmission != bound:
                rp.set_bind_group(1, ctx.bind(group(v, transmission)))
                bound = transmission
            dv = f.deforms.variant(d.batch.object_index) if f.deforms is not None else STATIC
            ext_at = ext_index(bool(dv), feat.ext_maps, groups_max)
            key = (feat.maps, "none" if feat.double_sided else s.culling.face, gm.extras, d.batch.mirrored, layers,
                   feat.ext_maps if ext_at is not None else 0, dv)
            if key != current:
                rp.set_pipeline(program(v, s.lighting.model, *key[:3], s.shadows.filter, v.dir_shadows and f.shadows.cascaded,
                                        s.ibl.multiscatter, s.lighting.specular_aa, "cw" if key[3] else "ccw", key[4],
                                        key[5], dv, s.ibl.samples).pipeline(dev))
                current = key
            gm.bind_vertices(rp, todo.buffer, d.first, d.count)
            rp.set_bind_group(2, gm.material_groups[sm.material])
            if ext_at is not None and gm.material_ext_groups and gm.material_ext_groups[sm.material] is not None:
                rp.set_bind_group(ext_at, gm.material_ext_groups[sm.material])
            if dv:
                f.deforms.bind(rp, d.batch, d.submesh, gm.extras)
            rp.draw_indexed(sm.index_count, d.count, sm.first_index, sm.base_vertex, 0)
        rp.end()
        ctx.stats["draws"] = len(todo.draws)
        ctx.stats["sorted"] = todo.entries
