"""Animation, skins and morph targets as scene data: sampling, posing and the CPU reference deformation (numpy only).

What a model file brings (glTF 2.0, "Animations", "Skins", "Morph Targets"; read by
:mod:`wgpu_cars.scene.gltf_rig`) is a :class:`Rig` on the :class:`~wgpu_cars.scene.model.Model`:

* the node hierarchy of the loaded scene (``parents``, an ``order`` in which every parent comes before its
  children) with each node's rest transform (TRS, or a matrix);
* :class:`Animation` s, each a list of :class:`Channel` s: a node, a path (``translation``, ``rotation``,
  ``scale`` or ``weights``) and a :class:`Sampler` (key times in seconds, values, interpolation);
* :class:`Skin` s (joint nodes, inverse bind matrices, the skeleton root);
* :class:`RigPart` s: the node's meshes in the node's own space (the model's sub-meshes are baked into the
  rest pose, which is what a scene without a time draws), with their :class:`SkinVertices` (``JOINTS_n`` /
  ``WEIGHTS_n``) and :class:`MorphTargets` (position, normal and tangent deltas).

Sampling (the specification's Appendix C), :func:`sample`: before the first key and after the last the
value is clamped to the nearest end; at a key time the key's value is used as it is. With ``t_k <= t_c <
t_{k+1}``, ``t_d = t_{k+1} - t_k`` and ``t = (t_c - t_k) / t_d``:

* ``STEP``: ``v_k``;
* ``LINEAR``: ``(1 - t) v_k + t v_{k+1}``; for rotations the spherical interpolation
  ``sin(a (1 - t)) / sin(a) v_k + s sin(a t) / sin(a) v_{k+1}`` with ``a = arccos(|v_k . v_{k+1}|)`` and
  ``s`` the sign of ``v_k . v_{k+1}`` (so it takes the short way round: ``q`` and ``-q`` are one rotation);
  when ``a`` is close to 0 the linear formula, normalised;
* ``CUBICSPLINE``: keys hold (in-tangent ``a_k``, value ``v_k``, out-tangent ``b_k``);
  ``(2t^3 - 3t^2 + 1) v_k + t_d (t^3 - 2t^2 + t) b_k + (-2t^3 + 3t^2) v_{k+1} + t_d (t^3 - t^2) a_{k+1}``:
  the tangents are per second, so they are scaled by the segment's duration; rotations are normalised.

Time: an animation starts at 0 and lasts until its last key (:attr:`Animation.duration`); :func:`clock`
maps a time to the animation's, clamped to [0, duration] or looped.

Posing is a pure function: :meth:`Rig.pose` gives every node's local and world matrix and every morphed
node's weights at a time, and :meth:`Pose.joint_matrices` a skin's joint matrices (joint world x inverse
bind, in model space), ready for a storage buffer. :func:`pose_scene` (``Scene.at(t)``) turns a scene into
the scene posed at ``t``: each animated model becomes its static rest part (the sub-meshes no animation
moves, still baked) plus one object per moving node whose instance transforms are the object's times the
node's world matrix at ``t``, so rigid animation draws with the static renderer; bounds, culling and shadow
keys follow. Skinned and morphed parts carry a :class:`Deform` (joint matrices, weights) for the GPU path
to come and are drawn undeformed meanwhile: :func:`deform` is the numpy reference of that deformation
(morph, then skin), the oracle of the GPU tests.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import AssetError, SettingsError
from ..limits import MAX_COORDINATE
from .mesh import compute_tangents, normalize_rows
from .model import Model, SubMesh

PATHS = ("translation", "rotation", "scale", "weights")
INTERPOLATIONS = ("LINEAR", "STEP", "CUBICSPLINE")
SLERP_LINEAR_BELOW = 1e-6  # a (radians) below which slerp is the normalised linear formula (sin a ~ 0)


# -- sampling --------------------------------------------------------------------------------------------------------

@dataclass
class Sampler:
    """Key times (K,) in seconds, non-decreasing, and values: (K, C), or (K, 3, C) for CUBICSPLINE
    (in-tangent, value, out-tangent of each key)."""

    input: np.ndarray
    output: np.ndarray
    interpolation: str = "LINEAR"

    def __post_init__(self):
        self.input = np.asarray(self.input, dtype=np.float64).reshape(-1)
        out = np.asarray(self.output, dtype=np.float64)
        k = len(self.input)
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation {self.interpolation!r} is not one of {', '.join(INTERPOLATIONS)}")
        if k == 0:
            raise ValueError("a sampler needs at least one key")
        if not np.all(np.isfinite(self.input)):
            raise ValueError("key times must be finite")
        if np.any(np.diff(self.input) < 0):
            i = int(np.argmax(np.diff(self.input) < 0)) + 1
            raise ValueError(f"key times must increase: key {i} at {self.input[i]:g} s comes after {self.input[i - 1]:g} s")
        if self.interpolation == "CUBICSPLINE":
            if k < 2:
                raise ValueError("CUBICSPLINE needs at least 2 keys")
            if out.ndim == 2 and out.shape[0] == 3 * k:
                out = out.reshape(k, 3, -1)
            if out.ndim != 3 or out.shape[:2] != (k, 3):
                raise ValueError(f"CUBICSPLINE needs 3 values per key (in-tangent, value, out-tangent): {k} keys, output {out.shape}")
        else:
            if out.ndim == 1:
                out = out.reshape(k, -1) if k and out.size % k == 0 else out
            if out.ndim != 2 or out.shape[0] != k:
                raise ValueError(f"{self.interpolation} needs one value per key: {k} keys, output {out.shape}")
        if not np.all(np.isfinite(out)):
            raise ValueError("values must be finite")
        self.output = out

    @property
    def start(self) -> float:
        return float(self.input[0])

    @property
    def end(self) -> float:
        return float(self.input[-1])

    @property
    def width(self) -> int:
        """Components of one value (3 for translation and scale, 4 for rotation, the target count for weights)."""
        return int(self.output.shape[-1])

    def values(self) -> np.ndarray:
        """(K, C): each key's value (the middle element of a cubic spline's triple)."""
        return self.output[:, 1] if self.interpolation == "CUBICSPLINE" else self.output


def _unit_quat(q, fallback=None) -> list:
    """``q`` (4 floats) normalised, as a list; a zero (or non-finite) one: ``fallback`` normalised, else the identity."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not n > 1e-12 or not math.isfinite(n):
        return [0.0, 0.0, 0.0, 1.0] if fallback is None else _unit_quat(fallback)
    return [q[0] / n, q[1] / n, q[2] / n, q[3] / n]


def _slerp(a: list, b: list, t: float) -> list:
    d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    s = -1.0 if d < 0.0 else 1.0
    ang = math.acos(min(abs(d), 1.0))
    if ang < SLERP_LINEAR_BELOW:
        wa, wb = 1.0 - t, t * s
    else:
        sa = math.sin(ang)
        wa, wb = math.sin(ang * (1.0 - t)) / sa, s * math.sin(ang * t) / sa
    return _unit_quat([wa * x + wb * y for x, y in zip(a, b)], a)


def slerp(a, b, t: float) -> np.ndarray:
    """The spec's spherical interpolation of unit quaternions ``a`` -> ``b`` (x, y, z, w), the short way round."""
    return np.array(_slerp([float(x) for x in a], [float(x) for x in b], float(t)))


def _rows(s: Sampler) -> tuple:
    """(key times, values) as Python lists, made once: a few keys of a few components are faster in plain floats."""
    cached = s.__dict__.get("_lists")
    if cached is None:
        cached = s._lists = (s.input.tolist(), s.output.tolist())
    return cached


def sample(s: Sampler, time: float, rotation: bool = False) -> np.ndarray:
    """The sampler's value at ``time`` seconds, (C,) float64 (rotations: a unit quaternion x, y, z, w)."""
    if not math.isfinite(time):
        raise SettingsError(f"time {time!r}: expected a finite number of seconds")
    times, out = _rows(s)
    cubic = s.interpolation == "CUBICSPLINE"

    def value(k):
        return out[k][1] if cubic else out[k]

    if len(times) == 1 or time <= times[0]:
        v = value(0)
    elif time >= times[-1]:
        v = value(len(times) - 1)
    else:
        k = bisect.bisect_right(times, time) - 1  # times[k] <= time < times[k + 1]
        td = times[k + 1] - times[k]  # > 0: time lies strictly before times[k + 1]
        u = (time - times[k]) / td
        if s.interpolation == "STEP":
            v = value(k)
        elif s.interpolation == "LINEAR":
            if rotation:
                return np.array(_slerp(_unit_quat(out[k]), _unit_quat(out[k + 1]), u))
            v = [(1.0 - u) * a + u * b for a, b in zip(out[k], out[k + 1])]
        else:
            u2, u3 = u * u, u * u * u
            h00, h10, h01, h11 = 2 * u3 - 3 * u2 + 1, td * (u3 - 2 * u2 + u), -2 * u3 + 3 * u2, td * (u3 - u2)
            # this key's value and out-tangent b_k, the next key's value and in-tangent a_{k+1}
            v = [h00 * vk + h10 * bk + h01 * vn + h11 * an
                 for vk, bk, vn, an in zip(out[k][1], out[k][2], out[k + 1][1], out[k + 1][0])]
            if rotation:
                return np.array(_unit_quat(v, out[k][1]))
    return np.array(_unit_quat(v) if rotation else v, dtype=np.float64)


def clock(time: float, duration: float, loop: bool = False) -> float:
    """An animation's own time at ``time``: clamped to [0, duration], or looped (``time`` mod ``duration``)."""
    if not isinstance(time, (int, float, np.floating, np.integer)) or isinstance(time, bool) or not math.isfinite(time):
        raise SettingsError(f"time {time!r}: expected a finite number of seconds")
    time = float(time)
    if duration <= 0.0:
        return 0.0
    if loop:
        return time % duration  # Python's modulo: in [0, duration) for negative times too
    return min(max(time, 0.0), duration)


# -- the data a file brings ----------------------------------------------------------------------------------------

@dataclass
class Channel:
    node: int
    path: str  # translation | rotation | scale | weights
    sampler: Sampler


@dataclass
class Animation:
    name: str
    channels: list = field(default_factory=list)

    @property
    def duration(self) -> float:
        """Seconds from 0 to the last key of any channel (the spec: inputs are relative to the animation's start, t = 0)."""
        return max((c.sampler.end for c in self.channels), default=0.0)

    @property
    def nodes(self) -> set:
        """The nodes whose transform (not only weights) this animation changes."""
        return {c.node for c in self.channels if c.path != "weights"}


@dataclass
class Skin:
    name: str
    joints: np.ndarray  # (J,) node indices
    inverse_bind: np.ndarray  # (J,4,4) float64
    skeleton: int | None = None


@dataclass
class SkinVertices:
    """Per-vertex influences of a skinned primitive: (N, 4n) joint indices into the skin's joints and weights
    (non-negative; each vertex's weights sum to 1: renormalised at load, a vertex with none gets joint 0 at 1)."""

    joints: np.ndarray  # (N, 4n) uint16
    weights: np.ndarray  # (N, 4n) float32

    @property
    def influences(self) -> int:
        return int(self.joints.shape[1])


@dataclass
class MorphTargets:
    """Per-target deltas of one primitive, (T, N, 3) float32 each or None, in the primitive's own space.

    ``flat_normals``: the primitive had no normals (the spec's flat normals), so a morphed shape's normals are
    its faces' normals again; ``computed_tangents``: its tangents were computed, so a morphed shape's are
    computed again (its tangent deltas, if any, are ignored, as the spec says).
    """

    positions: np.ndarray | None = None
    normals: np.ndarray | None = None
    tangents: np.ndarray | None = None
    flat_normals: bool = False
    computed_tangents: bool = True

    @property
    def count(self) -> int:
        for a in (self.positions, self.normals, self.tangents):
            if a is not None:
                return int(a.shape[0])
        return 0

    @property
    def attributes(self) -> int:
        """Morphed attributes per target (position, normal, tangent: the spec's count of 'morphed attributes')."""
        return sum(a is not None for a in (self.positions, self.normals, self.tangents))


@dataclass
class RigPart:
    """A node's primitives as the rig poses them: in the node's own space, each with its model sub-mesh (the
    rest-pose copy, baked into the model's space), and its skin and morph data (None where it has none).
    ``skinned``: drawn through the node's skin (``Rig.skins[skin]``), not at the node's transform."""

    node: int
    submeshes: list  # indices into Model.submeshes
    local: list  # MeshData, same order
    skinned: bool = False
    skin: int | None = None
    skin_vertices: list = field(default_factory=list)  # SkinVertices or None, same order
    morph: list = field(default_factory=list)  # MorphTargets or None, same order


@dataclass
class Rig:
    """The node hierarchy, animations, skins and posable parts of one model (model space = the file's scene space)."""

    names: list  # node names (index = the file's node index)
    parents: np.ndarray  # (N,) int, -1 for a root or a node outside the scene
    order: np.ndarray  # scene nodes, every parent before its children
    translation: np.ndarray  # (N,3) rest TRS
    rotation: np.ndarray  # (N,4) x, y, z, w
    scale: np.ndarray  # (N,3)
    matrix: np.ndarray  # (N,4,4) rest local matrix (from ``matrix`` or TRS)
    has_matrix: np.ndarray  # (N,) bool: given as a matrix (no TRS channel may target it)
    weights: dict = field(default_factory=dict)  # node -> (T,) default morph weights
    animations: list = field(default_factory=list)
    skins: list = field(default_factory=list)
    parts: list = field(default_factory=list)  # RigPart

    def __getstate__(self):  # the cached part models hold upload-cache ids of this process: not sent to workers
        return {k: v for k, v in self.__dict__.items() if not k.startswith("_cache")}

    @property
    def node_count(self) -> int:
        return len(self.names)

    def find(self, animation) -> int | None:
        """The index of ``animation`` (a name, or an index as int or digits), or None when this rig has none such."""
        if animation is None:
            return 0 if self.animations else None
        if isinstance(animation, (int, np.integer)) and not isinstance(animation, bool):
            return int(animation) if 0 <= animation < len(self.animations) else None
        for i, a in enumerate(self.animations):
            if a.name == animation:
                return i
        if isinstance(animation, str) and animation.isdigit() and int(animation) < len(self.animations):
            return int(animation)
        return None

    def pose(self, animation: int | None, time: float, loop: bool = False) -> Pose:
        """Every node's local and world matrix and every morphed node's weights, with ``animations[animation]``
        sampled at ``time`` (None: the rest pose)."""
        t, r, s = self.translation.copy(), self.rotation.copy(), self.scale.copy()
        weights = {n: w.copy() for n, w in self.weights.items()}
        touched = np.zeros(self.node_count, bool)
        at = 0.0
        if animation is not None:
            anim = self.animations[animation]
            at = clock(time, anim.duration, loop)
            for c in anim.channels:
                v = sample(c.sampler, at, rotation=c.path == "rotation")
                if c.path == "weights":
                    base = weights.get(c.node)
                    if base is not None and len(v) == len(base):
                        weights[c.node] = v
                    continue
                (t if c.path == "translation" else r if c.path == "rotation" else s)[c.node] = v
                touched[c.node] = True
        local = self.matrix.copy()
        trs = ~self.has_matrix | touched
        if trs.any():
            local[trs] = trs_matrices(t[trs], r[trs], s[trs])
        world = np.repeat(np.eye(4)[None], self.node_count, axis=0)
        for i in self.order:  # parents first: one pass, no recursion (deep chains are fine)
            p = self.parents[i]
            world[i] = local[i] if p < 0 else world[p] @ local[i]
        return Pose(self, animation, at, local, world, weights)


@dataclass
class Pose:
    rig: Rig
    animation: int | None
    time: float  # the animation's own time (after clamping or looping)
    local: np.ndarray  # (N,4,4)
    world: np.ndarray  # (N,4,4) model space
    weights: dict  # node -> (T,) morph weights

    def joint_matrices(self, skin: int) -> np.ndarray:
        """(J,4,4) float64: each joint's world matrix times its inverse bind matrix (the spec's M_j B_j), in model space."""
        sk = self.rig.skins[skin]
        return self.world[sk.joints] @ sk.inverse_bind


def trs_matrices(t, r, s) -> np.ndarray:
    """(K,4,4) = T . R . S from (K,3) translations, (K,4) unit quaternions (x, y, z, w) and (K,3) scales."""
    t = np.asarray(t, dtype=np.float64).reshape(-1, 3)
    q = np.asarray(r, dtype=np.float64).reshape(-1, 4)
    s = np.asarray(s, dtype=np.float64).reshape(-1, 3)
    n = np.linalg.norm(q, axis=1, keepdims=True)
    q = np.where(n > 1e-12, q / np.where(n > 1e-12, n, 1.0), np.array([0.0, 0.0, 0.0, 1.0]))
    x, y, z, w = q.T
    m = np.zeros((len(q), 4, 4))
    m[:, 0, 0] = 1 - 2 * (y * y + z * z)
    m[:, 0, 1] = 2 * (x * y - z * w)
    m[:, 0, 2] = 2 * (x * z + y * w)
    m[:, 1, 0] = 2 * (x * y + z * w)
    m[:, 1, 1] = 1 - 2 * (x * x + z * z)
    m[:, 1, 2] = 2 * (y * z - x * w)
    m[:, 2, 0] = 2 * (x * z - y * w)
    m[:, 2, 1] = 2 * (y * z + x * w)
    m[:, 2, 2] = 1 - 2 * (x * x + y * y)
    m[:, :3, :3] *= s[:, None, :]
    m[:, :3, 3] = t
    m[:, 3, 3] = 1.0
    return m


# -- the CPU reference deformation ------------------------------------------------------------------------------

def morph(base: np.ndarray, deltas: np.ndarray | None, weights) -> np.ndarray:
    """The spec's ``A'_i = A_i + sum_m W_m dA_{m,i}``: (N,3) float64."""
    out = np.asarray(base, dtype=np.float64).copy()
    if deltas is None:
        return out
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    d = np.asarray(deltas, dtype=np.float64)
    if len(w) != len(d):
        raise ValueError(f"{len(w)} weights for {len(d)} morph targets")
    return out + np.tensordot(w, d, axes=1)


def skin_matrices(vertices: SkinVertices, joint_matrices: np.ndarray) -> np.ndarray:
    """(N,4,4): each vertex's ``sum_i W_i M_{J_i} B_{J_i}`` (the spec's skinning matrix)."""
    jm = np.asarray(joint_matrices, dtype=np.float64)
    idx = vertices.joints.astype(np.int64)
    if idx.size and int(idx.max()) >= len(jm):
        raise ValueError(f"joint index {int(idx.max())} for a skin of {len(jm)} joints")
    w = vertices.weights.astype(np.float64)
    return np.einsum("ni,nijk->njk", w, jm[idx])


def deform(mesh, skin: SkinVertices | None = None, joint_matrices=None, targets: MorphTargets | None = None,
           weights=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The reference deformation of one primitive: morph targets first, then skinning (the spec's order).

    ``mesh``: the primitive in its own space (a :class:`~wgpu_cars.scene.mesh.MeshData`). Returns (N,3)
    float64 positions, unit normals and unit tangents: in model space when skinned, else in the primitive's
    own space (the node's transform then places them like any mesh). Normals and tangents go through the
    inverse transpose of each vertex's skinning matrix (its 3x3), and are renormalised; a morphed primitive
    that had flat normals gets its faces' normals again, one whose tangents were computed gets them computed
    again from the morphed shape.
    """
    pos = np.asarray(mesh.positions, dtype=np.float64)
    nrm = np.asarray(mesh.normals, dtype=np.float64)
    tan = np.asarray(mesh.tangents, dtype=np.float64)
    tri = np.asarray(mesh.indices, dtype=np.int64)
    if targets is not None and weights is not None and targets.count:
        pos = morph(pos, targets.positions, weights)
        if targets.flat_normals:
            fn = np.cross(pos[tri[:, 1]] - pos[tri[:, 0]], pos[tri[:, 2]] - pos[tri[:, 0]])
            nrm = np.zeros_like(pos)
            nrm[tri.reshape(-1)] = np.repeat(fn, 3, axis=0)  # flat-normal primitives have 3 corners of their own
        else:
            nrm = morph(nrm, targets.normals, weights)
        nrm = normalize_rows(nrm, (0.0, 1.0, 0.0))
        if targets.computed_tangents:
            uv = np.array(mesh.uvs, dtype=np.float64)
            uv[:, 1] = 1.0 - uv[:, 1]  # compute_tangents takes v up (the OBJ convention), as MeshData.build gives it
            tan = compute_tangents(pos, nrm, uv, tri)[0].astype(np.float64)
        else:
            tan = morph(tan, targets.tangents, weights)
    if skin is not None:
        if joint_matrices is None:
            raise ValueError("a skinned primitive needs its joint matrices")
        m = skin_matrices(skin, joint_matrices)
        pos = np.einsum("nij,nj->ni", m[:, :3, :3], pos) + m[:, :3, 3]
        lin = m[:, :3, :3]
        det = np.linalg.det(lin)
        ok = np.abs(det) > 1e-30
        inv_t = np.repeat(np.eye(3)[None], len(lin), axis=0)
        inv_t[ok] = np.swapaxes(np.linalg.inv(lin[ok]), 1, 2)
        nrm = np.einsum("nij,nj->ni", inv_t, nrm)
        tan = np.einsum("nij,nj->ni", lin, tan)
    return pos, normalize_rows(nrm, (0.0, 1.0, 0.0)), normalize_rows(tan, (1.0, 0.0, 0.0))


# -- a scene posed at a time ------------------------------------------------------------------------------------------

@dataclass
class Deform:
    """What the GPU needs to deform a posed part: per sub-mesh of the part's model its skin vertices and morph
    targets (None where it has none), the skin's joint matrices (J,4,4) in model space (None when not skinned),
    the node's morph weights (None without targets) and ``aabb``, the posed part's box in the space of its
    instance transforms (the object's space: skinned vertices land in model space, so a skinned part is placed at
    the object's transforms alone; a morphed one at the object times its node)."""

    joint_matrices: np.ndarray | None
    weights: np.ndarray | None
    skin_vertices: list
    morph: list
    aabb: tuple | None = None  # (lo, hi) float64: bounds, culling and shadow fits follow the pose

    def meshes(self, model) -> list:
        """The numpy reference (:func:`deform`) of each of ``model``'s sub-meshes: (positions, normals, tangents)."""
        return [deform(sm.mesh, sv, self.joint_matrices, mt, self.weights)
                for sm, sv, mt in zip(model.submeshes, self.skin_vertices, self.morph)]

    @property
    def skinned(self) -> bool:
        return self.joint_matrices is not None

    @property
    def morphed(self) -> bool:
        return self.weights is not None and any(mt is not None and mt.count for mt in self.morph)

    def key(self) -> bytes:
        """The pose's content (joint matrices, weights): part of the shadow casters' signature (frame/shadows.py), so a
        caster that bends redraws the maps and one held still keeps them."""
        out = b""
        if self.joint_matrices is not None:
            out += np.ascontiguousarray(self.joint_matrices, np.float64).tobytes()
        if self.weights is not None:
            out += b"w" + np.ascontiguousarray(self.weights, np.float64).tobytes()
        return out


def _rest_pose(rig: Rig) -> Pose:
    cached = getattr(rig, "_cache_rest", None)
    if cached is None:
        cached = rig._cache_rest = rig.pose(None, 0.0)
    return cached


def _deformed(p: RigPart) -> bool:
    """Whether a part changes shape (a skin, or morph targets), not only place."""
    return p.skinned or any(mt is not None and mt.count for mt in p.morph)


def _part_models(model, rig: Rig, deformed_only: bool = False) -> tuple:
    """(the static part or None, the posed parts' indices into ``rig.parts``, one model per posed part), made once per
    model: their upload-cache ids stay. ``deformed_only``: the rest pose of a scene without a time, where only parts
    that change shape (skins, morph targets) are posed and everything else stays baked as the file's rest."""
    caches = rig.__dict__.setdefault("_cache_parts", {})
    cache = caches.get(deformed_only)
    if cache is not None and cache[0] is model:
        return cache[1:]
    posed = [i for i, p in enumerate(rig.parts) if _deformed(p) or not deformed_only]
    moving = {i for k in posed for i in rig.parts[k].submeshes}
    static_subs = [sm for i, sm in enumerate(model.submeshes) if i not in moving]

    def sub_model(name: str, subs: list) -> Model:
        used = sorted({sm.material for sm in subs})
        remap = {m: k for k, m in enumerate(used)}
        out = Model(name=name, submeshes=[SubMesh(sm.name, sm.mesh, remap[sm.material], sm.semantic_class) for sm in subs],
                    materials=[model.materials[m] for m in used], source=model.source)
        out.files = list(model.files)
        return out

    static = sub_model(f"{model.name}/static", static_subs) if static_subs else None
    parts = []
    for k in posed:
        p = rig.parts[k]
        subs = [SubMesh(model.submeshes[i].name, mesh, model.submeshes[i].material, model.submeshes[i].semantic_class)
                for i, mesh in zip(p.submeshes, p.local)]
        parts.append(sub_model(f"{model.name}/{rig.names[p.node]}", subs))
    caches[deformed_only] = (model, static, posed, parts)
    return static, posed, parts


@dataclass
class _PartBounds:
    """Made once per rig part: what its posed box is computed from."""

    joint_boxes: np.ndarray | None  # (J,2,3) bind-space box of the vertices each joint influences (weight > 0)
    joint_used: np.ndarray | None  # (J,) bool: the joint influences some vertex
    morph_lo: np.ndarray | None  # (T,3) the smallest position delta of each target, per axis, over the part's vertices
    morph_hi: np.ndarray | None  # (T,3) the largest


def _part_bounds(rig: Rig, k: int, model) -> _PartBounds:
    cache = rig.__dict__.setdefault("_cache_bounds", {})
    hit = cache.get(k)
    if hit is not None:
        return hit
    p = rig.parts[k]
    boxes = used = None
    if p.skinned and p.skin is not None:
        n = len(rig.skins[p.skin].joints)
        lo = np.full((n, 3), np.inf)
        hi = np.full((n, 3), -np.inf)
        for sm, sv in zip(model.submeshes, p.skin_vertices):
            if sv is None:
                continue
            pos = np.asarray(sm.mesh.positions, np.float64)
            for c in range(sv.influences):
                on = sv.weights[:, c] > 0.0
                j = sv.joints[on, c].astype(np.int64)
                np.minimum.at(lo, j, pos[on])
                np.maximum.at(hi, j, pos[on])
        used = np.all(lo <= hi, axis=1)
        boxes = np.stack([np.where(used[:, None], lo, 0.0), np.where(used[:, None], hi, 0.0)], axis=1)
    mlo = mhi = None
    deltas = [mt.positions for mt in p.morph if mt is not None and mt.positions is not None and mt.positions.shape[1]]
    if deltas:
        mlo = np.min([d.min(axis=1) for d in deltas], axis=0).astype(np.float64)
        mhi = np.max([d.max(axis=1) for d in deltas], axis=0).astype(np.float64)
    hit = cache[k] = _PartBounds(boxes, used, mlo, mhi)
    return hit


def _posed_box(b: _PartBounds, model, joints: np.ndarray | None, weights: np.ndarray | None) -> tuple:
    """The posed part's box: morphed, the rest box grown by each target's smallest and largest delta times its weight;
    skinned, the union over the joints of each joint matrix times the (grown) box of the vertices it influences (a
    blended vertex lies in the convex hull of its joints' images of it, so this holds it)."""
    grow_lo = grow_hi = np.zeros(3)
    if weights is not None and b.morph_lo is not None and len(weights) == len(b.morph_lo):
        w = np.asarray(weights, np.float64)[:, None]
        grow_lo = np.minimum(w * b.morph_lo, w * b.morph_hi).sum(axis=0)
        grow_hi = np.maximum(w * b.morph_lo, w * b.morph_hi).sum(axis=0)
    if joints is None or b.joint_boxes is None:
        lo, hi = model.aabb
        return lo + grow_lo, hi + grow_hi
    m = np.asarray(joints, np.float64)[b.joint_used]
    boxes = b.joint_boxes[b.joint_used]
    if not len(m):
        lo, hi = model.aabb
        return lo + grow_lo, hi + grow_hi
    c = (boxes[:, 0] + grow_lo + boxes[:, 1] + grow_hi) * 0.5
    e = (boxes[:, 1] + grow_hi - boxes[:, 0] - grow_lo) * 0.5
    with np.errstate(over="ignore", invalid="ignore"):
        cc = np.einsum("jik,jk->ji", m[:, :3, :3], c) + m[:, :3, 3]
        ee = np.einsum("jik,jk->ji", np.abs(m[:, :3, :3]), e)
    return (cc - ee).min(axis=0), (cc + ee).max(axis=0)


def pose_object(obj, time: float | None, animation=None, loop: bool = False) -> list:
    """``obj`` (a :class:`~wgpu_cars.scene.scene.SceneObject`) posed at ``time``: a list of scene objects.

    Without a rig, or with nothing to pose: ``[obj]`` itself. Otherwise the static rest part (the same object
    data each time, so its shadow key stays) and one object per rig part: its instance transforms are the
    object's times the node's world matrix at ``time``, or the object's alone for a skinned part (its vertices
    are placed by the joint matrices, in model space: the spec ignores the mesh node's transform). A skinned
    or morphed part carries a :class:`Deform` (joint matrices, weights, its posed box) that the GPU applies.

    ``time`` None: the rest pose (no animation sampled), with only the parts that change shape posed (skins at
    the skeleton's rest, morph targets at their default weights); it is made once and the same objects are
    returned while ``obj`` does not change, so a still scene keeps its shadow maps.
    """
    rig = getattr(obj.model, "rig", None)
    if rig is None or not rig.parts:
        return [obj]
    rest = time is None
    if rest:
        if not any(_deformed(p) for p in rig.parts):
            return [obj]
        key = (id(obj), obj.model.uid, obj.model.version, obj.name, bool(obj.cast_shadows), obj.semantic_class, obj.transforms.tobytes())
        cache = rig.__dict__.setdefault("_cache_rest_objects", {})
        hit = cache.get(key)
        if hit is not None and hit[0] is obj:
            return hit[1]
        pose = _rest_pose(rig)
    else:
        pose = rig.pose(rig.find(animation), time, loop)  # a model without that animation: its rest pose
    static, posed, parts = _part_models(obj.model, rig, deformed_only=rest)
    cls = type(obj)  # SceneObject (scene.py imports this module, so not the other way round)
    out = []
    if static is not None:  # its box lies inside the model's, which the object's transforms were checked against
        out.append(cls.trusted(obj.name, static, obj.transforms, obj.cast_shadows, obj.semantic_class))
    eye = np.eye(4)
    rig_parts = [rig.parts[k] for k in posed]
    placed = np.stack([eye if p.skinned else pose.world[p.node] for p in rig_parts])  # (P,4,4)
    mats = obj.transforms[None] @ placed[:, None]  # (P,K,4,4): object x node
    deforms = []
    for k, p, m in zip(posed, rig_parts, parts):
        joints = pose.joint_matrices(p.skin) if p.skinned and p.skin is not None else None
        w = pose.weights.get(p.node)
        if joints is not None or (w is not None and any(t is not None for t in p.morph)):
            d = Deform(joints, w, list(p.skin_vertices), list(p.morph))
            d.aabb = _posed_box(_part_bounds(rig, k, m), m, joints, w)
            deforms.append(d)
        else:
            deforms.append(None)
    boxes = [d.aabb if d is not None else m.aabb for d, m in zip(deforms, parts)]
    checked = _in_range(mats, boxes)
    for p, m, t, d, box in zip(rig_parts, parts, mats, deforms, boxes):
        name = f"{obj.name}/{rig.names[p.node]}"
        po = cls.trusted(name, m, np.ascontiguousarray(t), obj.cast_shadows, obj.semantic_class) if checked \
            else _posed(obj, m, name, t, box)
        po.deform = d
        out.append(po)
    if rest:
        if len(cache) > 64:
            cache.clear()
        cache[key] = (obj, out)
    return out


def _in_range(mats: np.ndarray, boxes: list) -> bool:
    """Whether every posed box of every part lies within +-MAX_COORDINATE (all parts at once; else each is checked
    by the SceneObject constructor, which names the one that does not). ``boxes``: each part's (lo, hi)."""
    boxes = np.array([np.asarray(b, np.float64) for b in boxes]).reshape(-1, 2, 3)  # (P,2,3)
    c = (boxes[:, 0] + boxes[:, 1]) * 0.5
    e = (boxes[:, 1] - boxes[:, 0]) * 0.5
    with np.errstate(over="ignore", invalid="ignore"):
        r = mats[..., :3, :3]
        centers = np.einsum("pkij,pj->pki", r, c) + mats[..., :3, 3]
        ext = np.einsum("pkij,pj->pki", np.abs(r), e)
        reach = float(np.max(np.abs(centers) + ext)) if mats.size else 0.0
    return bool(np.all(np.isfinite(mats))) and reach <= MAX_COORDINATE


def _posed(obj, model, name, transforms, box):
    try:
        o = type(obj)(name, model, transforms, obj.cast_shadows, semantic_class=obj.semantic_class)
        if not _in_range(np.asarray(transforms)[None], [box]):  # a deformed part's posed box, not its model's rest box
            raise AssetError(f"object {name!r}: its posed shape reaches beyond +-{MAX_COORDINATE:g}")
        return o
    except AssetError as exc:
        raise AssetError(f"{exc} (posed by its animation)") from None


def scene_animations(scene) -> list:
    """[(name, duration in seconds)] of every animation of the scene's models, in order, each name once (the longest)."""
    out: dict = {}
    seen: set = set()
    for o in scene.objects:
        rig = getattr(o.model, "rig", None)
        if rig is None or id(rig) in seen:
            continue
        seen.add(id(rig))
        for a in rig.animations:
            out[a.name] = max(out.get(a.name, 0.0), a.duration)
    return list(out.items())


def animation_duration(scene, animation=None) -> float:
    """The longest duration of ``animation`` (name, index or None: each model's first) over the scene's models."""
    best = 0.0
    for o in scene.objects:
        rig = getattr(o.model, "rig", None)
        if rig is None:
            continue
        i = rig.find(animation)
        if i is not None:
            best = max(best, rig.animations[i].duration)
    return best


def check_animation(scene, animation) -> None:
    """A SettingsError naming the animations there are when no model of ``scene`` has ``animation``."""
    if animation is None:
        return
    for o in scene.objects:
        rig = getattr(o.model, "rig", None)
        if rig is not None and rig.find(animation) is not None:
            return
    names = scene_animations(scene)
    have = ", ".join(f"{n!r} ({d:.3g} s)" for n, d in names) if names else "none"
    raise SettingsError(f"animation {animation!r}: no model of scene {scene.name!r} has it; its animations: {have}")


def rest_scene(scene):
    """``scene`` with its skinned and morphed parts deformed at the rest pose (skins at the skeleton's rest
    transforms, morph targets at their default weights): what a render without a time draws. The scene itself
    when no model has a part that changes shape (the same objects: nothing is made per frame)."""
    objects = []
    changed = False
    for o in scene.objects:
        rig = getattr(getattr(o, "model", None), "rig", None)  # the render's checks name anything that is not an object
        if rig is None or not rig.parts:
            objects.append(o)
            continue
        posed = pose_object(o, None)
        changed = changed or len(posed) != 1 or posed[0] is not o
        objects.extend(posed)
    if not changed:
        return scene
    out = dataclasses.replace(scene, objects=objects)
    out.camera = scene.camera if scene.camera is not None else scene.frame_camera()  # as pose_scene: framed on the file's rest
    return out


def pose_scene(scene, time: float, animation=None, loop: bool = False):
    """The scene posed at ``time`` seconds (a new Scene; ``scene`` is not changed). See :func:`pose_object`.

    ``animation``: a name or an index, the same for every model (models without it show their rest pose);
    None: each model's first animation. ``loop``: time wraps around each animation's duration instead of
    holding its last pose. The posed scene keeps the scene's camera, or when it has none the camera framing
    the rest pose, so a sequence of frames does not reframe itself as things move. Unchanged objects are the
    same objects (a static scene keeps its shadow maps).
    """
    check_animation(scene, animation)
    clock(time, 1.0, loop)  # a time that is not a finite number: one line
    objects = []
    for o in scene.objects:
        objects.extend(pose_object(o, time, animation, loop))
    if all(a is b for a, b in zip(objects, scene.objects)) and len(objects) == len(scene.objects):
        return scene
    posed = dataclasses.replace(scene, objects=objects)
    posed.camera = scene.camera if scene.camera is not None else scene.frame_camera()
    return posed
