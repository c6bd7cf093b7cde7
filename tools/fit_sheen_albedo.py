"""Fit E_sheen(mu, r), the directional albedo of KHR_materials_sheen's Charlie lobe, for common/layers.wgsl.

E(mu, r) = int D_Charlie(n.h) V_Charlie(n.v, n.l) (n.l) dl over the hemisphere is tabulated by a midpoint rule
(wgpu_cars/qa/reference/brdf.py ``sheen_albedo_quadrature``) at 25 values of mu in [0.02, 1] and 15 of the sheen
roughness r in [0.07, 1] (the shader's floor), then fitted by least squares to

    E = exp(A + B mu / r + C sqrt(mu)) + D,   A, B, C, D quartics in sqrt(r)

(the exponential in mu / r follows the lobe, which hugs the horizon more the smoother the fibres; sqrt(r) spreads
the small roughnesses, where it changes fastest). The shader's and the numpy mirror's coefficients come from
here; the table and the fit's maximum error are printed. KHR_materials_sheen asks for this albedo in its
albedo-scaling layering; its text points to tables (Enterprise PBR, Filament's cmgen) for the same integral.

    .venv/bin/python tools/fit_sheen_albedo.py [--n 400]

About 3 minutes on two cores at n = 400 (the quadrature's resolution; 256 agrees with 2000 to 1e-3).
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.optimize import least_squares

from wgpu_cars.qa.reference.brdf import sheen_albedo_quadrature

MUS = np.linspace(0.02, 1.0, 25)
ROUGHNESS = np.array([0.07, 0.1, 0.13, 0.16, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
DEGREE = 4


def model(p: np.ndarray, mu: np.ndarray, r: np.ndarray) -> np.ndarray:
    k = DEGREE + 1
    x = np.sqrt(r)
    a, b, c, d = (np.polyval(p[i * k:(i + 1) * k], x) for i in range(4))
    return np.exp(a + b * mu / r + c * np.sqrt(mu)) + d


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=400, help="quadrature resolution (theta steps; phi has twice as many)")
    args = ap.parse_args()
    table = np.array([[sheen_albedo_quadrature(mu, r, args.n) for mu in MUS] for r in ROUGHNESS])
    mu, r = np.meshgrid(MUS, ROUGHNESS)
    p0 = np.zeros(4 * (DEGREE + 1))
    p0[2 * (DEGREE + 1) - 1] = -1.2  # B ~ -1.2: E ~ exp(-1.2 mu / r) for smooth fibres
    fit = least_squares(lambda p: (model(p, mu, r) - table).ravel(), p0, max_nfev=100000, x_scale="jac")
    err = model(fit.x, mu, r) - table
    np.set_printoptions(precision=4, suppress=True, linewidth=200)
    print("E_sheen table (rows: roughness", ROUGHNESS.tolist(), "; columns: mu from 0.02 to 1):")
    print(table)
    print(f"fit: max |error| {np.abs(err).max():.4f}, mean {np.abs(err).mean():.4f}")
    k = DEGREE + 1
    for name, i in zip("ABCD", range(4)):
        print(f"{name}: " + ", ".join(f"{v:.10g}" for v in fit.x[i * k:(i + 1) * k]))


if __name__ == "__main__":
    main()
