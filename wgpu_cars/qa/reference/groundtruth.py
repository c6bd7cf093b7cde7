"""Ground truth for image-based lighting: the reflected radiance integral, by Monte Carlo.

A convex object under a distant environment, with no other light, neither
shadows itself nor inter-reflects: the radiance leaving a surface point
towards the eye is exactly

    L_o(v) = integral over the hemisphere of f(l, v) L_env(l) (n.l) dl,

which is what a path tracer computes for such a scene. Here it is estimated
with multiple importance sampling (Veach 1997, balance heuristic, one-sample-
set-per-strategy form) of three strategies: the environment's luminance
(piecewise constant over its texels), GGX half vectors (visible normals are
not needed: the estimator is unbiased with plain D(h)(n.h) sampling) and the
cosine lobe. Noise is reported with the estimate, as a standard error.

The BRDF is the renderer's material model (``common/brdf.wgsl``: GGX D,
Schlick F, (1 - F)(1 - metallic) Lambert diffuse) with a choice of Smith
masking-shadowing (``smith``):

* ``"exact"``: the exact separable Smith G for GGX (Walter et al. 2007), the
  function that Karis' Schlick form approximates;
* ``"schlick_ibl"``: Schlick-GGX G1 with k = r^2 / 2 (Karis 2013), the G of
  the split-sum LUT (``passes/ibl_brdf_lut.wgsl``). With it the reference is
  the very integral the split sum approximates, so its error against this
  reference is the error of the approximations alone (the split sum itself,
  prefiltering, the LUT, cube resolution), not of a different masking term.
  This is the truth of issue 15's measurement.

Single scattering only, as a path tracer's ``roughconductor``: compare with
``ibl.multiscatter=false``.
"""

from __future__ import annotations

import math

import numpy as np

from . import brdf as R

SMITH = ("exact", "schlick_ibl")  # the masking-shadowing terms brdf_cos offers

LUMA = np.array([0.2126, 0.7152, 0.0722])


def _frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal tangents around unit normals (P,3) (Duff et al. 2017)."""
    s = np.where(n[:, 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (s + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t = np.stack([1.0 + s * n[:, 0] ** 2 * a, s * b, -s * n[:, 0]], axis=1)
    bt = np.stack([b, s + n[:, 1] ** 2 * a, -n[:, 1]], axis=1)
    return t, bt


def _to_world(local: np.ndarray, t, b, n) -> np.ndarray:
    """(P,N,3) tangent-space directions to world space."""
    return local[..., 0:1] * t[:, None] + local[..., 1:2] * b[:, None] + local[..., 2:3] * n[:, None]


class EnvironmentSampler:
    """An equirectangular environment (``scene/environment.py`` convention) as a light to sample.

    Radiance is constant over each texel; directions are drawn texel by texel
    in proportion to luminance x solid angle (plus a small floor so every
    direction can be drawn), uniformly inside the texel in (phi, theta).
    """

    def __init__(self, image: np.ndarray, rotation_deg: float = 0.0, intensity: float = 1.0):
        img = np.asarray(image[..., :3], dtype=np.float64) * intensity
        self.img = img
        self.h, self.w = img.shape[:2]
        theta = (np.arange(self.h) + 0.5) / self.h * math.pi
        weight = (img @ LUMA) * np.sin(theta)[:, None]
        weight = weight + 1e-3 * max(weight.mean(), 1e-12)
        self.p = weight / weight.sum()  # probability of each texel
        self.cdf = np.cumsum(self.p.ravel())
        self.cdf /= self.cdf[-1]
        self.d_uv = (math.pi / self.h) * (2.0 * math.pi / self.w)  # d_theta d_phi of one texel
        r = math.radians(rotation_deg)
        self.cos_sin = (math.cos(r), math.sin(r))

    def _rotate(self, d: np.ndarray) -> np.ndarray:
        # world direction -> environment frame, as common/envmap.wgsl env_rotate
        c, s = self.cos_sin
        return np.stack([c * d[..., 0] + s * d[..., 2], d[..., 1], -s * d[..., 0] + c * d[..., 2]], axis=-1)

    def _unrotate(self, d: np.ndarray) -> np.ndarray:
        c, s = self.cos_sin
        return np.stack([c * d[..., 0] - s * d[..., 2], d[..., 1], s * d[..., 0] + c * d[..., 2]], axis=-1)

    def _uv(self, d_env: np.ndarray):
        u = np.arctan2(d_env[..., 2], d_env[..., 0]) / (2.0 * math.pi) + 0.5
        v = np.arccos(np.clip(d_env[..., 1], -1.0, 1.0)) / math.pi
        return u, v

    def _texel(self, d: np.ndarray):
        de = self._rotate(d)
        u, v = self._uv(de)
        col = np.clip((u * self.w).astype(np.int64), 0, self.w - 1)
        row = np.clip((v * self.h).astype(np.int64), 0, self.h - 1)
        return de, row, col

    def radiance(self, d: np.ndarray) -> np.ndarray:
        """The environment as a function: constant over each texel (its sampling density is too, so a
        bright texel such as the sun disc is sampled in proportion to what it contributes)."""
        _, row, col = self._texel(d)
        return self.img[row, col]

    def pdf(self, d: np.ndarray) -> np.ndarray:
        """Solid-angle density of :meth:`sample` at world directions d."""
        de, row, col = self._texel(d)
        sin_t = np.sqrt(np.clip(1.0 - de[..., 1] ** 2, 1e-12, 1.0))
        return self.p[row, col] / (self.d_uv * sin_t)

    def sample(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Directions (world) and their densities for uniform numbers xi (..., 3)."""
        idx = np.minimum(np.searchsorted(self.cdf, xi[..., 0], side="right"), self.cdf.size - 1)
        row, col = np.divmod(idx, self.w)
        phi = ((col + xi[..., 1]) / self.w - 0.5) * 2.0 * math.pi
        theta = (row + xi[..., 2]) / self.h * math.pi
        st = np.sin(theta)
        de = np.stack([st * np.cos(phi), np.cos(theta), st * np.sin(phi)], axis=-1)
        pdf = self.p[row, col] / (self.d_uv * np.maximum(st, 1e-6))
        return self._unrotate(de), pdf


def G1_smith_ggx(n_dot_x, alpha2):
    """Exact Smith masking for GGX (Walter et al. 2007): 2 n.x / (n.x + sqrt(alpha^2 + (1 - alpha^2) n.x^2))."""
    return 2.0 * n_dot_x / np.maximum(n_dot_x + np.sqrt(alpha2 + (1.0 - alpha2) * n_dot_x * n_dot_x), 1e-30)


def brdf_cos(n, v, l, albedo, roughness, metallic, smith: str = "exact"):
    """f(l, v) (n.l) of the material model; shapes (P,1,3) / (P,N,3) broadcast; (P,N,3) out. ``smith``: see the module."""
    if smith not in SMITH:
        raise ValueError(f"smith must be one of {SMITH}, got {smith!r}")
    r = R.clamp_roughness(roughness)
    alpha2 = (r * r) ** 2
    nl = np.sum(n * l, axis=-1)
    nv = np.clip(np.sum(n * v, axis=-1), R.MIN_N_DOT_V, 1.0)
    h = v + l
    h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-30)
    nh = np.clip(np.sum(n * h, axis=-1), 0.0, 1.0)
    vh = np.clip(np.sum(v * h, axis=-1), 0.0, 1.0)
    d = nh * nh * (alpha2 - 1.0) + 1.0
    D = alpha2 / (math.pi * d * d)
    if smith == "exact":
        G = G1_smith_ggx(nv, alpha2) * G1_smith_ggx(np.clip(nl, 0.0, 1.0), alpha2)
    else:
        G = R.G_Smith(nv, np.clip(nl, 0.0, 1.0), R.k_ibl(r))
    f0 = R.f0_from(albedo, metallic)
    F = f0 + (1.0 - f0) * ((1.0 - vh) ** 5)[..., None]
    spec = F * (D * G / np.maximum(4.0 * np.clip(nl, 1e-30, 1.0) * nv, 1e-30))[..., None]
    diffuse = (1.0 - F) * (albedo * (1.0 - metallic)[..., None] / math.pi)
    out = (diffuse + spec) * np.clip(nl, 0.0, 1.0)[..., None]
    return np.where((nl > 0.0)[..., None], out, 0.0)


def radical_inverse(i: np.ndarray, base: int) -> np.ndarray:
    """The van der Corput radical inverse of integers i in ``base`` (Halton 1960)."""
    i = np.asarray(i, np.int64).copy()
    out = np.zeros(i.shape)
    f = 1.0 / base
    while np.any(i > 0):
        out += f * (i % base)
        i //= base
        f /= base
    return out


def hammersley_points(count: int, dim: int) -> np.ndarray:
    """(count, dim) Hammersley points: (i + 1/2) / count, then radical inverses in bases 2, 3, 5."""
    i = np.arange(count)
    cols = [(i + 0.5) / count] + [radical_inverse(i, b) for b in (2, 3, 5)[: dim - 1]]
    return np.stack(cols, axis=1)


def _points(rng, m: int, replicates: int, per: int, dim: int, qmc: bool) -> np.ndarray:
    """(m, replicates * per, dim) uniform numbers: independent random, or a Hammersley set moved by a random
    toroidal shift per point and replicate (Cranley and Patterson 1976): every replicate is an unbiased estimate
    with far less variance than independent numbers give, and the spread of the replicates is the error."""
    if not qmc:
        return rng.random((m, replicates * per, dim))
    base = hammersley_points(per, dim)
    shift = rng.random((m, replicates, 1, dim))
    return ((base[None, None] + shift) % 1.0).reshape(m, replicates * per, dim)


def reflected_radiance(env: EnvironmentSampler, n, v, albedo, roughness, metallic, samples: int = 1024, seed: int = 0,
                       chunk: int = 64, smith: str = "exact", qmc: bool = True, replicates: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Ground-truth L_o (P,3) and its standard error (P,3) for surface points under ``env``.

    n, v: (P,3) unit normals and directions to the eye; albedo (P,3), roughness
    and metallic (P,). ``samples`` per strategy and point (three strategies).
    ``smith``: the masking-shadowing term (module docstring). ``qmc``: each of
    ``replicates`` independent estimates uses a randomly shifted Hammersley set
    of samples / replicates points per strategy (the standard error is then
    the spread of the replicates); otherwise independent random numbers (the
    standard error from the samples' own variance).
    """
    rng = np.random.default_rng(seed)
    n = np.asarray(n, np.float64)
    v = np.asarray(v, np.float64)
    albedo = np.asarray(albedo, np.float64)
    roughness = np.asarray(roughness, np.float64)
    metallic = np.asarray(metallic, np.float64)
    reps = max(2, int(replicates)) if qmc else 1
    per_rep = max(2, -(-int(samples) // reps))
    samples = reps * per_rep
    P = len(n)
    out = np.zeros((P, 3))
    err = np.zeros((P, 3))
    for s0 in range(0, P, chunk):
        sl = slice(s0, min(P, s0 + chunk))
        nn, vv = n[sl], v[sl]
        t, b = _frame(nn)
        r = R.clamp_roughness(roughness[sl])
        alpha2 = ((r * r) ** 2)[:, None]
        m = len(nn)
        # strategy 1: the environment
        l_env, _ = env.sample(_points(rng, m, reps, per_rep, 3, qmc))
        # strategy 2: GGX half vectors, reflected about h
        xi = _points(rng, m, reps, per_rep, 2, qmc)
        cos_h = np.sqrt((1.0 - xi[..., 0]) / (1.0 + (alpha2 - 1.0) * xi[..., 0]))
        sin_h = np.sqrt(np.clip(1.0 - cos_h * cos_h, 0.0, 1.0))
        phi = 2.0 * math.pi * xi[..., 1]
        h = _to_world(np.stack([sin_h * np.cos(phi), sin_h * np.sin(phi), cos_h], -1), t, b, nn)
        vh = np.sum(vv[:, None] * h, axis=-1, keepdims=True)
        l_ggx = 2.0 * vh * h - vv[:, None]
        # strategy 3: the cosine lobe
        xi = _points(rng, m, reps, per_rep, 2, qmc)
        rad = np.sqrt(xi[..., 0])
        phi = 2.0 * math.pi * xi[..., 1]
        l_cos = _to_world(np.stack([rad * np.cos(phi), rad * np.sin(phi), np.sqrt(np.clip(1.0 - xi[..., 0], 0.0, 1.0))], -1), t, b, nn)
        ls = np.concatenate([l_env, l_ggx, l_cos], axis=1)  # (m, 3N, 3)
        ls = ls / np.maximum(np.linalg.norm(ls, axis=-1, keepdims=True), 1e-30)
        # every sample's density under all three strategies (balance heuristic)
        nl = np.sum(nn[:, None] * ls, axis=-1)
        hh = vv[:, None] + ls
        hh = hh / np.maximum(np.linalg.norm(hh, axis=-1, keepdims=True), 1e-30)
        nh = np.clip(np.sum(nn[:, None] * hh, axis=-1), 0.0, 1.0)
        vhh = np.clip(np.sum(vv[:, None] * hh, axis=-1), 1e-30, 1.0)
        dd = nh * nh * (alpha2 - 1.0) + 1.0
        p_ggx = alpha2 / (math.pi * dd * dd) * nh / (4.0 * vhh)
        p_cos = np.clip(nl, 0.0, 1.0) / math.pi
        p_env = env.pdf(ls)
        denom = samples * (p_env + p_ggx + p_cos)
        fc = brdf_cos(nn[:, None], vv[:, None], ls, albedo[sl][:, None], roughness[sl][:, None], metallic[sl][:, None], smith)
        contrib = fc * env.radiance(ls) / np.maximum(denom, 1e-300)[..., None]  # (m, 3N, 3); their sum is the estimate
        out[sl] = contrib.sum(axis=1)
        if qmc:
            # the replicates' estimates (all three strategies each) and their spread
            est = contrib.reshape(m, 3, reps, per_rep, 3).sum(axis=(1, 3)) * reps
            err[sl] = est.std(axis=1, ddof=1) / math.sqrt(reps)
        else:
            # the three strategies are independent sample sets, N each
            per = contrib.reshape(m, 3, samples, 3) * samples
            err[sl] = np.sqrt(np.sum(per.var(axis=2, ddof=1), axis=1) / samples)
    return out, err
