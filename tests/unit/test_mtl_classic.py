"""Classic (Phong-era) MTL materials mapped to metallic-roughness, the Assimp mapping behind a switch, bump-as-colour (no GPU)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from fixtures import gradient, solid, write_png, write_text

from wgpu_cars.errors import AssetWarning
from wgpu_cars.scene.mtl import looks_like_normal_map, normal_map_encoding, parse_mtl, phong_roughness


def mats(tmp_path, text, images=None, **kw):
    for name, img in (images or {}).items():
        write_png(tmp_path / name, img)
    write_text(tmp_path / "m.mtl", text)
    return parse_mtl(tmp_path / "m.mtl", **kw)


def test_phong_exponent_to_roughness_formula():
    for ns in (0.0, 10.0, 96.078431, 1000.0):
        alpha = np.sqrt(2.0 / (ns + 2.0))  # Walter et al. 2007: Ns = 2 / alpha^2 - 2
        assert phong_roughness(ns) == pytest.approx(np.sqrt(alpha))
    assert phong_roughness(0.0) == 1.0 and phong_roughness(-5.0) == 1.0


def test_classic_material_is_a_dielectric_with_a_specular_level(tmp_path):
    m = mats(tmp_path, """
        newmtl suit
        Ka 0.2 0.2 0.2
        Kd 0.3 0.2 0.1
        Ks 0.25 0.25 0.25
        Ns 96.078431
        illum 3
        newmtl matte
        Kd 0.5 0.5 0.5
        Ks 0.9 0.9 0.9
        illum 1
        newmtl flat
        Kd 1 0 0
        illum 0
        newmtl plain
        Kd 0.5 0.5 0.5
        """)
    suit = m["suit"]
    assert suit.base_color == (0.3, 0.2, 0.1, 1.0) and suit.metallic == 0.0  # Ka with illum 3 is not metallic here
    # a grey Ks is the lobe's F0 (three.js's Blinn-Phong), held to the dielectric's 0.08: level 1
    assert suit.specular == 1.0 and suit.roughness == pytest.approx(phong_roughness(96.078431))
    assert m["matte"].specular == 0.0  # illum 1: diffuse only
    assert m["flat"].unlit and not suit.unlit  # illum 0: colour only
    assert m["plain"].specular == 0.5 and m["plain"].roughness == 0.5  # nothing said: a neutral dielectric


def test_map_ks_is_a_specular_map_by_default_and_metallic_on_request(tmp_path):
    ks = gradient(4, 4)
    text = "newmtl m\nKs 0.5 0.5 0.5\nmap_Kd kd.png\nmap_Ks ks.png\n"
    imgs = {"kd.png": solid(4, 4, (200, 150, 100)), "ks.png": ks}
    classic = mats(tmp_path, text, imgs)["m"]
    assert "metallic" not in classic.textures and classic.metallic == 0.0
    spec = classic.textures["specular"]
    lum = np.rint(ks.astype(np.float32) @ np.array([0.2126, 0.7152, 0.0722], np.float32)).astype(np.uint8)
    assert spec.image.shape == (4, 4, 1) and np.array_equal(spec.image[:, :, 0], lum)  # a colour map: its luminance
    assert classic.specular == 1.0  # Ks 0.5: F0 0.08 (the most a dielectric holds), which the map multiplies
    assimp = mats(tmp_path / "b", text, imgs, specular_map="metallic")["m"]
    assert assimp.textures["metallic"].name.endswith("ks.png") and assimp.metallic == 1.0 and "specular" not in assimp.textures
    with pytest.raises(ValueError, match="specular_map must be one of"):
        mats(tmp_path / "c", text, imgs, specular_map="shiny")


def test_pbr_keys_anywhere_keep_the_pbr_reading(tmp_path):
    m = mats(tmp_path, "newmtl a\nPr 0.3\nnewmtl b\nNs 250\nKs 0.1 0.1 0.1\nmap_Ks ks.png\n", {"ks.png": solid(2, 2, (90, 90, 90))})
    assert m["b"].roughness == pytest.approx(0.5)  # Blender's inverse, as before: the file is a PBR file
    assert m["b"].textures["metallic"].name.endswith("ks.png") and m["b"].specular == 0.5


def test_map_ns_becomes_a_roughness_map_texel_by_texel(tmp_path):
    ns = np.array([[0, 64], [128, 255]], np.uint8)
    m = mats(tmp_path, "newmtl m\nNs 200\nmap_Ns ns.png\n", {"ns.png": ns})["m"]
    r = m.textures["roughness"].image[:, :, 0]
    expect = np.rint(np.power(2.0 / (200.0 * ns / 255.0 + 2.0), 0.25) * 255.0).astype(np.uint8)
    assert np.array_equal(r, expect) and m.roughness == 1.0
    assert r[0, 0] == 255 and r[1, 1] < r[0, 1]  # exponent 0 is fully rough; a higher exponent is smoother


def test_blender_exports_keep_blenders_rules(tmp_path):
    m = mats(tmp_path, "# Blender 3.6.2 MTL File: 'x.blend'\nnewmtl m\nNs 250\nKa 0.6 0.6 0.6\nKs 0.7 0.7 0.7\nillum 3\n"
                       "map_Ns rough.png\n", {"rough.png": solid(2, 2, (90, 90, 90))})["m"]
    assert m.metallic == pytest.approx(0.6) and m.specular == pytest.approx(0.7)
    assert np.all(m.textures["roughness"].image[:, :, 0] == 90) and m.roughness == 1.0  # Blender wrote roughness there


def test_normal_map_detector():
    assert looks_like_normal_map(solid(4, 4, (128, 128, 255)))
    assert looks_like_normal_map(solid(4, 4, (100, 150, 200)))
    assert not looks_like_normal_map(solid(4, 4, (200, 120, 60)))  # a brown photo
    assert not looks_like_normal_map(solid(4, 4, (128, 128, 128)))  # grey: B too low


def test_colour_photo_in_map_bump_becomes_the_base_colour(tmp_path):
    photo = gradient(8, 8)  # R and G ramps, B 200: neither grey nor (0.5, 0.5, 1) on average
    photo[..., 2] = 40
    with pytest.warns(AssetWarning, match=r"m\.mtl:2: bump map 'photo\.png' of material 'm' is a colour image.*used as the base colour"):
        m = mats(tmp_path, "newmtl m\nmap_Bump photo.png\nKd 0.2 0.2 0.2\n", {"photo.png": photo})["m"]
    assert "normal" not in m.textures and np.array_equal(m.textures["base_color"].image, photo)
    assert m.base_color == (1.0, 1.0, 1.0, 1.0)  # the map is the colour, as map_Kd would be


def test_colour_photo_in_map_bump_next_to_map_kd_is_ignored(tmp_path):
    photo = solid(4, 4, (200, 120, 60))
    with pytest.warns(AssetWarning, match="is a colour image, neither a height map nor a normal map; ignored"):
        m = mats(tmp_path, "newmtl m\nmap_Kd kd.png\nbump photo.png\n", {"photo.png": photo, "kd.png": solid(4, 4, (1, 2, 3))})["m"]
    assert "normal" not in m.textures and m.textures["base_color"].image[0, 0, 0] == 1


def test_real_normal_and_height_maps_in_map_bump_stay_normals(tmp_path):
    nrm = solid(4, 4, (128, 128, 255))
    nrm[0, 0] = (170, 100, 230)
    with warnings.catch_warnings():
        warnings.simplefilter("error", AssetWarning)
        m = mats(tmp_path, "newmtl n\nmap_Bump nrm.png\nnewmtl h\nmap_Bump h.png\n",
                 {"nrm.png": nrm, "h.png": np.full((4, 4), 90, np.uint8)})
    assert np.array_equal(m["n"].textures["normal"].image, nrm) and "base_color" not in m["n"].textures
    assert m["h"].textures["normal"].options.get("converted_from_height")


def test_dissolve_is_blend(tmp_path):
    m = mats(tmp_path, "newmtl glass\nKd 0.1 0.1 0.1\nd 0.3\nillum 4\n")["glass"]
    assert m.alpha_mode == "blend" and m.alpha_factor == pytest.approx(0.3)


def test_phong_specular_is_the_lobes_f0_and_a_tinted_one_is_a_metal(tmp_path):
    """Ks is F0 of the normalised Blinn-Phong lobe (three.js MeshPhongMaterial: F_Schlick(Ks)), up to a dielectric's 0.08;
    a tinted Ks (gold, copper: the Phong recipe for metals) is a metal whose base colour is Ks."""
    m = mats(tmp_path, """
        newmtl plastic
        Kd 0.6 0.1 0.1
        Ks 0.02 0.02 0.02
        Ns 60
        newmtl bright
        Kd 0.6 0.1 0.1
        Ks 0.5 0.5 0.5
        newmtl gold
        Kd 0.75164 0.60648 0.22648
        Ks 0.628281 0.555802 0.366065
        Ns 51.2
        newmtl black_plastic
        Kd 0.01 0.01 0.01
        Ks 0.5 0.5 0.5
        """)
    assert m["plastic"].specular == pytest.approx(0.02 / 0.08) and m["plastic"].metallic == 0.0  # F0 = Ks exactly
    assert m["bright"].specular == 1.0 and m["bright"].base_color[:3] == (0.6, 0.1, 0.1)  # F0 0.08, the dielectric's most
    gold = m["gold"]  # the OpenGL teapot table's gold
    assert gold.metallic == 1.0 and gold.base_color[:3] == pytest.approx((0.628281, 0.555802, 0.366065))
    assert m["black_plastic"].metallic == 0.0  # a dark diffuse under a grey Ks is a plastic, not a metal


def test_map_ka_is_an_ambient_colour_not_occlusion_in_classic_files(tmp_path):
    kd = solid(4, 4, (60, 40, 30))
    classic = mats(tmp_path, "newmtl m\nmap_Kd kd.png\nmap_Ka kd.png\n", {"kd.png": kd})["m"]
    assert "ao" not in classic.textures  # the colour map again, as old exporters write it: not a darkening AO map
    assimp = mats(tmp_path / "b", "newmtl m\nmap_Kd kd.png\nmap_Ka kd.png\n", {"kd.png": kd}, specular_map="metallic")["m"]
    assert "ao" in assimp.textures  # files made for the original keep its reading


def srgb_encode(v):
    """The sRGB transfer function (IEC 61966-2-1), to 8 bits: how an older pack saved its normal map."""
    v = np.asarray(v, np.float64)
    e = np.where(v <= 0.0031308, v * 12.92, 1.055 * v ** (1 / 2.4) - 0.055)
    return np.clip(np.rint(e * 255.0), 0, 255).astype(np.uint8)


def bumpy_normals(n=16, seed=3):
    """A tangent-space normal map's linear values v = n / 2 + 1/2 of random unit normals within 40 degrees of +Z."""
    rng = np.random.default_rng(seed)
    t = np.radians(rng.uniform(0, 40, (n, n)))
    p = rng.uniform(0, 2 * np.pi, (n, n))
    nrm = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=2)
    return nrm * 0.5 + 0.5


def test_gamma_encoded_normal_maps_are_told_from_plain_ones_and_from_photos():
    v = bumpy_normals()
    plain = np.clip(np.rint(v * 255), 0, 255).astype(np.uint8)
    gamma = srgb_encode(v)
    m = gamma.reshape(-1, 3).mean(axis=0) / 255
    assert m[0] > 0.7 and m[1] > 0.7 and m[2] > 0.95  # the older packs' (0.75, 0.75, 0.97), which failed the plain test
    assert normal_map_encoding(plain) == "linear" and normal_map_encoding(gamma) == "srgb"
    assert normal_map_encoding(solid(4, 4, (188, 188, 255))) == "srgb"  # flat (0, 0, 1), gamma-encoded
    assert normal_map_encoding(solid(4, 4, (200, 120, 60))) is None  # a brown photo
    photo = gradient(8, 8)
    photo[..., 2] = 40
    assert normal_map_encoding(photo) is None


def test_a_gamma_encoded_normal_map_is_decoded_not_rejected(tmp_path):
    v = bumpy_normals()
    with warnings.catch_warnings():
        warnings.simplefilter("error", AssetWarning)  # not a "colour image"
        m = mats(tmp_path, "newmtl m\nmap_Kd kd.png\nmap_Bump -bm 0.8 n.png\n",
                 {"n.png": srgb_encode(v), "kd.png": solid(4, 4, (90, 90, 90))})["m"]
    ref = m.textures["normal"]
    assert ref.options.get("decoded_from_srgb") and m.normal_scale == pytest.approx(0.8)
    got = ref.image[:, :, :3].astype(np.float64) / 255.0 * 2.0 - 1.0
    want = v * 2.0 - 1.0
    assert np.abs(got - want).max() < 0.03  # back to the normals (8-bit steps of the sRGB curve)
    assert np.abs(np.linalg.norm(got, axis=2) - 1.0).max() < 0.03  # unit vectors again
