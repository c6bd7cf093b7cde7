"""Perspective look-at camera with reversed-Z, and the view frustum.

All matrices are float64 numpy in the usual convention (``m @ column``).
Rendering is camera-relative: the GPU sees world positions minus the camera
position (computed here in float64), so precision does not degrade far from
the origin. The view matrix on the GPU is therefore rotation only.

Reversed-Z: depth 1 at the near plane, 0 at the far plane, on a depth32float
target cleared to 0 and tested with ``greater``; float precision is then
spread evenly over distance.

Intrinsics (for data users, docs/data.md). A camera is a symmetric perspective of ``fov_y`` with square
pixels, or any pinhole ``K`` without skew (:meth:`Camera.from_intrinsics`, kept as ``pinhole``);
:meth:`Camera.intrinsics` gives ``K`` for an image size either way. ``K`` is OpenCV's: pixel coordinates
with x right and y down, and the centre of pixel (column i, row j) at (i, j) (``pixel_centers="integer"``;
``"half"`` puts it at (i + 0.5, j + 0.5), the rasteriser's own). Camera frames, both conventions:

==========  ===================================  ============================================
convention  camera axes                          ``cam_to_world`` columns
==========  ===================================  ============================================
opencv      x right, y down, z forward (looking)  right, down, forward, position
opengl      x right, y up, z backward             right, up, backward, position (the view's inverse)
==========  ===================================  ============================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..checks import Checked, number
from ..errors import AssetError
from ..limits import MAX_COORDINATE

MIN_NEAR = 1e-9  # float32 keeps near / far ratios down to about 1e-24 with reversed Z
CONVENTIONS = ("opencv", "opengl")
PIXEL_CENTERS = ("integer", "half")  # where K puts the centre of pixel (i, j): (i, j), or (i + 0.5, j + 0.5)
_GL_FROM_CV = np.diag([1.0, -1.0, -1.0, 1.0])  # flips y and z: OpenCV camera axes <-> OpenGL camera axes (its own inverse)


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


def pinhole_perspective(intrinsics, near: float, far: float) -> np.ndarray:
    """Reversed-Z projection of a pinhole (fx, fy, cx, cy), each a fraction of the image width or height, the principal
    point in continuous image coordinates (0 at the left and top edges, 1 at the right and bottom): x right, y down."""
    fx, fy, cx, cy = intrinsics
    m = reversed_z_perspective(90.0, 1.0, near, far)
    # ndc x = 2 fx X / d + 2 cx - 1 and ndc y = 2 fy Y / d + 1 - 2 cy, d = -Z, view y up (the image's y is down)
    m[0, 0], m[0, 2] = 2.0 * fx, 1.0 - 2.0 * cx
    m[1, 1], m[1, 2] = 2.0 * fy, 2.0 * cy - 1.0
    return m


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
    # pinhole intrinsics (fx, fy, cx, cy) as fractions of the image width and height, the principal point in continuous
    # image coordinates (0 at the left/top edge); None: the symmetric perspective of fov_y. Set, it defines the projection,
    # and fov_y is the vertical field of view it implies (from_intrinsics makes such a camera).
    pinhole: tuple | None = None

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
        if self.pinhole is not None:
            self.pinhole = _check_pinhole(self.pinhole)
            implied = _implied_fov(self.pinhole[1])
            if abs(implied - self.fov_y) > 1e-6 * max(1.0, implied):
                raise AssetError(f"camera fov_y={self.fov_y:g}: this camera's projection is its pinhole intrinsics (fy = "
                                 f"{self.pinhole[1]:g} of the height: fov_y {implied:.9g}); give that fov_y, or pinhole=None to use fov_y")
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
        """The reversed-Z projection for an image of ``aspect`` (width / height); with ``pinhole`` intrinsics, theirs (which hold the
        aspect of the image they were given for: a render of another aspect stretches)."""
        if self.pinhole is not None:
            return pinhole_perspective(self.pinhole, self.near, self.far)
        return reversed_z_perspective(self.fov_y, aspect, self.near, self.far)

    def tan_extents(self, aspect: float) -> tuple:
        """(left, right, bottom, top) of the view frustum at distance 1 along the view axis (left and bottom negative)."""
        p = self.projection(aspect)
        # ndc x = (p00 X + p02 Z) / -Z at X / -Z = t: t p00 - p02 = +-1
        return ((-1.0 + p[0, 2]) / p[0, 0], (1.0 + p[0, 2]) / p[0, 0], (-1.0 + p[1, 2]) / p[1, 1], (1.0 + p[1, 2]) / p[1, 1])

    # -- intrinsics and extrinsics (the module docstring has the conventions) ---------------------------------------------
    @classmethod
    def from_intrinsics(cls, K, width, height, near: float = 0.1, far: float = 500.0, cam_to_world=None, convention: str = "opencv",
                        pixel_centers: str = "integer", position=None, target=None, up=(0.0, 1.0, 0.0)) -> Camera:
        """A camera with the pinhole ``K`` (3x3, no skew) of a ``width`` x ``height`` image.

        Where it stands: ``cam_to_world`` (4x4, rotation and position, in ``convention``), or ``position`` and ``target``
        (and ``up``), or by default the origin looking down -Z. ``pixel_centers``: where ``K`` puts the centre of pixel
        (i, j) (``"integer"``: (i, j), OpenCV's; ``"half"``: (i + 0.5, j + 0.5)). A render at another size scales ``K``
        with it."""
        w, h = _image_size(width, height, "Camera.from_intrinsics")
        _choice(pixel_centers, PIXEL_CENTERS, "pixel_centers")
        try:
            k = np.asarray(K, dtype=np.float64)
        except (TypeError, ValueError):
            raise AssetError(f"Camera.from_intrinsics(K=...): expected a 3x3 matrix of numbers, got {K!r:.60}") from None
        if k.shape != (3, 3) or not np.all(np.isfinite(k)):
            raise AssetError(f"Camera.from_intrinsics(K=...): expected a finite 3x3 matrix, got shape {k.shape}")
        if k[0, 1] != 0.0 or k[1, 0] != 0.0 or k[2, 0] != 0.0 or k[2, 1] != 0.0 or k[2, 2] != 1.0:
            raise AssetError("Camera.from_intrinsics(K=...): expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew, last row "
                             f"0 0 1), got {np.array2string(k, precision=4, separator=', ')}")
        half = 0.5 if pixel_centers == "integer" else 0.0
        intr = (k[0, 0] / w, k[1, 1] / h, (k[0, 2] + half) / w, (k[1, 2] + half) / h)
        intr = _check_pinhole(intr)
        if cam_to_world is not None:
            if position is not None or target is not None:
                raise AssetError("Camera.from_intrinsics: give cam_to_world or position and target, not both")
            position, target, up = _pose(cam_to_world, convention)
        elif (position is None) != (target is None):
            raise AssetError("Camera.from_intrinsics: give position and target together")
        elif position is None:
            position, target = (0.0, 0.0, 0.0), (0.0, 0.0, -1.0)
        return cls(position=position, target=target, up=up, fov_y=_implied_fov(intr[1]), near=near, far=far, pinhole=intr)

    def intrinsics(self, width, height, pixel_centers: str = "integer") -> np.ndarray:
        """K (3x3 float64) of this camera for a ``width`` x ``height`` image: [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] in pixels,
        x right, y down, the centre of pixel (i, j) at (i, j) (``pixel_centers="half"``: at (i + 0.5, j + 0.5))."""
        w, h = _image_size(width, height, "camera.intrinsics")
        _choice(pixel_centers, PIXEL_CENTERS, "pixel_centers")
        p = self.projection(w / h)
        fx, fy = p[0, 0] * w / 2.0, p[1, 1] * h / 2.0
        cx, cy = (1.0 - p[0, 2]) * w / 2.0, (1.0 + p[1, 2]) * h / 2.0  # continuous: the inverse of pinhole_perspective
        half = 0.5 if pixel_centers == "integer" else 0.0
        return np.array([[fx, 0.0, cx - half], [0.0, fy, cy - half], [0.0, 0.0, 1.0]])

    def cam_to_world(self, convention: str = "opencv") -> np.ndarray:
        """4x4 camera -> world (float64): columns the camera's axes in ``convention`` and its position."""
        _choice(convention, CONVENTIONS, "convention")
        gl = np.linalg.inv(self.view())
        gl[:3, :3] = self.rotation()[:3, :3].T  # exactly orthonormal, not an inverse's rounding
        return gl if convention == "opengl" else gl @ _GL_FROM_CV

    def world_to_cam(self, convention: str = "opencv") -> np.ndarray:
        """4x4 world -> camera (float64) in ``convention``: the inverse of :meth:`cam_to_world`."""
        m = self.cam_to_world(convention)
        out = np.eye(4)
        out[:3, :3] = m[:3, :3].T
        out[:3, 3] = -m[:3, :3].T @ m[:3, 3]
        return out

    def forward(self) -> np.ndarray:
        return -look_at_basis(self.position, self.target, self.up)[2]


def _image_size(width, height, call: str) -> tuple:
    try:
        if any(isinstance(v, bool) or not float(v).is_integer() or v < 1 for v in (width, height)):
            raise ValueError
        return int(width), int(height)
    except (TypeError, ValueError, OverflowError):
        raise AssetError(f"{call}: width and height must be whole pixels >= 1, got {width!r} x {height!r}") from None


def _choice(value, choices, what: str) -> str:
    if value not in choices:
        raise AssetError(f"camera {what}={value!r}: expected one of {', '.join(choices)}")
    return value


def _check_pinhole(v) -> tuple:
    try:
        a = tuple(float(x) for x in v)
    except (TypeError, ValueError):
        raise AssetError(f"camera pinhole must be 4 numbers (fx, fy, cx, cy as fractions of the image size), got {v!r:.60}") from None
    if len(a) != 4 or not all(math.isfinite(x) for x in a):
        raise AssetError(f"camera pinhole must be 4 finite numbers (fx, fy, cx, cy as fractions of the image size), got {v!r:.60}")
    fx, fy, cx, cy = a
    if not (fx > 0 and fy > 0):
        raise AssetError(f"camera intrinsics: fx and fy must be > 0 (got {fx:g}, {fy:g} of the image size)")
    if max(fx, fy, abs(cx), abs(cy)) > 1e6 or min(fx, fy) < 1e-6:
        raise AssetError(f"camera intrinsics out of range: fx, fy, cx, cy = {fx:g}, {fy:g}, {cx:g}, {cy:g} of the image size")
    if not 0.1 <= _implied_fov(fy) <= 179.0:
        raise AssetError(f"camera intrinsics: fy = {fy:g} of the height is a vertical field of view of {_implied_fov(fy):.4g} "
                         "degrees, outside [0.1, 179]")
    return a


def _implied_fov(fy: float) -> float:
    """The vertical field of view (degrees) of a focal length ``fy`` in image heights (a centred principal point)."""
    return math.degrees(2.0 * math.atan(0.5 / fy))


def _pose(cam_to_world, convention: str) -> tuple:
    """(position, target, up) of a 4x4 camera -> world matrix in ``convention``."""
    _choice(convention, CONVENTIONS, "convention")
    try:
        m = np.asarray(cam_to_world, dtype=np.float64)
    except (TypeError, ValueError):
        raise AssetError("cam_to_world: expected a 4x4 matrix of numbers") from None
    if m.shape not in ((4, 4), (3, 4)) or not np.all(np.isfinite(m)):
        raise AssetError(f"cam_to_world: expected a finite 4x4 (or 3x4) matrix, got shape {m.shape}")
    r = m[:3, :3] if convention == "opengl" else m[:3, :3] @ _GL_FROM_CV[:3, :3]
    if not np.allclose(r.T @ r, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
        raise AssetError(f"cam_to_world: its rotation part must be orthonormal and right-handed ({convention} axes), got "
                         f"{np.array2string(m[:3, :3], precision=4, separator=', ')}")
    pos = m[:3, 3]
    return tuple(pos), tuple(pos - r[:, 2]), tuple(r[:, 1])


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
