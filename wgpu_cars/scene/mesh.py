"""Triangle meshes in the original's vertex layout, with tangent space.

Vertex layout (locations 0-4, as the original's ``VertexBufferAttribute``
table): position, normal, uv, tangent, bitangent, all float32, interleaved
into 14 floats (56 bytes). Instance model matrices take locations 5-8.

Tangents follow ``aiProcess_CalcTangentSpace``: per-triangle tangent and
bitangent from the UV gradients, accumulated per vertex, then Gram-Schmidt
against the normal. The bitangent keeps the handedness of the UV mapping, so
mirrored UVs stay right. Triangles with degenerate UVs or zero area add
nothing; a vertex left without a usable tangent gets an arbitrary orthonormal
frame around its normal, never NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import AssetError
from ..limits import MAX_COORDINATE

VERTEX_FLOATS = 14
VERTEX_STRIDE = VERTEX_FLOATS * 4


def _normalize_rows(v: np.ndarray, fallback) -> np.ndarray:
    with np.errstate(over="ignore", invalid="ignore"):
        n = np.linalg.norm(v, axis=1, keepdims=True)
    ok = (n[:, 0] > 1e-12) & np.all(np.isfinite(v), axis=1)
    out = np.empty_like(v)
    out[ok] = v[ok] / n[ok]
    out[~ok] = fallback
    return out


def _flip_v(uv: np.ndarray) -> np.ndarray:
    out = np.array(uv, dtype=np.float32, copy=True)
    out[:, 1] = 1.0 - out[:, 1]
    return out


def orthonormal_tangent(n: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to each unit normal (Duff et al. 2017, branchless ONB)."""
    sign = np.where(n[:, 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    return np.stack([1.0 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]], axis=1)


def vertex_normals(positions: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Area-weighted smooth normals; vertices on zero-area faces only get +Y."""
    p = positions.astype(np.float64)
    tri = indices.astype(np.int64)
    fn = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])  # length = 2 * area
    acc = np.zeros_like(p)
    for k in range(3):
        np.add.at(acc, tri[:, k], fn)
    return _normalize_rows(acc, (0.0, 1.0, 0.0)).astype(np.float32)


def compute_tangents(positions, normals, uvs, indices):
    """Per-vertex (tangent, bitangent), orthonormal to the normal, finite everywhere."""
    p = positions.astype(np.float64)
    n = _normalize_rows(normals.astype(np.float64), (0.0, 1.0, 0.0))
    uv = uvs.astype(np.float64)
    tri = indices.astype(np.int64)
    e1 = p[tri[:, 1]] - p[tri[:, 0]]
    e2 = p[tri[:, 2]] - p[tri[:, 0]]
    d1 = uv[tri[:, 1]] - uv[tri[:, 0]]
    d2 = uv[tri[:, 2]] - uv[tri[:, 0]]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)[:, None]
    t = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * inv
    b = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * inv
    t[~ok] = 0.0
    b[~ok] = 0.0
    t_acc = np.zeros_like(p)
    b_acc = np.zeros_like(p)
    for k in range(3):
        np.add.at(t_acc, tri[:, k], t)
        np.add.at(b_acc, tri[:, k], b)
    # Gram-Schmidt, as the original's vertex shader does
    t_orth = t_acc - n * np.sum(n * t_acc, axis=1, keepdims=True)
    length = np.linalg.norm(t_orth, axis=1)
    good = length > 1e-9 * (1.0 + np.linalg.norm(t_acc, axis=1))
    tangent = np.empty_like(p)
    tangent[good] = t_orth[good] / length[good][:, None]
    tangent[~good] = orthonormal_tangent(n[~good])
    handed = np.sign(np.sum(np.cross(n, tangent) * b_acc, axis=1))
    handed[handed == 0] = 1.0
    bitangent = np.cross(n, tangent) * handed[:, None]
    return tangent.astype(np.float32), bitangent.astype(np.float32)


@dataclass
class MeshData:
    """One sub-mesh's vertices and triangle indices."""

    positions: np.ndarray  # (N,3) float32
    normals: np.ndarray
    uvs: np.ndarray  # (N,2), v flipped for sampling (row 0 = top); build() takes OBJ-style v-up UVs
    tangents: np.ndarray
    bitangents: np.ndarray
    indices: np.ndarray  # (M,3) uint32

    @classmethod
    def build(cls, positions, indices, normals=None, uvs=None) -> "MeshData":
        p64 = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        bad = ~(np.abs(p64) <= MAX_COORDINATE).all(axis=1)  # NaN fails too
        if bad.any():
            i = int(np.argmax(bad))
            raise AssetError(f"vertex {i} is {tuple(float(x) for x in p64[i])}: positions must be finite and within +-{MAX_COORDINATE:g}")
        positions = np.ascontiguousarray(p64, dtype=np.float32)
        idx = np.asarray(indices).reshape(-1, 3)
        if len(idx) and (int(idx.min()) < 0 or int(idx.max()) >= len(positions)):
            bad = int(idx.max()) if int(idx.min()) >= 0 else int(idx.min())
            raise AssetError(f"index {bad} out of range for {len(positions)} vertices")
        indices = np.ascontiguousarray(idx, dtype=np.uint32)
        if normals is None or len(normals) != len(positions):
            normals = vertex_normals(positions, indices)
        else:
            normals = _normalize_rows(np.asarray(normals, dtype=np.float64), (0.0, 1.0, 0.0)).astype(np.float32)
        if uvs is None or len(uvs) != len(positions):
            uvs = np.zeros((len(positions), 2), np.float32)
        uvs = np.clip(np.nan_to_num(np.asarray(uvs, dtype=np.float64)[:, :2]), -1e30, 1e30).astype(np.float32)
        # Tangents from the OBJ-convention UVs (v up), as Assimp computes them
        # before aiProcess_FlipUVs; then v is flipped for sampling, because
        # texture row 0 is the top of the image in WebGPU.
        tangents, bitangents = compute_tangents(positions, normals, uvs, indices)
        return cls(positions, normals, _flip_v(uvs), tangents, bitangents, indices)

    @property
    def vertex_count(self) -> int:
        return len(self.positions)

    @property
    def triangle_count(self) -> int:
        return len(self.indices)

    def interleaved(self) -> np.ndarray:
        return np.ascontiguousarray(np.concatenate([self.positions, self.normals, self.uvs, self.tangents, self.bitangents], axis=1), dtype=np.float32)

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        if not len(self.positions):
            z = np.zeros(3)
            return z, z
        return self.positions.min(axis=0).astype(np.float64), self.positions.max(axis=0).astype(np.float64)

    def transformed(self, matrix: np.ndarray) -> "MeshData":
        """A copy with positions transformed by ``matrix`` and frames by its inverse transpose."""
        m = np.asarray(matrix, dtype=np.float64)
        pos = self.positions @ m[:3, :3].T + m[:3, 3]
        nm = np.linalg.inv(m[:3, :3]).T
        idx = self.indices if np.linalg.det(m[:3, :3]) > 0 else self.indices[:, ::-1]
        return MeshData.build(pos, idx.copy(), self.normals @ nm.T, _flip_v(self.uvs))


def merge(meshes: list[MeshData]) -> MeshData:
    """Concatenate meshes into one (same material)."""
    pos, nrm, uv, idx = [], [], [], []
    base = 0
    for m in meshes:
        pos.append(m.positions)
        nrm.append(m.normals)
        uv.append(_flip_v(m.uvs))
        idx.append(m.indices + base)
        base += m.vertex_count
    return MeshData.build(np.concatenate(pos), np.concatenate(idx), np.concatenate(nrm), np.concatenate(uv))
