"""Numpy mirror of ``common/brdf.wgsl`` and ``common/lights.wgsl`` (and the
``common/math.wgsl`` helpers they use): the test oracle for the lighting pass.

Same names, same clamps, same order of operations where it matters for
float32. Every function is vectorised: vectors are ``(..., 3)`` arrays,
scalars ``(...)`` arrays, and they broadcast. The dtype of the inputs is kept,
so a float32 call rounds like the GPU does (within the order of operations)
and a float64 call gives the reference value.

:func:`textbook_cook_torrance` is the LearnOpenGL form of the same BRDF,
``D G F / (4 n.v n.l + eps)``, kept only to show that the cancelled form the
shader uses (:func:`V_SmithSchlick`) is the same function where both are
defined.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# common/math.wgsl
PI = np.pi
TWO_PI = 2.0 * np.pi
INV_PI = 1.0 / np.pi
HALF_MAX = 65504.0
# common/brdf.wgsl
MIN_ROUGHNESS = 0.045
MIN_N_DOT_V = 1e-4
# common/lights.wgsl
LIGHT_DIRECTIONAL, LIGHT_POINT, LIGHT_SPOT = 0, 1, 2
MIN_LIGHT_DIST2 = 1e-4


def _f(x, dtype=None) -> np.ndarray:
    """As a float array; integer input becomes float64, float32 stays float32."""
    a = np.asarray(x)
    if dtype is not None:
        return a.astype(dtype, copy=False)
    return a if a.dtype.kind == "f" else a.astype(np.float64)


def dot(a, b) -> np.ndarray:
    return np.sum(_f(a) * _f(b), axis=-1)


def saturate(x) -> np.ndarray:
    return np.clip(x, 0.0, 1.0)


def mix(a, b, t):
    """GLSL/WGSL mix: a (1 - t) + b t."""
    return a * (1.0 - t) + b * t


# -- common/math.wgsl ---------------------------------------------------------------


def finite_or(x, fallback) -> np.ndarray:
    x = _f(x)
    return np.where(np.isfinite(x), x, np.asarray(fallback, x.dtype))


def safe_normalize(v, fallback) -> np.ndarray:
    """normalize(v), or ``fallback`` where |v|^2 <= 1e-24 or is not finite (math.wgsl)."""
    v = _f(v)
    fb = np.broadcast_to(_f(fallback, v.dtype), np.broadcast_shapes(v.shape, np.shape(fallback)))
    with np.errstate(invalid="ignore", over="ignore"):
        l2 = dot(v, v)
        ok = (l2 > 1e-24) & np.isfinite(l2)
        inv = 1.0 / np.sqrt(np.where(ok, l2, 1.0))
    return np.where(ok[..., None], v * inv[..., None], fb)


def sanitize_hdr(c) -> np.ndarray:
    """NaN -> 0, negative -> 0, > HALF_MAX (and +Inf) -> HALF_MAX (math.wgsl)."""
    c = _f(c)
    out = np.clip(np.where(np.isfinite(c), c, 0.0), 0.0, HALF_MAX)
    return np.where(np.isposinf(c), np.asarray(HALF_MAX, c.dtype), out).astype(c.dtype)


def luminance(c) -> np.ndarray:
    """Rec. 709 luminance of linear RGB (math.wgsl)."""
    return dot(c, np.array([0.2126, 0.7152, 0.0722], _f(c).dtype))


# -- common/brdf.wgsl ---------------------------------------------------------------


def clamp_roughness(r) -> np.ndarray:
    """Perceptual roughness into [MIN_ROUGHNESS, 1]; NaN/Inf -> 1 (brdf.wgsl)."""
    return np.clip(finite_or(r, 1.0), MIN_ROUGHNESS, 1.0)


def D_GGX(n_dot_h, alpha) -> np.ndarray:
    # Walter et al. 2007, "Microfacet Models for Refraction through Rough Surfaces" (GGX / Trowbridge-Reitz NDF)
    n_dot_h, alpha = _f(n_dot_h), _f(alpha)
    a2 = alpha * alpha
    d = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0
    return a2 / (PI * d * d)


def D_GGX_lagrange(n_dot_h, one_minus_n_dot_h2, alpha2) -> np.ndarray:
    # Walter et al. 2007 GGX NDF with 1 - (n.h)^2 given as |n x h|^2 (Lagrange's identity), as Filament's
    # D_GGX: no cancellation near n.h = 1, where the (n.h)^2 (a^2 - 1) + 1 form loses all of alpha^2 in fp32
    d = n_dot_h * n_dot_h * alpha2 + one_minus_n_dot_h2
    return alpha2 / (PI * d * d)


def k_direct(roughness) -> np.ndarray:
    # Karis 2013, "Real Shading in Unreal Engine 4": Schlick-GGX k for analytic lights, k = (r + 1)^2 / 8
    r1 = _f(roughness) + 1.0
    return r1 * r1 * 0.125


def k_ibl(roughness) -> np.ndarray:
    # Karis 2013, "Real Shading in Unreal Engine 4": Schlick-GGX k for image-based lighting, k = r^2 / 2
    r = _f(roughness)
    return r * r * 0.5


def G1_SchlickGGX(n_dot_x, k) -> np.ndarray:
    # Schlick 1994, "An Inexpensive BRDF Model for Physically-based Rendering" (Smith-Schlick G1)
    n_dot_x, k = _f(n_dot_x), _f(k)
    return n_dot_x / (n_dot_x * (1.0 - k) + k)


def G_Smith(n_dot_v, n_dot_l, k) -> np.ndarray:
    # Smith 1967 separable masking-shadowing with Schlick-GGX G1 (LearnOpenGL's GeometrySmith)
    return G1_SchlickGGX(n_dot_v, k) * G1_SchlickGGX(n_dot_l, k)


def V_SmithSchlick(n_dot_v, n_dot_l, k) -> np.ndarray:
    # G_Smith / (4 n.v n.l) with n.v n.l cancelled algebraically (Hammon 2017, GDC): finite at n.v = 0 or n.l = 0
    n_dot_v, n_dot_l, k = _f(n_dot_v), _f(n_dot_l), _f(k)
    return 0.25 / ((n_dot_v * (1.0 - k) + k) * (n_dot_l * (1.0 - k) + k))


def F_Schlick(cos_theta, f0) -> np.ndarray:
    # Schlick 1994, "An Inexpensive BRDF Model for Physically-based Rendering" (Fresnel)
    f0 = _f(f0)
    m = saturate(1.0 - _f(cos_theta))[..., None]
    m2 = m * m
    return f0 + (1.0 - f0) * (m2 * m2 * m)


def F_SchlickRoughness(cos_theta, f0, roughness) -> np.ndarray:
    # Lagarde 2011, "Adopting a Physically Based Shading Model" (Schlick Fresnel with roughness, for ambient kS)
    f0 = _f(f0)
    m = saturate(1.0 - _f(cos_theta))[..., None]
    m2 = m * m
    return f0 + (np.maximum(1.0 - _f(roughness)[..., None], f0) - f0) * (m2 * m2 * m)


def Fd_Lambert(albedo) -> np.ndarray:
    # Lambert 1760 diffuse, c / pi
    return _f(albedo) * INV_PI


DEFAULT_SPECULAR = 0.5  # the specular level whose dielectric F0 is 0.04


def dielectric_f0(specular) -> np.ndarray:
    """F0 of the dielectric part: 0.08 x the specular level, clamped to [0, 1] (brdf.wgsl f0_from)."""
    return 0.08 * saturate(_f(specular))


def f0_from(albedo, metallic, specular=DEFAULT_SPECULAR) -> np.ndarray:
    # Specular reflectance at normal incidence: 0.08 x level (4% at 0.5) for dielectrics, albedo for metals (LearnOpenGL PBR)
    albedo = _f(albedo)
    f0 = dielectric_f0(np.asarray(specular, albedo.dtype))[..., None]
    return mix(f0.astype(albedo.dtype), albedo, _f(metallic)[..., None])


@dataclass
class BrdfSurface:
    """The per-pixel terms that do not depend on the light (brdf.wgsl BrdfSurface)."""

    n: np.ndarray
    v: np.ndarray
    n_dot_v: np.ndarray
    diffuse: np.ndarray  # albedo (1 - metallic) / pi
    f0: np.ndarray
    alpha2: np.ndarray  # roughness^4
    k: np.ndarray  # Schlick-GGX k for analytic lights
    shininess: np.ndarray  # Blinn-Phong exponent


def brdf_surface(n, v, albedo, roughness_in, metallic, specular=DEFAULT_SPECULAR) -> BrdfSurface:
    """brdf.wgsl ``brdf_surface``: n and v are expected unit length."""
    n, v, albedo = _f(n), _f(v), _f(albedo)
    roughness = clamp_roughness(roughness_in)
    metallic = _f(metallic)
    alpha = roughness * roughness
    alpha2 = alpha * alpha
    return BrdfSurface(
        n=n,
        v=v,
        n_dot_v=np.clip(dot(n, v), MIN_N_DOT_V, 1.0),
        diffuse=albedo * (1.0 - metallic)[..., None] * INV_PI,
        f0=f0_from(albedo, metallic, specular),
        alpha2=alpha2,
        k=k_direct(roughness),
        shininess=np.clip(2.0 / alpha2 - 2.0, 1.0, 8192.0),
    )


def _half_vector(s: BrdfSurface, l):
    n_dot_l = saturate(dot(s.n, l))
    h = safe_normalize(s.v + l, s.n)
    n_dot_h = saturate(dot(s.n, h))
    return n_dot_l, h, n_dot_h


def eval_cook_torrance(s: BrdfSurface, l) -> np.ndarray:
    """f_r (n.l) of the Cook-Torrance BRDF (brdf.wgsl): kD c / pi + D F Vis, kD = (1 - F)(1 - metallic)."""
    # Cook and Torrance 1982, "A Reflectance Model for Computer Graphics", as LearnOpenGL/PBR/Lighting
    l = _f(l)
    n_dot_l, h, n_dot_h = _half_vector(s, l)
    h_dot_v = saturate(dot(h, s.v))
    F = F_Schlick(h_dot_v, s.f0)
    nxh = np.cross(s.n, h)
    # 1 - (n.h)^2 as |n x h|^2 only above the horizon; below it n.h is clamped to 0 and so is this
    D = D_GGX_lagrange(n_dot_h, np.where(n_dot_h > 0.0, dot(nxh, nxh), 1.0), s.alpha2)
    Vis = V_SmithSchlick(s.n_dot_v, n_dot_l, s.k)
    out = ((1.0 - F) * s.diffuse + (D * Vis)[..., None] * F) * n_dot_l[..., None]
    return np.where((n_dot_l > 0.0)[..., None], out, 0.0).astype(out.dtype)


def eval_blinn_phong(s: BrdfSurface, l) -> np.ndarray:
    """f_r (n.l) of the energy-normalised Blinn-Phong BRDF (brdf.wgsl)."""
    # Blinn 1977, normalised by (s + 8) / (8 pi) (Real-Time Rendering); s = 2 / alpha^2 - 2 (Walter et al. 2007)
    l = _f(l)
    n_dot_l, h, n_dot_h = _half_vector(s, l)
    norm = (s.shininess + 8.0) * (0.125 * INV_PI)
    with np.errstate(divide="ignore"):
        spec = s.f0 * (norm * np.power(n_dot_h, s.shininess))[..., None]
    out = (s.diffuse + spec) * n_dot_l[..., None]
    return np.where((n_dot_l > 0.0)[..., None], out, 0.0).astype(out.dtype)


def brdf_cook_torrance(n, v, l, albedo, roughness, metallic, specular=DEFAULT_SPECULAR) -> np.ndarray:
    return eval_cook_torrance(brdf_surface(n, v, albedo, roughness, metallic, specular), l)


def brdf_blinn_phong(n, v, l, albedo, roughness, metallic, specular=DEFAULT_SPECULAR) -> np.ndarray:
    return eval_blinn_phong(brdf_surface(n, v, albedo, roughness, metallic, specular), l)


MODELS = {"pbr": eval_cook_torrance, "blinn_phong": eval_blinn_phong}


def textbook_cook_torrance(n, v, l, albedo, roughness, metallic, eps: float = 1e-4) -> np.ndarray:
    """LearnOpenGL's Cook-Torrance, f_r (n.l), with ``D G F / (4 max(n.v, 0) max(n.l, 0) + eps)``.

    ``roughness`` is used as given (no clamp). Only for comparison with
    :func:`brdf_cook_torrance`; the shader never uses this form.
    """
    # de Vries, LearnOpenGL "PBR / Lighting": DistributionGGX, GeometrySmith, fresnelSchlick
    n, v, l, albedo = _f(n), _f(v), _f(l), _f(albedo)
    roughness, metallic = _f(roughness), _f(metallic)
    h = v + l
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    n_dot_v = np.maximum(dot(n, v), 0.0)
    n_dot_l = np.maximum(dot(n, l), 0.0)
    D = D_GGX(np.maximum(dot(n, h), 0.0), roughness * roughness)
    G = G_Smith(n_dot_v, n_dot_l, k_direct(roughness))
    F = F_Schlick(np.maximum(dot(h, v), 0.0), f0_from(albedo, metallic))
    spec = (D * G)[..., None] * F / (4.0 * n_dot_v * n_dot_l + eps)[..., None]
    kd = (1.0 - F) * (1.0 - metallic)[..., None]
    return (kd * albedo * INV_PI + spec) * n_dot_l[..., None]


def importance_sample_GGX(xi, n, roughness) -> np.ndarray:
    # Karis 2013 (after Colbert and Krivanek 2007): a GGX-distributed half vector around n for sample xi
    xi, n, roughness = _f(xi), _f(n), _f(roughness)
    a = roughness * roughness
    phi = TWO_PI * xi[..., 0]
    cos_theta = np.sqrt((1.0 - xi[..., 1]) / (1.0 + (a * a - 1.0) * xi[..., 1]))
    sin_theta = np.sqrt(np.maximum(1.0 - cos_theta * cos_theta, 0.0))
    h = np.stack([np.cos(phi) * sin_theta, np.sin(phi) * sin_theta, cos_theta], axis=-1)
    n = np.broadcast_to(n, h.shape)
    up = np.where((np.abs(n[..., 2]) < 0.999)[..., None], np.array([0.0, 0.0, 1.0], n.dtype), np.array([1.0, 0.0, 0.0], n.dtype))
    tx = np.cross(up, n)
    tx = tx / np.linalg.norm(tx, axis=-1, keepdims=True)
    ty = np.cross(n, tx)
    out = tx * h[..., 0:1] + ty * h[..., 1:2] + n * h[..., 2:3]
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def reverse_bits32(i) -> np.ndarray:
    """WGSL reverseBits on u32."""
    x = np.asarray(i, dtype=np.uint64) & np.uint64(0xFFFFFFFF)
    x = ((x >> np.uint64(1)) & np.uint64(0x55555555)) | ((x & np.uint64(0x55555555)) << np.uint64(1))
    x = ((x >> np.uint64(2)) & np.uint64(0x33333333)) | ((x & np.uint64(0x33333333)) << np.uint64(2))
    x = ((x >> np.uint64(4)) & np.uint64(0x0F0F0F0F)) | ((x & np.uint64(0x0F0F0F0F)) << np.uint64(4))
    x = ((x >> np.uint64(8)) & np.uint64(0x00FF00FF)) | ((x & np.uint64(0x00FF00FF)) << np.uint64(8))
    x = ((x >> np.uint64(16)) | (x << np.uint64(16))) & np.uint64(0xFFFFFFFF)
    return x.astype(np.uint32)


def hammersley(i, count) -> np.ndarray:
    # Hammersley point i of count: (i / count, Van der Corput radical inverse in base 2)
    i = np.asarray(i)
    return np.stack([i / np.float64(count), reverse_bits32(i) * 2.3283064365386963e-10], axis=-1)


# -- common/lights.wgsl -------------------------------------------------------------


def distance_attenuation(d2, inv_range) -> np.ndarray:
    # Karis 2013, "Real Shading in Unreal Engine 4": inverse square with the window saturate(1 - (d/r)^4)^2
    d2, inv_range = _f(d2), _f(inv_range)
    x = d2 * inv_range * inv_range
    w = saturate(1.0 - x * x)
    return (w * w) / np.maximum(d2, MIN_LIGHT_DIST2)


def spot_attenuation(cos_angle, cos_outer, inv_cos_span) -> np.ndarray:
    # Filament, "Physically Based Rendering in Filament", punctual lights: t = saturate((cos a - cos outer) / span), t^2
    t = saturate((_f(cos_angle) - cos_outer) * inv_cos_span)
    return t * t


# -- common/layers.wgsl: the glTF material extensions' lobes ------------------------------------------

MIN_SHEEN_ROUGHNESS = 0.07
CLEARCOAT_F0 = 0.04  # ((1 - 1.5) / (1 + 1.5))^2, KHR_materials_clearcoat's ior 1.5
# E_sheen(mu, r) = exp(A + B mu / r + C sqrt(mu)) + D, A..D quartics in sqrt(r), highest power first
# (tools/fit_sheen_albedo.py; layers.wgsl sheen_albedo has the same numbers, tests/unit/test_reference_layers.py checks)
SHEEN_ALBEDO_FIT = (
    (-9.653466445, 18.00134987, -4.481206532, -6.529702228, 2.912479904),
    (6.856024163, -18.89277037, 18.19671675, -5.769530584, -0.6879229702),
    (11.02094941, -35.90745961, 41.54207111, -19.84065153, 2.180520539),
    (1.290292431, -2.774873989, 1.644635159, -0.3736038591, 0.02747796551),
)


def max3(c) -> np.ndarray:
    return np.max(_f(c), axis=-1)


def F_Schlick1(cos_theta, f0) -> np.ndarray:
    m = saturate(1.0 - _f(cos_theta))
    m2 = m * m
    return f0 + (1.0 - f0) * (m2 * m2 * m)


def D_Charlie(n_dot_h, roughness) -> np.ndarray:
    # Conty Estevez and Kulla 2017, "Production Friendly Microfacet Sheen BRDF": (2 + 1/a) sin^(1/a) / (2 pi), a = r^2
    n_dot_h, roughness = _f(n_dot_h), _f(roughness)
    inv_a = 1.0 / (roughness * roughness)
    sin2 = np.maximum(1.0 - n_dot_h * n_dot_h, 0.0)
    return (2.0 + inv_a) * np.power(sin2, 0.5 * inv_a) * (0.5 * INV_PI)


def sheen_l(x, alpha) -> np.ndarray:
    w = (1.0 - _f(alpha)) ** 2
    a, b, c = mix(21.5473, 25.3245, w), mix(3.82987, 3.32435, w), mix(0.19823, 0.16801, w)
    d, e = mix(-1.97760, -1.27393, w), mix(-4.32054, -4.85967, w)
    x = _f(x)
    return a / (1.0 + b * np.power(x, c)) + d * x + e


def sheen_lambda(cos_theta, alpha) -> np.ndarray:
    x = np.abs(_f(cos_theta))
    return np.where(x < 0.5, np.exp(sheen_l(x, alpha)), np.exp(2.0 * sheen_l(0.5, alpha) - sheen_l(1.0 - x, alpha)))


def V_Charlie(n_dot_v, n_dot_l, alpha) -> np.ndarray:
    """The Charlie visibility G / (4 n.v n.l) (KHR_materials_sheen's listing)."""
    n_dot_v, n_dot_l = _f(n_dot_v), _f(n_dot_l)
    return 1.0 / ((1.0 + sheen_lambda(n_dot_v, alpha) + sheen_lambda(n_dot_l, alpha)) * (4.0 * n_dot_v * n_dot_l))


def sheen_albedo(n_dot_v, roughness) -> np.ndarray:
    """layers.wgsl ``sheen_albedo``: the fitted directional albedo of D_Charlie V_Charlie."""
    x = np.sqrt(_f(roughness))
    a, b, c, d = (np.polyval(p, x) for p in SHEEN_ALBEDO_FIT)
    mu = saturate(_f(n_dot_v))
    return np.clip(np.exp(a + b * mu / _f(roughness) + c * np.sqrt(mu)) + d, 0.0, 2.5)


def sheen_albedo_quadrature(mu: float, roughness: float, n: int = 256) -> float:
    """E_sheen(mu, r) = int D_Charlie V_Charlie (n.l) dl over the hemisphere, by a midpoint rule in (theta, phi)
    (the independent value the fit is checked against; n = 256 agrees with n = 2000 to 1e-3)."""
    th = (np.arange(n) + 0.5) / n * (PI / 2)
    ph = (np.arange(2 * n) + 0.5) / (2 * n) * TWO_PI
    t, p = np.meshgrid(th, ph, indexing="ij")
    l = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)
    v = np.array([np.sqrt(1.0 - mu * mu), 0.0, mu])
    h = l + v
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    nl = l[..., 2]
    f = D_Charlie(h[..., 2], roughness) * V_Charlie(mu, nl, roughness * roughness) * nl
    return float(np.sum(f * np.sin(t)) * (PI / 2 / n) * (TWO_PI / (2 * n)))


def eval_sheen_lobe(n, v, l, n_dot_v, roughness) -> np.ndarray:
    """layers.wgsl: D_Charlie V_Charlie (n.l) towards l, before the colour."""
    n_dot_l = saturate(dot(n, l))
    h = safe_normalize(_f(v) + _f(l), n)
    nl_safe = np.maximum(n_dot_l, 1e-30)
    out = D_Charlie(saturate(dot(n, h)), roughness) * V_Charlie(n_dot_v, nl_safe, _f(roughness) ** 2) * n_dot_l
    return np.where(n_dot_l > 0.0, out, 0.0)


def eval_clearcoat_lobe(nc, v, l, nc_dot_v, alpha2, k) -> np.ndarray:
    """layers.wgsl: D_GGX V_SmithSchlick (n_c.l) on the coat's normal and roughness, no Fresnel of its own."""
    nc_dot_l = saturate(dot(nc, l))
    h = safe_normalize(_f(v) + _f(l), nc)
    nch = saturate(dot(nc, h))
    nxh = np.cross(nc, h)
    D = D_GGX_lagrange(nch, np.where(nch > 0.0, dot(nxh, nxh), 1.0), alpha2)
    out = D * V_SmithSchlick(nc_dot_v, nc_dot_l, k) * nc_dot_l
    return np.where(nc_dot_l > 0.0, out, 0.0)


@dataclass
class Layers:
    """The glTF extensions' inputs at a point (common/layer_input.wgsl LayerInput); the defaults are neutral."""

    specular_tint: tuple = (1.0, 1.0, 1.0)
    specular_weight: float = 1.0
    clearcoat: float = 0.0
    clearcoat_roughness: float = 0.0
    clearcoat_n: tuple | None = None  # None: the base normal
    sheen_color: tuple = (0.0, 0.0, 0.0)
    sheen_roughness: float = 0.0


def _col(x) -> np.ndarray:
    """A per-point scalar as a column that broadcasts against (..., 3) colours."""
    return np.asarray(x, dtype=np.float64)[..., None]


def layered_surface(n, v, albedo, roughness, metallic, specular, layers: Layers):
    """(BrdfSurface with F0 / F90, dict of layers.wgsl LayerSurface) of a surface: ``layer_surface``. Scalars may be
    arrays over the points (the shape of n without its last axis)."""
    b = brdf_surface(n, v, albedo, roughness, metallic, specular)
    albedo, metallic = _f(albedo), _f(metallic)
    w = float(np.clip(layers.specular_weight, 0.0, 1.0))
    f0_d = np.minimum(dielectric_f0(specular) * np.maximum(_f(layers.specular_tint), 0.0), 1.0) * w
    f0 = mix(f0_d, albedo, _col(metallic))
    f90 = mix(w, 1.0, metallic)
    g = {"f0": f0 / _col(np.maximum(f90, 1e-6)), "f90": f90}
    sc = np.clip(_f(layers.sheen_color), 0.0, 1.0)
    sr = float(np.clip(layers.sheen_roughness, MIN_SHEEN_ROUGHNESS, 1.0))
    g.update(sheen_color=sc, sheen_roughness=sr, sheen_scale=np.maximum(1.0 - max3(sc) * sheen_albedo(b.n_dot_v, sr), 0.0))
    nc = np.broadcast_to(_f(layers.clearcoat_n), np.shape(b.n)) if layers.clearcoat_n is not None else b.n
    ncv = np.clip(dot(nc, v), MIN_N_DOT_V, 1.0)
    rc = clamp_roughness(layers.clearcoat_roughness)
    g.update(cc_n=nc, cc_n_dot_v=ncv, cc_alpha2=rc ** 4, cc_k=k_direct(rc), cc_roughness=rc,
             cc_weight=np.clip(layers.clearcoat, 0.0, 1.0) * F_Schlick1(ncv, CLEARCOAT_F0))
    b.f0 = g["f0"]
    return b, g


def eval_layered(b: BrdfSurface, g: dict, l, model: str = "pbr") -> np.ndarray:
    """f_r (n.l) of the layered surface (layers.wgsl ``layered_brdf``): the F90 split, the sheen, the coat."""
    l = _f(l)
    c = MODELS[model](b, l)
    n_dot_l = _col(saturate(dot(b.n, l)))
    c = c * _col(g["f90"]) + (1.0 - _col(g["f90"])) * b.diffuse * n_dot_l
    c = c * _col(g["sheen_scale"]) + g["sheen_color"] * _col(eval_sheen_lobe(b.n, b.v, l, b.n_dot_v, g["sheen_roughness"]))
    coat = g["cc_weight"] * eval_clearcoat_lobe(g["cc_n"], b.v, l, g["cc_n_dot_v"], g["cc_alpha2"], g["cc_k"])
    return c * (1.0 - _col(g["cc_weight"])) + _col(coat)


def layer_emission_scale(g: dict) -> np.ndarray:
    return g["sheen_scale"] * (1.0 - g["cc_weight"])


# -- KHR_materials_transmission / _volume (passes/transparent.wgsl) ------------------------------------


def beer_transmittance(attenuation_color, distance, attenuation_distance) -> np.ndarray:
    """KHR_materials_volume: T = c^(x / d) (Beer's law with sigma = -ln(c) / d); an infinite d attenuates nothing."""
    if not np.isfinite(attenuation_distance) or distance <= 0.0:
        return np.ones(3)
    return np.power(np.clip(_f(attenuation_color), 0.0, 1.0), distance / attenuation_distance)


def transmission_lod(size: int, roughness: float, ior: float) -> float:
    """The backdrop's mip read by a transmissive surface: log2(size) x roughness x saturate(2 ior - 2) (three.js)."""
    return float(np.log2(size) * roughness * np.clip(2.0 * ior - 2.0, 0.0, 1.0))
