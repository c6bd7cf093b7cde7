"""SPIR-V word-stream editing and reflection, for the GLSL ES reference set.

The GLSL ES 3.00 shaders in ``shaders_wgsl/es300/`` reach naga as SPIR-V
(glslangValidator, then ``spirv-opt --split-combined-image-sampler``; see
:mod:`wgpu_cars.qa.es300`). Two things must still change before naga and
WebGPU take the binary, and both are done here on the parsed word stream:

* the split leaves each image and its new sampler on the *same*
  ``(set, binding)``, which a WebGPU bind group layout cannot express:
  :func:`resolve_binding_collisions` moves the extra variables to free
  binding numbers;
* ``RelaxedPrecision`` (from ES ``mediump``/``lowp`` and the default sampler
  precision) lets a driver compute in fp16, so a differential test against
  the fp32 WGSL port would measure precision, not maths:
  :func:`strip_decoration` removes it.

:func:`resources` reflects what the pipeline runner needs: every descriptor
(kind, set, binding, GLSL name, image dimension) and the std140 layout of
uniform blocks (member offsets, array and matrix strides), read from the
decorations glslang wrote, not recomputed.

Format: SPIR-V 1.x specification, section 2.3 "Physical Layout of a SPIR-V
Module and Instruction" (5-word header; each instruction's first word holds
its word count in the high 16 bits and its opcode in the low 16 bits).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

MAGIC = 0x07230203

# opcodes (SPIR-V specification, section 3.52 "Instructions")
OP_NAME = 5
OP_MEMBER_NAME = 6
OP_ENTRY_POINT = 15
OP_TYPE_VOID = 19
OP_TYPE_BOOL = 20
OP_TYPE_INT = 21
OP_TYPE_FLOAT = 22
OP_TYPE_VECTOR = 23
OP_TYPE_MATRIX = 24
OP_TYPE_IMAGE = 25
OP_TYPE_SAMPLER = 26
OP_TYPE_SAMPLED_IMAGE = 27
OP_TYPE_ARRAY = 28
OP_TYPE_STRUCT = 30
OP_TYPE_POINTER = 32
OP_CONSTANT = 43
OP_VARIABLE = 59
OP_DECORATE = 71
OP_MEMBER_DECORATE = 72

# decorations (section 3.20)
RELAXED_PRECISION = 0
BLOCK = 2
ROW_MAJOR = 4
ARRAY_STRIDE = 6
MATRIX_STRIDE = 7
BINDING = 33
DESCRIPTOR_SET = 34
OFFSET = 35

# storage classes (section 3.7)
UNIFORM_CONSTANT = 0
UNIFORM = 2

EXECUTION_MODELS = {0: "vertex", 4: "fragment", 5: "compute"}
_DIMS = {0: "1d", 1: "2d", 2: "3d", 3: "cube", 6: "buffer"}


class SpirvError(ValueError):
    """Not a SPIR-V module, or one this module cannot edit."""


@dataclass
class Instruction:
    opcode: int
    operands: list  # the words after the first

    def words(self) -> list:
        return [((len(self.operands) + 1) << 16) | self.opcode] + list(self.operands)


@dataclass
class Module:
    header: list  # magic, version, generator, id bound, schema
    instructions: list

    @property
    def version(self) -> tuple:
        v = self.header[1]
        return ((v >> 16) & 0xFF, (v >> 8) & 0xFF)

    def by_opcode(self, opcode: int):
        return [i for i in self.instructions if i.opcode == opcode]


def parse(data: bytes) -> Module:
    """Split a SPIR-V binary into its header and instructions (either byte order)."""
    if len(data) < 20 or len(data) % 4:
        raise SpirvError(f"not a SPIR-V module: {len(data)} bytes is not a whole number of 32-bit words with a header")
    fmt = "<"
    if struct.unpack_from("<I", data)[0] != MAGIC:
        if struct.unpack_from(">I", data)[0] != MAGIC:
            raise SpirvError(f"not a SPIR-V module: magic number {struct.unpack_from('<I', data)[0]:#010x}, expected {MAGIC:#010x}")
        fmt = ">"
    words = list(struct.unpack(f"{fmt}{len(data) // 4}I", data))
    insts, i = [], 5
    while i < len(words):
        count, opcode = words[i] >> 16, words[i] & 0xFFFF
        if count == 0 or i + count > len(words):
            raise SpirvError(f"truncated or corrupt SPIR-V: instruction at word {i} (opcode {opcode}) claims {count} words, "
                             f"{len(words) - i} left")
        insts.append(Instruction(opcode, words[i + 1 : i + count]))
        i += count
    return Module(words[:5], insts)


def assemble(module: Module) -> bytes:
    """The module as little-endian SPIR-V bytes."""
    words = list(module.header)
    for inst in module.instructions:
        words += inst.words()
    return struct.pack(f"<{len(words)}I", *words)


def decode_string(words) -> str:
    """A SPIR-V literal string: UTF-8, nul-terminated, packed little-endian into words."""
    raw = b"".join(struct.pack("<I", w) for w in words)
    return raw.split(b"\0", 1)[0].decode("utf-8")


def encode_string(text: str) -> list:
    raw = text.encode("utf-8") + b"\0"
    raw += b"\0" * (-len(raw) % 4)
    return list(struct.unpack(f"<{len(raw) // 4}I", raw))


# -- edits -----------------------------------------------------------------------

def strip_decoration(module: Module, decoration: int = RELAXED_PRECISION) -> int:
    """Remove every OpDecorate / OpMemberDecorate of ``decoration``; returns how many."""
    keep, removed = [], 0
    for inst in module.instructions:
        if ((inst.opcode == OP_DECORATE and inst.operands[1] == decoration)
                or (inst.opcode == OP_MEMBER_DECORATE and inst.operands[2] == decoration)):
            removed += 1
        else:
            keep.append(inst)
    module.instructions = keep
    return removed


def _decorations(module: Module) -> dict:
    """target id -> {decoration: [literal operands]} (the last one wins, as there is at most one)."""
    out: dict = {}
    for inst in module.by_opcode(OP_DECORATE):
        out.setdefault(inst.operands[0], {})[inst.operands[1]] = inst.operands[2:]
    return out


def bindings(module: Module) -> dict:
    """variable id -> (set, binding) for every variable decorated with both."""
    out = {}
    for target, decs in _decorations(module).items():
        if BINDING in decs:
            out[target] = (decs.get(DESCRIPTOR_SET, [0])[0], decs[BINDING][0])
    return out


def set_binding(module: Module, var_id: int, set_: int, binding: int) -> None:
    """Rewrite the DescriptorSet and Binding decorations of one variable (adding them if absent)."""
    found = set()
    for inst in module.by_opcode(OP_DECORATE):
        if inst.operands[0] == var_id and inst.operands[1] in (BINDING, DESCRIPTOR_SET):
            inst.operands[2] = binding if inst.operands[1] == BINDING else set_
            found.add(inst.operands[1])
    missing = [d for d in (DESCRIPTOR_SET, BINDING) if d not in found]
    if missing:
        # annotations must precede the first type declaration (section 2.4, "Logical Layout")
        at = next(i for i, inst in enumerate(module.instructions)
                  if OP_TYPE_VOID <= inst.opcode <= OP_TYPE_POINTER or inst.opcode == OP_VARIABLE)
        for d in missing:
            module.instructions.insert(at, Instruction(OP_DECORATE, [var_id, d, binding if d == BINDING else set_]))


def names(module: Module) -> dict:
    return {inst.operands[0]: decode_string(inst.operands[1:]) for inst in module.by_opcode(OP_NAME)}


def resolve_binding_collisions(module: Module) -> dict:
    """Give every descriptor variable its own binding within its set.

    After ``--split-combined-image-sampler`` an image and its sampler share a
    binding. The first variable on a binding keeps it (images before
    samplers, then by id); each other one moves to the next binding number
    not used in that set. Returns ``{variable id: (old, new)}`` for the
    variables that moved.
    """
    kinds = {r.id: r.kind for r in resources(module)}
    order = {"uniform": 0, "texture": 0, "combined": 0, "sampler": 1}
    by_slot: dict = {}
    for var, slot in bindings(module).items():
        by_slot.setdefault(slot, []).append(var)
    used = {slot for slot in by_slot}
    moved = {}
    for slot in sorted(by_slot):
        vars_ = sorted(by_slot[slot], key=lambda v: (order.get(kinds.get(v, ""), 2), v))
        for var in vars_[1:]:
            set_, b = slot
            nb = max(bb for ss, bb in used if ss == set_) + 1
            used.add((set_, nb))
            set_binding(module, var, set_, nb)
            moved[var] = (slot, (set_, nb))
    return moved


# -- reflection -------------------------------------------------------------------

@dataclass
class BlockMember:
    name: str
    offset: int
    type: dict  # see _type_info: kind scalar/vector/matrix/array/struct


@dataclass
class Resource:
    """One descriptor of the module, as a bind group layout entry needs it."""

    id: int
    name: str  # the SPIR-V name: "tex_image" / "tex_sampler" after the split
    glsl_name: str  # the GLSL uniform it came from ("tex"); the block name for uniform blocks
    kind: str  # uniform | texture | sampler | combined
    set: int
    binding: int
    dim: str = ""  # textures: 2d | cube | 3d | ...
    arrayed: bool = False
    depth: bool = False
    sampled_type: str = ""  # float | int | uint
    members: list = field(default_factory=list)  # uniform blocks: BlockMember list
    size: int = 0  # uniform blocks: bytes up to the end of the last member


def _types(module: Module) -> dict:
    return {inst.operands[0]: inst for inst in module.instructions if OP_TYPE_VOID <= inst.opcode <= OP_TYPE_POINTER}


def _constants(module: Module) -> dict:
    return {inst.operands[1]: inst.operands[2] for inst in module.by_opcode(OP_CONSTANT)}


class _Reflector:
    def __init__(self, module: Module):
        self.m = module
        self.types = _types(module)
        self.consts = _constants(module)
        self.decor = _decorations(module)
        self.member_decor: dict = {}
        for inst in module.by_opcode(OP_MEMBER_DECORATE):
            self.member_decor.setdefault((inst.operands[0], inst.operands[1]), {})[inst.operands[2]] = inst.operands[3:]
        self.member_names = {(i.operands[0], i.operands[1]): decode_string(i.operands[2:]) for i in module.by_opcode(OP_MEMBER_NAME)}

    def type_info(self, tid: int, member_of: tuple | None = None) -> dict:
        t = self.types[tid]
        op, ops = t.opcode, t.operands
        if op == OP_TYPE_FLOAT:
            return {"kind": "scalar", "scalar": "f32", "size": ops[1] // 8}
        if op == OP_TYPE_INT:
            return {"kind": "scalar", "scalar": "i32" if ops[2] else "u32", "size": ops[1] // 8}
        if op == OP_TYPE_BOOL:
            return {"kind": "scalar", "scalar": "bool", "size": 4}
        if op == OP_TYPE_VECTOR:
            e = self.type_info(ops[1])
            return {"kind": "vector", "scalar": e["scalar"], "count": ops[2], "size": e["size"] * ops[2]}
        if op == OP_TYPE_MATRIX:
            col = self.type_info(ops[1])
            md = self.member_decor.get(member_of, {}) if member_of else {}
            stride = md.get(MATRIX_STRIDE, [16])[0]
            return {"kind": "matrix", "scalar": col["scalar"], "columns": ops[2], "rows": col["count"], "stride": stride,
                    "row_major": ROW_MAJOR in md, "size": stride * ops[2]}
        if op == OP_TYPE_ARRAY:
            n = self.consts[ops[2]]
            stride = self.decor.get(tid, {}).get(ARRAY_STRIDE, [0])[0]
            e = self.type_info(ops[1], member_of)
            return {"kind": "array", "element": e, "count": n, "stride": stride, "size": stride * n}
        if op == OP_TYPE_STRUCT:
            members = self.struct_members(tid)
            size = max((m.offset + m.type["size"] for m in members), default=0)
            return {"kind": "struct", "members": members, "size": size}
        return {"kind": "other", "opcode": op, "size": 0}

    def struct_members(self, tid: int) -> list:
        out = []
        for i, mt in enumerate(self.types[tid].operands[1:]):
            md = self.member_decor.get((tid, i), {})
            out.append(BlockMember(self.member_names.get((tid, i), f"member{i}"), md.get(OFFSET, [0])[0], self.type_info(mt, (tid, i))))
        return out


def resources(module: Module) -> list:
    """Every descriptor variable (UniformConstant and Uniform storage) with its layout data."""
    r = _Reflector(module)
    nm = names(module)
    out = []
    for inst in module.by_opcode(OP_VARIABLE):
        ptr_type, var_id, storage = inst.operands[:3]
        if storage not in (UNIFORM_CONSTANT, UNIFORM):
            continue
        pointee = r.types[r.types[ptr_type].operands[2]]
        decs = r.decor.get(var_id, {})
        set_, binding = decs.get(DESCRIPTOR_SET, [0])[0], decs.get(BINDING, [0])[0]
        name = nm.get(var_id, f"%{var_id}")
        res = Resource(var_id, name, name, "", set_, binding)
        img = pointee
        if pointee.opcode == OP_TYPE_SAMPLED_IMAGE:
            res.kind = "combined"
            img = r.types[pointee.operands[1]]
        if img.opcode == OP_TYPE_IMAGE:
            res.kind = res.kind or "texture"
            ops = img.operands
            sampled = r.type_info(ops[1])["scalar"]
            res.dim, res.depth, res.arrayed = _DIMS.get(ops[2], str(ops[2])), ops[3] == 1, bool(ops[4])
            res.sampled_type = {"f32": "float", "i32": "sint", "u32": "uint"}.get(sampled, sampled)
            if name.endswith("_image"):
                res.glsl_name = name[: -len("_image")]
        elif pointee.opcode == OP_TYPE_SAMPLER:
            res.kind = "sampler"
            if name.endswith("_sampler"):
                res.glsl_name = name[: -len("_sampler")]
        elif pointee.opcode == OP_TYPE_STRUCT and storage == UNIFORM:
            res.kind = "uniform"
            res.glsl_name = nm.get(pointee.operands[0], name)
            res.members = r.struct_members(pointee.operands[0])
            res.size = max((m.offset + m.type["size"] for m in res.members), default=0)
        else:
            continue
        out.append(res)
    return sorted(out, key=lambda x: (x.set, x.binding, x.id))


def entry_points(module: Module) -> list:
    """(stage, name) of each OpEntryPoint."""
    out = []
    for inst in module.by_opcode(OP_ENTRY_POINT):
        out.append((EXECUTION_MODELS.get(inst.operands[0], str(inst.operands[0])), decode_string(inst.operands[2:])))
    return out


def prepare_for_naga(data: bytes) -> tuple:
    """The post-processing step after the split: unique bindings, no RelaxedPrecision.

    Returns ``(bytes, resources, report)``; ``report`` says what changed.
    """
    m = parse(data)
    moved = resolve_binding_collisions(m)
    stripped = strip_decoration(m, RELAXED_PRECISION)
    nm = names(m)
    report = {"relaxed_precision_removed": stripped,
              "rebound": {nm.get(v, f"%{v}"): {"from": list(a), "to": list(b)} for v, (a, b) in moved.items()}}
    return assemble(m), resources(m), report
