"""The stress run's value checks (wgpu_cars/qa/stress.py) catch what they are for: planted one-line faults.

Each planted fault is a copy of the shader folder with one line changed, selected with
WGPU_CARS_SHADERS (the pipeline cache keys on the shader root, so the copy compiles apart from the
real shaders). The same stress case passes on the real shaders and fails on the copy, with the
problem the check is for. A NaN that the production variant's ``sanitize_hdr`` turns into 0 is
shown to be invisible there, which is why the stress run uses the STRICT_HDR variant.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from wgpu_cars.gpu import shaders
from wgpu_cars.materials import layer_flags
from wgpu_cars.qa import stress
from wgpu_cars.renderer import Renderer

ROOT = shaders.shader_root()

# name: (file, line as it is, the planted line, stress case (seed, index), settings forced on the case, expected problem)
PLANTS = {
    # a missing clamp before pow(): n.h < 0 for a view below a normal-mapped surface, pow(negative, s) = NaN
    "nan_blinn_phong_pow": ("common/brdf.wgsl",
                            "    let spec = s.f0 * ((s.shininess + 8.0) * (0.125 * INV_PI)) * pow(n_dot_h, s.shininess);",
                            "    let spec = s.f0 * ((s.shininess + 8.0) * (0.125 * INV_PI)) * pow(dot(s.n, h), s.shininess);",
                            (0, 1), {"lighting.model": "blinn_phong"}, "non-finite values in hdr (written by lighting"),
    # the Karis weight without its 1 +: a black 2x2 box weighs 1 / 0 and 0 * Inf = NaN, in the bloom chain only
    "nan_bloom_karis_weight": ("passes/bloom_mips.wgsl", "    return 1.0 / (1.0 + luminance(c));", "    return 1.0 / luminance(c);",
                               (0, 2), {"bloom.mode": "mips"}, "non-finite values in bloom_mip_2 (written by bloom)"),
    # a BRDF error: Schlick's Fresnel with (1 - cos)^4 instead of ^5
    "brdf_fresnel_exponent": ("common/brdf.wgsl", "    return f0 + (1.0 - f0) * (m2 * m2 * m);\n}\n\n// Lagarde",
                              "    return f0 + (1.0 - f0) * (m2 * m2);\n}\n\n// Lagarde",
                              (0, 0), {"lighting.model": "pbr"}, "differ from the direct-light mirror"),
    # emission counted twice: no direct-light error (the mirror's view has no emission), but brighter than the bound
    "emission_doubled": ("passes/lighting.wgsl", "        color += textureLoad(t_gb_emissive, px, 0).rgb;",
                         "        color += textureLoad(t_gb_emissive, px, 0).rgb * 2.0;",
                         (0, 0), {"lighting.model": "pbr"}, "above the bound of the lights present"),
}


def plant(tmp_path, monkeypatch, file, old, new):
    """A copy of the shader folder with ``old`` (exactly once in ``file``) replaced by ``new``, made current."""
    root = tmp_path / "shaders"
    shutil.copytree(ROOT, root)
    text = (root / file).read_text()
    assert text.count(old) == 1, f"{file}: the line to plant on occurs {text.count(old)} times"
    (root / file).write_text(text.replace(old, new))
    monkeypatch.setenv("WGPU_CARS_SHADERS", str(root))


def case_for(seed_index, forced):
    case = stress.make_case(*seed_index)
    case.settings.update(forced)
    return case


@pytest.mark.parametrize("name", list(PLANTS))
def test_a_planted_fault_fails_the_stress_case_that_passes_without_it(gpu, tmp_path, monkeypatch, name):
    file, old, new, seed_index, forced, expected = PLANTS[name]
    clean = stress.run_case(case_for(seed_index, forced), gpu)
    assert clean.problems == [], clean.problems
    plant(tmp_path, monkeypatch, file, old, new)
    planted = stress.run_case(case_for(seed_index, forced), gpu)
    print(f"{name}: {planted.problems}")  # shown with -s
    assert any(expected in p for p in planted.problems), planted.problems


def test_the_production_variant_hides_the_planted_nan(gpu, tmp_path, monkeypatch):
    # why the stress run needs STRICT_HDR: with the production sanitize_hdr the same fault leaves a finite image
    file, old, new, seed_index, forced, _ = PLANTS["nan_blinn_phong_pow"]
    plant(tmp_path, monkeypatch, file, old, new)
    case = case_for(seed_index, forced)
    hdr = Renderer(size=case.size, settings=case.settings, gpu=gpu, cache_dir=False).render_hdr(case.scene)
    assert np.all(np.isfinite(hdr))
    with shaders.strict_hdr():
        strict = Renderer(size=case.size, settings=case.settings, gpu=gpu, cache_dir=False).render_hdr(case.scene)
    assert (~np.isfinite(strict)).sum() > 0


def test_strict_variant_is_compiled_only_inside_the_stress_block():
    src = lambda: shaders.load("passes/lighting.wgsl", {"EMISSIVE": False, "SHADOWS": False, "DIR_SHADOWS": False,  # noqa: E731
                                                        "POINT_SHADOWS": False, "SPOT_SHADOWS": False, "SSAO": False, "IBL": False,
                                                        "BRIGHT": False, **layer_flags(0)}).text
    production = src()
    assert "o[i] = clamp(x, 0.0, HALF_MAX);" in production and "s[i] = min(c[i], HALF_MAX);" not in production
    key = shaders.variant_key()
    with shaders.strict_hdr():
        strict = src()
        assert shaders.variant_key() != key  # pipelines built here are cached apart
    assert "s[i] = min(c[i], HALF_MAX);" in strict and "o[i] = clamp(x, 0.0, HALF_MAX);" not in strict
    assert src() == production and shaders.variant_key() == key
