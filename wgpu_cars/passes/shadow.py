"""Shadow depth passes: the directional map (one or cascades), point-light cubes and spot maps.

* Directional: one light (the first directional light with ``cast_shadows``),
  ``shadows.cascades`` layers of a depth32float 2D array, ortho views fitted by
  :mod:`wgpu_cars.frame.shadows`.
* Point lights: a depth cube per light (6 layers of a cube array) storing
  distance / range; spot lights: one perspective layer each, same encoding.

The maps are persistent textures of the frame graph. Each pass declares them
with a content key per part (:func:`wgpu_cars.frame.shadows.setup`); when
every key matches what the texture holds, the graph culls the pass as "up to
date" and the lighting pass reads last frame's maps. Camera motion alone
re-renders only cascades (they follow the camera); a changed point light
re-renders only its own cube. Each pass owns the instance buffer of its
casters, culled per light view.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import wgpu

from ..frame import drawlist
from ..frame import resources as R
from ..frame import shadows as geo
from ..frame.graph import TextureDesc
from ..frame.shadows import UP_TO_DATE
from ..gpu import bindings as B
from ..gpu import vertex
from ..gpu.deform import STATIC, Deformation
from ..gpu.pipelines import RenderProgram
from ..gpu.uniforms import Struct
from ..gpu.uploads import StreamBuffer
from ..limits import MAX_CASCADES
from ..materials import MATERIAL_GROUP
from ..scene.camera import Frustum
from .base import Pass

SHADOW_VIEW = Struct("ShadowView", [("view_proj", "mat4x4f"), ("light_pos", "vec3f"), ("inv_range", "f32")])  # light: camera-relative
# one uniform buffer holds every view of the frame, each at its own 256-byte offset (bound per render pass)
VIEW_GROUP = B.BindGroupSpec("shadow_view", [B.uniform("u_view", SHADOW_VIEW, B.VS | B.FS)])
VIEW_STRIDE = 256  # min uniform offset alignment is 256 on most hardware

# the depth passes fetch only position and uv (alpha tests) of a vertex, plus the instance matrix
SHADOW_ATTRIBUTES = ("position", "uv")


def depth_program(linear: bool, alpha: bool, extras: bool = False, deform: Deformation = STATIC) -> RenderProgram:
    """``alpha``: alpha-tested (mask, dither, blend) casters; ``extras``: they have the second vertex stream (vertex
    alpha, second UV set), fetched only for the alpha test; ``deform``: skinned or morphed casters (gpu/deform.py:
    positions only)."""
    extras = extras and alpha
    return RenderProgram.create(
        "passes/shadow_depth.wgsl",
        deform.groups([VIEW_GROUP, None, MATERIAL_GROUP if alpha else None]),
        flags={"FRAGMENT": linear or alpha, "LINEAR_DEPTH": linear, "ALPHA_TEST": alpha, "VERTEX_EXTRAS": extras,
               **deform.flags(normals=False)},
        depth_format=R.DEPTH_FORMAT, depth_write=True, depth_compare="less",
        cull_mode="none",  # single-sided casters (planes, cards) still cast; cube faces are mirrored
        vertex_buffers=vertex.layouts(SHADOW_ATTRIBUTES, extras=extras, skin=deform.skin),
        prelude=vertex.wgsl(SHADOW_ATTRIBUTES, extras=extras, skin=deform.skin),
        fs_entry="fs_main" if (linear or alpha) else None,
    )


def _draw_casters(rp, draws, f, instances, base: int, alpha: bool, extras: bool = False, deform: Deformation = STATIC):
    deforms = f.deforms
    for b in draws.batches:
        gm = f.models[b.model]
        if alpha and gm.extras != extras:
            continue
        if (deforms.variant(b.object_index) if deforms is not None else STATIC) != deform:
            continue
        subs = [(k, sm) for k, sm in enumerate(gm.submeshes) if (gm.material_features[sm.material].alpha != 0) == alpha]
        if not subs:
            continue
        if alpha:
            gm.bind_vertices(rp, instances, base + b.first_instance, b.instance_count)
        else:  # depth-only: the mesh and instance streams, never the extras
            rp.set_vertex_buffer(0, gm.vertex_buffer)
            rp.set_vertex_buffer(1, instances, (base + b.first_instance) * 64, b.instance_count * 64)
            rp.set_index_buffer(gm.index_buffer, "uint32")
        for k, sm in subs:
            if alpha:
                rp.set_bind_group(2, gm.material_groups[sm.material])
            if deform:
                deforms.bind(rp, b, k, extras)
            rp.draw_indexed(sm.index_count, b.instance_count, sm.first_index, sm.base_vertex, 0)


def map_desc(size: int, layers: int) -> TextureDesc:
    return TextureDesc(R.DEPTH_FORMAT, size=(size, size), layers=max(1, layers))


@dataclass
class ShadowWork:
    """What one shadow pass renders this frame: (resource, ShadowView) per light view, the casters of each view (culled
    against it in setup), and, after the upload stage, their instances and view matrices on the GPU."""

    views: list = field(default_factory=list)
    draws: list = field(default_factory=list)  # a frame.drawlist.DrawList per view
    instances: object = None  # GPU buffer: every view's casters, one after another
    bases: np.ndarray = field(default_factory=lambda: np.zeros(1, np.int64))  # first instance of each view
    views_buffer: object = None  # GPU buffer: one ShadowView per VIEW_STRIDE bytes


class _DepthPass(Pass):
    """Renders the casters into the given layers of persistent depth textures, one light view at a time."""

    sections = ("shadows",)

    def __init__(self):
        self._instances = None

    @classmethod
    def variants(cls):
        out = [depth_program(lin, a, x) for lin in (False, True) for a in (False, True) for x in (False, True) if a or not x]
        out += [depth_program(lin, a, x, d) for d in Deformation.all() for lin in (False, True) for a in (False, True)
                for x in (False, True) if a or not x]  # skinned and morphed casters
        return out

    @staticmethod
    def _work(f, views) -> ShadowWork:
        """The casters of each view (``views``: the stale parts only), culled on the CPU in setup."""
        # each view renders relative to its own origin (the map's, not the camera's: see frame/shadows.ShadowView)
        draws = [drawlist.build(f.scene.objects, v.origin, Frustum.from_matrix(geo.with_origin(v.view_proj, v.origin)), only_casters=True)
                 for _, v in views]
        return ShadowWork(views, draws)

    def upload(self, f, work: ShadowWork):
        for d in work.draws:  # the casters' models (a caster outside the camera's view may not be resident yet)
            for b in d.batches:
                f.models.get(b.model)
        if self._instances is None:
            self._instances = StreamBuffer(f.device, wgpu.BufferUsage.VERTEX, f"instances:{self.name}")
        chunks = [d.instances for d in work.draws]
        work.bases = np.cumsum([0] + [len(c) for c in chunks])
        work.instances = self._instances.write(np.concatenate(chunks) if work.bases[-1] else np.zeros((1, 16), np.float32))
        data = bytearray(VIEW_STRIDE * max(1, len(work.views)))
        for i, (_, v) in enumerate(work.views):
            pos = np.asarray(v.light_pos, dtype=np.float64) - v.origin
            data[i * VIEW_STRIDE: i * VIEW_STRIDE + SHADOW_VIEW.size] = SHADOW_VIEW.pack(
                view_proj=geo.with_origin(v.view_proj, v.origin), light_pos=pos, inv_range=v.inv_range)
        work.views_buffer = f.uniform(f"shadow_views:{self.name}", bytes(data))

    def record(self, ctx):
        f = ctx.frame
        dev = ctx.device
        work: ShadowWork = ctx.data
        ctx.stats["casters"] = [d.stats() for d in work.draws]
        for i, (res, v) in enumerate(work.views):
            linear = v.kind != "dir"
            group = f.bind_groups.get(VIEW_GROUP, {"u_view": (work.views_buffer, i * VIEW_STRIDE, SHADOW_VIEW.size)})
            view = ctx.texture(res).create_view(dimension="2d", base_array_layer=v.layer, array_layer_count=1)
            rp = ctx.begin_render_pass(color_attachments=[], depth_stencil_attachment={
                "view": view, "depth_clear_value": 1.0, "depth_load_op": "clear", "depth_store_op": "store"})
            rp.set_bind_group(0, group)
            # depth-only casters first, then alpha-tested ones (without, then with the second vertex stream); static ones, then
            # each deformed variant present (skinned and morphed casters)
            variants = [STATIC] if f.deforms is None else \
                sorted({f.deforms.variant(b.object_index) for b in work.draws[i].batches}, key=lambda d: (d.skin, d.morph))
            for alpha, extras in ((False, False), (True, False), (True, True)):
                if alpha and not any(f.models[b.model].extras == extras for b in work.draws[i].batches):
                    continue
                for dv in variants:
                    rp.set_pipeline(depth_program(linear, alpha, extras, dv).pipeline(dev))
                    _draw_casters(rp, work.draws[i], f, work.instances, int(work.bases[i]), alpha, extras, dv)
            rp.end()


class ShadowDirPass(_DepthPass):
    """The directional light's map: one camera-independent map, or 2-4 cascades."""

    name = "shadow_dir"

    def setup(self, b, f):
        sh = f.shadows
        b.read(R.SCENE_GEOMETRY)
        why = sh.reason if not sh.enabled else "no directional light casts shadows"
        if not sh.has_dir:
            b.off(why)
            b.fold(R.SHADOW_DIR_MAP, why)
            return ShadowWork()
        layers = MAX_CASCADES if f.settings.shadows.cascades > 1 else 1
        stale = b.persistent(R.SHADOW_DIR_MAP, map_desc(f.settings.shadows.map_size, layers), [sh.dir_key], UP_TO_DATE)
        return self._work(f, [(R.SHADOW_DIR_MAP, v) for v in geo.dir_views(sh)] if stale else [])


class ShadowLocalPass(_DepthPass):
    """Point-light cubes and spot maps; only the parts whose light or casters changed are re-rendered."""

    name = "shadow_local"

    def setup(self, b, f):
        sh = f.shadows
        s = f.settings.shadows
        b.read(R.SCENE_GEOMETRY)
        if not sh.enabled:
            b.off(sh.reason)
        elif not (sh.points or sh.spots):
            b.off("no point or spot light casts shadows")
        views = []
        if sh.points:
            for slot in b.persistent(R.SHADOW_POINT_MAPS, map_desc(s.cube_size, 6 * len(sh.points)), sh.point_keys, UP_TO_DATE):
                views += [(R.SHADOW_POINT_MAPS, v) for v in geo.point_views(sh, slot)]
        else:
            b.fold(R.SHADOW_POINT_MAPS, "no point-light shadow maps")
        if sh.spots:
            for slot in b.persistent(R.SHADOW_SPOT_MAPS, map_desc(s.spot_size, len(sh.spots)), sh.spot_keys, UP_TO_DATE):
                views.append((R.SHADOW_SPOT_MAPS, geo.spot_view(sh, slot)))
        else:
            b.fold(R.SHADOW_SPOT_MAPS, "no spot-light shadow maps")
        return self._work(f, views)
