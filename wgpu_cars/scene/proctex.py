"""Procedural PBR textures for the built-in scene, in vectorised numpy.

Everything is tileable (noise lattices wrap around) and deterministic (a
seeded ``numpy.random.Generator`` per texture). Results are memoised per
argument set, and the arrays are made read-only, because the same images are
shared by every ``cars_scene()`` call and, on the GPU, by the texture cache
(keyed by name and shape).

Conventions, as the loaders produce them:

* albedo: sRGB-encoded uint8 RGB;
* normal: tangent space, OpenGL convention (green = +v, towards the top of
  the image), as :func:`wgpu_cars.scene.material.height_to_normal` makes;
* ARM: packed uint8, R = ambient occlusion, G = roughness, B = metallic.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from . import memo
from .color import linear_to_srgb

# ---------------------------------------------------------------- building blocks


def value_noise(size: int, cells: int, rng: np.random.Generator) -> np.ndarray:
    """(size, size) float32 in [0, 1]: a ``cells`` x ``cells`` random lattice, smoothly interpolated, wrapping."""
    cells = max(1, int(cells))
    lattice = rng.random((cells, cells), dtype=np.float32)
    x = (np.arange(size, dtype=np.float32) + 0.5) * (cells / size)
    i0 = np.floor(x).astype(np.int64)
    f = x - i0
    f = f * f * f * (f * (f * 6 - 15) + 10)  # quintic fade (Perlin 2002, "Improving Noise")
    i0 %= cells
    i1 = (i0 + 1) % cells
    rows0, rows1 = lattice[i0], lattice[i1]  # (size, cells): rows interpolated first
    top = rows0[:, i0] * (1 - f)[None, :] + rows0[:, i1] * f[None, :]
    bot = rows1[:, i0] * (1 - f)[None, :] + rows1[:, i1] * f[None, :]
    return top * (1 - f)[:, None] + bot * f[:, None]


def fbm(size: int, cells: int, octaves: int, rng: np.random.Generator, gain: float = 0.5) -> np.ndarray:
    """Fractal sum of :func:`value_noise` octaves (lattice doubling each time), normalised to [0, 1]."""
    out = np.zeros((size, size), np.float32)
    amp, total = 1.0, 0.0
    for k in range(octaves):
        c = min(cells * 2**k, size)
        out += amp * value_noise(size, c, rng)
        total += amp
        amp *= gain
    return out / total


def worley(size: int, cells: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Cellular noise (Worley 1996): distance to the nearest jittered feature point, wrapping.

    Returns (F1 in cell units, the random id in [0, 1) of the nearest point's cell).
    """
    cells = max(1, int(cells))
    jitter = rng.random((cells, cells, 2), dtype=np.float32)
    ids = rng.random((cells, cells), dtype=np.float32)
    p = (np.arange(size, dtype=np.float32) + 0.5) * (cells / size)
    cy, cx = np.floor(p).astype(np.int64)[:, None], np.floor(p).astype(np.int64)[None, :]
    fy, fx = (p - np.floor(p))[:, None], (p - np.floor(p))[None, :]
    best = np.full((size, size), np.inf, np.float32)
    best_id = np.zeros((size, size), np.float32)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            ny, nx = (cy + dy) % cells, (cx + dx) % cells
            j = jitter[ny, nx]
            d2 = (dx + j[..., 0] - fx) ** 2 + (dy + j[..., 1] - fy) ** 2
            closer = d2 < best
            best = np.where(closer, d2, best)
            best_id = np.where(closer, ids[ny, nx], best_id)
    return np.sqrt(best), best_id


def box_blur(a: np.ndarray, radius: int) -> np.ndarray:
    """Separable box blur with wrap-around (integral along each axis)."""
    r = max(0, int(radius))
    if r == 0:
        return a
    out = a.astype(np.float32)
    for axis in (0, 1):
        acc = np.zeros_like(out)
        for k in range(-r, r + 1):
            acc += np.roll(out, k, axis=axis)
        out = acc / (2 * r + 1)
    return out


def normal_from_height(height: np.ndarray, texel_size: float) -> np.ndarray:
    """A tangent-space normal map (uint8 RGB) from a height field in metres.

    ``texel_size`` is the texel's width in metres. Central differences with
    wrap-around: n = normalize(-dh/du, -dh/dv, 1) with v towards the top of
    the image (OpenGL convention; rows run down, hence the sign of the v term).
    """
    h = height.astype(np.float32)
    dhdx = (np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1)) / (2.0 * texel_size)
    dhdrow = (np.roll(h, -1, axis=0) - np.roll(h, 1, axis=0)) / (2.0 * texel_size)
    n = np.stack([-dhdx, dhdrow, np.ones_like(h)], axis=2)  # -dh/dv = +dh/drow
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    return to_u8(n * 0.5 + 0.5)


def to_u8(a: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(np.asarray(a, dtype=np.float32) * 255.0), 0, 255).astype(np.uint8)


def srgb_u8(linear_rgb: np.ndarray) -> np.ndarray:
    return to_u8(linear_to_srgb(linear_rgb))


def pack_arm(ao: np.ndarray, roughness: np.ndarray, metallic) -> np.ndarray:
    m = np.broadcast_to(np.asarray(metallic, dtype=np.float32), ao.shape)
    return to_u8(np.stack([ao, roughness, m], axis=2))


def _frozen(d: dict) -> dict:
    for a in d.values():
        a.flags.writeable = False
    return d


# ---------------------------------------------------------------- asphalt


def _asphalt_layers(size: int, rng: np.random.Generator, tile_m: float, stone_mm: float):
    """Height (m), linear grey albedo and roughness of bare asphalt: stones in a dark binder."""
    cells = max(4, int(round(tile_m * 1000.0 / stone_mm)))
    f1, sid = worley(size, cells, rng)
    radius = 0.32 + 0.22 * sid  # stones of varying size, in cell units
    stone = np.clip(1.0 - f1 / radius, 0.0, 1.0)
    stone = np.sqrt(stone)  # rounded tops
    fine = fbm(size, size // 8, 2, rng)
    height = (stone * 0.003 + fine * 0.0005).astype(np.float32)  # ~2 mm aggregate relief
    shade = 0.75 + 0.5 * sid  # stones differ in colour
    grey = 0.045 + stone * shade * 0.07 + (fine - 0.5) * 0.02
    rough = 0.92 - stone * 0.22
    return height, grey, rough, stone


def _cracks(size: int, rng: np.random.Generator, cells: int, width: float, amount: float) -> np.ndarray:
    """[0, 1] crack mask: thin ridged-noise valleys, kept where a low-frequency mask allows."""
    n = fbm(size, cells, 4, rng, gain=0.55)
    ridge = np.clip(1.0 - np.abs(n - 0.5) / width, 0.0, 1.0) ** 3
    keep = np.clip((fbm(size, 3, 2, rng) - (1.0 - amount)) * 6.0, 0.0, 1.0)
    return ridge * keep


@functools.lru_cache(maxsize=8)
@memo.disk_maps
def asphalt(size: int = 512, seed: int = 11, tile_m: float = 6.0) -> dict:
    """Weathered parking-lot asphalt covering ``tile_m`` metres: {"albedo", "normal", "arm"} uint8 RGB."""
    rng = np.random.default_rng(seed)
    height, grey, rough, _ = _asphalt_layers(size, rng, tile_m, stone_mm=16.0)
    cracks = _cracks(size, rng, cells=5, width=0.025, amount=0.55)
    stains = fbm(size, 4, 4, rng)
    patches = np.clip((fbm(size, 3, 3, rng) - 0.62) * 8.0, 0.0, 1.0)  # darker resurfaced patches
    grey = grey * (0.8 + 0.55 * stains) * (1.0 - 0.35 * patches) + 0.03  # aged: lighter than fresh
    grey = grey * (1.0 - 0.7 * cracks)
    height = height - cracks * 0.004
    rough = np.clip(rough + 0.05 * (stains - 0.5) + 0.08 * cracks - 0.06 * patches, 0.45, 1.0)
    cavity = np.clip(box_blur(height, 3) - height, 0.0, None)  # below the local mean: occluded
    ao = np.clip(1.0 - cavity * 220.0, 0.45, 1.0)
    albedo = np.stack([grey * 1.02, grey, grey * 0.97], axis=2)  # a hint of warm binder
    return _frozen({
        "albedo": srgb_u8(albedo),
        "normal": normal_from_height(height, tile_m / size),
        "arm": pack_arm(ao, rough, 0.0),
    })


# ---------------------------------------------------------------- road with markings


def _dash(x: np.ndarray, period: float, length: float) -> np.ndarray:
    """1 inside dashes of ``length`` every ``period`` (anti-aliased over one texel)."""
    return np.clip(np.minimum(x % period, length - x % period) * 4.0, 0.0, 1.0) * (x % period < length)


@functools.lru_cache(maxsize=8)
@memo.disk_maps
def road(size: int = 512, seed: int = 23, length_m: float = 10.0, width_m: float = 10.0) -> dict:
    """Fresh two-lane asphalt with painted markings: {"albedo", "normal", "arm"} uint8 RGB.

    The image's columns run along the road (``length_m`` per tile, tiled with
    UV repeat) and its rows across it (``width_m``, not tiled): solid white
    edge lines, a dashed yellow centre line and darker, smoother wheel tracks.
    """
    rng = np.random.default_rng(seed)
    height, grey, rough, stone = _asphalt_layers(size, rng, length_m, stone_mm=12.0)
    across = (np.arange(size, dtype=np.float32)[:, None] + 0.5) * (width_m / size)  # 0 at the top row
    along = (np.arange(size, dtype=np.float32)[None, :] + 0.5) * (length_m / size)
    texel = width_m / size

    def band(center, half):  # anti-aliased stripe across the rows
        return np.clip((half - np.abs(across - center)) / texel + 0.5, 0.0, 1.0)

    lane = width_m / 2
    tracks = sum(band(lane + s * lane * 0.5 + w, 0.28) for s in (-1, 1) for w in (-0.8, 0.8))
    tracks = box_blur(np.broadcast_to(tracks, (size, size)), 4) * (0.4 + 0.6 * fbm(size, 16, 2, rng))
    edge = band(0.35, 0.075) + band(width_m - 0.35, 0.075)
    centre = band(lane - 0.12, 0.06) + band(lane + 0.12, 0.06)  # double yellow...
    centre = centre * _dash(along, length_m / 2, length_m / 2 * 0.55)  # ...dashed
    wear = np.clip(0.95 + (fbm(size, 24, 3, rng) - 0.5) * 2.0, 0.0, 1.0)
    wear = wear * (1.0 - 0.5 * stone * (fbm(size, 64, 1, rng) < 0.3))  # paint chipped off stone tops
    paint_w = np.clip(edge, 0, 1) * wear
    paint_y = np.clip(centre, 0, 1) * wear
    grey = grey * (1.0 - 0.25 * tracks) * (0.9 + 0.2 * fbm(size, 6, 3, rng))
    white = np.array([0.72, 0.72, 0.68], np.float32)
    yellow = np.array([0.78, 0.48, 0.05], np.float32)
    base = np.stack([grey, grey, grey * 1.01], axis=2)
    albedo = base * (1 - paint_w - paint_y)[..., None] + white * paint_w[..., None] + yellow * paint_y[..., None]
    paint = paint_w + paint_y
    height = height * (1.0 - 0.5 * paint) + paint * 0.0012  # paint fills the gaps, sits ~1 mm proud
    rough = np.clip(rough * (1.0 - 0.25 * tracks) * (1 - paint) + 0.55 * paint, 0.35, 1.0)
    cavity = np.clip(box_blur(height, 3) - height, 0.0, None)
    ao = np.clip(1.0 - cavity * 220.0, 0.5, 1.0)
    return _frozen({
        "albedo": srgb_u8(albedo),
        "normal": normal_from_height(height, texel),
        "arm": pack_arm(ao, rough, 0.0),
    })


# ---------------------------------------------------------------- car livery (for the hero car)

def _star_mask(du: np.ndarray, dv: np.ndarray, radius: float, points: int = 5, inner: float = 0.45) -> np.ndarray:
    """A filled star (alternating outer and inner vertices) centred on (0, 0), one point along +dv."""
    r = np.sqrt(du**2 + dv**2)
    phi = np.arctan2(du, dv)  # 0 along +dv
    sector = 2 * math.pi / points
    a = np.abs((phi % sector) - sector / 2) / (sector / 2)  # 1 at a point, 0 between two
    # straight edges between an outer and an inner vertex: the polar equation of a line
    half = sector / 2
    p_out, p_in = np.array([radius, 0.0]), np.array([radius * inner * math.cos(half), radius * inner * math.sin(half)])
    edge_n = np.array([p_in[1] - p_out[1], p_out[0] - p_in[0]])
    edge_n /= np.linalg.norm(edge_n)
    dist = float(p_out @ edge_n)
    ang = (1.0 - a) * half  # angle from the point's axis
    r_edge = dist / np.maximum(np.cos(ang) * edge_n[0] + np.sin(ang) * edge_n[1], 1e-6)
    return (r < r_edge).astype(np.float32)


@functools.lru_cache(maxsize=8)
@memo.disk_maps
def livery(size: int = 256, seed: int = 5, paint=(0.50, 0.015, 0.01), stripe=(0.85, 0.75, 0.05), star=(0.85, 0.62, 0.04),
           aspect: float = 1.0, roundel_v: float = 0.5, metallic: float = 0.35, roughness: float = 0.22) -> dict:
    """Body paint for a loft-mapped car body (see ``primitives.superellipse_loft`` UVs).

    Racing stripes along the top (u = 0.25) and a roundel with a star on each
    side (u = 0 and 0.5, at ``roundel_v`` along the length). ``aspect`` is the
    body's perimeter over its length, so the roundels come out round. Normal
    map: faint orange peel (clear-coat texture). ARM: glossy metallic paint,
    satin roundels.
    """
    rng = np.random.default_rng(seed)
    # image coordinates: column = u (around the body), row 0 = v 1 (the front)
    u = (np.arange(size, dtype=np.float32)[None, :] + 0.5) / size
    v = 1.0 - (np.arange(size, dtype=np.float32)[:, None] + 0.5) / size
    base = np.broadcast_to(np.asarray(paint, np.float32), (size, size, 3)).copy()
    du_top = np.abs(u - 0.25)
    stripes = ((du_top > 0.012) & (du_top < 0.032)) | ((du_top > 0.040) & (du_top < 0.048))
    stripes = np.broadcast_to(stripes & (v > 0.02) & (v < 0.985), (size, size))
    base[stripes] = stripe
    disc = np.zeros((size, size), np.float32)
    emblem = np.zeros((size, size), np.float32)
    for side in (0.0, 0.5):
        du = ((u - side + 0.5) % 1.0 - 0.5) * aspect  # around, wrapped, scaled to match along
        dv = v - roundel_v
        r = np.sqrt(du**2 + dv**2)
        disc = np.maximum(disc, np.clip((0.075 - r) * size + 0.5, 0.0, 1.0))
        emblem = np.maximum(emblem, _star_mask(np.broadcast_to(du, r.shape), np.broadcast_to(dv, r.shape), 0.06))
    white = np.array([0.85, 0.85, 0.82], np.float32)
    base = base * (1 - disc[..., None]) + white * disc[..., None]
    emblem = emblem * disc
    base = base * (1 - emblem[..., None]) + np.asarray(star, np.float32) * emblem[..., None]
    peel = box_blur(rng.random((size, size), dtype=np.float32), 2)
    height = (peel - 0.5) * 0.00004
    rough = (roughness + disc * 0.2 + (peel - 0.5) * 0.04).astype(np.float32)
    metal = (metallic * (1.0 - disc)).astype(np.float32)
    ao = np.ones((size, size), np.float32)
    return _frozen({
        "albedo": srgb_u8(base),
        "normal": normal_from_height(height, 4.0 / size),
        "arm": pack_arm(ao, rough, metal),
    })


@functools.lru_cache(maxsize=4)
@memo.disk_maps
def tread(size: int = 256, seed: int = 3, blocks: int = 40, tread_v=(0.36, 0.64)) -> dict:
    """Tyre rubber on lathe UVs (u around the wheel, v along the profile): tread blocks, ribbed sidewalls.

    ``tread_v`` is the v range of the tread; outside it the sidewalls get
    fine concentric ribs. Grooves are cavities: lower in height and in AO.
    """
    rng = np.random.default_rng(seed)
    u = (np.arange(size, dtype=np.float32)[None, :] + 0.5) / size
    v = 1.0 - (np.arange(size, dtype=np.float32)[:, None] + 0.5) / size
    v0, v1 = tread_v
    mid = (v0 + v1) / 2
    on_tread = np.broadcast_to((v > v0) & (v < v1), (size, size))
    across = (v - mid) / max(v1 - v0, 1e-6)  # -0.5..0.5 over the tread
    # chevron blocks: a groove every 1/blocks of the circumference, angled away from the centre line
    phase = (u * blocks + np.abs(across) * 1.6) % 1.0
    groove = (phase < 0.22) | (np.abs(across) < 0.04)
    groove = np.broadcast_to(groove, (size, size)) & on_tread
    height = np.where(groove, 0.0, 0.003).astype(np.float32) * on_tread
    ribs = (np.sin(v * 2 * math.pi * 36) > 0.7) & ~on_tread
    height = height + 0.0004 * ribs + box_blur(rng.random((size, size), dtype=np.float32), 1) * 0.00015
    ao = np.where(groove, 0.5, 1.0).astype(np.float32)
    rough = np.where(on_tread, 0.92, 0.78).astype(np.float32)
    grey = np.where(on_tread, 0.026, 0.034).astype(np.float32)
    return _frozen({
        "albedo": srgb_u8(np.repeat(grey[..., None], 3, axis=2)),
        "normal": normal_from_height(height, 0.7 / size),
        "arm": pack_arm(ao, rough, 0.0),
    })


@functools.lru_cache(maxsize=2)
@memo.disk_maps
def lens(size: int = 256) -> dict:
    """A headlight on sphere/lathe UVs (front at u = 0.75, v = 0.5): a bright core, a reflector ring.

    Returns {"albedo", "emissive"} (both sRGB); the emissive map multiplies
    the material's HDR emissive colour.
    """
    u = (np.arange(size, dtype=np.float32)[None, :] + 0.5) / size
    v = 1.0 - (np.arange(size, dtype=np.float32)[:, None] + 0.5) / size
    lat = (v - 0.5) * math.pi
    a = u * 2 * math.pi
    front = -np.cos(lat) * np.sin(a)  # cosine of the angle to the lens axis (+Z of a lathe: u = 0.75)
    psi = np.degrees(np.arccos(np.clip(front, -1.0, 1.0)))
    core = np.clip((28.0 - psi) / 4.0, 0.0, 1.0)
    ring = np.clip(1.0 - np.abs(psi - 46.0) / 5.0, 0.0, 1.0)
    glow = np.clip(core + 0.55 * ring + 0.18 * (psi < 70.0), 0.0, 1.0)
    albedo = np.where(psi < 70.0, 0.85, 0.6)[..., None] * np.ones(3, np.float32)
    return _frozen({"albedo": srgb_u8(albedo), "emissive": srgb_u8(np.repeat(glow[..., None], 3, axis=2))})


@functools.lru_cache(maxsize=4)
@memo.disk_maps
def cone_bands(bands=((0.4, 0.55), (0.66, 0.75)), rows: int = 256) -> dict:
    """Traffic-cone shell paint along the lathe's v (a (rows, 4) strip): orange plastic, white bands.

    ``bands`` are (v0, v1) ranges, v = 0 at the bottom of the shell and 1 at
    the tip. The bands are smoother (retro-reflective sheeting is glossy).
    """
    v = 1.0 - (np.arange(rows, dtype=np.float32)[:, None] + 0.5) / rows
    white = np.zeros((rows, 1), np.float32)
    for v0, v1 in bands:
        white = np.maximum(white, np.clip(np.minimum(v - v0, v1 - v) * rows + 0.5, 0.0, 1.0))
    white = np.repeat(white, 4, axis=1)
    orange = np.array([0.90, 0.20, 0.018], np.float32)
    sheet = np.array([0.86, 0.86, 0.84], np.float32)
    albedo = orange * (1 - white[..., None]) + sheet * white[..., None]
    rough = 0.5 - 0.25 * white
    return _frozen({"albedo": srgb_u8(albedo), "arm": pack_arm(np.ones_like(white), rough, 0.0)})


@functools.lru_cache(maxsize=2)
@memo.disk_maps
def strata(rows: int = 256, seed: int = 31) -> dict:
    """Desert sandstone along a loft's v (a (rows, 4) strip, v = 0 at the foot): banded reds and ochres.

    Returns {"albedo", "arm"}: a few dozen sedimentary bands of random
    thickness and tint, a pale cap rock on top, rough everywhere.
    """
    rng = np.random.default_rng(seed)
    v = 1.0 - (np.arange(rows, dtype=np.float32) + 0.5) / rows
    edges = np.sort(rng.random(36))
    band = np.searchsorted(edges, v)
    tint = rng.random(len(edges) + 1).astype(np.float32)[band]
    red = np.array([0.42, 0.13, 0.05], np.float32)
    ochre = np.array([0.55, 0.30, 0.12], np.float32)
    pale = np.array([0.62, 0.50, 0.36], np.float32)
    col = red[None, :] * (1 - tint[:, None]) + ochre[None, :] * tint[:, None]
    cap = np.clip((v - 0.9) * 25.0, 0.0, 1.0)[:, None]
    col = col * (1 - cap) + pale * cap
    col = col * (0.85 + 0.15 * np.sin(v * 160.0))[:, None]  # fine layering
    albedo = np.repeat(col[:, None, :], 4, axis=1)
    rough = np.full((rows, 4), 0.92, np.float32)
    return _frozen({"albedo": srgb_u8(albedo), "arm": pack_arm(np.ones((rows, 4), np.float32), rough, 0.0)})
