"""Tangent space: orthonormal, finite, handedness kept; normals for degenerate input."""

import numpy as np
import pytest

from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.mesh import MeshData, _corner_sum, compute_tangents


def frame_ok(m: MeshData):
    for a in (m.normals, m.tangents, m.bitangents):
        assert np.all(np.isfinite(a))
        assert np.allclose(np.linalg.norm(a, axis=1), 1.0, atol=1e-5)
    assert np.allclose(np.sum(m.normals * m.tangents, axis=1), 0.0, atol=1e-5)
    assert np.allclose(np.sum(m.normals * m.bitangents, axis=1), 0.0, atol=1e-5)


def test_quad_tangent_follows_u_and_bitangent_follows_v():
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    m = MeshData.build(pos, np.array([[0, 1, 2], [0, 2, 3]]), np.tile([0, 0, 1.0], (4, 1)), uv)
    assert np.allclose(m.tangents, [1, 0, 0], atol=1e-6)
    assert np.allclose(m.bitangents, [0, 1, 0], atol=1e-6)
    frame_ok(m)
    assert np.allclose(m.uvs[:, 1], 1 - uv[:, 1])  # stored flipped for sampling


def test_mirrored_uvs_flip_handedness():
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    uv = np.array([[1, 0], [0, 0], [0, 1], [1, 1]], float)  # u mirrored
    m = MeshData.build(pos, np.array([[0, 1, 2], [0, 2, 3]]), np.tile([0, 0, 1.0], (4, 1)), uv)
    assert np.allclose(m.tangents, [-1, 0, 0], atol=1e-6)
    handed = np.sign(np.sum(np.cross(m.normals, m.tangents) * m.bitangents, axis=1))
    assert np.all(handed == -1)
    frame_ok(m)


@pytest.mark.parametrize("case", ["same_uv", "zero_area", "sliver", "nan_free_degenerate_normal"])
def test_degenerate_input_gives_orthonormal_finite_frames(case):
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    uv = np.array([[0, 0], [1, 0], [0, 1]], float)
    nrm = np.tile([0, 0, 1.0], (3, 1))
    if case == "same_uv":
        uv[:] = 0.5
    elif case == "zero_area":
        pos[2] = pos[1]
    elif case == "sliver":
        pos[2] = [0.5, 1e-9, 0]
    elif case == "nan_free_degenerate_normal":
        nrm[:] = 0.0
    m = MeshData.build(pos, np.array([[0, 1, 2]]), nrm, uv)
    frame_ok(m)


def test_tangent_opposite_the_normal_uses_fallback_frame():
    n = np.array([[0, 0, 1.0]] * 3)
    t, b = compute_tangents(np.array([[0, 0, 0], [0, 0, 1], [0, 0, 2.0]]), n, np.array([[0, 0], [1, 0], [2, 0.0]]), np.array([[0, 1, 2]]))
    assert np.all(np.isfinite(t)) and np.allclose(np.sum(t * n, axis=1), 0, atol=1e-6)


@pytest.mark.parametrize("make", [lambda: P.sphere(1.0, 16, 8), lambda: P.box((1, 2, 3)), lambda: P.cylinder(), lambda: P.cone(),
                                  lambda: P.torus(), lambda: P.capsule(), lambda: P.plane((2, 2), (3, 3))])
def test_primitives_have_valid_frames_and_outward_faces(make):
    m = make()
    frame_ok(m)
    p = m.positions[m.indices]
    face_n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    vert_n = m.normals[m.indices].mean(axis=1)
    big = np.linalg.norm(face_n, axis=1) > 1e-8
    # counter-clockwise winding agrees with the stored normals (back-face culling relies on it)
    assert np.mean(np.sum(face_n[big] * vert_n[big], axis=1) > 0) > 0.99


def test_corner_sums_are_the_additions_of_np_add_at_bit_for_bit():
    rng = np.random.default_rng(7)
    tri = rng.integers(0, 500, (3000, 3))
    vals = rng.normal(size=(3000, 3)) * 10.0 ** rng.integers(-8, 8, (3000, 1))  # magnitudes where order matters
    ref = np.zeros((600, 3))  # vertices 500..599 are used by no face: zero
    for k in range(3):
        np.add.at(ref, tri[:, k], vals)
    assert np.array_equal(_corner_sum(600, tri, vals), ref)
