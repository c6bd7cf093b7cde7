"""The pass interface, the Frame uniform every pass may bind (group 0), and the full-screen draw.

A pass is a class with, in one place::

    name      its name in the graph and in --stats
    sections  the settings groups it reads (``ssao``), shown with their values in --stats
    setup     setup(builder, frame) -> data: declares its targets (formats, sizes), what it reads and
              writes (typed ids of frame/resources.py), persistent textures and their content keys,
              and why it is off when it is
    upload    upload(frame, data): optional; what it owns on the GPU for this frame (instance
              streams, a noise texture), in the renderer's upload stage, before any pass records
    record    record(ctx): encodes its commands, with ctx.data from its setup; bind groups come
              from their specs (``ctx.bind(spec)``: each binding names its source)
    variants  every program (shader variant) it can build, for ``wgpu-cars validate``

Setup declares; the frame graph decides what runs (frame/graph.py). Pass objects live as long as their
renderer and own their resources; everything about one frame comes in through ``frame``
(frame/data.py FrameData) and ``ctx.data``. Passes import this module and passes/shading.py, never
each other.
"""

from __future__ import annotations

from ..frame.data import FrameBuffer, FrameData, PassContext
from ..gpu import bindings as B
from ..gpu.uniforms import Struct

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

FRAME_GROUP = B.BindGroupSpec("frame", [B.uniform("u_frame", FRAME, B.VS | B.FS | B.CS, source=FrameBuffer("frame"))])


class Pass:
    name = "pass"
    sections: tuple = ()

    def setup(self, b, frame: FrameData):  # pragma: no cover - interface
        """Declare reads, writes and targets on ``b`` (frame.graph.PassBuilder); ``b.off(reason)`` when off."""
        raise NotImplementedError

    def upload(self, frame: FrameData, data) -> None:
        """The upload stage: make what this pass owns for the frame (``data``: what its setup returned)."""

    def record(self, ctx: PassContext) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    @classmethod
    def variants(cls) -> list:
        """Every program (shader variant + pipeline state) the pass can build; for validation."""
        return []


def color_attachment(view, clear=(0.0, 0.0, 0.0, 0.0), load=False):
    return {"view": view, "load_op": "load" if load else "clear", "store_op": "store", "clear_value": clear}


def draw_fullscreen(ctx: PassContext, prog, targets, group: int = 1, with_frame: bool = False, depth=None, clear=(0.0, 0.0, 0.0, 0.0),
                    load=False, bind_group=None):
    """Draw one full-screen triangle of ``prog`` with its group ``group`` bound from its spec (or ``bind_group``)."""
    bg = bind_group if bind_group is not None else ctx.bind(prog.groups[group])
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
