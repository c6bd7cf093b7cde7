"""The numpy mirrors (wgpu_cars/reference) against the literature: properties and known values.

These are the oracle the GPU tests compare the shaders with, so they are
checked here on their own: finiteness at every edge, ranges, normalisation of
the GGX NDF, reciprocity, a white-furnace energy bound, equality with the
textbook (LearnOpenGL) form, attenuation windows, and the tone mappers'
monotonicity, range and published reference points.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from wgpu_cars.qa.reference import brdf as RB
from wgpu_cars.qa.reference import filters as RF
from wgpu_cars.qa.reference import tonemap as RT

FAST = settings(max_examples=200, deadline=None)
UP = np.array([0.0, 0.0, 1.0])

finite = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)
special_vec = st.sampled_from([(0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, -1.0), (1.0, 0.0, 0.0), (1e-30, 0.0, 0.0), (1e-3, 0.0, 1.0)])
vec = st.one_of(special_vec, st.tuples(finite, finite, finite))
unit01 = st.one_of(st.sampled_from([0.0, 1.0, RB.MIN_ROUGHNESS]), st.floats(0.0, 1.0))


@st.composite
def shading_batch(draw):
    """A batch of (n, v, l, albedo, roughness, metallic) with edge values mixed in."""
    size = draw(st.integers(1, 16))
    arr = lambda elem: np.array(draw(st.lists(elem, min_size=size, max_size=size)))  # noqa: E731
    return arr(vec), arr(vec), arr(vec), arr(st.tuples(unit01, unit01, unit01)), arr(unit01), arr(unit01)


def shading_inputs(n_raw, v_raw):
    """n and v as the lighting pass makes them: safe_normalize with its fallbacks."""
    n = RB.safe_normalize(n_raw, np.array([0.0, 1.0, 0.0]))
    return n, RB.safe_normalize(v_raw, n)


def unit_hemisphere(rng, count, min_cos=0.0):
    """Random unit vectors around +z with cos(theta) >= min_cos."""
    z = rng.uniform(min_cos, 1.0, count)
    phi = rng.uniform(0.0, 2.0 * np.pi, count)
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


# -- BRDF: finiteness and range ------------------------------------------------------


@FAST
@given(shading_batch())
def test_brdfs_are_finite_and_non_negative_everywhere(batch):
    n_raw, v_raw, l_raw, albedo, rough, metal = batch
    # l as given (unit, zero or any length: a point light on the surface gives l = 0)
    n, v = shading_inputs(n_raw, v_raw)
    for fn in (RB.brdf_cook_torrance, RB.brdf_blinn_phong):
        with np.errstate(over="raise"):
            out = fn(n, v, RB.safe_normalize(l_raw, np.zeros(3)), albedo, rough, metal)
        assert np.all(np.isfinite(out)), fn.__name__
        assert np.all(out >= 0.0), fn.__name__
        # the shader's early return: nothing from below the horizon
        below = RB.dot(n, RB.safe_normalize(l_raw, np.zeros(3))) <= 0.0
        assert np.all(out[below] == 0.0), fn.__name__


@FAST
@given(hnp.arrays(np.float64, st.integers(1, 32), elements=st.floats(allow_nan=True, allow_infinity=True)))
def test_clamp_roughness_maps_anything_into_range(r):
    out = RB.clamp_roughness(r)
    assert np.all((out >= RB.MIN_ROUGHNESS) & (out <= 1.0))
    assert np.all(out[~np.isfinite(r)] == 1.0)
    inside = np.isfinite(r) & (r >= RB.MIN_ROUGHNESS) & (r <= 1.0)
    assert np.array_equal(out[inside], r[inside])


def test_brdf_at_the_edges_of_its_parameters():
    rng = np.random.default_rng(3)
    n = np.tile(UP, (4096, 1))
    v = unit_hemisphere(rng, 4096, min_cos=-1.0)  # back-facing views too
    l = unit_hemisphere(rng, 4096, min_cos=-1.0)
    grazing = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 1e-7], [0.0, 1.0, -1e-7]])
    v[:3], l[3:6] = grazing, grazing
    for rough in (0.0, RB.MIN_ROUGHNESS, 1.0):
        for metal in (0.0, 1.0):
            for alb in (0.0, 1.0):
                for fn in (RB.brdf_cook_torrance, RB.brdf_blinn_phong):
                    with np.errstate(over="raise"):
                        out = fn(n, v, l, np.full(3, alb), np.full(4096, rough), np.full(4096, metal))
                    assert np.all(np.isfinite(out)) and np.all(out >= 0.0)


@FAST
@given(st.floats(-2.0, 3.0), st.tuples(unit01, unit01, unit01), unit01)
def test_fresnel_lies_between_f0_and_one(cos_theta, f0, rough):
    f0 = np.array(f0)
    f = RB.F_Schlick(cos_theta, f0)
    assert np.all(f >= f0 - 1e-15) and np.all(f <= 1.0 + 1e-15)
    fr = RB.F_SchlickRoughness(cos_theta, f0, rough)
    assert np.all(fr >= f0 - 1e-15) and np.all(fr <= 1.0 + 1e-15)
    # Schlick's end points: F(1) = F0, F(0) = 1
    assert np.allclose(RB.F_Schlick(1.0, f0), f0)
    assert np.allclose(RB.F_Schlick(0.0, f0), 1.0)


def test_f0_and_lambert():
    assert np.allclose(RB.f0_from(np.array([0.2, 0.5, 0.9]), 0.0), 0.04)
    assert np.allclose(RB.f0_from(np.array([0.2, 0.5, 0.9]), 1.0), [0.2, 0.5, 0.9])
    # Lambert's directional albedo is the albedo: integral of c/pi cos over the hemisphere
    assert np.allclose(RB.Fd_Lambert(np.ones(3)) * np.pi, 1.0)


def test_the_specular_level_sets_the_dielectric_f0():
    albedo = np.array([0.2, 0.5, 0.9])
    assert np.allclose(RB.f0_from(albedo, 0.0, 1.0), 0.08) and np.allclose(RB.f0_from(albedo, 0.0, 0.0), 0.0)
    assert np.allclose(RB.f0_from(albedo, 1.0, 0.0), albedo)  # metals keep their albedo whatever the level
    assert np.allclose(RB.f0_from(albedo, 0.0, 7.0), 0.08)  # clamped to [0, 1], as brdf.wgsl f0_from
    # float32, as the shader computes it: 0.08 x 0.5 is exactly the 0.04 the renderer used before
    assert RB.f0_from(albedo.astype(np.float32), np.float32(0.0), np.float32(0.5))[0] == np.float32(0.04)
    n = np.array([0.0, 0.0, 1.0])
    s = {lv: RB.brdf_surface(n, n, np.zeros(3), 0.3, 0.0, specular=lv) for lv in (0.25, 0.5, 1.0)}
    peak = {lv: RB.eval_cook_torrance(x, n)[0] for lv, x in s.items()}  # black dielectric at normal incidence: D Vis F0
    assert peak[1.0] / peak[0.5] == pytest.approx(2.0) and peak[0.25] / peak[0.5] == pytest.approx(0.5)


# -- GGX NDF -------------------------------------------------------------------------


@pytest.mark.parametrize("roughness", [RB.MIN_ROUGHNESS, 0.1, 0.3, 0.5, 0.8, 1.0])
def test_ggx_ndf_projected_area_integrates_to_one(roughness):
    # the NDF's defining normalisation: integral over the hemisphere of D(h) (n.h) dw = 1 (Walter et al. 2007, eq. 4)
    alpha = roughness * roughness
    theta = np.concatenate([[0.0], np.geomspace(1e-7, np.pi / 2, 400_000)])
    integrand = RB.D_GGX(np.cos(theta), alpha) * np.cos(theta) * np.sin(theta) * 2.0 * np.pi
    total = float(np.sum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(theta)))
    assert total == pytest.approx(1.0, abs=2e-4)


def test_lagrange_form_of_ggx_equals_the_textbook_form():
    rng = np.random.default_rng(5)
    n = np.tile(UP, (2000, 1))
    h = unit_hemisphere(rng, 2000)
    nxh = np.cross(n, h)
    for r in (RB.MIN_ROUGHNESS, 0.3, 1.0):
        a = r * r
        assert np.allclose(RB.D_GGX_lagrange(h[:, 2], RB.dot(nxh, nxh), a * a), RB.D_GGX(h[:, 2], a), rtol=1e-9)


def test_lagrange_form_keeps_the_ggx_peak_in_float32():
    # the reason brdf.wgsl uses it: near n.h = 1, (n.h)^2 (a^2 - 1) + 1 cancels in fp32
    r = 0.05
    rng = np.random.default_rng(9)
    h64 = np.concatenate([rng.normal(0.0, r * r, (1000, 2)), np.ones((1000, 1))], axis=1)  # within the highlight
    h64 /= np.linalg.norm(h64, axis=-1, keepdims=True)
    h = h64.astype(np.float32)
    ref = RB.D_GGX(h.astype(np.float64)[:, 2] / np.linalg.norm(h.astype(np.float64), axis=-1), r * r)
    n = np.array([[0.0, 0.0, 1.0]], np.float32)
    nxh = np.cross(n, h)
    lagrange32 = RB.D_GGX_lagrange(h[:, 2], RB.dot(nxh, nxh), np.float32(r**4))
    naive32 = RB.D_GGX(h[:, 2], np.float32(r * r))
    assert lagrange32.dtype == np.float32
    assert np.abs(lagrange32 / ref - 1).max() < 1e-5
    assert np.abs(naive32 / ref - 1).max() > 1e-2  # what the fix avoids


def test_half_vector_below_the_horizon_keeps_d_at_its_horizon_value():
    # back-facing v (normal maps, silhouettes) with n.(v + l) < 0 puts h below the horizon; n.h is clamped
    # to 0 there, and D must be D(0), not 1 / |n x h|^4 (infinite at h = -n, for l shorter than v)
    n = np.array([[0.0, 0.0, 1.0]] * 3)
    v = np.array([[0.0, 0.0, -1.0], [0.6, 0.0, -0.8], [0.0, 0.6, -0.8]])
    l = np.array([[0.0, 0.0, 0.5], [-0.3, 0.0, 0.2], [0.0, 0.1, 0.3]])
    for rough in (RB.MIN_ROUGHNESS, 0.5):
        s = RB.brdf_surface(n, v, np.full(3, 0.5), rough, 1.0)
        out = RB.eval_cook_torrance(s, l)
        assert np.all(np.isfinite(out))
        n_dot_l = l[:, 2]
        h = RB.safe_normalize(v + l, n)
        F = RB.F_Schlick(np.clip(RB.dot(h, v), 0, 1), s.f0)
        spec = (RB.D_GGX(0.0, rough * rough) * RB.V_SmithSchlick(s.n_dot_v, n_dot_l, s.k))[:, None] * F
        assert np.allclose(out, (spec + (1 - F) * s.diffuse) * n_dot_l[:, None], rtol=1e-12)


def test_importance_samples_follow_the_ggx_distribution():
    count = 8192
    xi = RB.hammersley(np.arange(count), count)
    for roughness in (0.1, 0.5, 1.0):
        for n in (UP, np.array([0.0, 0.0, -1.0]), np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])):
            h = RB.importance_sample_GGX(xi, n, roughness)
            assert np.allclose(np.linalg.norm(h, axis=-1), 1.0)
            cos_h = h @ n
            assert cos_h.min() >= -1e-12
        # empirical CDF of n.h against the CDF of the density D(h) (n.h)
        a2 = roughness**4
        c = np.sort(RB.importance_sample_GGX(xi, UP, roughness)[:, 2])
        # P(n.h <= c) = 1 - integral_{c^2}^{1} pi D du with u = cos^2; closed form of that integral:
        cdf = 1.0 - (1.0 - c * c) / (1.0 + (a2 - 1.0) * c * c)
        emp = (np.arange(count) + 0.5) / count
        assert np.abs(cdf - emp).max() < 2e-3


def test_hammersley_points():
    p = RB.hammersley(np.arange(4), 4)
    assert np.allclose(p, [[0.0, 0.0], [0.25, 0.5], [0.5, 0.25], [0.75, 0.75]])
    assert RB.reverse_bits32(1) == 0x80000000 and RB.reverse_bits32(0xF0) == 0x0F000000


# -- Smith G, cancelled visibility and the textbook form -------------------------------


def test_k_remappings():
    assert RB.k_direct(0.0) == pytest.approx(0.125) and RB.k_direct(1.0) == pytest.approx(0.5)
    assert RB.k_ibl(1.0) == pytest.approx(0.5) and RB.k_ibl(0.5) == pytest.approx(0.125)


@FAST
@given(st.floats(0.05, 1.0), st.floats(0.05, 1.0), st.floats(0.0, 1.0))
def test_cancelled_visibility_equals_g_over_4_nv_nl(nv, nl, roughness):
    k = RB.k_direct(roughness)
    assert RB.V_SmithSchlick(nv, nl, k) == pytest.approx(RB.G_Smith(nv, nl, k) / (4.0 * nv * nl), rel=1e-12)


@FAST
@given(st.data())
def test_shader_cook_torrance_equals_the_learnopengl_form(data):
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    count = 64
    v = unit_hemisphere(rng, count, min_cos=0.05)
    l = unit_hemisphere(rng, count, min_cos=0.05)
    keep = np.linalg.norm(v + l, axis=-1) > 1e-6
    n = np.tile(UP, (count, 1))
    albedo = rng.uniform(0, 1, (count, 3))
    rough = RB.clamp_roughness(rng.uniform(0, 1, count))
    metal = rng.uniform(0, 1, count)
    ours = RB.brdf_cook_torrance(n, v, l, albedo, rough, metal)[keep]
    exact = RB.textbook_cook_torrance(n, v, l, albedo, rough, metal, eps=0.0)[keep]
    assert np.allclose(ours, exact, rtol=1e-10, atol=0.0)
    # LearnOpenGL's + 1e-4 in the denominator changes the specular term by at most 1e-4 / (4 n.v n.l) relative
    loggl = RB.textbook_cook_torrance(n, v, l, albedo, rough, metal)[keep]
    bound = 1e-4 / (4.0 * v[keep, 2] * l[keep, 2])
    assert np.all(np.abs(loggl - ours) <= ours * bound[:, None] + 1e-15)


# -- reciprocity and energy -----------------------------------------------------------


@FAST
@given(st.data())
def test_brdfs_are_reciprocal(data):
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    count = 64
    n = np.tile(UP, (count, 1))
    # above MIN_N_DOT_V: there the n.v clamp is inactive and f(l, v) = f(v, l) exactly
    a = unit_hemisphere(rng, count, min_cos=2e-4)
    b = unit_hemisphere(rng, count, min_cos=2e-4)
    albedo = rng.uniform(0, 1, (count, 3))
    rough = rng.uniform(0, 1, count)
    metal = rng.uniform(0, 1, count)
    for fn in (RB.brdf_cook_torrance, RB.brdf_blinn_phong):
        f_ab = fn(n, a, b, albedo, rough, metal) / b[:, 2:3]
        f_ba = fn(n, b, a, albedo, rough, metal) / a[:, 2:3]
        assert np.allclose(f_ab, f_ba, rtol=1e-9, atol=0.0), fn.__name__


def directional_albedo(theta_v: float, roughness: float, metallic: float, albedo: float = 1.0, count: int = 4096):
    """White-furnace integral E(v) = integral of f_r(v, l) (n.l) dl, per channel.

    The specular lobe by GGX importance sampling of h (pdf_l = D (n.h) / (4 v.h)),
    the diffuse rest by cosine sampling (pdf = n.l / pi), both on Hammersley points.
    """
    n = UP
    v = np.array([math.sin(theta_v), 0.0, math.cos(theta_v)])
    s = RB.brdf_surface(n, v, np.full(3, albedo), roughness, metallic)
    spec_only = dataclasses.replace(s, diffuse=np.zeros(3))
    xi = RB.hammersley(np.arange(count), count)
    r = RB.clamp_roughness(roughness)
    h = RB.importance_sample_GGX(xi, n, r)
    v_dot_h = h @ v
    l = 2.0 * v_dot_h[:, None] * h - v
    pdf = RB.D_GGX(h[:, 2], r * r) * h[:, 2] / (4.0 * np.maximum(v_dot_h, 1e-12))
    e_spec = np.mean(RB.eval_cook_torrance(spec_only, l) / pdf[:, None], axis=0)
    rad = np.sqrt(xi[:, 1])
    phi = 2.0 * np.pi * xi[:, 0]
    lc = np.stack([rad * np.cos(phi), rad * np.sin(phi), np.sqrt(1.0 - xi[:, 1])], axis=-1)
    diffuse = RB.eval_cook_torrance(s, lc) - RB.eval_cook_torrance(spec_only, lc)
    e_diff = np.mean(diffuse * np.pi / np.maximum(lc[:, 2:3], 1e-12), axis=0)
    return e_spec + e_diff


@pytest.mark.parametrize("roughness", [RB.MIN_ROUGHNESS, 0.1, 0.3, 0.5, 0.8, 1.0])
def test_white_furnace_cook_torrance_does_not_create_energy(roughness):
    tol = 3e-3  # quadrature error: E(v=n) of a smooth white metal comes out 1 within 1e-4
    for deg in (0, 15, 30, 45, 60, 75, 85, 89, 89.9):
        metal = directional_albedo(math.radians(deg), roughness, 1.0)
        assert metal.max() <= 1.0 + tol, (deg, metal)
        dielectric = directional_albedo(math.radians(deg), roughness, 0.0)
        if deg <= 45:
            assert dielectric.max() <= 1.0 + tol, (deg, dielectric)
        else:
            # Known property of LearnOpenGL's kD = 1 - F(h.v) (not of this code): the diffuse weight is not
            # the complement of the specular directional albedo, so a white dielectric reflects up to ~9%
            # more than it receives at grazing view (measured 1.095 at 80 deg, roughness 0.045).
            assert dielectric.max() <= 1.10, (deg, dielectric)
    assert directional_albedo(0.0, RB.MIN_ROUGHNESS, 1.0) == pytest.approx(np.ones(3), abs=1e-3)


# -- lights ---------------------------------------------------------------------------


def test_distance_attenuation_window():
    r = 5.0
    d = np.linspace(0.0, 2 * r, 2001)
    a = RB.distance_attenuation(d * d, 1.0 / r)
    # Karis 2013 written out independently: saturate(1 - (d/r)^4)^2 / max(d^2, 0.01^2)
    ref = np.clip(1.0 - (d / r) ** 4, 0.0, 1.0) ** 2 / np.maximum(d * d, 1e-4)
    assert np.allclose(a, ref, rtol=1e-12)
    assert np.all(a[d >= r] == 0.0) and np.all(a[d < r] > 0.0)
    assert np.all(np.diff(a) <= 0.0)  # never brighter further away
    near = d < 0.1 * r
    far_enough = near & (d > 0.01)
    # well inside the range it is the inverse square law
    assert np.allclose(a[far_enough] * d[far_enough] ** 2, 1.0, atol=2e-4)
    assert np.isfinite(RB.distance_attenuation(0.0, 1.0 / r))


def test_spot_attenuation_cone():
    inner, outer = math.radians(20.0), math.radians(30.0)
    cos_outer = math.cos(outer)
    inv_span = 1.0 / (math.cos(inner) - cos_outer)
    ang = np.radians(np.linspace(0.0, 90.0, 9001))
    s = RB.spot_attenuation(np.cos(ang), cos_outer, inv_span)
    assert np.all(s[ang >= outer] == 0.0)
    assert np.allclose(s[ang <= inner], 1.0)
    mid = (ang > inner) & (ang < outer)
    assert np.all((s[mid] > 0.0) & (s[mid] < 1.0))
    assert np.all(np.diff(s) <= 0.0)


# -- float32 capability ---------------------------------------------------------------


def test_mirrors_keep_float32():
    rng = np.random.default_rng(11)
    n = np.tile(UP, (256, 1))
    v = unit_hemisphere(rng, 256, 0.1)
    l = unit_hemisphere(rng, 256, 0.1)
    alb = rng.uniform(0, 1, (256, 3))
    rough = rng.uniform(0.2, 1, 256)
    metal = rng.uniform(0, 1, 256)
    args64 = (n, v, l, alb, rough, metal)
    args32 = tuple(a.astype(np.float32) for a in args64)
    for fn in (RB.brdf_cook_torrance, RB.brdf_blinn_phong):
        o32, o64 = fn(*args32), fn(*args64)
        assert o32.dtype == np.float32 and o64.dtype == np.float64
        assert np.allclose(o32, o64, rtol=1e-4, atol=1e-7)
    x = np.geomspace(1e-6, 65504, 64).astype(np.float32)[:, None].repeat(3, 1)
    for op in RT.OPERATORS:
        t32 = RT.tonemap(op, x)
        assert t32.dtype == np.float32, op
        assert np.allclose(t32, RT.tonemap(op, x.astype(np.float64)), atol=2e-5), op


def test_sanitize_hdr_and_safe_normalize():
    c = np.array([[np.nan, -1.0, np.inf], [-np.inf, 1e9, 0.5]], np.float32)
    assert np.array_equal(RB.sanitize_hdr(c), np.array([[0.0, 0.0, 65504.0], [0.0, 65504.0, 0.5]], np.float32))
    fb = np.array([0.0, 1.0, 0.0])
    v = np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 1.0], [np.inf, 0.0, 0.0], [3.0, 0.0, 4.0], [1e-13, 0.0, 0.0]])
    out = RB.safe_normalize(v, fb)
    assert np.allclose(out, [fb, fb, fb, [0.6, 0.0, 0.8], fb])


# -- tone mapping ---------------------------------------------------------------------

SPECIAL = np.array([0.0, 1e-6, 1.0, 1e4, 65504.0])


def ramp():
    return np.unique(np.concatenate([SPECIAL, np.linspace(0.0, 4.0, 4001), np.geomspace(1e-6, 65504.0, 4001)]))


@pytest.mark.parametrize("op", RT.OPERATORS)
def test_tonemappers_are_monotonic_bounded_and_finite(op):
    x = ramp()
    grey = RT.tonemap(op, np.repeat(x[:, None], 3, axis=1))
    assert np.all(np.isfinite(grey)) and np.all((grey >= 0.0) & (grey <= 1.0))
    assert np.all(np.diff(grey, axis=0) >= -1e-12), op
    # channels of a grey input stay (almost) equal; AgX's inset/outset rows do not sum to exactly 1
    # (Blender's matrices), which tints its highlights by up to 5e-4
    assert np.ptp(grey, axis=1).max() < (1e-3 if op == "agx" else 1e-4)
    for enc in RT.ENCODINGS:
        out = RT.tonemap_pass(np.repeat(x[:, None], 3, axis=1), op, enc)
        assert np.all(np.isfinite(out)) and np.all((out >= 0.0) & (out <= 1.0))
        assert np.all(np.diff(out, axis=0) >= -1e-12), (op, enc)


# Largest per-channel drop along a colour ramp. Exposure, Reinhard and PBR Neutral never darken a
# channel. ACES's output matrix and AgX's outset mix channels after the curve (by design: highlights
# desaturate towards white), so a saturated channel can dim slightly while the others still rise:
# measured 1.4e-5 (ACES) and 7.9e-4 (AgX) over 3000 random colours, both under a quarter of an 8-bit step.
CHANNEL_DROP = {"exposure": 0.0, "reinhard": 0.0, "neutral": 0.0, "aces": 1e-4, "agx": 1.5e-3}


@FAST
@given(st.sampled_from(RT.OPERATORS), st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0)))
def test_tonemappers_are_monotonic_along_any_colour_ramp(op, color):
    t = np.geomspace(1e-6, 65504.0, 600)
    out = RT.tonemap(op, t[:, None] * np.array(color)[None, :])
    assert np.all(np.isfinite(out)) and np.all((out >= 0.0) & (out <= 1.0))
    assert -np.diff(out, axis=0).min() <= CHANNEL_DROP[op] + 1e-12, (op, color)
    # and the brightness of the whole colour never goes down by more than rounding-level amounts
    assert -np.diff(RB.luminance(out)).min() <= 1e-4, (op, color)


def test_tonemap_reference_values():
    g = lambda op, x: float(RT.tonemap(op, np.full((1, 3), x))[0, 0])  # noqa: E731
    assert g("reinhard", 1.0) == pytest.approx(0.5)
    assert g("exposure", 1.0) == pytest.approx(1.0 - math.exp(-1.0))
    for op in RT.OPERATORS:
        assert g(op, 0.0) == pytest.approx(0.0, abs=1e-12), op
    # Khronos PBR Neutral: below the compression start it is the identity minus the 0.04 offset,
    # and for x < 0.08 the offset is the toe x - 6.25 x^2 (so 0 -> 0 and the curve is C1 at 0.08)
    assert g("neutral", 0.5) == pytest.approx(0.46)
    assert g("neutral", 0.02) == pytest.approx(6.25 * 0.02**2)
    assert g("neutral", 0.08) == pytest.approx(0.04)
    peak = 0.96  # x = 1: c = 0.96, compressed to 1 - d^2 / (peak + d - start), d = 0.24, start = 0.76
    assert g("neutral", 1.0) == pytest.approx(1.0 - 0.24**2 / (peak + 0.24 - 0.76))
    # ACES fitted (Hill): for grey the matrices' rows sum to 1, so it is the RRT+ODT rational fit itself
    fit = lambda v: (v * (v + 0.0245786) - 0.000090537) / (v * (0.983729 * v + 0.4329510) + 0.238081)  # noqa: E731
    assert g("aces", 0.18) == pytest.approx(fit(0.18), abs=2e-5)
    assert 0.09 < g("aces", 0.18) < 0.12  # mid grey lands near 10% display-linear, as ACES's sRGB ODT does
    assert g("aces", 1e4) == 1.0  # the fit tends to 1 / 0.983729 > 1, so it clips
    # AgX: the log range is mid grey 0.18 minus 10 and plus 6.5 stops (Sobotka's AgX base)
    assert 2.0**RT.AGX_MIN_EV == pytest.approx(0.18 * 2.0**-10, rel=1e-4)
    assert 2.0**RT.AGX_MAX_EV == pytest.approx(0.18 * 2.0**6.5, rel=1e-4)
    agx_mid = float(RT.encode_gamma22(np.float64(g("agx", 0.18))))
    assert agx_mid == pytest.approx(0.5, abs=0.02)  # mid grey near 50% display value


def test_display_encodings():
    x = np.array([0.0, 0.0031308, 0.5, 1.0, 2.0, -1.0])
    s = RT.encode_srgb(x)
    assert s[0] == 0.0 and s[3] == pytest.approx(1.0) and s[4] == pytest.approx(1.0) and s[5] == 0.0
    assert s[2] == pytest.approx(0.735357, abs=1e-6)
    # the two branches of IEC 61966-2-1 meet at the threshold
    assert 1.055 * 0.0031308 ** (1 / 2.4) - 0.055 == pytest.approx(0.0031308 * 12.92, abs=1e-6)
    assert RT.encode_gamma22(np.array([0.5]))[0] == pytest.approx(0.5 ** (1 / 2.2))
    assert np.all(np.diff(RT.encode_srgb(np.linspace(0, 1, 10001))) > 0)


def test_tonemap_pass_applies_exposure_before_the_operator():
    x = np.geomspace(1e-4, 1e3, 50)[:, None].repeat(3, 1)
    for op in RT.OPERATORS:
        assert np.allclose(RT.tonemap_pass(x, op, "srgb", 2.0), RT.tonemap_pass(2.0 * x, op, "srgb", 1.0))
    assert np.allclose(RT.tonemap_pass(np.array([[np.nan, np.inf, -1.0]]), "reinhard", "gamma22"),
                       RT.tonemap_pass(np.array([[0.0, 65504.0, 0.0]]), "reinhard", "gamma22"))


# -- post filters ---------------------------------------------------------------------


def test_post_filters():
    rng = np.random.default_rng(2)
    img = rng.uniform(0, 1, (16, 16, 3))
    g = RF.grayscale(img)
    assert np.allclose(g[..., 0], img @ np.array([0.2126, 0.7152, 0.0722])) and np.ptp(g, axis=-1).max() == 0.0
    assert np.allclose(RF.grayscale(np.ones((2, 2, 3))), 1.0)
    assert np.allclose(RF.inverse(RF.inverse(img)), img)
    flat = np.full((8, 8, 3), 0.3)
    assert np.allclose(RF.sharpen(flat), 0.3)  # the kernel sums to 1
    imp = np.zeros((5, 5, 3))
    imp[2, 2] = 0.1
    sh = RF.sharpen(imp)
    assert sh[2, 2, 0] == pytest.approx(0.9) and np.all(sh[1:4, 1:4][np.arange(9).reshape(3, 3) != 4] == 0.0)
    # edges clamp to the border texel: a constant-border image's corner sees 9 c - 8 c
    corner = np.zeros((4, 4, 3))
    corner[0, 0] = 0.5
    # neighbours of (0,0) with clamping: (0,0) itself 3 more times (left/up/diagonal), (0,1) twice, (1,0) twice, (1,1)
    assert RF.sharpen(corner)[0, 0, 0] == pytest.approx(np.clip(9 * 0.5 - 3 * 0.5, 0, 1))
    with pytest.raises(ValueError, match="unknown post filter"):
        RF.post_filter("blur", img)
