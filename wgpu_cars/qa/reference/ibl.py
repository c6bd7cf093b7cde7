"""Numpy references for image-based lighting: the split-sum BRDF LUT and cosine-weighted irradiance.

These are the oracles of tests/gpu/test_ibl.py and of the LUT error table in
docs/accuracy.md: the same integrals as ``passes/ibl_brdf_lut.wgsl`` and
``passes/ibl_irradiance.wgsl``, evaluated with many more samples.
"""

from __future__ import annotations

import numpy as np

from ...scene.environment import equirect_directions
from . import brdf as R


def brdf_lut(size: int, samples: int = 16384, chunk: int = 4096) -> np.ndarray:
    """(size, size, 2) split-sum (A, B) at texel centres: x = n.v, y = roughness (Karis 2013, k = r^2/2)."""
    nv = (np.arange(size) + 0.5) / size
    rough = (np.arange(size) + 0.5) / size
    out = np.zeros((size, size, 2))
    n = np.array([0.0, 0.0, 1.0])
    for y, r in enumerate(rough):
        v = np.stack([np.sqrt(1.0 - nv * nv), np.zeros_like(nv), nv], axis=1)  # (size, 3)
        k = float(R.k_ibl(r))
        acc = np.zeros((size, 2))
        for start in range(0, samples, chunk):
            i = np.arange(start, min(samples, start + chunk))
            xi = R.hammersley(i, samples).astype(np.float64)  # (c, 2)
            h = R.importance_sample_GGX(xi, np.broadcast_to(n, (len(i), 3)), np.full(len(i), r)).astype(np.float64)  # (c, 3)
            vdh = np.clip(v @ h.T, 0.0, 1.0)  # (size, c)
            l = 2.0 * vdh[..., None] * h[None] - v[:, None, :]  # (size, c, 3)
            ndl = np.clip(l[..., 2], 0.0, 1.0)
            ndh = np.clip(h[:, 2], 0.0, 1.0)[None]
            ok = ndl > 0.0
            g = R.G_Smith(nv[:, None], ndl, k)
            g_vis = np.where(ok, g * vdh / np.maximum(ndh * nv[:, None], 1e-8), 0.0)
            fc = (1.0 - vdh) ** 5
            acc[:, 0] += np.sum((1.0 - fc) * g_vis, axis=1)
            acc[:, 1] += np.sum(fc * g_vis, axis=1)
        out[y] = acc / samples
    return out


def split_sum_ab(n_dot_v: np.ndarray, roughness: float, samples: int = 4096) -> np.ndarray:
    """(len(n_dot_v), 2) split-sum A, B at these n.v and one roughness: :func:`brdf_lut`'s integral off the texel grid."""
    nv = np.clip(np.asarray(n_dot_v, np.float64), R.MIN_N_DOT_V, 1.0)
    v = np.stack([np.sqrt(1.0 - nv * nv), np.zeros_like(nv), nv], axis=1)
    i = np.arange(samples)
    h = R.importance_sample_GGX(R.hammersley(i, samples).astype(np.float64), np.broadcast_to([0.0, 0.0, 1.0], (samples, 3)),
                                np.full(samples, float(roughness))).astype(np.float64)
    vdh = np.clip(v @ h.T, 0.0, 1.0)
    ndl = np.clip(2.0 * vdh * h[None, :, 2] - v[:, 2:3], 0.0, 1.0)
    g = R.G_Smith(nv[:, None], ndl, float(R.k_ibl(roughness)))
    g_vis = np.where(ndl > 0, g * vdh / np.maximum(h[None, :, 2] * nv[:, None], 1e-8), 0.0)
    fc = (1.0 - vdh) ** 5
    return np.stack([np.sum((1.0 - fc) * g_vis, 1), np.sum(fc * g_vis, 1)], axis=1) / samples


def dominant_t(n_dot_v, alpha, f0_a, b) -> np.ndarray:
    """common/ibl.wgsl ``ibl_dominant_direction``'s t: how far the lookup leans from r towards n."""
    n_dot_v, alpha = np.asarray(n_dot_v, np.float64), np.asarray(alpha, np.float64)
    t_a = np.power(alpha, 0.541 + 3.669 * n_dot_v - 4.446 * n_dot_v * alpha)
    return np.clip(t_a * f0_a / np.maximum(f0_a + b, 1e-6), 0.0, 1.0)


def diffuse_fresnel(n_dot_v) -> np.ndarray:
    """common/ibl.wgsl ``ibl_diffuse_fresnel``: 1 - c(n.v), the fit of 1 - the cosine-weighted mean of (1 - v.h)^5."""
    return 1.0 - 0.0277 * np.power(1.0 - np.asarray(n_dot_v, np.float64), 2.52)


def diffuse_fresnel_integral(n_dot_v: float, n: int = 1024) -> float:
    """1 - (1/pi) integral over the hemisphere of (1 - v.h)^5 (n.l) dl, by the midpoint rule in (theta, phi)."""
    th = (np.arange(n) + 0.5) / n * (np.pi / 2)
    ph = (np.arange(2 * n) + 0.5) / (2 * n) * (2 * np.pi)
    t, p = np.meshgrid(th, ph, indexing="ij")
    l = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    v = np.array([np.sqrt(1.0 - n_dot_v * n_dot_v), 0.0, n_dot_v])
    v_dot_h = np.sqrt(np.clip((1.0 + l @ v) / 2.0, 0.0, 1.0))  # h = (v + l) / |v + l|
    dw = np.sin(t) * (np.pi / 2 / n) * (np.pi / n)
    return 1.0 - float(np.sum((1.0 - v_dot_h) ** 5 * l[..., 2] * dw) / np.pi)


def texels(env) -> tuple:
    """Every texel of an equirectangular environment: unit directions (T, 3), solid angles (T,), radiance (T, 3)."""
    img = env.image.astype(np.float64)
    h, w = img.shape[:2]
    d = equirect_directions(h, w).reshape(-1, 3)
    theta = (np.arange(h) + 0.5) / h * np.pi
    omega = np.repeat((np.sin(theta) * (np.pi / h) * (2 * np.pi / w))[:, None], w, axis=1).reshape(-1)
    return d, omega, img.reshape(-1, 3)


def prefilter_brute_force(env, directions: np.ndarray, roughness: float, chunk: int = 64) -> np.ndarray:
    """The prefiltered radiance of ``passes/ibl_prefilter.wgsl`` at unit directions (N,3), over every texel of an
    equirectangular environment: sum of L D(h) G1(n.l) dOmega / sum of D(h) G1(n.l) dOmega, with n = v = the direction
    (GGX D with alpha = roughness^2, Schlick-GGX G1 with k = roughness^2 / 2)."""
    d, omega, L = texels(env)
    r = float(R.clamp_roughness(roughness))
    alpha = r * r
    k = float(R.k_ibl(r))
    out = np.zeros((len(directions), 3))
    for s in range(0, len(directions), chunk):
        n = np.asarray(directions[s:s + chunk], np.float64)
        nl = n @ d.T  # (c, texels)
        hv = n[:, None, :] + d[None]
        n_dot_h = np.clip(np.sum(n[:, None, :] * hv, -1) / np.maximum(np.linalg.norm(hv, axis=-1), 1e-30), 0.0, 1.0)
        wgt = np.where(nl > 0, R.D_GGX(n_dot_h, alpha) * R.G1_SchlickGGX(np.clip(nl, 0.0, 1.0), k), 0.0) * omega[None]
        out[s:s + chunk] = (wgt @ L) / np.maximum(wgt.sum(axis=1, keepdims=True), 1e-300)
    return out


def irradiance_brute_force(env, directions: np.ndarray) -> np.ndarray:
    """(1/pi) * integral L cos over every texel of an equirectangular environment, for unit directions (N,3)."""
    d, omega, L = texels(env)
    cos = np.clip(directions @ d.T, 0.0, None)  # (N, texels)
    return (cos * omega[None]) @ L / np.pi
