"""Settings layers: default < preset < scene < user < live, resolved once, with the layer of every key.

Every pair of layers is tried on one key, including a user value equal to the default (the old bug: a
scene's value beat it, because the user's settings were kept as a diff from the defaults), and a preset
named by the scene against one named by the user.
"""

from __future__ import annotations

import itertools

import pytest

from wgpu_cars.errors import SettingsError
from wgpu_cars.presets import PRESETS
from wgpu_cars.settings import LAYERS, RenderSettings, resolve, user_layer

KEY = "ssao.samples"
DEFAULT = RenderSettings().ssao.samples
# a preset that sets KEY, and a value of KEY per layer, all different from each other and from the default
PRESET = next(name for name, p in PRESETS.items() if KEY in p and p[KEY] != DEFAULT)
VALUES = {"preset": PRESETS[PRESET][KEY], "scene": 32, "user": 12, "live": 4}
assert len({DEFAULT, *VALUES.values()}) == 5


def layered(present: dict) -> dict:
    """Layer dicts for resolve() from {layer: value of KEY}; the preset layer is named by the scene layer."""
    scene = {KEY: present["scene"]} if "scene" in present else {}
    if "preset" in present:
        scene["preset"] = PRESET
    return {"scene": scene, "user": {KEY: present["user"]} if "user" in present else {},
            "live": {KEY: present["live"]} if "live" in present else {}}


@pytest.mark.parametrize("low, high", list(itertools.combinations(LAYERS, 2)), ids=lambda x: x)
def test_the_higher_layer_wins_every_pair(low, high):
    present = {name: VALUES[name] for name in (low, high) if name != "default"}
    r = resolve(**layered(present))
    assert r.settings.get(KEY) == VALUES.get(high, DEFAULT)
    assert r.origin[KEY] == (f"preset:{PRESET}" if high == "preset" else high)


@pytest.mark.parametrize("low", ["preset", "scene"])
def test_a_user_value_equal_to_the_default_still_beats_lower_layers(low):
    # the repro: scene ssao.samples = 32, --set ssao.samples=16 (the default) rendered 32
    scene = {KEY: 32} if low == "scene" else {"preset": PRESET}
    r = resolve(scene, user_layer([f"{KEY}={DEFAULT}"]))
    assert r.settings.get(KEY) == DEFAULT and r.origin[KEY] == "user"
    r = resolve(scene, user_layer({KEY: DEFAULT}))
    assert r.settings.get(KEY) == DEFAULT and r.origin[KEY] == "user"
    r = resolve(scene, user_layer(RenderSettings().with_overrides({KEY: DEFAULT})))
    assert r.settings.get(KEY) == DEFAULT and r.origin[KEY] == "user"


def test_a_preset_named_by_the_user_replaces_the_scenes_but_not_the_scenes_own_keys():
    other = next(name for name in PRESETS if name != PRESET)
    r = resolve({"preset": PRESET, "tonemap.operator": "agx"}, user_layer([f"preset={other}"]))
    assert r.settings.preset == other and r.origin["preset"] == "user"
    for k, v in PRESETS[other].items():
        assert r.settings.get(k) == v and r.origin[k] == f"preset:{other}"
    assert r.settings.tonemap.operator == "agx" and r.origin["tonemap.operator"] == "scene"  # scene > preset
    # and the live layer may name a third one
    r = resolve({"preset": PRESET}, user_layer([f"preset={other}"]), {"preset": "none"})
    assert r.settings.preset == "none" and r.settings.render_scale == RenderSettings().render_scale


def test_unset_keys_come_from_the_defaults_and_sources_lists_only_set_ones():
    r = resolve({"bloom.mode": "off"}, user_layer(["aa=fxaa"]))
    assert r.sources() == {"bloom.mode": "scene", "aa": "user"}
    assert r.origin["ssao.radius"] == "default" and r.settings.ssao.radius == RenderSettings().ssao.radius


def test_each_layer_is_validated_with_its_own_name():
    with pytest.raises(SettingsError, match="^scene 'x.toml': settings: ssao.samples"):
        resolve({KEY: 1000}, scene_source="scene 'x.toml': settings")
    with pytest.raises(SettingsError, match="--set: unknown setting 'ssao.sample'"):
        user_layer(["ssao.sample=3"])
    with pytest.raises(SettingsError, match="viewer: bloom.mode"):
        resolve(live={"bloom.mode": "bright"})


def test_a_renderer_settings_object_means_what_was_set_on_it():
    s = RenderSettings().with_overrides({"preset": PRESET, KEY: DEFAULT})
    assert user_layer(s) == {"preset": PRESET, KEY: DEFAULT}
    plain = RenderSettings(render_scale=2.0)  # made with the constructor: its non-default keys
    assert user_layer(plain) == {"render_scale": 2.0}
