"""The GPU deformation's data on the CPU (wgpu_cars/gpu/deform.py, no adapter): the skin stream, the weights' quantisation,
the morph buffer's layout, the target cap from the device's binding size and the warning beyond it, the variants."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from wgpu_cars.errors import AssetWarning
from wgpu_cars.gpu import deform as D
from wgpu_cars.gpu import vertex
from wgpu_cars.scene.animation import MorphTargets, SkinVertices
from wgpu_cars.scene.mesh import MeshData


def test_quantised_weights_sum_to_one_exactly_and_round_to_the_nearest():
    rng = np.random.default_rng(2)
    w = rng.dirichlet(np.ones(4), 500)
    q = D.quantised_weights(w)
    assert q.dtype == np.uint16 and np.all(q.astype(np.int64).sum(axis=1) == 65535)
    assert np.abs(q / 65535.0 - w).max() <= 1.0 / 65535.0  # largest remainder: within one step of each weight
    assert np.array_equal(D.quantised_weights([[1.0, 0, 0, 0], [0.5, 0.5, 0, 0]]), [[65535, 0, 0, 0], [32768, 32767, 0, 0]])


def test_the_skin_stream_holds_four_joints_then_four_weights_per_set():
    sv = SkinVertices(np.array([[3, 1, 0, 0, 7, 0, 0, 0]], np.uint16), np.array([[0.5, 0.25, 0, 0, 0.25, 0, 0, 0]], np.float32))
    s = D.skin_stream([sv, None], [1, 2], 8)
    assert s.shape == (3, 2, 8) and s.dtype == np.uint16
    assert list(s[0, 0, :4]) == [3, 1, 0, 0] and list(s[0, 1, :4]) == [7, 0, 0, 0]
    assert int(s[0, 0, 4:].astype(int).sum() + s[0, 1, 4:].astype(int).sum()) == 65535
    assert list(s[1, 0]) == [0, 0, 0, 0, 65535, 0, 0, 0]  # a sub-mesh without skin data: joint 0 at 1 (its record: not skinned)
    lay = dict(vertex.skin_layout(8)[1:])
    assert lay["array_stride"] == s[0].nbytes == 32


def mesh(n):
    return MeshData.build(np.c_[np.arange(n), np.zeros(n), np.zeros(n)], np.arange(n - n % 3).reshape(-1, 3), uv_origin="top")


def test_morph_blocks_are_target_major_with_one_slot_per_morphed_attribute():
    n, t = 6, 2
    pos = np.arange(t * n * 3, dtype=np.float32).reshape(t, n, 3)
    nrm = -pos
    mt = MorphTargets(positions=pos, normals=nrm, tangents=pos * 2, computed_tangents=True)  # computed tangents: not morphed
    data, blocks = D.morph_blocks([None, mt], [mesh(3), mesh(n)], 1 << 20)
    (none, b) = blocks
    assert none is None and (b.base, b.vertex_count, b.targets, b.stride) == (0, n, t, 2)
    assert (b.position_slot, b.normal_slot, b.tangent_slot, b.flat_base) == (0, 1, D.NONE, D.NONE)
    for tt in range(t):
        for v in range(n):
            i = b.base + (tt * n + v) * b.stride
            assert np.array_equal(data[i + b.position_slot, :3], pos[tt, v]) and np.array_equal(data[i + b.normal_slot, :3], nrm[tt, v])


def test_flat_normal_primitives_carry_their_base_positions():
    m = mesh(6)
    mt = MorphTargets(positions=np.ones((1, 6, 3), np.float32), normals=np.ones((1, 6, 3), np.float32), flat_normals=True)
    data, (b,) = D.morph_blocks([mt], [m], 1 << 20)
    assert b.normal_slot == D.NONE and b.stride == 1  # flat normals are rebuilt from the corners, not morphed
    assert np.array_equal(data[b.flat_base: b.flat_base + 6, :3], m.positions)


def test_the_target_cap_is_the_binding_size_over_vertices_attributes_and_16_bytes():
    assert D.morph_target_cap(134_217_728, 10_000, 3) == 279
    assert D.morph_target_cap(134_217_728, 100_000, 2) == 41


def test_morph_targets_beyond_the_binding_size_keep_the_base_shape_with_one_warning_naming_the_file():
    n = 100
    big = MorphTargets(positions=np.ones((40, n, 3), np.float32))  # 40 x 100 x 1 x 16 B = 64,000 B
    small = MorphTargets(positions=np.ones((2, n, 3), np.float32))  # 3,200 B
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        data, (b_small, b_big) = D.morph_blocks([small, big], [mesh(n), mesh(n)], 40_000, "car.glb", ["wheel", "body"])
    msgs = [str(w.message) for w in rec if issubclass(w.category, AssetWarning)]
    assert b_small is not None and b_big is None and len(data) == 2 * n
    assert len(msgs) == 1 and msgs[0].startswith("car.glb: body: 40 morph targets of 100 vertices x 1 attributes")
    assert "drawn with its base shape" in msgs[0] and "(23 such targets left)" in msgs[0]


def test_a_static_draw_has_only_the_deformed_flag_off_and_its_three_groups():
    assert D.STATIC.flags() == {"DEFORMED": False} and not D.STATIC
    assert D.STATIC.groups([1, None, 2]) == [1, None, 2]
    d = D.Deformation(8, True)
    assert d.flags(normals=False) == {"DEFORMED": True, "SKINNED": True, "SKIN8": True, "MORPHED": True, "DEFORM_NORMALS": False,
                                      "JOINTS_STORAGE": False}
    assert d.groups(["v"]) == ["v", None, None, D.DEFORM_GROUP]
    assert D.Deformation(4, False, big=True).groups(["v"])[3] is D.DEFORM_GROUP_STORAGE  # skins over 1,024 joints
    # 4 or 8 influences, each with or without morph targets, from the uniform block or the storage buffer; morph targets alone
    assert len(D.Deformation.all()) == 9 and D.STATIC not in D.Deformation.all()
    assert D.JOINT_BLOCK.size == 65536 and D.UNIFORM_JOINTS == 1024


@pytest.mark.parametrize("skin", [4, 8])
def test_vertex_in_and_layouts_of_the_skin_stream(skin):
    text = vertex.wgsl(skin=skin)
    assert "@location(12) joints0: vec4u" in text and "@location(13) weights0: vec4f" in text
    assert ("@location(15) weights1: vec4f" in text) == (skin == 8)
    lays = vertex.layouts(extras=True, skin=skin)
    assert len(lays) == 4 and vertex.skin_slot(True) == 3 and vertex.skin_slot(False) == 2
    assert vertex.layouts() == vertex.layouts(skin=0)  # the static layouts do not change
    with pytest.raises(ValueError, match="skin influences"):
        vertex.layouts(skin=6)
