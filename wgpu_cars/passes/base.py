"""What every pass shares: the Frame uniform, the pass interface, the record context.

A pass object declares ``reads``, ``writes`` and ``optional`` (resource names)
for the frame graph, lists the programs (shader variants) it can build for
``wgpu-cars validate``, and records its commands in :meth:`Pass.record`. It
never decides whether it runs: the graph does.
"""

from __future__ import annotations

from dataclasses import dataclass, field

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
        ("camera_pos", "vec4f"),  # world position of the camera (f32; debug views only)
        ("viewport", "vec4f"),  # render width, height, 1/width, 1/height
        ("clip", "vec4f"),  # near, far, frame index, scene radius
    ],
)

FRAME_GROUP = B.BindGroupSpec("frame", [B.uniform("u_frame", FRAME, B.VS | B.FS | B.CS)])


@dataclass
class PassContext:
    """Everything a pass needs to record: the encoder, its resources, the frame's data."""

    device: object
    encoder: object
    resources: dict  # resource name -> GPUTexture (transient or imported)
    frame_group: object  # the bind group of FRAME_GROUP
    frame: object  # renderer.FrameData: draw lists, lights, camera matrices, settings
    timer: object  # gpu.timing.PassTimer
    pass_name: str = ""
    present: frozenset = frozenset()  # optional inputs that exist this frame
    stats: dict = field(default_factory=dict)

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
    reads: tuple = ()
    writes: tuple = ()
    optional: tuple = ()

    def record(self, ctx: PassContext) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    @classmethod
    def variants(cls) -> list:
        """Every program (shader variant + pipeline state) the pass can build; for validation."""
        return []


def color_attachment(view, clear=(0.0, 0.0, 0.0, 0.0), load=False):
    return {"view": view, "load_op": "load" if load else "clear", "store_op": "store", "clear_value": clear}


def draw_fullscreen(ctx, prog, resources: dict, targets, group: int = 1, with_frame: bool = False, depth=None, clear=(0.0, 0.0, 0.0, 0.0), load=False):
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
