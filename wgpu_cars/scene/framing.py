"""Cameras made for a scene: the model viewer's tight framing, orbits and look-at views. Pure numpy.

Framing (a bare model, :func:`wgpu_cars.scene.studio.scene_for_model`): the camera looks at the model
from a three-quarter view (:data:`THREE_QUARTER`: 36 degrees round from the front, +Z in glTF and in
most OBJ exports, and 22 degrees above it), or, for a flat board (its thinnest side under
:data:`FLAT` of its longest), from the side its faces point to, nearly square on
(:data:`BOARD_VIEW`), so a painting, a sign or a test chart is not seen skewed. The distance is the
nearest at which every vertex projects inside :data:`FILL` (80%) of the frame in the tighter of its
two directions, and the target is moved so that the model's projection is centred: the model
covers 80% of the frame's height or width. (The Khronos sample viewer, ``user_camera.js``
``fitViewToScene``, looks from the front, +Z, from the distance at which the larger of the bounding
box's X and Y extents spans the frame at the box's centre; this fits every vertex in perspective, from
the angle it looks from, with a margin.) The fit depends on the output's aspect ratio, so a command
refits once it knows the size (:func:`reframe`).

Angles: ``azimuth`` is degrees about +Y from +Z towards +X, ``elevation`` degrees above the XZ
plane; a camera at (azimuth, elevation) sits at ``target + distance * direction(azimuth, elevation)``.
"""

from __future__ import annotations

import math

import numpy as np

from ..limits import MAX_COORDINATE
from .camera import Camera, look_at_basis

THREE_QUARTER = (36.0, 22.0)  # azimuth, elevation of a model viewer's default view
BOARD_VIEW = (8.0, 6.0)  # a flat board: this far round from its face normal, and above it
FLAT = 0.12  # thinnest extent / longest extent below this (and the middle one not thin): a board
FILL = 0.8  # the share of the frame the model's projection fills, in its tighter direction
FOV = 40.0  # the framed camera's vertical field of view, degrees
ASPECT = 16.0 / 9.0  # until a command knows its output size
MAX_POINTS = 400_000  # vertices projected for a fit; beyond, the sub-meshes' boxes stand in


def direction(azimuth: float, elevation: float) -> np.ndarray:
    """Unit vector from the target towards the camera."""
    az, el = math.radians(azimuth), math.radians(elevation)
    return np.array([math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)])


def angles_of(vec) -> tuple[float, float]:
    """(azimuth, elevation) in degrees of a direction (the inverse of :func:`direction`)."""
    v = np.asarray(vec, dtype=np.float64)
    v = v / max(float(np.linalg.norm(v)), 1e-300)
    return math.degrees(math.atan2(v[0], v[2])), math.degrees(math.asin(max(-1.0, min(1.0, float(v[1])))))


def scene_points(scene, budget: int = MAX_POINTS) -> np.ndarray:
    """(N, 3) world-space points whose hull is the scene's: every vertex, or box corners where there are too many."""
    out = []
    for o in scene.objects:
        mats = np.asarray(o.transforms, dtype=np.float64).reshape(-1, 4, 4)
        subs = [sm.mesh for sm in o.model.submeshes if len(sm.mesh.positions)]
        if not subs or not len(mats):
            continue
        nverts = sum(len(m.positions) for m in subs)
        if len(mats) * nverts <= budget:
            local = np.concatenate([m.positions for m in subs]).astype(np.float64)
        elif len(mats) * 8 * len(subs) <= budget:
            local = np.concatenate([_corners(*m.aabb()) for m in subs])
        else:
            local = _corners(*o.model.aabb)
        out.append((local @ mats[:, :3, :3].transpose(0, 2, 1) + mats[:, None, :3, 3]).reshape(-1, 3))
    if not out:
        return np.zeros((1, 3))
    return np.concatenate(out)


def _corners(lo, hi) -> np.ndarray:
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def facing_normal(scene) -> np.ndarray:
    """The area-weighted sum of the scene's face normals (world space, each object's first instance)."""
    total = np.zeros(3)
    for o in scene.objects:
        m = np.asarray(o.transforms, dtype=np.float64).reshape(-1, 4, 4)[0]
        for sm in o.model.submeshes:
            p = sm.mesh.positions.astype(np.float64) @ m[:3, :3].T
            t = sm.mesh.indices.astype(np.int64)
            if not len(t):
                continue
            face = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
            total += face.sum(axis=0) * (1.0 if np.linalg.det(m[:3, :3]) >= 0 else -1.0)
    return total


def view_angles(scene) -> tuple[float, float]:
    """The model viewer's (azimuth, elevation) for a scene: three-quarter, or square on to a flat board's face."""
    lo, hi = scene.bounds()
    ext = np.asarray(hi, np.float64) - np.asarray(lo, np.float64)
    order = np.argsort(ext)
    thin, mid, long_ = (float(ext[i]) for i in order)
    if not (long_ > 0 and thin <= FLAT * long_ and mid >= 0.25 * long_):
        return THREE_QUARTER
    axis = int(order[0])
    side = 1.0 if facing_normal(scene)[axis] >= 0.0 else -1.0  # the side the faces point to (front when both)
    turn, lift = BOARD_VIEW
    if axis == 2:  # a board standing in XY: from +Z (or -Z)
        return (turn if side > 0 else 180.0 + turn), lift
    if axis == 0:  # a board standing in YZ: from +X (or -X)
        return (90.0 + turn if side > 0 else -90.0 + turn), lift
    return turn, (90.0 - 4.0 * lift if side > 0 else -(90.0 - 4.0 * lift))  # lying in XZ: from above (or below), nearly square on


def fit(points: np.ndarray, view_dir, fov_y: float, aspect: float, fill: float = FILL, target=None, up=(0.0, 1.0, 0.0)):
    """(target, distance) at which ``points`` seen along ``-view_dir`` fill ``fill`` of the frame, centred.

    Exact for the points given (each vertex's projection, not a bounding sphere's): the distance is the
    smallest at which every point projects inside the fill box; with ``target`` None the target is moved
    in the view plane until the projection is centred (a few passes), else it stays where it is given.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    d = np.asarray(view_dir, dtype=np.float64)
    d = d / np.linalg.norm(d)
    r, u, b = look_at_basis(d, np.zeros(3), up)
    ty = fill * math.tan(math.radians(fov_y) * 0.5)
    tx = ty * aspect
    lo, hi = p.min(axis=0), p.max(axis=0)
    c = (lo + hi) * 0.5 if target is None else np.asarray(target, dtype=np.float64)
    size = max(float(np.linalg.norm(hi - lo)), 1e-6)
    t = size
    for _ in range(1 if target is not None else 4):
        q = p - c
        x, y, w = q @ r, q @ u, q @ b
        t = max(float(np.max(w + np.maximum(np.abs(x) / tx, np.abs(y) / ty))), float(np.max(w)) + size * 1e-3, size * 1e-3)
        if target is not None:
            break
        depth = t - w
        sx, sy = x / depth, y / depth
        mx, my = 0.5 * (sx.max() + sx.min()), 0.5 * (sy.max() + sy.min())
        if abs(mx) < 1e-4 * tx and abs(my) < 1e-4 * ty:
            break
        c = c + (mx * r + my * u) * t
    return c, t


def camera_at(points: np.ndarray, target, distance: float, view_dir, fov_y: float, up=(0.0, 1.0, 0.0)) -> Camera:
    """The camera ``distance`` from ``target`` along ``view_dir``, its clip planes around ``points``."""
    d = np.asarray(view_dir, dtype=np.float64)
    d = d / np.linalg.norm(d)
    eye = np.asarray(target, dtype=np.float64) + d * distance
    depth = (np.asarray(points, dtype=np.float64).reshape(-1, 3) - eye) @ -d
    size = max(float(np.ptp(points, axis=0).max()), 1e-6)
    near = max(float(depth.min()) * 0.5, distance * 1e-3, size * 1e-4, 1e-6)
    far = max(float(depth.max()) * 1.5 + size * 0.1, near * 10.0, distance * 1.5)
    far = min(far, 2.0 * MAX_COORDINATE)
    return Camera(position=tuple(eye), target=tuple(np.asarray(target, dtype=np.float64)), up=tuple(up), fov_y=fov_y,
                  near=min(near, far * 0.5), far=far)


def frame_scene(scene, aspect: float = ASPECT, angles=None, fov_y: float = FOV, fill: float = FILL, target=None) -> Camera:
    """The model viewer's camera for ``scene``: :func:`view_angles` (or ``angles``), fitted to ``fill`` of the frame."""
    pts = scene_points(scene)
    az, el = view_angles(scene) if angles is None else angles
    d = direction(az, el)
    c, t = fit(pts, d, fov_y, aspect, fill, target)
    return camera_at(pts, c, t, d, fov_y)


def orbit(scene, azimuth: float, elevation: float, distance: float | None = None, target=None, fov_y: float = FOV,
          aspect: float = ASPECT) -> Camera:
    """A camera at (azimuth, elevation) round ``target`` (default: the centre of the bounds), ``distance`` away
    (default: the tight fit at that angle)."""
    pts = scene_points(scene)
    d = direction(azimuth, elevation)
    if target is None:
        lo, hi = scene.bounds()
        target = (np.asarray(lo, np.float64) + np.asarray(hi, np.float64)) * 0.5
    if distance is None:
        target, distance = fit(pts, d, fov_y, aspect, FILL, target)
    return camera_at(pts, target, distance, d, fov_y)


def reframe(scene, aspect: float) -> None:
    """Refit an automatically framed scene's camera (``scene.auto_camera``) for the output's aspect ratio."""
    if getattr(scene, "auto_camera", False) and scene.objects:
        cam = scene.camera
        scene.camera = frame_scene(scene, aspect, angles=angles_of(cam.eye - np.asarray(cam.target)) if cam else None,
                                   fov_y=cam.fov_y if cam else FOV)


class CameraRequest:
    """A camera asked for on the command line (``--camera``, ``--look-from``/``--look-at``/``--fov``, ``--orbit``),
    resolved against a scene once it is loaded (:meth:`apply`). Values are checked by the caller."""

    def __init__(self, name: str | None = None, look_from=None, look_at=None, fov: float | None = None, orbit=None):
        self.name, self.look_from, self.look_at, self.fov, self.orbit = name, look_from, look_at, fov, orbit

    def __repr__(self) -> str:
        return (f"CameraRequest(name={self.name!r}, look_from={self.look_from!r}, look_at={self.look_at!r}, fov={self.fov!r}, "
                f"orbit={self.orbit!r})")

    def camera(self, scene, aspect: float, what: str = "the scene") -> Camera:
        """The camera this request makes of ``scene`` for an output of ``aspect`` (width / height)."""
        from ..errors import SettingsError  # noqa: PLC0415  scene modules stay free of the settings at import

        if self.name is not None:
            cams = getattr(scene, "cameras", {}) or {}
            if self.name not in cams:
                have = f"its cameras: {', '.join(cams)}" if cams else "it has no cameras of its own"
                raise SettingsError(f"--camera {self.name}: no camera of that name in {what}; {have}")
            cam = cams[self.name]
            if self.fov is not None:
                cam = Camera(cam.position, cam.target, cam.up, self.fov, cam.near, cam.far)
            return cam
        base = scene.camera
        if base is None or getattr(scene, "auto_camera", False):
            base = frame_scene(scene, aspect, angles=angles_of(base.eye - np.asarray(base.target)) if base else None,
                               fov_y=self.fov if self.fov is not None else (base.fov_y if base else FOV))
        fov = self.fov if self.fov is not None else base.fov_y
        pts = scene_points(scene)
        if self.orbit is not None:
            az, el = self.orbit[0], self.orbit[1]
            dist = self.orbit[2] if len(self.orbit) > 2 else None
            return orbit(scene, az, el, dist, target=self.look_at, fov_y=fov, aspect=aspect)
        if self.look_from is not None or self.look_at is not None:
            eye = np.asarray(self.look_from if self.look_from is not None else base.position, dtype=np.float64)
            target = np.asarray(self.look_at if self.look_at is not None else base.target, dtype=np.float64)
            off = eye - target
            dist = float(np.linalg.norm(off))
            if dist < 1e-9 * max(1.0, float(np.abs(eye).max())):
                where = "--look-from and --look-at are" if self.look_from is not None and self.look_at is not None else \
                    ("--look-from is" if self.look_from is not None else "--look-at is")
                raise SettingsError(f"{where} the same point as the camera's target/position ({', '.join(f'{x:g}' for x in eye)}); "
                                    "the camera needs a direction to look in")
            up = (0.0, 1.0, 0.0)
            cam = camera_at(np.vstack([pts, eye[None]]), target, dist, off, fov, up)
            return Camera(tuple(eye), tuple(target), up, fov, min(cam.near, dist * 0.5), cam.far)
        return Camera(base.position, base.target, base.up, fov, base.near, base.far)  # --fov alone

    def apply(self, scene, aspect: float, what: str = "the scene") -> None:
        scene.camera = self.camera(scene, aspect, what)
        scene.auto_camera = False
