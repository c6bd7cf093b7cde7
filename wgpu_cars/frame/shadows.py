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

:func:`setup` decides, per frame and without a GPU, which lights get maps,
where the cascades go, and a content key per map part (the lights, the
casters' identities and transforms, the fitted matrices). The keys are what
the frame graph compares with what the persistent textures hold (its
History): an unchanged key means the shadow pass is culled as up to date.
"""

from __future__ import annotations

import hashlib
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..limits import MAX_CASCADES, MAX_POINT_SHADOWS, MAX_SPOT_SHADOWS  # noqa: F401  (re-exported for the passes)
from ..scene.camera import Frustum, look_at_basis, orthographic

LOCAL_NEAR = 0.02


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
    left, right, bottom, top = camera.tan_extents(aspect)  # symmetric, or a pinhole's off-centre frustum
    eye = camera.eye
    pts = []
    for d in (d0, d1):
        c = eye + f * d
        for sx in (left, right):
            for sy in (bottom, top):
                pts.append(c + r * (sx * d) + u * (sy * d))
    return np.array(pts)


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


# -- the per-frame setup ---------------------------------------------------------

UP_TO_DATE = "up to date: no light or shadow caster changed since the last render"


@dataclass
class ShadowSetup:
    """Which lights cast shadows this frame, their maps' geometry, and the content key of each map part."""

    enabled: bool
    reason: str  # why there are no shadow maps at all, when not enabled
    dir_light: object = None
    cascades: list = field(default_factory=list)
    points: list = field(default_factory=list)  # Light objects with a cube slot (index = slot)
    spots: list = field(default_factory=list)
    slots: dict = field(default_factory=dict)  # id(light) -> slot for the Light struct
    dir_key: object = None  # what the directional map must hold (all cascades together)
    point_keys: list = field(default_factory=list)  # per point-light slot
    spot_keys: list = field(default_factory=list)  # per spot-light slot

    @property
    def has_dir(self) -> bool:
        return self.dir_light is not None and bool(self.cascades)

    @property
    def cascaded(self) -> bool:
        return len(self.cascades) > 1


def _caster_signature(objects) -> str:
    """What the casters are: each one's model (upload-cache id) and transforms, in order.

    Content, not object identity: a scene posed at a time (``Scene.at``) is made of new objects each frame,
    and a part that did not move (a static part, an animation held at its end) keeps its key, so its maps
    are not drawn again; a part that moved changes its transforms, so they are; a skinned or morphed part that
    bends changes its joint matrices or weights (``deform.key()``), so they are too.
    """
    h = hashlib.sha1()
    for o in objects:
        if o.cast_shadows:
            h.update(f"{o.model.uid}:{o.model.version}:{o.transforms.shape}".encode())
            h.update(o.transforms.tobytes())
            if o.deform is not None:
                h.update(o.deform.key())
    return h.hexdigest()


def _light_key(light) -> tuple:
    return (light.kind, light.position, light.direction, light.range, light.outer_angle, light.cast_shadows)


def setup(scene, s, camera, aspect: float) -> ShadowSetup:
    """The shadow maps this frame needs (``s``: the resolved RenderSettings)."""
    sh = s.shadows
    casters = [o for o in scene.objects if o.cast_shadows]
    lights = [light for light in scene.lights if light.cast_shadows]
    if not sh.enabled:
        return ShadowSetup(False, "shadows.enabled=false")
    if not lights:
        return ShadowSetup(False, "no light casts shadows")
    if not casters:
        return ShadowSetup(False, "no object casts shadows")
    out = ShadowSetup(True, "")
    sig = _caster_signature(scene.objects)
    boxes = [o.world_aabbs() for o in casters]
    caster_boxes = (np.concatenate([b[0] for b in boxes]), np.concatenate([b[1] for b in boxes]))
    dirs = [light for light in lights if light.kind == "directional"]
    if len(dirs) > 1:
        warnings.warn(f"{len(dirs)} directional lights cast shadows; only the first ({dirs[0].name or 'unnamed'}) gets a shadow map",
                      stacklevel=3)
    if dirs:
        light = dirs[0]
        if sh.cascades == 1:
            c = fit_static(light.direction, caster_boxes, scene.bounds(), sh.map_size)
            cascades = [c] if c is not None else []
        else:
            cascades = fit_cascades(light.direction, camera, aspect, caster_boxes, sh.map_size, sh.cascades, sh.split_lambda,
                                    sh.max_distance)
        if cascades:
            out.dir_light, out.cascades = light, cascades
            out.slots[id(light)] = 0
            out.dir_key = (sig, _light_key(light), tuple(np.round(c.view_proj, 9).tobytes() for c in cascades))
    points = [light for light in lights if light.kind == "point"]
    spots = [light for light in lights if light.kind == "spot"]
    for kind, lst, cap in (("point", points, MAX_POINT_SHADOWS), ("spot", spots, MAX_SPOT_SHADOWS)):
        if len(lst) > cap:
            warnings.warn(f"{len(lst)} {kind} lights cast shadows; the first {cap} get shadow maps", stacklevel=3)
    out.points, out.spots = points[:MAX_POINT_SHADOWS], spots[:MAX_SPOT_SHADOWS]
    for slot, light in enumerate(out.points):
        out.slots[id(light)] = slot
        out.point_keys.append((sig, _light_key(light)))
    for slot, light in enumerate(out.spots):
        out.slots[id(light)] = slot
        out.spot_keys.append((sig, _light_key(light)))
    return out


@dataclass
class ShadowView:
    """One depth render: a cascade, a cube face or a spot map, into one layer of its texture.

    ``origin`` is the world point the depth pass renders relative to (float32 on the GPU): the centre of
    the cascade's box, or the light. It belongs to the map, not to the camera, so a cached map holds the
    same depths whichever camera position the frame that drew it had.
    """

    kind: str  # dir | point | spot
    layer: int
    view_proj: np.ndarray  # world
    light_pos: np.ndarray
    inv_range: float
    origin: np.ndarray


def _box_centre(view_proj: np.ndarray) -> np.ndarray:
    h = np.linalg.inv(view_proj) @ np.array([0.0, 0.0, 0.5, 1.0])
    return h[:3] / h[3]


def dir_views(sh: ShadowSetup) -> list:
    return [ShadowView("dir", i, c.view_proj, np.zeros(3), 0.0, _box_centre(c.view_proj)) for i, c in enumerate(sh.cascades)]


def point_views(sh: ShadowSetup, slot: int) -> list:
    light = sh.points[slot]
    pos = np.asarray(light.position, dtype=np.float64)
    return [ShadowView("point", 6 * slot + face, cube_face_view_proj(light.position, face, LOCAL_NEAR, light.range),
                       pos, 1.0 / light.range, pos) for face in range(6)]


def spot_view(sh: ShadowSetup, slot: int) -> ShadowView:
    light = sh.spots[slot]
    pos = np.asarray(light.position, dtype=np.float64)
    return ShadowView("spot", slot, spot_view_proj(light.position, light.direction, light.outer_angle, LOCAL_NEAR, light.range),
                      pos, 1.0 / light.range, pos)
