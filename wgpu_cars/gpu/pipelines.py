"""Pipeline cache and the small program objects passes are built from.

A :class:`RenderProgram` is a WGSL entry file, its variant flags, its bind
group specs and its fixed-function state. ``pipeline(device)`` compiles the
module and builds the pipeline with an explicit layout, once per distinct key;
the cache counts what it creates, so tests can assert that a second frame
creates nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import shaders
from .bindings import bindings_wgsl
from .uniforms import enums_used, wgsl_enums, wgsl_structs


class PipelineCache:
    def __init__(self):
        self._modules: dict = {}
        self._pipelines: dict = {}
        self._empty_layouts: dict = {}
        self.modules_created = 0
        self.pipelines_created = 0

    def module(self, device, key, build_source):
        mod = self._modules.get(key)
        if mod is None:
            src = build_source()
            mod = shaders.compile_module(device, src)
            self._modules[key] = mod
            self.modules_created += 1
        return mod

    def pipeline(self, key, build):
        pipe = self._pipelines.get(key)
        if pipe is None:
            pipe = build()
            self._pipelines[key] = pipe
            self.pipelines_created += 1
        return pipe

    def pipelines(self) -> dict:
        """``{key: pipeline}`` of every pipeline made so far (a key holds its program: ``("render", program, variant)``)."""
        return dict(self._pipelines)

    def empty_layout(self, device):
        lay = self._empty_layouts.get(id(device))
        if lay is None:
            lay = device.create_bind_group_layout(label="empty", entries=[])
            self._empty_layouts[id(device)] = lay
        return lay

    def clear(self):
        self._modules.clear()
        self._pipelines.clear()


CACHE = PipelineCache()


def _freeze(d):
    return tuple(sorted((k, v) for k, v in (d or {}).items()))


@dataclass(frozen=True)
class Program:
    """Shared part of render and compute programs: source, flags, groups."""

    shader: str
    groups: tuple = ()  # BindGroupSpec or None per group index
    flags: tuple = ()  # sorted (name, value)
    constants: tuple = ()  # sorted (name, value): WGSL override constants
    prelude: str = ""  # more generated WGSL for the header (gpu.vertex's VertexIn)

    @staticmethod
    def make(cls, shader, groups, flags=None, constants=None, **kw):
        return cls(shader=shader, groups=tuple(groups), flags=_freeze(flags), constants=_freeze(constants), **kw)

    def header(self) -> str:
        specs = [g for g in self.groups if g is not None]
        structs = [s for g in specs for s in g.structs()]
        return self.prelude + wgsl_structs(*structs) + "\n" + bindings_wgsl(self.groups)

    def source(self) -> shaders.ShaderSource:
        """The module: generated header (the enums its text names, its structs, its bindings), then the WGSL."""
        header = self.header()
        first = shaders.load(self.shader, dict(self.flags), header=header, header_name=f"<bindings of {self.shader}>")
        enums = enums_used(first.text)
        if not enums:
            return first
        return shaders.load(self.shader, dict(self.flags), header=wgsl_enums(enums) + "\n" + header,
                            header_name=f"<bindings of {self.shader}>")

    def module(self, device, cache: PipelineCache = CACHE):
        key = (self.shader, self.flags, tuple(g.key if g else None for g in self.groups), self.prelude, shaders.variant_key())
        return cache.module(device, key, self.source)

    def layout(self, device, cache: PipelineCache = CACHE):
        lays = [g.layout(device) if g is not None else cache.empty_layout(device) for g in self.groups]
        return device.create_pipeline_layout(label=self.shader, bind_group_layouts=lays)


@dataclass(frozen=True)
class RenderProgram(Program):
    vs_entry: str = "vs_main"
    fs_entry: str | None = "fs_main"
    targets: tuple = ()  # colour target formats, or (format, blend) pairs
    depth_format: str | None = None
    depth_write: bool = False
    depth_compare: str = "always"
    depth_bias: int = 0
    depth_bias_slope: float = 0.0
    cull_mode: str = "none"
    front_face: str = "ccw"  # "cw" for instances whose transform mirrors (negative determinant): see frame/drawlist
    vertex_buffers: tuple = ()  # frozen vertex buffer layouts (gpu.vertex.layouts), with the VertexIn prelude
    topology: str = "triangle-list"

    @classmethod
    def create(cls, shader, groups, flags=None, constants=None, **kw):
        targets = kw.pop("targets", ())
        kw["targets"] = tuple(t if isinstance(t, tuple) else (t, None) for t in targets)
        return Program.make(cls, shader, groups, flags, constants, **kw)

    def pipeline(self, device, cache: PipelineCache = CACHE):
        def build():
            mod = self.module(device, cache)
            consts = dict(self.constants)
            vertex = {"module": mod, "entry_point": self.vs_entry, "buffers": [_unfreeze_vb(vb) for vb in self.vertex_buffers]}
            if consts:
                vertex["constants"] = consts
            desc = {
                "label": self.shader,
                "layout": self.layout(device, cache),
                "vertex": vertex,
                "primitive": {"topology": self.topology, "cull_mode": self.cull_mode, "front_face": self.front_face},
            }
            if self.fs_entry is not None:
                targets = []
                for fmt, blend in self.targets:
                    t = {"format": fmt}
                    if blend is not None:
                        t["blend"] = _unfreeze(blend)
                    targets.append(t)
                frag = {"module": mod, "entry_point": self.fs_entry, "targets": targets}
                if consts:
                    frag["constants"] = consts
                desc["fragment"] = frag
            if self.depth_format:
                desc["depth_stencil"] = {
                    "format": self.depth_format,
                    "depth_write_enabled": self.depth_write,
                    "depth_compare": self.depth_compare,
                    "depth_bias": self.depth_bias,
                    "depth_bias_slope_scale": self.depth_bias_slope,
                }
            try:
                return device.create_render_pipeline(**desc)
            except Exception as exc:
                raise shaders.ShaderError(f"{self.shader}: render pipeline creation failed: {exc}") from None

        return cache.pipeline(("render", self, shaders.variant_key()), build)


@dataclass(frozen=True)
class ComputeProgram(Program):
    entry: str = "cs_main"

    @classmethod
    def create(cls, shader, groups, flags=None, constants=None, **kw):
        return Program.make(cls, shader, groups, flags, constants, **kw)

    def pipeline(self, device, cache: PipelineCache = CACHE):
        def build():
            stage = {"module": self.module(device, cache), "entry_point": self.entry}
            if self.constants:
                stage["constants"] = dict(self.constants)
            try:
                return device.create_compute_pipeline(label=self.shader, layout=self.layout(device, cache), compute=stage)
            except Exception as exc:
                raise shaders.ShaderError(f"{self.shader}: compute pipeline creation failed: {exc}") from None

        return cache.pipeline(("compute", self, shaders.variant_key()), build)

    def run(self, device, bind_group, workgroups: tuple, label: str = "") -> None:
        """Record and submit one dispatch of this program on its own encoder (load-time work: IBL maps, the environment cube)."""
        enc = device.create_command_encoder(label=label or self.shader)
        cp = enc.begin_compute_pass()
        cp.set_pipeline(self.pipeline(device))
        cp.set_bind_group(0, bind_group)
        cp.dispatch_workgroups(*workgroups)
        cp.end()
        device.queue.submit([enc.finish()])


def freeze(obj):
    """Make nested dict/list structures hashable for program keys."""
    if isinstance(obj, dict):
        return ("__dict__",) + tuple(sorted((k, freeze(v)) for k, v in obj.items()))
    if isinstance(obj, (list, tuple)):
        return tuple(freeze(v) for v in obj)
    return obj


def _unfreeze(obj):
    if isinstance(obj, tuple) and obj and obj[0] == "__dict__":
        return {k: _unfreeze(v) for k, v in obj[1:]}
    if isinstance(obj, tuple):
        return [_unfreeze(v) for v in obj]
    return obj


def _unfreeze_vb(vb):
    return _unfreeze(vb)


ADDITIVE = freeze({"color": {"operation": "add", "src_factor": "one", "dst_factor": "one"},
                   "alpha": {"operation": "add", "src_factor": "one", "dst_factor": "one"}})

