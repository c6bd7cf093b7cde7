"""Hostile but fair inputs: one clear error naming file, key or line; no numpy warning; no silent damage (no GPU).

Every test here runs with warnings as errors, so an overflow that numpy only warns about fails too.
"""

import logging
import struct
import time
import warnings
import zlib

import numpy as np
import pytest
from PIL import Image

from wgpu_cars.errors import AssetError, AssetWarning
from wgpu_cars.frame import drawlist
from wgpu_cars.scene import Camera, Light, Material, Model, Scene, load_model, load_scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.images import load_ldr
from wgpu_cars.scene.mesh import MeshData
from wgpu_cars.scene.mtl import parse_mtl


@pytest.fixture(autouse=True)
def warnings_are_errors():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.simplefilter("default", AssetWarning)  # our own warnings are allowed where a test expects them
        yield


def scene_error(tmp_path, text):
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises(AssetError) as e:
        load_scene(p)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"{p}: "), msg
    return msg


CUBE = '[[models]]\nbuiltin = "cube"\n'


@pytest.mark.parametrize("text,key", [
    (CUBE + "position = [1e308, 0, 0]\n", "models[0].position[0]: must be within +-1e+15"),
    (CUBE + "scale = 1e308\n", "models[0].scale: must be within +-1e+15"),
    (CUBE + "scale = [1, -1e300, 1]\n", "models[0].scale[1]: must be within +-1e+15"),
    (CUBE + "position = [9e14, 0, 0]\nscale = 9e14\n", "models[0]: object 'cube': instance 0 places the model at 1.35e+15"),
    (CUBE + "instances = [[1e308, 0, 0]]\n", "models[0].instances[0]: values must be finite and within +-1e+15"),
    (CUBE + "[models.grid]\ncount = [1000, 2]\nspacing = 1e13\n", "models[0].grid: object 'cube': instance 0 places the model at 5e+15"),
    (CUBE + "[models.scatter]\ncount = 3\nsize = [1e308, 0, 0]\n", "models[0].scatter.size[0]: must be within +-1e+15"),
    ("[camera]\nposition = [1e308, 0, 0]\n" + CUBE, "camera.position[0]: must be within +-1e+15"),
    ("[camera]\ntarget = [0, -1e300, 0]\n" + CUBE, "camera.target[1]: must be within +-1e+15"),
    ("[camera]\nnear = 1e-30\n" + CUBE, "camera: camera needs 1e-09 <= near < far"),
    ("[camera]\nfar = 1e300\n" + CUBE, "camera.far: must be within +-1e+15"),
    ("[[lights]]\ntype = \"point\"\nposition = [0, 1e300, 0]\n", "lights[0].position[1]: must be within +-1e+15"),
    (CUBE + "[models.material]\nemissive = [1e40, 0, 0]\n", "models[0].material.emissive[0]: must be within +-1e+15"),
    (CUBE + "[models.material]\nemissive = [1e16, 0, 0]\n", "models[0].material.emissive[0]: must be within"),
])
def test_numbers_that_overflow_are_refused_with_the_key(tmp_path, text, key):
    assert key in scene_error(tmp_path, text)


def test_obj_values_and_indices_that_overflow_name_the_line(tmp_path):
    cases = {
        "v 0 0 0\nv 1e308 0 0\nv 0 1 0\nf 1 2 3\n": ":2: vertex 'v' has a value beyond +-1e+15 (1e308 0 0)",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 1e300 0\nf 1/1 2/1 3/1\n": ":4: texture coordinate 'vt' has a value beyond",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 10000000000000000000000\n": ":4: vertex index 10000000000000000000000 is out of range",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -99999999999999999999\n": ":4: vertex index -99999999999999999999 is out of range",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4294967296\n": ":4: vertex index 4294967296 is out of range",
    }
    for text, fragment in cases.items():
        p = tmp_path / "m.obj"
        p.write_text(text)
        with pytest.raises(AssetError) as e:
            load_model(p)
        assert str(e.value).startswith(f"{p}:") and fragment in str(e.value), str(e.value)


@pytest.mark.parametrize("suffix,text", [
    (".off", "OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n"),
    (".off", "OFF\n3 1 0\n0 0 0\n1e308 0 0\n0 1 0\n3 0 1 2\n"),
    (".ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
             "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\ninf 0 0\n0 1 0\n3 0 1 2\n"),
])
def test_trimesh_formats_with_bad_vertices_name_the_file_and_vertex(tmp_path, suffix, text):
    p = tmp_path / f"m{suffix}"
    p.write_text(text)
    with pytest.raises(AssetError, match=r"vertex 1 is .*; vertices must be finite and within") as e:
        load_model(p)
    assert str(e.value).startswith(f"{p}: ")


def test_a_good_off_file_loads_without_noise(tmp_path, caplog):
    caplog.set_level(logging.DEBUG, logger="trimesh")
    p = tmp_path / "q.off"
    p.write_text("OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n")
    assert load_model(p).triangle_count == 2
    # trimesh logged a traceback to stderr when scipy is missing (it falls back to numpy): not one line
    assert not [r for r in caplog.records if r.exc_info], [r.getMessage() for r in caplog.records]


def test_api_values_are_checked_after_the_arithmetic():
    cube = Model.single("c", P.box((1, 1, 1)), Material())
    with pytest.raises(AssetError, match="instance 1 places the model at"):
        Scene().add("c", cube, np.array([np.eye(4), np.diag([1e300, 1, 1, 1.0])]))
    obj = Scene().add("c", cube)
    with pytest.raises(AssetError, match="transforms contain NaN"):
        obj.set_transforms(np.full((4, 4), np.nan))
    with pytest.raises(AssetError, match="camera position must be within"):
        Camera(position=(1e308, 0, 0))
    with pytest.raises(AssetError, match="near < far"):
        Camera(near=0.1, far=float("inf"))
    with pytest.raises(AssetError, match="emissive x emissive_strength must be <= 1e"):
        Material(emissive=(1e40, 0, 0))  # was accepted, with a numpy overflow warning on upload
    with pytest.raises(AssetError, match="base_color must be 3 or 4 finite numbers"):
        Material(base_color=(np.nan, 0, 0, 1))
    assert Material(base_color=(2.0, 0.5, -1.0)).base_color == (1.0, 0.5, 0.0, 1.0)
    with pytest.raises(AssetError, match="vertex 1 is"):
        MeshData.build(np.array([[0, 0, 0], [1e39, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
    with pytest.raises(AssetError, match="light position must be finite and within"):
        Light("point", position=(1e300, 0, 0))


def test_mtl_emission_is_checked_with_its_line(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl hot\nKe 1e40 1e40 1e40\n")
    with pytest.raises(AssetError, match=r"m.mtl:1: material 'hot': emissive x emissive_strength must be <= 1e\+30"):
        parse_mtl(tmp_path / "m.mtl")


# -- caps on work that would explode ----------------------------------------------------------------

def test_a_degenerate_grid_is_refused_at_once_naming_the_cap_and_the_key(tmp_path, monkeypatch):
    text = CUBE + "[models.grid]\ncount = [1000, 1000]\nspacing = 1e-300\n"  # ran past 120 s on main
    t0 = time.perf_counter()
    msg = scene_error(tmp_path, text)
    assert time.perf_counter() - t0 < 20
    assert "models[0].grid: copies of 'cube' (1 across) in one place" in msg and "1,000,000 copies, more than the cap of 256" in msg
    assert "spread them out (models[0].grid.spacing), or set WGPU_CARS_MAX_OVERLAP to raise the cap" in msg
    assert "models[0].scatter.size" in scene_error(tmp_path, CUBE + "[models.scatter]\ncount = 300\nsize = [0, 0, 0]\n")
    monkeypatch.setenv("WGPU_CARS_MAX_OVERLAP", "400")  # the cap named in the message raises it
    (tmp_path / "ok.toml").write_text(CUBE + "[models.scatter]\ncount = 300\nsize = [0, 0, 0]\n")
    assert len(load_scene(tmp_path / "ok.toml").objects[0].transforms) == 300


def test_spread_out_grids_and_scatters_pass(tmp_path):
    for extra in ("[models.grid]\ncount = [100, 100]\nspacing = 1.0\n", "[models.scatter]\ncount = 10000\nsize = [100, 0, 100]\n"):
        (tmp_path / "ok.toml").write_text('[[models]]\nbuiltin = "traffic_cone"\n' + extra)
        assert len(load_scene(tmp_path / "ok.toml").objects[0].transforms) == 10000


def test_instances_times_triangles_is_capped(tmp_path, monkeypatch):
    msg = scene_error(tmp_path, '[[models]]\nbuiltin = "sphere"\nsegments = 512\n[models.grid]\ncount = [1000, 1000]\nspacing = 2\n')
    assert "models[0].grid: 1,000,000 copies x 262,144 triangles each: 262,144,000,000 triangles, more than the cap of 50,000,000" in msg
    assert "WGPU_CARS_MAX_TRIANGLES" in msg
    monkeypatch.setenv("WGPU_CARS_MAX_TRIANGLES", "1000")
    sc = Scene()
    sc.add("s", Model.single("s", P.sphere(0.5, 48, 24), Material()))  # 2,304 triangles: over the lowered cap
    with pytest.raises(AssetError, match="the view: instances x triangles: 2,304 triangles, more than the cap of 1,000"):
        drawlist.build(sc.objects, np.zeros(3), None)


def test_texture_memory_is_capped(tmp_path, monkeypatch):
    Image.new("RGB", (1024, 1024), (9, 9, 9)).save(tmp_path / "big.png")
    (tmp_path / "m.mtl").write_text("newmtl a\nmap_Kd big.png\n")
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n")
    (tmp_path / "s.toml").write_text('[[models]]\npath = "m.obj"\n')
    assert load_scene(tmp_path / "s.toml")  # 5.3 MB: fine
    monkeypatch.setenv("WGPU_CARS_MAX_TEXTURE_MB", "4")
    msg = scene_error(tmp_path, '[[models]]\npath = "m.obj"\n')
    assert "the scene's 1 textures need 5 MB of GPU memory with mips: 5 MB, more than the cap of 4" in msg
    assert "WGPU_CARS_MAX_TEXTURE_MB" in msg
    with pytest.raises(AssetError, match="WGPU_CARS_MAX_TEXTURE_MB"):
        load_scene(tmp_path / "m.obj")  # a bare model too


# -- images -------------------------------------------------------------------------------------------

def _png16(path, a):
    """A 16-bit PNG by hand (Pillow cannot write 16-bit RGB)."""
    a = np.asarray(a, dtype=">u2")
    h, w = a.shape[:2]
    c = 1 if a.ndim == 2 else a.shape[2]
    raw = b"".join(b"\x00" + a[y].tobytes() for y in range(h))

    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", w, h, 16, {1: 0, 2: 4, 3: 2, 4: 6}[c], 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def test_colour_modes_are_converted_explicitly(tmp_path):
    Image.new("CMYK", (16, 16), (0, 255, 255, 0)).save(tmp_path / "cmyk.jpg")  # red in CMYK
    a = load_ldr(tmp_path / "cmyk.jpg")
    assert a.shape == (16, 16, 3) and a[8, 8, 0] > 200 and a[8, 8, 1:].max() < 60  # was 4 channels: K read as alpha
    Image.new("CMYK", (4, 4), (0, 0, 0, 255)).save(tmp_path / "black.tif")
    assert load_ldr(tmp_path / "black.tif").shape == (4, 4, 3) and load_ldr(tmp_path / "black.tif").max() < 5
    Image.new("LA", (4, 4), (100, 50)).save(tmp_path / "la.png")
    assert load_ldr(tmp_path / "la.png")[0, 0].tolist() == [100, 50]
    p = Image.new("P", (4, 4))
    p.putpalette([0, 0, 0, 10, 200, 30] + [0] * 762)
    p.putpixel((1, 1), 1)
    p.save(tmp_path / "p.png")
    assert load_ldr(tmp_path / "p.png")[1, 1].tolist() == [10, 200, 30]
    p.save(tmp_path / "pt.png", transparency=0)
    pt = load_ldr(tmp_path / "pt.png")
    assert pt.shape[2] == 4 and pt[0, 0, 3] == 0 and pt[1, 1].tolist() == [10, 200, 30, 255]
    Image.new("I;16", (4, 4), 40000).save(tmp_path / "i16.png")
    assert load_ldr(tmp_path / "i16.png")[0, 0, 0] == 40000 >> 8
    Image.new("1", (4, 4), 1).save(tmp_path / "one.png")
    assert load_ldr(tmp_path / "one.png")[0, 0, 0] == 255
    Image.new("YCbCr", (4, 4), (128, 128, 128)).save(tmp_path / "ycc.jpg")
    assert load_ldr(tmp_path / "ycc.jpg").shape == (4, 4, 3)
    rgb16 = np.zeros((4, 4, 3), np.uint16)
    rgb16[..., 0], rgb16[..., 1], rgb16[..., 2] = 65535, 32768, 256
    _png16(tmp_path / "rgb16.png", rgb16)
    assert load_ldr(tmp_path / "rgb16.png")[0, 0].tolist() == [255, 128, 1]
    rgba16 = np.zeros((4, 4, 4), np.uint16)
    rgba16[..., 3] = 65535
    _png16(tmp_path / "rgba16.png", rgba16)
    assert load_ldr(tmp_path / "rgba16.png")[0, 0].tolist() == [0, 0, 0, 255]


def test_a_texture_at_the_device_limit_is_read_not_dropped(tmp_path):
    Image.new("L", (16384, 16384), 77).save(tmp_path / "big.png")  # Pillow's bomb guard refused this on main
    a = load_ldr(tmp_path / "big.png")
    assert a.shape == (16384, 16384, 1) and a[-1, -1, 0] == 77


def test_an_absurd_image_is_refused_before_decoding(tmp_path, monkeypatch):
    Image.new("L", (300, 200), 1).save(tmp_path / "wide.png")
    monkeypatch.setenv("WGPU_CARS_MAX_IMAGE_PIXELS", "50000")
    with pytest.raises(AssetError, match=r"wide.png: a 300x200 image: 60,000 pixels, more than the cap of 50,000; "
                                         r"downscale the file .* or set WGPU_CARS_MAX_IMAGE_PIXELS"):
        load_ldr(tmp_path / "wide.png")


def test_latin1_mtl_finds_its_texture(tmp_path):
    Image.new("RGB", (2, 2), (1, 2, 3)).save(tmp_path / "t\u00e9x.png")
    (tmp_path / "m.mtl").write_bytes("newmtl caf\u00e9\nmap_Kd t\u00e9x.png\n".encode("latin-1"))
    (tmp_path / "m.obj").write_bytes("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl caf\u00e9\nf 1 2 3\n".encode("latin-1"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "texture not found", no "material not defined"
        m = load_model(tmp_path / "m.obj")
    mat = m.materials[0]
    assert mat.name == "caf\u00e9" and "base_color" in mat.textures
    assert tmp_path / "t\u00e9x.png" in m.files and tmp_path / "m.mtl" in m.files
    (tmp_path / "u.mtl").write_text("newmtl caf\u00e9\nmap_Kd t\u00e9x.png\n", encoding="utf-8")  # UTF-8 still reads as UTF-8
    assert "base_color" in parse_mtl(tmp_path / "u.mtl")["caf\u00e9"].textures


def test_fuzz_findings_stay_fixed(tmp_path):
    # seed 3, cases 63 and 885 of tests/fuzz: numpy overflow warnings where one error (or a clamp) belongs
    with pytest.raises(AssetError, match="emissive x emissive_strength must be <= 1e"):
        Material(emissive=(1.0, 1.0, 1.7976931348623157e308), emissive_strength=2.0)
    Image.fromarray(np.full((4, 4), 3e38, np.float32), "F").save(tmp_path / "f.tif")
    assert load_ldr(tmp_path / "f.tif").max() == 255
