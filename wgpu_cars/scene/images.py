"""Image files to numpy, with messages that name the file and the problem.

LDR images (PNG, JPEG, TGA, BMP) go through imageio. Radiance ``.hdr`` goes
through our own RGBE decoder in :mod:`wgpu_cars.scene.hdr`, because imageio
has no HDR backend of its own; OpenEXR ``.exr`` goes through the OpenEXR
bindings (:mod:`wgpu_cars.scene.exr`), never through imageio, which silently
hands ``.exr`` to a plugin that returns garbage. An EXR used as a texture map
is converted to 8 bits: sRGB-encoded for colour slots, linear for the others.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image  # Pillow comes with imageio

from .. import limits, userpath
from ..errors import AssetError, AssetWarning, warn  # noqa: F401  (re-exported for older imports)
from .color import srgb_to_linear
from .exr import exr_to_8bit, read_exr
from .hdr import read_hdr

LDR_SUFFIXES = {".png", ".jpg", ".jpeg", ".tga", ".bmp", ".gif", ".tif", ".tiff", ".webp"}
HDR_SUFFIXES = {".hdr", ".pic"}
EXR_SUFFIXES = {".exr"}
TEXTURE_LIMIT = 16384  # the largest 2D texture of lavapipe and common desktop GPUs (max-texture-dimension-2d)


def load_ldr(path, srgb: bool = True) -> np.ndarray:
    """(H,W,C) uint8, C in 1..4. 16-bit images are reduced to 8 bits.

    ``srgb`` only matters for OpenEXR, whose values are linear: True encodes
    them with the sRGB curve (colour slots), False keeps them linear.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in EXR_SUFFIXES:
        return exr_to_8bit(read_exr(path), srgb)
    if suffix in HDR_SUFFIXES:
        raise AssetError(f"{path}: an HDR image cannot be used as an 8-bit texture map")
    if suffix not in LDR_SUFFIXES:
        raise AssetError(f"{path}: unsupported image format {suffix or '(no suffix)'}; use one of {sorted(LDR_SUFFIXES)}")
    if not userpath.is_file(path):
        raise AssetError(f"{path}: file not found")
    img = _decode(path)
    if img.ndim == 2:
        img = img[:, :, None]
    if img.ndim != 3 or img.shape[2] not in (1, 2, 3, 4) or img.shape[0] < 1 or img.shape[1] < 1:
        raise AssetError(f"{path}: unexpected image shape {img.shape}")
    if img.dtype == np.uint16:
        img = (img >> 8).astype(np.uint8)
    elif img.dtype == bool:
        img = img.astype(np.uint8) * 255
    elif img.dtype != np.uint8:
        if np.issubdtype(img.dtype, np.floating):
            img = (np.clip(np.nan_to_num(img.astype(np.float64), nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        else:
            # 32-bit integer images (Pillow's mode "I") usually hold 16-bit data: scale, do not clip
            top = int(img.max()) if img.size else 0
            full = 255 if top <= 255 else (65535 if top <= 65535 else top)
            img = np.clip(np.rint(np.maximum(img, 0) * (255.0 / full)), 0, 255).astype(np.uint8)
    return np.ascontiguousarray(img)


# Pillow modes -> what they become: every mode is converted explicitly, none is read as raw channels
_AS_IS = {"L", "LA", "RGB", "RGBA", "I;16", "I;16L", "I;16B", "I;16N", "I", "F"}
_CONVERT = {"1": "L", "P": "RGB", "PA": "RGBA", "La": "LA", "RGBa": "RGBA", "RGBX": "RGB", "CMYK": "RGB", "YCbCr": "RGB",
            "LAB": "RGB", "HSV": "RGB"}


def _decode(path: Path) -> np.ndarray:
    """The first frame as an array with its colour mode made explicit (the size checked before decoding).

    CMYK, YCbCr, LAB and HSV become RGB (imageio handed CMYK over as four channels, so K became alpha); palette
    images become RGB, or RGBA when they have transparency; 1-bit becomes grey; premultiplied modes are
    un-premultiplied; 16-bit grey stays uint16 (reduced to 8 bits by the caller). Pillow reads 16-bit RGB(A) PNGs
    as 8-bit RGB(A) itself.
    """
    old = Image.MAX_IMAGE_PIXELS
    # Pillow's decompression-bomb guard (89 MP) would drop a 16384^2 texture, which the GPU takes: our own cap
    # (limits.MAX_IMAGE_PIXELS), checked on the header before anything is decoded, replaces it
    Image.MAX_IMAGE_PIXELS = None
    try:
        with Image.open(path) as im:
            w, h = im.size
            limits.MAX_IMAGE_PIXELS.check(w * h, str(path), f"a {w}x{h} image", f"downscale the file (textures above "
                                          f"{TEXTURE_LIMIT}x{TEXTURE_LIMIT} are downscaled to it anyway)")
            im.seek(0)  # animated GIF, multi-page TIFF: the first frame
            mode = im.mode
            if mode in ("L", "RGB", "P") and "transparency" in im.info:
                im = im.convert("RGBA")  # a palette or colour-key transparency: a real alpha channel
            elif mode not in _AS_IS:
                im = im.convert(_CONVERT.get(mode, "RGBA"))
            img = np.array(im)  # a copy that owns its memory
    except AssetError:
        raise
    except Exception as exc:
        raise AssetError(f"{path}: cannot decode image ({type(exc).__name__}: {str(exc)[:200]})") from None
    finally:
        Image.MAX_IMAGE_PIXELS = old
    if img.dtype.byteorder not in ("=", "|"):  # big-endian 16-bit grey (I;16B)
        img = img.astype(img.dtype.newbyteorder("="))
    return img


def load_hdr_image(path) -> np.ndarray:
    """(H,W,3) float32 linear radiance from .hdr or .exr (or an LDR image, decoded from sRGB)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if not userpath.is_file(path):
        raise AssetError(f"{path}: file not found")
    if suffix in HDR_SUFFIXES:
        return read_hdr(path)
    if suffix in EXR_SUFFIXES:
        return read_exr(path)[:, :, :3]
    img = load_ldr(path)
    rgb = img[:, :, :3] if img.shape[2] >= 3 else np.repeat(img[:, :, :1], 3, axis=2)
    return srgb_to_linear(rgb.astype(np.float32) / 255.0)
