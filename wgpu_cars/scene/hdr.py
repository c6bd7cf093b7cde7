"""Radiance RGBE (``.hdr``) reading and writing in numpy.

Supports the ``32-bit_rle_rgbe`` format with both scanline encodings: the
"new" adaptive run-length scheme (per channel runs, scanline width 8..32767)
and flat, uncompressed RGBE. Orientation ``-Y H +X W`` (the standard one) is
required; other orientations are flipped into it.
"""

from __future__ import annotations

import contextlib
import re
from pathlib import Path

import numpy as np

from ..errors import AssetError

_RES = re.compile(rb"^([+-])([XY])\s+(\d+)\s+([+-])([XY])\s+(\d+)\s*$")


def _rgbe_to_float(rgbe: np.ndarray) -> np.ndarray:
    e = rgbe[..., 3].astype(np.int32)
    scale = np.where(e > 0, np.ldexp(1.0, e - 136), 0.0).astype(np.float32)  # 2^(e-128) / 256
    return (rgbe[..., :3].astype(np.float32) + 0.5) * scale[..., None] * (e > 0)[..., None]


def _decode_rle_scanline(data: bytes, pos: int, width: int, path, y: int) -> tuple[np.ndarray, int]:
    """One adaptive run-length scanline: per channel, runs (count > 128) and literal dumps."""
    line = np.empty((4, width), dtype=np.uint8)
    n = len(data)
    for ch in range(4):
        x = 0
        while x < width:
            if pos >= n:
                raise AssetError(f"{path}: truncated run-length data at scanline {y}")
            count = data[pos]
            pos += 1
            if count > 128:  # a run
                count -= 128
                if x + count > width:
                    raise AssetError(f"{path}: bad run-length data at scanline {y} (a run past the end of the line)")
                if pos >= n:
                    raise AssetError(f"{path}: truncated run-length data at scanline {y}")
                line[ch, x : x + count] = data[pos]
                pos += 1
            else:  # a literal dump
                if count == 0 or x + count > width:
                    raise AssetError(f"{path}: bad run-length data at scanline {y} (a dump of {count} at x = {x})")
                if pos + count > n:
                    raise AssetError(f"{path}: truncated run-length data at scanline {y}")
                line[ch, x : x + count] = np.frombuffer(data, np.uint8, count, pos)
                pos += count
            x += count
    return line.T, pos


def read_hdr(path) -> np.ndarray:
    """(H,W,3) float32 linear values."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise AssetError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if not (data.startswith(b"#?RADIANCE") or data.startswith(b"#?RGBE")):
        raise AssetError(f"{path}: not a Radiance .hdr file (missing '#?RADIANCE' signature)")
    pos = 0
    fmt_ok = False
    exposure = 1.0
    while True:
        end = data.find(b"\n", pos)
        if end < 0:
            raise AssetError(f"{path}: header has no resolution line")
        line = data[pos:end].strip()
        pos = end + 1
        if line.startswith(b"FORMAT="):
            if line != b"FORMAT=32-bit_rle_rgbe":
                raise AssetError(f"{path}: unsupported pixel format {line[7:].decode(errors='replace')!r} (only 32-bit_rle_rgbe)")
            fmt_ok = True
        elif line.startswith(b"EXPOSURE="):
            with contextlib.suppress(ValueError):
                exposure *= float(line[9:])
        elif line == b"":
            break
    end = data.find(b"\n", pos)
    m = _RES.match(data[pos:end].strip() if end >= 0 else b"")
    if not m:
        raise AssetError(f"{path}: bad resolution line {data[pos:end][:40]!r}")
    pos = end + 1
    s1, a1, n1, s2, a2, n2 = m.groups()
    if a1 == a2:
        raise AssetError(f"{path}: bad resolution line")
    h, w = (int(n1), int(n2)) if a1 == b"Y" else (int(n2), int(n1))
    if h < 1 or w < 1:
        raise AssetError(f"{path}: empty image {w}x{h}")
    del fmt_ok  # a missing FORMAT line means RGBE by convention
    rle_ok = 8 <= w <= 0x7FFF
    # the smallest possible scanline: 4 header bytes + one 2-byte run per 127 pixels per channel
    least = (4 + 8 * -(-w // 127)) if rle_ok else 4 * w
    if h * least > len(data) - pos:
        raise AssetError(f"{path}: truncated: a {w}x{h} image needs more than the {len(data) - pos} bytes of pixel data present")
    out = np.empty((h, w, 4), dtype=np.uint8)
    for y in range(h):
        if pos + 4 > len(data):
            raise AssetError(f"{path}: truncated pixel data at scanline {y} of {h}")
        head = data[pos : pos + 4]
        # Radiance's rule (color.c, freadscan): 2, 2, then a high byte < 128 marks a run-length scanline
        if rle_ok and head[0] == 2 and head[1] == 2 and head[2] < 128:
            if (head[2] << 8 | head[3]) != w:
                raise AssetError(f"{path}: scanline {y} is {head[2] << 8 | head[3]} pixels long, the image {w}")
            out[y], pos = _decode_rle_scanline(data, pos + 4, w, path, y)
        else:
            need = 4 * w
            if pos + need > len(data):
                raise AssetError(f"{path}: truncated pixel data at scanline {y} of {h}")
            out[y] = np.frombuffer(data, np.uint8, need, pos).reshape(w, 4)
            pos += need
    img = _rgbe_to_float(out)
    if a1 == b"X":  # column-major storage: transpose into rows
        img = img.reshape(w, h, 3).transpose(1, 0, 2)
    if (a1 == b"Y" and s1 == b"+") or (a1 == b"X" and s2 == b"+"):
        img = img[::-1]
    if (a1 == b"Y" and s2 == b"-") or (a1 == b"X" and s1 == b"-"):
        img = img[:, ::-1]
    if exposure != 1.0 and exposure > 0:
        img = img / exposure
    return np.ascontiguousarray(img, dtype=np.float32)


def float_to_rgbe(img: np.ndarray) -> np.ndarray:
    # NaN -> 0; +Inf and values past RGBE's range (exponent byte 255) -> its largest value
    rgb = np.clip(np.nan_to_num(np.asarray(img, dtype=np.float32)[..., :3], nan=0.0, posinf=1.0e38), 0.0, 1.0e38)
    m = rgb.max(axis=-1)
    mant, exp = np.frexp(m)
    ok = m > 1e-32
    scale = np.where(ok, mant * 256.0 / np.where(ok, m, 1.0), 0.0)
    out = np.zeros(rgb.shape[:-1] + (4,), np.uint8)
    out[..., :3] = np.clip(rgb * scale[..., None], 0, 255).astype(np.uint8)
    out[..., 3] = np.where(ok, exp + 128, 0).astype(np.uint8)
    return out


def write_hdr(path, img: np.ndarray, rle: bool = True) -> Path:
    """Write (H,W,3) float as .hdr; ``rle`` uses the adaptive run-length scheme.

    A plain write; the command line writes through :func:`wgpu_cars.output.write_image`, which is atomic.
    """
    path = Path(path)
    path.write_bytes(encode_hdr(img, rle))
    return path


def encode_hdr(img: np.ndarray, rle: bool = True) -> bytes:
    """The bytes of a .hdr file holding (H,W,3) float ``img``."""
    rgbe = float_to_rgbe(img)
    h, w = rgbe.shape[:2]
    chunks = [b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n", f"-Y {h} +X {w}\n".encode()]
    for y in range(h):
        row = rgbe[y]
        if not rle or not (8 <= w <= 0x7FFF):
            chunks.append(row.tobytes())
            continue
        chunks.append(bytes([2, 2, w >> 8, w & 0xFF]))
        for ch in range(4):
            chunks.append(_encode_channel(row[:, ch]))
    return b"".join(chunks)


def _encode_channel(v: np.ndarray) -> bytes:
    out = bytearray()
    i, n = 0, len(v)
    while i < n:
        # find a run of at least 4 equal bytes
        j = i
        while j < n:
            k = j
            while k < n and k - j < 127 and v[k] == v[j]:
                k += 1
            if k - j >= 4:
                break
            j += 1
        # literal dump from i to j
        while i < j:
            c = min(128, j - i)
            out.append(c)
            out += bytes(v[i : i + c])
            i += c
        if j < n:
            c = k - j
            out.append(128 + c)
            out.append(int(v[j]))
            i = k
    return bytes(out)
