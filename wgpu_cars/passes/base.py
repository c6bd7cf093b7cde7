"""What every pass shares: the pass interface, the frame's data, the record context, the Frame uniform.

A pass is a class with, in one place::

    name      its name in the graph and in --stats
    sections  the settings groups it reads (``ssao``), shown with their values in --stats
    setup     setup(builder, frame) -> data: declares its targets (formats, sizes), what it reads and
              writes, persistent textures and their content keys, and why it is off when it is
    record    record(ctx): encodes its commands, with ctx.data from its setup
    variants  every program (shader variant) it can build, for ``wgpu-cars validate``

Setup declares; the frame graph decides what runs (frame/graph.py). Pass
objects live as long as their renderer and own their resources (the SSAO
noise, the shadow passes' instance buffers); everything about one frame comes
in through ``frame`` and ``ctx.data``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import wgpu

from ..gpu import bindings as B
from ..gpu.uniforms import Struct
from ..gpu.uploads import StreamBuffer

FRAME = Struct(
    "Frame",
    [
        ("view", "mat4x4f"),  # camera-relative world -> view (rotation only)
        ("proj", "mat4x4f"),  # reversed-Z perspective
        ("view_proj", "mat4x4f"),
        ("inv_view_proj", "mat4x4f"),
        ("inv_proj", "mat4x4f"),
        ("inv_view", "mat4x4f"),
        ("camera_pos", "vec3f"),  # world position of the camera (f32; debug views only)
        ("frame_index", "f32"),
        ("viewport", "vec2f"),  # render width, height in pixels
        ("inv_viewport", "vec2f"),  # 1 / width, 1 / height
        ("near", "f32"),
        ("far", "f32"),
        ("scene_radius", "f32"),  # half the scene's bounding-box diagonal (the position debug view)
    ],
)

FRAME_GROUP = B.BindGroupSpec("frame", [B.uniform("u_frame", FRAME, B.VS | B.FS | B.CS)])


@dataclass
class Blackboard:
    """Per-frame resources that one pass hands to the next by name (Filament's Blackboard), typed.

    ``ldr`` is the display image so far: the tone mapper's output, then each post pass that runs
    (debug view, post filter, resolve, FXAA) reads it and replaces it with its own target. ``hdr``
    is the linear image, at output size once resolved.
    """

    ldr: str = "ldr"
    hdr: str = "hdr"


@dataclass
class FrameData:
    """What passes read in setup and record: prepared on the CPU for one frame (renderer._prepare)."""

    settings: object  # settings.RenderSettings, resolved for this frame
    camera: object
    origin: np.ndarray  # world position of the camera; everything on the GPU is relative to it
    render_size: tuple
    output_size: tuple
    view_rot: np.ndarray  # camera-relative world -> view (rotation only)
    proj: np.ndarray
    frustum: object  # scene.camera.Frustum, camera-relative (or the frozen culling camera's)
    main_draws: object  # frame.drawlist.DrawList of the camera
    models: object  # gpu.uploads.ModelCache
    instance_buffer: object
    lights: object  # frame.lights.PackedLights
    light_buffer: object
    shadows: object  # frame.shadows.ShadowSetup: which lights cast, cascades, content keys
    ambient: tuple
    background: tuple
    env_rotation: tuple
    env_intensity: float
    bind_groups: object  # gpu.uploads.BindGroupCache
    samplers: dict
    streams: dict
    device: object
    scene: object = None
    debug_view: object = None  # passes.debug.View, or None
    output: str = "ldr"  # what the frame returns: the display image or the linear HDR image
    board: Blackboard = field(default_factory=Blackboard)

    def uniform(self, name: str, data: bytes):
        s = self.streams.get(name)
        if s is None:
            s = StreamBuffer(self.device, wgpu.BufferUsage.UNIFORM, f"uniform:{name}")
            self.streams[name] = s
        return s.write(data)

    @property
    def scaled(self) -> bool:
        return tuple(self.render_size) != tuple(self.output_size)

    @property
    def output_mode(self) -> str:
        """What the lighting pass writes: ``lit``, or a lighting debug view (``direct``, ``light_count``, ...)."""
        return self.debug_view.lighting_mode if self.debug_view is not None else "lit"


@dataclass
class PassContext:
    """Everything a pass needs to record: the encoder, its resources, the frame's data, its setup's data."""

    device: object
    encoder: object
    resources: dict  # resource name -> GPUTexture (transient, persistent or imported)
    frame_group: object  # the bind group of FRAME_GROUP
    frame: FrameData
    timer: object  # gpu.timing.PassTimer
    pass_name: str = ""
    present: frozenset = frozenset()  # optional inputs that exist this frame
    data: object = None  # what this pass's setup returned
    stats: dict = field(default_factory=dict)  # the pass's own figures for --stats (draws, culled casters)

    def texture(self, name: str):
        return self.resources[name]

    def view(self, name: str, **kw):
        return self.resources[name].create_view(**kw)

    def timestamps(self):
        """``timestamp_writes`` for the next wgpu pass this graph pass begins."""
        return self.timer.writes(self.pass_name)

    def begin_render_pass(self, label="", **kw):
        tw = self.timestamps()
        if tw is not None:
            kw["timestamp_writes"] = tw
        return self.encoder.begin_render_pass(label=label or self.pass_name, **kw)

    def begin_compute_pass(self, label=""):
        tw = self.timestamps()
        kw = {"timestamp_writes": tw} if tw is not None else {}
        return self.encoder.begin_compute_pass(label=label or self.pass_name, **kw)


class Pass:
    name = "pass"
    sections: tuple = ()

    def setup(self, b, frame: FrameData):  # pragma: no cover - interface
        """Declare reads, writes and targets on ``b`` (frame.graph.PassBuilder); ``b.off(reason)`` when off."""
        raise NotImplementedError

    def record(self, ctx: PassContext) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    @classmethod
    def variants(cls) -> list:
        """Every program (shader variant + pipeline state) the pass can build; for validation."""
        return []


def color_attachment(view, clear=(0.0, 0.0, 0.0, 0.0), load=False):
    return {"view": view, "load_op": "load" if load else "clear", "store_op": "store", "clear_value": clear}


def draw_fullscreen(ctx, prog, resources: dict, targets, group: int = 1, with_frame: bool = False, depth=None, clear=(0.0, 0.0, 0.0, 0.0),
                    load=False):
    """Bind ``resources`` as group ``group`` of ``prog`` and draw one full-screen triangle."""
    bg = ctx.frame.bind_groups.get(prog.groups[group], resources)
    atts = [color_attachment(t, clear, load) for t in (targets if isinstance(targets, (list, tuple)) else [targets])]
    kw = {"color_attachments": atts}
    if depth is not None:
        kw["depth_stencil_attachment"] = depth
    rp = ctx.begin_render_pass(**kw)
    rp.set_pipeline(prog.pipeline(ctx.device))
    if with_frame:
        rp.set_bind_group(0, ctx.frame_group)
    rp.set_bind_group(group, bg)
    rp.draw(3)
    rp.end()
