"""Skins and morph targets on the GPU: the vertex-shader deformation of posed parts (glTF skins and morph targets).

A posed skinned or morphed part (``SceneObject.deform``, made by ``Scene.at`` and by a render without a time:
:mod:`wgpu_cars.scene.animation`) is drawn by a *deformed* variant of the G-buffer, shadow and transparent
programs; every other draw keeps its static program, unchanged. What the variant reads:

* **the skin stream** (per model, made once): a third vertex stream, per four influences ``joints``
  ``uint16x4`` and ``weights`` ``unorm16x4`` (16 bytes; 32 with ``JOINTS_1``/``WEIGHTS_1``), at the locations
  after the instance matrix and the extras (:mod:`wgpu_cars.gpu.vertex`). Weights are quantised so that each
  vertex's sum is exactly 65535 (largest remainder): a vertex on one joint gets that joint's matrix exactly.
* **the morph deltas** (per model, made once): one storage buffer ``sb_morph: array<vec4f>``; per sub-mesh a
  block laid out target-major, ``[(t * N + v) * A + a]`` for N vertices and its A morphed attributes
  (position, normal, tangent: the ones it has), then, for a primitive with flat normals, its N base positions
  (the shader rebuilds each morphed face's normal from its three corners).
* **per frame**: the joint matrices of every skinned object (model space: joint world x inverse bind), and
  ``sb_morph_weights: array<vec2f>``, every morphed object's non-zero weights as (weight, target index); the
  instance's camera-relative matrix multiplies the blended skin matrix, so normals use the cofactor of that
  product (``normal_matrix``), as for any mesh. A skin of up to :data:`UNIFORM_JOINTS` joints reads them from
  a uniform block ``u_joints.m: array<mat4x4f, 1024>`` (64 KiB, WebGPU's guaranteed uniform binding) at a
  dynamic offset, each object's matrices at an aligned offset of one uniform buffer; a larger skin from a
  storage buffer ``sb_joints: array<mat4x4f>`` from its ``joint_base`` (the ``JOINTS_STORAGE`` variant).
  Measured on lavapipe: the uniform block is about 3x faster per vertex than the storage buffer.
* **per draw**: one :data:`DEFORM_PARAMS` record per (object, sub-mesh) in a uniform buffer, chosen by a
  dynamic offset: the object's first joint and weights, the sub-mesh's block and slots.

The four bindings are group 3 (:data:`DEFORM_GROUP`, or :data:`DEFORM_GROUP_STORAGE` for big skins), one bind
group per model (its morph buffer). The device's ``max-storage-buffer-binding-size`` caps a model's morph deltas
(:func:`morph_target_cap`) and a frame's joints of big skins; what does not fit is drawn undeformed with one
warning naming the file (:class:`DeformCache`), never a wrong shape.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
import wgpu

from ..errors import warn
from ..scene.animation import SkinVertices
from ..vocab import DEFORM
from . import bindings as B
from . import vertex
from .uniforms import Struct
from .uploads import StreamBuffer

NONE = DEFORM["none"]
GROUP_INDEX = 3  # bind group 3: "object" data (gpu/bindings.py's order)
WEIGHT_ONE = 65535  # unorm16

DEFORM_PARAMS = Struct("DeformParams", [
    ("joint_base", "u32"),  # the object's first matrix in sb_joints
    ("weight_base", "u32"),  # its first (weight, target) in sb_morph_weights
    ("weight_count", "u32"),  # its non-zero morph weights
    ("skinned", "u32"),  # 1: blend the joints; 0: a sub-mesh without skin data (drawn at the instance transform)
    ("morph_base", "u32"),  # the sub-mesh's first vec4f in sb_morph
    ("vertex_base", "u32"),  # its first vertex in the model's vertex buffer: vertex_index - this is the local vertex
    ("vertex_count", "u32"),  # N
    ("stride", "u32"),  # A: vec4f per (target, vertex)
    ("position_slot", "u32"),  # a in [0, A) of each attribute's delta, or DEFORM_NONE
    ("normal_slot", "u32"),
    ("tangent_slot", "u32"),
    ("flat_base", "u32"),  # flat normals: the sub-mesh's base positions (N vec4f), or DEFORM_NONE
])

UNIFORM_JOINTS = 1024  # matrices of one skin in the uniform block: 64 KiB, the uniform binding size WebGPU guarantees
JOINT_BLOCK = Struct("JointBlock", [("m", f"array<mat4x4f, {UNIFORM_JOINTS}>")])

DEFORM_GROUP = B.BindGroupSpec("deform", [
    B.uniform("u_deform", DEFORM_PARAMS, B.VS, dynamic=True),
    B.uniform("u_joints", JOINT_BLOCK, B.VS, dynamic=True),
    B.storage("sb_morph_weights", "array<vec2f>", B.VS),
    B.storage("sb_morph", "array<vec4f>", B.VS),
])
DEFORM_GROUP_STORAGE = B.BindGroupSpec("deform_storage", [  # skins of more joints than the uniform block holds
    B.uniform("u_deform", DEFORM_PARAMS, B.VS, dynamic=True),
    B.storage("sb_joints", "array<mat4x4f>", B.VS),
    B.storage("sb_morph_weights", "array<vec2f>", B.VS),
    B.storage("sb_morph", "array<vec4f>", B.VS),
])


@dataclass(frozen=True)
class Deformation:
    """Which deformed variant a draw needs: ``skin`` influences (0, 4 or 8), whether it is morphed, and ``big``: a skin of
    more than :data:`UNIFORM_JOINTS` joints, whose matrices are read from a storage buffer."""

    skin: int = 0
    morph: bool = False
    big: bool = False

    def __bool__(self) -> bool:
        return bool(self.skin or self.morph)

    def flags(self, normals: bool = True) -> dict:
        """The shader flags: only ``DEFORMED`` (false) for a static draw, so its program is the one it always was.
        ``normals``: the variant deforms normals and tangents too (the G-buffer and transparent passes; the shadow
        passes need positions only)."""
        if not self:
            return {"DEFORMED": False}
        return {"DEFORMED": True, "SKINNED": self.skin > 0, "SKIN8": self.skin == 8, "MORPHED": self.morph,
                "DEFORM_NORMALS": normals, "JOINTS_STORAGE": self.big}

    @property
    def group(self) -> B.BindGroupSpec:
        return DEFORM_GROUP_STORAGE if self.big else DEFORM_GROUP

    def groups(self, groups: list) -> list:
        """A program's bind groups with its deform group at index 3 when deformed."""
        if not self:
            return list(groups)
        return list(groups) + [None] * (GROUP_INDEX - len(groups)) + [self.group]

    @property
    def label(self) -> str:
        return (f"+skin{self.skin}" if self.skin else "") + ("+morph" if self.morph else "") + ("+big" if self.big else "")

    @classmethod
    def all(cls) -> list:
        """Every deformed variant (not the static one)."""
        return [cls(s, m, b) for s, m, b in itertools.product((0,) + vertex.SKIN_INFLUENCES, (False, True), (False, True))
                if (s or m) and not (b and not s)]


STATIC = Deformation()


def morph_target_cap(limit_bytes: int, vertices: int, attributes: int) -> int:
    """How many morph targets of ``vertices`` vertices with ``attributes`` morphed attributes fit one storage binding of
    ``limit_bytes``: ``T <= limit / (N x A x 16 bytes)``."""
    per = max(1, vertices) * max(1, attributes) * 16
    return int(limit_bytes // per)


def quantised_weights(w: np.ndarray) -> np.ndarray:
    """(N, K) weights summing to 1 -> uint16 unorm summing to exactly 65535 per vertex (largest remainder)."""
    w = np.clip(np.asarray(w, np.float64), 0.0, None)
    total = w.sum(axis=1, keepdims=True)
    w = np.where(total > 0.0, w / np.where(total > 0.0, total, 1.0), 0.0)
    scaled = w * WEIGHT_ONE
    q = np.floor(scaled).astype(np.int64)
    has = total[:, 0] > 0.0
    rest = np.where(has, WEIGHT_ONE - q.sum(axis=1), 0)
    rank = np.argsort(np.argsort(-(scaled - q), axis=1, kind="stable"), axis=1)
    q += rank < rest[:, None]
    return q.astype(np.uint16)


def skin_stream(skin_vertices: list, counts: list, influences: int) -> np.ndarray:
    """The skin stream of a model's sub-meshes in vertex-buffer order: (V, influences // 4, 8) uint16 (4 joints,
    4 weights per set). A sub-mesh without skin data gets joint 0 at weight 1 (its record says it is not skinned)."""
    sets = influences // 4
    chunks = []
    for sv, n in zip(skin_vertices, counts):
        j = np.zeros((n, influences), np.uint16)
        q = np.zeros((n, influences), np.uint16)
        if sv is None:
            q[:, 0] = WEIGHT_ONE
        else:
            k = sv.influences
            j[:, :k] = sv.joints
            q[:, :k] = quantised_weights(sv.weights)
        chunks.append(np.concatenate([j.reshape(n, sets, 4), q.reshape(n, sets, 4)], axis=2))
    return np.ascontiguousarray(np.concatenate(chunks) if chunks else np.zeros((1, sets, 8), np.uint16))


@dataclass
class MorphBlock:
    """Where one sub-mesh's deltas lie in its model's morph buffer (vec4f units)."""

    base: int
    vertex_count: int
    targets: int
    stride: int
    position_slot: int = NONE
    normal_slot: int = NONE
    tangent_slot: int = NONE
    flat_base: int = NONE


def morph_blocks(morph: list, meshes: list, limit_bytes: int, source: str = "", names=None) -> tuple[np.ndarray | None, list]:
    """The morph buffer of a model's sub-meshes (``meshes``: their MeshData), float32 (M, 4) or None, and each
    sub-mesh's :class:`MorphBlock` (None: not morphed).

    Per sub-mesh: the morphed attributes it has (position; normal unless its normals are flat, which are rebuilt
    from the morphed corners instead; tangent when the file gave tangents, else the base tangent is kept and made
    orthogonal to the morphed normal), target-major, then the base positions of a flat-normal one. Sub-meshes that
    would take the buffer past ``limit_bytes`` keep their base shape, with one warning naming ``source`` and the
    sub-mesh.
    """
    blocks, chunks, used = [], [], 0
    for k, (mt, mesh) in enumerate(zip(morph, meshes)):
        n = mesh.vertex_count
        if mt is None or not mt.count or not n:
            blocks.append(None)
            continue
        arrays, slots = [], {}
        if mt.positions is not None:
            slots["position_slot"] = len(arrays)
            arrays.append(mt.positions)
        if mt.normals is not None and not mt.flat_normals:
            slots["normal_slot"] = len(arrays)
            arrays.append(mt.normals)
        if mt.tangents is not None and not mt.computed_tangents:
            slots["tangent_slot"] = len(arrays)
            arrays.append(mt.tangents)
        if not arrays:
            blocks.append(None)
            continue
        t, a = mt.count, len(arrays)
        data = np.zeros((t, n, a, 4), np.float32)
        for i, arr in enumerate(arrays):
            data[:, :, i, :3] = arr
        data = data.reshape(-1, 4)
        flat = bool(mt.flat_normals and mt.positions is not None)
        size = (len(data) + (n if flat else 0)) * 16
        if used + size > limit_bytes:
            name = names[k] if names is not None else f"sub-mesh {k}"
            cap = morph_target_cap(limit_bytes - used, n, a)
            warn(f"{source}: {name}: {t} morph targets of {n} vertices x {a} attributes need {size / 2**20:,.1f} MiB; this "
                 f"device's storage binding holds {limit_bytes / 2**20:,.0f} MiB a model ({cap} such targets left): drawn "
                 "with its base shape")
            blocks.append(None)
            continue
        blk = MorphBlock(used // 16, n, t, a, **slots)
        chunks.append(data)
        if flat:
            blk.flat_base = used // 16 + len(data)
            base = np.zeros((n, 4), np.float32)
            base[:, :3] = mesh.positions
            chunks.append(base)
        used += size
        blocks.append(blk)
    if not chunks:
        return None, blocks
    return np.ascontiguousarray(np.concatenate(chunks), np.float32), blocks


@dataclass
class DeformGPU:
    """One model's deformation data on the GPU: its skin stream and morph buffer, made once."""

    skin_buffer: object = None
    influences: int = 0
    morph_buffer: object = None
    blocks: list = field(default_factory=list)  # MorphBlock or None per sub-mesh
    skinned: list = field(default_factory=list)  # per sub-mesh: it has skin data
    big: bool = False  # more joints than the uniform block holds: read from the storage buffer

    @property
    def variant(self) -> Deformation:
        return Deformation(self.influences, self.morph_buffer is not None, self.big and self.influences > 0)


class DeformCache:
    """Per model (uid, version): its :class:`DeformGPU`, uploaded on first use."""

    def __init__(self, device, limits: dict):
        self.device = device
        self.limit = int(min(limits.get("max-storage-buffer-binding-size", 1 << 27), limits.get("max-buffer-size", 1 << 28)))
        self._models: dict = {}
        self.created = 0

    def get(self, model, d) -> DeformGPU:
        key = (model.uid, model.version)
        hit = self._models.get(model.uid)
        if hit is not None and hit[0] == key:
            return hit[1]
        gpu = self._upload(model, d)
        self._models[model.uid] = (key, gpu)
        self.created += 1
        return gpu

    def _upload(self, model, d) -> DeformGPU:
        dev = self.device
        counts = [sm.mesh.vertex_count for sm in model.submeshes]
        out = DeformGPU(blocks=[None] * len(counts), skinned=[False] * len(counts))
        if d.joint_matrices is not None and any(sv is not None for sv in d.skin_vertices):
            sv_list = list(d.skin_vertices) + [None] * (len(counts) - len(d.skin_vertices))
            influences = max(sv.influences for sv in sv_list if sv is not None)
            if influences > max(vertex.SKIN_INFLUENCES):  # JOINTS_2 and above: the 8 largest weights of each vertex
                warn(f"{model.source or model.name}: {influences} skin influences per vertex; the GPU path blends the 8 "
                     "largest of each vertex (JOINTS_0/1, WEIGHTS_0/1)")
                sv_list = [_largest(sv, 8) if sv is not None else None for sv in sv_list]
                influences = 8
            out.influences = 4 if influences <= 4 else 8
            data = skin_stream(sv_list, counts, out.influences)
            out.skin_buffer = dev.create_buffer_with_data(label=f"{model.name}:skin", data=data.tobytes(), usage=wgpu.BufferUsage.VERTEX)
            out.skinned = [sv is not None for sv in sv_list]
            out.big = len(d.joint_matrices) > UNIFORM_JOINTS
        if d.weights is not None:
            mt_list = list(d.morph) + [None] * (len(counts) - len(d.morph))
            data, blocks = morph_blocks(mt_list, [sm.mesh for sm in model.submeshes], self.limit, model.source or model.name,
                                        [sm.name for sm in model.submeshes])
            if data is not None:
                out.morph_buffer = dev.create_buffer_with_data(label=f"{model.name}:morph", data=data.tobytes(),
                                                               usage=wgpu.BufferUsage.STORAGE)
                out.blocks = blocks
        return out


def _largest(sv, k: int):
    """``sv`` with only each vertex's ``k`` largest weights (renormalised)."""
    order = np.argsort(-sv.weights, axis=1, kind="stable")[:, :k]
    w = np.take_along_axis(sv.weights, order, axis=1)
    j = np.take_along_axis(sv.joints, order, axis=1)
    return SkinVertices(np.ascontiguousarray(j, np.uint16), np.ascontiguousarray(w / w.sum(axis=1, keepdims=True), np.float32))


@dataclass
class FrameDeforms:
    """This frame's deformation on the GPU: per deformed object (by its index in the scene) its model's data and the
    offset of its first record; the joints, weights and records buffers."""

    gpu: dict  # object index -> DeformGPU
    first_record: dict  # object index -> index of its sub-mesh 0's record
    stride: int  # bytes between records (the device's uniform offset alignment)
    groups: dict  # model uid -> bind group
    joint_offsets: dict = field(default_factory=dict)  # object index -> byte offset of its matrices in the uniform block buffer
    joints: int = 0  # matrices this frame
    weights: int = 0

    def variant(self, object_index: int) -> Deformation:
        g = self.gpu.get(object_index)
        return g.variant if g is not None else STATIC

    def bind(self, rp, batch, submesh: int, extras: bool) -> None:
        """Set the skin stream (after the extras when ``extras``: the pipeline's layout) and group 3 at this draw's record."""
        i = batch.object_index
        g = self.gpu[i]
        if g.skin_buffer is not None:
            rp.set_vertex_buffer(vertex.skin_slot(extras), g.skin_buffer)
        offsets = [(self.first_record[i] + submesh) * self.stride]
        if not g.variant.big:  # the uniform block's dynamic offset, after the record's (binding order)
            offsets.append(self.joint_offsets.get(i, 0))
        rp.set_bind_group(GROUP_INDEX, self.groups[(batch.model.uid, g.variant.big)], offsets)


def variant(frame, batch) -> Deformation:
    """The deformed variant ``batch`` (a frame.drawlist.Batch) needs in ``frame``: STATIC for every static draw."""
    fd = frame.deforms
    return fd.variant(batch.object_index) if fd is not None else STATIC


class DeformStreams:
    """The renderer's GPU side of deformation: the model cache and the per-frame buffers."""

    def __init__(self, device, limits: dict):
        self.device = device
        self.cache = DeformCache(device, limits)
        self.align = max(int(limits.get("min-uniform-buffer-offset-alignment", 256)), 16)
        self.stride = -(-DEFORM_PARAMS.size // self.align) * self.align
        self.joint_limit = self.cache.limit // 64
        self.joints = StreamBuffer(device, wgpu.BufferUsage.STORAGE, "deform:joints")  # big skins
        self.joint_blocks = StreamBuffer(device, wgpu.BufferUsage.UNIFORM, "deform:joint_blocks", min_size=JOINT_BLOCK.size)
        self.weights = StreamBuffer(device, wgpu.BufferUsage.STORAGE, "deform:weights")
        self.records = StreamBuffer(device, wgpu.BufferUsage.UNIFORM, "deform:records")
        self._empty = None
        self._warned: set = set()

    def empty(self):
        """A 16-byte storage buffer for a model without morph deltas (the binding must hold something)."""
        if self._empty is None:
            self._empty = self.device.create_buffer(label="deform:empty", size=16, usage=wgpu.BufferUsage.STORAGE)
        return self._empty

    def upload(self, frame) -> FrameDeforms | None:
        """The upload stage's part: every deformed object of the frame's scene (None when there is none: static scenes
        make nothing and bind nothing)."""
        scene = frame.scene
        if scene is None:
            return None
        objs = [(i, o) for i, o in enumerate(scene.objects) if o.deform is not None]
        if not objs:
            return None
        gpu, first, joints, weights, records = {}, {}, [], [], []
        blocks, block_offsets = [], {}
        n_joints = n_weights = block_bytes = 0
        for i, o in objs:
            d = o.deform
            g = self.cache.get(o.model, d)
            if not g.variant:
                continue
            jm = d.joint_matrices if g.skin_buffer is not None else None
            if jm is not None and n_joints + len(jm) > self.joint_limit:
                if o.model.uid not in self._warned:
                    self._warned.add(o.model.uid)
                    warn(f"{o.model.source or o.model.name}: {o.name}: more joints this frame than the device's storage binding "
                         f"holds ({self.joint_limit:,} matrices): drawn at its bind pose")
                continue
            gpu[i] = g
            first[i] = len(records)
            jb = 0
            if jm is not None:
                cols = np.ascontiguousarray(np.swapaxes(jm, 1, 2).reshape(-1, 16), np.float32)  # column-major
                if g.big:
                    jb = n_joints
                    joints.append(cols)
                    n_joints += len(jm)
                else:  # its own aligned offset in the uniform block buffer
                    block_offsets[i] = block_bytes
                    blocks.append((block_bytes, cols))
                    block_bytes += -(-cols.nbytes // self.align) * self.align
            wb, wc = n_weights, 0
            if g.morph_buffer is not None and d.weights is not None:
                w = np.asarray(d.weights, np.float64)
                nz = np.flatnonzero(w != 0.0)
                pairs = np.zeros((len(nz), 2), np.float32)
                pairs[:, 0] = w[nz]
                pairs[:, 1] = nz.astype(np.uint32).view(np.float32)  # the target index, bit for bit (bitcast<u32> in WGSL)
                weights.append(pairs)
                wc = len(nz)
                n_weights += wc
            base = 0
            for k, sm in enumerate(o.model.submeshes):
                blk = g.blocks[k] if k < len(g.blocks) else None
                rec = {"joint_base": jb, "weight_base": wb, "weight_count": wc if blk is not None else 0,
                       "skinned": int(bool(g.skinned[k]) if k < len(g.skinned) else 0), "vertex_base": base,
                       "vertex_count": sm.mesh.vertex_count, "morph_base": 0, "stride": 1, "position_slot": NONE,
                       "normal_slot": NONE, "tangent_slot": NONE, "flat_base": NONE}
                if blk is not None:
                    rec.update(morph_base=blk.base, stride=blk.stride, position_slot=blk.position_slot, normal_slot=blk.normal_slot,
                               tangent_slot=blk.tangent_slot, flat_base=blk.flat_base)
                records.append(rec)
                base += sm.mesh.vertex_count
        if not gpu:
            return None
        raw = bytearray(self.stride * len(records))
        arr = DEFORM_PARAMS.zeros(len(records))
        for k, rec in enumerate(records):
            DEFORM_PARAMS.set(arr, k, **rec)
        for k in range(len(records)):
            raw[k * self.stride: k * self.stride + DEFORM_PARAMS.size] = arr[k].tobytes()
        rbuf = self.records.write(bytes(raw))
        jbuf = self.joints.write(np.concatenate(joints) if joints else np.zeros((1, 16), np.float32))
        raw_blocks = np.zeros(((block_bytes + JOINT_BLOCK.size) // 4,), np.float32)  # the last binding reads 64 KiB from its offset
        for off, cols in blocks:
            raw_blocks[off // 4: off // 4 + cols.size] = cols.reshape(-1)
        bbuf = self.joint_blocks.write(raw_blocks)
        wbuf = self.weights.write(np.concatenate(weights) if weights else np.zeros((1, 2), np.float32))
        groups = {}
        for i, g in gpu.items():
            m = scene.objects[i].model
            big = g.variant.big
            if (m.uid, big) not in groups:
                joints_res = {"sb_joints": jbuf} if big else {"u_joints": (bbuf, 0, JOINT_BLOCK.size)}
                groups[(m.uid, big)] = frame.bind_groups.get(g.variant.group, {
                    "u_deform": (rbuf, 0, DEFORM_PARAMS.size), **joints_res, "sb_morph_weights": wbuf,
                    "sb_morph": g.morph_buffer if g.morph_buffer is not None else self.empty()})
        return FrameDeforms(gpu, first, self.stride, groups, joint_offsets=block_offsets, joints=n_joints + sum(len(c) for _, c in blocks),
                            weights=n_weights)
