"""Numpy mirror of ``common/tonemap.wgsl`` and ``passes/tonemap.wgsl``: the
test oracle for tone mapping and display encoding.

Colours are ``(..., 3)`` arrays; the dtype of the input is kept (float32 in,
float32 arithmetic out). Matrices are written as the WGSL writes them:
``v * mat3x3f(r0, r1, r2)`` is ``R v`` for the matrix with rows r0, r1, r2,
``mat3x3f(c0, c1, c2) * v`` is ``C v`` for the matrix with columns c0, c1, c2.
"""

from __future__ import annotations

import numpy as np

from .brdf import HALF_MAX, sanitize_hdr

OPERATORS = ("exposure", "reinhard", "aces", "agx", "neutral")  # index = TONEMAP_* in tonemap.wgsl
ENCODINGS = ("srgb", "gamma22")

# Hill 2016 (BakingLab ACES fitted): rows of the input and output matrices
ACES_INPUT = np.array([[0.59719, 0.35458, 0.04823], [0.07600, 0.90834, 0.01566], [0.02840, 0.13383, 0.83777]])
ACES_OUTPUT = np.array([[1.60475, -0.53108, -0.07367], [-0.10208, 1.10813, -0.00605], [-0.00327, -0.07276, 1.07602]])
# Sobotka 2023 AgX inset / outset, given as the WGSL's columns
AGX_INSET = np.array([[0.842479062253094, 0.0423282422610123, 0.0423756549057051],
                      [0.0784335999999992, 0.878468636469772, 0.0784336],
                      [0.0792237451477643, 0.0791661274605434, 0.879142973793104]]).T
AGX_OUTSET = np.array([[1.19687900512017, -0.0528968517574562, -0.0529716355144438],
                       [-0.0980208811401368, 1.15190312990417, -0.0980434501171241],
                       [-0.0990297440797205, -0.0989611768448433, 1.15107367264116]]).T
AGX_MIN_EV = -12.47393
AGX_MAX_EV = 4.026069


def _c(c) -> np.ndarray:
    a = np.asarray(c)
    return a if a.dtype.kind == "f" else a.astype(np.float64)


def mix(a, b, t):
    """WGSL mix: a (1 - t) + b t."""
    return a * (1.0 - t) + b * t


def _mul(m: np.ndarray, c: np.ndarray) -> np.ndarray:
    """m @ c for each colour (m as a matrix acting on column vectors), in c's dtype."""
    return c @ m.T.astype(c.dtype)


def tonemap_exposure(c) -> np.ndarray:
    # The original's exposure operator: 1 - exp(-c) (LearnOpenGL, HDR)
    return 1.0 - np.exp(-_c(c))


def tonemap_reinhard(c) -> np.ndarray:
    # Reinhard et al. 2002, "Photographic Tone Reproduction for Digital Images" (simple global operator)
    c = _c(c)
    return c / (1.0 + c)


def tonemap_aces(c) -> np.ndarray:
    # Hill 2016, "ACES fitted" (BakingLab): sRGB -> ACES AP1-ish, RRT+ODT curve fit, back to sRGB
    v = _mul(ACES_INPUT, _c(c))
    a = v * (v + 0.0245786) - 0.000090537
    b = v * (0.983729 * v + 0.4329510) + 0.238081
    return np.clip(_mul(ACES_OUTPUT, a / b), 0.0, 1.0)


def agx_contrast(x) -> np.ndarray:
    # bwrensch, "AgX minimal": 6th-order fit of Blender AgX's default contrast curve
    x2 = x * x
    x4 = x2 * x2
    return 15.5 * x4 * x2 - 40.14 * x4 * x + 31.96 * x4 - 6.868 * x2 * x + 0.4298 * x2 + 0.1191 * x - 0.00232


def tonemap_agx(c) -> np.ndarray:
    # Sobotka 2023, AgX base (Blender 4.0) with the "AgX minimal" contrast fit; linear out (2.2 curve undone)
    c = _c(c)
    v = _mul(AGX_INSET, np.maximum(c, 1e-10))
    v = np.clip(np.log2(np.maximum(v, 1e-10)), AGX_MIN_EV, AGX_MAX_EV)
    v = (v - AGX_MIN_EV) / (AGX_MAX_EV - AGX_MIN_EV)
    v = agx_contrast(v)
    v = np.clip(_mul(AGX_OUTSET, np.clip(v, 0.0, 1.0)), 0.0, 1.0)
    return np.power(v, 2.2)


def tonemap_neutral(c_in) -> np.ndarray:
    # Khronos 2024, "PBR Neutral" tone mapper (reference implementation's constants)
    c = _c(c_in)
    start = 0.8 - 0.04
    desat = 0.15
    x = c.min(axis=-1, keepdims=True)
    offset = np.where(x < 0.08, x - 6.25 * x * x, 0.04)
    c = c - offset
    peak = c.max(axis=-1, keepdims=True)
    d = 1.0 - start
    with np.errstate(divide="ignore", invalid="ignore"):
        new_peak = 1.0 - d * d / (peak + d - start)
        scaled = c * (new_peak / peak)
        g = 1.0 - 1.0 / (desat * (peak - new_peak) + 1.0)
        compressed = mix(scaled, new_peak, g)
    return np.clip(np.where(peak < start, c, compressed), 0.0, 1.0).astype(c.dtype)


_FUNCS = {"exposure": tonemap_exposure, "reinhard": tonemap_reinhard, "aces": tonemap_aces, "agx": tonemap_agx, "neutral": tonemap_neutral}


def tonemap(op, c) -> np.ndarray:
    """Dispatch by name or TONEMAP_* index (tonemap.wgsl ``tonemap``; unknown index -> neutral, as its default)."""
    name = op if isinstance(op, str) else OPERATORS[min(int(op), len(OPERATORS) - 1)]
    return _FUNCS[name](c)


def encode_srgb(c) -> np.ndarray:
    # IEC 61966-2-1 sRGB encoding
    x = np.clip(_c(c), 0.0, 1.0)
    return np.where(x <= 0.0031308, x * 12.92, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def encode_gamma22(c) -> np.ndarray:
    # The original's display encoding: pow(c, 1/2.2)
    return np.power(np.clip(_c(c), 0.0, 1.0), 1.0 / 2.2)


def encode_display(encoding, c) -> np.ndarray:
    """By name or index (tonemap.wgsl ``encode_display``: 1 = gamma22, anything else sRGB)."""
    if encoding in ("gamma22", 1):
        return encode_gamma22(c)
    return encode_srgb(c)


def tonemap_pass(hdr, operator: str = "aces", encoding: str = "srgb", exposure: float = 1.0) -> np.ndarray:
    """passes/tonemap.wgsl without bloom: sanitize, x exposure, operator, display encoding -> [0, 1] floats."""
    c = sanitize_hdr(_c(hdr)[..., :3])
    return encode_display(encoding, tonemap(operator, c * exposure))


def to_unorm8(x) -> np.ndarray:
    """What an rgba8unorm target stores for x: round(clamp(x, 0, 1) * 255)."""
    return np.rint(np.clip(x, 0.0, 1.0) * 255.0).astype(np.uint8)


__all__ = [
    "OPERATORS", "ENCODINGS", "HALF_MAX", "tonemap_exposure", "tonemap_reinhard", "tonemap_aces", "tonemap_agx",
    "tonemap_neutral", "tonemap", "encode_srgb", "encode_gamma22", "encode_display", "tonemap_pass", "to_unorm8",
]
