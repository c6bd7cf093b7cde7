"""wgpu_cars.qa.spirv: parsing, editing and reflecting SPIR-V words (no GPU).

Most tests run on a small module assembled here word by word (the layout of
what ``spirv-opt --split-combined-image-sampler`` leaves: an image and its
sampler on one binding, RelaxedPrecision decorations, a uniform block). The
last ones compile real GLSL ES with glslang and spirv-opt when installed and
check the reflection against glslang's own reflection (``-q``).
"""

from __future__ import annotations

import re
import struct
import subprocess

import pytest
from fixtures.groups import skip

from wgpu_cars.qa import es300
from wgpu_cars.qa import spirv as S

# a few opcodes the hand-built module needs beyond those spirv.py names
OP_CAPABILITY, OP_MEMORY_MODEL, OP_EXECUTION_MODE, OP_TYPE_FUNCTION = 17, 14, 16, 33
OP_FUNCTION, OP_LABEL, OP_RETURN, OP_FUNCTION_END = 54, 248, 253, 56


def inst(op, *operands):
    return S.Instruction(op, list(operands))


def tiny_module() -> S.Module:
    """A fragment shader module with ids: 1 main, 2 void, 3 fn type, 4 float, 5 vec4, 6 image, 7 ptr image,
    8 sampler, 9 ptr sampler, 10 block struct, 11 ptr block, 12 tex var, 13 smp var, 14 ubo var, 15 label."""
    i = [
        inst(OP_CAPABILITY, 1),  # Shader
        inst(OP_MEMORY_MODEL, 0, 1),  # Logical GLSL450
        inst(S.OP_ENTRY_POINT, 4, 1, *S.encode_string("main")),
        inst(OP_EXECUTION_MODE, 1, 7),  # OriginUpperLeft
        inst(S.OP_NAME, 12, *S.encode_string("tex_image")),
        inst(S.OP_NAME, 13, *S.encode_string("tex_sampler")),
        inst(S.OP_NAME, 10, *S.encode_string("Params")),
        inst(S.OP_MEMBER_NAME, 10, 0, *S.encode_string("exposure")),
        inst(S.OP_MEMBER_NAME, 10, 1, *S.encode_string("tint")),
        inst(S.OP_DECORATE, 12, S.DESCRIPTOR_SET, 1),
        inst(S.OP_DECORATE, 12, S.BINDING, 0),
        inst(S.OP_DECORATE, 12, S.RELAXED_PRECISION),
        inst(S.OP_DECORATE, 13, S.DESCRIPTOR_SET, 1),
        inst(S.OP_DECORATE, 13, S.BINDING, 0),  # collides with the image, as after the split
        inst(S.OP_DECORATE, 10, S.BLOCK),
        inst(S.OP_MEMBER_DECORATE, 10, 0, S.OFFSET, 0),
        inst(S.OP_MEMBER_DECORATE, 10, 1, S.OFFSET, 16),
        inst(S.OP_MEMBER_DECORATE, 10, 1, S.RELAXED_PRECISION),
        inst(S.OP_DECORATE, 14, S.DESCRIPTOR_SET, 1),
        inst(S.OP_DECORATE, 14, S.BINDING, 1),
        inst(S.OP_TYPE_VOID, 2),
        inst(OP_TYPE_FUNCTION, 3, 2),
        inst(S.OP_TYPE_FLOAT, 4, 32),
        inst(S.OP_TYPE_VECTOR, 5, 4, 4),
        inst(S.OP_TYPE_IMAGE, 6, 4, 1, 0, 0, 0, 1, 0),  # float 2D, not depth, not arrayed, sampled, Unknown format
        inst(S.OP_TYPE_POINTER, 7, S.UNIFORM_CONSTANT, 6),
        inst(S.OP_TYPE_SAMPLER, 8),
        inst(S.OP_TYPE_POINTER, 9, S.UNIFORM_CONSTANT, 8),
        inst(S.OP_TYPE_STRUCT, 10, 4, 5),
        inst(S.OP_TYPE_POINTER, 11, S.UNIFORM, 10),
        inst(S.OP_VARIABLE, 7, 12, S.UNIFORM_CONSTANT),
        inst(S.OP_VARIABLE, 9, 13, S.UNIFORM_CONSTANT),
        inst(S.OP_VARIABLE, 11, 14, S.UNIFORM),
        inst(OP_FUNCTION, 2, 1, 0, 3),
        inst(OP_LABEL, 15),
        inst(OP_RETURN),
        inst(OP_FUNCTION_END),
    ]
    return S.Module([S.MAGIC, 0x00010000, 0, 16, 0], i)


def tiny_bytes() -> bytes:
    return S.assemble(tiny_module())


def test_parse_and_assemble_round_trip_exactly():
    data = tiny_bytes()
    m = S.parse(data)
    assert len(m.instructions) == len(tiny_module().instructions)
    assert m.version == (1, 0)
    assert S.assemble(m) == data
    # word count and opcode share the first word of each instruction
    first = struct.unpack_from("<I", data, 20)[0]
    assert first == (2 << 16) | OP_CAPABILITY


def test_big_endian_modules_parse_the_same():
    data = tiny_bytes()
    words = struct.unpack(f"<{len(data) // 4}I", data)
    big = struct.pack(f">{len(words)}I", *words)
    assert S.assemble(S.parse(big)) == data


@pytest.mark.parametrize("data, message", [
    (b"\x00" * 3, "not a SPIR-V module"),
    (b"\x01\x02\x03\x04" * 6, "magic number"),
    (tiny_bytes() + struct.pack("<I", (3 << 16) | OP_RETURN), "truncated or corrupt"),  # claims 3 words, has 1
])
def test_bad_input_is_refused_with_a_reason(data, message):
    with pytest.raises(S.SpirvError, match=message):
        S.parse(data)


@pytest.mark.parametrize("text", ["", "a", "abc", "main", "tex_sampler", "größe"])
def test_literal_strings_round_trip_with_their_terminator(text):
    words = S.encode_string(text)
    assert len(words) == len(text.encode()) // 4 + 1  # always room for the nul
    assert S.decode_string(words) == text


def test_strip_relaxed_precision_removes_only_that_decoration():
    m = S.parse(tiny_bytes())
    before = len(m.instructions)
    assert S.strip_decoration(m, S.RELAXED_PRECISION) == 2  # one OpDecorate, one OpMemberDecorate
    assert len(m.instructions) == before - 2
    assert S.strip_decoration(m, S.RELAXED_PRECISION) == 0
    decs = [(i.opcode, i.operands) for i in m.instructions if i.opcode in (S.OP_DECORATE, S.OP_MEMBER_DECORATE)]
    assert (S.OP_MEMBER_DECORATE, [10, 1, S.OFFSET, 16]) in decs  # the member's Offset stays
    assert S.bindings(m) == {12: (1, 0), 13: (1, 0), 14: (1, 1)}


def test_colliding_bindings_are_renumbered_to_free_slots():
    m = S.parse(tiny_bytes())
    moved = S.resolve_binding_collisions(m)
    # the image keeps binding 0, the uniform block keeps 1, the sampler goes to the next free binding
    assert moved == {13: ((1, 0), (1, 2))}
    assert S.bindings(m) == {12: (1, 0), 13: (1, 2), 14: (1, 1)}
    assert S.resolve_binding_collisions(m) == {}  # nothing left to move
    slots = list(S.bindings(m).values())
    assert len(slots) == len(set(slots))


def test_set_binding_adds_missing_decorations_before_the_types():
    m = S.parse(tiny_bytes())
    m.instructions = [i for i in m.instructions if not (i.opcode == S.OP_DECORATE and i.operands[0] == 14)]
    assert 14 not in S.bindings(m)
    S.set_binding(m, 14, 3, 7)
    assert S.bindings(m)[14] == (3, 7)
    first_type = next(k for k, i in enumerate(m.instructions) if i.opcode == S.OP_TYPE_VOID)
    last_decoration = max(k for k, i in enumerate(m.instructions) if i.opcode == S.OP_DECORATE)
    assert last_decoration < first_type  # the logical layout: annotations before types
    assert S.parse(S.assemble(m)).instructions == m.instructions


def test_reflection_of_the_tiny_module():
    res = {r.name: r for r in S.resources(S.parse(tiny_bytes()))}
    tex, smp = res["tex_image"], res["tex_sampler"]
    ubo = next(r for r in res.values() if r.kind == "uniform")  # the variable has no OpName; its block type does
    assert (tex.kind, tex.glsl_name, tex.dim, tex.depth, tex.arrayed, tex.sampled_type) == ("texture", "tex", "2d", False, False, "float")
    assert (smp.kind, smp.glsl_name, smp.set, smp.binding) == ("sampler", "tex", 1, 0)
    assert ubo.kind == "uniform" and ubo.glsl_name == "Params" and (ubo.set, ubo.binding) == (1, 1)
    assert [(m.name, m.offset, m.type["kind"]) for m in ubo.members] == [("exposure", 0, "scalar"), ("tint", 16, "vector")]
    assert ubo.size == 32
    assert S.entry_points(S.parse(tiny_bytes())) == [("fragment", "main")]


def test_prepare_for_naga_reports_what_it_changed():
    data, res, report = S.prepare_for_naga(tiny_bytes())
    assert report == {"relaxed_precision_removed": 2, "rebound": {"tex_sampler": {"from": [1, 0], "to": [1, 2]}}}
    m = S.parse(data)
    assert not [i for i in m.instructions if i.opcode == S.OP_DECORATE and i.operands[1] == S.RELAXED_PRECISION]
    assert sorted((r.kind, r.binding) for r in res) == [("sampler", 2), ("texture", 0), ("uniform", 1)]


def _tool(name):
    try:
        return es300.glslang_path() if name == "glslang" else es300.spirv_opt_path()
    except es300.ToolMissing as exc:
        skip("glsl-es", str(exc))


def test_spirv_val_accepts_the_edited_module(tmp_path):
    spirv_opt = _tool("spirv-opt")
    val = spirv_opt.replace("spirv-opt", "spirv-val")
    data, _, _ = S.prepare_for_naga(tiny_bytes())
    f = tmp_path / "tiny.spv"
    f.write_bytes(data)
    r = subprocess.run([val, str(f)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


GLSL = """#version 300 es
precision mediump float;
in vec2 TexCoords;
out vec4 FragColor;
struct Light { vec4 positionRange; vec3 color; float intensity; };
uniform sampler2D image;
uniform highp sampler2D other;
uniform bool horizontal;
uniform float weight[5];
uniform Light lights[3];
uniform highp mat4 model;
uniform vec2 texel;
uniform int count;
void main() {
    vec3 c = texture(image, TexCoords).rgb * weight[count];
    if (horizontal) c += texture(other, TexCoords + texel).rgb;
    c += lights[1].color * lights[2].intensity + (model * lights[0].positionRange).xyz;
    FragColor = vec4(c, 1.0);
}
"""


def test_glslang_and_split_output_is_made_naga_ready(tmp_path):
    glslang, spirv_opt = _tool("glslang"), _tool("spirv-opt")
    src = tmp_path / "t.frag"
    src.write_text(GLSL)
    raw, split = tmp_path / "raw.spv", tmp_path / "split.spv"
    r = subprocess.run([glslang, "-V", "--glsl-version", "310es", "-R", "--amb", "--aml", "--rsb", "frag", "1", "-S", "frag", str(src),
                        "-o", str(raw), "-q", "-l"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout
    before = S.parse(raw.read_bytes())
    assert any(i.opcode == S.OP_DECORATE and i.operands[1] == S.RELAXED_PRECISION for i in before.instructions)  # mediump did that
    subprocess.run([spirv_opt, "--split-combined-image-sampler", str(raw), "-o", str(split)], check=True)
    data, res, report = S.prepare_for_naga(split.read_bytes())
    m = S.parse(data)
    assert not [i for i in m.instructions if i.opcode in (S.OP_DECORATE, S.OP_MEMBER_DECORATE)
                and i.operands[1 if i.opcode == S.OP_DECORATE else 2] == S.RELAXED_PRECISION]
    slots = [(r_.set, r_.binding) for r_ in res]
    assert len(slots) == len(set(slots)), f"bindings still collide: {slots}"
    kinds = sorted((r_.glsl_name, r_.kind) for r_ in res if r_.kind != "uniform")
    assert kinds == [("image", "sampler"), ("image", "texture"), ("other", "sampler"), ("other", "texture")]
    assert set(report["rebound"]) == {"image_sampler", "other_sampler"}
    # the default block's offsets are glslang's own: compare with its reflection (-q)
    block = next(r_ for r_ in res if r_.kind == "uniform")
    ours = {m_.name: m_.offset for m_ in block.members}
    theirs = {name: int(off) for name, off in re.findall(r"^(\w+): offset (\d+),", r.stdout, re.M)}
    assert {k: ours[k] for k in theirs if k in ours} == {k: v for k, v in theirs.items() if k in ours}
    assert set(theirs) >= {"horizontal", "model", "texel", "count"}
    lights = next(m_ for m_ in block.members if m_.name == "lights")
    assert lights.type["kind"] == "array" and lights.type["count"] == 3 and lights.type["stride"] == 32
    assert [(x.name, x.offset) for x in lights.type["element"]["members"]] == [("positionRange", 0), ("color", 16), ("intensity", 28)]
    model = next(m_ for m_ in block.members if m_.name == "model")
    assert model.type["kind"] == "matrix" and model.type["stride"] == 16 and not model.type["row_major"]
