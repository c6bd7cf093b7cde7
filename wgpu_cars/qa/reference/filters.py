"""Numpy mirror of ``passes/post.wgsl``: the original's screen-quad filters.

Images are ``(H, W, C)`` arrays of display-encoded values in [0, 1] (only
the first three channels are filtered); the output is RGB, clamped to
[0, 1] as the pass's rgba8unorm target stores it.
"""

from __future__ import annotations

import numpy as np

FILTERS = ("grayscale", "inverse", "sharpen")  # FILTER = index + 1 in post.wgsl

REC709 = np.array([0.2126, 0.7152, 0.0722])
# LearnOpenGL "Framebuffers" sharpen kernel, one texel apart
SHARPEN = np.array([[-1.0, -1.0, -1.0], [-1.0, 9.0, -1.0], [-1.0, -1.0, -1.0]])


def _rgb(img) -> np.ndarray:
    a = np.asarray(img)
    a = a if a.dtype.kind == "f" else a.astype(np.float64)
    return a[..., :3]


def grayscale(img) -> np.ndarray:
    # LearnOpenGL "Framebuffers": Rec. 709 weighted grayscale
    c = _rgb(img)
    g = c @ REC709.astype(c.dtype)
    return np.clip(np.repeat(g[..., None], 3, axis=-1), 0.0, 1.0)


def inverse(img) -> np.ndarray:
    # LearnOpenGL "Framebuffers": inversion, 1 - c
    return np.clip(1.0 - _rgb(img), 0.0, 1.0)


def sharpen(img) -> np.ndarray:
    # LearnOpenGL "Framebuffers": 3x3 sharpen kernel; edge texels repeat (post.wgsl clamps the fetch)
    c = _rgb(img)
    h, w = c.shape[:2]
    pad = np.pad(c, ((1, 1), (1, 1), (0, 0)), mode="edge")
    out = np.zeros_like(c)
    for dy in range(3):
        for dx in range(3):
            out = out + SHARPEN[dy, dx] * pad[dy : dy + h, dx : dx + w]
    return np.clip(out, 0.0, 1.0)


_FUNCS = {"grayscale": grayscale, "inverse": inverse, "sharpen": sharpen}


def post_filter(name: str, img) -> np.ndarray:
    """The post pass by filter name (settings ``post.filter``)."""
    try:
        return _FUNCS[name](img)
    except KeyError:
        raise ValueError(f"unknown post filter {name!r}; valid: {', '.join(FILTERS)}") from None
