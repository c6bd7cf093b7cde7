"""Numpy mirror of ``ibl.mode = fis``: filtered importance sampling of the prefiltered cube, per pixel.

The split sum (``common/ibl.wgsl`` ``ambient_ibl`` without ``IBL_FIS``) reads the prefiltered cube once, in one
direction, and multiplies by the LUT's directional albedo. ``ibl.mode = fis`` (``fis_specular``) instead
estimates the specular integral of each pixel,

    L_s(v) = integral over the hemisphere of F(v.h) D(h) G(v, l) / (4 n.v n.l) L(l) (n.l) dl,

with ``ibl.samples`` directions drawn from the GGX distribution of visible normals (Heitz 2018, "Sampling the
GGX Distribution of Visible Normals", JCGT 7(4)). Each sample reads the prefiltered cube at the level whose
filter lobe matches the solid angle the sample stands for (filtered importance sampling: Colbert and Krivanek
2007, GPU Gems 3 ch. 20) and is weighted by the integrand over its density:

    pdf(l) = G1(v) D(h) / (4 n.v)            (G1: the exact Smith masking of GGX, which the sampling follows)
    f (n.l) / pdf = F(v.h) G(v, l) / G1(v)   (G: the material model's Schlick-GGX Smith, k = r^2 / 2, per sample)

so the lobe's stretch at grazing angles and its cut by the horizon are integrated, not assumed; D cancels. The
Fresnel term is split as in the split sum, F = F0 (1 - Fc) + Fc with Fc = (1 - v.h)^5, and each half is
self-normalised with the LUT's exact half of the directional albedo: the result is F0 A L_A + B L_B, L_A the
radiance averaged with the weights (1 - Fc) G / G1 over the samples, L_B with Fc G / G1. A uniform
environment then gives exactly the split sum's F0 A + B at any sample count (the noise of the weights drops out;
measured: mean FLIP 0.050 against 0.052 of the plain estimate under the sky at 16 samples, the same at 64).

Which level. The sample stands for a solid angle Omega_s = 1 / (N pdf). Level m of the prefiltered cube holds
the environment convolved with the GGX lobe at normal incidence for roughness r_m (passes/ibl.py), a kernel
whose peak density is 1 / (4 pi alpha_m^2): call its solid angle 4 pi r_m^4. The sample reads the roughness
r_f with 4 pi r_f^4 = FIS_SPREAD (v.h) Omega_s, at the split sum's own lod r_f^(1 / LEVEL_EXPONENT) (M - 1),
and never wider than the surface's own lobe (r_f <= r, the split sum's level). The factor v.h: the reflected
lobe is narrower across the plane of incidence than along it by about v.h (the Jacobian of l = reflect(-v, h),
4 v.h, is 2 along it and 2 v.h across), and an isotropic filter has to follow its narrow side. FIS_SPREAD
(passes/shading.py) was measured, not derived: a GGX kernel's heavy tails blur far more than its peak says, so
GPU Gems' factor 4 (one lod up) put +10 % into the grazing bands of glossy gold under the room lit by small
windows; 0.5 is the best mean FLIP over both measurement environments (docs/accuracy.md, "IBL past the split
sum").

The sequence is the Hammersley set (radius coordinate (i + 1/2) / N, azimuth the radical inverse), shifted per
pixel modulo 1 in both coordinates by interleaved gradient noise (Jimenez 2014) of (x, y) and (y, x): a
Cranley-Patterson rotation, so each pixel's estimate is unbiased (the unit furnace test) and the error of
neighbours does not line up into bands.

The diffuse term and multiple scattering are the split sum's (irradiance x (1 - F0)(1 - c(n.v)), Fdez-Aguera
2019): the split sum's grazing error is in its specular term.

The functions mirror ``common/ibl.wgsl`` (names, clamps, order); ``cube_sample`` mirrors a trilinear
``textureSampleLevel`` on a cube with clamp-to-edge inside each face (the GPU filters across faces; the two
differ only within half a texel of a face edge).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...passes.shading import FIS_SPREAD, LEVEL_EXPONENT
from ...scene.environment import direction_to_cube
from . import brdf as R
from .ibl import diffuse_fresnel

# -- cube sampling --------------------------------------------------------------------------------------


def _bilinear(face_img: np.ndarray, face: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Bilinear lookup, clamp-to-edge within each face. face_img (6, S, S, C); face, s, t (...,)."""
    size = face_img.shape[1]
    x = s * size - 0.5
    y = t * size - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)[..., None]
    fy = (y - y0)[..., None]
    x0 = x0.astype(np.int64)
    y0 = y0.astype(np.int64)
    xa, xb = np.clip(x0, 0, size - 1), np.clip(x0 + 1, 0, size - 1)
    ya, yb = np.clip(y0, 0, size - 1), np.clip(y0 + 1, 0, size - 1)
    top = face_img[face, ya, xa] * (1 - fx) + face_img[face, ya, xb] * fx
    bot = face_img[face, yb, xa] * (1 - fx) + face_img[face, yb, xb] * fx
    return top * (1 - fy) + bot * fy


def cube_sample(mips: list, d: np.ndarray, lod: np.ndarray) -> np.ndarray:
    """``textureSampleLevel(cube, linear sampler, d, lod)``: mips[m] is (6, S_m, S_m, C); d (..., 3), lod (...,)."""
    d = np.asarray(d, np.float64)
    lod = np.clip(np.asarray(lod, np.float64), 0.0, len(mips) - 1)
    face, s, t = direction_to_cube(d)
    lo = np.floor(lod).astype(np.int64)
    frac = (lod - lo)[..., None]
    out = np.zeros(d.shape[:-1] + (mips[0].shape[-1],))
    for m in range(len(mips)):
        sel_lo = lo == m
        sel_hi = (lo + 1 == m) & (frac[..., 0] > 0)
        if sel_lo.any():
            out[sel_lo] += _bilinear(mips[m], face[sel_lo], s[sel_lo], t[sel_lo]) * (1 - frac[sel_lo])
        if sel_hi.any():
            out[sel_hi] += _bilinear(mips[m], face[sel_hi], s[sel_hi], t[sel_hi]) * frac[sel_hi]
    return out


# -- the sequence ---------------------------------------------------------------------------------------


def _ign(x, y):
    f = 0.06711056 * x + 0.00583715 * y
    return np.mod(52.9829189 * (f - np.floor(f)), 1.0)


def pixel_shift(px: np.ndarray) -> np.ndarray:
    """common/ibl.wgsl ``fis_shift``: (..., 2) the toroidal shift of this pixel's sequence at pixel centres px (..., 2),
    interleaved gradient noise (Jimenez 2014) of (x, y) and of (y, x)."""
    px = np.floor(np.asarray(px, np.float64)) + 0.5
    return np.stack([_ign(px[..., 0], px[..., 1]), _ign(px[..., 1], px[..., 0])], -1)


def fis_sequence(samples: int) -> np.ndarray:
    """(samples, 2) Hammersley points, the radius coordinate first at (i + 1/2) / N (common/ibl.wgsl ``fis_xi``)."""
    i = np.arange(samples)
    h = R.hammersley(i, samples)
    return np.stack([(i + 0.5) / samples, h[:, 1]], -1)


# -- the estimator --------------------------------------------------------------------------------------


def G1_smith_ggx(n_dot_x, alpha2):
    """Exact Smith masking of GGX (Walter et al. 2007): 2 n.x / (n.x + sqrt(alpha^2 + (1 - alpha^2) n.x^2))."""
    return 2.0 * n_dot_x / (n_dot_x + np.sqrt(alpha2 + (1.0 - alpha2) * n_dot_x * n_dot_x))


def tangent_frame(n: np.ndarray, v: np.ndarray):
    """(t, b): t along v's projection on the tangent plane (any tangent when v = n), b = n x t (ibl.wgsl ``fis_frame``)."""
    n_dot_v = np.sum(n * v, -1, keepdims=True)
    t = v - n * n_dot_v
    tl = np.linalg.norm(t, axis=-1, keepdims=True)
    up = np.where(np.abs(n[..., 2:3]) < 0.999, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    alt = np.cross(up, n)
    alt /= np.linalg.norm(alt, axis=-1, keepdims=True)
    t = np.where(tl > 1e-4, t / np.maximum(tl, 1e-30), alt)
    return t, np.cross(n, t)


def sample_vndf(v_local: np.ndarray, alpha, u: np.ndarray) -> np.ndarray:
    """Heitz 2018 listing 1: a visible normal for the view v_local (..., 3) with z = n, alpha (...,), u (..., 2)."""
    a = np.asarray(alpha, np.float64)[..., None]
    vh = np.concatenate([a * v_local[..., :2], v_local[..., 2:3]], -1)
    vh /= np.linalg.norm(vh, axis=-1, keepdims=True)
    lensq = vh[..., 0] ** 2 + vh[..., 1] ** 2
    t1 = np.where((lensq > 0)[..., None], np.stack([-vh[..., 1], vh[..., 0], np.zeros_like(lensq)], -1)
                  / np.sqrt(np.maximum(lensq, 1e-30))[..., None], np.array([1.0, 0.0, 0.0]))
    t2 = np.cross(vh, t1)
    r = np.sqrt(u[..., 0])
    phi = 2.0 * math.pi * u[..., 1]
    p1 = r * np.cos(phi)
    p2 = r * np.sin(phi)
    s = 0.5 * (1.0 + vh[..., 2])
    p2 = (1.0 - s) * np.sqrt(np.maximum(1.0 - p1 * p1, 0.0)) + s * p2
    nh = p1[..., None] * t1 + p2[..., None] * t2 + np.sqrt(np.maximum(1.0 - p1 * p1 - p2 * p2, 0.0))[..., None] * vh
    ne = np.concatenate([a * nh[..., :2], np.maximum(nh[..., 2:3], 0.0)], -1)
    return ne / np.maximum(np.linalg.norm(ne, axis=-1, keepdims=True), 1e-30)


def fis_lod(pdf, v_dot_h, samples: int, roughness, max_lod: float, spread: float = FIS_SPREAD, level_exponent: float = LEVEL_EXPONENT):
    """The prefiltered cube's lod for a sample of density ``pdf`` with half vector at ``v_dot_h`` (ibl.wgsl, the
    ``omega`` and ``r_f`` of ``fis_specular``; module docstring): the level whose lobe, 4 pi r_f^4, covers
    ``spread`` x v.h x the solid angle the sample stands for, at most the surface's own ``roughness``."""
    omega = spread * np.maximum(v_dot_h, 1e-4) / (samples * np.maximum(pdf, 1e-30) * 4.0 * math.pi)
    r_f = np.clip(np.sqrt(np.sqrt(omega)), 1e-4, np.asarray(roughness, np.float64))
    return np.power(r_f, 1.0 / level_exponent) * max_lod


@dataclass
class FisSums:
    """The sums of ibl.wgsl ``fis_specular``'s loop over N, per pixel: ``a``, ``b`` (P, 3) the two halves of the
    plain importance-sampling estimate (F0 a + b), ``w_a``, ``w_b`` (P,) the same with the radiance 1 (their
    expected values: the split sum's A and B)."""

    a: np.ndarray
    b: np.ndarray
    w_a: np.ndarray
    w_b: np.ndarray


def fis_sums(n, v, roughness, lookup, samples: int, max_lod: float, px=None, spread: float = FIS_SPREAD, chunk: int = 4096) -> FisSums:
    """The loop of ibl.wgsl ``fis_specular``.

    n, v (P, 3) unit vectors; roughness (P,); ``lookup(dirs (M, 3), lod (M,)) -> (M, 3)`` reads the prefiltered
    cube (world directions; the caller turns them into the environment's frame); ``px`` (P, 2) pixel positions
    for the per-pixel shift of the sequence (None: no shift, the plain Hammersley set).
    """
    n = np.asarray(n, np.float64)
    v = np.asarray(v, np.float64)
    P = len(n)
    r = R.clamp_roughness(np.asarray(roughness, np.float64))
    alpha = r * r
    alpha2 = alpha * alpha
    k = R.k_ibl(r)
    xi = fis_sequence(samples)
    a_out = np.zeros((P, 3))
    b_out = np.zeros((P, 3))
    wa_out = np.zeros(P)
    wb_out = np.zeros(P)
    for s0 in range(0, P, chunk):
        sl = slice(s0, min(P, s0 + chunk))
        nn, vv = n[sl], v[sl]
        m = len(nn)
        n_dot_v = np.clip(np.sum(nn * vv, -1), R.MIN_N_DOT_V, 1.0)
        t, b = tangent_frame(nn, vv)
        v_local = np.stack([np.sum(vv * t, -1), np.sum(vv * b, -1), n_dot_v], -1)
        shift = np.zeros((m, 2)) if px is None else pixel_shift(np.asarray(px)[sl])
        u = np.mod(xi[None] + shift[:, None], 1.0)
        hl = sample_vndf(np.broadcast_to(v_local[:, None], (m, samples, 3)), np.broadcast_to(alpha[sl, None], (m, samples)), u)
        h = hl[..., 0:1] * t[:, None] + hl[..., 1:2] * b[:, None] + hl[..., 2:3] * nn[:, None]
        v_dot_h = np.clip(np.sum(vv[:, None] * h, -1), 0.0, 1.0)
        l = 2.0 * v_dot_h[..., None] * h - vv[:, None]
        n_dot_l = np.sum(nn[:, None] * l, -1)
        n_dot_h = np.clip(hl[..., 2], 0.0, 1.0)
        ok = n_dot_l > 0.0
        g1v = G1_smith_ggx(n_dot_v, alpha2[sl])[:, None]
        pdf = g1v * np.maximum(R.D_GGX(n_dot_h, alpha[sl, None]), 1e-8) / (4.0 * n_dot_v[:, None])
        w = np.where(ok, R.G_Smith(n_dot_v[:, None], np.clip(n_dot_l, 0.0, 1.0), k[sl, None]) / g1v, 0.0)
        lod = fis_lod(pdf, v_dot_h, samples, r[sl, None], max_lod, spread)
        L = np.zeros((m, samples, 3))
        L[ok] = lookup(l[ok], lod[ok])
        fc = (1.0 - v_dot_h) ** 5
        a_out[sl] = np.sum(((1.0 - fc) * w)[..., None] * L, 1) / samples
        b_out[sl] = np.sum((fc * w)[..., None] * L, 1) / samples
        wa_out[sl] = np.sum((1.0 - fc) * w, 1) / samples
        wb_out[sl] = np.sum(fc * w, 1) / samples
    return FisSums(a_out, b_out, wa_out, wb_out)


def fis_specular(sums: FisSums, f0, ab) -> np.ndarray:
    """ibl.wgsl ``fis_specular``'s result (P, 3): F0 A L_A + B L_B, the LUT's (A, B) ``ab`` (P, 2) times the radiance
    averaged with each half's weights (self-normalised; 0 where every sample fell below the horizon)."""
    ab = np.asarray(ab, np.float64)
    la = sums.a / np.maximum(sums.w_a, 1e-30)[:, None]
    lb = sums.b / np.maximum(sums.w_b, 1e-30)[:, None]
    return np.asarray(f0, np.float64) * ab[:, :1] * la + ab[:, 1:2] * lb


def lut_sample(lut: np.ndarray, n_dot_v, roughness) -> np.ndarray:
    """(P, 2) ``textureSampleLevel(t_brdf_lut, linear clamp, (n.v, roughness), 0)`` of a (size, size, 2) LUT
    (x = n.v, y = roughness)."""
    size_y, size_x = lut.shape[:2]
    x = np.asarray(n_dot_v, np.float64) * size_x - 0.5
    y = np.asarray(roughness, np.float64) * size_y - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    xa, xb = np.clip(x0, 0, size_x - 1).astype(int), np.clip(x0 + 1, 0, size_x - 1).astype(int)
    ya, yb = np.clip(y0, 0, size_y - 1).astype(int), np.clip(y0 + 1, 0, size_y - 1).astype(int)
    top = lut[ya, xa] * (1 - fx) + lut[ya, xb] * fx
    bot = lut[yb, xa] * (1 - fx) + lut[yb, xb] * fx
    return top * (1 - fy) + bot * fy


def ambient_fis(n, v, albedo, roughness, metallic, irradiance, spec, ab, multiscatter: bool = False, specular=R.DEFAULT_SPECULAR):
    """ibl.wgsl ``ambient_ibl`` with IBL_FIS, given the specular term (:func:`fis_specular`), the irradiance at n and
    the LUT's (A, B) ``ab`` (P, 2): the split sum's diffuse and, with ``multiscatter``, its energy compensation."""
    n_dot_v = np.clip(np.sum(n * v, -1), R.MIN_N_DOT_V, 1.0)
    metallic = np.asarray(metallic, np.float64)[:, None]
    f0 = R.f0_from(albedo, metallic[:, 0], specular)
    ab = np.asarray(ab, np.float64)
    fss_ess = f0 * ab[:, :1] + ab[:, 1:2]
    diffuse_color = albedo * (1.0 - metallic)
    if multiscatter:
        ess = ab[:, :1] + ab[:, 1:2]
        ems = 1.0 - ess
        f_avg = f0 + (1.0 - f0) / 21.0
        fms = fss_ess * f_avg / (1.0 - ems * f_avg)
        kd = diffuse_color * (1.0 - fss_ess - fms * ems)
        return spec + (fms * ems + kd) * irradiance
    kd = (1.0 - f0) * diffuse_fresnel(n_dot_v)[:, None] * (1.0 - metallic)
    return kd * albedo * irradiance + spec
