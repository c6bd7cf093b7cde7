"""Triangle meshes in the original's vertex layout, with tangent space.

Vertex layout (locations 0-4, as the original's ``VertexBufferAttribute``
table): position, normal, uv, tangent, bitangent, all float32, interleaved
into 14 floats (56 bytes). Instance model matrices take locations 5-8.

Tangents follow ``aiProcess_CalcTangentSpace``: per-triangle tangent and
bitangent from the UV gradients, accumulated per vertex, then Gram-Schmidt
against the normal. The bitangent keeps the handedness of the UV mapping, so
mirrored UVs stay right. Triangles with degenerate UVs or zero area add
nothing; a vertex left without a usable tangent gets an arbitrary orthonormal
frame around its normal, never NaN. A file's own tangents (glTF ``TANGENT``,
xyz + handedness w) replace the computed ones: bitangent = cross(n, t) w, the
glTF rule, which points the same way as the computed bitangent (towards +v in
the OBJ convention).

Optional per-vertex data, outside the main layout (``interleaved()`` leaves
them out): a model that has them gets a second vertex stream,
:data:`EXTRA_ATTRIBUTES` interleaved by :meth:`MeshData.extras` (24 bytes a
vertex), and pipelines that fetch it; models without them fetch and
interpolate nothing more than before:

* ``colors`` (N,4) float32 linear RGBA (glTF ``COLOR_0``; RGB files get alpha
  1): multiplies the base colour and its alpha;
* ``uvs1`` (N,2) float32, the second UV set (glTF ``TEXCOORD_1``), in the same
  sampling space as ``uvs`` (v down, row 0 = top).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import AssetError
from ..limits import MAX_COORDINATE

# The vertex layout, declared once: (attribute, float32 components), in buffer order; the shader
# location is the index. gpu/vertex.py makes the wgpu buffer layouts and the WGSL VertexIn from it.
VERTEX_ATTRIBUTES = (("position", 3), ("normal", 3), ("uv", 2), ("tangent", 3), ("bitangent", 3))
VERTEX_FLOATS = sum(n for _, n in VERTEX_ATTRIBUTES)
VERTEX_STRIDE = VERTEX_FLOATS * 4
# The second stream, only for models with vertex colours or a second UV set (MeshData.extras()):
# RGBA vertex colour (white where missing), the second UV set (the first where missing).
EXTRA_ATTRIBUTES = (("color", 4), ("uv1", 2))
EXTRA_FLOATS = sum(n for _, n in EXTRA_ATTRIBUTES)
EXTRA_STRIDE = EXTRA_FLOATS * 4


def normalize_rows(v: np.ndarray, fallback) -> np.ndarray:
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


def _corner_sum(n: int, tri: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(n, 3) sums over each vertex of the face values of every face that uses it: ``np.add.at`` over the three
    corners in turn, as one ``np.bincount`` per column (the same additions in the same order, so the same bits,
    about 10x faster)."""
    idx = tri.T.reshape(-1)  # corner 0 of every face, then corner 1, then corner 2
    w = np.concatenate([values, values, values])
    return np.stack([np.bincount(idx, weights=w[:, c], minlength=n) for c in range(values.shape[1])], axis=1)


def vertex_normals(positions: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Area-weighted smooth normals; vertices on zero-area faces only get +Y."""
    p = positions.astype(np.float64)
    tri = indices.astype(np.int64)
    fn = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])  # length = 2 * area
    acc = _corner_sum(len(p), tri, fn)
    return normalize_rows(acc, (0.0, 1.0, 0.0)).astype(np.float32)


def compute_tangents(positions, normals, uvs, indices):
    """Per-vertex (tangent, bitangent), orthonormal to the normal, finite everywhere."""
    p = positions.astype(np.float64)
    n = normalize_rows(normals.astype(np.float64), (0.0, 1.0, 0.0))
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
    t_acc = _corner_sum(len(p), tri, t)
    b_acc = _corner_sum(len(p), tri, b)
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


def _file_tangents(normals: np.ndarray, tangents, computed: tuple) -> tuple:
    """(tangent, bitangent) from (N,4) file tangents; vertices whose tangent is unusable keep the computed frame."""
    t4 = np.asarray(tangents, dtype=np.float64).reshape(-1, 4)
    n = normals.astype(np.float64)
    t = t4[:, :3] - n * np.sum(n * t4[:, :3], axis=1, keepdims=True)  # Gram-Schmidt, as for computed tangents
    length = np.linalg.norm(t, axis=1)
    ok = np.all(np.isfinite(t4), axis=1) & (length > 1e-6)
    w = np.where(t4[:, 3] < 0.0, -1.0, 1.0)
    tangent = computed[0].astype(np.float64)
    bitangent = computed[1].astype(np.float64)
    tangent[ok] = t[ok] / length[ok][:, None]
    bitangent[ok] = np.cross(n[ok], tangent[ok]) * w[ok][:, None]
    return tangent.astype(np.float32), bitangent.astype(np.float32)


def _optional(a, n: int, width: int, what: str):
    if a is None:
        return None
    a = np.nan_to_num(np.asarray(a, dtype=np.float32))
    if a.ndim != 2 or a.shape[0] != n or a.shape[1] < width:
        raise ValueError(f"{what} must be ({n},{width}), got {a.shape}")
    return np.ascontiguousarray(a[:, :width])


@dataclass
class MeshData:
    """One sub-mesh's vertices and triangle indices."""

    positions: np.ndarray  # (N,3) float32
    normals: np.ndarray
    uvs: np.ndarray  # (N,2), v flipped for sampling (row 0 = top); build() takes OBJ-style v-up UVs
    tangents: np.ndarray
    bitangents: np.ndarray
    indices: np.ndarray  # (M,3) uint32
    colors: np.ndarray | None = None  # (N,4) float32 linear RGBA vertex colours, or None
    uvs1: np.ndarray | None = None  # (N,2) float32 second UV set, sampling space like uvs, or None

    def __post_init__(self):
        self._version = 0  # not a field: the data's hash (batch's scene fingerprint) does not see it

    @property
    def version(self) -> int:
        """How many times :meth:`touch` was called: renderers upload the mesh's model again when it changes."""
        return self.__dict__.get("_version", 0)

    def touch(self) -> None:
        """Say that the arrays were edited in place (``mesh.positions[:] = ...``): checked as :meth:`build` checks
        its input (finite positions within range, indices in range, matching lengths), then every renderer
        uploads the model again on its next frame (a GPU test draws the edit with the same Renderer)."""
        self.check()
        self._version = self.version + 1

    def check(self) -> None:
        """The arrays are what a renderer can draw, else AssetError naming what is wrong."""
        n = len(self.positions)
        for name, width in (("positions", 3), ("normals", 3), ("uvs", 2), ("tangents", 3), ("bitangents", 3)):
            a = getattr(self, name)
            if not isinstance(a, np.ndarray) or a.shape != (n, width):
                raise AssetError(f"mesh {name} must be a ({n}, {width}) array, got {getattr(a, 'shape', type(a).__name__)}")
            if not np.all(np.isfinite(a)):
                raise AssetError(f"mesh {name} contain NaN or Inf")
        if not np.all(np.abs(self.positions) <= MAX_COORDINATE):
            raise AssetError(f"mesh positions must be within +-{MAX_COORDINATE:g}")
        idx = self.indices
        if not isinstance(idx, np.ndarray) or idx.ndim != 2 or idx.shape[1] != 3:
            raise AssetError(f"mesh indices must be an (M, 3) array, got {getattr(idx, 'shape', type(idx).__name__)}")
        if len(idx) and (int(idx.min()) < 0 or int(idx.max()) >= n):
            raise AssetError(f"mesh index {int(idx.max()) if int(idx.min()) >= 0 else int(idx.min())} out of range for {n} vertices")

    @classmethod
    def build(cls, positions, indices, normals=None, uvs=None, *, colors=None, uvs1=None, tangents=None,
              uv_origin: str = "bottom") -> MeshData:
        """A mesh with normals (computed when missing) and tangent frames.

        ``uv_origin`` says where v = 0 is in the given ``uvs`` and ``uvs1``:
        ``"bottom"`` (OBJ, v up: flipped here) or ``"top"`` (glTF: already the
        sampling space, stored as they are). ``colors`` are RGB or RGBA
        (alpha 1 when missing); ``tangents`` (N,4) are a file's xyz + w.
        Positions must be finite and within +-MAX_COORDINATE, indices in range (AssetError).
        """
        if uv_origin not in ("bottom", "top"):
            raise ValueError(f"uv_origin must be 'bottom' or 'top', got {uv_origin!r}")
        try:
            p64 = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
            np.asarray(indices, dtype=np.int64)
        except (TypeError, ValueError, OverflowError):
            raise AssetError(f"MeshData.build(positions, indices): expected (N, 3) numbers and (M, 3) whole numbers, got "
                             f"{type(positions).__name__} and {type(indices).__name__}") from None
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
            normals = normalize_rows(np.asarray(normals, dtype=np.float64), (0.0, 1.0, 0.0)).astype(np.float32)
        if uvs is None or len(uvs) != len(positions):
            uvs = np.zeros((len(positions), 2), np.float32)
        uvs = np.clip(np.nan_to_num(np.asarray(uvs, dtype=np.float64)[:, :2]), -1e30, 1e30).astype(np.float32)
        n = len(positions)
        if colors is not None:
            c = np.asarray(colors, dtype=np.float32)
            if c.ndim == 2 and c.shape[1] == 3:
                c = np.concatenate([c, np.ones((len(c), 1), np.float32)], axis=1)
            colors = _optional(c, n, 4, "vertex colours")
        uvs1 = _optional(uvs1, n, 2, "second UV set")
        if uv_origin == "top":  # glTF: store as given; tangents want the OBJ convention (v up)
            sample_uvs = np.ascontiguousarray(uvs)
            uvs = _flip_v(uvs)
        else:
            sample_uvs = None
            if uvs1 is not None:
                uvs1 = _flip_v(uvs1)
        # Tangents from the OBJ-convention UVs (v up), as Assimp computes them
        # before aiProcess_FlipUVs; then v is flipped for sampling, because
        # texture row 0 is the top of the image in WebGPU.
        frame = compute_tangents(positions, normals, uvs, indices)
        if tangents is not None:
            if len(tangents) != n:
                raise ValueError(f"tangents must be ({n},4), got {np.shape(tangents)}")
            frame = _file_tangents(normals, tangents, frame)
        return cls(positions, normals, _flip_v(uvs) if sample_uvs is None else sample_uvs, frame[0], frame[1], indices,
                   colors, uvs1)

    @property
    def vertex_count(self) -> int:
        return len(self.positions)

    @property
    def triangle_count(self) -> int:
        return len(self.indices)

    def interleaved(self) -> np.ndarray:
        arrays = {"position": self.positions, "normal": self.normals, "uv": self.uvs, "tangent": self.tangents,
                  "bitangent": self.bitangents}
        return np.ascontiguousarray(np.concatenate([arrays[name] for name, _ in VERTEX_ATTRIBUTES], axis=1), dtype=np.float32)

    @property
    def has_extras(self) -> bool:
        """Whether this mesh has vertex colours or a second UV set (the second vertex stream)."""
        return self.colors is not None or self.uvs1 is not None

    def extras(self) -> np.ndarray:
        """(N, EXTRA_FLOATS) float32: :data:`EXTRA_ATTRIBUTES` interleaved; white and the first UV set where missing."""
        n = len(self.positions)
        arrays = {"color": self.colors if self.colors is not None else np.ones((n, 4), np.float32),
                  "uv1": self.uvs1 if self.uvs1 is not None else self.uvs}
        return np.ascontiguousarray(np.concatenate([arrays[name] for name, _ in EXTRA_ATTRIBUTES], axis=1), dtype=np.float32)

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        if not len(self.positions):
            z = np.zeros(3)
            return z, z
        return self.positions.min(axis=0).astype(np.float64), self.positions.max(axis=0).astype(np.float64)

    def transformed(self, matrix: np.ndarray) -> MeshData:
        """A copy with positions transformed by ``matrix`` and frames by its inverse transpose."""
        m = np.asarray(matrix, dtype=np.float64)
        pos = self.positions @ m[:3, :3].T + m[:3, 3]
        nm = np.linalg.inv(m[:3, :3]).T
        idx = self.indices if np.linalg.det(m[:3, :3]) > 0 else self.indices[:, ::-1]
        out = MeshData.build(pos, idx.copy(), self.normals @ nm.T, _flip_v(self.uvs), colors=self.colors)
        out.uvs1 = None if self.uvs1 is None else self.uvs1.copy()  # no flip round trip: exact
        return out


def merge(meshes: list[MeshData]) -> MeshData:
    """Concatenate meshes into one (same material).

    When some meshes have vertex colours or a second UV set and others do
    not, the others get white and their first UV set.
    """
    pos, nrm, uv, idx = [], [], [], []
    base = 0
    for m in meshes:
        pos.append(m.positions)
        nrm.append(m.normals)
        uv.append(_flip_v(m.uvs))
        idx.append(m.indices + base)
        base += m.vertex_count
    colors = uvs1 = None
    if any(m.colors is not None for m in meshes):
        colors = np.concatenate([m.colors if m.colors is not None else np.ones((m.vertex_count, 4), np.float32) for m in meshes])
    if any(m.uvs1 is not None for m in meshes):
        uvs1 = np.ascontiguousarray(np.concatenate([m.uvs1 if m.uvs1 is not None else m.uvs for m in meshes]), dtype=np.float32)
    out = MeshData.build(np.concatenate(pos), np.concatenate(idx), np.concatenate(nrm), np.concatenate(uv), colors=colors)
    out.uvs1 = uvs1  # already in sampling space
    return out
