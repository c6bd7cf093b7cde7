"""PBR materials: scalars plus up to six texture maps (the original's slots).

Slots and their colour spaces:

===========  ======  =====================================================
slot         space   default when the map is missing
===========  ======  =====================================================
base_color   sRGB    white (the scalar ``base_color`` is used alone)
normal       linear  flat (0.5, 0.5, 1)
emissive     sRGB    white x ``emissive`` (black unless ``Ke`` is set)
metallic     linear  1 x ``metallic``
roughness    linear  1 x ``roughness``
ao           linear  1
===========  ======  =====================================================

Each scalar multiplies its map, as in glTF, so a material with a map and no
scalar uses the map as it is. When metallic, roughness and AO name the same
file, it is read as a packed ARM texture (R = AO, G = roughness, B = metallic),
like the original's ARM target.

Alpha: ``alpha_mode`` is ``opaque``, ``mask`` (cut-outs from the base-colour
alpha or ``map_d``, tested against ``alpha_cutoff`` in the G-buffer and shadow
passes) or ``dither`` (scalar ``d`` < 1: screen-door transparency). True
blended transparency is not part of the deferred path.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import AssetError
from ..limits import MAX_RADIANCE

SLOTS = ("base_color", "normal", "emissive", "metallic", "roughness", "ao")
SRGB_SLOTS = frozenset({"base_color", "emissive"})
ALPHA_MODES = ("opaque", "mask", "dither")


@dataclass
class TextureRef:
    """A texture for one slot: an image already decoded to (H,W,C) uint8."""

    name: str  # file path or a procedural name, for messages and caching
    image: np.ndarray
    channel: int = 0  # for single-channel slots: which channel holds the value
    options: dict = field(default_factory=dict)

    @property
    def key(self) -> str:
        return f"{self.name}#{self.image.shape}"


@dataclass
class Material:
    name: str = "default"
    base_color: tuple = (0.8, 0.8, 0.8, 1.0)  # linear RGBA
    emissive: tuple = (0.0, 0.0, 0.0)  # linear RGB
    emissive_strength: float = 1.0
    roughness: float = 0.5
    metallic: float = 0.0
    ao: float = 1.0
    opacity: float = 1.0
    alpha_mode: str = "opaque"
    alpha_cutoff: float = 0.5
    normal_scale: float = 1.0
    uv_scale: tuple = (1.0, 1.0)
    uv_offset: tuple = (0.0, 0.0)
    textures: dict = field(default_factory=dict)  # slot -> TextureRef
    source: str = ""  # "file.mtl:line" where it was defined, for messages

    def __post_init__(self):
        where = f"{self.source}: material {self.name!r}" if self.source else f"material {self.name!r}"
        for key in ("roughness", "metallic", "ao", "opacity", "alpha_cutoff", "emissive_strength"):
            v = float(getattr(self, key))
            if not np.isfinite(v):
                raise AssetError(f"{where}: {key} is not finite ({v})")
            if key != "emissive_strength":
                setattr(self, key, float(np.clip(v, 0.0, 1.0)))
        # colours: finite; base colour and opacity in [0, 1]; emission >= 0 and, times its strength, a radiance a light may have
        base = np.asarray(self.base_color, dtype=np.float64).reshape(-1)
        em = np.asarray(self.emissive, dtype=np.float64).reshape(-1)
        if base.size not in (3, 4) or not np.all(np.isfinite(base)):
            raise AssetError(f"{where}: base_color must be 3 or 4 finite numbers, got {self.base_color!r}")
        self.base_color = tuple(float(x) for x in np.clip(np.append(base, 1.0)[:4] if base.size == 3 else base, 0.0, 1.0))
        if em.size != 3 or not np.all(np.isfinite(em)) or em.min() < 0:
            raise AssetError(f"{where}: emissive must be 3 finite numbers >= 0, got {self.emissive!r}")
        self.emissive = tuple(float(x) for x in em)
        peak = float(em.max()) * max(float(self.emissive_strength), 0.0)  # Python floats: inf, never a numpy overflow warning
        if peak > MAX_RADIANCE:
            raise AssetError(f"{where}: emissive x emissive_strength must be <= {MAX_RADIANCE:g} (as for lights), got {peak:g}")
        if self.alpha_mode not in ALPHA_MODES:
            raise AssetError(f"{where}: alpha_mode must be one of {ALPHA_MODES}, got {self.alpha_mode!r}")
        bad = set(self.textures) - set(SLOTS)
        if bad:
            raise AssetError(f"{where}: unknown texture slots {sorted(bad)}; slots are {SLOTS}")
        self.emissive_strength = float(max(0.0, self.emissive_strength))

    @property
    def emits(self) -> bool:
        """True when this material can add any emission."""
        if self.emissive_strength <= 0.0:
            return False
        return max(self.emissive) > 0.0

    def texture(self, slot: str):
        return self.textures.get(slot)


def is_grayscale(img: np.ndarray) -> bool:
    if img.ndim == 2 or img.shape[2] == 1:
        return True
    rgb = img[:, :, :3].astype(np.int16)
    return bool(np.abs(rgb[:, :, 0] - rgb[:, :, 1]).max() <= 2 and np.abs(rgb[:, :, 1] - rgb[:, :, 2]).max() <= 2)


def height_to_normal(img: np.ndarray, strength: float = 1.0) -> np.ndarray:
    """A tangent-space normal map (uint8 RGB) from a height map (bump map).

    Central differences with wrap-around, scaled by ``strength`` (the MTL
    ``-bm`` value): n = normalize(-dh/du * s, -dh/dv * s, 1). V runs down
    the image, as texture space does after the upload flip.
    """
    h = img[:, :, 0] if img.ndim == 3 else img
    h = h.astype(np.float32) / 255.0
    scale = 4.0 * float(strength)
    dx = (np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1)) * 0.5 * h.shape[1] / 256.0
    dy = (np.roll(h, -1, axis=0) - np.roll(h, 1, axis=0)) * 0.5 * h.shape[0] / 256.0
    n = np.stack([-dx * scale, dy * scale, np.ones_like(h)], axis=2)
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    return np.clip(np.rint((n * 0.5 + 0.5) * 255.0), 0, 255).astype(np.uint8)


def _as_path(p) -> str:
    return str(Path(p)) if p is not None else ""
