"""Directional, point and spot lights.

Units: ``color * intensity`` is the radiance scale. A directional light gives
irradiance ``intensity`` on a surface facing it. A point or spot light gives
``intensity / d^2`` at distance ``d`` (inverse square), times a smooth window
that reaches exactly 0 at ``range`` (see ``common/lights.wgsl``). A spot light
fades from full at ``inner_angle`` to exactly 0 at ``outer_angle`` (half
angles, in degrees).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..checks import Checked, number
from ..errors import AssetError
from ..limits import MAX_COORDINATE, MAX_RADIANCE  # MAX_RADIANCE: 1e30, well inside float32, so sums stay finite

KINDS = ("directional", "point", "spot")


def _three(v, what) -> np.ndarray:
    try:
        return np.asarray(v, dtype=np.float64).reshape(3)
    except (TypeError, ValueError):
        raise AssetError(f"light {what} must be 3 numbers, got {v!r}") from None


def _unit(v, what):
    a = _three(v, what)
    with np.errstate(over="ignore", invalid="ignore"):
        n = np.linalg.norm(a)
    if not np.isfinite(n) or n < 1e-12:
        if np.all(np.isfinite(a)) and np.abs(a).max() >= 1e-12:  # finite but its length overflows: only the direction matters
            return _unit(a / np.abs(a).max(), what)
        raise AssetError(f"light {what} must be a non-zero finite vector, got {v!r}")
    return tuple(float(x) for x in a / n)


@dataclass
class Light(Checked):
    """A light; an attribute set after construction is checked as the constructor checks it (:mod:`wgpu_cars.checks`)."""

    kind: str = "point"
    color: tuple = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    position: tuple = (0.0, 0.0, 0.0)
    direction: tuple = (0.0, -1.0, 0.0)  # where the light travels (directional, spot)
    range: float = 10.0
    inner_angle: float = 20.0
    outer_angle: float = 30.0
    cast_shadows: bool = False
    name: str = ""

    def __post_init__(self):
        if not isinstance(self.kind, str) or self.kind not in KINDS:
            raise AssetError(f"light kind must be one of {KINDS}, got {self.kind!r}")
        for key in ("range", "inner_angle", "outer_angle"):
            setattr(self, key, number(getattr(self, key), f"light {key}", AssetError, finite=False))
        if not isinstance(self.cast_shadows, (bool, np.bool_)):
            raise AssetError(f"light cast_shadows must be true or false, got {self.cast_shadows!r}")
        self.cast_shadows = bool(self.cast_shadows)
        if not isinstance(self.name, str):
            raise AssetError(f"light name must be a string, got {self.name!r}")
        c = _three(self.color, "colour")
        if not np.all(np.isfinite(c)) or np.any(c < 0):
            raise AssetError(f"light colour must be finite and >= 0, got {self.color!r}")
        self.color = tuple(float(x) for x in c)
        if not (isinstance(self.intensity, (int, float, np.number)) and math.isfinite(self.intensity) and self.intensity >= 0):
            raise AssetError(f"light intensity must be finite and >= 0, got {self.intensity!r}")
        self.intensity = float(self.intensity)
        if max(self.color) * self.intensity > MAX_RADIANCE:
            # beyond this, colour x intensity is +Inf in float32 on the GPU and 0 x Inf = NaN
            raise AssetError(f"light colour x intensity must be <= {MAX_RADIANCE:g}, got {max(self.color) * self.intensity:g}")
        p = _three(self.position, "position")
        if not np.all(np.isfinite(p)) or np.abs(p).max() > MAX_COORDINATE:
            raise AssetError(f"light position must be finite and within +-{MAX_COORDINATE:g}, got {self.position!r}")
        self.position = tuple(float(x) for x in p)
        if self.kind in ("directional", "spot"):
            self.direction = _unit(self.direction, "direction")
        if self.kind in ("point", "spot") and not (math.isfinite(self.range) and 0 < self.range <= MAX_COORDINATE):
            raise AssetError(f"light range must be finite, > 0 and <= {MAX_COORDINATE:g}, got {self.range!r}")
        if self.kind == "spot" and not (0 <= self.inner_angle <= self.outer_angle <= 89.0):
            raise AssetError(f"spot angles need 0 <= inner <= outer <= 89 degrees, got {self.inner_angle}, {self.outer_angle}")
        self._checked_ready()

    @property
    def radiance(self) -> np.ndarray:
        return np.asarray(self.color) * self.intensity

    def transformed(self, matrix) -> Light:
        """A copy placed by a 4x4 model matrix: position moved, direction rotated; range, angles, intensity kept.

        As KHR_lights_punctual says, scale changes neither the range nor the
        intensity nor the cone.
        """
        m = np.asarray(matrix, dtype=np.float64).reshape(4, 4)
        pos = m[:3, :3] @ np.asarray(self.position) + m[:3, 3]
        d = m[:3, :3] @ np.asarray(self.direction)
        if not np.isfinite(np.linalg.norm(d)) or np.linalg.norm(d) < 1e-12:
            d = np.asarray(self.direction)
        return Light(self.kind, self.color, self.intensity, tuple(pos), tuple(d), self.range, self.inner_angle,
                     self.outer_angle, self.cast_shadows, self.name)
