"""The IBL disk cache key follows the computation: a change to an IBL shader (or its includes) makes a new key."""

import re

import numpy as np
import pytest

from wgpu_cars.gpu import shaders
from wgpu_cars.passes import ibl, lighting
from wgpu_cars.scene import Environment
from wgpu_cars.settings import RenderSettings


@pytest.fixture
def env():
    return Environment("equirect", "grey", image=np.full((8, 16, 3), 0.5, np.float32))


def keys(env):
    s = RenderSettings()
    return ibl.IBLCache.env_key(env, s), ibl.IBLCache.lut_key(s)


@pytest.mark.parametrize("changed", ["passes/ibl_prefilter.wgsl", "passes/ibl_irradiance.wgsl", "passes/equirect_to_cube.wgsl",
                                     "common/envmap.wgsl", "passes/ibl_brdf_lut.wgsl", "common/brdf.wgsl"])
def test_editing_a_shader_the_maps_depend_on_changes_the_key(monkeypatch, env, changed):
    ibl.cache_version.cache_clear()
    before = keys(env)
    real = shaders.load

    def edited(entry, *a, **kw):
        src = real(entry, *a, **kw)
        if changed == entry or any(f == changed for f, _ in src.line_map):
            src.text += "\n// edited\n"
        return src

    monkeypatch.setattr(shaders, "load", edited)
    ibl.cache_version.cache_clear()
    after = keys(env)
    ibl.cache_version.cache_clear()
    maps_changed, lut_changed = before[0] != after[0], before[1] != after[1]
    lut_only = changed == "passes/ibl_brdf_lut.wgsl"
    assert maps_changed == (not lut_only)
    assert lut_changed == (lut_only or changed == "common/brdf.wgsl")


def test_the_quadrature_plan_is_part_of_the_key(monkeypatch, env):
    ibl.cache_version.cache_clear()
    before = keys(env)[0]
    monkeypatch.setattr(ibl, "QUADRATURE_ROUGHNESS", 0.6)
    ibl.cache_version.cache_clear()
    assert keys(env)[0] != before
    ibl.cache_version.cache_clear()


def test_same_inputs_same_key(env):
    assert keys(env) == keys(env)


def test_the_shader_reads_the_levels_the_precompute_writes():
    text = shaders.load("common/ibl.wgsl", {"IBL_FIS": False}).text  # the split sum (ibl.mode = fis: tests/gpu/test_ibl_fis.py)
    assert re.search(r"override IBL_LOD_EXPONENT: f32;", text)  # no default: only the pipeline sets it
    assert "pow(roughness, IBL_LOD_EXPONENT)" in text
    prog = lighting.program("pbr", lighting.Variant(ibl=True))
    assert dict(prog.constants)["IBL_LOD_EXPONENT"] == 1.0 / ibl.LEVEL_EXPONENT
    assert [round(ibl.prefilter_level_roughness(m, 6), 3) for m in range(6)] == [0.0, 0.089, 0.253, 0.465, 0.716, 1.0]
