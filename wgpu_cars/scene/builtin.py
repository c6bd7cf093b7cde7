"""The built-in "Cars" scene, procedural, and the defaults for a bare model.

Everything here is generated from code (deterministic: fixed seeds, no
randomness outside them), so the scene needs no downloads and carries the
project's licence.

The scene, in world space (+Y up, metres): a two-lane road along X
(|z| < 5), its edges lined with traffic cones, street lamps on both sides;
five cartoon cars on a staggered starting grid near the origin, facing +X;
a cone slalom course on the near plaza (z > 10) and a cone skid pad on the
far plaza (z < -10), mostly outside the default view (frustum culling has
work to do). Lit by a low golden-hour sun (shadows), the procedural sky,
street-lamp point lights, neon underglow point lights and headlight spots,
each with a tight range so the per-tile light lists stay short.

A desert butte ring on the horizon gives it Radiator Springs' backdrop.

Budget (measured, see the tests): about 116k triangles in the whole scene
(95k in the default view), 2.9 local lights per 16x16 screen tile on average
at 1280x720; the textures are generated once per process (``proctex``
memoises them, about 0.4 s), the models on every ``cars_scene()`` call
(about 0.3 s).
"""

from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass, field

import numpy as np

from . import memo, proctex
from . import primitives as P
from .camera import Camera
from .environment import Environment, equirect_directions, procedural_sky
from .lights import Light
from .material import Clearcoat, Material, TextureRef, Transmission
from .mesh import MeshData, merge
from .model import Model, SubMesh
from .scene import Scene, transform

# Towards the sun: ahead of the cars (+X), behind the default camera's right shoulder, 25 degrees up
# (golden hour): the fronts are sunlit and the shadows reach back along the road.
SUN_DIRECTION = (0.79, 0.40, -0.34)
SUN_COLOR = (1.0, 0.86, 0.70)
SUN_INTENSITY = 6.0  # irradiance on a surface facing the sun; the (scaled) sky adds about 0.85 on the ground

ROAD_HALF_WIDTH = 5.0
ROAD_LENGTH = 640.0  # the ground reaches the buttes on the horizon
CONE_EDGE_OFFSET = ROAD_HALF_WIDTH + 0.35  # cones stand just off the painted edge
LAMP_OFFSET = ROAD_HALF_WIDTH + 1.4
LAMP_HEIGHT = 4.6


def sun_direction() -> np.ndarray:
    """Unit vector towards the sun (the sky's sun disc and the directional light share it)."""
    s = np.asarray(SUN_DIRECTION, dtype=np.float64)
    return s / np.linalg.norm(s)


SKY_SCALE = 0.6  # the procedural sky's radiance scale: a deeper sky, so the sun's light dominates (contrast)


@functools.lru_cache(maxsize=4)
def _sky(width: int) -> Environment:
    # a stronger Mie glow (turbidity) warms the sky around the low sun; the ground
    # below the horizon is asphalt-coloured, so reflections of it match the floor
    kw = {"sun_direction": tuple(sun_direction()), "sun_radiance": 600.0 / SKY_SCALE, "turbidity": 1.6, "ground": (0.06, 0.055, 0.05)}
    def build() -> dict:
        env = procedural_sky(width, **kw)
        return {"image": env.image * SKY_SCALE, "source": np.frombuffer(env.source.encode(), np.uint8).copy()}

    arrays = memo.cached(f"sky {width} {sorted(kw.items())!r} {SKY_SCALE!r}", build)
    source = bytes(arrays["source"]).decode()
    return Environment("equirect", source.replace("procedural-sky(", f"procedural-sky(scale={SKY_SCALE}, "), image=arrays["image"])


def default_environment(width: int = 512) -> Environment:
    """The procedural HDR sky, its sun disc where :data:`SUN_DIRECTION` points (cached per width)."""
    return _sky(int(width))


def sky_ambient(env: Environment) -> tuple:
    """A constant ambient radiance standing in for the sky's diffuse light (used while there is no IBL).

    The cosine-weighted irradiance the upper hemisphere gives an upward
    surface, over pi (a Lambertian surface of albedo a then reflects a x this),
    scaled by 0.75 for the average orientation and desaturated by a quarter.
    """
    img = env.image if env.kind == "equirect" else None
    if img is None:
        return (0.1, 0.1, 0.1)
    h, w = img.shape[:2]
    d = equirect_directions(h, w)
    theta = (np.arange(h) + 0.5) / h * math.pi
    d_omega = (math.pi / h) * (2 * math.pi / w) * np.sin(theta)[:, None]
    weight = np.clip(d[..., 1], 0.0, None) * d_omega
    e = (img.astype(np.float64) * weight[..., None]).reshape(-1, 3).sum(axis=0)
    amb = e / math.pi * 0.75
    lum = float(amb @ np.array([0.2126, 0.7152, 0.0722]))
    return tuple(float(x) for x in amb * 0.75 + lum * 0.25)


def default_lights() -> list:
    """The sun alone: a shadow-casting directional light from :data:`SUN_DIRECTION`."""
    return [Light("directional", color=SUN_COLOR, intensity=SUN_INTENSITY, direction=tuple(-sun_direction()), cast_shadows=True,
                  name="sun")]


def scene_for_model(model: Model) -> Scene:
    """A bare model: framed automatically, lit by the default sky and sun."""
    sc = Scene(name=model.name)
    sc.add(model.name, model)
    sc.lights = default_lights()
    sc.environment = default_environment()
    sc.ambient = sky_ambient(sc.environment)
    sc.camera = sc.frame_camera()
    return sc


# ---------------------------------------------------------------- materials


def _tex_material(name: str, maps: dict, tag: str, normal: bool = True, **kw) -> Material:
    """A material with albedo, (normal) and a packed ARM map (sampled once for all three channels).

    Texture names carry a digest of the maps' content: the GPU texture cache
    keys on name and shape, and two variants of one generator (a tyre tread
    for another wheel size) must not share an upload.
    """
    h = hashlib.blake2b(digest_size=6)
    for k in sorted(maps):
        h.update(maps[k].tobytes())
    tag = f"{tag}-{h.hexdigest()}"
    arm = TextureRef(f"proc:{tag}/arm", maps["arm"])
    textures = {
        "base_color": TextureRef(f"proc:{tag}/albedo", maps["albedo"]),
        "ao": arm,
        "roughness": TextureRef(arm.name, arm.image, 1),
        "metallic": TextureRef(arm.name, arm.image, 2),
    }
    if normal:
        textures["normal"] = TextureRef(f"proc:{tag}/normal", maps["normal"])
    kw.setdefault("base_color", (1.0, 1.0, 1.0, 1.0))
    return Material(name, roughness=kw.pop("roughness", 1.0), metallic=kw.pop("metallic", 1.0), textures=textures, **kw)


GLASS_TINT = (0.36, 0.40, 0.40)  # what the tinted windows let through of the cabin behind them (by colour)
PAINT_COAT = Clearcoat(1.0, 0.03)  # a glossy lacquer over every car's paint (KHR_materials_clearcoat)
# under the coat the pigment's own reflection is weaker and blurred (its interface with the lacquer, not with air):
# a lower specular level and at least this roughness, so the paint keeps its colour and the coat gives the gloss
PAINT_BASE_SPECULAR = 0.25
PAINT_BASE_ROUGHNESS = 0.38


def _glass() -> Material:
    # tinted glass (KHR_materials_transmission, _volume, _ior): the transparent pass refracts the cabin behind it
    # through 5 mm of slightly green glass; where it cannot (transparency.mode=dither, shadows, an OBJ export) it
    # falls back to a coverage of 1 - mean(tint), about 0.6
    return Material("glass", base_color=(*GLASS_TINT, 1.0), roughness=0.05, metallic=0.0,
                    transmission=Transmission(1.0, 1.5, thickness=0.005, attenuation_color=(0.82, 0.92, 0.88), attenuation_distance=0.02))


def _interior() -> Material:
    # the cabin behind the glass: a dark lining (it also keeps the car's shadow solid)
    # (a low specular level: a matte fabric, which would otherwise reflect the sky it cannot see)
    return Material("interior", base_color=(0.015, 0.015, 0.017, 1.0), roughness=0.9, specular=0.1)


def _inside(mesh: MeshData) -> MeshData:
    """The same surface seen from inside: winding reversed, normals flipped."""
    uv = mesh.uvs.astype(np.float64)
    uv[:, 1] = 1.0 - uv[:, 1]  # back to OBJ convention for build()
    return MeshData.build(mesh.positions, mesh.indices[:, ::-1].copy(), -mesh.normals, uv)


def _chrome() -> Material:
    return Material("chrome", base_color=(0.95, 0.93, 0.88, 1.0), roughness=0.08, metallic=1.0)


def _rubber() -> Material:
    return Material("rubber", base_color=(0.025, 0.025, 0.027, 1.0), roughness=0.88)


def _trim() -> Material:
    return Material("trim", base_color=(0.02, 0.02, 0.022, 1.0), roughness=0.45)


def _emissive(name: str, color, strength: float, base=(0.05, 0.05, 0.05)) -> Material:
    return Material(name, base_color=(*base, 1.0), emissive=tuple(color), emissive_strength=strength, roughness=0.3)


# ---------------------------------------------------------------- cars


@dataclass(frozen=True)
class CarSpec:
    """The few numbers that make a cartoon car (model space: +Z forward, +Y up, metres)."""

    name: str
    paint: tuple  # linear RGB
    neon: tuple  # underglow colour (linear RGB, full saturation)
    iris: tuple = (0.05, 0.22, 0.55)
    accent: tuple | None = None  # roof and pillars in a second colour (two-tone)
    metallic: float = 0.3
    roughness: float = 0.22
    length: float = 4.0
    width: float = 1.9
    wheel_radius: float = 0.36
    tyre_width: float = 0.28
    wheelbase: float = 2.45
    wheel_shift: float = 0.0  # z of the wheelbase centre
    sill: float = 0.26  # body bottom between the wheels
    hood: float = 0.80  # body top at the front wheels
    belt: float = 0.90  # body top under the cabin
    deck: float = 0.88  # body top at the rear
    nose: float = 5.0  # end-rounding exponents (larger: blunter)
    tail: float = 4.0
    section: float = 3.6  # cross-section squareness
    tumble: float = 0.10
    cabin: tuple = (-1.35, 0.35)  # z extent of the greenhouse
    roof: float = 1.36
    cabin_width: float = 0.84  # greenhouse half-width / body half-width
    windshield: float = 1.7  # greenhouse end exponents (small: raked glass)
    backlight: float = 2.2
    b_pillar: float | None = -0.45
    spoiler: bool = False
    tow_rig: bool = False
    beacon: bool = False
    bumpers: bool = False
    livery: dict = field(default_factory=dict)  # proctex.livery options; empty: plain paint
    eyes: bool = True


CARS = (
    CarSpec("racer", paint=(0.50, 0.015, 0.01), neon=(1.0, 0.12, 0.03), iris=(0.06, 0.26, 0.62), metallic=0.35,
            length=4.2, width=1.92, wheelbase=2.6, sill=0.24, hood=0.74, belt=0.84, deck=0.86, cabin=(-1.25, 0.25),
            roof=1.22, windshield=1.5, backlight=1.8, nose=4.0, spoiler=True, b_pillar=None,
            livery={"paint": (0.50, 0.015, 0.01), "stripe": (0.85, 0.62, 0.04), "star": (0.85, 0.62, 0.04)}),
    CarSpec("coupe", paint=(0.10, 0.32, 0.62), neon=(0.05, 0.55, 1.0), iris=(0.02, 0.35, 0.18), metallic=0.45, roughness=0.18,
            length=3.9, width=1.82, wheel_radius=0.34, wheelbase=2.35, hood=0.78, belt=0.86, deck=0.84, cabin=(-1.25, 0.3),
            roof=1.3, windshield=1.7, backlight=1.6, b_pillar=None, bumpers=True),
    CarSpec("tow", paint=(0.20, 0.07, 0.025), neon=(1.0, 0.55, 0.02), iris=(0.25, 0.12, 0.03), accent=(0.05, 0.20, 0.18),
            metallic=0.1, roughness=0.4, length=4.0, width=1.84, wheel_radius=0.40, tyre_width=0.30, wheelbase=2.6,
            sill=0.36, hood=0.96, belt=1.0, deck=0.98, nose=3.0, tail=6.0, section=4.5, tumble=0.05, cabin=(-0.2, 1.0),
            roof=1.78, cabin_width=0.86, windshield=2.4, backlight=6.0, b_pillar=None, tow_rig=True, beacon=True),
    CarSpec("van", paint=(0.16, 0.36, 0.08), neon=(0.2, 1.0, 0.15), iris=(0.30, 0.16, 0.04), accent=(0.75, 0.70, 0.58),
            metallic=0.05, roughness=0.4, length=4.0, width=1.86, wheel_radius=0.35, wheelbase=2.45, sill=0.30,
            hood=0.95, belt=0.98, deck=0.98, nose=2.6, tail=5.0, section=4.0, tumble=0.04, cabin=(-1.9, 1.55),
            roof=1.92, cabin_width=0.93, windshield=2.6, backlight=5.0, b_pillar=0.3, bumpers=True),
    CarSpec("lowrider", paint=(0.22, 0.03, 0.34), neon=(0.75, 0.1, 1.0), iris=(0.35, 0.05, 0.30), metallic=0.6, roughness=0.16,
            length=4.5, width=1.95, wheel_radius=0.32, tyre_width=0.24, wheelbase=2.8, sill=0.16, hood=0.66, belt=0.72,
            deck=0.72, nose=6.0, tail=6.0, section=4.5, tumble=0.08, cabin=(-1.1, 0.45), roof=1.14, windshield=1.9,
            backlight=2.0, b_pillar=-0.35, bumpers=True),
)


def _end_round(t: np.ndarray, p_front: float, p_rear: float) -> np.ndarray:
    """Superellipse fall-off towards the ends, t in [-1, 1]: 1 in the middle, 0 at |t| = 1."""
    p = np.where(t > 0, p_front, p_rear)
    return np.power(np.clip(1.0 - np.abs(t) ** p, 0.0, 1.0), 1.0 / p)


def _smoothstep(a, b, x):
    t = np.clip((np.asarray(x, dtype=np.float64) - a) / (b - a), 0.0, 1.0)
    return t * t * (3 - 2 * t)


class _CarShape:
    """The body and greenhouse lofts of one car, with the profile functions parts are placed by."""

    def __init__(self, s: CarSpec, detail: float = 1.0):
        self.s = s
        self.q = lambda n, lo=6: max(lo, int(round(n * detail)))  # a segment count at this level of detail
        half = s.length / 2
        self.wheel_z = (s.wheel_shift + s.wheelbase / 2, s.wheel_shift - s.wheelbase / 2)  # front, rear
        self.half_w = s.width / 2
        # stations: evenly spaced, denser towards the rounded ends, plus the arch edges
        base = np.sin(np.linspace(-math.pi / 2, math.pi / 2, self.q(42))) * half
        self.z = np.unique(np.round(base, 5))
        self.z[0], self.z[-1] = -half, half

    def top(self, z):
        s = self.s
        half = s.length / 2
        t = np.asarray(z) / half
        wf = self.wheel_z[0] / half
        y = s.belt + (s.hood - s.belt) * _smoothstep(0.1, wf, t) + (s.deck - s.belt) * _smoothstep(-0.1, -0.6, t)
        return y

    def bottom(self, z):
        s = self.s
        y = np.full_like(np.asarray(z, dtype=np.float64), s.sill)
        r = s.wheel_radius
        top = 2 * r + 0.05  # arch crown: clears the tyre
        rho = top - s.sill  # a circle through the crown, meeting the sill tangentially at its ends
        for wz in self.wheel_z:
            dz = np.asarray(z) - wz
            arch = s.sill + np.sqrt(np.clip(rho**2 - dz**2, 0.0, None))
            y = np.maximum(y, np.where(np.abs(dz) < rho, arch, s.sill))
        return np.minimum(y, self.top(z) - 0.08)

    def body(self) -> MeshData:
        s = self.s
        z = self.z
        t = z / (s.length / 2)
        f = _end_round(t, s.nose, s.tail)
        yt, yb = self.top(z), self.bottom(z)
        yc, hh = (yt + yb) / 2, (yt - yb) / 2
        # end rounding: the nose closes around a point at 45% of the height, not the middle
        anchor = s.sill + (s.hood - s.sill) * 0.45
        yc = anchor + (yc - anchor) * f
        hh = hh * f
        w = self.half_w * f * (1.0 + 0.035 * np.exp(-((z[:, None] - np.array(self.wheel_z)) / 0.45) ** 2).sum(axis=1))
        return P.superellipse_loft(z, w, yc - hh, yc + hh, s.section, s.tumble, segments=self.q(44, 16))

    def greenhouse_profile(self, v) -> np.ndarray:
        """Greenhouse height fraction along its length (v = 0 rear, 1 front)."""
        return _end_round(np.asarray(v) * 2.0 - 1.0, self.s.windshield, self.s.backlight)

    def greenhouse(self, coarse: bool = False) -> MeshData:
        """The cabin's loft; ``coarse``: every k-th station and every 4th segment of the same loft, so its
        vertices lie on the full one and, the loft being convex, its faces just inside it."""
        s = self.s
        z0, z1 = s.cabin
        v = np.linspace(0.0, 1.0, self.q(46, 12))
        segments = self.q(56, 16)
        if coarse:
            k = next((k for k in (4, 3, 2) if (len(v) - 1) % k == 0), 1)
            v = v[::k]
            segments = segments // 4 if segments % 4 == 0 else segments
        z = z0 + (z1 - z0) * v
        t = v * 2.0 - 1.0
        g = self.greenhouse_profile(v)
        base = self.top(z) - 0.12
        yt = base + (s.roof - base) * g
        w = self.half_w * s.cabin_width * (1.0 - 0.12 * np.abs(t) ** 3)
        return P.superellipse_loft(z, w, base, np.maximum(yt, base + 1e-4), 3.2, 0.22, segments=segments)


def _rod(a, b, radius: float, segments: int = 12) -> MeshData:
    """A capped cylinder from point ``a`` to point ``b``."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    d = b - a
    length = float(np.linalg.norm(d))
    m = _frame((a + b) / 2, d / length, up=(1.0, 0.0, 0.0)) @ transform(rotation=(90, 0, 0))  # cylinder +Y -> d
    return P.cylinder(radius, length, segments).transformed(m)


def _frame(position, normal, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """4x4 whose Z axis is ``normal`` and Y axis is ``up`` made perpendicular to it, at ``position``."""
    n = np.asarray(normal, dtype=np.float64)
    n /= np.linalg.norm(n)
    u = np.asarray(up, dtype=np.float64)
    u = u - n * (u @ n)
    if np.linalg.norm(u) < 1e-6:
        u = np.array([0.0, 0.0, 1.0]) - n * n[2]
    u /= np.linalg.norm(u)
    x = np.cross(u, n)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, u, n, position
    return m


def _surface_point(mesh: MeshData, x: float, y: float, facing: int):
    """The outermost vertex of ``mesh`` along +Z (``facing`` 1) or -Z (-1) near (x, y) in front view.

    A stand-in for a ray cast along Z: among the vertices that face that way
    and lie within a few centimetres of the (x, y) line (or the nearest ones,
    on a coarse mesh), the one furthest out wins.
    """
    p, n = mesh.positions.astype(np.float64), mesh.normals.astype(np.float64)
    ok = n[:, 2] * facing > 0.15
    d = np.hypot(p[:, 0] - x, p[:, 1] - y)
    d[~ok] = np.inf
    near = d <= max(0.06, float(d.min()) * 1.5)
    score = np.where(near, p[:, 2] * facing, -np.inf)
    i = int(np.argmax(score))
    return p[i], n[i]


def _glass_mask(gh: MeshData, shape: _CarShape) -> np.ndarray:
    """Which greenhouse faces are glass; the rest (roof, pillars) is paint.

    Decided in the loft's (u, v) parameter space, not by normals, so every
    boundary follows a grid line and stays straight: the roof spans the
    stations where the greenhouse is at least 85% of its full height and a
    band of u around the top; the windshield and rear window fill the ends
    between two pillars, the side windows the flanks (minus a B pillar).
    """
    s = shape.s
    tri_uv = gh.uvs[gh.indices.astype(np.int64)]
    uv = (tri_uv.min(axis=1) + tri_uv.max(axis=1)) * 0.5  # the grid cell's centre: both triangles of a quad agree
    u = uv[:, 0]
    u = np.where(u > 0.75, u - 1.0, u)  # -0.25..0.75, the upper half is 0..0.5
    v = 1.0 - uv[:, 1]  # back to the loft's v: 0 at the rear station, 1 at the front
    vz = np.linspace(0.0, 1.0, 400)
    g = shape.greenhouse_profile(vz)
    full = vz[g >= 0.85]
    v_rear, v_front = float(full.min()), float(full.max())
    du = np.abs(u - 0.25)  # 0 on top, 0.25 at the widest point of the section
    rail = 0.15  # the roof's edge: about 88% of the way out and 70% of the way up the section
    pillar = 0.045
    ends = (v > v_front) | (v < v_rear)
    roof = ~ends & (du < rail)
    pillars = ends & (du >= rail) & (du < rail + pillar)  # A and C pillars, meeting the roof's edge
    b = np.zeros(len(u), bool)
    if s.b_pillar is not None:
        vb = (s.b_pillar - s.cabin[0]) / (s.cabin[1] - s.cabin[0])
        b = ~ends & (np.abs(v - vb) < 0.022) & (du >= rail)
    return ~(roof | pillars | b)


def _covers(coarse: MeshData, fine: MeshData, fine_mask: np.ndarray) -> np.ndarray:
    """Faces of ``coarse`` whose (u, v) box holds the centre of any ``fine`` face in ``fine_mask`` (one loft, two grids)."""
    def uv_boxes(m):
        t = m.uvs[m.indices.astype(np.int64)]
        return t.min(axis=1), t.max(axis=1)

    lo, hi = uv_boxes(coarse)
    flo, fhi = uv_boxes(fine)
    c = ((flo + fhi) * 0.5)[fine_mask]
    inside = (c[None, :, :] >= lo[:, None, :]) & (c[None, :, :] <= hi[:, None, :])
    return np.all(inside, axis=2).any(axis=1)


# Levels of detail for a car: (max pixels of the render height its bounding sphere spans, detail). The built-in
# scene uses none: (360, 0.5) and (150, 0.3) halve the default view's triangles (96.9k -> 49.5k) but move FLIP
# against the reference from 0.0673 to 0.0751 (bench --quick's 640x360, defaults; coarser lofts, window outlines and
# eyes), and 0.0719 with the glass and the face kept whole (docs/performance.md, "The floor"); ``car_model(...,
# lods=...)`` builds them for a scene that wants them.
CAR_LODS: tuple = ()


def car_model(spec: CarSpec, detail: float = 1.0, lods=CAR_LODS) -> Model:
    """One cartoon car built from lofts and lathes; one sub-mesh per material.

    ``detail`` scales every segment count (1: about 16k triangles; the OBJ
    export uses less, to keep the asset small). ``lods``: (max pixels, detail)
    of its coarser levels (Model.lods), the same materials on fewer triangles.
    """
    levels = _car_geometry(spec, (detail,) + tuple(detail * d for _, d in lods))
    parts, tread_band = levels[0]
    materials = _car_materials(spec, tread_band)
    subs, mats = [], []
    for key, mesh in parts.items():
        subs.append(SubMesh(key, mesh, len(mats)))
        mats.append(materials[key])
    model = Model(spec.name, subs, mats)
    if lods:
        model.lods = [(px, Model(f"{spec.name}@{d:g}", [SubMesh(k, coarse[k], i) for i, k in enumerate(parts)], mats))
                      for (px, d), (coarse, _) in zip(lods, levels[1:])]
    return model


def _car_geometry(spec: CarSpec, details: tuple) -> list:
    """Per detail, one car's merged mesh per material key and its tyre's tread band, through the scene's disk cache
    (scene/memo.py: one entry per car, keyed by the code that makes it, the spec and the details)."""

    def build() -> dict:
        out = {}
        for i, d in enumerate(details):
            parts, tyre = _car_parts(spec, d)
            out[f"{i}.tread_band"] = np.asarray(_tread_band(tyre), np.float64)
            out.update(memo.pack_meshes({k: merge(m) for k, m in parts.items() if m}, f"{i}."))
        return out

    arrays = memo.cached(f"car {details!r} {spec!r}", build)
    return [(memo.unpack_meshes(arrays, f"{i}."), tuple(float(v) for v in arrays[f"{i}.tread_band"])) for i in range(len(details))]


def _car_parts(spec: CarSpec, detail: float) -> tuple[dict, MeshData]:
    """The meshes of one car per material key at ``detail``, and its tyre (the tread texture's band)."""
    s = spec
    shape = _CarShape(s, detail)
    q = shape.q
    body = shape.body()
    gh = shape.greenhouse()
    glass_faces = _glass_mask(gh, shape)
    parts: dict[str, list] = {k: [] for k in ("paint", "accent", "glass", "interior", "chrome", "rubber", "trim", "eye", "iris", "pupil",
                                             "headlight", "taillight", "neon", "beacon")}
    parts["paint"].append(body)
    parts["glass"].append(P.face_subset(gh, glass_faces))
    # what the windows show: the far side's lining, the glass seen from inside, on a coarse copy of the cabin's
    # loft (a full copy added 17% to the scene's triangles) that covers every glass face
    cgh = shape.greenhouse(coarse=True)
    parts["interior"].append(_inside(P.face_subset(cgh, _covers(cgh, gh, glass_faces))))
    parts["accent" if s.accent else "paint"].append(P.face_subset(gh, ~glass_faces))

    # wheels: tyre + dished chrome rim, outer face flush with the body side
    r, tw = s.wheel_radius, s.tyre_width
    track = shape.half_w - tw / 2 + 0.03
    tyre = P.tyre(r, tw, r * 0.64, corner=tw * 0.3, segments=q(26, 12), corner_steps=2)
    rim = P.wheel_rim(r * 0.64, tw * 0.8, hub=r * 0.2, segments=q(26, 12))
    for wz in shape.wheel_z:
        for side in (-1, 1):
            m = transform((side * track, r, wz), (0, 0, -90 * side))  # the rim face (+Y) turns to face outwards
            parts["rubber"].append(tyre.transformed(m))
            parts["chrome"].append(rim.transformed(transform((side * (track + 0.01), r, wz), (0, 0, -90 * side))))

    # face: windshield eyes, grille mouth, headlights and tail lights
    if s.eyes:
        glass = parts["glass"][0]
        eye_y = s.roof - (s.roof - shape.top(s.cabin[1])) * 0.5
        ex = shape.half_w * s.cabin_width * 0.42
        size = min(0.24, (s.roof - shape.top(s.cabin[1])) * 0.42)
        for side in (-1, 1):
            p, n = _surface_point(glass, side * ex, eye_y, 1)
            f = _frame(p, n)
            parts["eye"].append(P.ellipsoid((size * 0.95, size, 0.025), q(20), q(10, 4)).transformed(f))
            look = f @ transform((-side * size * 0.12, -size * 0.1, 0.018))
            parts["iris"].append(P.ellipsoid((size * 0.5, size * 0.56, 0.02), q(16), q(8, 4)).transformed(look))
            parts["pupil"].append(P.ellipsoid((size * 0.25, size * 0.28, 0.02), q(12), q(6, 4)).transformed(look @ transform((0, 0, 0.01))))
    nose_y = s.sill + (s.hood - s.sill) * 0.42
    p, n = _surface_point(body, 0.0, nose_y, 1)
    parts["trim"].append(P.ellipsoid((shape.half_w * 0.5, 0.07, 0.03), q(24), q(8, 4))
                         .transformed(_frame(p, n) @ transform((0, 0, -0.006))))
    for side in (-1, 1):
        p, n = _surface_point(body, side * shape.half_w * 0.62, s.hood - 0.1, 1)
        parts["headlight"].append(P.ellipsoid((0.13, 0.08, 0.03), q(16), q(8, 4)).transformed(_frame(p, n)))
        p, n = _surface_point(body, side * shape.half_w * 0.68, s.deck - 0.12, -1)
        parts["taillight"].append(P.ellipsoid((0.12, 0.06, 0.025), q(14), q(6, 4)).transformed(_frame(p, n, up=(0, 1, 0))))
        # neon tube under the sill, between the arches
        z0, z1 = shape.wheel_z[1] + r * 1.3, shape.wheel_z[0] - r * 1.3
        tube = P.capsule(0.025, z1 - z0, 10, 3).transformed(transform((side * (shape.half_w - 0.14), s.sill - 0.02, (z0 + z1) / 2),
                                                                      (90, 0, 0)))
        parts["neon"].append(tube)

    if s.bumpers:
        for facing in (1, -1):
            p, n = _surface_point(body, 0.0, s.sill + 0.08, facing)
            bar = P.capsule(0.045, shape.half_w * 1.55, 14, 3).transformed(transform((0, p[1], p[2] + facing * 0.02), (0, 0, 90)))
            parts["chrome"].append(bar)
    if s.spoiler:
        zr = -s.length / 2 + 0.32
        y = s.deck + 0.28
        wing = P.superellipse_loft(np.linspace(-shape.half_w * 0.92, shape.half_w * 0.92, 12), 0.17, -0.03, 0.03, 2.6, 0.0, 16)
        wing = wing.transformed(transform((0, y, zr), (0, 90, -4)))
        parts["paint"].append(wing)
        for side in (-1, 1):
            parts["trim"].append(P.box((0.04, 0.3, 0.14)).transformed(transform((side * shape.half_w * 0.55, y - 0.15, zr + 0.02))))
    if s.tow_rig:
        zr = -s.length / 2 + 0.55
        y0 = s.deck
        base, tip = np.array([0.0, y0 + 0.35, zr + 0.15]), np.array([0.0, y0 + 0.95, -s.length / 2 - 0.12])
        parts["trim"].append(_rod((0.0, y0 - 0.1, zr + 0.15), base + [0, 0.08, 0], 0.07))
        parts["chrome"].append(_rod(base, tip, 0.04))
        parts["trim"].append(_rod(tip, tip - [0, 0.42, 0], 0.008, 6))
        parts["chrome"].append(P.torus(0.08, 0.022, 16, 8).transformed(transform(tuple(tip - [0, 0.5, 0]), (0, 0, 90))))
    if s.beacon:
        zc = (s.cabin[0] + s.cabin[1]) / 2
        parts["trim"].append(P.box((0.9, 0.05, 0.2)).transformed(transform((0, s.roof - 0.01, zc))))
        for side in (-1, 1):
            parts["beacon"].append(P.capsule(0.06, 0.26, 12, 3).transformed(transform((side * 0.28, s.roof + 0.06, zc), (0, 0, 90))))

    return parts, tyre


def _car_materials(spec: CarSpec, tread_band: tuple) -> dict:
    s = spec
    if s.livery:
        perimeter = 2 * (s.width + (s.belt - s.sill))  # around the body's mid section
        livery = {"roughness": PAINT_BASE_ROUGHNESS, **_hashable(s.livery)}  # the pigment under the coat (PAINT_BASE_*)
        maps = proctex.livery(aspect=perimeter / s.length, roundel_v=0.5 + s.wheel_shift / s.length, **livery)
        paint = _tex_material(f"{s.name}_paint", maps, f"livery/{s.name}", clearcoat=PAINT_COAT, specular=PAINT_BASE_SPECULAR)
    else:
        paint = Material(f"{s.name}_paint", base_color=(*s.paint, 1.0), roughness=max(s.roughness, PAINT_BASE_ROUGHNESS),
                         metallic=s.metallic, specular=PAINT_BASE_SPECULAR, clearcoat=PAINT_COAT)
    materials = {
        "paint": paint,
        "accent": Material(f"{s.name}_accent", base_color=(*(s.accent or s.paint), 1.0), roughness=max(0.35, PAINT_BASE_ROUGHNESS),
                           metallic=0.1, specular=PAINT_BASE_SPECULAR, clearcoat=PAINT_COAT),
        "glass": _glass(),
        "interior": _interior(),
        "chrome": _chrome(),
        "rubber": _tex_material("rubber", proctex.tread(tread_v=tread_band), "tread", normal_scale=1.0) if s.livery else _rubber(),
        "trim": _trim(),
        "eye": Material("eye_white", base_color=(0.82, 0.82, 0.80, 1.0), roughness=0.25),
        "iris": Material(f"{s.name}_iris", base_color=(*s.iris, 1.0), roughness=0.2),
        "pupil": Material("pupil", base_color=(0.004, 0.004, 0.004, 1.0), roughness=0.1),
        "headlight": _headlight_material(),
        "taillight": _emissive("taillight", (1.0, 0.04, 0.02), 8.0, base=(0.35, 0.01, 0.01)),
        "neon": _emissive(f"{s.name}_neon", s.neon, 14.0),
        "beacon": _emissive("beacon", (1.0, 0.45, 0.02), 12.0, base=(0.6, 0.3, 0.02)),
    }
    return materials


def _tread_band(tyre: MeshData) -> tuple:
    """The (v0, v1) range of the tyre lathe's UVs that lies on the tread (outermost radius)."""
    r = np.hypot(tyre.positions[:, 0], tyre.positions[:, 2])
    v = 1.0 - tyre.uvs[:, 1]
    on = r > r.max() - 1e-4
    return (round(float(v[on].min()), 4), round(float(v[on].max()), 4))


def _headlight_material() -> Material:
    maps = proctex.lens()
    m = _emissive("headlight", (1.0, 0.92, 0.78), 10.0, base=(1.0, 1.0, 1.0))
    m.textures = {"base_color": TextureRef("proc:lens/albedo", maps["albedo"]),
                  "emissive": TextureRef("proc:lens/emissive", maps["emissive"])}
    return m


def _hashable(d: dict) -> dict:
    return {k: tuple(v) if isinstance(v, (list, tuple)) else v for k, v in d.items()}


# ---------------------------------------------------------------- props


CONE_BANDS = ((0.30, 0.40), (0.47, 0.53))  # heights of the white reflective bands (m)


# the cones' levels of detail: (max pixels, shell segments); a cone 20 m away spans about 50 px at 1280x720. FLIP
# against the reference: 0.06728 -> 0.06689 (defaults), 0.06556 -> 0.06530 (high) at 640x360 (the coarse shells alias
# a little less than the full ones against the supersampled reference)
CONE_LODS = ((60.0, 8), (24.0, 5))


def cone_model(segments: int = 16, lods=CONE_LODS) -> Model:
    """A 70 cm traffic cone: a black square base and an orange shell with two white bands (2 sub-meshes).

    The shell is one lathe span plus a tip cap (about 50 triangles): the
    bands are painted by a small texture along the profile (its v
    coordinate), not cut into the geometry, so 10,000 instances stay cheap.
    ``lods``: (max pixels, shell segments) of its coarser levels (Model.lods), the same materials.
    """
    shell, v_of = _cone_shell(segments)
    base_h = 0.035
    maps = proctex.cone_bands(tuple((v_of(a), v_of(b)) for a, b in CONE_BANDS))
    foot = P.box((0.38, base_h, 0.38)).transformed(transform((0, base_h / 2, 0)))
    mats = [
        _tex_material("cone_shell", maps, "cone", normal=False),
        Material("cone_base", base_color=(0.03, 0.03, 0.03, 1.0), roughness=0.85),
    ]
    model = Model("cone", [SubMesh("shell", shell, 0), SubMesh("base", foot, 1)], mats)
    if lods:
        model.lods = [(px, Model(f"cone@{n}", [SubMesh("shell", _cone_shell(n)[0], 0), SubMesh("base", foot, 1)], mats)) for px, n in lods]
    return model


def _cone_shell(segments: int):
    """The cone's shell lathe at ``segments``, and the v coordinate of a height along its profile."""
    base_h, height, r0, r1 = 0.035, 0.70, 0.16, 0.028
    slope = math.atan2(r0 - r1, height - base_h)
    side = (math.cos(slope), math.sin(slope))
    prof = [(r0, base_h), (r1, height), (r1, height), (0.0, height + 0.008)]
    shell = P.lathe(prof, segments, normals=[side, side, (0.0, 1.0), (0.0, 1.0)])
    lengths = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(np.asarray(prof), axis=0), axis=1))])
    slant = lengths[1]
    v_of = lambda y: (y - base_h) / (height - base_h) * slant / lengths[-1]  # noqa: E731 - lathe v along the profile
    return shell, v_of


def lamp_post_model() -> Model:
    """A street lamp: base, pole, an arm over the road (+X) and a head with an emissive lens underneath."""
    h, reach = LAMP_HEIGHT, 1.5
    metal = [
        P.cylinder(0.16, 0.5, 12).transformed(transform((0, 0.25, 0))),
        P.cylinder(0.07, h, 12, caps=False).transformed(transform((0, h / 2, 0))),
        P.capsule(0.045, reach, 10, 2).transformed(transform((reach / 2 - 0.05, h - 0.05, 0), (0, 0, 90))),
        P.superellipse_loft(np.linspace(-0.28, 0.28, 10), 0.16, -0.07, 0.09, 3.0, 0.35, 16)
        .transformed(transform((reach, h - 0.08, 0), (0, 90, 0))),
    ]
    lens = P.box((0.48, 0.02, 0.24)).transformed(transform((reach, h - 0.155, 0)))
    mats = [
        Material("lamp_metal", base_color=(0.10, 0.11, 0.12, 1.0), roughness=0.4, metallic=0.6),
        _emissive("lamp_lens", (1.0, 0.80, 0.52), 16.0, base=(0.9, 0.85, 0.75)),
    ]
    return Model("lamp_post", [SubMesh("post", merge(metal), 0), SubMesh("lens", lens, 1)], mats)


def butte_model() -> Model:
    """A desert butte for the horizon (Radiator Springs country): a flared foot, steep banded sides, a flat top.

    Unit size (1 m tall, about 1 m across); instances scale it up to tens of
    metres. One loft along +Y, coloured by a strata texture along its height.
    """
    h = np.linspace(0.0, 1.0, 13)
    w = 0.5 * (1.0 - 0.18 * h) * (1.0 + 0.9 * np.clip(1.0 - h / 0.3, 0.0, None) ** 2)  # talus flare at the foot
    z = np.concatenate([h, [1.004]])  # a last station of zero width closes a flat top
    w = np.concatenate([w, [0.0]])
    rock = P.superellipse_loft(z, w, -w, w, 2.6, 0.0, segments=18).transformed(transform(rotation=(-90, 0, 0)))
    return Model.single("butte", rock, _tex_material("sandstone", proctex.strata(), "strata", normal=False))


def ground_models() -> tuple[Model, Model]:
    """(road strip with markings, asphalt lot on both sides), both with albedo, normal and ARM maps."""
    rd = proctex.road(512, length_m=10.0, width_m=2 * ROAD_HALF_WIDTH)
    road = Model.single("road", P.plane((ROAD_LENGTH, 2 * ROAD_HALF_WIDTH), (8, 1), (ROAD_LENGTH / 10.0, 1.0)),
                        _tex_material("road_asphalt", rd, "road", normal_scale=1.0))
    lot = proctex.asphalt(512, tile_m=6.0)
    side = ROAD_LENGTH / 2 - ROAD_HALF_WIDTH
    halves = [P.plane((ROAD_LENGTH, side), (8, 4), (ROAD_LENGTH / 6.0, side / 6.0))
              .transformed(transform((0, 0, sign * (ROAD_HALF_WIDTH + side / 2))))
              for sign in (-1, 1)]
    ground = Model.single("lot", merge(halves), _tex_material("lot_asphalt", lot, "lot"))
    return road, ground


# ---------------------------------------------------------------- layout


def _cone_positions(count: int) -> np.ndarray:
    """(count, 3) cone feet: road edges, a slalom course, a skid pad, then parking-lot rows."""
    rows = []
    xs = np.arange(-60.0, 60.0 + 1e-9, 2.0)
    for zs in (-CONE_EDGE_OFFSET, CONE_EDGE_OFFSET):  # lining both road edges
        rows.append(np.stack([xs, np.zeros_like(xs), np.full_like(xs, zs)], 1))
    for k, z in enumerate((12.0, 16.0, 20.0, 24.0)):  # slalom lines on the near plaza, staggered
        x = np.arange(-36.0, 36.0 + 1e-9, 4.5) + (k % 2) * 2.25
        rows.append(np.stack([x, np.zeros_like(x), np.full_like(x, z)], 1))
    for radius, n in ((12.0, 48), (7.5, 30)):  # skid pad rings on the far plaza
        a = np.linspace(0, 2 * math.pi, n, endpoint=False)
        rows.append(np.stack([-24 + radius * np.cos(a), np.zeros(n), -24 + radius * np.sin(a)], 1))
    pts = np.concatenate(rows)
    if count > len(pts):  # more requested: fill parking-lot rows on the far plaza, 1.5 m apart
        extra = count - len(pts)
        side = int(math.ceil(math.sqrt(extra)))
        gx, gz = np.meshgrid(np.arange(side) * 1.5, np.arange(side) * 1.5)
        grid = np.stack([gx.ravel() + 8.0, np.zeros(side * side), -gz.ravel() - 12.0], 1)[:extra]
        pts = np.concatenate([pts, grid])
    return pts[:count]


def cone_transforms(count: int = 320, seed: int = 7) -> np.ndarray:
    """(count, 4, 4) cone instances: positions from the layout, a seeded random yaw each."""
    pos = _cone_positions(count)
    rng = np.random.default_rng(seed)
    yaw = np.radians(rng.uniform(0.0, 90.0, len(pos)))
    m = np.zeros((len(pos), 4, 4))
    m[:, 0, 0] = m[:, 2, 2] = np.cos(yaw)
    m[:, 0, 2] = np.sin(yaw)
    m[:, 2, 0] = -np.sin(yaw)
    m[:, 1, 1] = m[:, 3, 3] = 1.0
    m[:, :3, 3] = pos
    return m


GRID = (  # (car, x, z, yaw degrees, headlight spot): a staggered starting grid facing +X
    ("racer", 3.0, 2.45, 0.0, True),
    ("coupe", -1.4, -2.45, -3.0, True),
    ("tow", -5.8, 2.45, 2.0, True),
    ("van", -10.2, -2.45, 0.0, False),  # the back row's headlights only glow: their spots would
    ("lowrider", -14.8, 2.45, -2.0, False),  # lengthen the per-tile light lists for little effect
)


BUTTES = (  # (azimuth degrees from +X towards +Z, distance, height, width, depth): a horizon ring, most behind the cars
    (180, 250, 20, 60, 40), (194, 275, 27, 90, 50), (207, 240, 14, 45, 35), (222, 280, 24, 70, 60), (240, 255, 17, 55, 45),
    (258, 285, 30, 80, 50), (150, 265, 16, 70, 40), (165, 280, 22, 50, 45), (120, 275, 18, 90, 60), (300, 265, 21, 60, 50),
    (20, 275, 24, 70, 60), (70, 270, 16, 60, 40),
)


def _butte_transforms() -> np.ndarray:
    out = []
    for az, dist, h, w, d in BUTTES:
        a = math.radians(az)
        out.append(transform((dist * math.cos(a), 0.0, dist * math.sin(a)), (0.0, -az + 90.0, 0.0), (w, h * 0.85, d)))
    return np.array(out)


def _lamp_positions() -> list:
    """(x, z, yaw): lamps every 20 m on the far side, about every 20 m on the near side, arms over the road.

    The near side skips the stretch just in front of the default camera, where
    a post would stand in front of the cars and its light cover most tiles.
    """
    out = [(float(x), -LAMP_OFFSET, -90.0) for x in np.arange(-70.0, 70.0 + 1e-9, 20.0)]
    out += [(float(x), LAMP_OFFSET, 90.0) for x in (-70.0, -50.0, -30.0, -12.0, 24.0, 44.0, 64.0)]
    return out


def cars_scene(cone_count: int = 320, headlights: bool = True) -> Scene:
    """The built-in scene: five cars on a starting grid, a road lined with cones, street lamps, sky and sun."""
    sc = Scene(name="cars")
    road, lot = ground_models()
    sc.add("road", road, cast_shadows=False)
    sc.add("lot", lot, cast_shadows=False)
    specs = {s.name: s for s in CARS}
    sc.lights = default_lights()
    for name, x, z, yaw, spot in GRID:
        spec = specs[name]
        m = transform((x, 0.0, z), (0.0, 90.0 + yaw, 0.0))  # model +Z (forward) -> world +X
        sc.add(name, car_model(spec), m)
        # underglow: a low, short-range light in the neon colour pools on the road under the car
        sc.lights.append(Light("point", color=spec.neon, intensity=2.0, position=tuple((m @ [0, 0.12, 0, 1])[:3]), range=2.1,
                               name=f"{name}_underglow"))
        if headlights and spot:
            nose = m @ [0.0, spec.hood - 0.12, spec.length / 2 + 0.05, 1.0]
            ahead = m[:3, :3] @ np.array([0.0, -0.3, 1.0])
            sc.lights.append(Light("spot", color=(1.0, 0.92, 0.8), intensity=14.0, position=tuple(nose[:3]), direction=tuple(ahead),
                                   range=3.4, inner_angle=16.0, outer_angle=30.0, name=f"{name}_headlights"))
    sc.add("cones", cone_model(), cone_transforms(cone_count))
    lamps = _lamp_positions()
    sc.add("lamps", lamp_post_model(), np.array([transform((x, 0, z), (0, yaw, 0)) for x, z, yaw in lamps]))
    for x, z, yaw in lamps:
        head = transform((x, 0, z), (0, yaw, 0)) @ [1.5, LAMP_HEIGHT - 0.3, 0.0, 1.0]
        sc.lights.append(Light("point", color=(1.0, 0.78, 0.5), intensity=40.0, position=tuple(head[:3]), range=5.0, name="street_lamp"))
    sc.add("buttes", butte_model(), _butte_transforms(), cast_shadows=False)  # scenery: no shadow map area for it
    sc.environment = default_environment()
    sc.ambient = sky_ambient(sc.environment)
    sc.camera = Camera(position=(15.0, 3.4, 11.0), target=(-4.6, 0.45, -0.6), fov_y=30.0, near=0.1, far=450.0)
    return sc


def scene_triangles(sc: Scene) -> int:
    """Triangles in the whole scene, every instance counted (the draw submits at most this)."""
    return int(sum(o.model.triangle_count * len(o.transforms) for o in sc.objects))


def export_hero(folder, detail: float = 0.5):
    """Write the hero car (the racer, at reduced detail) as OBJ + MTL + 256x256 PNGs; returns the OBJ path.

    This made ``assets/models/racer/``: ``python -c "from wgpu_cars.scene.builtin import export_hero;
    export_hero('assets/models/racer')"``.
    """
    from .obj_export import export_obj  # noqa: PLC0415  (start-up: imageio only when exporting)

    return export_obj(car_model(CARS[0], detail=detail, lods=()), folder, name=CARS[0].name)
