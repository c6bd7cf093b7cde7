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

import math

import numpy as np
import wgpu

from ..frame import drawlist
from ..frame import shadows as geo
from ..frame.graph import TextureDesc
from ..frame.shadows import LOCAL_NEAR, MAX_CASCADES, MAX_SPOT_SHADOWS, UP_TO_DATE
from ..gpu import bindings as B
from ..gpu import vertex
from ..gpu.pipelines import RenderProgram
from ..gpu.uniforms import Enum, Struct
from ..gpu.uploads import MATERIAL_GROUP, StreamBuffer
from ..scene.camera import Frustum
from .base import Pass

FILTERS = Enum("SHADOW_FILTER", {"hard": 0, "pcf": 1, "poisson": 2}, doc="hard, 3x3 PCF, the original's rotated Poisson disk")

SHADOW_VIEW = Struct("ShadowView", [("view_proj", "mat4x4f"), ("light_pos", "vec3f"), ("inv_range", "f32")])  # light: camera-relative
VIEW_GROUP = B.BindGroupSpec("shadow_view", [B.uniform("u_view", SHADOW_VIEW, B.VS | B.FS)])
VIEW_STRIDE = 256  # min uniform offset alignment is 256 on most hardware

CASCADE_INFO = Struct("CascadeInfo", [
    ("texel", "f32"),  # world size of one texel
    ("depth_range", "f32"),  # world distance covered by depth 0..1
    ("split_end", "f32"),  # view distance where the slice ends
])
SPOT_INFO = Struct("SpotInfo", [("tan_half_fov", "f32")])
SHADOW_PARAMS = Struct(
    "ShadowParams",
    [
        ("dir_vp", f"array<mat4x4f, {MAX_CASCADES}>"),  # camera-relative world -> cascade clip
        ("cascades", f"array<CascadeInfo, {MAX_CASCADES}>"),
        ("spot_vp", f"array<mat4x4f, {MAX_SPOT_SHADOWS}>"),
        ("spots", f"array<SpotInfo, {MAX_SPOT_SHADOWS}>"),
        ("bias", "f32"),  # constant depth bias, texels
        ("normal_bias", "f32"),  # texels
        ("poisson_radius", "f32"),  # texels
        ("cascade_blend", "f32"),  # fraction of a slice blended into the next
        ("cascade_count", "u32"),
        ("dir_map_size", "u32"),
        ("cube_size", "u32"),
        ("spot_size", "u32"),
    ],
    structs={"CascadeInfo": CASCADE_INFO, "SpotInfo": SPOT_INFO},
)

# the depth passes fetch only position and uv (alpha tests) of a vertex, plus the instance matrix
SHADOW_ATTRIBUTES = ("position", "uv")


def depth_program(linear: bool, alpha: bool, extras: bool = False) -> RenderProgram:
    """``alpha``: alpha-tested (mask, dither, blend) casters; ``extras``: they have the second vertex stream (vertex
    alpha, second UV set), fetched only for the alpha test."""
    extras = extras and alpha
    return RenderProgram.create(
        "passes/shadow_depth.wgsl",
        [VIEW_GROUP, None, MATERIAL_GROUP if alpha else None],
        flags={"FRAGMENT": linear or alpha, "LINEAR_DEPTH": linear, "ALPHA_TEST": alpha, "VERTEX_EXTRAS": extras},
        depth_format="depth32float", depth_write=True, depth_compare="less",
        cull_mode="none",  # single-sided casters (planes, cards) still cast; cube faces are mirrored
        vertex_buffers=vertex.layouts(SHADOW_ATTRIBUTES, extras=extras),
        prelude=vertex.wgsl(SHADOW_ATTRIBUTES, extras=extras),
        fs_entry="fs_main" if (linear or alpha) else None,
    )


def _draw_casters(rp, draws, f, instances, base: int, alpha: bool, extras: bool = False):
    for b in draws.batches:
        gm = f.models.get(b.model)
        if alpha and gm.extras != extras:
            continue
        subs = [sm for sm in gm.submeshes if (gm.material_features[sm.material].alpha != 0) == alpha]
        if not subs:
            continue
        if alpha:
            gm.bind_vertices(rp, instances, base + b.first_instance, b.instance_count)
        else:  # depth-only: the mesh and instance streams, never the extras
            rp.set_vertex_buffer(0, gm.vertex_buffer)
            rp.set_vertex_buffer(1, instances, (base + b.first_instance) * 64, b.instance_count * 64)
            rp.set_index_buffer(gm.index_buffer, "uint32")
        for sm in subs:
            if alpha:
                rp.set_bind_group(2, gm.material_groups[sm.material])
            rp.draw_indexed(sm.index_count, b.instance_count, sm.first_index, sm.base_vertex, 0)


def shadow_uniform(sh, s, origin) -> bytes:
    """The ShadowParams uniform of the lighting pass: camera-relative matrices of every map."""
    arr = SHADOW_PARAMS.zeros()
    dir_vp = np.tile(np.eye(4), (MAX_CASCADES, 1, 1))
    cascades = CASCADE_INFO.zeros(MAX_CASCADES)
    for i, c in enumerate(sh.cascades):
        dir_vp[i] = geo.with_origin(c.view_proj, origin)
        CASCADE_INFO.set(cascades, i, texel=c.texel, depth_range=c.depth_range, split_end=c.far if math.isfinite(c.far) else 1e30)
    spot_vp = np.tile(np.eye(4), (MAX_SPOT_SHADOWS, 1, 1))
    spots = SPOT_INFO.zeros(MAX_SPOT_SHADOWS)
    for i, light in enumerate(sh.spots):
        spot_vp[i] = geo.with_origin(geo.spot_view_proj(light.position, light.direction, light.outer_angle, LOCAL_NEAR, light.range),
                                     origin)
        SPOT_INFO.set(spots, i, tan_half_fov=math.tan(math.radians(min(light.outer_angle * 1.05 + 1.0, 89.0))))
    p = s.shadows
    SHADOW_PARAMS.set(arr, 0, dir_vp=dir_vp, cascades=cascades, spot_vp=spot_vp, spots=spots, bias=p.bias, normal_bias=p.normal_bias,
                      poisson_radius=p.poisson_radius, cascade_blend=p.cascade_blend, cascade_count=max(1, len(sh.cascades)),
                      dir_map_size=p.map_size, cube_size=p.cube_size, spot_size=p.spot_size)
    return arr.tobytes()


def map_desc(size: int, layers: int) -> TextureDesc:
    return TextureDesc("depth32float", size=(size, size), layers=max(1, layers))


class _DepthPass(Pass):
    """Renders the casters into the given layers of persistent depth textures, one light view at a time."""

    sections = ("shadows",)

    def __init__(self):
        self._instances = None

    @classmethod
    def variants(cls):
        return [depth_program(lin, a, x) for lin in (False, True) for a in (False, True) for x in (False, True) if a or not x]

    def record(self, ctx):
        f = ctx.frame
        dev = ctx.device
        views = ctx.data  # [(resource, ShadowView)] to render this frame
        # each view renders relative to its own origin (the map's, not the camera's: see frame/shadows.ShadowView)
        draws = [drawlist.build(f.scene.objects, v.origin, Frustum.from_matrix(geo.with_origin(v.view_proj, v.origin)), only_casters=True)
                 for _, v in views]
        ctx.stats["casters"] = [d.stats() for d in draws]
        if self._instances is None:
            self._instances = StreamBuffer(dev, wgpu.BufferUsage.VERTEX, f"instances:{self.name}")
        chunks = [d.instances for d in draws]
        bases = np.cumsum([0] + [len(c) for c in chunks])
        inst = self._instances.write(np.concatenate(chunks) if bases[-1] else np.zeros((1, 16), np.float32))
        data = bytearray(VIEW_STRIDE * max(1, len(views)))
        for i, (_, v) in enumerate(views):
            pos = np.asarray(v.light_pos, dtype=np.float64) - v.origin
            data[i * VIEW_STRIDE: i * VIEW_STRIDE + SHADOW_VIEW.size] = SHADOW_VIEW.pack(
                view_proj=geo.with_origin(v.view_proj, v.origin), light_pos=pos, inv_range=v.inv_range)
        ubuf = f.uniform(f"shadow_views:{self.name}", bytes(data))
        for i, (res, v) in enumerate(views):
            linear = v.kind != "dir"
            group = f.bind_groups.get(VIEW_GROUP, {"u_view": (ubuf, i * VIEW_STRIDE, SHADOW_VIEW.size)})
            view = ctx.texture(res).create_view(dimension="2d", base_array_layer=v.layer, array_layer_count=1)
            rp = ctx.begin_render_pass(color_attachments=[], depth_stencil_attachment={
                "view": view, "depth_clear_value": 1.0, "depth_load_op": "clear", "depth_store_op": "store"})
            rp.set_bind_group(0, group)
            # depth-only casters first, then alpha-tested ones (without, then with the second vertex stream)
            for alpha, extras in ((False, False), (True, False), (True, True)):
                if alpha and not any(f.models.get(b.model).extras == extras for b in draws[i].batches):
                    continue
                rp.set_pipeline(depth_program(linear, alpha, extras).pipeline(dev))
                _draw_casters(rp, draws[i], f, inst, int(bases[i]), alpha, extras)
            rp.end()


class ShadowDirPass(_DepthPass):
    """The directional light's map: one camera-independent map, or 2-4 cascades."""

    name = "shadow_dir"

    def setup(self, b, f):
        sh = f.shadows
        b.read("scene_geometry")
        if not sh.enabled:
            b.off(sh.reason)
        elif not sh.has_dir:
            b.off("no directional light casts shadows")
        if not sh.has_dir:
            b.create("shadow_dir_map", map_desc(f.settings.shadows.map_size, 1))  # declared, never allocated
            return []
        layers = MAX_CASCADES if f.settings.shadows.cascades > 1 else 1
        stale = b.persistent("shadow_dir_map", map_desc(f.settings.shadows.map_size, layers), [sh.dir_key], UP_TO_DATE)
        return [("shadow_dir_map", v) for v in geo.dir_views(sh)] if stale else []


class ShadowLocalPass(_DepthPass):
    """Point-light cubes and spot maps; only the parts whose light or casters changed are re-rendered."""

    name = "shadow_local"

    def setup(self, b, f):
        sh = f.shadows
        s = f.settings.shadows
        b.read("scene_geometry")
        if not sh.enabled:
            b.off(sh.reason)
        elif not (sh.points or sh.spots):
            b.off("no point or spot light casts shadows")
        if not (sh.points or sh.spots):
            b.create("shadow_point_maps", map_desc(s.cube_size, 6))  # declared, never allocated
            return []
        views = []
        if sh.points:
            for slot in b.persistent("shadow_point_maps", map_desc(s.cube_size, 6 * len(sh.points)), sh.point_keys, UP_TO_DATE):
                views += [("shadow_point_maps", v) for v in geo.point_views(sh, slot)]
        if sh.spots:
            for slot in b.persistent("shadow_spot_maps", map_desc(s.spot_size, len(sh.spots)), sh.spot_keys, UP_TO_DATE):
                views.append(("shadow_spot_maps", geo.spot_view(sh, slot)))
        return views
