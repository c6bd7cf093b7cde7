"""The renderer: scene -> frame graph of passes -> output.

::

    Scene (pure data)     settings layers: default < preset < scene < user < live
        |                             |  resolved once per frame (settings.resolve)
        v                             v
    prepare (CPU, numpy)    camera-relative matrices (float64 -> float32),
                            frustum culling + instance selection (drawlist),
                            shadow setup: which lights cast, cascades, content keys (frame/shadows),
                            lights packed and frustum-culled (frame/lights)
        |
    scene inputs            environment cube, IBL maps: made once, keyed by content
                            (disk cache), imported into the graph as typed ids
        |
    build graph             every pass of PASSES, in order, declares itself in its setup
                            (reads, writes, targets, persistent textures, why it is off;
                            typed ids of frame/resources); the graph culls, orders and
                            allocates (frame/graph)
        |
    upload                  one stage, before any pass records: the models and materials
                            of every draw list (created once, keyed by content), the
                            instance and light streams and the Frame uniform (rewritten
                            in place), and each running pass's own uploads (pass.upload)
        |
    record + submit         each pass that runs records into one encoder, timed with
                            timestamp queries (gpu/timing), binding its groups from their
                            specs; the persistent textures it rendered are marked fresh
                            (graph.commit)
        |
    read back               offscreen: numpy / PNG; windowed: present

Culled passes cost nothing: no pipeline, no target, no binding.
"""

from __future__ import annotations

import math
import os
import threading
import time

import numpy as np
import wgpu

from . import data as data_outputs
from .checks import instance
from .errors import SettingsError
from .frame import drawlist
from .frame import lights as light_packing
from .frame import resources as R
from .frame import shadows as shadow_setup
from .frame import views as debug_views
from .frame.data import FrameData, PassContext
from .frame.graph import FrameGraph, GraphError, History
from .frame.ids import IdTable
from .gpu import textures as T
from .gpu.deform import DeformStreams
from .gpu.device import get_gpu
from .gpu.pipelines import CACHE
from .gpu.timing import PassTimer
from .gpu.uploads import BindGroupCache, ModelCache, PersistentTextures, StreamBuffer, TextureCache, TexturePool, UniformStreams
from .limits import MAX_SIZE  # the largest output side (re-exported)
from .passes import environment as envmaps
from .passes.backdrop import BackdropPass
from .passes.base import FRAME, FRAME_GROUP
from .passes.bloom import BloomPass
from .passes.data import DataPass
from .passes.debug import DebugViewPass
from .passes.gbuffer import GBufferPass
from .passes.ibl import IBLCache, prefilter_mip_count
from .passes.light_tiles import LightTilesPass
from .passes.lighting import LightingPass
from .passes.post import FxaaPass, PostFilterPass, ResolveHdrPass, ResolvePass
from .passes.shading import bloom_chain_levels
from .passes.shadow import ShadowDirPass, ShadowLocalPass
from .passes.skybox import SkyboxPass
from .passes.ssao import SSAOBlurPass, SSAOPass
from .passes.tonemap import TonemapPass
from .passes.transparent import TransparentPass
from .scene.animation import rest_scene
from .scene.camera import Camera, Frustum
from .scene.scene import Scene
from .settings import RenderSettings, ResolvedSettings, resolve, user_layer

# The frame, top to bottom. A new pass is a module with a Pass class and one line here.
PASSES = (
    ShadowDirPass,  # the directional light's map or cascades (persistent: culled while up to date)
    ShadowLocalPass,  # point-light cubes and spot maps (persistent)
    GBufferPass,  # depth, normal, albedo, ARM, [emissive]
    DataPass,  # render data: instance ids, object coordinates, motion (only when asked for: render(outputs=...))
    LightTilesPass,  # a 128-bit light mask per screen tile
    SSAOPass,
    SSAOBlurPass,
    LightingPass,  # G-buffer -> HDR, [bloom bright pass]
    SkyboxPass,  # the environment behind the geometry
    BackdropPass,  # a mip-mapped copy of the lit image, what transmissive surfaces refract (only when one is in view)
    TransparentPass,  # blended materials, sorted, over the lit image (transparency.mode=blend)
    BloomPass,
    TonemapPass,  # HDR + bloom -> the display image
    DebugViewPass,  # --debug-view: an internal buffer instead of the image
    PostFilterPass,
    ResolvePass,  # render size -> output size
    FxaaPass,
    ResolveHdrPass,  # render_hdr at output size
)

OUTPUTS = ("ldr", "hdr")


def debug_view_names(settings: RenderSettings | None = None) -> list[str]:
    """Every valid ``debug_view`` (numbered ones depend on the prefilter size and bloom levels)."""
    s = settings or RenderSettings()
    return debug_views.names(_prefilter_mips(s), bloom_chain_levels(s.bloom.levels, s.render_scale)[0])


def _prefilter_mips(s: RenderSettings) -> int:
    return prefilter_mip_count(s.ibl.prefilter_size)


class Renderer:
    """Offscreen (and windowed, via the viewer) deferred renderer.

    ``settings`` is the user layer: a ``{key: value}`` dict, a list of
    ``"key=value"``, or a :class:`RenderSettings` (see
    :func:`wgpu_cars.settings.user_layer`). It beats the scene file's
    ``[settings]``, which beat the preset, which beats the defaults; the
    viewer's live toggles (``live=`` of :meth:`render_texture`) beat all.

    ``passes``: the pass classes of a frame, in order (default :data:`PASSES`).

    Threads: one Renderer may be called from several threads; a lock makes
    each frame (render, read-back) run alone, in call order per thread.
    """

    # the record context each pass gets (a quality tool may put a subclass here: qa/floor.py's probe)
    context_class = PassContext

    def __init__(self, size=(1280, 720), settings=None, gpu=None, cache_dir=None, passes=PASSES):
        """``cache_dir``: where IBL maps are cached (default: the user cache dir); ``False`` disables the disk cache."""
        if not (cache_dir is None or cache_dir is False or isinstance(cache_dir, (str, os.PathLike))):
            raise SettingsError(f"Renderer(cache_dir={cache_dir!r}): expected a folder path, None (the user cache) or False (no disk "
                                f"cache), got {type(cache_dir).__name__}")
        if gpu is not None and not hasattr(gpu, "device"):
            raise SettingsError(f"Renderer(gpu={gpu!r}): expected None or the object get_gpu() returns, got {type(gpu).__name__}")
        try:
            passes = tuple(passes)
        except TypeError:
            raise SettingsError(f"Renderer(passes={passes!r}): expected a sequence of pass classes") from None
        for p in passes:
            if not (isinstance(p, type) and isinstance(getattr(p, "name", None), str)):
                raise SettingsError(f"Renderer(passes=...): {p!r} is not a pass class (a class with a name, like GBufferPass)")
        self.gpu = gpu or get_gpu()
        self.device = self.gpu.device
        self.size = self._check_size(size)
        self.user = user_layer(settings)
        self._lock = threading.RLock()
        limit = self.gpu.limits.get("max-texture-dimension-2d", 8192)
        self.textures = TextureCache(self.device, limit)
        self.models = ModelCache(self.device, self.textures)
        self.pool = TexturePool(self.device)
        self.persistent = PersistentTextures(self.device)
        self.history = History()
        self.bind_groups = BindGroupCache(self.device)
        self.streams = UniformStreams(self.device)
        self.instances = StreamBuffer(self.device, wgpu.BufferUsage.VERTEX, "instances")
        self.light_stream = StreamBuffer(self.device, wgpu.BufferUsage.UNIFORM, "lights")
        self.frame_stream = StreamBuffer(self.device, wgpu.BufferUsage.UNIFORM, "frame")
        self.deforms = DeformStreams(self.device, self.gpu.limits)  # skins and morph targets (gpu/deform.py)
        self.timer = PassTimer(self.device, self.gpu.has("timestamp-query"))
        self.samplers = {"linear": T.linear_sampler(self.device), "nearest": T.nearest_sampler(self.device),
                         "shadow": T.comparison_sampler(self.device), "shadow_hard": T.comparison_sampler(self.device, filtered=False)}
        self.passes = {cls.name: cls() for cls in passes}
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
                raise ValueError  # (2.7, 3.9) is refused, not truncated
            w, h = int(w), int(h)
        except (TypeError, ValueError, OverflowError):
            raise SettingsError(f"size must be (width, height) in whole pixels, got {size!r}") from None
        if w < 1 or h < 1 or w > MAX_SIZE or h > MAX_SIZE:
            raise SettingsError(f"size must be between 1x1 and {MAX_SIZE}x{MAX_SIZE}, got {w}x{h}")
        return (w, h)

    def resize(self, size) -> None:
        with self._lock:  # not between a frame and its read-back
            self.size = self._check_size(size)

    def resolve_settings(self, scene=None, live: dict | None = None) -> ResolvedSettings:
        """This renderer's settings for ``scene``: the layers merged, with the layer that set each key."""
        scene_layer = scene.settings if scene is not None else None
        return resolve(scene_layer, self.user, live, scene_source=f"scene {getattr(scene, 'name', '')!r}: settings")

    # -- public API ----------------------------------------------------------
    def render(self, scene, camera: Camera | None = None, debug_view: str | None = None, live: dict | None = None,
               time: float | None = None, animation=None, outputs=None, layer: str = "opaque", previous=None, next=None,
               classes=None):
        """Render to display-encoded (H, W, 4) uint8; ``time`` (seconds): ``scene.at(time, animation)``.

        ``outputs``: render data instead (names such as ``("color", "depth", "instance")``, docs/data.md): returns a
        :class:`~wgpu_cars.data.RenderData`, a dict of numpy arrays with ``.metadata``; ``layer``, ``previous``,
        ``next`` and ``classes`` go with it (see :meth:`render_data`)."""
        if outputs is not None:
            if debug_view is not None:
                raise SettingsError("render(debug_view=..., outputs=...): give one; a debug view is a picture, the outputs are data")
            return self.render_data(scene, camera, outputs, live=live, time=time, animation=animation, layer=layer,
                                    previous=previous, next=next, classes=classes)
        for arg, given in (("layer", layer != "opaque"), ("previous", previous is not None), ("next", next is not None),
                           ("classes", classes is not None)):
            if given:
                raise SettingsError(f"render({arg}=...): goes with outputs=(...) (render data); without outputs render returns the image")
        with self._lock:
            return T.read(self.device, self.render_texture(scene, camera, "ldr", debug_view, live=live, time=time, animation=animation))

    def render_data(self, scene, camera: Camera | None = None, outputs=("color", "depth"), live: dict | None = None,
                    time: float | None = None, animation=None, layer: str = "opaque", previous=None, next=None, classes=None):
        """One frame's render data: a :class:`~wgpu_cars.data.RenderData` (``{output: array}``, ``.metadata``).

        ``outputs``: names of :data:`wgpu_cars.data.OUTPUTS` (or one comma-separated string). ``layer``: which surface a
        pixel's data belongs to, ``"opaque"`` (the nearest opaque one) or ``"first"`` (blended ones included). ``previous``
        and ``next``: the frames ``motion`` and ``motion_next`` point to (a Camera, a Scene, or a (Scene, Camera) pair;
        None: no motion, 0). ``classes``: the semantic class numbering (a list or a ``{name: id}`` dict; default the
        scene's names, sorted). Each output is computed only when asked for: docs/data.md."""
        names = data_outputs.parse_outputs(outputs)
        data_outputs.check_layer(layer)
        if time is not None or animation is not None:
            scene = scene.at(0.0 if time is None else time, animation)
        with self._lock:
            self._check_arguments(scene, camera, "ldr", None, None, live)
            cam = camera or scene.camera or scene.frame_camera()
            s = self.resolve_settings(scene, live).settings
            if data_outputs.needs_gpu_data(names) and s.render_scale != 1.0:
                raise SettingsError(f"render data ({', '.join(n for n in names if n not in ('color', 'hdr'))}) is per pixel of the "
                                    f"image: it needs render_scale=1, got {s.render_scale:g}")
            need_ids = any(n in data_outputs.NEEDS_IDS for n in names)
            runs = data_outputs.request(names, layer, None, None, None).runs  # the data pass writes ids whenever it runs
            ids = IdTable.build(scene, classes) if runs or classes is not None else None
            prev = data_outputs.other_frame(scene, cam, previous, "previous")
            nxt = data_outputs.other_frame(scene, cam, next, "next")
            req = data_outputs.request(names, layer, ids, prev, nxt)
            raw_ids = self._frame(scene, camera, "ldr", None, None, live, data=req,
                                  outputs=lambda frame: data_outputs.resources(names, layer, frame.board))
            raw = {rid: T.read(self.device, self.last_resources[rid]) for rid in raw_ids}
            extra = {"settings": self.last_stats.get("settings_source", {})}  # nothing that varies between runs (no timings)
            extra["motion"] = {k: (data_outputs.camera_json(o.camera, self.size) if o is not None else None)
                               for k, o in (("previous", prev), ("next", nxt))}
            return data_outputs.assemble(names, layer, raw, self.last_frame.board, cam, self.size,
                                         ids if need_ids else None, extra)

    def render_hdr(self, scene, camera: Camera | None = None, live: dict | None = None, time: float | None = None,
                   animation=None) -> np.ndarray:
        """Render the linear HDR image (before bloom and tone mapping), (H, W, 4) float32."""
        with self._lock:
            return T.read(self.device, self.render_texture(scene, camera, "hdr", live=live, time=time, animation=animation))

    def read_resource(self, name) -> np.ndarray:
        """Read back a resource of the last frame (a ResourceId, or its name: ``gb_normal``), for tests and tools."""
        with self._lock:
            if name not in self.last_resources:
                raise SettingsError(f"read_resource(name={name!r}): not a resource of the last frame; it had "
                                    f"{', '.join(sorted(self.last_resources)) or 'none (no frame yet)'}")
            return T.read(self.device, self.last_resources[name])

    # -- one frame ---------------------------------------------------------
    def render_texture(self, scene, camera=None, output: str = "ldr", debug_view: str | None = None, cull_camera: Camera | None = None,
                       live: dict | None = None, time: float | None = None, animation=None):
        """Render one frame; returns the output texture (valid until the next frame).

        ``cull_camera``: cull objects, instances and lights against this camera's
        frustum instead of the view's (the viewer's culling freeze: lock it, fly
        out, and see what is culled). ``live``: the viewer's toggles, the top settings layer.
        """
        if time is not None or animation is not None:  # the scene posed at that time (scene/animation.py)
            scene = scene.at(0.0 if time is None else time, animation)
        elif isinstance(scene, Scene):
            scene = rest_scene(scene)  # skins and morph targets at their rest pose (the scene itself when it has none)
        with self._lock:
            return self._frame(scene, camera, output, debug_view, cull_camera, live)

    @staticmethod
    def _check_arguments(scene, camera, output, debug_view, cull_camera, live) -> None:
        """The typed boundary of render/render_hdr/render_texture: which argument is wrong, in one line."""
        call = {"ldr": "render", "hdr": "render_hdr"}.get(output, "render_texture") if isinstance(output, str) else "render_texture"
        instance(scene, Scene, call, "scene", "a Scene (load_scene(path) makes one from a file)")
        instance(camera, Camera, call, "camera", "a Camera or None (the scene's camera)", none=True)
        instance(cull_camera, Camera, call, "cull_camera", "a Camera or None", none=True)
        instance(debug_view, str, call, "debug_view", "the name of a debug view or None (see debug_view_names())", none=True)
        instance(live, dict, call, "live", "a dict of setting -> value or None", none=True)
        if not isinstance(output, str) or output not in OUTPUTS:
            raise SettingsError(f"output must be one of {OUTPUTS}, got {output!r}")
        scene.validate()  # its lists are plain lists: cheap type checks of what they hold

    def _frame(self, scene, camera, output, debug_view, cull_camera, live, data=None, outputs=None):
        """One frame; returns its output texture, or with ``outputs`` (``outputs(frame) -> [ResourceId]``, the render data's
        resources) the list of those ids (their textures are in ``last_resources`` until the next frame)."""
        t0 = time.perf_counter()
        self._check_arguments(scene, camera, output, debug_view, cull_camera, live)
        resolved = self.resolve_settings(scene, live)
        settings = resolved.settings
        view = None
        if debug_view is not None:
            try:
                view = debug_views.resolve(debug_view, _prefilter_mips(settings),
                                           bloom_chain_levels(settings.bloom.levels, settings.render_scale)[0])
            except KeyError:
                raise SettingsError(f"unknown debug view {debug_view!r}; valid: {', '.join(debug_view_names(settings))}") from None
        frame = self._prepare(scene, camera, settings, cull_camera, view, output)
        frame.data = data
        graph = FrameGraph(self.history)
        ibl = self._import_inputs(graph, scene, settings)
        for p in self.passes.values():
            graph.add(p, frame)
        wanted = outputs(frame) if outputs is not None else [frame.board.hdr if output == "hdr" else frame.board.ldr]
        for rid in wanted:
            graph.output(rid)
        try:
            compiled = graph.compile(alias=not self.keep_resources)
        except GraphError as exc:
            if view is None:
                raise
            # the view's pass was culled: its input is not made with these settings for this scene
            raise SettingsError(f"debug view {debug_view!r} shows {view.input or 'the depth'}, "
                                f"which this render does not produce: {exc.reason}") from None
        created_before = (CACHE.pipelines_created, self.bind_groups.created, self.pool.created)
        slot_tex = self.pool.acquire(compiled.slot_descs, frame.render_size)
        resources = {rid: slot_tex[sid] for rid, sid in compiled.slots.items()}
        resources.update({rid: self.persistent.get(rid.name, desc) for rid, desc in compiled.persistent.items()})
        resources.update({rid: graph.imported(rid) for rid in compiled.imports})
        self._upload(frame, compiled)
        t_prep = time.perf_counter()
        frame_group = self.bind_groups.get(FRAME_GROUP, {"u_frame": frame.buffers["frame"]})
        enc = self.device.create_command_encoder(label=f"frame {self.frame_index}")
        self.timer.begin_frame()
        cpu_timed = not self.timer.gpu
        pass_stats: dict = {}
        for node in compiled.order:
            ctx = self.context_class(self.device, enc, resources, frame_group, frame, self.timer, node.name,
                              frozenset(r for r in node.optional if r in compiled.available), node.data, owner=node.obj)
            node.obj.record(ctx)
            pass_stats[node.name] = ctx.stats
            if cpu_timed:
                self.timer.time_cpu(node.name, lambda e=enc: self.device.queue.submit([e.finish()]))
                enc = self.device.create_command_encoder(label=f"frame {self.frame_index}")
        self.timer.resolve(enc)
        self.device.queue.submit([enc.finish()])
        graph.commit(compiled)
        ms = self.timer.collect()
        t_end = time.perf_counter()
        self.last_graph = compiled
        self.last_resources = resources
        self.last_frame = frame
        self.last_stats = self._stats(compiled, ms, pass_stats, frame, resolved, ibl, created_before, (t_prep - t0, t_end - t_prep))
        self.frame_index += 1
        return wanted if outputs is not None else resources[graph._outputs[-1]]

    def _prepare(self, scene, camera, settings, cull_camera: Camera | None = None, view=None, output: str = "ldr") -> FrameData:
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
        frustum = Frustum.from_matrix(proj @ rot)
        if cull_camera is not None:
            t = np.eye(4)
            t[:3, 3] = origin  # the frozen frustum, in this frame's camera-relative coordinates
            frustum = Frustum.from_matrix(cull_camera.projection(w / h) @ cull_camera.view() @ t)
        cull = frustum if settings.culling.frustum else None
        lod = rsize[1] / (2.0 * math.tan(math.radians(cam.fov_y) / 2.0)) if settings.culling.lod else None
        draws = drawlist.build(scene.objects, origin, cull, lod_scale=lod)
        shadows = shadow_setup.setup(scene, settings, cam, w / h)
        packed = light_packing.pack(scene.lights, origin, frustum if settings.culling.frustum else _everything(),
                                    rsize, settings.lighting.tile_size, shadow_slots=shadows.slots)
        env = scene.environment
        rot_rad = math.radians(settings.environment.rotation)
        self._scene_radius = float(np.linalg.norm(np.subtract(*scene.bounds()[::-1]))) * 0.5 or 1.0
        return FrameData(
            settings=settings, camera=cam, origin=origin, render_size=rsize, output_size=self.size, view_rot=rot, proj=proj,
            frustum=frustum, main_draws=draws, models=self.models, lights=packed, shadows=shadows,
            ambient=tuple(np.asarray(scene.ambient, dtype=np.float64) * settings.lighting.ambient),
            background=tuple(scene.background) if env is None or not settings.environment.visible else (0.0, 0.0, 0.0),
            env_rotation=(math.cos(rot_rad), math.sin(rot_rad)), env_intensity=settings.environment.intensity,
            bind_groups=self.bind_groups, samplers=self.samplers, streams=self.streams, device=self.device,
            scene=scene, debug_view=view, output=output,
        )

    def _upload(self, frame: FrameData, compiled) -> None:
        """The upload stage, before any pass records: the models of the camera's draw list, the instance and light
        streams, the Frame uniform, and each running pass's own uploads (its ``upload(frame, data)``: a shadow pass's
        casters and their instances, say)."""
        self._upload_frame(frame)
        for node in compiled.order:
            node.obj.upload(frame, node.data)

    def _upload_frame(self, frame: FrameData) -> None:
        """The frame-wide part of the upload stage: the camera's models, the instance and light streams, the Frame uniform."""
        for b in frame.main_draws.batches:
            self.models.get(b.model)
        inst = frame.main_draws.instances
        frame.buffers["instances"] = self.instances.write(inst if len(inst) else np.zeros((1, 16), np.float32))
        frame.buffers["lights"] = self.light_stream.write(frame.lights.data)
        frame.buffers["frame"] = self._frame_uniform(frame)
        frame.deforms = self.deforms.upload(frame)  # skinned and morphed parts: nothing at all when the scene has none

    def _import_inputs(self, g: FrameGraph, scene, s) -> dict:
        """The scene's inputs: geometry, lights, the environment cube and IBL maps (made at load time, cached)."""
        g.import_resource(R.SCENE_GEOMETRY, True)
        g.import_resource(R.SCENE_LIGHTS, True)
        ibl_res = (R.IBL_IRRADIANCE, R.IBL_PREFILTER, R.BRDF_LUT)
        if scene.environment is None:
            for rid in (R.ENV_CUBE,) + ibl_res:
                g.import_resource(rid, None, "scene has no environment")
            return {"source": "none"}
        cube = self._environment_cube(scene.environment, s)
        g.import_resource(R.ENV_CUBE, cube)
        if not s.ibl.enabled:
            for rid in ibl_res:
                g.import_resource(rid, None, "ibl.enabled=false")
            return {"source": "none"}
        maps = self.ibl.get(scene.environment, cube, s)
        for rid, tex in zip(ibl_res, (maps.irradiance, maps.prefilter, maps.lut)):
            g.import_resource(rid, tex)
        return {"source": maps.source, "ms": round(maps.ms, 1)}

    def _frame_uniform(self, f: FrameData):
        vp = f.proj @ f.view_rot
        w, h = f.render_size
        data = FRAME.pack(
            view=f.view_rot, proj=f.proj, view_proj=vp, inv_view_proj=np.linalg.inv(vp), inv_proj=np.linalg.inv(f.proj),
            inv_view=f.view_rot.T,
            camera_pos=f.origin, frame_index=float(self.frame_index), viewport=(w, h), inv_viewport=(1.0 / w, 1.0 / h),
            near=f.camera.near, far=f.camera.far, scene_radius=self._scene_radius,
        )
        return self.frame_stream.write(data)

    def _environment_cube(self, env, settings):
        key = (env.content_hash, settings.environment.cube_size)
        cube = self._env_cache.get(key)
        if cube is None:
            cube = envmaps.load_or_build(self.device, env, settings.environment.cube_size,
                                         self.gpu.limits.get("max-texture-dimension-2d", 8192),
                                         self.ibl.cache_dir)
            self._env_cache[key] = cube
        return cube

    # -- stats -----------------------------------------------------------------
    def _stats(self, compiled, ms, pass_stats, frame: FrameData, resolved: ResolvedSettings, ibl, created_before, cpu) -> dict:
        passes = {}
        for node in compiled.order:
            passes[node.name] = {"ran": True, "ms": round(ms.get(node.name, float("nan")), 3), **pass_stats.get(node.name, {})}
        for name, why in compiled.culled.items():
            passes[name] = {"ran": False, "reason": why}
        total = sum(v for v in ms.values())
        s = resolved.settings
        return {
            "size": list(self.size),
            "render_size": list(frame.render_size),
            "timing": "gpu-timestamps" if self.timer.gpu else "cpu-per-pass",
            "frame_gpu_ms": round(total, 3),
            "cpu_prepare_ms": round(cpu[0] * 1e3, 3),
            "cpu_record_submit_ms": round(cpu[1] * 1e3, 3),
            "passes": passes,
            "culling": frame.main_draws.stats(),
            "lights": frame.lights.stats(),
            "notes": compiled.notes,
            "ibl": ibl,
            "transient_textures": len(compiled.slot_descs),
            "created_this_frame": {
                "pipelines": CACHE.pipelines_created - created_before[0],
                "bind_groups": self.bind_groups.created - created_before[1],
                "textures": self.pool.created - created_before[2],
            },
            "settings": s.to_dict(),
            "settings_source": resolved.sources(),  # the layer that set each non-default key
        }


def _everything() -> Frustum:
    """A frustum that contains everything (culling switched off)."""
    return Frustum(np.array([[0.0, 0.0, 0.0, 1.0]] * 6))
