"""Run ONE pass of the renderer on input textures you fill yourself.

For tests that need inputs no scene produces (a G-buffer full of NaN normals,
an exact HDR ramp, a given LDR image)::

    h = PassHarness((32, 32), scene)          # scene: lights, camera, ambient
    out = h.run(LightingPass, {"depth": d, "gb_normal": n, "gb_albedo": a, "gb_arm": m},
                settings={"lighting.model": "blinn_phong"})
    hdr = out["hdr"]                          # (H, W, 4) float32, read back

The frame's CPU data (matrices, packed lights, tiles, uniforms, bind-group
cache) is the renderer's own: a real :class:`~wgpu_cars.renderer.Renderer`
prepares it with ``_prepare`` and ``_frame_uniform``, exactly as for a frame.
The pass declares itself through its own ``setup`` (so its reads, writes and
target formats are the real ones) and records through a real
:class:`~wgpu_cars.passes.base.PassContext`. Only the graph's decisions are
skipped: the harness hands the pass the textures it names.

Inputs are numpy arrays uploaded in the format of the resource they stand
for (``passes/gbuffer.py`` ``TARGETS``, ``hdr``, ``ldr``), or an explicit
``(array, format)`` pair, or a ready GPU texture. depth32float cannot be a
copy destination in WebGPU, so depth is written by a small full-screen
draw that outputs ``frag_depth`` from an r32float upload.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import wgpu

from ..frame import resources as R
from ..frame.data import Blackboard, PassContext
from ..frame.graph import FrameGraph, PassBuilder
from ..gpu import textures as T
from ..gpu.timing import PassTimer
from ..passes.base import FRAME_GROUP
from ..passes.gbuffer import TARGETS as GB_TARGETS
from ..passes.light_tiles import LightTilesPass
from ..passes.shading import TILE_FORMAT
from ..renderer import Renderer
from ..scene.camera import Camera
from ..scene.scene import Scene
from ..settings import resolve, user_layer

U = wgpu.TextureUsage

# resource -> texture format, for inputs given as bare arrays and for outputs
FORMATS = {rid: desc.format for rid, desc in GB_TARGETS.items()}
FORMATS.update({R.HDR: R.HDR_FORMAT, R.LDR: R.LDR_FORMAT, R.LDR_POST: R.LDR_FORMAT, R.LDR_AA: R.LDR_FORMAT, R.DEBUG_OUT: R.LDR_FORMAT})


def _rid(name) -> R.ResourceId:
    """A resource id from an id or its name (the harness's inputs and outputs are keyed by name, for brevity)."""
    if isinstance(name, R.ResourceId):
        return name
    known = R.by_name()
    return known[name] if name in known else R.ResourceId(str(name))

# The test-only shaders below draw one full-screen triangle over a texture the size of the target.
_FULLSCREEN_VS = """
@group(0) @binding(0) var t_src: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4f {
    let p = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4f(p.x * 2.0 - 1.0, 1.0 - p.y * 2.0, 0.0, 1.0);
}
"""

# Test-only shader (no pass of the renderer uses it): copies an r32float image into a depth target.
_DEPTH_WRITE_WGSL = _FULLSCREEN_VS + """
@fragment
fn fs_main(@builtin(position) pos: vec4f) -> @builtin(frag_depth) f32 {
    return textureLoad(t_src, vec2i(pos.xy), 0).r;
}
"""

# Test-only shader: what a shader's textureLoad returns for each texel (sRGB decode included), as rgba32float.
_LOAD_AS_FLOAT_WGSL = _FULLSCREEN_VS + """
@fragment
fn fs_main(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    return textureLoad(t_src, vec2i(pos.xy), 0);
}
"""


def inv_view_proj(camera: Camera, size) -> np.ndarray:
    """The renderer's inverse view-projection (camera-relative), as the Frame uniform holds it (float32)."""
    w, h = size
    vp = camera.projection(w / h) @ camera.rotation()
    return np.linalg.inv(vp).astype(np.float32)


def rel_positions(inv_vp: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """common/camera.wgsl ``rel_position`` at every pixel centre: (H, W) depth -> (H, W, 3) float64.

    uv = (pixel + 0.5) / size, ndc = (2u - 1, 1 - 2v), p = (M (ndc, depth, 1)).xyz / w.
    """
    d = np.asarray(depth, dtype=np.float64)
    d = d[..., 0] if d.ndim == 3 else d
    h, w = d.shape
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h) + 0.5) / h
    uu, vv = np.meshgrid(u, v)
    ndc = np.stack([uu * 2.0 - 1.0, 1.0 - vv * 2.0, d, np.ones_like(d)], axis=-1)
    hp = ndc @ np.asarray(inv_vp, dtype=np.float64).T
    return hp[..., :3] / hp[..., 3:4]


class PassHarness:
    """A renderer's frame data around one pass, with inputs uploaded from numpy."""

    def __init__(self, size=(32, 32), scene: Scene | None = None, camera: Camera | None = None, settings=None, gpu=None):
        self.renderer = Renderer(size=size, settings=settings, gpu=gpu)
        self.device = self.renderer.device
        self.scene = scene if scene is not None else Scene()
        self._camera = camera
        self.settings = self.renderer.resolve_settings(self.scene).settings
        self.frame = self.renderer._prepare(self.scene, camera, self.settings)
        self.size = tuple(self.frame.render_size)
        self.camera = self.frame.camera
        self._depth_pipeline = None

    def frame_for(self, settings: dict | None = None, **fields):
        """The frame data with extra user settings and FrameData fields replaced (``output_size``, ``debug_view``)."""
        frame = self.frame
        if settings:
            r = self.renderer
            s = resolve(self.scene.settings, {**r.user, **user_layer(settings)}).settings
            frame = r._prepare(self.scene, self._camera, s)
        return dataclasses.replace(frame, board=Blackboard(), **fields)  # a fresh blackboard: post passes write to it

    @property
    def inv_view_proj(self) -> np.ndarray:
        return inv_view_proj(self.camera, self.renderer.size)

    def positions(self, depth) -> np.ndarray:
        """Camera-relative position of every pixel for a depth image, as the shaders rebuild it."""
        return rel_positions(self.inv_view_proj, depth)

    # -- inputs ----------------------------------------------------------------------
    def texture(self, data: np.ndarray, fmt: str, label: str = "harness"):
        """Upload (H, W[, C]) data of the render size as a texture of format ``fmt``."""
        a = np.asarray(data)
        w, h = self.size
        if a.shape[:2] != (h, w):
            raise ValueError(f"{label}: expected {w}x{h} data (shape ({h}, {w}, ...)), got shape {a.shape}")
        if fmt == "depth32float":
            return self._depth_texture(a, label)
        bpp, dtype, ch = T.FORMAT_INFO[fmt]
        if a.ndim == 2:
            a = a[:, :, None]
        if a.shape[2] != ch:
            raise ValueError(f"{label}: format {fmt} has {ch} channels, data has {a.shape[2]}")
        if dtype == np.uint8 and a.dtype != np.uint8:
            raise ValueError(f"{label}: format {fmt} takes uint8 data, got {a.dtype}")
        with np.errstate(over="ignore"):  # values above 65504 become +Inf, as an fp16 target stores them
            raw = np.ascontiguousarray(a.astype(dtype))
        tex = T.create(self.device, (w, h), fmt, U.TEXTURE_BINDING | U.COPY_DST | U.COPY_SRC | U.RENDER_ATTACHMENT, label=label)
        self.device.queue.write_texture({"texture": tex, "mip_level": 0, "origin": (0, 0, 0)}, raw,
                                        {"offset": 0, "bytes_per_row": w * bpp, "rows_per_image": h}, (w, h, 1))
        return tex

    def _depth_texture(self, depth: np.ndarray, label: str):
        d = np.asarray(depth, dtype=np.float32)
        d = d[..., 0] if d.ndim == 3 else d
        if not np.all(np.isfinite(d)) or d.min() < 0.0 or d.max() > 1.0:
            # the viewport clamps frag_depth to [0, 1]: a depth target never holds anything else
            raise ValueError(f"{label}: depth must be finite and in [0, 1] (0 = far/sky with reversed Z)")
        w, h = self.size
        src = self.texture(d, "r32float", label=f"{label}:src")
        tex = T.create(self.device, (w, h), "depth32float", U.TEXTURE_BINDING | U.COPY_SRC | U.RENDER_ATTACHMENT, label=label)
        pipe, layout = self._depth_writer()
        bg = self.device.create_bind_group(layout=layout, entries=[{"binding": 0, "resource": src.create_view()}])
        enc = self.device.create_command_encoder(label="harness depth")
        rp = enc.begin_render_pass(color_attachments=[], depth_stencil_attachment={
            "view": tex.create_view(), "depth_clear_value": 0.0, "depth_load_op": "clear", "depth_store_op": "store"})
        rp.set_pipeline(pipe)
        rp.set_bind_group(0, bg)
        rp.draw(3)
        rp.end()
        self.device.queue.submit([enc.finish()])
        return tex

    def _depth_writer(self):
        if self._depth_pipeline is None:
            dev = self.device
            layout = dev.create_bind_group_layout(entries=[{"binding": 0, "visibility": wgpu.ShaderStage.FRAGMENT,
                                                           "texture": {"sample_type": "unfilterable-float", "view_dimension": "2d"}}])
            mod = dev.create_shader_module(label="harness depth write", code=_DEPTH_WRITE_WGSL)
            pipe = dev.create_render_pipeline(
                label="harness depth write",
                layout=dev.create_pipeline_layout(bind_group_layouts=[layout]),
                vertex={"module": mod, "entry_point": "vs_main"},
                primitive={"topology": "triangle-list"},
                depth_stencil={"format": "depth32float", "depth_write_enabled": True, "depth_compare": "always"},
                fragment={"module": mod, "entry_point": "fs_main", "targets": []},
            )
            self._depth_pipeline = (pipe, layout)
        return self._depth_pipeline

    def loaded(self, tex) -> np.ndarray:
        """(H, W, 4) float32: what ``textureLoad`` returns for every texel of ``tex`` (a float-sampled format).

        For sRGB formats this is the device's own decode, which on lavapipe
        is an approximation of the IEC curve (measured: up to ~1% off at low
        codes), so a test that feeds a shader sRGB texels compares against
        these values, not against the formula.
        """
        dev = self.device
        layout = dev.create_bind_group_layout(entries=[{"binding": 0, "visibility": wgpu.ShaderStage.FRAGMENT,
                                                       "texture": {"sample_type": "unfilterable-float", "view_dimension": "2d"}}])
        mod = dev.create_shader_module(label="harness load", code=_LOAD_AS_FLOAT_WGSL)
        pipe = dev.create_render_pipeline(
            label="harness load", layout=dev.create_pipeline_layout(bind_group_layouts=[layout]),
            vertex={"module": mod, "entry_point": "vs_main"}, primitive={"topology": "triangle-list"},
            fragment={"module": mod, "entry_point": "fs_main", "targets": [{"format": "rgba32float"}]},
        )
        out = T.create(dev, (tex.width, tex.height), "rgba32float", U.RENDER_ATTACHMENT | U.COPY_SRC, label="harness load")
        bg = dev.create_bind_group(layout=layout, entries=[{"binding": 0, "resource": tex.create_view()}])
        enc = dev.create_command_encoder(label="harness load")
        rp = enc.begin_render_pass(color_attachments=[{"view": out.create_view(), "load_op": "clear", "store_op": "store",
                                                       "clear_value": (0, 0, 0, 0)}])
        rp.set_pipeline(pipe)
        rp.set_bind_group(0, bg)
        rp.draw(3)
        rp.end()
        dev.queue.submit([enc.finish()])
        return T.read(dev, out)

    def srgb8_decode_table(self) -> np.ndarray:
        """(256,) float32: the device's decode of each rgba8unorm-srgb code, as a shader reads it."""
        w, h = self.size
        if w * h < 256:
            raise ValueError(f"srgb8_decode_table needs a render size of at least 256 pixels, got {w}x{h}")
        codes = np.resize(np.arange(256, dtype=np.uint8), w * h).reshape(h, w)
        tex = self.texture(np.stack([codes] * 4, axis=-1), "rgba8unorm-srgb", label="srgb codes")
        vals = self.loaded(tex)[..., 0].reshape(-1)[:256]
        return vals.astype(np.float32)

    def _as_texture(self, rid: R.ResourceId, value):
        if isinstance(value, wgpu.GPUTexture):
            return value
        if isinstance(value, tuple):
            data, fmt = value
            return self.texture(data, fmt, label=rid.name)
        if rid not in FORMATS:
            raise ValueError(f"no known format for resource {rid.name!r}; pass (array, format)")
        return self.texture(value, FORMATS[rid], label=rid.name)

    # -- one pass --------------------------------------------------------------------
    def run(self, pass_, inputs: dict, outputs: dict | None = None, settings: dict | None = None, **frame_fields) -> dict:
        """Set up and record one pass (a Pass class or object) on ``inputs``; returns ``{output: (H, W, C) numpy}``.

        ``settings``: extra settings for this run (as ``Renderer(settings=...)``); ``frame_fields`` replace
        fields of the frame data (``output="hdr"``, ``output_size=(w, h)``). ``outputs`` maps target names
        to formats, or to ``(format, (width, height))``; by default every target the pass creates, in the
        format and size its setup declares. Inputs and outputs are keyed by resource name (or ResourceId).
        """
        r = self.renderer
        p = pass_() if isinstance(pass_, type) else pass_
        frame = self.frame_for(settings, **frame_fields)
        graph = FrameGraph()
        b = PassBuilder(graph, p.name)
        data = p.setup(b, frame)
        if b.reason is not None:
            raise ValueError(f"{p.name}: the pass is off for these settings ({b.reason})")
        resources = {_rid(name): self._as_texture(_rid(name), v) for name, v in inputs.items()}
        if outputs is None:  # every target it writes, as declared (or, for ones other passes create, the usual format)
            outputs = {rid: (graph.desc(rid).format, graph.desc(rid).extent(frame.render_size))
                       if rid in graph._transients else FORMATS[rid] for rid in b.writes}
        outputs = {_rid(name): spec for name, spec in outputs.items()}
        for rid, spec in outputs.items():
            fmt, size = spec if isinstance(spec, tuple) else (spec, self.size)
            resources[rid] = T.create(self.device, size, fmt, U.RENDER_ATTACHMENT | U.COPY_SRC | U.TEXTURE_BINDING, label=rid.name)
        needs_tiles = R.LIGHT_TILES in b.reads and R.LIGHT_TILES not in resources
        if needs_tiles:  # filled below by the renderer's own culling pass
            lp = frame.lights
            resources[R.LIGHT_TILES] = T.create(self.device, (lp.tiles_x, lp.tiles_y), TILE_FORMAT,
                                                U.RENDER_ATTACHMENT | U.TEXTURE_BINDING, label="light_tiles")
        missing = [rid.name for rid in b.reads if rid not in resources and rid not in (R.SCENE_GEOMETRY, R.SCENE_LIGHTS)]
        if missing:
            raise ValueError(f"{p.name}: missing inputs {missing}")
        r._upload_frame(frame)  # the upload stage's frame-wide part (instances, lights, the Frame uniform)
        p.upload(frame, data)
        frame_group = r.bind_groups.get(FRAME_GROUP, {"u_frame": frame.buffers["frame"]})
        enc = self.device.create_command_encoder(label=f"harness {p.name}")
        present = frozenset(rid for rid in b.optional if rid in resources)
        timer = PassTimer(self.device, False)
        if needs_tiles:
            tiles = LightTilesPass()
            tiles.record(PassContext(self.device, enc, resources, frame_group, frame, timer, "light_tiles", owner=tiles))
        ctx = PassContext(self.device, enc, resources, frame_group, frame, timer, p.name, present, data, owner=p)
        p.record(ctx)
        self.device.queue.submit([enc.finish()])
        return {rid.name: T.read(self.device, resources[rid]) for rid in outputs}
