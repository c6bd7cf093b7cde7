"""glTF's material extensions as read from files built by hand from their specifications (tests/fixtures/gltf_builder.py):
KHR_materials_clearcoat, _sheen, _specular, _transmission, _volume and _ior, each value and map channel where the
extension puts it, the factors that switch a layer off, and one clear line for bad values. Also the Material
contract itself: its checks, its layer bits, its GPU packing, and batch fingerprints without layers unchanged.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from fixtures.gltf_builder import Gltf

from wgpu_cars import materials
from wgpu_cars.app.jobs import scene_fingerprint as fingerprint
from wgpu_cars.errors import AssetError, AssetWarning
from wgpu_cars.scene import Material, Model, Scene, TextureRef
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.gltf import load_gltf
from wgpu_cars.scene.material import Clearcoat, Sheen, SpecularColor, Transmission
from wgpu_cars.scene.model import SubMesh
from wgpu_cars.vocab import EXT_MAP, LAYER


def load_one(g: Gltf, tmp_path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error", AssetWarning)  # every extension here is supported: no warning
        model = load_gltf(g.write(tmp_path / "m.gltf"), **kw)
    return model.materials[model.submeshes[0].material]


def rgba(r, g, b, a):
    """A 2x2 RGBA image with one value per channel (so a channel read from the wrong place shows)."""
    return np.tile(np.array([r, g, b, a], np.uint8), (2, 2, 1))


def material_with(tmp_path, ext: dict, **m):
    g = Gltf()
    g.quad(g.material(extensions=ext, **m))
    g.json["extensionsUsed"] = sorted(ext)
    return load_one(g, tmp_path), g


# ---------------------------------------------------------------- KHR_materials_clearcoat


def test_clearcoat_factors_maps_and_their_channels(tmp_path):
    g = Gltf()
    tex = g.texture(rgba(200, 100, 30, 255))
    nrm = g.texture(rgba(128, 200, 255, 255))
    ext = {"KHR_materials_clearcoat": {"clearcoatFactor": 0.8, "clearcoatRoughnessFactor": 0.25, "clearcoatTexture": {"index": tex},
                                       "clearcoatRoughnessTexture": {"index": tex}, "clearcoatNormalTexture": {"index": nrm, "scale": 0.5}}}
    g.quad(g.material(extensions=ext))
    g.json["extensionsUsed"] = ["KHR_materials_clearcoat"]
    m = load_one(g, tmp_path)
    assert (m.clearcoat.factor, m.clearcoat.roughness, m.clearcoat.normal_scale) == (0.8, 0.25, 0.5)
    # the coat from R, its roughness from G (the extension's channels), read by the renderer from R
    assert m.textures["clearcoat"].image[0, 0, 0] == 200 and m.textures["clearcoat_roughness"].image[0, 0, 0] == 100
    assert m.textures["clearcoat_normal"].image[0, 0, :3].tolist() == [128, 200, 255]
    assert m.layers == LAYER["clearcoat"]
    assert materials.ext_map_bits(m) == EXT_MAP["clearcoat"] | EXT_MAP["clearcoat_roughness"] | EXT_MAP["clearcoat_normal"]


def test_a_clearcoat_of_factor_0_is_no_layer(tmp_path):
    g = Gltf()
    tex = g.texture(rgba(255, 255, 255, 255))
    g.quad(g.material(extensions={"KHR_materials_clearcoat": {"clearcoatRoughnessFactor": 0.3, "clearcoatTexture": {"index": tex}}}))
    g.json["extensionsUsed"] = ["KHR_materials_clearcoat"]
    m = load_one(g, tmp_path)
    assert m.clearcoat is None and m.layers == 0 and "clearcoat" not in m.textures


# ---------------------------------------------------------------- KHR_materials_sheen


def test_sheen_colour_roughness_and_the_alpha_channel(tmp_path):
    g = Gltf()
    col = g.texture(rgba(10, 20, 30, 40))
    rough = g.texture(rgba(0, 0, 0, 180))
    ext = {"KHR_materials_sheen": {"sheenColorFactor": [0.9, 0.5, 0.2], "sheenRoughnessFactor": 0.6, "sheenColorTexture": {"index": col},
                                   "sheenRoughnessTexture": {"index": rough}}}
    g.quad(g.material(extensions=ext))
    g.json["extensionsUsed"] = ["KHR_materials_sheen"]
    m = load_one(g, tmp_path)
    assert m.sheen.color == (0.9, 0.5, 0.2) and m.sheen.roughness == 0.6
    assert m.textures["sheen_color"].image[0, 0, :3].tolist() == [10, 20, 30]  # sRGB colour (SRGB_SLOTS)
    assert m.textures["sheen_roughness"].image[0, 0, 0] == 180  # the roughness from A
    assert m.layers == LAYER["sheen"]


def test_a_black_sheen_is_no_layer(tmp_path):
    m, _ = material_with(tmp_path, {"KHR_materials_sheen": {"sheenRoughnessFactor": 0.5}})
    assert m.sheen is None and m.layers == 0


# ---------------------------------------------------------------- KHR_materials_specular and _ior


def effective_f0(m):
    """(dielectric F0 RGB, F90) as layers.wgsl computes them for a material."""
    sc = m.specular_color or SpecularColor()
    f0 = np.minimum(0.08 * m.specular * np.array(sc.color), 1.0) * sc.factor
    return f0, sc.factor


def test_specular_colour_factor_and_their_maps(tmp_path):
    g = Gltf()
    col = g.texture(rgba(255, 128, 64, 255))
    strength = g.texture(rgba(0, 0, 0, 100))
    ext = {"KHR_materials_specular": {"specularFactor": 0.7, "specularColorFactor": [1.0, 0.5, 2.0],
                                      "specularColorTexture": {"index": col}, "specularTexture": {"index": strength}}}
    g.quad(g.material(extensions=ext))
    g.json["extensionsUsed"] = ["KHR_materials_specular"]
    m = load_one(g, tmp_path)
    f0, f90 = effective_f0(m)
    assert np.allclose(f0, [0.04 * 0.7, 0.02 * 0.7, 0.08 * 0.7]) and f90 == 0.7  # min(0.04 colour, 1) x factor; F90 = factor
    assert m.textures["specular_color"].image[0, 0, :3].tolist() == [255, 128, 64]
    assert m.textures["specular_weight"].image[0, 0, 0] == 100  # the strength from A (it scales F0 and F90)
    assert "specular" not in m.textures  # not the level map: the level is the ior's
    assert m.layers == LAYER["specular_color"]


@pytest.mark.parametrize("ior, want", [(1.5, 0.04), (1.33, ((1.33 - 1) / 2.33) ** 2), (2.4, (1.4 / 3.4) ** 2), (0.0, 1.0)])
def test_the_ior_sets_f0_even_above_what_the_level_holds(tmp_path, ior, want):
    m, _ = material_with(tmp_path, {"KHR_materials_ior": {"ior": ior}})
    f0, f90 = effective_f0(m)
    assert np.allclose(f0, want, rtol=1e-6) and f90 == 1.0
    # the level alone up to F0 0.08: no layer for ordinary glass and plastics
    assert (m.specular_color is None) == (want <= 0.08)


def test_specular_extension_with_its_defaults_is_no_layer(tmp_path):
    m, _ = material_with(tmp_path, {"KHR_materials_specular": {}})
    assert m.specular_color is None and m.specular == pytest.approx(0.5)


# ---------------------------------------------------------------- KHR_materials_transmission, _volume


def test_transmission_volume_and_ior(tmp_path):
    g = Gltf()
    t = g.texture(rgba(51, 204, 0, 255))
    ext = {"KHR_materials_transmission": {"transmissionFactor": 0.9, "transmissionTexture": {"index": t}},
           "KHR_materials_volume": {"thicknessFactor": 0.02, "attenuationDistance": 0.5, "attenuationColor": [0.9, 0.8, 0.7],
                                    "thicknessTexture": {"index": t}},
           "KHR_materials_ior": {"ior": 1.33}}
    g.quad(g.material(extensions=ext))
    g.json["extensionsUsed"] = sorted(ext)
    m = load_one(g, tmp_path)
    tr = m.transmission
    assert (tr.factor, tr.ior, tr.thickness, tr.attenuation_distance, tr.attenuation_color) == (0.9, 1.33, 0.02, 0.5, (0.9, 0.8, 0.7))
    assert m.textures["transmission"].image[0, 0, 0] == 51 and m.textures["thickness"].image[0, 0, 0] == 204  # R and G
    assert m.layers == LAYER["transmission"] and materials.forward(m)
    assert m.alpha_mode == "opaque"  # the extension: transmission is not alpha; the transparent pass draws it all the same


def test_volume_defaults_and_a_thin_wall(tmp_path):
    m, _ = material_with(tmp_path, {"KHR_materials_transmission": {"transmissionFactor": 1.0}})
    assert m.transmission.thickness == 0.0 and math.isinf(m.transmission.attenuation_distance) and m.transmission.ior == 1.5


def test_volume_without_transmission_warns_once_and_does_nothing(tmp_path):
    g = Gltf()
    g.quad(g.material(extensions={"KHR_materials_volume": {"thicknessFactor": 1.0}}))
    g.json["extensionsUsed"] = ["KHR_materials_volume"]
    with pytest.warns(AssetWarning, match="KHR_materials_volume without KHR_materials_transmission"):
        model = load_gltf(g.write(tmp_path / "m.gltf"))
    assert model.materials[0].transmission is None and model.materials[0].layers == 0


@pytest.mark.parametrize("ext, key", [
    ({"KHR_materials_volume": {"attenuationDistance": 0.0}, "KHR_materials_transmission": {"transmissionFactor": 1}},
     "KHR_materials_volume.attenuationDistance"),
    ({"KHR_materials_ior": {"ior": 0.5}}, "KHR_materials_ior.ior"),
    ({"KHR_materials_clearcoat": {"clearcoatFactor": 2.0}}, "KHR_materials_clearcoat.clearcoatFactor"),
    ({"KHR_materials_sheen": {"sheenColorFactor": [1, "x", 0]}}, "KHR_materials_sheen.sheenColorFactor"),
    ({"KHR_materials_transmission": {"transmissionFactor": float("nan")}}, "KHR_materials_transmission.transmissionFactor"),
    ({"KHR_materials_clearcoat": 3}, "KHR_materials_clearcoat"),
])
def test_bad_extension_values_are_one_line_naming_file_and_key(tmp_path, ext, key):
    g = Gltf()
    g.quad(g.material(extensions=ext))
    g.json["extensionsUsed"] = sorted(ext)
    path = g.write(tmp_path / "m.gltf")
    with pytest.raises(AssetError) as e:
        load_gltf(path)
    msg = str(e.value)
    assert "\n" not in msg and str(path) in msg and key in msg, msg


def test_an_unlit_material_has_no_layers(tmp_path):
    m, _ = material_with(tmp_path, {"KHR_materials_unlit": {}, "KHR_materials_clearcoat": {"clearcoatFactor": 1.0}})
    assert m.unlit and m.layers == 0


# ---------------------------------------------------------------- the Material contract


@pytest.mark.parametrize("make, text", [
    (lambda: Material(clearcoat=1.0), "clearcoat must be a Clearcoat"),
    (lambda: Material(sheen=Sheen((1.0, 2.0, 0.0))), "sheen color must be 3 finite numbers in [0, 1]"),
    (lambda: Material(transmission=Transmission(ior=0.9)), "transmission ior must be in [1, 10]"),
    (lambda: Material(specular_color=SpecularColor((1.0, -1.0, 0.0))), "specular color must be 3 finite numbers"),
])
def test_layer_values_are_checked_in_one_line(make, text):
    with pytest.raises(AssetError) as e:
        make()
    assert "\n" not in str(e.value) and text in str(e.value)


def test_layer_objects_check_their_own_values():
    with pytest.raises(AssetError, match="sheen color must be 3 finite numbers in"):
        Sheen((1.0, float("nan"), 0.0))
    with pytest.raises(AssetError, match="attenuation_distance must be > 0"):
        Transmission(attenuation_distance=0.0)
    with pytest.raises(AssetError, match="transmission thickness must be >= 0"):
        Transmission(thickness=-1.0)
    c = Clearcoat(2.0, -1.0)  # factors clip to [0, 1] as the other material factors do
    assert (c.factor, c.roughness) == (1.0, 0.0)
    t = Transmission()
    with pytest.raises(AssetError):
        t.ior = 20.0  # set after construction: checked like the constructor
    assert t.ior == 1.5


def test_layers_bits_and_the_gpu_packing():
    m = Material(clearcoat=Clearcoat(0.5, 0.2), sheen=Sheen((0.3, 0.2, 0.1), 0.4), specular_color=SpecularColor((1.0, 0.5, 0.5), 0.5),
                 transmission=Transmission(0.8, 1.4, 0.01, (0.5, 0.6, 0.7), 2.0), base_color=(0.5, 0.5, 0.5, 1.0))
    assert m.layers == sum(LAYER[n] for n in LAYER)
    rec = np.frombuffer(materials.pack(m, 0), dtype=materials.MATERIAL.dtype)[0]
    assert rec["clearcoat"] == pytest.approx(0.5) and rec["clearcoat_roughness"] == pytest.approx(0.2)
    assert np.allclose(rec["sheen_color"], (0.3, 0.2, 0.1)) and rec["sheen_roughness"] == pytest.approx(0.4)
    assert np.allclose(rec["specular_color"], (1.0, 0.5, 0.5)) and rec["specular_weight"] == pytest.approx(0.5)
    assert rec["transmission"] == pytest.approx(0.8) and rec["ior"] == pytest.approx(1.4)
    assert rec["attenuation_distance"] == pytest.approx(2.0)
    # where it cannot transmit (shadow maps, transparency.mode=dither): coverage 1 - factor x (1 - metallic) x mean(base colour)
    assert rec["opacity"] == pytest.approx(1.0 - 0.8 * 0.5) and rec["transmission_opacity"] == pytest.approx(1.0)
    plain = np.frombuffer(materials.pack(Material(), 0), dtype=materials.MATERIAL.dtype)[0]
    assert plain["layers"] == 0 and plain["clearcoat"] == 0 and np.allclose(plain["specular_color"], 1) and plain["specular_weight"] == 1


def test_materials_without_layers_keep_their_batch_fingerprints():
    def scene(mat):
        sc = Scene()
        sc.add("m", Model.single("m", P.sphere(0.5, 8, 4), mat))
        return sc

    plain, layered = Material(name="a"), Material(name="a", clearcoat=Clearcoat())
    assert fingerprint(scene(plain)) != fingerprint(scene(layered))
    # the layer fields are left out while None: a material without them hashes as one made before they existed
    legacy = Material(name="a")
    for k in Material.DIGEST_OPTIONAL:
        del legacy.__dict__[k]
    assert fingerprint(scene(plain)) == fingerprint(scene(legacy))


# ---------------------------------------------------------------- MTL's PBR extension keys


def test_mtl_coat_and_sheen_keys_and_the_obj_export_round_trip(tmp_path):
    from wgpu_cars.scene.mtl import parse_mtl  # noqa: PLC0415
    from wgpu_cars.scene.obj_export import export_obj  # noqa: PLC0415

    (tmp_path / "a.mtl").write_text("newmtl lacquer\nKd 0.5 0.1 0.1\nPr 0.4\nPc 1.0\nPcr 0.05\nnewmtl velvet\nKd 0.2 0.2 0.6\nPs 0.7\n")
    mats = parse_mtl(tmp_path / "a.mtl")
    assert (mats["lacquer"].clearcoat.factor, mats["lacquer"].clearcoat.roughness) == (1.0, 0.05)
    assert mats["velvet"].sheen.color == (0.7, 0.7, 0.7) and mats["velvet"].clearcoat is None
    model = Model("m", [SubMesh("q", P.plane(), 0)], [mats["lacquer"]])
    obj = export_obj(model, tmp_path / "out")
    text = (obj.with_suffix(".mtl")).read_text()
    assert "Pc 1.000000" in text and "Pcr 0.050000" in text


def test_extension_maps_beyond_the_devices_textures_per_stage_are_left_out_with_a_warning():
    from types import SimpleNamespace  # noqa: PLC0415

    from wgpu_cars.gpu.uploads import ModelCache  # noqa: PLC0415

    img = np.zeros((2, 2, 4), np.uint8)
    refs = {s: TextureRef(s, img)
            for s in ("clearcoat", "clearcoat_roughness", "clearcoat_normal", "sheen_color")}
    mat = Material("m", clearcoat=Clearcoat(), sheen=Sheen(), textures=refs)
    cache = ModelCache.__new__(ModelCache)
    model = SimpleNamespace(name="car")
    bits = materials.ext_map_bits(mat)
    cache.device = SimpleNamespace(limits={"max-sampled-textures-per-shader-stage": 37, "max-samplers-per-shader-stage": 32})
    assert cache._fit_ext_maps(model, mat, bits) == bits  # lavapipe's limits: all four
    cache.device = SimpleNamespace(limits={"max-sampled-textures-per-shader-stage": 16, "max-samplers-per-shader-stage": 16})
    with pytest.warns(AssetWarning, match=r"car: material 'm': the device binds 1 extension maps .* clearcoat_roughness, "
                                          r"clearcoat_normal, sheen_color left out"):
        assert cache._fit_ext_maps(model, mat, bits) == EXT_MAP["clearcoat"]


def test_a_deformed_draws_extension_maps_go_to_group_4_or_are_left_out_with_one_warning():
    bits = EXT_MAP["clearcoat"]
    assert materials.ext_index(False, bits, 4) == 3 and materials.ext_index(True, bits, 8) == 4
    assert materials.ext_index(True, 0, 8) is None  # no maps: no group
    materials._WARNED_GROUPS.discard(4)
    with pytest.warns(AssetWarning, match=r"the device has 4 bind groups: skinned and morphed parts are drawn without"):
        assert materials.ext_index(True, bits, 4) is None
