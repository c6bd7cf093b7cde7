"""Settings: dotted keys, coercion, validation messages."""

import dataclasses

import pytest

from wgpu_cars.settings import PRESETS, RenderSettings, SettingsError


def test_from_strings_coerces_types():
    s = RenderSettings.from_strings(["lighting.model=blinn_phong", "tonemap.exposure=2.5", "culling.frustum=false", "lighting.tile_size=8"])
    assert s.lighting.model == "blinn_phong"
    assert s.tonemap.exposure == 2.5
    assert s.culling.frustum is False
    assert s.lighting.tile_size == 8


def test_unknown_key_lists_valid_keys():
    with pytest.raises(SettingsError) as e:
        RenderSettings.from_strings(["lighting.modle=pbr"])
    msg = str(e.value)
    assert "unknown setting 'lighting.modle'" in msg and "lighting.model" in msg and "tonemap.operator" in msg


@pytest.mark.parametrize("item,fragment", [
    ("lighting.model=phong", "not one of pbr, blinn_phong"),
    ("tonemap.exposure=abc", "expected float"),
    ("tonemap.exposure=nan", "expected float"),
    ("tonemap.exposure=-1", "outside"),
    ("culling.frustum=maybe", "expected bool"),
    ("lighting.tile_size=3.5", "expected int"),
    ("render_scale", "key=value"),
])
def test_bad_values_are_rejected(item, fragment):
    with pytest.raises(SettingsError, match=fragment):
        RenderSettings.from_strings([item])


def test_nested_dict_overrides_from_scene_files():
    s = RenderSettings().with_overrides({"tonemap": {"operator": "agx"}, "render_scale": 2})
    assert s.tonemap.operator == "agx" and s.render_scale == 2.0


def test_settings_are_frozen_and_round_trip():
    s = RenderSettings()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.aa = "fxaa"
    d = s.to_dict()
    assert RenderSettings().with_overrides(d) == s


def test_preset_applies_first_and_explicit_keys_win():
    s = RenderSettings.from_strings(["preset=ultra"])
    assert s.preset == "ultra" and s.ssao.samples == 64 and s.ssao.blur == "box" and s.bloom.mode == "gaussian" and s.bloom.iterations == 10
    assert s.shadows.filter == "poisson" and s.ssao.resolution == "full"
    s = RenderSettings.from_strings(["ssao.samples=8", "preset=ultra"])  # order on the command line does not matter
    assert s.ssao.samples == 8 and s.ssao.blur == "box"
    for name in PRESETS:
        RenderSettings.from_strings([f"preset={name}"])  # every preset is made of valid settings
    with pytest.raises(SettingsError, match="preset"):
        RenderSettings.from_strings(["preset=insane"])
