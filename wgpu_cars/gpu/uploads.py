"""GPU resources for scene data, created once and reused while the data is unchanged.

* :class:`TextureCache`: one GPU texture per (image, colour space), mips on the GPU.
* :class:`ModelCache`: vertex/index buffers per model, a bind group per material.
* :class:`StreamBuffer`: a buffer rewritten each frame (instances, lights), grown by doubling.
* :class:`BindGroupCache`: bind groups keyed by the identity of what they bind.
* :class:`TexturePool`: the frame graph's transient targets, reused across frames.
* :class:`PersistentTextures`: the frame graph's persistent textures (shadow maps), one per name.

Counters (``created``) let tests assert that a second identical frame creates
nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import wgpu

from .. import limits, materials
from ..errors import warn
from ..materials import MATERIAL_GROUP, MaterialFeatures, ext_group
from ..scene.material import DATA_SLOTS, EXT_SLOTS, SRGB_SLOTS
from ..scene.mesh import VERTEX_FLOATS
from ..vocab import EXT_MAP
from . import bindings as B
from . import textures as T

# neutral 1x1 defaults per slot (see scene/material.py)
_DEFAULTS = {
    "base_color": (255, 255, 255, 255),
    "normal": (128, 128, 255, 255),
    "emissive": (255, 255, 255, 255),
    "metallic": (255, 255, 255, 255),
    "roughness": (255, 255, 255, 255),
    "ao": (255, 255, 255, 255),
    "specular": (255, 255, 255, 255),
}
_DEFAULTS.update({s: (255, 255, 255, 255) for s in EXT_SLOTS})  # never bound: a missing extension map is no binding


class TextureCache:
    def __init__(self, device, max_size: int):
        self.device = device
        self.max_size = max_size
        self._tex: dict = {}
        self.created = 0
        self.megabytes = 0.0  # GPU memory of the textures made so far, mips included

    def get(self, key: str, image: np.ndarray, srgb: bool):
        k = (key, srgb)
        tex = self._tex.get(k)
        if tex is None:
            s = min(1.0, self.max_size / max(image.shape[:2]))  # larger images are downscaled to the limit
            mb = limits.texture_mb([(max(1, int(image.shape[0] * s)), max(1, int(image.shape[1] * s)))])
            limits.MAX_TEXTURE_MB.check(int(self.megabytes + mb), f"texture {key}", "the textures of this renderer would need "
                                        f"{self.megabytes + mb:,.0f} MB of GPU memory with mips", "use smaller textures")
            self.megabytes += mb
            fmt = "rgba8unorm-srgb" if srgb else "rgba8unorm"
            tex = T.upload(self.device, image, fmt, mips=max(image.shape[:2]) > 1, label=key, limit=self.max_size)
            self._tex[k] = tex
            self.created += 1
        return tex

    def default(self, slot: str):
        px = np.array(_DEFAULTS[slot], np.uint8).reshape(1, 1, 4)
        return self.get(f"default:{slot}", px, slot in SRGB_SLOTS)


@dataclass
class SubMeshGPU:
    first_index: int
    index_count: int
    base_vertex: int
    material: int


@dataclass
class ModelGPU:
    vertex_buffer: object
    index_buffer: object
    submeshes: list
    material_groups: list
    material_features: list  # per material: MaterialFeatures (pipeline constants and state)
    material_emits: list
    extras_buffer: object = None  # the second vertex stream (colour, uv1), or None: the model has neither
    material_ext_groups: list = None  # per material: its group 3 (the glTF extensions' maps), or None without any

    @property
    def extras(self) -> bool:
        return self.extras_buffer is not None

    def bind_vertices(self, rp, instance_buffer, first_instance: int, count: int) -> None:
        """Set the mesh, instance ([first, first + count) of ``instance_buffer``) and extras buffers, and the index buffer."""
        rp.set_vertex_buffer(0, self.vertex_buffer)
        rp.set_vertex_buffer(1, instance_buffer, first_instance * 64, count * 64)
        if self.extras_buffer is not None:
            rp.set_vertex_buffer(2, self.extras_buffer)
        rp.set_index_buffer(self.index_buffer, "uint32")


class ModelCache:
    def __init__(self, device, textures: TextureCache, anisotropy: int = 1):
        self.device = device
        self.anisotropy = anisotropy
        self.textures = textures
        self._models: dict = {}
        self.created = 0

    def get(self, model) -> ModelGPU:
        """The model on the GPU, uploaded now if it is not yet, or again after an edit (the renderer's upload stage calls
        this). ``mesh.touch()`` / ``model.touch()`` change the version: the edit is uploaded, the old copy dropped."""
        version = model.version
        hit = self._models.get(model.uid)
        if hit is None or hit[0] != version:
            hit = (version, self._upload(model))
            self._models[model.uid] = hit
            self.created += 1
        return hit[1]

    def __getitem__(self, model) -> ModelGPU:
        """The model on the GPU, for a pass's record: it must have been uploaded in the upload stage."""
        hit = self._models.get(model.uid)
        if hit is None or hit[0] != model.version:
            raise KeyError(f"model {model.name!r} (version {model.version}) was not uploaded in the upload stage (renderer._upload)")
        return hit[1]

    def _upload(self, model) -> ModelGPU:
        dev = self.device
        verts, idx, subs = [], [], []
        vbase = ibase = 0
        for sm in model.submeshes:
            m = sm.mesh
            verts.append(m.interleaved())
            idx.append(m.indices.reshape(-1))
            subs.append(SubMeshGPU(ibase, m.indices.size, vbase, sm.material))
            vbase += m.vertex_count
            ibase += m.indices.size
        vdata = np.concatenate(verts) if verts else np.zeros((1, VERTEX_FLOATS), np.float32)
        idata = np.concatenate(idx).astype(np.uint32) if idx else np.zeros(3, np.uint32)
        vbuf = dev.create_buffer_with_data(label=f"{model.name}:vertices", data=vdata.tobytes(), usage=wgpu.BufferUsage.VERTEX)
        ibuf = dev.create_buffer_with_data(label=f"{model.name}:indices", data=idata.tobytes(), usage=wgpu.BufferUsage.INDEX)
        xbuf = None
        if any(sm.mesh.has_extras for sm in model.submeshes):  # decided per model: one stream for all its sub-meshes
            xdata = np.concatenate([sm.mesh.extras() for sm in model.submeshes])
            xbuf = dev.create_buffer_with_data(label=f"{model.name}:extras", data=xdata.tobytes(), usage=wgpu.BufferUsage.VERTEX)
        groups, features, emits, ext = [], [], [], []
        for mi, mat in enumerate(model.materials):
            group, maps = self._material_group(model, mi, mat)
            groups.append(group)
            feat = MaterialFeatures.of(mat, maps)
            feat = feat._replace(ext_maps=self._fit_ext_maps(model, mat, feat.ext_maps))
            features.append(feat)
            ext.append(self._ext_group(mat, feat.ext_maps))
            emits.append(mat.emits)
        return ModelGPU(vbuf, ibuf, subs, groups, features, emits, xbuf, ext)

    # what the passes that draw materials bind besides group 3, at most: the transparent pass's group 1 (8 textures
    # with the backdrop, 4 samplers) and the material's group 2 (7 of each)
    PASS_TEXTURES, PASS_SAMPLERS = 15, 11

    def _fit_ext_maps(self, model, mat, ext_maps: int) -> int:
        """``ext_maps`` less the maps that would pass the device's textures or samplers per shader stage (WebGPU's
        default 16 holds one extension map beside the transparent pass's bindings; lavapipe's 37 / 32 hold all):
        the last ones in EXT_SLOTS order are left out, with one warning."""
        limits = getattr(self.device, "limits", {}) or {}
        room = min(int(limits.get("max-sampled-textures-per-shader-stage", 16)) - self.PASS_TEXTURES,
                   int(limits.get("max-samplers-per-shader-stage", 16)) - self.PASS_SAMPLERS)
        slots = [s for s in EXT_SLOTS if ext_maps & EXT_MAP[s]]
        if len(slots) <= room:
            return ext_maps
        dropped = slots[max(room, 0):]
        warn(f"{model.name}: material {mat.name!r}: the device binds {max(room, 0)} extension maps beside the passes' own "
             f"textures; {', '.join(dropped)} left out (their factors still apply)")
        for slot in dropped:
            ext_maps &= ~EXT_MAP[slot]
        return ext_maps

    def _ext_group(self, mat, ext_maps: int):
        """Group 3: the extension maps of ``mat`` (EXT_MAP bits ``ext_maps``), each with its own sampler; None without."""
        spec = ext_group(ext_maps)
        if spec is None:
            return None
        res = {}
        for b in spec.bindings:
            slot = b.name.split("_", 1)[1]
            ref = mat.textures[slot]
            if b.kind == "texture":
                res[b.name] = self.textures.get(ref.key, ref.image, slot in SRGB_SLOTS).create_view()
            else:
                res[b.name] = T.material_sampler(self.device, ref.sampler, self.anisotropy)
        return spec.create(self.device, res)

    def _material_group(self, model, index, mat):
        dev = self.device
        views = {}
        for slot in DATA_SLOTS:
            ref = mat.textures.get(slot)
            if ref is None:
                tex = self.textures.default(slot)
                views[f"smp_{slot}"] = T.repeat_sampler(dev, anisotropy=self.anisotropy)
            else:
                tex = self.textures.get(ref.key, ref.image, slot in SRGB_SLOTS)
                views[f"smp_{slot}"] = T.material_sampler(dev, ref.sampler, self.anisotropy)
            views[f"t_{slot}"] = tex.create_view()
        flags = materials.map_flags(mat)
        ubuf = dev.create_buffer_with_data(label=f"{model.name}:{mat.name}", data=materials.pack(mat, flags),
                                           usage=wgpu.BufferUsage.UNIFORM)
        views["u_material"] = ubuf
        return MATERIAL_GROUP.create(dev, views), flags


class StreamBuffer:
    """A buffer whose content is rewritten every frame; reallocated only when it must grow."""

    def __init__(self, device, usage, label: str, min_size: int = 256):
        self.device = device
        self.usage = usage | wgpu.BufferUsage.COPY_DST
        self.label = label
        self.buffer = None
        self.min_size = min_size
        self.created = 0

    def reserve(self, nbytes: int) -> object:
        """The buffer with room for ``nbytes`` (content left to the GPU), reallocated only to grow."""
        need = (max(int(nbytes), self.min_size) + 15) // 16 * 16
        if self.buffer is None or self.buffer.size < need:
            size = max(need, 2 * (self.buffer.size if self.buffer is not None else 0))
            if self.buffer is not None:
                self.buffer.destroy()
            self.buffer = self.device.create_buffer(label=self.label, size=size, usage=self.usage)
            self.created += 1
        return self.buffer

    def write(self, data: bytes | np.ndarray) -> object:
        raw = data.tobytes() if isinstance(data, np.ndarray) else bytes(data)
        self.reserve(len(raw))
        if raw:
            pad = (-len(raw)) % 4
            self.device.queue.write_buffer(self.buffer, 0, raw + b"\0" * pad)
        return self.buffer


class UniformStreams:
    """The frame's small uniforms by name (one per pass and binding), each a :class:`StreamBuffer` made on first use."""

    def __init__(self, device):
        self.device = device
        self._streams: dict[str, StreamBuffer] = {}

    def write(self, name: str, data: bytes):
        s = self._streams.get(name)
        if s is None:
            s = StreamBuffer(self.device, wgpu.BufferUsage.UNIFORM, f"uniform:{name}")
            self._streams[name] = s
        return s.write(data)


class BindGroupCache:
    """Bind groups keyed by the identity of their resources; textures get default views."""

    def __init__(self, device):
        self.device = device
        self._groups: dict = {}
        self._views: dict = {}
        self.created = 0

    def view(self, tex, **kw):
        k = (id(tex), tuple(sorted(kw.items())))
        v = self._views.get(k)
        if v is None:
            v = (tex, tex.create_view(**kw))
            self._views[k] = v
        return v[1]

    def get(self, spec: B.BindGroupSpec, resources: dict):
        key = (spec.key, tuple((n, (id(r[0]),) + tuple(r[1:]) if isinstance(r, tuple) else id(r)) for n, r in sorted(resources.items())))
        hit = self._groups.get(key)
        if hit is None:
            res = {n: (self.view(r) if isinstance(r, wgpu.GPUTexture) else r) for n, r in resources.items()}
            hit = (spec.create(self.device, res), tuple(resources.values()))  # keep referents alive
            self._groups[key] = hit
            self.created += 1
        return hit[0]

    def clear(self):
        self._groups.clear()
        self._views.clear()


def _usage(desc) -> int:
    usage = wgpu.TextureUsage.COPY_SRC
    if "render" in desc.usage:
        usage |= wgpu.TextureUsage.RENDER_ATTACHMENT
    if "sampled" in desc.usage:
        usage |= wgpu.TextureUsage.TEXTURE_BINDING
    if "storage" in desc.usage:
        usage |= wgpu.TextureUsage.STORAGE_BINDING
    if "copy_dst" in desc.usage:
        usage |= wgpu.TextureUsage.COPY_DST
    return usage


class PersistentTextures:
    """Textures that keep their content from frame to frame, one per resource name; a new description
    (size, layers) replaces the texture. What they hold is the frame graph's History, not this class's."""

    def __init__(self, device):
        self.device = device
        self._tex: dict = {}  # name -> (desc, texture)
        self.created = 0

    def get(self, name: str, desc):
        held = self._tex.get(name)
        if held is not None and held[0] == desc:
            return held[1]
        if held is not None:
            held[1].destroy()
        w, h = desc.extent((1, 1))
        tex = T.create(self.device, (w, h), desc.format, _usage(desc), mips=desc.mips, layers=desc.layers, label=name)
        self._tex[name] = (desc, tex)
        self.created += 1
        return tex


class TexturePool:
    """Physical textures for the frame graph's transient slots, keyed by description and size.

    Textures no frame has used for ``keep_frames`` frames are destroyed, so
    switching a feature off frees its targets (not only a resize does).
    """

    def __init__(self, device, keep_frames: int = 30):
        self.device = device
        self._free: dict = {}
        self._last_used: dict = {}
        self._frame = 0
        self.keep_frames = keep_frames
        self.created = 0

    def acquire(self, descs: dict, render_size) -> dict:
        """``{slot id: TextureDesc}`` -> ``{slot id: GPUTexture}``, reusing last frame's textures."""
        taken: dict = {}
        used: dict = {}
        for sid, desc in sorted(descs.items()):
            w, h = desc.extent(render_size)
            key = (desc, w, h)
            lst = self._free.setdefault(key, [])
            n = used.get(key, 0)
            if n >= len(lst):
                lst.append(T.create(self.device, (w, h), desc.format, _usage(desc), mips=desc.mips, layers=desc.layers,
                                    label=f"transient{sid}:{desc.format}"))
                self.created += 1
            taken[sid] = lst[n]
            used[key] = n + 1
        self._frame += 1
        for key in used:
            self._last_used[key] = self._frame
        for key in [k for k, t in self._last_used.items() if self._frame - t > self.keep_frames]:
            for tex in self._free.pop(key, []):
                tex.destroy()
            del self._last_used[key]
        return taken

    def clear(self) -> int:
        """Destroy every pooled texture (after a resize); returns how many."""
        dropped = 0
        for lst in self._free.values():
            for t in lst:
                t.destroy()
                dropped += 1
        self._free.clear()
        self._last_used.clear()
        return dropped

    @property
    def count(self) -> int:
        return sum(len(v) for v in self._free.values())
