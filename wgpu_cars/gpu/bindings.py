"""One binding description feeds the bind group layout, the bind group and the WGSL.

A pass lists its bind groups as :class:`BindGroupSpec` objects. From that single
list we build the explicit ``GPUBindGroupLayout`` (no ``layout="auto"``
anywhere in the renderer), the ``@group(g) @binding(b) var ...`` declarations
that the shader loader prepends to the pass's WGSL, and the ``GPUBindGroup``:
each binding names its ``source`` (a frame resource, a sampler, a uniform
written from the frame, a buffer of the frame, a texture the pass owns: see
:mod:`wgpu_cars.frame.data`), and the pass context binds the whole group from
the spec (``ctx.bind(spec)``), so no pass keeps a second list of what to bind.
The Python name is the WGSL name.

Groups are ordered by how often they change: 0 frame, 1 pass inputs,
2 material, 3 object.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import wgpu

from .uniforms import Struct

VS = wgpu.ShaderStage.VERTEX
FS = wgpu.ShaderStage.FRAGMENT
CS = wgpu.ShaderStage.COMPUTE

_TEXTURE_WGSL = {
    ("float", "2d"): "texture_2d<f32>",
    ("unfilterable-float", "2d"): "texture_2d<f32>",
    ("float", "2d-array"): "texture_2d_array<f32>",
    ("unfilterable-float", "2d-array"): "texture_2d_array<f32>",
    ("float", "cube"): "texture_cube<f32>",
    ("float", "cube-array"): "texture_cube_array<f32>",
    ("uint", "2d"): "texture_2d<u32>",
    ("depth", "2d"): "texture_depth_2d",
    ("depth", "2d-array"): "texture_depth_2d_array",
    ("depth", "cube"): "texture_depth_cube",
    ("depth", "cube-array"): "texture_depth_cube_array",
}


@dataclass(frozen=True)
class Binding:
    """One resource slot. Build these with the helper functions below."""

    name: str
    kind: str  # uniform | storage | texture | sampler | storage_texture
    wgsl_type: str
    visibility: int = VS | FS
    sample_type: str = "float"
    view_dimension: str = "2d"
    sampler_type: str = "filtering"
    read_only: bool = True
    texel_format: str = ""
    struct: Struct | None = None
    dynamic: bool = False  # a uniform bound at an offset given per draw (set_bind_group's dynamic offsets)
    # where the pass context finds the resource (frame/data.py); not part of the layout, so not compared
    source: object = field(default=None, compare=False)

    def layout_entry(self, index: int) -> dict:
        entry = {"binding": index, "visibility": self.visibility}
        if self.kind == "uniform":
            entry["buffer"] = {"type": wgpu.BufferBindingType.uniform}
            if self.dynamic:
                entry["buffer"]["has_dynamic_offset"] = True
        elif self.kind == "storage":
            t = wgpu.BufferBindingType.read_only_storage if self.read_only else wgpu.BufferBindingType.storage
            entry["buffer"] = {"type": t}
        elif self.kind == "texture":
            entry["texture"] = {"sample_type": self.sample_type, "view_dimension": self.view_dimension, "multisampled": False}
        elif self.kind == "sampler":
            entry["sampler"] = {"type": self.sampler_type}
        elif self.kind == "storage_texture":
            entry["storage_texture"] = {"access": "write-only", "format": self.texel_format, "view_dimension": self.view_dimension}
        else:  # pragma: no cover - guarded by the constructors
            raise ValueError(self.kind)
        return entry

    def wgsl(self, group: int, index: int) -> str:
        if self.kind == "uniform":
            space = "<uniform>"
        elif self.kind == "storage":
            space = "<storage, read>" if self.read_only else "<storage, read_write>"
        else:
            space = ""
        return f"@group({group}) @binding({index}) var{space} {self.name}: {self.wgsl_type};"


def uniform(name: str, struct: Struct, visibility: int = VS | FS, source=None, dynamic: bool = False) -> Binding:
    """``dynamic``: one struct of a buffer of many, chosen per draw by a dynamic offset (bind ``(buffer, 0, struct.size)``)."""
    return Binding(name, "uniform", struct.name, visibility, struct=struct, source=source, dynamic=dynamic)


def storage(name: str, wgsl_type: str, visibility: int = FS, read_only: bool = True, struct: Struct | None = None,
            source=None) -> Binding:
    if not read_only and visibility & VS:
        raise ValueError(f"{name}: writable storage is not allowed in vertex shaders")
    return Binding(name, "storage", wgsl_type, visibility, read_only=read_only, struct=struct, source=source)


def texture(name: str, dim: str = "2d", sample: str = "float", visibility: int = FS, source=None) -> Binding:
    try:
        wgsl_type = _TEXTURE_WGSL[(sample, dim)]
    except KeyError:
        raise ValueError(f"{name}: no WGSL texture type for sample_type={sample!r}, dimension={dim!r}") from None
    return Binding(name, "texture", wgsl_type, visibility, sample_type=sample, view_dimension=dim, source=source)


def sampler(name: str, kind: str = "filtering", visibility: int = FS, source=None) -> Binding:
    wgsl_type = "sampler_comparison" if kind == "comparison" else "sampler"
    return Binding(name, "sampler", wgsl_type, visibility, sampler_type=kind, source=source)


def storage_texture(name: str, texel_format: str, dim: str = "2d", visibility: int = CS, source=None) -> Binding:
    kinds = {"2d": "texture_storage_2d", "2d-array": "texture_storage_2d_array"}
    return Binding(name, "storage_texture", f"{kinds[dim]}<{texel_format}, write>", visibility, view_dimension=dim,
                   texel_format=texel_format, source=source)


_LAYOUTS: dict = {}


class BindGroupSpec:
    """An ordered list of bindings for one ``@group``."""

    def __init__(self, label: str, bindings):
        self.label = label
        self.bindings = tuple(bindings)
        names = [b.name for b in self.bindings]
        dupes = {n for n in names if names.count(n) > 1}
        if dupes:
            raise ValueError(f"bind group {label!r}: duplicate binding names {sorted(dupes)}")

    @property
    def key(self) -> tuple:
        return (self.label, self.bindings)

    # Specs are values: two specs with the same bindings are the same layout,
    # so program keys (and the pipeline cache) stay stable across frames.
    def __eq__(self, other):
        return isinstance(other, BindGroupSpec) and self.key == other.key

    def __hash__(self):
        return hash(self.key)

    def layout(self, device):
        k = (id(device), self.key)
        lay = _LAYOUTS.get(k)
        if lay is None:
            lay = device.create_bind_group_layout(label=self.label, entries=[b.layout_entry(i) for i, b in enumerate(self.bindings)])
            _LAYOUTS[k] = lay
        return lay

    def wgsl(self, group: int) -> str:
        lines = [f"// group {group}: {self.label}"]
        lines += [b.wgsl(group, i) for i, b in enumerate(self.bindings)]
        return "\n".join(lines) + "\n"

    def structs(self) -> list:
        return [b.struct for b in self.bindings if b.struct is not None]

    def create(self, device, resources: dict):
        """A bind group from ``{binding name: buffer | texture view | sampler}``."""
        expected = [b.name for b in self.bindings]
        missing = [n for n in expected if n not in resources]
        extra = [n for n in resources if n not in expected]
        if missing or extra:
            raise KeyError(f"bind group {self.label!r}: missing {missing}, unexpected {extra}; expected {expected}")
        entries = []
        for i, b in enumerate(self.bindings):
            res = resources[b.name]
            if b.kind in ("uniform", "storage"):
                if isinstance(res, tuple):  # (buffer, offset, size)
                    buf, off, size = res
                    res = {"buffer": buf, "offset": off, "size": size}
                else:
                    res = {"buffer": res, "offset": 0, "size": res.size}
            entries.append({"binding": i, "resource": res})
        return device.create_bind_group(label=self.label, layout=self.layout(device), entries=entries)


def bindings_wgsl(groups) -> str:
    """Declarations for a list of groups; ``None`` entries keep their index free."""
    return "\n".join(spec.wgsl(g) for g, spec in enumerate(groups) if spec is not None)
