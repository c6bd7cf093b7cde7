"""Numpy mirror of the lighting pass's direct light (``passes/lighting.wgsl`` fs_main), and per-pixel bounds.

The oracle for tests/gpu/test_lighting.py and for ``wgpu-cars stress``
(:mod:`wgpu_cars.qa.stress`): from what the G-buffer stores (normal, albedo as
the device decodes its sRGB bytes, ARM, depth) and the scene's lights, it
shades every pixel again in float64 with :mod:`wgpu_cars.qa.reference.brdf`.

* :func:`packed_lights`: the lights as the shader reads them from ``u_lights``
  (camera-relative, rounded to float32), built from the scene's :class:`Light`
  objects, not from the renderer's packing.
* :func:`shade`: direct light, plus the constant ambient and emission when given
  (the ``lit`` output without IBL, SSAO and shadows; or the ``lighting_direct``
  debug view with no ambient and no emission).
* :func:`direct_tolerance` / :func:`direct_errors`: how far the GPU may be from it.
* :func:`light_irradiance`, :func:`brdf_peak`, :func:`radiance_bound`: an upper bound
  per pixel for the full image: ``sum_i E_i(p) max_l f(p, l)`` plus emission and
  ambient, where ``E_i`` is light i's irradiance at the pixel and ``max_l f`` the
  largest ``f_r n.l`` the BRDF takes for that pixel's material and view. Shadows
  and AO only remove light, so no lit pixel may exceed it.
"""

from __future__ import annotations

import math

import numpy as np

from ...limits import MAX_RADIANCE
from . import brdf as RB

FP16_ULP = 2.0**-10  # one half-float ulp, relative, at the bottom of a binade (the most it can be)
FP16_FLOOR = 2.0**-24  # the smallest half-float step (subnormals)
REL_TOL = 1e-3  # the direct-light budget beyond storage rounding


def packed_lights(lights, origin) -> list:
    """The values the shader reads from u_lights, rounded to float32 as the uniform holds them."""
    f32 = lambda x: np.asarray(x, np.float32).astype(np.float64)  # noqa: E731
    out = []
    for l in lights:
        span = math.cos(math.radians(l.inner_angle)) - math.cos(math.radians(l.outer_angle))
        with np.errstate(over="ignore"):
            out.append({
                "kind": l.kind,
                "position": f32(np.asarray(l.position) - origin),
                "inv_range": f32(1.0 / l.range) if l.kind != "directional" else 0.0,
                "direction": f32(l.direction),
                "radiance": f32(np.minimum(l.radiance, MAX_RADIANCE)),
                "cos_outer": f32(math.cos(math.radians(l.outer_angle))),
                "inv_span": f32(1.0 / span if span > 1e-6 else 1e6),
            })
    return out


def surface(p, n_raw, albedo, arm):
    """fs_main's Surface and BrdfSurface from the G-buffer texels: (n, v, albedo, ao, BrdfSurface)."""
    n = RB.safe_normalize(n_raw, np.array([0.0, 1.0, 0.0]))
    v = RB.safe_normalize(-p, n)
    albedo = np.clip(albedo, 0.0, 1.0)
    ao = np.clip(RB.finite_or(arm[..., 0], 1.0), 0.0, 1.0)
    rough = RB.clamp_roughness(arm[..., 1])
    metal = np.clip(RB.finite_or(arm[..., 2], 0.0), 0.0, 1.0)
    return n, v, albedo, ao, RB.brdf_surface(n, v, albedo, rough, metal)


def _local_attenuation(L, p):
    """Distance (and spot) attenuation of a point or spot light at camera-relative ``p``, and the unit vector to it."""
    to_light = L["position"] - p
    d2 = RB.dot(to_light, to_light)
    atten = RB.distance_attenuation(d2, L["inv_range"])
    l = to_light / np.sqrt(np.maximum(d2, 1e-30))[..., None]
    if L["kind"] == "spot":
        atten = atten * RB.spot_attenuation(RB.dot(-l, L["direction"]), L["cos_outer"], L["inv_span"])
    return atten, l


def shade(model, p, n_raw, albedo, arm, lights, ambient=(0.0, 0.0, 0.0), emissive=None, sanitize=True):
    """passes/lighting.wgsl fs_main in float64, without shadows, SSAO and IBL: (..., 3) radiance, and the BrdfSurface.

    ``lights`` from :func:`packed_lights`. ``ambient=0`` and ``emissive=None`` give the ``lighting_direct`` view.
    """
    _, _, albedo, ao, s = surface(p, n_raw, albedo, arm)
    brdf = RB.MODELS[model]
    direct = np.zeros(np.shape(p))
    for L in lights:
        if L["kind"] == "directional":
            direct += brdf(s, -L["direction"]) * L["radiance"]
            continue
        atten, l = _local_attenuation(L, p)
        with np.errstate(invalid="ignore", over="ignore"):
            c = brdf(s, l) * (L["radiance"] * atten[..., None])
        direct += np.where((atten > 0.0)[..., None], c, 0.0)
    color = direct + np.asarray(ambient) * albedo * ao[..., None]
    if emissive is not None:
        color = color + emissive
    return (RB.sanitize_hdr(color) if sanitize else color), s


def fp16_step(x) -> np.ndarray:
    """The half-float spacing at |x| (the largest rounding error of storing x in any rounding mode)."""
    a = np.abs(np.asarray(x, np.float64))
    with np.errstate(divide="ignore"):
        e = np.floor(np.log2(np.maximum(a, 2.0**-14)))
    return np.where(a < 2.0**-14, FP16_FLOOR, 2.0 ** (e - 10))


def direct_tolerance(ref, model, s) -> np.ndarray:
    """Per value: one fp16 step of storage (lavapipe rounds toward zero), 1e-3 relative, and the fp16 floor.

    Blinn-Phong adds ``shininess * 1.2e-7`` relative: ``pow(n.h, s)`` with s up to 8192 turns the
    ~2 ulp fp32 error of n.h into ``s * 1.2e-7`` (up to 1e-3).
    """
    a = np.abs(ref)
    tol = fp16_step(np.minimum(a, RB.HALF_MAX)) + REL_TOL * a + FP16_FLOOR
    if model == "blinn_phong":
        tol = tol + a * (s.shininess * 1.2e-7)[..., None]
    return tol


def direct_errors(got, ref, model, s) -> tuple[np.ndarray, np.ndarray]:
    """(error, tolerance) per value; the reference is clamped to the fp16 range as the target saturates."""
    r = np.minimum(ref, RB.HALF_MAX)
    err = np.abs(np.asarray(got, np.float64)[..., :3] - r)
    return err, direct_tolerance(r, model, s)


# -- the bound --------------------------------------------------------------------------------


def light_irradiance(p, lights) -> np.ndarray:
    """(..., len(lights)): the largest channel of each light's irradiance at ``p`` on a surface facing it."""
    out = []
    for L in lights:
        peak = float(np.max(L["radiance"]))
        if L["kind"] == "directional":
            out.append(np.full(np.shape(p)[:-1], peak))
        else:
            atten, _ = _local_attenuation(L, p)
            with np.errstate(over="ignore"):
                out.append(peak * atten)
    return np.stack(out, axis=-1) if out else np.zeros(np.shape(p)[:-1] + (0,))


def _ggx_fresnel_peak(s, intervals: int = 64) -> np.ndarray:
    """(...): an upper bound of ``max_h D(n.h) F(h.v)`` (largest channel), rigorous, per pixel.

    On the sphere ``angle(h, v) <= angle(h, n) + angle(n, v)``, so with ``t = angle(n, h)``
    ``h.v >= cos(t + t_v)``; D falls and F rises with t. Over each interval ``[t_j, t_j+1]`` of
    ``[0, pi/2]`` the product is at most ``D(cos t_j) F(cos(min(t_j+1 + t_v, pi/2)))``; the bound is
    the largest of those. (F <= 1 alone would be 1/F0 = 25x loose for a glossy dielectric.)
    """
    t = np.linspace(0.0, 0.5 * np.pi, intervals + 1)
    tv = np.arccos(np.clip(s.n_dot_v, 0.0, 1.0))[..., None]
    a2 = s.alpha2[..., None]
    c, sn = np.cos(t[:-1]), np.sin(t[:-1])
    d = RB.D_GGX_lagrange(c, sn * sn, a2)  # (..., intervals)
    cos_hv = np.cos(np.minimum(t[1:] + tv, 0.5 * np.pi))
    m = np.clip(1.0 - cos_hv, 0.0, 1.0)
    m5 = (m * m) * (m * m) * m
    f_max = np.max(s.f0, axis=-1)[..., None]
    f = f_max + (1.0 - f_max) * m5  # F_Schlick's largest channel (F rises with F0 for every m)
    return np.max(d * f, axis=-1)


def brdf_peak(model, s) -> np.ndarray:
    """(...): an upper bound of ``max_l f_r(v, l) n.l`` (largest channel) for each pixel's material and view.

    Cook-Torrance: ``(1 - F) c_diff n.l <= c_diff``; ``D Vis F n.l <= max_h(D F) * 0.25 / (n.v (1 - k) + k)``
    (``n.l / (n.l (1 - k) + k) <= 1``; ``max_h(D F)`` from :func:`_ggx_fresnel_peak`). Blinn-Phong:
    ``c_diff + F0 (s + 8) / (8 pi)``. Both are nearly reached at the mirror direction; a smooth lobe's
    peak is huge (``1 / (pi alpha^2)``), and so is the bound there, by design: a lobe that sharp turns
    fp32 direction errors into large value errors, which the exact mirror comparison must not see.
    """
    diffuse = np.max(s.diffuse, axis=-1)
    if model == "blinn_phong":
        return diffuse + np.max(s.f0, axis=-1) * (s.shininess + 8.0) / (8.0 * np.pi)
    vis_max = 0.25 / (s.n_dot_v * (1.0 - s.k) + s.k)
    return diffuse + _ggx_fresnel_peak(s) * vis_max


def radiance_bound(model, p, n_raw, albedo, arm, lights, emissive=None, ambient_peak: float = 0.0, env_peak: float = 0.0) -> np.ndarray:
    """(...): the most radiance a lit pixel may have: ``sum_i E_i max f + emission + ambient``.

    ``ambient_peak``: the constant ambient's largest channel (no IBL), times the pixel's albedo.
    ``env_peak``: the environment's brightest radiance times ``environment.intensity`` (IBL): the
    irradiance term is at most ``env_peak * albedo (1 - metallic)`` and the split-sum specular at most
    ``env_peak`` (its LUT integral, and the multiple-scattering compensation, stay within the white
    furnace's 1).
    """
    _, _, alb, _, s = surface(p, n_raw, albedo, arm)
    e = light_irradiance(p, lights)
    bound = np.sum(e, axis=-1) * brdf_peak(model, s)
    amax = np.max(alb, axis=-1)
    bound = bound + ambient_peak * amax
    if env_peak:
        bound = bound + env_peak * (amax * (1.0 - np.clip(RB.finite_or(arm[..., 2], 0.0), 0.0, 1.0)) + 1.0)
    if emissive is not None:
        bound = bound + np.max(np.maximum(emissive, 0.0), axis=-1)
    return bound
