"""Ranges and caps: where numbers stop being safe, and work that would explode.

Ranges (fixed): coordinates, sizes and the camera's far plane stay within
``MAX_COORDINATE`` (1e15) of the origin. The GPU computes in float32 relative
to the camera, and squares distances: 1e15 keeps (2e15)^2 = 4e30 far below
float32's 3.4e38, where 1e20 would not. A scene of 1e15 m is 6,700 times the
distance to the sun. Radiance (light colour x intensity, emission x strength)
stays at or below ``MAX_RADIANCE`` (1e30, :mod:`wgpu_cars.scene.lights`).

Caps (defaults, each raised by an environment variable; the error says which):

=====================  ============================  ==========================================
cap                    default                       what it bounds
=====================  ============================  ==========================================
``MAX_TRIANGLES``      50,000,000                    instances x triangles of a scene or view
                       (``WGPU_CARS_MAX_TRIANGLES``)  (lavapipe draws about 7 M per second)
``MAX_OVERLAP``        256                           copies of one model in one place: each
                       (``WGPU_CARS_MAX_OVERLAP``)    pixel they cover is drawn that many times
``MAX_TEXTURE_MB``     4096                          GPU memory of a scene's textures, mips
                       (``WGPU_CARS_MAX_TEXTURE_MB``) included
``MAX_IMAGE_PIXELS``   268,435,456 = 16384^2         pixels of one image file read (larger
                       (``WGPU_CARS_MAX_IMAGE_PIXELS``) ones are refused before decoding)
``MAX_INSTANCES``      1,000,000                     copies of one [[models]] entry of a scene
                       (``WGPU_CARS_MAX_INSTANCES``)  file (instances, scatter, grid)
``MAX_FRAMES``         100,000                       frames of a batch (a job file, or
                       (``WGPU_CARS_MAX_FRAMES``)     ``--turntable N``), ``view --frames``,
                                                     ``bench --frames``
``MAX_WORKERS``        256                           ``--workers`` of batch and bench
                       (``WGPU_CARS_MAX_WORKERS``)
``MAX_CASES``          1,000,000                     ``stress --cases``
                       (``WGPU_CARS_MAX_CASES``)
``MAX_NODE_DEPTH``     1,000                         levels of a glTF node hierarchy (a
                       (``WGPU_CARS_MAX_NODE_DEPTH``) chain of children)
``MAX_VERTICES``       150,000,000                   elements of one glTF accessor that has no
                       (``WGPU_CARS_MAX_VERTICES``)   data of its own (no bufferView: zeros)
``MAX_NESTING``        64                            tables and arrays nested inside each other
                       (``WGPU_CARS_MAX_NESTING``)    in a scene or job file (TOML)
=====================  ============================  ==========================================

Each count is checked where it enters, before any work or allocation it would
cause: a flag when the command line is parsed (``batch --turntable 1000000000``
is refused in a millisecond), a file's count when its key is read. A flag's
count below its least value (``--frames 0``, ``--cases -1``) is refused the
same way, never read as "the default".

A grid of 1,000,000 cubes with a spacing of 1e-300 ran past 120 s before
``MAX_OVERLAP``: every one of them covered the whole shadow map and the whole
view. The same grid at a spacing of 1.5 renders in 17 s at 32x32 on lavapipe.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass

from .errors import AssetError, SettingsError

MAX_COORDINATE = 1e15
MAX_SIZE = 16384  # the largest output side (the 2D texture limit of lavapipe and common desktop GPUs)
MAX_RADIANCE = 1e30

# Sizes of the passes' fixed arrays and variants, which the settings' ranges come from (one constant each).
SSAO_MAX_SAMPLES = 64  # passes/ssao.py: the kernel uniform array; settings ssao.samples <= this
IBL_MAX_SAMPLES = 256  # settings ibl.samples <= this: the per-pixel loop of ibl.mode=fis, one cube lookup a sample
MAX_CASCADES = 4  # passes/shadow.py ShadowParams arrays; settings shadows.cascades <= this
MAX_POINT_SHADOWS = 8  # cube shadow maps (the first 8 shadowed point lights)
MAX_SPOT_SHADOWS = 8  # spot shadow maps, ShadowParams arrays
TILE_SIZES = (8, 16)  # light-culling tile sizes with a compiled variant; settings lighting.tile_size is one of these


@dataclass(frozen=True)
class Cap:
    env: str
    default: int
    unit: str

    @property
    def value(self) -> int:
        raw = os.environ.get(self.env)
        if raw is None or raw.strip() == "":
            return self.default
        try:
            v = float(raw)
        except ValueError:
            v = float("nan")
        if not (v >= 1 and v < 1e18):
            raise SettingsError(f"{self.env}={raw!r}: expected a number of {self.unit} (at least 1)")
        return int(v)

    def check(self, amount, where: str, what: str, fix: str = "", error=AssetError) -> None:
        """Raise ``error`` when ``amount`` exceeds the cap: ``where: what: amount, more than the cap of N; fix, or set ENV``."""
        cap = self.value
        if amount > cap:
            hint = f"{fix}, or set" if fix else "set"
            raise error(f"{where}: {what}: {_n(amount)} {self.unit}, more than the cap of {_n(cap)}; "
                        f"{hint} {self.env} to raise the cap")

    def count(self, value, what: str, lo: int = 1) -> int:
        """``value`` as a whole number in [lo, cap], else a SettingsError naming ``what`` (a flag, an argument)."""
        if isinstance(value, bool) or not isinstance(value, int):
            try:
                if isinstance(value, bool) or not float(value).is_integer():
                    raise ValueError
                value = int(value) if not isinstance(value, str) else int(value.strip())
            except (TypeError, ValueError, OverflowError):
                raise SettingsError(f"{what}: expected a whole number of {self.unit}, got {value!r}") from None
        if value < lo:
            raise SettingsError(f"{what}: expected a whole number of {self.unit} >= {lo}, got {value}")
        cap = self.value
        if value > cap:
            raise SettingsError(f"{what}: {_n(value)} {self.unit}, more than the cap of {_n(cap)}; set {self.env} to raise the cap")
        return value

    def arg(self, flag: str, lo: int = 1):
        """An argparse ``type=`` for a count flag: checked when the command line is parsed, before any work."""
        def parse(text: str) -> int:
            try:
                return self.count(text, flag, lo)
            except SettingsError as exc:
                raise argparse.ArgumentTypeError(str(exc).removeprefix(f"{flag}: ")) from None
        parse.__name__ = f"count of {self.unit}"
        return parse


def _n(x) -> str:
    return f"{int(x):,}" if x < 1e18 else f"{x:.3g}"


MAX_TRIANGLES = Cap("WGPU_CARS_MAX_TRIANGLES", 50_000_000, "triangles")
MAX_OVERLAP = Cap("WGPU_CARS_MAX_OVERLAP", 256, "copies")
MAX_TEXTURE_MB = Cap("WGPU_CARS_MAX_TEXTURE_MB", 4096, "MB")
MAX_IMAGE_PIXELS = Cap("WGPU_CARS_MAX_IMAGE_PIXELS", 16384 * 16384, "pixels")
MAX_INSTANCES = Cap("WGPU_CARS_MAX_INSTANCES", 1_000_000, "instances")
MAX_FRAMES = Cap("WGPU_CARS_MAX_FRAMES", 100_000, "frames")
MAX_WORKERS = Cap("WGPU_CARS_MAX_WORKERS", 256, "workers")
MAX_CASES = Cap("WGPU_CARS_MAX_CASES", 1_000_000, "cases")
MAX_NODE_DEPTH = Cap("WGPU_CARS_MAX_NODE_DEPTH", 1_000, "levels")
MAX_VERTICES = Cap("WGPU_CARS_MAX_VERTICES", 150_000_000, "vertices")
MAX_NESTING = Cap("WGPU_CARS_MAX_NESTING", 64, "levels")


def texture_mb(sizes) -> float:
    """GPU memory of RGBA8 textures of ``sizes`` ((height, width) pairs), a third more for mips."""
    return sum(int(h) * int(w) * 4 * 4 / 3 for h, w in sizes) / 2**20
