"""Fit the specular dominant direction of common/ibl.wgsl: t in r' = normalize(mix(r, n, t)).

For each (n.v, roughness) the true specular lobe of the F0 part of the split
sum, D G (1 - (1 - v.h)^5) / (4 n.v) over the hemisphere (GGX, Schlick-GGX
k = r^2 / 2), is compared with the prefiltered lobe read at r' (D(h) G1(n.l)
around r', with n = v = r', normalised to the same energy), over the whole
sphere (the prefiltered lobe does not know the horizon). t minimises the L2
distance between the two: the mean squared error of a single small bright
source at a uniformly random place. Then t = alpha^(p0 + p1 n.v + p2 n.v alpha)
is fitted (minimax) to the table; the shader's constants come from here.

    .venv/bin/python tools/fit_ibl_dominant.py [--coarse]

About 4 minutes on two cores (--coarse: a quarter of that, a coarser sphere grid).
"""

from __future__ import annotations

import argparse
import math

import numpy as np


def sphere_grid(w: int):
    # pole along +y, perpendicular to the plane of incidence (xz), so the lobes sit in the fine equatorial band
    h = w // 2
    th = (np.arange(h) + 0.5) / h * np.pi
    ph = (np.arange(w) + 0.5) / w * 2 * np.pi
    t, p = np.meshgrid(th, ph, indexing="ij")
    d = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], -1).reshape(-1, 3)
    dw = (np.sin(t) * (np.pi / h) * (2 * np.pi / w)).reshape(-1)
    return d, dw


def ggx(n_dot_h, a2):
    return a2 / (np.pi * (n_dot_h * n_dot_h * (a2 - 1) + 1) ** 2)


def true_lobe(d, dw, nv, r):
    a2, k = r ** 4, r * r / 2
    v = np.array([math.sqrt(1 - nv * nv), 0.0, nv])
    nl = d[:, 2]
    h = d + v
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    g = np.where(nl > 0, nl / (np.maximum(nl, 0) * (1 - k) + k), 0.0) * nv / (nv * (1 - k) + k)
    fc = (1 - np.clip(h @ v, 0, 1)) ** 5
    return np.where(nl > 0, ggx(np.clip(h[:, 2], 0, 1), a2) * g / (4 * nv), 0.0) * (1 - fc) * dw


def prefilter_lobe(d, dw, c, r):
    a2, k = r ** 4, r * r / 2
    cl = d @ c
    h = d + c
    h /= np.maximum(np.linalg.norm(h, axis=1, keepdims=True), 1e-30)
    w = np.where(cl > 0, ggx(np.clip(h @ c, 0, 1), a2) * cl / (np.maximum(cl, 0) * (1 - k) + k), 0.0) * dw
    return w / w.sum()


def best_t(d, dw, nv, r):
    lobe = true_lobe(d, dw, nv, r)
    v = np.array([math.sqrt(1 - nv * nv), 0.0, nv])
    refl = 2 * nv * np.array([0.0, 0.0, 1.0]) - v

    def err(t):
        c = (1 - t) * refl + t * np.array([0.0, 0.0, 1.0])
        c /= np.linalg.norm(c)
        return np.sum((prefilter_lobe(d, dw, c, r) * lobe.sum() - lobe) ** 2 / dw)

    lo, hi, g = 0.0, 1.0, (math.sqrt(5) - 1) / 2
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    fa, fb = err(a), err(b)
    for _ in range(18):  # golden section
        if fa < fb:
            hi, b, fb = b, a, fa
            a = hi - g * (hi - lo)
            fa = err(a)
        else:
            lo, a, fa = a, b, fb
            b = lo + g * (hi - lo)
            fb = err(b)
    return (lo + hi) / 2


def fit(nv, r, t):
    alpha = r * r

    def f(p):
        return alpha ** (p[0] + p[1] * nv + p[2] * nv * alpha)

    def cost(p):
        return np.abs(f(p) - t).max()

    # Nelder-Mead on the maximum error
    s = [np.array([0.575, 2.5, -3.0])] + [np.array([0.575, 2.5, -3.0]) + 0.3 * e for e in np.eye(3)]
    fs = [cost(x) for x in s]
    for _ in range(3000):
        o = np.argsort(fs)
        s, fs = [s[i] for i in o], [fs[i] for i in o]
        c = np.mean(s[:-1], 0)
        xr = 2 * c - s[-1]
        fr = cost(xr)
        if fr < fs[0]:
            xe = 3 * c - 2 * s[-1]
            fe = cost(xe)
            s[-1], fs[-1] = (xe, fe) if fe < fr else (xr, fr)
        elif fr < fs[-2]:
            s[-1], fs[-1] = xr, fr
        else:
            xc = c + 0.5 * (s[-1] - c)
            fc = cost(xc)
            if fc < fs[-1]:
                s[-1], fs[-1] = xc, fc
            else:
                s = [s[0]] + [s[0] + 0.5 * (x - s[0]) for x in s[1:]]
                fs = [cost(x) for x in s]
    return s[0], fs[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--coarse", action="store_true")
    a = ap.parse_args()
    d, dw = sphere_grid(720 if a.coarse else 1440)
    rs = (0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 0.9)
    nvs = (0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9)
    rows = []
    print("L2-optimal t (rows n.v, columns roughness)")
    print("n.v   " + " ".join(f"{r:6.2f}" for r in rs))
    for nv in nvs:
        ts = [best_t(d, dw, nv, r) for r in rs]
        rows += [(nv, r, t) for r, t in zip(rs, ts)]
        print(f"{nv:5.2f} " + " ".join(f"{t:6.3f}" for t in ts), flush=True)
    nv, r, t = (np.array(x) for x in zip(*rows))
    p, e = fit(nv, r, t)
    print(f"t = alpha^({p[0]:.3f} + {p[1]:.3f} n.v + {p[2]:.3f} n.v alpha): max |error| {e:.3f}")


if __name__ == "__main__":
    main()
