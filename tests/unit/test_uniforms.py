"""WGSL struct mirrors: offsets and sizes follow the WGSL layout rules."""

import numpy as np
import pytest

from wgpu_cars.frame.lights import LIGHT, LIGHT_BLOCK, MAX_LIGHTS
from wgpu_cars.gpu.uniforms import Struct, wgsl_structs
from wgpu_cars.passes.base import FRAME


def test_vec3_aligns_to_16_and_scalar_packs_after_it():
    s = Struct("S", [("a", "f32"), ("b", "vec3f"), ("c", "f32"), ("d", "vec2f"), ("m", "mat4x4f")])
    offs = {f.name: f.offset for f in s.fields}
    # a@0, b aligned to 16, c fills b's last 4 bytes, d aligned to 8, m aligned to 16
    assert offs == {"a": 0, "b": 16, "c": 28, "d": 32, "m": 48}
    assert s.size == 112 and s.dtype.itemsize == 112


def test_matrix_is_written_column_major():
    s = Struct("M", [("m", "mat4x4f")])
    m = np.arange(16, dtype=np.float32).reshape(4, 4)
    raw = np.frombuffer(s.pack(m=m), dtype=np.float32)
    assert np.array_equal(raw[:4], m[:, 0])  # first column first


def test_matrix_arrays_are_written_column_major_too():
    s = Struct("MA", [("ms", "array<mat4x4f, 2>")])
    m = np.arange(32, dtype=np.float32).reshape(2, 4, 4)
    raw = np.frombuffer(s.pack(ms=m), dtype=np.float32)
    assert np.array_equal(raw[:4], m[0][:, 0]) and np.array_equal(raw[16:20], m[1][:, 0])


def test_uniform_array_needs_16_byte_stride():
    with pytest.raises(ValueError, match="stride"):
        Struct("A", [("x", "array<f32, 4>")])
    ok = Struct("A", [("x", "array<vec4f, 4>")])
    assert ok.size == 64


def test_nested_struct_array_and_wgsl_text():
    inner = Struct("Inner", [("a", "vec4f"), ("b", "vec4f")], uniform=False)
    outer = Struct("Outer", [("items", "array<Inner, 3>"), ("n", "u32")], structs={"Inner": inner})
    assert outer.fields[1].offset == 96
    text = wgsl_structs(outer)
    assert text.index("struct Inner") < text.index("struct Outer")
    assert "items: array<Inner, 3>," in text


def test_unknown_field_is_named():
    s = Struct("S", [("a", "vec4f")])
    with pytest.raises(KeyError, match="no field 'b'"):
        s.pack(b=1)


def test_frame_and_light_structs_have_gpu_compatible_sizes():
    assert FRAME.size % 16 == 0
    assert LIGHT.size == 64
    assert LIGHT_BLOCK.size == 64 * MAX_LIGHTS <= 65536
