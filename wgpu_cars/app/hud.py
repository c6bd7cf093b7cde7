"""HUD text to pixels: lines of text -> a premultiplied RGBA image for the present blit.

Text is rasterised on the CPU with Pillow's built-in font (Pillow is already
installed as imageio's dependency; it has a scalable default font from 10.1 and
a bitmap one before), about four times a second, and uploaded as one small
texture: no font atlas, no glyph quads. The image is white text with a one-pixel
shadow on a translucent dark box, readable over any frame.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from PIL import Image, ImageDraw, ImageFont

PAD = 4
BOX_ALPHA = 0.55


@lru_cache(maxsize=4)
def font(size: int = 12):
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: the fixed-size bitmap font
        return ImageFont.load_default()


def text_width(text: str, size: int = 12) -> float:
    """Width of ``text`` in pixels."""
    f = font(size)
    return float(f.getlength(text)) if hasattr(f, "getlength") else float(f.getsize(text)[0])


def line_height(size: int = 12) -> int:
    l, t, r, b = font(size).getbbox("Ag|")
    return int(b) + 2


def render(lines: list[str], size: int = 12, max_width: int | None = None) -> np.ndarray | None:
    """Premultiplied RGBA uint8 (H, W, 4), or None for no lines; at most ``max_width`` pixels wide."""
    lines = [ln for ln in lines if ln is not None]
    if not lines:
        return None
    f = font(size)
    lh = line_height(size)
    widths = [text_width(ln, size) for ln in lines]
    w = int(np.ceil(max(widths))) + 2 * PAD + 1
    if max_width is not None:
        w = max(1, min(w, int(max_width)))
    h = lh * len(lines) + 2 * PAD
    text = Image.new("L", (w, h), 0)
    shadow = Image.new("L", (w, h), 0)
    dt, ds = ImageDraw.Draw(text), ImageDraw.Draw(shadow)
    for i, ln in enumerate(lines):
        y = PAD + i * lh
        ds.text((PAD + 1, y + 1), ln, fill=255, font=f)
        dt.text((PAD, y), ln, fill=255, font=f)
    t = np.asarray(text, dtype=np.float32) / 255.0
    s = np.asarray(shadow, dtype=np.float32) / 255.0
    # layers, back to front: dark box, black shadow, white text ("over", premultiplied)
    a = BOX_ALPHA + s * (1.0 - BOX_ALPHA)
    rgb = t
    a = t + a * (1.0 - t)
    out = np.empty((h, w, 4), dtype=np.uint8)
    out[:, :, :3] = np.clip(np.rint(rgb * 255.0), 0, 255).astype(np.uint8)[:, :, None]
    out[:, :, 3] = np.clip(np.rint(a * 255.0), 0, 255).astype(np.uint8)
    return out
