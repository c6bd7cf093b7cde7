"""Perspective look-at camera with reversed-Z, and the view frustum.

All matrices are float64 numpy in the usual convention (``m @ column``).
Rendering is camera-relative: the GPU sees world positions minus the camera
position (computed here in float64), so precision does not degrade far from
the origin. The view matrix on the GPU is therefore rotation only.

Reversed-Z: depth 1 at the near plane, 0 at the far plane, on a depth32float
target cleared to 0 and tested with ``greater``; float precision is then
spread evenly over distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..checks import Checked, number
from ..errors import AssetError
from ..limits import MAX_COORDINATE

MIN_NEAR = 1e-9  # float32 keeps near / far ratios down to about 1e-24 with reversed Z


def _vec(v, what: str = "vector", bounded: bool = True) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=np.float64).reshape(3)
    except (TypeError, ValueError):
        raise AssetError(f"camera {what} must be 3 numbers, got {v!r}") from None
    if not np.all(np.isfinite(a)):
        raise AssetError(f"camera {what} must be finite, got {v!r}")
    if bounded and np.abs(a).max() > MAX_COORDINATE:
        raise AssetError(f"camera {what} must be within +-{MAX_COORDINATE:g} (float32 on the GPU), got {v!r}")
    return a


def look_at_basis(eye, target, up=(0.0, 1.0, 0.0)):
    """(right, up, back) unit vectors of a look-at frame; safe when looking along ``up``."""
    eye, target, up = _vec(eye, "eye", False), _vec(target, "target", False), _vec(up, "up", False)
    f = target - eye
    n = np.linalg.norm(f)
    f = f / n if n > 1e-12 else np.array([0.0, 0.0, -1.0])
    r = np.cross(f, up)
    if np.linalg.norm(r) < 1e-6 * max(1.0, np.linalg.norm(up)):
        # looking straight along `up`: pick the world axis least aligned with f
        alt = np.eye(3)[int(np.argmin(np.abs(f)))]
        r = np.cross(f, alt)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    return r, u, -f


def reversed_z_perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """Right-handed perspective, clip z in [0, w], depth 1 at near and 0 at far."""
    f = 1.0 / math.tan(math.radians(fov_y_deg) * 0.5)
    a = near / (far - near)
    b = far * near / (far - near)
    return np.array([[f / aspect, 0, 0, 0], [0, f, 0, 0], [0, 0, a, b], [0, 0, -1, 0]], dtype=np.float64)


def orthographic(left, right, bottom, top, near, far) -> np.ndarray:
    """Right-handed ortho with clip z in [0, 1] (0 at near): standard Z for shadow maps.

    The same matrix as ``glm.orthoRH_ZO``, built in float64 (pyglm's is float32).
    """
    m = np.eye(4)
    m[0, 0] = 2.0 / (right - left)
    m[1, 1] = 2.0 / (top - bottom)
    m[2, 2] = -1.0 / (far - near)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 3] = -near / (far - near)
    return m


@dataclass
class Camera(Checked):
    """A look-at camera. An attribute set after construction is checked as the constructor checks it
    (``camera.fov_y = 0`` is an AssetError, and the camera keeps its old value): see :class:`wgpu_cars.checks.Checked`."""

    position: tuple = (0.0, 2.0, 6.0)
    target: tuple = (0.0, 0.0, 0.0)
    up: tuple = (0.0, 1.0, 0.0)
    fov_y: float = 50.0  # degrees
    near: float = 0.1
    far: float = 500.0

    def __post_init__(self):
        self.position = tuple(float(x) for x in _vec(self.position, "position"))
        self.target = tuple(float(x) for x in _vec(self.target, "target"))
        self.up = tuple(float(x) for x in _vec(self.up, "up"))
        self.fov_y = number(self.fov_y, "camera fov_y", AssetError, finite=False)
        self.near = number(self.near, "camera near", AssetError, finite=False)
        self.far = number(self.far, "camera far", AssetError, finite=False)
        if not (0.1 <= self.fov_y <= 179.0):
            raise AssetError(f"camera fov_y must be in [0.1, 179] degrees, got {self.fov_y}")
        if not (MIN_NEAR <= self.near < self.far <= 2 * MAX_COORDINATE):
            raise AssetError(f"camera needs {MIN_NEAR:g} <= near < far <= {2 * MAX_COORDINATE:g}, got near={self.near}, far={self.far}")
        self._checked_ready()

    @property
    def eye(self) -> np.ndarray:
        return np.asarray(self.position, dtype=np.float64)

    def rotation(self) -> np.ndarray:
        """World -> view rotation (4x4), the camera-relative view matrix."""
        r, u, b = look_at_basis(self.position, self.target, self.up)
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = r, u, b
        return m

    def view(self) -> np.ndarray:
        """Full world -> view matrix (with translation), for CPU-side use."""
        m = self.rotation()
        m[:3, 3] = -m[:3, :3] @ self.eye
        return m

    def projection(self, aspect: float) -> np.ndarray:
        return reversed_z_perspective(self.fov_y, aspect, self.near, self.far)

    def forward(self) -> np.ndarray:
        return -look_at_basis(self.position, self.target, self.up)[2]


class Frustum:
    """Six planes (a, b, c, d) with a·x + b·y + c·z + d >= 0 inside, unit normals.

    Built from a view-projection matrix with clip z in [0, w] (Gribb and
    Hartmann 2001): left, right, bottom, top, near, far. Works for reversed Z:
    the two z planes simply swap roles.
    """

    def __init__(self, planes: np.ndarray):
        self.planes = np.asarray(planes, dtype=np.float64)

    @classmethod
    def from_matrix(cls, vp: np.ndarray) -> Frustum:
        m = np.asarray(vp, dtype=np.float64)
        r0, r1, r2, r3 = m[0], m[1], m[2], m[3]
        planes = np.array([r3 + r0, r3 - r0, r3 + r1, r3 - r1, r2, r3 - r2])
        norms = np.linalg.norm(planes[:, :3], axis=1, keepdims=True)
        return cls(planes / np.maximum(norms, 1e-300))

    def is_on_frustum(self, aabb, model_matrix) -> bool:
        """The original's test: is the model's AABB, transformed, at least partly inside?"""
        lo, hi = aabb
        return bool(self.visible(lo, hi, np.asarray(model_matrix, dtype=np.float64)[None])[0])

    def visible(self, lo, hi, matrices: np.ndarray) -> np.ndarray:
        """Vectorised test of one local AABB under K model matrices -> (K,) bool.

        Exact for the oriented box: centre distance against the box's
        projected radius sum_i e_i |n . M_i| on each plane.
        """
        lo = np.asarray(lo, dtype=np.float64)
        hi = np.asarray(hi, dtype=np.float64)
        c = (lo + hi) * 0.5
        e = (hi - lo) * 0.5
        mats = np.asarray(matrices, dtype=np.float64)
        centers = mats[:, :3, :3] @ c + mats[:, :3, 3]  # (K,3)
        axes = mats[:, :3, :3] * e[None, None, :]  # columns scaled by extents (K,3,3)
        n = self.planes[:, :3]  # (6,3)
        dist = centers @ n.T + self.planes[:, 3]  # (K,6)
        radius = np.abs(np.einsum("pj,kji->kpi", n, axes)).sum(axis=2)  # (K,6)
        return np.all(dist + radius >= 0.0, axis=1)

    def corners(self, inv_vp: np.ndarray) -> np.ndarray:
        """The 8 corners in world space, given the inverse view-projection."""
        pts = np.array([[x, y, z, 1.0] for z in (0.0, 1.0) for y in (-1.0, 1.0) for x in (-1.0, 1.0)])
        w = pts @ np.asarray(inv_vp).T
        return w[:, :3] / w[:, 3:4]
