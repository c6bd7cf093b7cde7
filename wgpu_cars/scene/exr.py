"""OpenEXR images, read through the OpenEXR Python bindings (PyPI ``OpenEXR`` 3.x, the OpenEXR project's own).

imageio hands ``.exr`` to a plugin that silently returns garbage, so EXR never
goes through imageio: :func:`read_exr` opens it with the reference library
and gives (H, W, C) float32 linear values, C = 3 (RGB) or 4 (RGBA).

Channels: ``R G B`` (and ``A``) at the top level; else a luminance-only ``Y``
image (as grey); else the first layer (in name order) that has ``.R .G .B``,
such as ``diffuse.R``; half, float and uint channels alike. Multi-part files
give their first part. Anything else (no colour channels, subsampled chroma
channels, deep data, an unreadable file) is one :class:`AssetError` naming
the file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import userpath
from ..errors import AssetError, warn
from .color import linear_to_srgb


def _open(path: Path):
    try:
        import OpenEXR  # noqa: PLC0415  optional: OpenEXR (a dependency; an install without it still reads every other format)
    except ImportError:  # a dependency of the package; only a broken install lacks it
        raise AssetError(f"{path}: reading OpenEXR needs the OpenEXR package (pip install 'OpenEXR>=3.2')") from None
    try:
        return OpenEXR.File(str(path), separate_channels=True)
    except (RuntimeError, ValueError, OSError) as exc:  # the bindings raise RuntimeError for files they cannot parse
        raise AssetError(f"{path}: cannot read as OpenEXR ({type(exc).__name__}: {exc})") from None


def read_exr(path) -> np.ndarray:
    """(H,W,3|4) float32 linear pixels of an OpenEXR file (see the module docstring for the channels read)."""
    path = Path(path)
    if not userpath.is_file(path):
        raise AssetError(f"{path}: file not found")
    with _open(path) as f:
        try:
            channels = {name: np.asarray(ch.pixels) for name, ch in f.channels().items()}
        except (RuntimeError, ValueError, TypeError) as exc:
            raise AssetError(f"{path}: cannot read the pixels ({type(exc).__name__}: {exc})") from None
    names = sorted(channels)
    if {"R", "G", "B"} <= channels.keys():
        pick = ["R", "G", "B"] + (["A"] if "A" in channels else [])
    elif "Y" in channels:
        pick = ["Y", "Y", "Y"] + (["A"] if "A" in channels else [])
    else:
        layers = sorted({n[:-1] for n in names if n.endswith((".R", ".G", ".B")) and all(n[:-1] + c in channels for c in "RGB")})
        if not layers:
            raise AssetError(f"{path}: no R, G, B or Y channels to read (channels: {', '.join(names) or 'none'})")
        pick = [layers[0] + c for c in "RGB"] + ([layers[0] + "A"] if layers[0] + "A" in channels else [])
        if len(layers) > 1 or len(names) > len(pick):
            warn(f"{path}: reading layer {layers[0][:-1]!r} of {', '.join(names)}")
    shapes = {channels[n].shape for n in pick}
    if len(shapes) != 1 or len(next(iter(shapes))) != 2:
        raise AssetError(f"{path}: channels {', '.join(dict.fromkeys(pick))} differ in size {sorted(shapes)} "
                         "(subsampled or deep data is not supported)")
    img = np.stack([channels[n].astype(np.float32) for n in pick], axis=2)
    if img.shape[0] < 1 or img.shape[1] < 1:
        raise AssetError(f"{path}: empty image {img.shape[1]}x{img.shape[0]}")
    return np.ascontiguousarray(img)


def exr_to_8bit(img: np.ndarray, srgb: bool) -> np.ndarray:
    """Linear float pixels as uint8 for a texture slot: sRGB-encoded for colour slots, else linear; clipped to [0, 1]."""
    v = np.nan_to_num(np.asarray(img, dtype=np.float32), nan=0.0, posinf=1.0, neginf=0.0)
    rgb = linear_to_srgb(v[:, :, :3]) if srgb else np.clip(v[:, :, :3], 0.0, 1.0)
    out = rgb if v.shape[2] == 3 else np.concatenate([rgb, np.clip(v[:, :, 3:4], 0.0, 1.0)], axis=2)  # alpha stays linear
    return np.clip(np.rint(out * 255.0), 0, 255).astype(np.uint8)
