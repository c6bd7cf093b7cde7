"""The contracts between the renderer and its passes: one frame's data, the record context, binding sources.

::

    renderer._prepare  ->  FrameData      (CPU, once per frame: settings, camera, draw lists, lights, shadows)
    pass.setup(b, f)   ->  data           (declares resources on the graph; what its record needs)
    renderer._upload   ->  FrameData      (the upload stage: models, instance and light streams, what passes own)
    pass.record(ctx)                      (ctx: PassContext; binds groups from their specs, encodes)

A binding names its source once, in its :class:`~wgpu_cars.gpu.bindings.BindGroupSpec`:

============================  ===========================================================================
source                        resolved by :meth:`PassContext.bind` to
============================  ===========================================================================
a ``ResourceId``              the frame resource's texture (a view of the binding's dimension)
``Sampler("linear")``         one of the renderer's samplers (``linear``, ``nearest``, ``shadow``, ...)
``Uniform(pack)``             ``pack(ctx)`` -> bytes, written to a stream buffer of this (pass, binding)
``FrameBuffer("lights")``     a buffer the upload stage wrote for the frame (``FrameData.buffers``)
``Owned(get)``                ``get(ctx)``: a texture or buffer the pass itself owns (the SSAO noise)
``GIVEN``                     given at each draw: ``ctx.bind(spec, t_src=texture)`` (a chain of draws)
============================  ===========================================================================
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .resources import HDR, LDR, ResourceId

if TYPE_CHECKING:  # the types of the fields below; importing them at run time would tie frame/ to the GPU modules
    import wgpu

    from ..gpu.bindings import BindGroupSpec
    from ..gpu.timing import PassTimer
    from ..gpu.uploads import BindGroupCache, ModelCache, UniformStreams
    from ..scene.camera import Camera, Frustum
    from ..scene.scene import Scene
    from ..settings import RenderSettings
    from .drawlist import DrawList
    from .lights import PackedLights
    from .shadows import ShadowSetup
    from .views import View


# -- binding sources --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Sampler:
    """One of the renderer's samplers, by name (``Renderer.samplers``)."""

    name: str


@dataclass(frozen=True)
class Uniform:
    """A uniform packed from the frame at bind time: ``pack(ctx) -> bytes``. Its stream buffer (one per pass and
    binding) holds the last write of the frame when the GPU runs, so every bind of it in one frame must pack the same
    bytes (a per-draw value is an offset into one buffer, as the shadow views do, or a ``GIVEN`` binding)."""

    pack: Callable


@dataclass(frozen=True)
class FrameBuffer:
    """A buffer the upload stage wrote for this frame (``FrameData.buffers[name]``)."""

    name: str


@dataclass(frozen=True)
class Owned:
    """A resource the pass owns (made in its upload hook): ``get(ctx)`` returns it."""

    get: Callable


@dataclass(frozen=True)
class _Given:
    """The resource is given at each draw (``ctx.bind(spec, name=resource)``): a pass that walks a chain of textures."""

    def __repr__(self) -> str:
        return "GIVEN"


GIVEN = _Given()


# -- the frame ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class OtherFrame:
    """The previous or next frame of a sequence, for motion: its camera and, per object of this frame, the instance
    transforms there (``None`` for an object that is not in it: it counts as not moving)."""

    camera: Camera
    transforms: tuple  # per object of this frame's scene: (K,4,4) float64 or None


@dataclass(frozen=True)
class DataRequest:
    """What the data pass (passes/data.py) writes this frame: its targets, which surface each pixel's data belongs to
    (``layer``: ``opaque``, the nearest opaque surface, or ``first``, the nearest one, blended ones included), the ids
    and the other frames for motion."""

    instance: bool = False
    coordinates: bool = False
    motion: bool = False  # to the previous frame
    motion_next: bool = False  # to the next frame
    normal: bool = False  # the first layer's normal (the opaque layer's comes from the G-buffer)
    depth: bool = False  # the first layer's depth (the opaque layer's is the G-buffer's)
    layer: str = "opaque"
    ids: object = None  # frame/ids.IdTable
    previous: OtherFrame | None = None
    next: OtherFrame | None = None

    @property
    def runs(self) -> bool:
        return self.instance or self.coordinates or self.motion or self.motion_next or self.normal or self.depth


@dataclass
class Blackboard:
    """The frame's current images, handed from pass to pass (Filament's Blackboard), as typed ids.

    ``ldr`` is the display image so far: the tone mapper's output, then each post pass that runs
    (debug view, post filter, resolve, FXAA) reads it and replaces it with its own target. ``hdr``
    is the linear image, at output size once resolved.
    """

    ldr: ResourceId = LDR
    hdr: ResourceId = HDR


@dataclass
class FrameData:
    """What passes read in setup and record: prepared on the CPU for one frame (renderer._prepare), plus the
    buffers of the upload stage (renderer._upload)."""

    settings: RenderSettings  # resolved for this frame
    camera: Camera
    origin: np.ndarray  # world position of the camera; everything on the GPU is relative to it
    render_size: tuple[int, int]
    output_size: tuple[int, int]
    view_rot: np.ndarray  # camera-relative world -> view (rotation only)
    proj: np.ndarray
    frustum: Frustum  # camera-relative (or the frozen culling camera's)
    main_draws: DrawList  # the camera's visible batches and instances
    models: ModelCache  # the GPU models: every model of a draw list is resident after the upload stage
    lights: PackedLights
    shadows: ShadowSetup  # which lights cast, cascades, content keys
    ambient: tuple
    background: tuple
    env_rotation: tuple[float, float]  # cos, sin of the environment's rotation about +Y
    env_intensity: float
    bind_groups: BindGroupCache
    samplers: dict[str, wgpu.GPUSampler]
    streams: UniformStreams  # the frame's small uniforms, one stream buffer per name, rewritten in place each frame
    device: wgpu.GPUDevice
    scene: Scene | None = None
    debug_view: View | None = None
    output: str = "ldr"  # what the frame returns: the display image or the linear HDR image
    data: DataRequest | None = None  # the render data asked for (Renderer.render(outputs=...)); None: a picture only
    board: Blackboard = field(default_factory=Blackboard)
    buffers: dict[str, wgpu.GPUBuffer] = field(default_factory=dict)  # the upload stage's: "instances", "lights"
    deforms: object = None  # the upload stage's gpu.deform.FrameDeforms: skinned and morphed parts (None: nothing deformed)

    def uniform(self, name: str, data: bytes) -> wgpu.GPUBuffer:
        """``data`` in the stream buffer ``name`` (one per pass and binding; made on first use)."""
        return self.streams.write(name, data)

    @property
    def instance_buffer(self) -> wgpu.GPUBuffer:
        return self.buffers["instances"]

    @property
    def light_buffer(self) -> wgpu.GPUBuffer:
        return self.buffers["lights"]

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

    device: wgpu.GPUDevice
    encoder: wgpu.GPUCommandEncoder
    resources: dict[ResourceId, wgpu.GPUTexture]  # transient, persistent or imported
    frame_group: wgpu.GPUBindGroup  # the bind group of FRAME_GROUP
    frame: FrameData
    timer: PassTimer
    pass_name: str = ""
    present: frozenset = frozenset()  # optional inputs (ResourceIds) that exist this frame
    data: object = None  # what this pass's setup returned
    stats: dict = field(default_factory=dict)  # the pass's own figures for --stats (draws, culled casters)
    owner: object = None  # the pass object (for Owned sources)

    def texture(self, r: ResourceId) -> wgpu.GPUTexture:
        try:
            return self.resources[r]
        except KeyError:
            raise KeyError(f"pass {self.pass_name!r} resolved {r}, which it did not declare or which this frame lacks") from None

    def view(self, r: ResourceId, **kw) -> wgpu.GPUTextureView:
        return self.texture(r).create_view(**kw)

    def has(self, r: ResourceId) -> bool:
        """Whether an optional input is present this frame."""
        return r in self.present

    # -- binding ----------------------------------------------------------------------------------
    def resolve(self, binding) -> object:
        """The resource one binding of a spec names (its ``source``), for this frame."""
        src = binding.source
        f = self.frame
        if isinstance(src, ResourceId):
            tex = self.texture(src)
            if binding.kind == "texture" and binding.view_dimension != "2d":
                return f.bind_groups.view(tex, dimension=binding.view_dimension)
            return tex
        if isinstance(src, Sampler):
            return f.samplers[src.name]
        if isinstance(src, Uniform):
            return f.uniform(f"{self.pass_name}:{binding.name}", src.pack(self))
        if isinstance(src, FrameBuffer):
            return f.buffers[src.name]
        if isinstance(src, Owned):
            return src.get(self)
        raise TypeError(f"binding {binding.name!r}: no source (or an unknown kind of source: {src!r}); "
                        "give it one in its BindGroupSpec (frame/data.py lists the kinds)")

    def bind(self, spec: BindGroupSpec, **given) -> wgpu.GPUBindGroup:
        """The bind group of ``spec`` for this frame: every binding resolved from its source, the ``GIVEN`` ones from
        ``given`` (by binding name); cached by the identity of what it binds."""
        expected = {b.name for b in spec.bindings if b.source is GIVEN}
        if set(given) != expected:
            raise TypeError(f"bind group {spec.label!r}: give exactly {sorted(expected)} at this draw, got {sorted(given)}")
        res = {}
        for b in spec.bindings:
            if b.source is GIVEN:
                tex = given[b.name]
                res[b.name] = self.frame.bind_groups.view(tex, dimension=b.view_dimension) if b.view_dimension != "2d" else tex
            else:
                res[b.name] = self.resolve(b)
        return self.frame.bind_groups.get(spec, res)

    # -- passes -----------------------------------------------------------------------------------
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
