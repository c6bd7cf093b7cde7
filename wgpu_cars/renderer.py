"""The renderer: scene -> frame graph of passes -> output.

::

    Scene (pure data)            RenderSettings
        |                             |
        v                             v
    prepare (CPU, numpy)    camera-relative matrices (float64 -> float32),
                            frustum culling + instance selection (drawlist),
                            lights packed and frustum-culled (frame/lights),
                            shadow plan: which maps are stale (passes/shadow)
        |
    upload/cache            models, materials, textures, environment cube:
                            created once, keyed by content; per-frame data
                            (instances, lights, uniforms) rewritten in place
        |
    build graph             FrameGraph: every pass declares reads/writes;
                            settings and scene content enable or starve passes;
                            the graph culls, orders and allocates (frame/graph)
        |
    record + submit         each pass records into one encoder, timed with
                            timestamp queries (gpu/timing)
        |
    read back               offscreen: numpy / PNG; windowed: present

Culled passes cost nothing: no pipeline, no target, no binding.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from dataclasses import dataclass, field

import numpy as np
import wgpu

from .frame import drawlist
from .frame import lights as light_packing
from .frame.graph import FrameGraph, TextureDesc
from .gpu import textures as T
from .gpu.device import get_gpu
from .gpu.pipelines import CACHE
from .gpu.timing import PassTimer
from .gpu.uploads import BindGroupCache, ModelCache, StreamBuffer, TextureCache, TexturePool
from .passes import bloom as bloom_passes
from .passes import debug as debug_views
from .passes import environment as envmaps
from .passes.base import FRAME, FRAME_GROUP, PassContext
from .passes.debug import DebugViewPass
from .passes.gbuffer import TARGETS as GB_TARGETS
from .passes.gbuffer import GBufferPass
from .passes.ibl import IBLCache, prefilter_mip_count
from .passes.light_tiles import LightTilesPass
from .passes.light_tiles import target as light_tiles_target
from .passes.lighting import HDR, LightingPass
from .passes.post import FxaaPass, PostFilterPass, ResolvePass
from .passes.shadow import ShadowDirPass, ShadowLocalPass, ShadowMaps
from .passes.skybox import SkyboxPass
from .passes.ssao import SSAOBlurPass, SSAOPass, SSAOResources
from .passes.ssao import target as ssao_target
from .passes.tonemap import LDR, TonemapPass
from .scene.camera import Camera, Frustum
from .settings import RenderSettings, SettingsError

OUTPUTS = ("ldr", "hdr")


def debug_view_names(settings: RenderSettings | None = None) -> list[str]:
    """Every valid ``debug_view`` (numbered ones depend on the prefilter size and bloom levels)."""
    s = settings or RenderSettings()
    return debug_views.names(_prefilter_mips(s), bloom_passes.chain_levels(s.bloom.levels, s.render_scale)[0])


def _prefilter_mips(s: RenderSettings) -> int:
    return prefilter_mip_count(s.ibl.prefilter_size)


@dataclass
class FrameData:
    """What passes read while recording: prepared on the CPU for one frame."""

    settings: RenderSettings
    camera: Camera
    origin: np.ndarray
    render_size: tuple
    main_draws: drawlist.DrawList
    models: ModelCache
    instance_buffer: object
    lights: light_packing.PackedLights
    light_buffer: object
    ambient: tuple
    background: tuple
    env_rotation: tuple
    env_intensity: float
    bind_groups: BindGroupCache
    samplers: dict
    streams: dict
    device: object
    extras: dict = field(default_factory=dict)

    def uniform(self, name: str, data: bytes):
        s = self.streams.get(name)
        if s is None:
            s = StreamBuffer(self.device, wgpu.BufferUsage.UNIFORM, f"uniform:{name}")
            self.streams[name] = s
        return s.write(data)


def _as_overrides(settings) -> dict:
    if settings is None:
        return {}
    if isinstance(settings, RenderSettings):
        default = RenderSettings().to_dict()
        return {k: v for k, v in settings.to_dict().items() if default[k] != v}
    if isinstance(settings, dict):
        RenderSettings().with_overrides(settings)  # validate now, with the clear message
        return dict(settings)
    if isinstance(settings, (list, tuple)):
        RenderSettings.from_strings(settings)  # validate now, with the clear message
        return {k.strip(): v.strip() for k, v in (item.split("=", 1) for item in settings)}
    raise SettingsError(f"settings must be a RenderSettings, a dict or a list of 'key=value', got {type(settings).__name__}")


def _one_frame_at_a_time(method):
    """Hold the renderer's lock for the call (see :class:`Renderer`, threads)."""

    @functools.wraps(method)
    def locked(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)

    return locked


class Renderer:
    """Offscreen (and windowed, via the viewer) deferred renderer.

    ``settings`` (a :class:`RenderSettings`, a ``{key: value}`` dict or a list
    of ``"key=value"``) override the scene's own settings, which override the
    defaults.

    Threads: one frame at a time. ``render``, ``render_hdr``, ``render_texture``
    and ``read_resource`` hold a per-renderer lock (re-entrant), so calls from
    several threads are serialised and each returns its own complete frame;
    its read-back cannot interleave with another frame's work (the frame's
    buffers, the instance and light streams and the pass timer are shared by
    every frame). A texture from ``render_texture`` is valid only until the
    next frame, so threads that want pixels call ``render``/``render_hdr``.
    For frames in parallel, use one renderer per thread.
    """

    def __init__(self, size=(1280, 720), settings=None, gpu=None, cache_dir=None):
        """``cache_dir``: where IBL maps are cached (default: the user cache dir); ``False`` disables the disk cache."""
        self._lock = threading.RLock()
        self.gpu = gpu or get_gpu()
        self.device = self.gpu.device
        self.size = self._check_size(size)
        self.overrides = _as_overrides(settings)
        limit = self.gpu.limits.get("max-texture-dimension-2d", 8192)
        self.textures = TextureCache(self.device, limit)
        self.models = ModelCache(self.device, self.textures)
        self.pool = TexturePool(self.device)
        self.bind_groups = BindGroupCache(self.device)
        self.streams: dict = {}
        self.instances = StreamBuffer(self.device, wgpu.BufferUsage.VERTEX, "instances")
        self.light_stream = StreamBuffer(self.device, wgpu.BufferUsage.UNIFORM, "lights")
        self.frame_stream = StreamBuffer(self.device, wgpu.BufferUsage.UNIFORM, "frame")
        self.timer = PassTimer(self.device, self.gpu.has("timestamp-query"))
        self.samplers = {"linear": T.linear_sampler(self.device), "nearest": T.nearest_sampler(self.device),
                         "shadow": T.comparison_sampler(self.device), "shadow_hard": T.comparison_sampler(self.device, filtered=False)}
        self.shadows = ShadowMaps(self.device)
        self.ssao = SSAOResources(self.device)
        self.ibl = IBLCache(self.device, cache_dir)
        self._env_cache: dict = {}
        self._render_size = None
        self.frame_index = 0
        self.last_stats: dict = {}
        self.last_graph = None
        self.last_resources: dict = {}
        self.last_frame = None
        # True: no two transients share a texture, so read_resource() sees every
        # target as its pass left it (tests, debugging); costs memory.
        self.keep_resources = False

    @staticmethod
    def _check_size(size) -> tuple:
        try:
            w, h = size
            if any(isinstance(v, bool) or not float(v).is_integer() for v in (w, h)):
                raise ValueError
            w, h = int(w), int(h)
        except (TypeError, ValueError, OverflowError):
            raise SettingsError(f"size must be (width, height) in whole pixels, got {size!r}") from None
        if w < 1 or h < 1 or w > 16384 or h > 16384:
            raise SettingsError(f"size must be between 1x1 and 16384x16384, got {w}x{h}")
        return (w, h)

    @_one_frame_at_a_time
    def resize(self, size) -> None:
        self.size = self._check_size(size)

    def settings_for(self, scene) -> RenderSettings:
        s = RenderSettings()
        if scene is not None and scene.settings:
            s = s.with_overrides(scene.settings, source=f"scene {scene.name!r}")
        return s.with_overrides(self.overrides) if self.overrides else s

    # -- public API ----------------------------------------------------------
    @_one_frame_at_a_time
    def render(self, scene, camera: Camera | None = None, debug_view: str | None = None) -> np.ndarray:
        """Render to display-encoded (H, W, 4) uint8."""
        tex = self.render_texture(scene, camera, "ldr", debug_view)
        return T.read(self.device, tex)

    @_one_frame_at_a_time
    def render_hdr(self, scene, camera: Camera | None = None) -> np.ndarray:
        """Render the linear HDR image (before bloom and tone mapping), (H, W, 4) float32."""
        return T.read(self.device, self.render_texture(scene, camera, "hdr"))

    @_one_frame_at_a_time
    def read_resource(self, name: str) -> np.ndarray:
        """Read back a resource of the last frame (e.g. ``gb_normal``), for tests and tools."""
        tex = self.last_resources[name]
        return T.read(self.device, tex)

    # -- one frame ---------------------------------------------------------
    @_one_frame_at_a_time
    def render_texture(self, scene, camera=None, output: str = "ldr", debug_view: str | None = None, cull_camera: Camera | None = None):
        """Render one frame; returns the output texture (valid until the next frame).

        ``cull_camera``: cull objects, instances and lights against this camera's
        frustum instead of the view's (the viewer's culling freeze: lock it, fly
        out, and see what is culled).
        """
        t0 = time.perf_counter()
        if output not in OUTPUTS:
            raise SettingsError(f"output must be one of {OUTPUTS}, got {output!r}")
        settings = self.settings_for(scene)
        view = None
        if debug_view is not None:
            try:
                view = debug_views.resolve(debug_view, _prefilter_mips(settings), bloom_passes.chain_levels(settings.bloom.levels, settings.render_scale)[0])
            except KeyError:
                raise SettingsError(f"unknown debug view {debug_view!r}; valid: {', '.join(debug_view_names(settings))}") from None
        frame = self._prepare(scene, camera, settings, cull_camera)
        graph = self._build_graph(scene, settings, frame, output, debug_view, view)
        compiled = graph.compile(alias=not self.keep_resources)
        created_before = (CACHE.pipelines_created, self.bind_groups.created, self.pool.created)
        slot_tex = self.pool.acquire(compiled.slot_descs, frame.render_size)
        resources = {name: slot_tex[sid] for name, sid in compiled.slots.items()}
        for name in compiled.available:
            if name not in resources:
                try:
                    resources[name] = graph.imported(name)
                except KeyError:
                    pass
        t_prep = time.perf_counter()
        frame_group = self.bind_groups.get(FRAME_GROUP, {"u_frame": self._frame_uniform(frame)})
        enc = self.device.create_command_encoder(label=f"frame {self.frame_index}")
        self.timer.begin_frame()
        cpu_timed = not self.timer.gpu
        for node in compiled.order:
            ctx = PassContext(self.device, enc, resources, frame_group, frame, self.timer, node.name,
                              frozenset(r for r in node.optional if r in compiled.available))
            node.obj.record(ctx)
            if cpu_timed:
                self.timer.time_cpu(node.name, lambda e=enc: self.device.queue.submit([e.finish()]))
                enc = self.device.create_command_encoder(label=f"frame {self.frame_index}")
        self.timer.resolve(enc)
        self.device.queue.submit([enc.finish()])
        ms = self.timer.collect()
        t_end = time.perf_counter()
        out_name = graph._outputs[-1]
        self.last_graph = compiled
        self.last_resources = resources
        self.last_frame = frame
        self.last_stats = self._stats(compiled, ms, frame, settings, created_before, (t_prep - t0, t_end - t_prep))
        self.frame_index += 1
        return resources[out_name]

    def _prepare(self, scene, camera, settings, cull_camera: Camera | None = None) -> FrameData:
        w, h = self.size
        scale = settings.render_scale
        rsize = (max(1, int(round(w * scale))), max(1, int(round(h * scale))))
        if rsize != self._render_size:
            self.pool.clear()
            self.bind_groups.clear()
            self._render_size = rsize
        if settings.textures.anisotropy != self.models.anisotropy:
            self.models = ModelCache(self.device, self.textures, settings.textures.anisotropy)
        cam = camera or scene.camera or scene.frame_camera()
        origin = cam.eye
        rot = cam.rotation()
        proj = cam.projection(w / h)
        vp = proj @ rot
        frustum = Frustum.from_matrix(vp)
        if cull_camera is not None:
            t = np.eye(4)
            t[:3, 3] = origin  # the frozen frustum, in this frame's camera-relative coordinates
            frustum = Frustum.from_matrix(cull_camera.projection(w / h) @ cull_camera.view() @ t)
        cull = frustum if settings.culling.frustum else None
        draws = drawlist.build(scene.objects, origin, cull)
        plan = self.shadows.plan(scene, settings, cam, w / h)
        shadow_draws = self.shadows.build_draws(plan, scene.objects, origin)
        # one instance buffer per frame: the camera's instances, then each shadow view's
        chunks, base = [draws.instances], len(draws.instances)
        for v in plan.dir_views + plan.local_views:
            v.base = base
            chunks.append(v.draws.instances)
            base += len(v.draws.instances)
        inst = np.concatenate(chunks) if base else np.zeros((1, 16), np.float32)
        inst_buf = self.instances.write(inst)
        packed = light_packing.pack(scene.lights, origin, frustum if settings.culling.frustum else _everything(),
                                    rsize, settings.lighting.tile_size, shadow_slots=plan.slots)
        light_buf = self.light_stream.write(packed.data)
        env = scene.environment
        rot_rad = math.radians(settings.environment.rotation)
        self._scene_radius = float(np.linalg.norm(np.subtract(*scene.bounds()[::-1]))) * 0.5 or 1.0
        frame = FrameData(
            settings=settings, camera=cam, origin=origin, render_size=rsize, main_draws=draws, models=self.models,
            instance_buffer=inst_buf, lights=packed, light_buffer=light_buf,
            ambient=tuple(np.asarray(scene.ambient, dtype=np.float64) * settings.lighting.ambient),
            background=tuple(scene.background) if env is None else (0.0, 0.0, 0.0),
            env_rotation=(math.cos(rot_rad), math.sin(rot_rad)), env_intensity=settings.environment.intensity,
            bind_groups=self.bind_groups, samplers=self.samplers, streams=self.streams, device=self.device,
        )
        frame.extras["view_rot"] = rot
        frame.extras["proj"] = proj
        frame.extras["frustum"] = frustum
        frame.extras["shadow_plan"] = plan
        frame.extras["shadow_draws"] = shadow_draws
        if plan.enabled:
            frame.extras["shadow_uniform"] = self.shadows.uniform(plan, settings, origin)
        return frame

    def _frame_uniform(self, f: FrameData):
        rot = f.extras["view_rot"]
        proj = f.extras["proj"]
        vp = proj @ rot
        w, h = f.render_size
        data = FRAME.pack(
            view=rot, proj=proj, view_proj=vp, inv_view_proj=np.linalg.inv(vp), inv_proj=np.linalg.inv(proj), inv_view=rot.T,
            camera_pos=(*f.origin, 1.0), viewport=(w, h, 1.0 / w, 1.0 / h),
            clip=(f.camera.near, f.camera.far, float(self.frame_index), self._scene_radius),
        )
        return self.frame_stream.write(data)

    def _environment_cube(self, env, settings):
        key = (env.content_hash, settings.environment.cube_size)
        cube = self._env_cache.get(key)
        if cube is None:
            cube = envmaps.build_cube(self.device, env, settings.environment.cube_size, self.gpu.limits.get("max-texture-dimension-2d", 8192))
            self._env_cache[key] = cube
        return cube

    # -- the graph -------------------------------------------------------------
    def _build_graph(self, scene, s: RenderSettings, frame: FrameData, output: str, debug_view: str | None, view=None) -> FrameGraph:
        g = FrameGraph()
        g.import_resource("scene_geometry", True)
        g.import_resource("scene_lights", True)
        ibl_res = ("ibl_irradiance", "ibl_prefilter", "brdf_lut")
        if scene.environment is not None:
            cube = self._environment_cube(scene.environment, s)
            g.import_resource("env_cube", cube)
            if s.ibl.enabled:
                maps = self.ibl.get(scene.environment, cube, s)
                frame.extras["ibl"] = {"source": maps.source, "ms": round(maps.ms, 1)}
                for name, tex in zip(ibl_res, (maps.irradiance, maps.prefilter, maps.lut)):
                    g.import_resource(name, tex)
            else:
                for name in ibl_res:
                    g.import_resource(name, None, "ibl.enabled=false")
        else:
            g.import_resource("env_cube", None, "scene has no environment")
            for name in ibl_res:
                g.import_resource(name, None, "scene has no environment")
        for name, desc in GB_TARGETS.items():
            g.declare(name, desc)
        g.declare("hdr", HDR)
        g.declare("ldr", LDR)
        out_w, out_h = self.size
        scaled = frame.render_size != self.size

        emissive = any(b.model.emits for b in frame.main_draws.batches) or debug_view == "emissive"
        if not emissive:
            g.note("gb_emissive", "folded away: no emissive material in view, so the G-buffer writes no emissive target")
        gb = GBufferPass(emissive, s.culling.face, s.lighting.specular_aa)
        g.add_pass("gbuffer", gb, **_io(gb))
        g.declare("light_tiles", light_tiles_target(frame.lights.tiles_x, frame.lights.tiles_y))
        lt = LightTilesPass()
        g.add_pass("light_tiles", lt, **_io(lt))
        self._add_shadow_passes(g, frame.extras["shadow_plan"])
        g.declare("ssao_raw", ssao_target(s.ssao.resolution))
        g.declare("ssao", ssao_target(s.ssao.resolution))
        ao = SSAOPass(s, self.ssao)
        g.add_pass("ssao", ao, **_io(ao), enabled=s.ssao.enabled, reason="ssao.enabled=false")
        ab = SSAOBlurPass(s)
        g.add_pass("ssao_blur", ab, **_io(ab), enabled=s.ssao.enabled, reason="ssao.enabled=false")
        mode = {"lighting_direct": "direct", "light_count": "light_count", "shadow_factor": "shadow_factor", "cascades": "cascades"}.get(debug_view, "lit")
        gaussian = s.bloom.mode == "gaussian" and mode == "lit"
        lp = LightingPass(s.lighting.model, emissive, mode, s.shadows.filter, s.ssao.resolution == "half", s.ibl.multiscatter,
                          s.bloom.threshold if gaussian else None)
        if s.bloom.mode == "gaussian":
            g.declare("bright", HDR)  # written by the lighting pass when it renders the lit image
        g.add_pass("lighting", lp, **_io(lp))
        sky = SkyboxPass()
        g.add_pass("skybox", sky, **_io(sky), enabled=mode == "lit", reason=f"debug view {debug_view}")

        strength = self._add_bloom(g, s, debug_view)
        tm = TonemapPass(s.tonemap.operator, s.output.encoding, s.tonemap.exposure, bloom_strength=strength)
        g.add_pass("tonemap", tm, **_io(tm))
        cur = "ldr"
        if debug_view is not None:
            needs = view.input
            if debug_view.startswith("bloom_mip_") and s.bloom.mode != "mips":
                raise SettingsError(f"debug view {debug_view!r} shows a level of the bloom mip chain, "
                                    f"which these settings do not produce (bloom.mode is not mips)")
            if needs and not g.knows(needs):
                raise SettingsError(f"debug view {debug_view!r} shows {needs}, which these settings do not produce")
            g.declare("debug_out", LDR)
            dv = DebugViewPass(view)
            g.add_pass("debug_view", dv, **_io(dv))
            cur = "debug_out"
        g.declare("ldr_post", LDR)
        pf = PostFilterPass(s.post.filter if s.post.filter != "none" else "grayscale", cur, "ldr_post")
        post_on = s.post.filter != "none" and debug_view is None
        g.add_pass("post_filter", pf, **_io(pf), enabled=post_on, reason="post.filter=none" if debug_view is None else "debug view")
        if post_on:
            cur = "ldr_post"
        g.declare("ldr_out", TextureDesc(LDR.format, size=(out_w, out_h)))
        rv = ResolvePass(cur, "ldr_out", LDR.format)
        g.add_pass("resolve", rv, **_io(rv), enabled=scaled, reason="render_scale=1")
        if scaled:
            cur = "ldr_out"
        g.declare("ldr_aa", TextureDesc(LDR.format, size=(out_w, out_h)))
        fx = FxaaPass(cur, "ldr_aa")
        fxaa_on = s.aa == "fxaa" and debug_view is None
        g.add_pass("fxaa", fx, **_io(fx), enabled=fxaa_on, reason="aa=none" if debug_view is None else "debug view")
        if fxaa_on:
            cur = "ldr_aa"
        if output == "hdr":
            cur = "hdr"
            if scaled:
                g.declare("hdr_out", TextureDesc(HDR.format, size=(out_w, out_h)))
                rh = ResolvePass("hdr", "hdr_out", HDR.format, name="resolve_hdr")
                g.add_pass("resolve_hdr", rh, **_io(rh))
                cur = "hdr_out"
        g.output(cur)
        return g

    def _add_bloom(self, g: FrameGraph, s, debug_view) -> float:
        """Declare the bloom targets and pass for the mode; returns the tone mapper's bloom strength."""
        b = s.bloom
        if b.mode == "gaussian":
            for name, desc in bloom_passes.gaussian_targets(b.resolution).items():
                g.declare(name, desc)
            spacing = s.render_scale * (0.5 if b.resolution == "half" else 1.0)
            bp = bloom_passes.GaussianBloomPass(b.iterations, spacing)
            g.add_pass("bloom", bp, **_io(bp))
            return b.intensity
        if b.mode == "mips":
            levels, radius = bloom_passes.chain_levels(b.levels, s.render_scale)
            for name, desc in bloom_passes.mip_targets(levels).items():
                g.declare(name, desc)
            bp = bloom_passes.MipBloomPass(levels, b.threshold, b.knee, b.radius * radius)
            g.add_pass("bloom", bp, **_io(bp))
            return b.intensity / levels
        g.add_pass("bloom", None, reads=("hdr",), writes=("bloom",), enabled=False, reason="bloom.mode=off")
        g.import_resource("bloom", None, "bloom.mode=off")
        return 0.0

    def _add_shadow_passes(self, g: FrameGraph, plan) -> None:
        """Shadow maps are persistent (imported) resources: a depth pass runs only when they are stale."""
        if not plan.enabled:
            for res in ("shadow_dir_map", "shadow_point_maps", "shadow_spot_maps"):
                g.import_resource(res, None, plan.reason)
            g.add_pass("shadow_dir", None, reads=("scene_geometry",), writes=("shadow_dir_map",), enabled=False, reason=plan.reason)
            g.add_pass("shadow_local", None, reads=("scene_geometry",), writes=("shadow_point_maps", "shadow_spot_maps"), enabled=False, reason=plan.reason)
            return
        g.import_resource("shadow_dir_map", self.shadows.dir_tex if plan.has_dir else None, plan.dir_reason)
        g.import_resource("shadow_point_maps", self.shadows.point_tex if plan.points else None, "no point light casts shadows")
        g.import_resource("shadow_spot_maps", self.shadows.spot_tex if plan.spots else None, "no spot light casts shadows")
        dp = ShadowDirPass(plan.dir_views, self.shadows, plan)
        g.add_pass("shadow_dir", dp, **_io(dp), enabled=bool(plan.dir_views), reason=plan.dir_reason)
        writes = tuple(r for r, on in (("shadow_point_maps", plan.points), ("shadow_spot_maps", plan.spots)) if on) or ("shadow_point_maps",)
        lp = ShadowLocalPass(plan.local_views, self.shadows, writes, plan)
        g.add_pass("shadow_local", lp, **_io(lp), enabled=bool(plan.local_views), reason=plan.local_reason)

    # -- stats -----------------------------------------------------------------
    def _stats(self, compiled, ms, frame: FrameData, s, created_before, cpu) -> dict:
        passes = {}
        for node in compiled.order:
            passes[node.name] = {"ran": True, "ms": round(ms.get(node.name, float("nan")), 3)}
        for name, why in compiled.culled.items():
            passes[name] = {"ran": False, "reason": why}
        total = sum(v for v in ms.values())
        return {
            "size": list(self.size),
            "render_size": list(frame.render_size),
            "timing": "gpu-timestamps" if self.timer.gpu else "cpu-per-pass",
            "frame_gpu_ms": round(total, 3),
            "cpu_prepare_ms": round(cpu[0] * 1e3, 3),
            "cpu_record_submit_ms": round(cpu[1] * 1e3, 3),
            "passes": passes,
            "culling": frame.main_draws.stats(),
            "shadow_culling": [d.stats() for d in frame.extras["shadow_draws"]],
            "lights": frame.lights.stats(),
            "notes": compiled.notes,
            "ibl": frame.extras.get("ibl", {"source": "none"}),
            "transient_textures": len(compiled.slot_descs),
            "created_this_frame": {
                "pipelines": CACHE.pipelines_created - created_before[0],
                "bind_groups": self.bind_groups.created - created_before[1],
                "textures": self.pool.created - created_before[2],
            },
            "settings": {k: v for k, v in s.to_dict().items()},
        }


def _io(p) -> dict:
    return {"reads": p.reads, "writes": p.writes, "optional": p.optional}


def _everything() -> Frustum:
    """A frustum that contains everything (culling switched off)."""
    return Frustum(np.array([[0.0, 0.0, 0.0, 1.0]] * 6))
