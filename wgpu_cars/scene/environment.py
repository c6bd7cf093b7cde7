"""Environments: an equirectangular HDR, six cubemap faces, or the procedural sky.

Equirectangular convention (shared with ``common/envmap.wgsl``): for a unit
direction d with +Y up, ``u = atan2(d.z, d.x) / 2pi + 0.5`` and
``v = acos(d.y) / pi`` (v = 0 at the zenith, image row 0).

Cubemap faces are given in the order right, left, top, bottom, front, back
(+X, -X, +Y, -Y, +Z, -Z), as the original's loop over
``GL_TEXTURE_CUBE_MAP_POSITIVE_X + i``.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import AssetError, warn
from .images import load_hdr_image

FACE_NAMES = ("right", "left", "top", "bottom", "front", "back")
MAX_BAD_FRACTION = 0.01  # texels that are NaN or Inf: up to this fraction set to 0 with a warning, more refused
ASPECT_TOLERANCE = 0.01  # an equirect image's width / height must be 2 to within this (relative)


def repair_non_finite(img: np.ndarray, source: str, what: str = "environment") -> np.ndarray:
    """``img`` with its NaN and Inf texels set to 0 (black), with one warning that counts them; refused when more
    than :data:`MAX_BAD_FRACTION` of the texels are not finite (the picture would be mostly holes).

    A texel is bad when any of its channels is NaN or +-Inf. Clipping Inf to the GPU's half-float maximum
    instead (the old behaviour, silently) made one +Inf texel the brightest light of the scene: a frame 8x
    too bright; NaN spreads through every filtered sample that touches it.
    """
    finite = np.isfinite(img)
    if finite.all():
        return img
    bad = ~finite.all(axis=2) if img.ndim == 3 else ~finite
    n, total = int(bad.sum()), int(bad.size)
    if n > MAX_BAD_FRACTION * total:
        raise AssetError(f"{source}: {n:,} of {total:,} texels of the {what} are NaN or Inf (more than "
                         f"{MAX_BAD_FRACTION:.0%}); the image is damaged: export it again")
    warn(f"{source}: {n:,} of {total:,} texels of the {what} are NaN or Inf; they are set to 0 (black)")
    out = np.array(img, dtype=np.float32, copy=True)
    out[bad] = 0.0
    return out
SUN_RADIUS_DEG = 0.53  # the procedural sun disc's angular radius


@dataclass
class Environment:
    kind: str  # "equirect" | "cubemap"
    source: str
    image: np.ndarray | None = None  # equirect (H,W,3) float32
    faces: list = field(default_factory=list)  # cubemap: 6 x (S,S,3) float32
    _hash: str | None = None
    files: list = field(default_factory=list)  # the image files it was read from: Scene.input_files()

    def __post_init__(self):
        if self.kind == "equirect":
            if self.image is None or self.image.ndim != 3 or self.image.shape[2] < 3:
                raise AssetError(f"{self.source}: an equirectangular environment needs an (H,W,3) image")
            img = repair_non_finite(np.asarray(self.image[:, :, :3], dtype=np.float32), self.source)
            self.image = np.ascontiguousarray(np.clip(img, 0.0, 65504.0))
        elif self.kind == "cubemap":
            if len(self.faces) != 6:
                raise AssetError(f"{self.source}: a cubemap needs 6 faces ({', '.join(FACE_NAMES)}), got {len(self.faces)}")
            s = self.faces[0].shape
            for name, f in zip(FACE_NAMES, self.faces):
                if f.shape[:2] != s[:2] or f.shape[0] != f.shape[1]:
                    raise AssetError(f"{self.source}: cubemap face {name!r} is {f.shape[1]}x{f.shape[0]}; "
                                     f"all faces must be square and the same size ({s[1]}x{s[0]})")
            self.faces = [np.ascontiguousarray(np.clip(repair_non_finite(f[:, :, :3].astype(np.float32), self.source, f"{name} face"),
                                                       0, 65504.0)) for name, f in zip(FACE_NAMES, self.faces)]
        else:
            raise AssetError(f"{self.source}: unknown environment kind {self.kind!r}")

    @property
    def content_hash(self) -> str:
        """A hash of the pixel content, the key of the IBL cache."""
        if self._hash is None:
            h = hashlib.sha256()
            h.update(self.kind.encode())
            for a in ([self.image] if self.kind == "equirect" else self.faces):
                h.update(str(a.shape).encode())
                h.update(a.tobytes())
            self._hash = h.hexdigest()[:24]
        return self._hash

    @classmethod
    def from_file(cls, path) -> Environment:
        path = Path(path)
        img = load_hdr_image(path)
        h, w = img.shape[:2]
        if abs(w / h - 2.0) > 2.0 * ASPECT_TOLERANCE:  # one rule at every size: 1x1 is as wrong as 16x16
            raise AssetError(f"{path}: an equirectangular environment must be twice as wide as high, got {w}x{h} "
                             f"(width / height must be within {ASPECT_TOLERANCE:.0%} of 2)")
        return cls("equirect", str(path), image=img, files=[path])

    @classmethod
    def from_faces(cls, paths) -> Environment:
        paths = [Path(p) for p in paths]
        if len(paths) != 6:
            raise AssetError(f"a cubemap needs 6 face images ({', '.join(FACE_NAMES)}), got {len(paths)}")
        faces = [load_hdr_image(p) for p in paths]
        return cls("cubemap", ", ".join(str(p) for p in paths), faces=faces, files=list(paths))

    def sample(self, dirs: np.ndarray) -> np.ndarray:
        """Nearest-texel radiance for (N,3) unit directions (numpy reference)."""
        d = np.asarray(dirs, dtype=np.float64)
        if self.kind == "equirect":
            u, v = direction_to_equirect(d)
            h, w = self.image.shape[:2]
            x = np.clip((u * w).astype(int), 0, w - 1)
            y = np.clip((v * h).astype(int), 0, h - 1)
            return self.image[y, x]
        face, s, t = direction_to_cube(d)
        n = self.faces[0].shape[0]
        out = np.empty((len(d), 3), np.float32)
        for f in range(6):
            m = face == f
            x = np.clip((s[m] * n).astype(int), 0, n - 1)
            y = np.clip((t[m] * n).astype(int), 0, n - 1)
            out[m] = self.faces[f][y, x]
        return out


def direction_to_equirect(d: np.ndarray):
    u = np.arctan2(d[..., 2], d[..., 0]) / (2 * math.pi) + 0.5
    v = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / math.pi
    return u, v


def equirect_directions(h: int, w: int) -> np.ndarray:
    """(H,W,3) unit directions at texel centres."""
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h) + 0.5) / h
    phi = (u - 0.5) * 2 * math.pi
    theta = v * math.pi
    st = np.sin(theta)[:, None]
    return np.stack([st * np.cos(phi)[None, :], np.repeat(np.cos(theta)[:, None], w, 1), st * np.sin(phi)[None, :]], axis=2)


def direction_to_cube(d: np.ndarray):
    """(face, s, t) in [0,1] using the WebGPU/Vulkan cube face conventions."""
    ax, ay, az = np.abs(d[..., 0]), np.abs(d[..., 1]), np.abs(d[..., 2])
    face = np.where((ax >= ay) & (ax >= az), np.where(d[..., 0] > 0, 0, 1),
                    np.where(ay >= az, np.where(d[..., 1] > 0, 2, 3), np.where(d[..., 2] > 0, 4, 5)))
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    sc = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5], [-z, z, x, x, x, -x])
    tc = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5], [-y, -y, z, -z, -y, -y])
    ma = np.select([face < 2, face < 4], [ax, ay], az)
    return face, (sc / ma + 1) * 0.5, (tc / ma + 1) * 0.5


GROUND_ALBEDO = (0.32, 0.30, 0.27)  # the procedural sky's default ground: dry earth / concrete


def _upper_irradiance(img: np.ndarray) -> np.ndarray:
    """(3,) irradiance that the upper hemisphere of an equirect image gives an upward-facing surface."""
    h, w = img.shape[:2]
    d = equirect_directions(h, w)
    theta = (np.arange(h) + 0.5) / h * math.pi
    d_omega = (math.pi / h) * (2 * math.pi / w) * np.sin(theta)[:, None]
    weight = np.clip(d[..., 1], 0.0, None) * d_omega
    return (img.astype(np.float64) * weight[..., None]).reshape(-1, 3).sum(axis=0)


def procedural_sky(width: int = 512, sun_direction=(-0.45, 0.55, -0.35), sun_radiance: float = 600.0,
                   turbidity: float = 1.0, ground=None, ground_albedo=GROUND_ALBEDO) -> Environment:
    """A clear HDR sky with a sun, as an equirectangular image.

    Zenith-to-horizon gradient with a brighter horizon band, a Mie-like glow
    around the sun, a sun disc of 0.53 degrees radius with radiance
    ``sun_radiance``, and a ground below the horizon. ``sun_direction``
    points from the ground towards the sun.

    ``ground`` is the ground's radiance (RGB). By default (None) it is the
    ground lit by this sky: a Lambertian ground of ``ground_albedo`` under the
    irradiance the sky gives it (the sun disc is left out: a scene's sun is a
    directional light, and the disc's power must not change the ground), albedo x
    luminance(E) / pi (the luminance, so the ground keeps its own colour and
    does not turn the sky's blue), instead of a near-black lower half. The
    built-in Cars scene passes its own asphalt colour and does not change.

    The disc is drawn into the texels whose centres it covers (at least the
    nearest one, so a small image never loses the sun), and their radiance is
    scaled so that they carry the disc's power, radiance x solid angle: the
    sun lights a scene alike at every width.
    """
    width = int(width)
    if width < 4 or width % 2:
        raise AssetError(f"procedural sky: width must be even and at least 4, got {width}")
    if ground is None:
        lit = procedural_sky(width, sun_direction, 0.0, turbidity, ground=(0.0, 0.0, 0.0))  # the sky's light, not the disc's
        e = float(_upper_irradiance(lit.image) @ np.array([0.2126, 0.7152, 0.0722]))
        ground = np.asarray(ground_albedo, dtype=np.float64) * e / math.pi
    h = width // 2
    d = equirect_directions(h, width)
    s = np.asarray(sun_direction, dtype=np.float64)
    s /= np.linalg.norm(s)
    y = d[..., 1]
    elev = np.clip(y, 0.0, 1.0)
    zenith = np.array([0.10, 0.24, 0.62])
    horizon = np.array([0.62, 0.72, 0.86])
    t = np.power(1.0 - elev, 4.0)[..., None]
    sky = zenith * (1 - t) + horizon * t
    cos_sun = np.clip(np.sum(d * s, axis=2), -1.0, 1.0)
    glow = (0.9 * np.power(np.clip(cos_sun, 0, 1), 48.0) + 0.25 * np.power(np.clip(cos_sun, 0, 1), 6.0)) * turbidity
    sky = sky * 1.4 + glow[..., None] * np.array([1.0, 0.85, 0.6])
    below = np.clip(-y * 12.0, 0.0, 1.0)[..., None]
    img = sky * (1 - below) + np.asarray(ground) * below
    radius = math.radians(SUN_RADIUS_DEG)
    disc = cos_sun > math.cos(radius)
    if not disc.any():
        disc.flat[int(np.argmax(cos_sun))] = True
    theta = (np.arange(h) + 0.5) / h * math.pi
    texel_sr = (math.pi / h) * (2 * math.pi / width) * np.sin(theta)  # solid angle of a texel in each row
    covered = float(np.broadcast_to(texel_sr[:, None], disc.shape)[disc].sum())
    disc_sr = 2 * math.pi * (1 - math.cos(radius))
    img[disc] = np.array([1.0, 0.93, 0.82]) * (sun_radiance * disc_sr / covered)
    sun = tuple(round(float(x), 3) for x in s)
    return Environment("equirect", f"procedural-sky(w={width}, sun={sun}, L={sun_radiance})", image=img.astype(np.float32))
