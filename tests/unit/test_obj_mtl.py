"""OBJ and MTL loading: geometry, material slots, options, paths, fallbacks and errors (no GPU)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from fixtures import blender_cube, gradient, height_bump, solid, write_png, write_text
from PIL import Image

from wgpu_cars.scene import AssetError, AssetWarning
from wgpu_cars.scene.mtl import parse_map_line, parse_mtl, resolve_texture_path
from wgpu_cars.scene.obj import load_obj

QUAD = """
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
"""


def obj(tmp_path, text, name="m.obj"):
    return write_text(tmp_path / name, text)


def load_quiet(path):
    with warnings.catch_warnings():
        warnings.simplefilter("error", AssetWarning)  # a clean file must not warn
        return load_obj(path)


# ---------------------------------------------------------------- geometry


def test_quads_and_ngons_are_triangulated(tmp_path):
    # every face a quad: the case trimesh returned un-triangulated
    m = load_quiet(obj(tmp_path, QUAD + "f 1/1/1 2/2/1 3/3/1 4/4/1\n"))
    assert len(m.submeshes) == 1
    mesh = m.submeshes[0].mesh
    assert mesh.triangle_count == 2 and mesh.vertex_count == 4
    p = QUAD + "v 0.5 1.5 0\nvt 0.5 1\nf 1/1/1 2/2/1 3/3/1 5/5/1 4/4/1\nf 1/1/1 2/2/1 3/3/1\n"
    m = load_quiet(obj(tmp_path, p))
    assert m.triangle_count == 3 + 1
    idx = m.submeshes[0].mesh.indices
    pos = m.submeshes[0].mesh.positions
    # fan triangles keep the face's winding: all normals point +Z
    n = np.cross(pos[idx[:, 1]] - pos[idx[:, 0]], pos[idx[:, 2]] - pos[idx[:, 0]])
    assert np.all(n[:, 2] > 0)


def test_uv_v_is_flipped_for_sampling(tmp_path):
    m = load_quiet(obj(tmp_path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.25 0.1\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"))
    mesh = m.submeshes[0].mesh
    k = int(np.argmin(np.linalg.norm(mesh.positions, axis=1)))  # the vertex at the origin has vt (0.25, 0.1)
    assert np.allclose(mesh.uvs[k], (0.25, 0.9), atol=1e-6)


def test_negative_indices_match_positive(tmp_path):
    pos = load_quiet(obj(tmp_path, QUAD + "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n", "a.obj"))
    neg = load_quiet(obj(tmp_path, QUAD + "f -4/-4/-1 -3/-3/-1 -2/-2/-1\nf -4/-4/-1 -2/-2/-1 -1/-1/-1\n", "b.obj"))
    a, b = pos.submeshes[0].mesh, neg.submeshes[0].mesh
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.indices, b.indices) and np.array_equal(a.uvs, b.uvs)


def test_relative_index_uses_elements_read_so_far(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 5 0 0\nv 6 0 0\nv 5 1 0\nf -3 -2 -1\n"
    mesh = load_quiet(obj(tmp_path, text)).submeshes[0].mesh
    tri = mesh.positions[mesh.indices]
    assert np.allclose(tri[0, :, 0], [0, 1, 0]) and np.allclose(tri[1, :, 0], [5, 6, 5])


def test_split_per_object_and_material_in_file_order(tmp_path):
    write_text(tmp_path / "m.mtl", "newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\n")
    text = QUAD + """
    mtllib m.mtl
    o A
    usemtl red
    f 1 2 3
    usemtl blue
    f 1 3 4
    o B
    usemtl red
    f 1 2 4
    o A
    usemtl red
    f 2 3 4
    """
    m = load_quiet(obj(tmp_path, text))
    assert [sm.name for sm in m.submeshes] == ["A/red", "A/blue", "B"]
    assert [m.materials[sm.material].name for sm in m.submeshes] == ["red", "blue", "red"]
    assert len(m.materials) == 2  # one Material per name, shared by sub-meshes
    assert [sm.mesh.triangle_count for sm in m.submeshes] == [2, 1, 1]  # A/red came back later and joined
    assert m.materials[0].base_color[:3] == (1.0, 0.0, 0.0)


def test_vertices_are_split_per_distinct_corner(tmp_path):
    # one position with three normals (a cube corner) becomes three vertices; shared corners are merged
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvn 0 0 -1\nvn 0 -1 0\nvn -1 0 0\n" \
           "f 1//1 3//1 2//1\nf 1//2 2//2 4//2\nf 1//3 4//3 3//3\n"
    mesh = load_quiet(obj(tmp_path, text)).submeshes[0].mesh
    assert mesh.vertex_count == 9
    text2 = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 2//1 4//1 3//1\n"
    assert load_quiet(obj(tmp_path, text2, "b.obj")).submeshes[0].mesh.vertex_count == 4


def test_missing_normals_smooth_groups_and_flat(tmp_path):
    # two faces folded 90 degrees along the x axis, no vn
    base = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
    smooth = load_quiet(obj(tmp_path, base + "s 1\nf 1 2 3\nf 2 1 4\n", "s.obj")).submeshes[0].mesh
    flat = load_quiet(obj(tmp_path, base + "s off\nf 1 2 3\nf 2 1 4\n", "f.obj")).submeshes[0].mesh
    assert smooth.vertex_count == 4  # the shared edge shares vertices and their averaged normal
    edge = np.all(np.isclose(smooth.positions[:, 1:], 0.0), axis=1)
    assert np.allclose(np.abs(smooth.normals[edge]), [0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-5)
    assert flat.vertex_count == 6  # s off: each face keeps its own normal
    assert np.allclose(np.sort(np.abs(flat.normals), axis=1)[:, :2], 0.0, atol=1e-6)
    assert np.all(np.isfinite(flat.tangents)) and np.all(np.isfinite(smooth.tangents))


def test_forward_references_continuations_bom_and_vertex_colours(tmp_path):
    text = "\ufeff# exported from C:\\models\\\nf 1 2 \\\n 3\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\n"
    m = load_quiet(obj(tmp_path, text))
    assert m.triangle_count == 1 and m.submeshes[0].mesh.vertex_count == 3


def test_lines_and_points_are_skipped_with_one_warning(tmp_path):
    with pytest.warns(AssetWarning, match=r"m\.obj:10: line elements"):
        m = load_obj(obj(tmp_path, QUAD + "l 1 2\nl 2 3\nf 1 2 3\n"))
    assert m.triangle_count == 1


@pytest.mark.parametrize("text, line, match", [
    ("v 0 0 0\nv 1 x 0\nv 0 1 0\nf 1 2 3\n", 2, r"vertex 'v' has a value that is not a number \('x'\)"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.5 zz\nf 1 2 3\n", 4, r"'vt' has a value that is not a number \('zz'\)"),
    ("v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n", 2, r"non-finite"),
    ("v 0 0 0\nv 1 0\nf 1 2 3\n", 2, r"needs 3 numbers"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4, r"vertex index 4 is out of range \(the file defines 3\)"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", 4, r"index 0 is invalid"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n", 4, r"relative vertex index -4 is out of range"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/2\n", 5, r"texture coordinate index 2 is out of range"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2//1 3/1/1\n", 6, r"mixes vertex formats"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2 3/1\n", 5, r"mixes vertex formats"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2.5 3\n", 4, r"bad face vertex '2\.5'"),
    ("v 0 0 0\nv 1 0 0\nf 1 2\n", 3, r"needs at least 3 vertices"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvertex 1 2 3\nf 1 2 3\n", 4, r"unknown OBJ statement 'vertex'"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\ns maybe\nf 1 2 3\n", 4, r"smoothing group"),
])
def test_malformed_obj_names_file_and_line(tmp_path, text, line, match):
    p = obj(tmp_path, text, "bad.obj")
    with pytest.raises(AssetError, match=match) as e:
        load_obj(p)
    assert f"bad.obj:{line}:" in str(e.value)


@pytest.mark.parametrize("data, match", [
    (b"", r"no faces"),
    (b"# only a comment\n\n", r"no faces"),
    (b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", r"no faces found \(3 vertices, 0 faces\)"),
    (bytes(range(256)) * 4, r"binary data"),
    (b"\x89PNG\r\n\x1a\nIHDR garbage without zero bytes", r"bad\.obj:1: unknown OBJ statement"),
])
def test_garbage_and_empty_obj(tmp_path, data, match):
    p = tmp_path / "bad.obj"
    p.write_bytes(data)
    with pytest.raises(AssetError, match=match) as e:
        load_obj(p)
    assert "bad.obj" in str(e.value)


def test_missing_obj_file(tmp_path):
    with pytest.raises(AssetError, match=r"nope\.obj: file not found"):
        load_obj(tmp_path / "nope.obj")


def test_a_large_generated_obj_loads_whole(tmp_path):  # its load time is a benchmark figure, not a test
    n = 317  # 316 x 316 quads = 199,712 triangles
    xs, zs = np.meshgrid(np.arange(n), np.arange(n))
    idx = np.arange(n * n).reshape(n, n) + 1
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    lines = ["o grid"] + [f"v {x} 0 {z}" for x, z in zip(xs.ravel(), zs.ravel())]
    lines += [f"vt {x / n:.4f} {z / n:.4f}" for x, z in zip(xs.ravel(), zs.ravel())] + ["vn 0 1 0"]
    lines += [f"f {p}/{p}/1 {q}/{q}/1 {r}/{r}/1 {s}/{s}/1" for p, q, r, s in zip(a, d, c, b)]
    path = tmp_path / "big.obj"
    path.write_text("\n".join(lines) + "\n")
    m = load_obj(path)
    assert m.triangle_count == 2 * (n - 1) ** 2 and m.submeshes[0].mesh.vertex_count == n * n


# ---------------------------------------------------------------- map lines and paths


@pytest.mark.parametrize("args, opts, name", [
    ("-bm 1.0 normal.png", {"bm": [1.0]}, "normal.png"),
    ("-s 2 2 1 tex.png", {"s": [2.0, 2.0, 1.0]}, "tex.png"),
    ("-o 0 0 tex.png", {"o": [0.0, 0.0]}, "tex.png"),
    ("-clamp on tex.png", {"clamp": ["on"]}, "tex.png"),
    ("-imfchan r tex.png", {"imfchan": ["r"]}, "tex.png"),
    ("-cc on -blendu off tex.png", {"cc": ["on"], "blendu": ["off"]}, "tex.png"),
    ("-o -0.5 0.25 -s 3 my wood tex.png", {"o": [-0.5, 0.25], "s": [3.0]}, "my wood tex.png"),
    ("-mm 0 1 -bm 2 -type sphere C:\\Users\\someone\\tex.png", {"mm": [0.0, 1.0], "bm": [2.0], "type": ["sphere"]},
     "C:\\Users\\someone\\tex.png"),
    ("-s 2 2 1", {"s": [2.0, 2.0]}, "1"),  # the last token is always the file name
    ('"quoted name.png"', {}, "quoted name.png"),
])
def test_map_options_are_never_file_names(args, opts, name):
    assert parse_map_line(args) == (opts, name)


def test_unknown_map_option_is_skipped_with_a_warning():
    with pytest.warns(AssetWarning, match="unknown texture option '-foo'"):
        assert parse_map_line("-foo 3 4 tex.png") == ({}, "tex.png")


def test_texture_paths_spaces_backslashes_foreign_absolute_and_case(tmp_path):
    mtl_dir, model_dir = tmp_path / "mtl", tmp_path / "model"
    write_png(mtl_dir / "textures" / "my wood.png", solid(2, 2, (1, 2, 3)))
    write_png(mtl_dir / "tex.png", solid(2, 2, (1, 2, 3)))
    write_png(model_dir / "Beside Model.PNG", solid(2, 2, (1, 2, 3)))
    write_png(mtl_dir / "Sub" / "Dir" / "deep.png", solid(2, 2, (1, 2, 3)))
    r = lambda n: resolve_texture_path(n, mtl_dir, model_dir)  # noqa: E731
    assert r("textures\\my wood.png") == mtl_dir / "textures" / "my wood.png"
    assert r("C:\\Users\\someone\\tex.png") == mtl_dir / "tex.png"
    assert r("/home/someone/else/tex.png") == mtl_dir / "tex.png"
    assert r("beside model.png") == model_dir / "Beside Model.PNG"
    assert r("sub/dir/DEEP.png") == mtl_dir / "Sub" / "Dir" / "deep.png"
    assert r("D:\\assets\\my wood.png") == mtl_dir / "textures" / "my wood.png"  # the textures/ folder is searched too
    assert r("missing.png") is None and r("") is None


# ---------------------------------------------------------------- materials


def mtl_model(tmp_path, mtl_text, images=None, faces_mtl=("m",), **options):
    for name, img in (images or {}).items():
        write_png(tmp_path / name, img)
    write_text(tmp_path / "m.mtl", mtl_text)
    body = QUAD + "mtllib m.mtl\n" + "".join(f"usemtl {n}\nf 1/1/1 2/2/1 3/3/1\n" for n in faces_mtl)
    return load_obj(obj(tmp_path, body), **options)


def test_assimp_style_slots(tmp_path):
    imgs = {"kd.png": gradient(), "ks.png": solid(4, 4, (100, 0, 0)), "ns.png": solid(4, 4, (50, 50, 50)),
            "ka.png": solid(4, 4, (180, 180, 180)), "ke.png": solid(4, 4, (255, 128, 0)), "nrm.png": solid(4, 4, (128, 128, 255))}
    imgs["nrm.png"][0, 0] = (140, 128, 250)
    m = mtl_model(tmp_path, """
        newmtl m
        Kd 0.5 0.5 0.5
        map_Kd kd.png
        map_Ks ks.png
        map_Ns ns.png
        map_Ka ka.png
        map_Ke ke.png
        map_Bump -bm 0.7 nrm.png
        """, imgs, specular_map="metallic")  # the original's Assimp mapping: map_Ks is the metallic map
    mat = m.materials[0]
    assert set(mat.textures) == {"base_color", "metallic", "roughness", "ao", "emissive", "normal"}
    for slot, f in [("base_color", "kd.png"), ("metallic", "ks.png"), ("roughness", "ns.png"), ("ao", "ka.png"), ("emissive", "ke.png"),
                    ("normal", "nrm.png")]:
        assert mat.textures[slot].name.endswith(f)
    assert mat.base_color == (1.0, 1.0, 1.0, 1.0)  # Kd next to map_Kd is ignored: the map is the colour
    assert mat.emissive == (1.0, 1.0, 1.0)  # a map alone is the emission
    assert mat.metallic == 1.0 and mat.roughness == 1.0  # maps without scalars are used as they are
    assert mat.normal_scale == pytest.approx(0.7)
    assert mat.alpha_mode == "opaque"


@pytest.mark.parametrize("keys, slot, winner", [
    (["map_Ks ks.png", "map_Pm pm.png"], "metallic", "pm.png"),
    (["map_Pm pm.png", "map_Ks ks.png"], "metallic", "pm.png"),
    (["map_Ks ks.png", "map_refl refl.png"], "metallic", "refl.png"),
    (["map_Ns ns.png", "map_Pr pr.png"], "roughness", "pr.png"),
    (["map_Pr pr.png", "map_Ns ns.png"], "roughness", "pr.png"),
    (["bump b.png", "norm n.png"], "normal", "n.png"),
    (["map_Kn n.png", "map_bump b.png"], "normal", "n.png"),
    (["map_Ka ka.png", "map_ao ao.png"], "ao", "ao.png"),
])
def test_pbr_keys_win_over_assimp_fallbacks(tmp_path, keys, slot, winner):
    names = {"ks.png", "pm.png", "refl.png", "ns.png", "pr.png", "n.png", "b.png", "ka.png", "ao.png"}
    imgs = {n: solid(2, 2, (i * 20, 128, 255)) for i, n in enumerate(sorted(names))}
    mat = mtl_model(tmp_path, "newmtl m\n" + "\n".join(keys) + "\n", imgs).materials[0]
    assert mat.textures[slot].name.endswith(winner)


def test_pbr_scalars_and_blender_conversions(tmp_path):
    m = mtl_model(tmp_path, """
        newmtl pbr
        Kd 0.2 0.4 0.6
        Pr 0.3
        Pm 0.7
        Ke 1.5 0.5 0
        Ns 900
        newmtl ns250
        Ns 250
        newmtl ns_clamped
        Ns 5000
        newmtl metal_ka
        Ka 0.6 0.6 0.6
        illum 3
        newmtl plain_ka
        Ka 1 1 1
        illum 2
        newmtl tabs
        Kd\t0.1\t0.2\t0.3
        Pr\t0.25
        """, faces_mtl=("pbr", "ns250", "ns_clamped", "metal_ka", "plain_ka", "tabs"))
    mats = {x.name: x for x in m.materials}
    p = mats["pbr"]
    assert p.base_color == (0.2, 0.4, 0.6, 1.0) and p.roughness == pytest.approx(0.3) and p.metallic == pytest.approx(0.7)
    assert p.emissive == (1.5, 0.5, 0.0)
    assert mats["ns250"].roughness == pytest.approx(0.5)  # Blender: Ns = (1 - r)^2 * 1000
    assert mats["ns_clamped"].roughness == pytest.approx(0.0)
    assert mats["metal_ka"].metallic == pytest.approx(0.6)  # Blender writes metallic into Ka with illum 3
    assert mats["plain_ka"].metallic == 0.0
    assert mats["tabs"].base_color[:3] == (0.1, 0.2, 0.3) and mats["tabs"].roughness == pytest.approx(0.25)


def test_scalar_times_map_for_roughness_and_metallic(tmp_path):
    mat = mtl_model(tmp_path, "newmtl m\nPr 0.5\nPm 0.25\nmap_Pr r.png\nmap_Pm g.png\n",
                    {"r.png": solid(2, 2, (200, 200, 200)), "g.png": solid(2, 2, (90, 90, 90))}).materials[0]
    assert mat.roughness == 0.5 and mat.metallic == 0.25 and {"roughness", "metallic"} <= set(mat.textures)


def test_missing_texture_warns_and_keeps_neutral_default(tmp_path):
    with pytest.warns(AssetWarning, match=r"m\.mtl:2: base_color texture 'gone\.png' of material 'm' not found"):
        mat = mtl_model(tmp_path, "newmtl m\nmap_Kd gone.png\nKd 0.3 0.3 0.3\n").materials[0]
    assert "base_color" not in mat.textures and mat.base_color == (0.3, 0.3, 0.3, 1.0)


def test_undecodable_texture_warns(tmp_path):
    (tmp_path / "broken.png").write_bytes(b"not a png at all")
    with pytest.warns(AssetWarning, match=r"broken\.png: cannot decode image"):
        mat = mtl_model(tmp_path, "newmtl m\nmap_Kd broken.png\n").materials[0]
    assert "base_color" not in mat.textures


def test_missing_mtl_warns_and_uses_default_material(tmp_path):
    with (pytest.warns(AssetWarning, match=r"m\.obj:\d+: material library 'absent\.mtl' not found"),
          pytest.warns(AssetWarning, match="material 'red' is used but not defined")):
        m = load_obj(obj(tmp_path, QUAD + "mtllib absent.mtl\nusemtl red\nf 1 2 3\n"))
    assert m.materials[0].name == "red" and not m.materials[0].textures


def test_undefined_usemtl_warns_and_uses_default(tmp_path):
    with pytest.warns(AssetWarning, match="material 'blue' is used but not defined"):
        m = mtl_model(tmp_path, "newmtl red\nKd 1 0 0\n", faces_mtl=("red", "blue"))
    assert [x.name for x in m.materials] == ["red", "blue"]
    assert m.materials[1].base_color == (0.8, 0.8, 0.8, 1.0)


def test_empty_usemtl_and_no_mtllib_are_quiet_defaults(tmp_path):
    m = load_quiet(obj(tmp_path, QUAD + "usemtl\nf 1 2 3\n"))
    assert m.materials[0].name == "default"


def test_map_d_bakes_alpha_into_base_colour(tmp_path):
    alpha = np.zeros((4, 4), np.uint8)
    alpha[:, 2:] = 255
    mat = mtl_model(tmp_path, "newmtl m\nmap_Kd kd.png\nmap_d cut.png\n",
                    {"kd.png": solid(8, 8, (10, 20, 30)), "cut.png": alpha}).materials[0]
    ref = mat.textures["base_color"]
    assert mat.alpha_mode == "mask"
    assert ref.image.shape == (8, 8, 4) and np.all(ref.image[:, :, :3] == (10, 20, 30))
    assert np.all(ref.image[:, :4, 3] == 0) and np.all(ref.image[:, 4:, 3] == 255)  # resized to the base colour's size
    assert ref.name != str(tmp_path / "kd.png")  # not the plain file's cache key: the pixels differ


def test_map_d_without_base_colour_and_from_rgba(tmp_path):
    rgba = solid(2, 2, (255, 255, 255, 0))
    rgba[0, 0, 3] = 255
    mat = mtl_model(tmp_path, "newmtl m\nKd 0.5 0 0\nmap_d a.png\n", {"a.png": rgba}).materials[0]
    img = mat.textures["base_color"].image
    assert mat.alpha_mode == "mask" and img[0, 0, 3] == 255 and img[1, 1, 3] == 0
    assert mat.base_color[:3] == (0.5, 0.0, 0.0)  # no map_Kd: Kd still colours the white cut-out texture
    assert np.all(img[:, :, :3] == 255)


def test_scalar_dissolve_dithers(tmp_path):
    m = mtl_model(tmp_path, "newmtl half\nd 0.5\nnewmtl tr\nTr 0.25\nnewmtl solid\nd 1\nnewmtl halo\nd -halo 0.4\n",
                  faces_mtl=("half", "tr", "solid", "halo"))
    mats = {x.name: x for x in m.materials}
    assert mats["halo"].opacity == pytest.approx(0.4)
    assert mats["half"].alpha_mode == "blend" and mats["half"].opacity == 0.5  # drawn dithered until the forward pass
    assert mats["tr"].alpha_mode == "blend" and mats["tr"].opacity == 0.75
    assert mats["solid"].alpha_mode == "opaque"


def test_a_colour_maps_own_alpha_is_not_opacity(tmp_path):
    # nothing says the alpha is opacity (no map_d, d 1): opaque, as three.js's MTLLoader and Blender's importer draw it
    rgba = solid(4, 4, (255, 0, 0, 40))  # old packs: most texels' alpha below 0.5 (junk, or a specular mask)
    rgba[0, 0, 3] = 255
    mats = {x.name: x for x in mtl_model(tmp_path, "newmtl m\nmap_Kd leaf.png\nd 1.0\nnewmtl cut\nmap_Kd leaf.png\nmap_d leaf.png\n"
                                         "newmtl half\nmap_Kd leaf.png\nd 0.5\n", {"leaf.png": rgba},
                                         faces_mtl=("m", "cut", "half")).materials}
    assert mats["m"].alpha_mode == "opaque"
    assert mats["cut"].alpha_mode == "mask"  # map_d: the same alpha is a cut-out
    assert mats["half"].alpha_mode == "blend" and mats["half"].opacity == 0.5  # d < 1: see-through


def test_packed_arm_uses_channels_2_1_0(tmp_path):
    mat = mtl_model(tmp_path, "newmtl m\nmap_Pm arm.png\nmap_Pr arm.png\nmap_ao arm.png\n", {"arm.png": gradient()}).materials[0]
    t = mat.textures
    assert (t["ao"].channel, t["roughness"].channel, t["metallic"].channel) == (0, 1, 2)
    assert t["ao"].key == t["roughness"].key == t["metallic"].key  # one texture for the renderer's packed path
    assert t["ao"].image is t["metallic"].image


def test_gltf_style_metallic_roughness_file_is_split(tmp_path):
    img = gradient()
    mat = mtl_model(tmp_path, "newmtl m\nmap_Pm mr.png\nmap_Pr mr.png\n", {"mr.png": img}).materials[0]
    t = mat.textures
    assert np.array_equal(t["roughness"].image[:, :, 0], img[:, :, 1])  # G
    assert np.array_equal(t["metallic"].image[:, :, 0], img[:, :, 2])  # B
    assert t["roughness"].key != t["metallic"].key and t["metallic"].channel == 0


def test_imfchan_picks_a_channel(tmp_path):
    img = gradient()
    mat = mtl_model(tmp_path, "newmtl m\nmap_Pr -imfchan g rough.png\nmap_Pm -imfchan r metal.png\n",
                    {"rough.png": img, "metal.png": img}).materials[0]
    assert np.array_equal(mat.textures["roughness"].image[:, :, 0], img[:, :, 1])
    assert mat.textures["metallic"].image is not None and mat.textures["metallic"].channel == 0


def test_grey_bump_becomes_a_normal_map(tmp_path):
    m = mtl_model(tmp_path, "newmtl soft\nmap_Bump -bm 0.5 h.png\nnewmtl hard\nbump -bm 2 h.png\n",
                  {"h.png": height_bump()}, faces_mtl=("soft", "hard"))
    soft, hard = (x.textures["normal"] for x in m.materials)
    for ref in (soft, hard):
        assert ref.image.shape == (16, 16, 3) and ref.options.get("converted_from_height")
        assert np.all(ref.image[0, 0] == (128, 128, 255))  # flat region: straight up
    # the step tilts the normals, more with a larger -bm
    tilt = lambda r: np.abs(r.image[:, :, :2].astype(int) - 128).max()  # noqa: E731
    assert 0 < tilt(soft) < tilt(hard)
    assert soft.key != hard.key and soft.name != str(tmp_path / "h.png")  # converted pixels: their own cache keys


def test_uv_transform_from_s_and_o(tmp_path):
    mat = mtl_model(tmp_path, "newmtl m\nmap_Kd -s 2 3 1 -o 0.25 0.5 kd.png\n", {"kd.png": gradient()}).materials[0]
    (su, sv), (ou, ov) = mat.uv_scale, mat.uv_offset
    # the shader computes uv' * scale + offset on flipped v (v' = 1 - v); it must equal 1 - (v * sv + 0.5)
    u, v = 0.3, 0.2
    assert su * u + ou == pytest.approx(2 * u + 0.25)
    assert sv * (1 - v) + ov == pytest.approx(1 - (3 * v + 0.5))
    lone = mtl_model(tmp_path / "b", "newmtl m\nmap_Kd -s 4 kd.png\n", {"kd.png": gradient()}).materials[0]
    assert lone.uv_scale == (4.0, 1.0)  # the spec: a missing v scale is 1


def test_texture_shared_by_materials_is_decoded_once(tmp_path):
    cache = {}
    write_png(tmp_path / "kd.png", gradient())
    write_text(tmp_path / "m.mtl", "newmtl a\nmap_Kd kd.png\nnewmtl b\nmap_Kd ./kd.png\n")
    mats = parse_mtl(tmp_path / "m.mtl", image_cache=cache)
    assert mats["a"].textures["base_color"].image is mats["b"].textures["base_color"].image and len(cache) == 1


def test_bad_mtl_number_names_line(tmp_path):
    write_text(tmp_path / "m.mtl", "newmtl a\nKd 0.5 oops 1\n")
    with pytest.raises(AssetError, match=r"m\.mtl:2: expected 3 number"):
        parse_mtl(tmp_path / "m.mtl")


def test_palette_png_keeps_transparency(tmp_path):
    im = Image.new("P", (4, 4), 0)
    im.putpalette([255, 0, 0, 0, 255, 0] + [0] * 762)
    im.putpixel((1, 1), 1)
    im.save(tmp_path / "pal.png", transparency=0)
    mat = mtl_model(tmp_path, "newmtl m\nmap_Kd pal.png\n").materials[0]
    img = mat.textures["base_color"].image
    assert img.shape == (4, 4, 4) and img[0, 0, 3] == 0 and img[1, 1, 3] == 255  # the alpha is kept ...
    assert mat.alpha_mode == "opaque"  # ... but nothing (map_d, d) says it is opacity


# ---------------------------------------------------------------- a Blender export


@pytest.mark.parametrize("pbr", [False, True], ids=["classic", "pbr-extensions"])
def test_blender_export_loads_as_is(tmp_path, pbr):
    m = load_quiet(blender_cube(tmp_path, pbr=pbr))
    assert [sm.name for sm in m.submeshes] == ["Cube/Painted_Metal", "Cube/Rubber", "Plane"]
    assert [m.materials[sm.material].name for sm in m.submeshes] == ["Painted_Metal", "Rubber", "Floor"]
    assert [sm.mesh.triangle_count for sm in m.submeshes] == [8, 4, 2]
    assert m.submeshes[0].mesh.vertex_count == 16  # 4 quads, 4 corners each: flat-shaded cube sides
    mats = {x.name: x for x in m.materials}

    paint = mats["Painted_Metal"]
    assert set(paint.textures) == ({"base_color", "roughness", "normal", "metallic"} if pbr else {"base_color", "roughness", "normal"})
    assert paint.textures["base_color"].name.endswith("paint_albedo.png") and paint.base_color == (1.0, 1.0, 1.0, 1.0)
    assert paint.roughness == 1.0  # the map, as it is
    assert paint.metallic == pytest.approx(1.0 if pbr else 0.8)  # map_Pm, or Ka 0.8 with illum 3
    assert paint.uv_scale == (2.0, 2.0) and paint.normal_scale == 1.0
    assert not paint.textures["normal"].options.get("converted_from_height")

    rubber = mats["Rubber"]
    assert rubber.base_color[:3] == (0.02, 0.02, 0.02) and rubber.metallic == 0.0 and not rubber.textures
    assert rubber.roughness == pytest.approx(0.9 if pbr else 1.0 - np.sqrt(9 / 1000), abs=1e-6)

    floor = mats["Floor"]
    assert floor.textures["base_color"].name.endswith("floor albedo.png")  # a file name with a space
    assert floor.textures["normal"].options.get("converted_from_height")  # grey map_Bump: a height map
    assert floor.roughness == pytest.approx(0.5) and floor.metallic == 0.0 and floor.emissive == (0.0, 0.0, 0.0)
    assert all(x.alpha_mode == "opaque" and x.opacity == 1.0 for x in m.materials)

    uv_ok = [np.all((sm.mesh.uvs >= 0) & (sm.mesh.uvs <= 1)) for sm in m.submeshes]
    assert all(uv_ok)
    plane = m.submeshes[2].mesh
    assert np.allclose(plane.normals, [0, 1, 0])
