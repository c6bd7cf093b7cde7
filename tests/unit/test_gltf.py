"""The glTF 2.0 reader: one small hand-built file per feature, asserting on the loaded data (no GPU)."""

from __future__ import annotations

import json
import math
import re
import warnings

import numpy as np
import pytest
from fixtures import write_png
from fixtures.gltf_builder import Gltf

from wgpu_cars.errors import AssetError, AssetWarning
from wgpu_cars.scene import load_model, load_scene
from wgpu_cars.scene.gltf import RANGE_IRRADIANCE, fan_triangles, load_gltf, strip_triangles
from wgpu_cars.scene.mesh import MeshData, merge


def quiet(path):
    """Load, failing on any warning: a file of supported features must load silently."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", AssetWarning)
        return load_gltf(path)


def only(model):
    assert len(model.submeshes) == 1
    sm = model.submeshes[0]
    return sm.mesh, model.materials[sm.material]


def rot_x(deg):
    h = math.radians(deg) / 2
    return [math.sin(h), 0.0, 0.0, math.cos(h)]


# ---------------------------------------------------------------- vertex data


def test_vertex_colours_float_rgba_and_normalised_rgb(tmp_path):
    g = Gltf()
    rgba = np.array([[1, 0, 0, 1], [0, 1, 0, 0.5], [0, 0, 1, 0.25], [0.2, 0.4, 0.6, 0.8]], np.float32)
    g.quad(COLOR_0=rgba)
    mesh, _ = only(quiet(g.write(tmp_path / "a.gltf")))
    assert mesh.colors.dtype == np.float32 and np.array_equal(mesh.colors, rgba)

    g = Gltf()
    u8 = np.array([[255, 0, 0], [0, 128, 0], [0, 0, 255], [51, 102, 153]], np.uint8)
    g.quad(COLOR_0=g.accessor(u8, normalized=True))
    mesh, _ = only(quiet(g.write(tmp_path / "b.gltf")))
    expect = np.concatenate([u8 / 255.0, np.ones((4, 1))], axis=1).astype(np.float32)  # RGB: alpha 1
    assert np.array_equal(mesh.colors, expect)

    g = Gltf()
    u16 = np.array([[65535, 0, 0, 65535], [0, 32768, 0, 65535], [0, 0, 65535, 0], [1, 2, 3, 4]], np.uint16)
    g.quad(COLOR_0=g.accessor(u16, normalized=True))
    mesh, _ = only(quiet(g.write(tmp_path / "c.gltf")))
    assert np.array_equal(mesh.colors, (u16 / 65535.0).astype(np.float32))


def test_no_colours_means_none_and_the_gpu_layout_is_unchanged(tmp_path):
    g = Gltf()
    g.quad()
    mesh, _ = only(quiet(g.write(tmp_path / "a.gltf")))
    assert mesh.colors is None and mesh.uvs1 is None
    assert mesh.interleaved().shape == (4, 14)


def test_second_uv_set_and_texcoord_1(tmp_path):
    g = Gltf()
    uv0 = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
    uv1 = np.array([[0.1, 0.2], [0.3, 0.4], [0.5, 0.6], [0.7, 0.8]], np.float32)
    tex = g.texture(np.full((2, 2, 3), 200, np.uint8))
    mat = g.material(pbrMetallicRoughness={"baseColorTexture": {"index": tex, "texCoord": 1}},
                     emissiveTexture={"index": tex}, emissiveFactor=[1, 1, 1])
    g.quad(mat, TEXCOORD_0=uv0, TEXCOORD_1=uv1)
    mesh, m = only(quiet(g.write(tmp_path / "a.gltf")))
    # glTF UVs are top-left based, the renderer's sampling space: stored exactly as written
    assert np.array_equal(mesh.uvs, uv0) and np.array_equal(mesh.uvs1, uv1)
    assert m.textures["base_color"].texcoord == 1 and m.textures["emissive"].texcoord == 0


def test_texcoord_2_is_warned_and_falls_back(tmp_path):
    g = Gltf()
    tex = g.texture(np.zeros((2, 2, 3), np.uint8))
    mat = g.material(pbrMetallicRoughness={"baseColorTexture": {"index": tex, "texCoord": 2}})
    g.quad(mat, TEXCOORD_0=np.zeros((4, 2)), TEXCOORD_2=np.zeros((4, 2)))
    with pytest.warns(AssetWarning) as rec:
        model = load_gltf(g.write(tmp_path / "a.gltf"))
    assert any(re.search(r"a\.gltf: texCoord 2 .*baseColorTexture", str(w.message)) for w in rec)
    _, m = only(model)
    assert m.textures["base_color"].texcoord == 0
    assert any("TEXCOORD_2 and above" in w for w in model.warnings)


def test_quantized_and_interleaved_attributes(tmp_path):
    """KHR_mesh_quantization-style data: short normals (signed normalised), unorm16 UVs, one interleaved view."""
    g = Gltf()
    n = np.array([[0, 0, 32767], [0, 0, 32767], [0, -32768, 0], [0, 0, 32767]], np.int16)
    uv = np.array([[0, 0], [65535, 0], [65535, 65535], [0, 32768]], np.uint16)
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
    stride = 12 + 8 + 4  # position, normal (6 bytes + 2 padding), uv
    raw = bytearray()
    for i in range(4):
        raw += pos[i].tobytes() + n[i].tobytes() + b"\0\0" + uv[i].tobytes()
    view = g.view(bytes(raw), stride=stride)
    attrs = {"POSITION": g.accessor(pos, view=view), "NORMAL": g.accessor(n, normalized=True, view=view, offset=12),
             "TEXCOORD_0": g.accessor(uv, normalized=True, view=view, offset=20)}
    g.json["meshes"].append({"primitives": [{"attributes": attrs, "indices": g.accessor(np.array([0, 1, 2, 0, 2, 3], np.uint8))}]})
    g.node(mesh=0)
    g.json["extensionsUsed"] = g.json["extensionsRequired"] = ["KHR_mesh_quantization"]
    mesh, _ = only(quiet(g.write(tmp_path / "q.gltf")))
    assert np.array_equal(mesh.positions, pos)
    assert np.allclose(mesh.normals[2], [0, -1, 0])  # -32768 maps to -1 (max(c / 32767, -1))
    assert np.array_equal(mesh.uvs, (uv / 65535.0).astype(np.float32))
    assert mesh.indices.tolist() == [[0, 1, 2], [0, 2, 3]]


def test_signed_normalised_integers_map_as_the_spec_says(tmp_path):
    g = Gltf()
    i8 = np.array([[-128, 127], [-127, 0], [64, -64], [1, -1]], np.int8)
    g.quad(TEXCOORD_1=g.accessor(i8, normalized=True))
    g.json["extensionsUsed"] = g.json["extensionsRequired"] = ["KHR_mesh_quantization"]  # byte UVs: the extension's table
    mesh, _ = only(quiet(g.write(tmp_path / "a.gltf")))
    expect = np.maximum(i8 / 127.0, -1.0).astype(np.float32)  # max(c / (2^(b-1) - 1), -1): -128 and -127 are both -1
    assert np.array_equal(mesh.uvs1, expect) and mesh.uvs1[0, 0] == -1.0 and mesh.uvs1[1, 0] == -1.0


def test_missing_normals_are_flat(tmp_path):
    g = Gltf()
    # two triangles folded along x = 0 at 90 degrees: smooth normals would bend, flat ones do not
    pos = [[0, 0, 0], [0, 1, 0], [1, 0, 0], [0, 0, 1]]
    m = g.mesh(pos, [0, 2, 1, 0, 1, 3])
    g.node(mesh=m)
    mesh, _ = only(quiet(g.write(tmp_path / "a.gltf")))
    assert mesh.vertex_count == 6  # corners split per face
    assert np.allclose(mesh.normals[:3], [0, 0, 1]) and np.allclose(mesh.normals[3:], [1, 0, 0])


def test_file_tangents_give_bitangent_cross_n_t_times_w(tmp_path):
    uv = [[0, 1], [1, 1], [1, 0], [0, 0]]  # u along +x, glTF v down the image: v grows towards -y
    g = Gltf()
    g.quad(TEXCOORD_0=uv, TANGENT=[[1, 0, 0, 1]] * 4)
    given, _ = only(quiet(g.write(tmp_path / "a.gltf")))
    g = Gltf()
    g.quad(TEXCOORD_0=uv)
    computed, _ = only(quiet(g.write(tmp_path / "b.gltf")))
    assert np.allclose(given.tangents, [1, 0, 0]) and np.allclose(given.bitangents, [0, 1, 0])  # cross(+z, +x) * 1
    assert np.allclose(computed.tangents, given.tangents) and np.allclose(computed.bitangents, given.bitangents)
    g = Gltf()
    g.quad(TEXCOORD_0=uv, TANGENT=[[1, 0, 0, -1]] * 4)
    flipped, _ = only(quiet(g.write(tmp_path / "c.gltf")))
    assert np.allclose(flipped.bitangents, [0, -1, 0])


def test_strips_fans_and_no_indices(tmp_path):
    assert strip_triangles(np.arange(5)).tolist() == [[0, 1, 2], [1, 3, 2], [2, 3, 4]]
    assert fan_triangles(np.arange(5)).tolist() == [[1, 2, 0], [2, 3, 0], [3, 4, 0]]
    g = Gltf()
    pos = [[0, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0]]
    n = [[0, 0, 1]] * 4
    g.node(mesh=g.mesh(pos, mode=5, NORMAL=n))  # strip, no indices
    g.node(mesh=g.mesh(pos, [0, 2, 3, 1], mode=6, NORMAL=n))  # fan
    model = quiet(g.write(tmp_path / "a.gltf"))
    strip, fan = (sm.mesh for sm in model.submeshes)
    assert strip.indices.tolist() == [[0, 1, 2], [1, 3, 2]] and fan.indices.tolist() == [[2, 3, 0], [3, 1, 0]]
    for mesh in (strip, fan):  # every triangle of both faces the same way (+Z)
        p = mesh.positions
        t = mesh.indices
        assert np.all(np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])[:, 2] < 0) or \
            np.all(np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])[:, 2] > 0)


def test_points_and_lines_are_skipped_with_one_warning(tmp_path):
    g = Gltf()
    g.quad()
    g.node(mesh=g.mesh([[0, 0, 0], [1, 0, 0]], mode=1))
    g.node(mesh=g.mesh([[0, 0, 0], [1, 0, 0]], mode=0))
    with pytest.warns(AssetWarning) as rec:
        model = load_gltf(g.write(tmp_path / "a.gltf"))
    lines = [str(w.message) for w in rec if "points and lines" in str(w.message)]
    assert len(lines) == 1 and "meshes[1].primitives[0] (LINES)" in lines[0] and "(POINTS)" in lines[0]
    assert len(model.submeshes) == 1 and lines == [w for w in model.warnings if "points and lines" in w]


# ---------------------------------------------------------------- materials


def test_pbr_factors_textures_and_default_material(tmp_path):
    g = Gltf()
    mr = np.zeros((2, 2, 3), np.uint8)
    mr[..., 1], mr[..., 2] = 90, 200  # G roughness, B metallic
    occ = np.zeros((2, 2, 3), np.uint8)
    occ[..., 0] = 77
    mat = g.material(pbrMetallicRoughness={"baseColorFactor": [0.5, 0.25, 1.0, 1.0], "metallicFactor": 0.3, "roughnessFactor": 0.6,
                                           "metallicRoughnessTexture": {"index": g.texture(mr)}},
                     occlusionTexture={"index": g.texture(occ), "strength": 0.7},
                     normalTexture={"index": g.texture(np.full((2, 2, 3), (128, 128, 255), np.uint8)), "scale": 0.4},
                     emissiveFactor=[0.1, 0.2, 0.3])
    g.quad(mat)
    g.quad()  # no material: the spec's default
    model = quiet(g.write(tmp_path / "a.gltf"))
    m = model.materials[model.submeshes[0].material]
    assert m.base_color == (0.5, 0.25, 1.0, 1.0) and m.metallic == pytest.approx(0.3) and m.roughness == pytest.approx(0.6)
    assert m.textures["roughness"].image[0, 0, 0] == 90 and m.textures["metallic"].image[0, 0, 0] == 200
    assert m.textures["ao"].image[0, 0, 0] == 77 and m.occlusion_strength == pytest.approx(0.7) and m.ao == 1.0
    assert m.normal_scale == pytest.approx(0.4) and m.emissive == pytest.approx((0.1, 0.2, 0.3))
    d = model.materials[model.submeshes[1].material]
    assert d.name == "default" and d.base_color == (1, 1, 1, 1) and d.metallic == 1.0 and d.roughness == 1.0
    assert d.alpha_mode == "opaque" and not d.double_sided and not d.textures


def test_shared_orm_image_is_the_packed_arm_texture(tmp_path):
    g = Gltf()
    orm = np.zeros((2, 2, 3), np.uint8)
    orm[..., 0], orm[..., 1], orm[..., 2] = 10, 20, 30
    t = g.texture(orm)
    g.quad(g.material(pbrMetallicRoughness={"metallicRoughnessTexture": {"index": t}}, occlusionTexture={"index": t}))
    _, m = only(quiet(g.write(tmp_path / "a.gltf")))
    refs = [m.textures[s] for s in ("ao", "roughness", "metallic")]
    assert [r.channel for r in refs] == [0, 1, 2] and len({r.key for r in refs}) == 1  # what uploads.py packs as ARM
    assert tuple(refs[0].image[0, 0, :3]) == (10, 20, 30)


def test_double_sided(tmp_path):
    g = Gltf()
    g.quad(g.material(doubleSided=True))
    g.quad(g.material())
    model = quiet(g.write(tmp_path / "a.gltf"))
    assert [model.materials[sm.material].double_sided for sm in model.submeshes] == [True, False]


def test_blend_alpha_from_factor_and_from_texture(tmp_path):
    g = Gltf()
    rgba = np.zeros((2, 2, 4), np.uint8)
    rgba[..., 0], rgba[..., 3] = 255, 128
    g.quad(g.material(alphaMode="BLEND", pbrMetallicRoughness={"baseColorFactor": [1, 0, 0, 0.5]}))
    g.quad(g.material(alphaMode="BLEND", pbrMetallicRoughness={"baseColorTexture": {"index": g.texture(rgba)}}))
    g.quad(g.material(alphaMode="MASK", alphaCutoff=0.3))
    g.quad(g.material(alphaMode="OPAQUE", pbrMetallicRoughness={"baseColorFactor": [1, 1, 1, 0.2]}))
    model = quiet(g.write(tmp_path / "a.gltf"))
    factor, texture, mask, opaque = (model.materials[sm.material] for sm in model.submeshes)
    assert factor.alpha_mode == "blend" and factor.base_color[3] == 0.5 and factor.alpha_factor == 0.5 and factor.opacity == 1.0
    assert texture.alpha_mode == "blend" and texture.alpha_factor == 1.0
    assert texture.textures["base_color"].image.shape == (2, 2, 4) and np.all(texture.textures["base_color"].image[..., 3] == 128)
    assert mask.alpha_mode == "mask" and mask.alpha_cutoff == pytest.approx(0.3)
    assert opaque.alpha_mode == "opaque"  # OPAQUE ignores alpha


def test_texture_transform_matrix(tmp_path):
    g = Gltf()
    tex = g.texture(np.zeros((2, 2, 3), np.uint8))
    tt = {"offset": [0.25, 0.5], "rotation": 0.3, "scale": [2.0, 3.0], "texCoord": 1}
    g.quad(g.material(pbrMetallicRoughness={"baseColorTexture": {"index": tex, "extensions": {"KHR_texture_transform": tt}}},
                      normalTexture={"index": tex}), TEXCOORD_1=np.zeros((4, 2)))
    g.json["extensionsUsed"] = ["KHR_texture_transform"]
    _, m = only(quiet(g.write(tmp_path / "a.gltf")))
    ref = m.textures["base_color"]
    assert ref.texcoord == 1  # the extension's texCoord overrides the textureInfo's
    # translation * rotation * scale, mat3 constructors column by column as the Khronos sample viewer writes them
    # (material.js): the rotation turns the UVs counter-clockwise in glTF's v-down UV space, so u' = c u + s v;
    # the extension's own GLSL listing has the opposite sign (KhronosGroup/glTF issue 1563)
    c, s = math.cos(0.3), math.sin(0.3)
    T = np.array([[1, 0, 0], [0, 1, 0], [0.25, 0.5, 1]]).T
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    S = np.array([[2, 0, 0], [0, 3, 0], [0, 0, 1]]).T
    expect = (T @ R @ S)[:2]
    assert np.allclose(ref.transform, expect) and np.allclose(m.uv_matrix("base_color"), expect)
    assert m.textures["normal"].transform is None and np.allclose(m.uv_matrix("normal"), np.eye(3)[:2])
    assert m.uv_scale == (1.0, 1.0)  # different transforms per map: nothing folded into the material-wide one


def test_one_shared_axis_aligned_transform_folds_into_uv_scale(tmp_path):
    g = Gltf()
    tex = g.texture(np.zeros((2, 2, 3), np.uint8))
    info = {"index": tex, "extensions": {"KHR_texture_transform": {"offset": [0.5, -0.25], "scale": [4, 2]}}}
    g.quad(g.material(pbrMetallicRoughness={"baseColorTexture": info}, emissiveTexture=info))
    _, m = only(quiet(g.write(tmp_path / "a.gltf")))
    # exactly what the G-buffer shader applies today: uv * uv_scale + uv_offset
    assert m.uv_scale == (4.0, 2.0) and m.uv_offset == (0.5, -0.25)
    assert all(r.transform is None for r in m.textures.values())
    assert np.allclose(m.uv_matrix("emissive"), [[4, 0, 0.5], [0, 2, -0.25]])


def test_sampler_wrap_and_filter_modes(tmp_path):
    g = Gltf()
    img = np.zeros((2, 2, 3), np.uint8)
    t1 = g.texture(img, {"wrapS": 33071, "wrapT": 33648, "magFilter": 9728, "minFilter": 9728})
    t2 = g.texture(img, {"minFilter": 9985})
    t3 = g.texture(img)  # no sampler: repeat, linear, mipmaps
    g.quad(g.material(pbrMetallicRoughness={"baseColorTexture": {"index": t1}}, emissiveTexture={"index": t2},
                      normalTexture={"index": t3}))
    _, m = only(quiet(g.write(tmp_path / "a.gltf")))
    a, b, c = (m.textures[s].sampler for s in ("base_color", "emissive", "normal"))
    assert (a.wrap_u, a.wrap_v, a.mag_filter, a.min_filter, a.mipmaps) == ("clamp-to-edge", "mirror-repeat", "nearest", "nearest", False)
    assert (b.wrap_u, b.wrap_v, b.min_filter, b.mipmap_filter, b.mipmaps) == ("repeat", "repeat", "linear", "nearest", True)
    assert (c.wrap_u, c.mag_filter, c.min_filter, c.mipmap_filter, c.mipmaps) == ("repeat", "linear", "linear", "linear", True)


def test_emissive_strength_unlit_and_specular_level(tmp_path):
    g = Gltf()
    g.quad(g.material(emissiveFactor=[1.0, 0.5, 0.0], extensions={"KHR_materials_emissive_strength": {"emissiveStrength": 5.0}}))
    g.quad(g.material(extensions={"KHR_materials_unlit": {}}))
    g.quad(g.material(extensions={"KHR_materials_specular": {"specularFactor": 0.5}, "KHR_materials_ior": {"ior": 2.0}}))
    g.json["extensionsUsed"] = ["KHR_materials_emissive_strength", "KHR_materials_unlit", "KHR_materials_specular", "KHR_materials_ior"]
    model = quiet(g.write(tmp_path / "a.gltf"))
    em, unlit, spec = (model.materials[sm.material] for sm in model.submeshes)
    assert em.emissive == (1.0, 0.5, 0.0) and em.emissive_strength == 5.0 and em.emits
    assert unlit.unlit and not em.unlit
    # F0 = ((2 - 1) / (2 + 1))^2 = 1/9 from the ior: the level holds F0 up to 0.08, the colour the rest; F0 x factor = 1/18
    # and F90 = the factor (KHR_materials_specular)
    assert spec.specular == 1.0
    assert 0.08 * spec.specular * spec.specular_color.color[0] * spec.specular_color.factor == pytest.approx((1 / 9) * 0.5)
    assert spec.specular_color.factor == 0.5
    assert em.specular == pytest.approx(0.04 / 0.08) and em.specular_color is None  # ior 1.5, factor 1: the renderer's F0 0.04


def test_unsupported_material_extension_warns_once_naming_every_material(tmp_path):
    g = Gltf()
    for _ in range(2):
        g.quad(g.material(extensions={"KHR_materials_anisotropy": {"anisotropyStrength": 1}}))
    g.json["extensionsUsed"] = ["KHR_materials_anisotropy"]
    with pytest.warns(AssetWarning) as rec:
        model = load_gltf(g.write(tmp_path / "a.gltf"))
    msgs = [str(w.message) for w in rec]
    # one line for the file, naming what is lost and where: not one for extensionsUsed and another for the materials
    assert msgs == [f"{tmp_path / 'a.gltf'}: KHR_materials_anisotropy is not supported (anisotropic highlights; an isotropic lobe "
                    "is drawn) (materials[0], materials[1])"]
    assert model.warnings == msgs


# ---------------------------------------------------------------- scene graph, lights, cameras


def test_node_hierarchy_with_trs_and_matrix(tmp_path):
    g = Gltf()
    m = g.mesh([[1, 0, 0], [0, 1, 0], [0, 0, 1]], [0, 1, 2], NORMAL=[[0, 0, 1]] * 3)
    child = g.node(root=False, mesh=m, translation=[0, 0, 2], rotation=rot_x(90), scale=[2, 2, 2])
    mat = np.eye(4)
    mat[:3, 3] = (10, 0, 0)
    g.node(children=[child], matrix=mat.T.reshape(-1).tolist())  # column-major
    mesh, _ = only(quiet(g.write(tmp_path / "a.gltf")))
    # child: T(0,0,2) Rx(90) S(2); Rx(90) maps y -> z and z -> -y; parent adds (10, 0, 0)
    assert np.allclose(mesh.positions, [[12, 0, 2], [10, 0, 4], [10, -2, 2]], atol=1e-6)
    assert np.allclose(mesh.normals, [[0, -1, 0]] * 3, atol=1e-6)


def test_mirroring_node_keeps_outward_faces(tmp_path):
    g = Gltf()
    m = g.mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [0, 1, 2], NORMAL=[[0, 0, 1]] * 3)
    g.node(mesh=m, scale=[1, 1, -1])
    mesh, _ = only(quiet(g.write(tmp_path / "a.gltf")))
    p, t = mesh.positions, mesh.indices
    face = np.cross(p[t[0, 1]] - p[t[0, 0]], p[t[0, 2]] - p[t[0, 0]])
    assert np.allclose(mesh.normals, [0, 0, -1]) and face[2] < 0  # winding agrees with the mirrored normal


def test_cycles_and_bad_node_indices_are_errors(tmp_path):
    g = Gltf()
    g.quad()
    d = g.doc()
    d["nodes"][0]["children"] = [0]
    with pytest.raises(AssetError, match=r"a\.gltf: nodes\[0\]\.children: node 0 is its own ancestor"):
        load_gltf(g.write(tmp_path / "a.gltf", d))
    d["nodes"][0]["children"] = [7]
    with pytest.raises(AssetError, match=r"nodes\[0\]\.children\[0\]: 7 is not an index into nodes \(1 entries\)"):
        load_gltf(g.write(tmp_path / "a.gltf", d))


def test_punctual_lights_of_each_kind(tmp_path):
    g = Gltf()
    g.quad()
    lights = [
        {"type": "directional", "intensity": 3.0, "color": [1.0, 0.9, 0.8], "name": "sun"},  # lux
        {"type": "point", "intensity": 50.0, "range": 7.5},  # candela
        {"type": "spot", "intensity": 20.0, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}},
        {"type": "point", "intensity": 2.0},
    ]
    g.json["extensions"] = {"KHR_lights_punctual": {"lights": lights}}
    g.json["extensionsUsed"] = ["KHR_lights_punctual"]
    g.node(rotation=rot_x(-90), extensions={"KHR_lights_punctual": {"light": 0}})  # -Z turned to point down
    g.node(translation=[1, 2, 3], extensions={"KHR_lights_punctual": {"light": 1}})
    g.node(translation=[0, 4, 0], rotation=rot_x(-90), extensions={"KHR_lights_punctual": {"light": 2}})
    g.node(translation=[0, 0, 5], extensions={"KHR_lights_punctual": {"light": 3}})
    model = quiet(g.write(tmp_path / "a.gltf"))
    sun, point, spot, far = model.lights
    assert (sun.kind, sun.name, sun.color) == ("directional", "sun", (1.0, 0.9, 0.8))
    # the extension's units as they stand: 3 lux is an irradiance of 3, 50 cd gives 50 / d^2 (the reference viewers' reading)
    assert sun.intensity == pytest.approx(3.0) and np.allclose(sun.direction, [0, -1, 0]) and sun.cast_shadows
    assert point.kind == "point" and point.intensity == pytest.approx(50.0) and point.range == 7.5
    assert np.allclose(point.position, [1, 2, 3]) and not point.cast_shadows
    assert spot.kind == "spot" and np.allclose(spot.position, [0, 4, 0]) and np.allclose(spot.direction, [0, -1, 0])
    assert spot.inner_angle == pytest.approx(math.degrees(0.2)) and spot.outer_angle == pytest.approx(math.degrees(0.5))
    # no range (infinite in glTF): where the irradiance I / d^2 falls to RANGE_IRRADIANCE
    assert far.range == pytest.approx(math.sqrt(2.0 / RANGE_IRRADIANCE)) and np.allclose(far.position, [0, 0, 5])


def test_wide_spot_is_narrowed_with_a_warning(tmp_path):
    g = Gltf()
    g.quad()
    g.json["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "spot", "spot": {"outerConeAngle": math.pi / 2}}]}}
    g.node(extensions={"KHR_lights_punctual": {"light": 0}})
    with pytest.warns(AssetWarning, match="spot cones wider than 89 degrees"):
        model = load_gltf(g.write(tmp_path / "a.gltf"))
    assert model.lights[0].outer_angle == 89.0 and model.lights[0].inner_angle == 0.0


def test_lights_are_placed_with_the_model_in_a_scene_file(tmp_path):
    g = Gltf()
    g.quad()
    g.json["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "point", "range": 3.0}]}}
    g.node(translation=[1, 0, 0], extensions={"KHR_lights_punctual": {"light": 0}})
    g.write(tmp_path / "lamp.gltf")
    (tmp_path / "s.toml").write_text('lights = []\n[[models]]\npath = "lamp.gltf"\nposition = [0, 5, 0]\nrotation = [0, 90, 0]\n')
    sc = load_scene(tmp_path / "s.toml")
    assert len(sc.lights) == 1 and np.allclose(sc.lights[0].position, [0, 5, -1], atol=1e-9)


def test_perspective_camera(tmp_path):
    g = Gltf()
    g.quad()
    g.json["cameras"] = [{"type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.05, "zfar": 80.0, "aspectRatio": 2.0}},
                         {"type": "orthographic", "orthographic": {"xmag": 1, "ymag": 1, "znear": 0.1, "zfar": 10}}]
    g.node(translation=[0.5, 0.5, 3.0], camera=0)
    g.node(camera=1)
    with pytest.warns(AssetWarning, match=r"orthographic cameras are not supported; ignored \(cameras\[1\]\)"):
        model = load_gltf(g.write(tmp_path / "a.gltf"))
    (cam,) = model.cameras
    assert cam.fov_y == pytest.approx(math.degrees(0.7)) and cam.near == 0.05 and cam.far == 80.0
    assert np.allclose(cam.position, [0.5, 0.5, 3.0]) and np.allclose(cam.forward(), [0, 0, -1]) and cam.up == (0.0, 1.0, 0.0)
    with pytest.warns(AssetWarning):
        sc = load_scene(tmp_path / "a.gltf")  # a bare model is seen through the file's camera
    assert sc.camera == cam


# ---------------------------------------------------------------- accessors


def test_sparse_accessor_with_and_without_a_base(tmp_path):
    g = Gltf()
    base = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
    pos = g.accessor(base)
    sp_idx = g.view(np.array([1, 3], np.uint8).tobytes())
    sp_val = g.view(np.array([[5, 0, 0], [0, 7, 0]], np.float32).tobytes())
    g.json["accessors"][pos]["sparse"] = {"count": 2, "indices": {"bufferView": sp_idx, "componentType": 5121},
                                          "values": {"bufferView": sp_val}}
    colors = len(g.json["accessors"])
    g.json["accessors"].append({"componentType": 5126, "count": 4, "type": "VEC3",  # no bufferView: zeros
                                "sparse": {"count": 1, "indices": {"bufferView": g.view(np.array([2], np.uint16).tobytes()),
                                                                   "componentType": 5123},
                                           "values": {"bufferView": g.view(np.array([[1, 0.5, 0.25]], np.float32).tobytes())}}})
    m = g.mesh(pos, [0, 1, 2, 0, 2, 3], NORMAL=[[0, 0, 1]] * 4, COLOR_0=colors)
    g.json["meshes"][m]["primitives"][0]["attributes"]["POSITION"] = pos
    g.node(mesh=m)
    mesh = quiet(g.write(tmp_path / "a.gltf")).submeshes[0].mesh
    assert np.array_equal(mesh.positions, [[0, 0, 0], [5, 0, 0], [1, 1, 0], [0, 7, 0]])
    assert np.array_equal(mesh.colors, [[0, 0, 0, 1], [0, 0, 0, 1], [1, 0.5, 0.25, 1], [0, 0, 0, 1]])


def test_glb_container_and_external_buffer_match_the_embedded_file(tmp_path):
    g = Gltf()
    g.quad(COLOR_0=[[1, 0, 0, 1]] * 4, TEXCOORD_0=[[0, 0], [1, 0], [1, 1], [0, 1]])
    meshes = [only(quiet(p))[0] for p in (g.write(tmp_path / "a.gltf"), g.write_glb(tmp_path / "a.glb"),
                                          g.write(tmp_path / "b.gltf", g.doc(), external_bin="the data.bin"))]
    for mesh in meshes[1:]:
        for key in ("positions", "normals", "uvs", "colors", "indices"):
            assert np.array_equal(getattr(mesh, key), getattr(meshes[0], key))
    assert load_model(tmp_path / "a.glb").triangle_count == 2  # load_model routes .glb here, not to trimesh


def test_unsupported_scene_features_each_warn_once(tmp_path):
    g = Gltf()
    g.quad()
    g.json["animations"] = [{"channels": [], "samplers": []}]
    g.json["skins"] = [{"joints": [0]}]
    g.json["meshes"][0]["primitives"][0]["targets"] = [{"POSITION": 0}]
    g.json["extensionsUsed"] = ["EXT_mesh_gpu_instancing", "VENDOR_magic"]
    g.json["scenes"].append({"nodes": []})
    with pytest.warns(AssetWarning) as rec:
        model = load_gltf(g.write(tmp_path / "a.gltf"))
    text = "\n".join(str(w.message) for w in rec)
    for needle in ("animations[0].channels: expected a non-empty array; animation 0 is not played",
                   "EXT_mesh_gpu_instancing is not supported (GPU instancing", "VENDOR_magic is not supported (ignored)",
                   "2 scenes: only scene 0 (the default) is loaded"):
        assert text.count(needle) == 1, needle
    assert "not drawn deformed" not in text  # skins and morph targets are drawn (on the GPU): no warning for them
    assert all(w.startswith(f"{tmp_path / 'a.gltf'}: ") for w in model.warnings) and len(model.warnings) == len(rec)
    with pytest.warns(AssetWarning):
        sc = load_scene(tmp_path / "a.gltf")
    assert sc.warnings == model.warnings  # what --stats lists


# ---------------------------------------------------------------- malformed files


def _write(tmp_path, mutate, name="x.gltf"):
    g = Gltf()
    g.quad(TEXCOORD_0=[[0, 0], [1, 0], [1, 1], [0, 1]])
    d = g.doc()
    mutate(d)
    return g.write(tmp_path / name, d)


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d["accessors"][0].update(count=12),
     r"x\.gltf: accessors\[0\]\.count: 12 \(x 12 bytes, stride 12, from byte 0\) exceeds bufferView 0 \(48 bytes\)"),
    (lambda d: d["accessors"][0].update(byteOffset=40), r"accessors\[0\]\.count: 4 .* exceeds bufferView 0"),
    (lambda d: d["bufferViews"][1].update(byteLength=4000),
     r"bufferViews\[1\]\.byteLength: byteOffset 48 \+ byteLength 4000 exceeds buffer 0"),
    (lambda d: d["buffers"][0].update(uri="missing.bin"), r"x\.gltf: buffers\[0\]\.uri: file not found: .*missing\.bin"),
    (lambda d: d["buffers"][0].update(uri="data:application/octet-stream;base64,@@not base64@@"), r"buffers\[0\]\.uri: bad base64 data"),
    (lambda d: d["buffers"][0].update(byteLength=10 ** 6), r"buffers\[0\]\.byteLength: 1000000, but the data has \d+ bytes"),
    (lambda d: d["buffers"].clear(), r"bufferViews\[0\]\.buffer: 0 is not an index into buffers \(0 entries\)"),
    (lambda d: d.update(extensionsRequired=["KHR_draco_mesh_compression"]),
     r"x\.gltf: extensionsRequired: KHR_draco_mesh_compression \(Draco-compressed geometry\) is not supported"),
    (lambda d: d.update(extensionsRequired=["VENDOR_x", "KHR_texture_basisu"]),
     r"extensionsRequired: VENDOR_x; KHR_texture_basisu .* are not supported"),
    (lambda d: d["accessors"][0].update(componentType=5124), r"accessors\[0\]\.componentType: 5124 is not a component type"),
    (lambda d: d["accessors"][0].update(type="VEC2"),
     r"meshes\[0\]\.primitives\[0\]\.attributes\.POSITION: accessor 0 is VEC2, expected VEC3"),
    (lambda d: d["accessors"][1].update(normalized=True), r"accessors\[1\]\.normalized: must not be true for FLOAT"),
    (lambda d: d["meshes"][0]["primitives"][0].update(mode=9), r"meshes\[0\]\.primitives\[0\]\.mode: 9 is not a primitive mode"),
    (lambda d: d["meshes"][0]["primitives"][0]["attributes"].pop("POSITION"), r"meshes\[0\]\.primitives\[0\]\.attributes: no POSITION"),
    (lambda d: d.update(asset={"version": "1.0"}), r"asset\.version: \"1\.0\" is not glTF 2\.x"),
    (lambda d: d["materials"].append({}) if "materials" in d else d["meshes"][0]["primitives"][0].update(material=3),
     r"meshes\[0\]\.primitives\[0\]\.material: 3 is not an index into materials"),
])
def test_malformed_file_is_one_error_naming_file_and_key(tmp_path, mutate, message):
    with pytest.raises(AssetError, match=message):
        load_gltf(_write(tmp_path, mutate))


def test_index_out_of_range_and_broken_containers(tmp_path):
    g = Gltf()
    g.node(mesh=g.mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [0, 1, 5]))
    with pytest.raises(AssetError, match=r"meshes\[0\]\.primitives\[0\]\.indices: index 5 out of range for 3 vertices"):
        load_gltf(g.write(tmp_path / "a.gltf"))
    (tmp_path / "b.glb").write_bytes(b"GLTF" + b"\0" * 20)
    with pytest.raises(AssetError, match=r"b\.glb: not a glTF binary"):
        load_gltf(tmp_path / "b.glb")
    (tmp_path / "c.gltf").write_text('{"asset": {"version": "2.0"}, ')
    with pytest.raises(AssetError, match=r"c\.gltf: JSON syntax error: .* at line 1 column"):
        load_gltf(tmp_path / "c.gltf")
    glb = g.write_glb(tmp_path / "d.glb").read_bytes()
    (tmp_path / "e.glb").write_bytes(glb[:-8])  # truncated
    with pytest.raises(AssetError, match=r"e\.glb: header: length \d+ exceeds the file"):
        load_gltf(tmp_path / "e.glb")


def test_missing_texture_file_warns_and_keeps_a_neutral_default(tmp_path):
    g = Gltf()
    g.json["images"] = [{"uri": "gone.png"}]
    g.json["textures"] = [{"source": 0}]
    g.quad(g.material(pbrMetallicRoughness={"baseColorTexture": {"index": 0}}))
    with pytest.warns(AssetWarning, match=r"a\.gltf: images\[0\]\.uri: texture file not found: .*gone\.png"):
        model = load_gltf(g.write(tmp_path / "a.gltf"))
    assert "base_color" not in model.materials[0].textures


def test_external_image_file_with_a_percent_encoded_name(tmp_path):
    write_png(tmp_path / "my tex.png", np.full((2, 2, 3), (9, 8, 7), np.uint8))
    g = Gltf()
    g.json["images"] = [{"uri": "my%20tex.png"}]
    g.json["textures"] = [{"source": 0}]
    g.quad(g.material(pbrMetallicRoughness={"baseColorTexture": {"index": 0}}))
    _, m = only(quiet(g.write(tmp_path / "a.gltf")))
    assert tuple(m.textures["base_color"].image[0, 0]) == (9, 8, 7, 255)


def test_meshdata_new_fields_survive_transform_and_merge():
    a = MeshData.build([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], uvs=[[0, 0], [1, 0], [0, 1]],
                       colors=[[1, 0, 0], [0, 1, 0], [0, 0, 1]], uvs1=[[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]], uv_origin="top")
    assert np.array_equal(a.uvs1, np.float32([[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]]))
    moved = a.transformed(np.diag([2.0, 2.0, 2.0, 1.0]))
    assert np.array_equal(moved.colors, a.colors) and np.array_equal(moved.uvs1, a.uvs1) and np.array_equal(moved.uvs, a.uvs)
    b = MeshData.build([[0, 0, 1], [1, 0, 1], [0, 1, 1]], [[0, 1, 2]], uvs=[[0, 0], [1, 0], [0, 1]])
    m = merge([a, b])
    assert np.array_equal(m.colors[3:], np.ones((3, 4))) and np.array_equal(m.uvs1[3:], b.uvs)  # white, first UV set
    assert np.array_equal(m.colors[:3], a.colors)
    assert json.dumps(m.indices.tolist()) == "[[0, 1, 2], [3, 4, 5]]"
