"""Shadow maps: planning (what must be re-rendered), the depth passes, and the lookup uniforms.

* Directional: one light (the first directional light with ``cast_shadows``),
  ``shadows.cascades`` layers of a depth32float 2D array, ortho views fitted by
  :mod:`wgpu_cars.frame.shadows`.
* Point lights: a depth cube per light (6 layers of a cube array) storing
  distance / range; spot lights: one perspective layer each, same encoding.

The maps persist across frames. :meth:`ShadowMaps.plan` compares the lights,
the casters (identity, version and a hash of their transforms) and the fitted
matrices with what the maps were rendered from; when nothing changed, the
depth pass is culled by the frame graph with the reason "up to date" and the
lighting pass reads last frame's maps. Camera motion alone re-renders only
cascades (they follow the camera).
"""

from __future__ import annotations

import hashlib
import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import wgpu

from ..frame import drawlist
from ..frame import shadows as geo
from ..gpu import bindings as B
from ..gpu import textures as T
from ..gpu.pipelines import RenderProgram, freeze
from ..gpu.uniforms import Struct
from ..gpu.uploads import INSTANCE_LAYOUT, MATERIAL_GROUP
from ..scene.camera import Frustum
from .base import Pass

MAX_CASCADES = 4
MAX_POINT_SHADOWS = 8
MAX_SPOT_SHADOWS = 8
LOCAL_NEAR = 0.02
FILTERS = {"hard": 0, "pcf": 1, "poisson": 2}

SHADOW_VIEW = Struct("ShadowView", [("view_proj", "mat4x4f"), ("light", "vec4f")])  # light: camera-relative position, 1/range
VIEW_GROUP = B.BindGroupSpec("shadow_view", [B.uniform("u_view", SHADOW_VIEW, B.VS | B.FS)])
VIEW_STRIDE = 256  # min uniform offset alignment is 256 on most hardware

SHADOW_PARAMS = Struct(
    "ShadowParams",
    [
        ("dir_vp", f"array<mat4x4f, {MAX_CASCADES}>"),  # camera-relative world -> cascade clip
        ("dir_info", f"array<vec4f, {MAX_CASCADES}>"),  # texel (world), depth range (world), slice end (view distance), 0
        ("spot_vp", f"array<mat4x4f, {MAX_SPOT_SHADOWS}>"),
        ("spot_info", f"array<vec4f, {MAX_SPOT_SHADOWS}>"),  # tan(half fov), 0, 0, 0
        ("params", "vec4f"),  # bias (texels), normal bias (texels), Poisson radius (texels), cascade blend
        ("counts", "vec4u"),  # cascades, 0, directional map size, cube face size
        ("local", "vec4f"),  # 0, spot map size, 0, 0
    ],
)

# position (location 0) and uv (location 2) of the 56-byte vertex, plus the instance matrix
SHADOW_VERTEX = freeze({
    "array_stride": 56, "step_mode": "vertex",
    "attributes": [{"format": "float32x3", "offset": 0, "shader_location": 0}, {"format": "float32x2", "offset": 24, "shader_location": 2}],
})


def depth_program(linear: bool, alpha: bool) -> RenderProgram:
    return RenderProgram.create(
        "passes/shadow_depth.wgsl",
        [VIEW_GROUP, None, MATERIAL_GROUP if alpha else None],
        flags={"FRAGMENT": linear or alpha, "LINEAR_DEPTH": linear, "ALPHA_TEST": alpha},
        depth_format="depth32float", depth_write=True, depth_compare="less",
        cull_mode="none",  # single-sided casters (planes, cards) still cast; cube faces are mirrored
        vertex_buffers=(SHADOW_VERTEX, INSTANCE_LAYOUT),
        fs_entry="fs_main" if (linear or alpha) else None,
    )


@dataclass
class ShadowView:
    kind: str  # dir | point | spot
    layer: int
    view_proj: np.ndarray  # world
    light_pos: np.ndarray
    inv_range: float
    draws: drawlist.DrawList | None = None
    base: int = 0  # offset of this view's instances in the frame's instance buffer


@dataclass
class ShadowPlan:
    enabled: bool
    reason: str  # why there are no shadows, when disabled
    dir_light: object = None
    cascades: list = field(default_factory=list)
    points: list = field(default_factory=list)  # Light objects with a cube slot (index = slot)
    spots: list = field(default_factory=list)
    dir_views: list = field(default_factory=list)  # views to render this frame
    local_views: list = field(default_factory=list)
    dir_reason: str = ""  # why the directional pass is not run (cached / no light)
    local_reason: str = ""
    slots: dict = field(default_factory=dict)  # id(light) -> slot for the Light struct
    # what the maps will hold once the passes run; committed by the passes, so a
    # frame whose graph culls them (a debug view) does not mark stale maps fresh
    dir_key: object = None
    local_keys: dict = field(default_factory=dict)

    @property
    def has_dir(self) -> bool:
        return self.dir_light is not None and bool(self.cascades)


def _caster_signature(objects) -> str:
    h = hashlib.sha1()
    for o in objects:
        if o.cast_shadows:
            h.update(f"{id(o)}:{o.model.uid}:{o.version}:{o.transforms.shape}".encode())
            h.update(o.transforms.tobytes())
    return h.hexdigest()


def _light_key(l) -> tuple:
    return (l.kind, l.position, l.direction, l.range, l.outer_angle, l.cast_shadows)


class ShadowMaps:
    """Persistent shadow textures and what they were rendered from."""

    def __init__(self, device):
        self.device = device
        self.dir_tex = None
        self.point_tex = None
        self.spot_tex = None
        self._dir_key = None
        self._local_keys: dict = {}
        self.renders = {"dir": 0, "local": 0}  # how often each pass actually rendered (tests)

    def _texture(self, attr, size, layers, label):
        tex = getattr(self, attr)
        if tex is None or tex.width != size or tex.depth_or_array_layers != layers:
            if tex is not None:
                tex.destroy()
            tex = T.create(self.device, (size, size), "depth32float",
                           wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.COPY_SRC,
                           layers=layers, label=label)
            setattr(self, attr, tex)
            if attr == "dir_tex":
                self._dir_key = None
            else:
                self._local_keys = {k: v for k, v in self._local_keys.items() if k[0] != attr}
        return tex

    def plan(self, scene, s, camera, aspect: float) -> ShadowPlan:
        sh = s.shadows
        casters = [o for o in scene.objects if o.cast_shadows]
        lights = [l for l in scene.lights if l.cast_shadows]
        if not sh.enabled:
            return ShadowPlan(False, "shadows.enabled=false")
        if not lights:
            return ShadowPlan(False, "no light casts shadows")
        if not casters:
            return ShadowPlan(False, "no object casts shadows")
        plan = ShadowPlan(True, "")
        sig = _caster_signature(scene.objects)
        boxes = [o.world_aabbs() for o in casters]
        caster_boxes = (np.concatenate([b[0] for b in boxes]), np.concatenate([b[1] for b in boxes]))
        receiver = scene.bounds()
        # directional
        dirs = [l for l in lights if l.kind == "directional"]
        if len(dirs) > 1:
            warnings.warn(f"{len(dirs)} directional lights cast shadows; only the first ({dirs[0].name or 'unnamed'}) gets a shadow map", stacklevel=3)
        if dirs:
            light = dirs[0]
            if sh.cascades == 1:
                c = geo.fit_static(light.direction, caster_boxes, receiver, sh.map_size)
                cascades = [c] if c is not None else []
            else:
                cascades = geo.fit_cascades(light.direction, camera, aspect, caster_boxes, sh.map_size, sh.cascades, sh.split_lambda, sh.max_distance)
            if cascades:
                plan.dir_light = light
                plan.cascades = cascades
                plan.slots[id(light)] = 0
                self._texture("dir_tex", sh.map_size, MAX_CASCADES if sh.cascades > 1 else 1, "shadow_dir")
                key = (sig, _light_key(light), sh.map_size, sh.cascades, tuple(np.round(c.view_proj, 9).tobytes() for c in cascades))
                if key != self._dir_key:
                    plan.dir_views = [ShadowView("dir", i, c.view_proj, np.zeros(3), 0.0) for i, c in enumerate(cascades)]
                    plan.dir_key = key
                else:
                    plan.dir_reason = "up to date: no light or shadow caster changed since the last render"
        if plan.dir_light is None:
            plan.dir_reason = "no directional light casts shadows"
        # point and spot
        points = [l for l in lights if l.kind == "point"]
        spots = [l for l in lights if l.kind == "spot"]
        for kind, lst, cap in (("point", points, MAX_POINT_SHADOWS), ("spot", spots, MAX_SPOT_SHADOWS)):
            if len(lst) > cap:
                warnings.warn(f"{len(lst)} {kind} lights cast shadows; the first {cap} get shadow maps", stacklevel=3)
        plan.points, plan.spots = points[:MAX_POINT_SHADOWS], spots[:MAX_SPOT_SHADOWS]
        if plan.points:
            self._texture("point_tex", sh.cube_size, 6 * len(plan.points), "shadow_point")
        if plan.spots:
            self._texture("spot_tex", sh.spot_size, len(plan.spots), "shadow_spot")
        for slot, l in enumerate(plan.points):
            plan.slots[id(l)] = slot
            key = (sig, _light_key(l), sh.cube_size)
            if self._local_keys.get(("point_tex", slot)) != key:
                plan.local_keys[("point_tex", slot)] = key
                for face in range(6):
                    vp = geo.cube_face_view_proj(l.position, face, LOCAL_NEAR, l.range)
                    plan.local_views.append(ShadowView("point", 6 * slot + face, vp, np.asarray(l.position), 1.0 / l.range))
        for slot, l in enumerate(plan.spots):
            plan.slots[id(l)] = slot
            key = (sig, _light_key(l), sh.spot_size)
            if self._local_keys.get(("spot_tex", slot)) != key:
                plan.local_keys[("spot_tex", slot)] = key
                vp = geo.spot_view_proj(l.position, l.direction, l.outer_angle, LOCAL_NEAR, l.range)
                plan.local_views.append(ShadowView("spot", slot, vp, np.asarray(l.position), 1.0 / l.range))
        if not (plan.points or plan.spots):
            plan.local_reason = "no point or spot light casts shadows"
        elif not plan.local_views:
            plan.local_reason = "up to date: no light or shadow caster changed since the last render"
        return plan

    def commit(self, plan: ShadowPlan, kind: str) -> None:
        """Record what the maps now hold (called by the depth pass that rendered them)."""
        if kind == "dir":
            self._dir_key = plan.dir_key
        else:
            self._local_keys.update(plan.local_keys)

    def build_draws(self, plan: ShadowPlan, objects, origin) -> list:
        """Cull casters per view (light frustum); returns the draw lists in view order."""
        out = []
        for v in plan.dir_views + plan.local_views:
            vp_rel = geo.with_origin(v.view_proj, origin)
            v.draws = drawlist.build(objects, origin, Frustum.from_matrix(vp_rel), only_casters=True)
            out.append(v.draws)
        return out

    def uniform(self, plan: ShadowPlan, s, origin) -> bytes:
        arr = SHADOW_PARAMS.zeros()
        dir_vp = np.tile(np.eye(4), (MAX_CASCADES, 1, 1))
        info = np.zeros((MAX_CASCADES, 4))
        for i, c in enumerate(plan.cascades):
            dir_vp[i] = geo.with_origin(c.view_proj, origin)
            info[i] = (c.texel, c.depth_range, c.far if math.isfinite(c.far) else 1e30, 0.0)
        spot_vp = np.tile(np.eye(4), (MAX_SPOT_SHADOWS, 1, 1))
        spot_info = np.zeros((MAX_SPOT_SHADOWS, 4))
        for i, l in enumerate(plan.spots):
            spot_vp[i] = geo.with_origin(geo.spot_view_proj(l.position, l.direction, l.outer_angle, LOCAL_NEAR, l.range), origin)
            spot_info[i, 0] = math.tan(math.radians(min(l.outer_angle * 1.05 + 1.0, 89.0)))
        sh = s.shadows
        SHADOW_PARAMS.set(arr, 0, dir_vp=dir_vp, dir_info=info, spot_vp=spot_vp, spot_info=spot_info,
                          params=(sh.bias, sh.normal_bias, sh.poisson_radius, sh.cascade_blend),
                          counts=(max(1, len(plan.cascades)), 0, sh.map_size, sh.cube_size), local=(0.0, float(sh.spot_size), 0.0, 0.0))
        return arr.tobytes()


class _DepthPass(Pass):
    kind = ""

    def __init__(self, name, views, maps, tex, writes, plan):
        self.name = name
        self.maps = maps
        self.plan = plan
        self.views = views
        self.tex = tex
        self.reads = ("scene_geometry",)
        self.writes = writes

    @classmethod
    def variants(cls):
        return [depth_program(lin, a) for lin in (False, True) for a in (False, True)]

    def record(self, ctx):
        f = ctx.frame
        dev = ctx.device
        data = bytearray(VIEW_STRIDE * max(1, len(self.views)))
        for i, v in enumerate(self.views):
            pos = np.asarray(v.light_pos, dtype=np.float64) - f.origin
            data[i * VIEW_STRIDE : i * VIEW_STRIDE + SHADOW_VIEW.size] = SHADOW_VIEW.pack(view_proj=geo.with_origin(v.view_proj, f.origin), light=(*pos, v.inv_range))
        ubuf = f.uniform(f"shadow_views:{self.name}", bytes(data))
        for i, v in enumerate(self.views):
            linear = v.kind != "dir"
            group = f.bind_groups.get(VIEW_GROUP, {"u_view": (ubuf, i * VIEW_STRIDE, SHADOW_VIEW.size)})
            view = self.tex(v.kind).create_view(dimension="2d", base_array_layer=v.layer, array_layer_count=1)
            rp = ctx.begin_render_pass(color_attachments=[], depth_stencil_attachment={
                "view": view, "depth_clear_value": 1.0, "depth_load_op": "clear", "depth_store_op": "store"})
            rp.set_bind_group(0, group)
            for alpha in (False, True):  # depth-only casters first, then alpha-tested ones
                rp.set_pipeline(depth_program(linear, alpha).pipeline(dev))
                _draw_casters(rp, v, f, alpha)
            rp.end()
        self.maps.renders[self.kind] += 1
        self.maps.commit(self.plan, self.kind)


def _draw_casters(rp, view, f, alpha: bool):
    for b in view.draws.batches:
        gm = f.models.get(b.model)
        rp.set_vertex_buffer(0, gm.vertex_buffer)
        rp.set_vertex_buffer(1, f.instance_buffer, (view.base + b.first_instance) * 64, b.instance_count * 64)
        rp.set_index_buffer(gm.index_buffer, "uint32")
        for sm in gm.submeshes:
            if (gm.material_features[sm.material][1] != 0) != alpha:
                continue
            if alpha:
                rp.set_bind_group(2, gm.material_groups[sm.material])
            rp.draw_indexed(sm.index_count, b.instance_count, sm.first_index, sm.base_vertex, 0)


class ShadowDirPass(_DepthPass):
    kind = "dir"

    def __init__(self, views, maps: ShadowMaps, plan: ShadowPlan):
        super().__init__("shadow_dir", views, maps, lambda kind: maps.dir_tex, ("shadow_dir_map",), plan)


class ShadowLocalPass(_DepthPass):
    kind = "local"

    def __init__(self, views, maps: ShadowMaps, writes, plan: ShadowPlan):
        super().__init__("shadow_local", views, maps, lambda kind: maps.point_tex if kind == "point" else maps.spot_tex, writes, plan)
