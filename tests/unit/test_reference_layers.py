"""The numpy mirror of the glTF material extensions' lobes (wgpu_cars/qa/reference/brdf.py, common/layers.wgsl)
against the extensions' own formulas, published values, Monte Carlo integrals and analytic properties.

This mirror is the oracle of the pixel tests (tests/gpu/test_material_layers.py), so it is checked on its own:

* KHR_materials_clearcoat: the layered BRDF equals the extension's ``mix(material, clearcoat_brdf, clearcoat x
  fresnel(0.04, Nc.V))``, transcribed here from its text with the textbook GGX and Smith-Schlick forms; F0 of
  ior 1.5 is 0.04; the coat's NDF is normalised; a white furnace (Monte Carlo) never gains energy.
* KHR_materials_sheen: the Charlie NDF is normalised (analytic); the fitted albedo E_sheen matches its
  quadrature; the albedo scaling keeps a white furnace at or below 1 wherever E <= 1.
* KHR_materials_specular: F0 = min(0.04 x colour, 1) x factor and F90 = factor; factor 0 is a pure Lambert
  material (the extension's words); the F90 split equals Schlick's F = F0 + (F90 - F0)(1 - v.h)^5 evaluated
  directly, for both lighting models.
* KHR_materials_volume / _transmission: Beer's law with sigma = -ln(c) / d gives c at d; the blur's mip is zero
  at ior 1 (three.js's applyIorToRoughness).
* The WGSL's numbers (the fit, the floors) are the mirror's.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from wgpu_cars.qa.reference import brdf as RB

LAYERS_WGSL = Path(__file__).resolve().parents[2] / "shaders_wgsl" / "common" / "layers.wgsl"
UP = np.array([0.0, 0.0, 1.0])


def hemisphere(rng, count):
    z = rng.uniform(0.0, 1.0, count)
    phi = rng.uniform(0.0, 2.0 * np.pi, count)
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


def view(mu):
    return np.array([np.sqrt(1.0 - mu * mu), 0.0, mu])


def furnace(b, g, rng, count=400_000):
    """int f_r (n.l) dl over the hemisphere, Monte Carlo with uniform directions (pdf 1 / 2 pi)."""
    l = hemisphere(rng, count)
    return RB.eval_layered(b, g, l).mean(axis=0) * 2.0 * np.pi


# -- the WGSL is the mirror ------------------------------------------------------------


def test_the_wgsl_sheen_fit_and_constants_are_the_mirrors():
    text = LAYERS_WGSL.read_text()
    body = text[text.index("fn sheen_albedo"):]
    body = body[:body.index("\n}\n")]
    rows = []
    for name in "abcd":
        line = re.search(rf"let {name} = (.*);", body).group(1)
        rows.append(tuple(float(x.replace(" ", "")) for x in re.findall(r"[-+]?\s*\d+\.\d+(?:e[-+]?\d+)?", line)))
    # Horner's form writes the signs as operators: compare magnitudes in order, and the signs through a value
    for got, want in zip(rows, RB.SHEEN_ALBEDO_FIT):
        assert np.allclose(np.abs(got), np.abs(want), rtol=0, atol=0)
    assert float(re.search(r"const MIN_SHEEN_ROUGHNESS: f32 = ([\d.]+);", text).group(1)) == RB.MIN_SHEEN_ROUGHNESS
    assert float(re.search(r"const CLEARCOAT_F0: f32 = ([\d.]+);", text).group(1)) == RB.CLEARCOAT_F0


def test_the_wgsl_horner_signs_give_the_mirrors_values():
    # evaluate the WGSL text's polynomials (as written, with their operators) at a few roughnesses
    text = LAYERS_WGSL.read_text()
    body = text[text.index("fn sheen_albedo"):text.index("fn eval_sheen_lobe")]
    for r in (0.07, 0.3, 1.0):
        x = np.sqrt(r)
        env = {"x": x}
        for name, p in zip("abcd", RB.SHEEN_ALBEDO_FIT):
            expr = re.search(rf"let {name} = (.*);", body).group(1)
            assert eval(expr, {}, env) == pytest.approx(np.polyval(p, x), rel=1e-12)


# -- KHR_materials_clearcoat ----------------------------------------------------------------


def textbook_coat(nc, v, l, rough):
    """The extension's clearcoat_brdf: D(a) G(a) / (4 |V.Nc| |L.Nc|) times L.Nc, a = r^2, GGX and Smith-Schlick."""
    r = RB.clamp_roughness(rough)
    h = (v + l) / np.linalg.norm(v + l, axis=-1, keepdims=True)
    ncv = np.clip(RB.dot(nc, v), RB.MIN_N_DOT_V, 1.0)
    ncl = np.clip(RB.dot(nc, l), 0.0, 1.0)
    d = RB.D_GGX(np.clip(RB.dot(nc, h), 0.0, 1.0), r * r)
    g = RB.G_Smith(ncv, ncl, RB.k_direct(r))
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(ncl > 0, d * g / (4.0 * ncv * ncl) * ncl, 0.0)
    return out


@pytest.mark.parametrize("cc, rough, mu", [(1.0, 0.05, 0.9), (0.5, 0.3, 0.4), (1.0, 0.6, 0.15)])
def test_clearcoat_is_the_extensions_fresnel_coat_mix(cc, rough, mu):
    rng = np.random.default_rng(1)
    n, v = UP, view(mu)
    albedo, base_rough, metallic = np.array([0.6, 0.2, 0.1]), 0.5, 0.2
    l = hemisphere(rng, 2000)
    b0 = RB.brdf_surface(n, v, albedo, base_rough, metallic)
    material = RB.eval_cook_torrance(b0, l)
    b, g = RB.layered_surface(n, v, albedo, base_rough, metallic, 0.5, RB.Layers(clearcoat=cc, clearcoat_roughness=rough))
    ncv = float(RB.dot(n, v))
    fresnel = 0.04 + (1.0 - 0.04) * (1.0 - abs(ncv)) ** 5  # the extension's clearcoat_fresnel
    want = material * (1.0 - cc * fresnel) + (cc * fresnel * textbook_coat(n, v, l, rough))[:, None]
    assert np.allclose(RB.eval_layered(b, g, l), want, rtol=2e-6, atol=1e-9)


def test_clearcoat_f0_is_that_of_ior_1_5_and_zero_factor_is_no_coat():
    assert ((1.0 - 1.5) / (1.0 + 1.5)) ** 2 == pytest.approx(RB.CLEARCOAT_F0, abs=1e-15)
    assert RB.F_Schlick1(1.0, RB.CLEARCOAT_F0) == pytest.approx(0.04)
    assert RB.F_Schlick1(0.0, RB.CLEARCOAT_F0) == pytest.approx(1.0)
    rng = np.random.default_rng(2)
    n, v, l = UP, view(0.6), hemisphere(rng, 500)
    b0 = RB.brdf_surface(n, v, (0.5, 0.5, 0.5), 0.4, 0.0)
    b, g = RB.layered_surface(n, v, (0.5, 0.5, 0.5), 0.4, 0.0, 0.5, RB.Layers(clearcoat=0.0, clearcoat_roughness=0.1))
    assert np.array_equal(RB.eval_layered(b, g, l), RB.eval_cook_torrance(b0, l))


@pytest.mark.parametrize("rough", [0.05, 0.3, 0.8])
def test_the_coats_ndf_is_normalised(rough):
    # int D(h) (n.h) dh = 1 over the hemisphere of half vectors (analytic property of GGX), by a midpoint rule
    k = 20000
    th = (np.arange(k) + 0.5) / k * (np.pi / 2)
    a = RB.clamp_roughness(rough) ** 2
    total = np.sum(RB.D_GGX_lagrange(np.cos(th), np.sin(th) ** 2, a * a) * np.cos(th) * np.sin(th)) * (np.pi / 2 / k) * 2 * np.pi
    assert total == pytest.approx(1.0, abs=2e-3)


@pytest.mark.parametrize("mu", [0.05, 0.3, 0.7, 1.0])
def test_a_coated_white_furnace_keeps_its_energy(mu):
    # white Lambert base (no specular of its own: F0 = F90 = 0) under a full coat: the base keeps 1 - c F_c, the coat
    # reflects at most c F_c (its lobe's albedo is below 1): the total stays below 1, and the base's share is exact
    rng = np.random.default_rng(3)
    n, v = UP, view(mu)
    layers = RB.Layers(specular_weight=0.0, clearcoat=1.0, clearcoat_roughness=0.2)
    b, g = RB.layered_surface(n, v, np.ones(3), 1.0, 0.0, 0.5, layers)
    total = furnace(b, g, rng)
    w = float(g["cc_weight"])
    assert np.all(total <= 1.0 + 0.01)
    no_coat = RB.Layers(specular_weight=0.0, clearcoat=0.0)
    b2, g2 = RB.layered_surface(n, v, np.ones(3), 1.0, 0.0, 0.5, no_coat)
    base = furnace(b2, g2, rng)
    assert base == pytest.approx(np.ones(3), abs=0.01)  # Lambert with no specular: the furnace is 1 (Monte Carlo)
    coat_only = total - (1.0 - w) * base
    assert np.all(coat_only >= 0.0) and np.all(coat_only <= w + 0.01)


# -- KHR_materials_sheen ----------------------------------------------------------------------


@pytest.mark.parametrize("rough", [0.07, 0.3, 1.0])
def test_the_charlie_ndf_is_normalised(rough):
    k = 40000
    th = (np.arange(k) + 0.5) / k * (np.pi / 2)
    total = np.sum(RB.D_Charlie(np.cos(th), rough) * np.cos(th) * np.sin(th)) * (np.pi / 2 / k) * 2 * np.pi
    assert total == pytest.approx(1.0, abs=1e-4)


def test_the_charlie_visibility_is_the_extensions_listing():
    # the extension's l(x) at alpha 1 (mix weight 0): a / (1 + b x^c) + d x + e with the first column of constants
    x = 0.3
    want = 21.5473 / (1.0 + 3.82987 * x ** 0.19823) - 1.97760 * x - 4.32054
    assert RB.sheen_l(x, 1.0) == pytest.approx(want)
    # lambda is continuous at cos = 0.5 (the listing's two branches meet)
    a = 0.09
    assert RB.sheen_lambda(0.5 - 1e-9, a) == pytest.approx(RB.sheen_lambda(0.5, a), rel=1e-6)


@pytest.mark.parametrize("mu, rough", [(0.05, 0.07), (0.3, 0.07), (0.1, 0.2), (0.6, 0.2), (0.25, 0.45), (0.9, 0.45),
                                       (0.05, 0.8), (0.5, 1.0), (1.0, 1.0)])
def test_the_sheen_albedo_fit_matches_its_quadrature(mu, rough):
    assert float(RB.sheen_albedo(mu, rough)) == pytest.approx(RB.sheen_albedo_quadrature(mu, rough, 256), abs=0.012)


@pytest.mark.parametrize("mu, rough", [(0.4, 0.3), (0.8, 0.5), (0.3, 1.0)])
def test_sheen_albedo_scaling_keeps_a_white_furnace_at_most_1(mu, rough):
    # KHR_materials_sheen's albedo scaling: white Lambert under a white sheen; where E_sheen <= 1 the total is <= 1
    rng = np.random.default_rng(4)
    n, v = UP, view(mu)
    layers = RB.Layers(specular_weight=0.0, sheen_color=(1.0, 1.0, 1.0), sheen_roughness=rough)
    b, g = RB.layered_surface(n, v, np.ones(3), 1.0, 0.0, 0.5, layers)
    e = float(RB.sheen_albedo(mu, rough))
    assert e <= 1.0
    total = furnace(b, g, rng)
    assert np.all(total <= 1.0 + 0.015)
    # and it is the sheen's albedo plus the scaled base: (1 - E) x 1 + E (Monte Carlo of the lobe against the fit)
    assert total == pytest.approx(np.full(3, 1.0), abs=0.03)


# -- KHR_materials_specular -------------------------------------------------------------------------


def schlick90(cos, f0, f90):
    return f0 + (f90 - f0) * (1.0 - cos) ** 5


@pytest.mark.parametrize("model", ["pbr", "blinn_phong"])
@pytest.mark.parametrize("tint, factor, metallic", [((1.0, 0.3, 0.3), 1.0, 0.0), ((2.0, 2.0, 2.0), 0.4, 0.0), ((1.0, 1.0, 1.0), 0.7, 0.3)])
def test_specular_colour_and_factor_are_schlick_with_f90(model, tint, factor, metallic):
    rng = np.random.default_rng(5)
    n, v = UP, view(0.5)
    l = hemisphere(rng, 1000)
    albedo, rough = np.array([0.3, 0.6, 0.2]), 0.35
    b, g = RB.layered_surface(n, v, albedo, rough, metallic, 0.5, RB.Layers(specular_tint=tint, specular_weight=factor))
    got = RB.eval_layered(b, g, l, model)
    # directly: F0 = min(0.04 tint, 1) factor mixed with the albedo by metallic, F90 = factor mixed with 1
    f0 = RB.mix(np.minimum(0.04 * np.array(tint), 1.0) * factor, albedo, metallic)
    f90 = RB.mix(factor, 1.0, metallic)
    ref = RB.brdf_surface(n, v, albedo, rough, metallic)
    h = (v + l) / np.linalg.norm(v + l, axis=-1, keepdims=True)
    nl = np.clip(RB.dot(n, l), 0.0, 1.0)[:, None]
    if model == "pbr":
        F = schlick90(np.clip(RB.dot(h, v), 0, 1)[:, None], f0, f90)
        nh = np.clip(RB.dot(n, h), 0, 1)
        spec = (RB.D_GGX(nh, ref.alpha2 ** 0.5) * RB.V_SmithSchlick(ref.n_dot_v, nl[:, 0], ref.k))[:, None] * F
        want = ((1.0 - F) * ref.diffuse + spec) * nl
    else:  # Blinn-Phong has no Fresnel: F0 scales its lobe, F90 nothing
        ref.f0 = f0
        want = RB.eval_blinn_phong(ref, l)
    assert np.allclose(got, want, rtol=1e-6, atol=1e-9)


def test_specular_factor_0_is_a_pure_diffuse_material():
    # "A value of zero disables the specular reflection, resulting in a pure diffuse material" (KHR_materials_specular)
    rng = np.random.default_rng(6)
    n, v, l = UP, view(0.3), hemisphere(rng, 500)
    albedo = np.array([0.8, 0.4, 0.2])
    b, g = RB.layered_surface(n, v, albedo, 0.2, 0.0, 0.5, RB.Layers(specular_tint=(1.0, 0.5, 0.5), specular_weight=0.0))
    assert np.allclose(RB.eval_layered(b, g, l), albedo / np.pi * np.clip(RB.dot(n, l), 0, 1)[:, None], rtol=1e-12, atol=0)


def test_the_default_specular_level_is_ior_1_5():
    assert float(RB.dielectric_f0(0.5)) == pytest.approx(((1.5 - 1.0) / (1.5 + 1.0)) ** 2)


# -- KHR_materials_transmission / _volume --------------------------------------------------------------


def test_beers_law_gives_the_attenuation_colour_at_the_attenuation_distance():
    c, d = np.array([0.5, 0.8, 0.9]), 0.02
    assert np.allclose(RB.beer_transmittance(c, d, d), c)
    sigma = -np.log(c) / d  # the extension's attenuation coefficient
    for x in (0.001, 0.01, 0.05):
        assert np.allclose(RB.beer_transmittance(c, x, d), np.exp(-sigma * x))
    assert np.array_equal(RB.beer_transmittance(c, 0.1, np.inf), np.ones(3))


def test_the_transmission_blur_is_none_at_ior_1_and_full_from_1_5():
    assert RB.transmission_lod(1024, 0.8, 1.0) == 0.0
    assert RB.transmission_lod(1024, 0.8, 1.5) == pytest.approx(8.0)
    assert RB.transmission_lod(1024, 0.8, 1.25) == pytest.approx(4.0)
