"""Shadow-map geometry in numpy: cascade splits, light-frustum fitting, texel snapping, cube faces.

Directional light, one map (``shadows.cascades = 1``): the light's ortho box
is fitted to the shadow casters' footprint in light space (the only place a
shadow can fall) and, in depth, to the casters and the receivers behind them.
It does not depend on the camera, so a static scene keeps its map from frame
to frame.

Directional light, cascades (2..4): the view frustum is cut at the
"practical split scheme" distances (Zhang et al. 2006, a blend of logarithmic
and linear splits by ``split_lambda``); each slice is enclosed in a sphere
whose radius does not change when the camera turns, and the ortho box around
it is snapped to whole texels in world light space, so shadows do not shimmer
when the camera moves. The box's near plane is pushed back to the casters'
bounds so casters outside the slice still cast into it.

All matrices are world-space, float64; the renderer multiplies them by the
camera-relative translation when it uploads them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scene.camera import Frustum, look_at_basis, orthographic


@dataclass
class Cascade:
    view_proj: np.ndarray  # world -> light clip (ortho, z in [0, 1])
    near: float  # view-space distance where the slice starts
    far: float  # ... and ends
    texel: float  # world size of one shadow-map texel
    depth_range: float  # world distance covered by depth 0..1

    def frustum(self) -> Frustum:
        return Frustum.from_matrix(self.view_proj)


def light_rotation(direction) -> np.ndarray:
    """World -> light view rotation (3x3) for a light travelling along ``direction``."""
    d = np.asarray(direction, dtype=np.float64)
    r, u, b = look_at_basis((0.0, 0.0, 0.0), d, (0.0, 1.0, 0.0))
    return np.array([r, u, b])


def practical_splits(near: float, far: float, count: int, lam: float) -> np.ndarray:
    """count+1 distances from near to far: lam * log split + (1 - lam) * uniform split."""
    i = np.arange(count + 1) / count
    log = near * (far / near) ** i
    uni = near + (far - near) * i
    s = lam * log + (1.0 - lam) * uni
    s[0], s[-1] = near, far
    return s


def frustum_slice_corners(camera, aspect: float, d0: float, d1: float) -> np.ndarray:
    """World-space corners (8,3) of the view frustum between view distances d0 and d1."""
    r, u, b = look_at_basis(camera.position, camera.target, camera.up)
    f = -b
    th = math.tan(math.radians(camera.fov_y) * 0.5)
    tw = th * aspect
    eye = camera.eye
    pts = []
    for d in (d0, d1):
        c = eye + f * d
        for sx in (-1, 1):
            for sy in (-1, 1):
                pts.append(c + r * (sx * tw * d) + u * (sy * th * d))
    return np.array(pts)


def _box_corners(lo, hi) -> np.ndarray:
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def caster_light_bounds(rot: np.ndarray, caster_boxes) -> tuple[np.ndarray, np.ndarray] | None:
    """(min, max) in light view space of the casters' world AABBs ((K,3) lo, (K,3) hi arrays)."""
    los, his = caster_boxes
    if len(los) == 0:
        return None
    # project each AABB exactly: centre +- |R| extents
    c = (los + his) * 0.5
    e = (his - los) * 0.5
    lc = c @ rot.T
    le = e @ np.abs(rot).T
    return (lc - le).min(axis=0), (lc + le).max(axis=0)


def fit_static(direction, caster_boxes, receiver_box, map_size: int) -> Cascade | None:
    """One camera-independent map over the casters' footprint (``cascades = 1``)."""
    rot = light_rotation(direction)
    cb = caster_light_bounds(rot, caster_boxes)
    if cb is None:
        return None
    lo, hi = cb
    rlo, rhi = caster_light_bounds(rot, (receiver_box[0][None], receiver_box[1][None]))
    pad = max(hi[0] - lo[0], hi[1] - lo[1]) * 2.0 / map_size + 1e-4  # one texel of margin for filtering
    x0, x1, y0, y1 = lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad
    # light looks down -z: larger z is nearer the light
    z_near = -(hi[2] + pad)
    z_far = -min(lo[2], rlo[2]) + pad
    return _cascade(rot, x0, x1, y0, y1, z_near, z_far, map_size, 0.0, math.inf)


def fit_cascades(direction, camera, aspect, caster_boxes, map_size: int, count: int, lam: float, max_distance: float) -> list:
    """Per-slice stable ortho fits (``cascades >= 2``)."""
    rot = light_rotation(direction)
    cb = caster_light_bounds(rot, caster_boxes)
    if cb is None:
        return []
    far = min(camera.far, max_distance)
    splits = practical_splits(camera.near, far, count, lam)
    out = []
    for i in range(count):
        corners = frustum_slice_corners(camera, aspect, splits[i], splits[i + 1])
        # bounding sphere of the slice: centre on the view axis, radius from the far corners;
        # it does not change when the camera rotates, which keeps texel density constant
        center = corners.mean(axis=0)
        radius = float(np.max(np.linalg.norm(corners - center, axis=1)))
        radius = math.ceil(radius * 16.0) / 16.0  # quantise so it does not flicker with float noise
        lc = rot @ center
        texel = 2.0 * radius / map_size
        # snap the centre to the texel grid in world light space (no shimmering)
        lc[0] = math.floor(lc[0] / texel) * texel
        lc[1] = math.floor(lc[1] / texel) * texel
        x0, x1 = lc[0] - radius, lc[0] + radius
        y0, y1 = lc[1] - radius, lc[1] + radius
        z_near = -max(cb[1][2], lc[2] + radius)  # pull the near plane back to the casters
        z_far = -(lc[2] - radius)
        out.append(_cascade(rot, x0, x1, y0, y1, z_near, z_far, map_size, splits[i], splits[i + 1]))
    return out


def _cascade(rot, x0, x1, y0, y1, z_near, z_far, map_size, d0, d1) -> Cascade:
    view = np.eye(4)
    view[:3, :3] = rot
    proj = orthographic(x0, x1, y0, y1, z_near, z_far)
    texel = max(x1 - x0, y1 - y0) / map_size
    return Cascade(proj @ view, d0, d1, texel, z_far - z_near)


# -- point and spot lights ---------------------------------------------------

# (forward, s axis, t axis) per cube face: a texel at (s, t) in [-1, 1] looks along
# forward + s * S + t * T; the same table as cube_direction() in common/envmap.wgsl.
CUBE_FACES = (
    ((1, 0, 0), (0, 0, -1), (0, -1, 0)),
    ((-1, 0, 0), (0, 0, 1), (0, -1, 0)),
    ((0, 1, 0), (1, 0, 0), (0, 0, 1)),
    ((0, -1, 0), (1, 0, 0), (0, 0, -1)),
    ((0, 0, 1), (1, 0, 0), (0, -1, 0)),
    ((0, 0, -1), (-1, 0, 0), (0, -1, 0)),
)


def _perspective_linear(near: float, far: float, tan_half: float) -> np.ndarray:
    """Perspective with clip z in [0, 1] (standard Z) and square aspect."""
    f = 1.0 / tan_half
    return np.array([[f, 0, 0, 0], [0, f, 0, 0], [0, 0, far / (near - far), near * far / (near - far)], [0, 0, -1, 0]], dtype=np.float64)


def cube_face_view_proj(position, face: int, near: float, far: float) -> np.ndarray:
    """World -> clip for one 90-degree cube face, matching the cube sampling convention.

    NDC x follows the face's s axis and NDC y its -t axis (texture row 0 is
    NDC +y). Three of these bases are mirrored, so shadow passes draw with
    no face culling.
    """
    F, S, T = (np.asarray(a, dtype=np.float64) for a in CUBE_FACES[face])
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = S, -T, -F
    view[:3, 3] = -view[:3, :3] @ np.asarray(position, dtype=np.float64)
    return _perspective_linear(near, far, 1.0) @ view


def spot_view_proj(position, direction, outer_angle_deg: float, near: float, far: float) -> np.ndarray:
    r, u, b = look_at_basis(position, np.asarray(position) + np.asarray(direction), (0.0, 1.0, 0.0))
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = r, u, b
    view[:3, 3] = -view[:3, :3] @ np.asarray(position, dtype=np.float64)
    half = math.radians(min(outer_angle_deg * 1.05 + 1.0, 89.0))
    return _perspective_linear(near, far, math.tan(half)) @ view


def with_origin(vp_world: np.ndarray, origin) -> np.ndarray:
    """The matrix for camera-relative positions: vp_world @ translate(origin)."""
    t = np.eye(4)
    t[:3, 3] = origin
    return vp_world @ t
