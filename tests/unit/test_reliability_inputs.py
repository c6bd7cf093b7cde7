"""Issue 22, where data enters: caps on every count (flags and files), non-finite and out-of-spec data, declared
counts, and the one TOML reader (no GPU). Each test fails on the code before the change that made it pass.

The files are built by hand from the specifications (glTF 2.0 section 3.7.2.1 and the KHR_mesh_quantization
table; OFF, ASCII PLY and binary STL headers), not by the loaders under test.
"""

from __future__ import annotations

import contextlib
import io
import json
import signal
import struct
import time
import warnings
from pathlib import Path

import numpy as np
import OpenEXR
import pytest
from fixtures.gltf_builder import Gltf

from wgpu_cars import limits
from wgpu_cars.app import cli
from wgpu_cars.app.batch import job_from_args
from wgpu_cars.errors import AssetError, AssetWarning, SettingsError
from wgpu_cars.scene import load_model, load_scene
from wgpu_cars.scene.environment import Environment
from wgpu_cars.scene.gltf import load_gltf
from wgpu_cars.scene.hdr import write_hdr
from wgpu_cars.settings import RenderSettings


@contextlib.contextmanager
def deadline(seconds: float):
    """Fail (not hang) when the block runs past ``seconds``: the code before the fix ran some of these for minutes."""
    def alarm(signum, frame):
        raise TimeoutError(f"still running after {seconds:g} s")
    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def parse(argv):
    """(exit status, stderr) of parsing ``argv`` the way ``wgpu-cars`` does; 0 when it parses."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            cli.build_parser(argv).parse_args(argv)
        except SystemExit as exc:
            return exc.code, err.getvalue()
    return 0, err.getvalue()


# -- counts a user gives on the command line ------------------------------------------------------------------

@pytest.mark.parametrize("argv,fragment", [
    (["batch", "--turntable", "1000000000", "-o", "out"], "1,000,000,000 frames, more than the cap of 100,000; set WGPU_CARS_MAX_FRAMES"),
    (["batch", "--turntable", "0", "-o", "out"], "--turntable: expected a whole number of frames >= 1, got 0"),
    (["batch", "--workers", "100000", "-o", "out"], "set WGPU_CARS_MAX_WORKERS"),
    (["bench", "--frames", "-1"], "--frames: expected a whole number of frames >= 1, got -1"),
    (["bench", "--frames", "0"], "--frames: expected a whole number of frames >= 1, got 0"),  # was silently the default
    (["stress", "--cases", "-1"], "--cases: expected a whole number of cases >= 1, got -1"),  # was exit 0, no case run
    (["stress", "--cases", "0"], "--cases: expected a whole number of cases >= 1, got 0"),
    (["stress", "--seed", "-1"], "--seed: expected a whole number in [0, 2^63)"),
    (["view", "--frames", "0"], "--frames: expected a whole number of frames >= 1"),
    (["render", "--size", "99999x2"], "size must be between 1x1 and 16384x16384"),
])
def test_count_flags_are_capped_when_parsed(argv, fragment):
    t0 = time.perf_counter()
    code, err = parse(argv)
    assert code == 2 and fragment in err, err
    assert sum("error:" in line for line in err.splitlines()) == 1
    assert time.perf_counter() - t0 < 2.0


def test_a_cap_is_raised_by_its_environment_variable(monkeypatch):
    monkeypatch.setenv("WGPU_CARS_MAX_FRAMES", "2000000000")
    assert parse(["batch", "--turntable", "1000000000", "-o", "out"])[0] == 0
    monkeypatch.setenv("WGPU_CARS_MAX_FRAMES", "lots")
    with pytest.raises(SettingsError, match="WGPU_CARS_MAX_FRAMES='lots': expected a number of frames"):
        limits.MAX_FRAMES.count(5, "--turntable")


def test_a_job_is_capped_before_its_frames_are_made(tmp_path):
    p = tmp_path / "job.toml"
    p.write_text('[[scenes]]\nbuiltin = "cars"\n[[cameras]]\ntype = "turntable"\nframes = 1000000000\n')
    with pytest.raises(AssetError, match=r"cameras\[0\]\.frames: 1,000,000,000 frames, more than the cap of 100,000; "
                                         r"set WGPU_CARS_MAX_FRAMES"):
        job_from_args(cli.build_parser(["batch"]).parse_args(["batch", str(p), "-o", str(tmp_path / "o")]))


def test_scene_instance_counts_name_their_cap(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('[[models]]\nbuiltin = "cube"\n[models.scatter]\ncount = 2000000\n')
    with pytest.raises(AssetError, match=r"models\[0\]\.scatter\.count: 2,000,000 instances, more than the cap of 1,000,000; "
                                         r"set WGPU_CARS_MAX_INSTANCES"):
        load_scene(p)


# -- glTF: the node walk, accessors without data, component types ----------------------------------------------------

def chain(tmp_path, depth: int):
    g = Gltf()
    m = g.mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [0, 1, 2])
    g.json["nodes"] = [{"children": [i + 1], "translation": [0.0, 1e-6, 0.0]} for i in range(depth - 1)] + [{"mesh": m}]
    g.json["scenes"][0]["nodes"] = [0]
    return g.write(tmp_path / f"chain{depth}.gltf")


def test_a_deep_node_chain_is_refused_at_once_naming_the_cap(tmp_path):
    p = chain(tmp_path, 100_000)  # a 2 MB file; the walk was quadratic and never finished
    t0 = time.perf_counter()
    cap = r"nodes\[1000\]: the node hierarchy is deeper than the cap: 1,001 levels, more than the cap of 1,000; flatten the hierarchy"
    with deadline(10.0), pytest.raises(AssetError, match=cap + ", or set WGPU_CARS_MAX_NODE_DEPTH"):
        load_gltf(p)
    assert time.perf_counter() - t0 < 2.0


def test_the_node_walk_is_linear(tmp_path, monkeypatch):
    """20,000 levels took 17 s before (the walk copied the path tuple at every level: quadratic) and take about 2.5 s
    now on this shared 2-core machine (most of it the matrices); best of two runs, with a generous bound."""
    monkeypatch.setenv("WGPU_CARS_MAX_NODE_DEPTH", "100000")
    p = chain(tmp_path, 20_000)
    best = float("inf")
    for _ in range(2):
        t0 = time.perf_counter()
        with deadline(30.0):
            model = load_gltf(p)
        best = min(best, time.perf_counter() - t0)
    assert model.triangle_count == 1 and abs(model.submeshes[0].mesh.positions[0, 1] - 19_999e-6) < 1e-7
    assert best < 8.0, best


def test_an_accessor_without_data_is_capped_before_allocation(tmp_path):
    g = Gltf()
    g.quad()
    d = g.doc()
    d["accessors"].append({"componentType": 5126, "count": 10**12, "type": "VEC3"})
    d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = len(d["accessors"]) - 1
    with pytest.raises(AssetError, match=r"accessors\[\d+\]\.count: elements of an accessor without a bufferView: "
                                         r"1,000,000,000,000 vertices, more than the cap .* WGPU_CARS_MAX_VERTICES"):
        load_gltf(g.write(tmp_path / "a.gltf", d))


def quantized_position(tmp_path, extension: bool):
    g = Gltf()
    pos = np.array([[0, 0, 0], [200, 0, 0], [0, 200, 0]], np.uint8)
    m = len(g.json["meshes"])
    g.json["meshes"].append({"primitives": [{"attributes": {"POSITION": g.accessor(np.pad(pos, ((0, 0), (0, 1))).astype(np.uint8)[:, :3],
                                                                                      view=g.view(np.pad(pos, ((0, 0), (0, 1))).tobytes(),
                                                                                                  stride=4))}}]})
    g.node(mesh=m)
    if extension:
        g.json["extensionsUsed"] = g.json["extensionsRequired"] = ["KHR_mesh_quantization"]
    return g.write(tmp_path / ("q.gltf" if extension else "plain.gltf"))


def test_an_attribute_type_the_spec_does_not_allow_is_refused_with_the_key(tmp_path):
    with pytest.raises(AssetError, match=r"plain\.gltf: meshes\[0\]\.primitives\[0\]\.attributes\.POSITION: accessor 0 is unsigned byte "
                                         r"\(5121\); glTF 2\.0 allows float \(5126\) for POSITION \(KHR_mesh_quantization allows it"):
        load_gltf(quantized_position(tmp_path, extension=False))
    with warnings.catch_warnings():
        warnings.simplefilter("error", AssetWarning)
        model = load_gltf(quantized_position(tmp_path, extension=True))  # the extension's table allows it: read as integers
    assert model.submeshes[0].mesh.positions.max() == 200.0


@pytest.mark.parametrize("attr,ctype,normalized", [("NORMAL", 5121, True), ("TANGENT", 5123, False), ("TEXCOORD_0", 5125, False),
                                                   ("COLOR_0", 5121, False), ("TEXCOORD_0", 5121, False)])
def test_other_attributes_outside_the_table(tmp_path, attr, ctype, normalized):
    g = Gltf()
    g.quad()
    d = g.doc()
    kinds = {"NORMAL": "VEC3", "TANGENT": "VEC4", "TEXCOORD_0": "VEC2", "COLOR_0": "VEC4"}
    n = {"VEC2": 2, "VEC3": 3, "VEC4": 4}[kinds[attr]]
    size = {5121: 1, 5123: 2, 5125: 4}[ctype]
    elem = -(-n * size // 4) * 4
    d["bufferViews"].append({"buffer": 0, "byteOffset": 0, "byteLength": 4 * elem, "byteStride": elem})
    acc = {"bufferView": len(d["bufferViews"]) - 1, "componentType": ctype, "count": 4, "type": kinds[attr]}
    if normalized:
        acc["normalized"] = True
    d["accessors"].append(acc)
    d["meshes"][0]["primitives"][0]["attributes"][attr] = len(d["accessors"]) - 1
    with pytest.raises(AssetError, match=rf"attributes\.{attr}: accessor \d+ is .*glTF 2\.0 allows"):
        load_gltf(g.write(tmp_path / "a.gltf", d))


def test_a_nul_in_a_gltf_uri_is_an_asset_error(tmp_path):
    g = Gltf()
    g.quad()
    d = g.doc()
    d["buffers"][0]["uri"] = "data%00.bin"
    with pytest.raises(AssetError, match=r"buffers\[0\]\.uri: the URI .* contains a NUL byte"):
        load_gltf(g.write(tmp_path / "a.gltf", d))
    d = g.doc()
    d["images"] = [{"uri": "tex\u0000.png"}]
    d["textures"] = [{"source": 0}]
    d["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
    d["meshes"][0]["primitives"][0]["material"] = 0
    with pytest.raises(AssetError, match=r"images\[0\]\.uri: the URI .* contains a NUL byte"):
        load_gltf(g.write(tmp_path / "b.gltf", d))


def test_deeply_nested_gltf_json_is_an_asset_error(tmp_path):
    p = tmp_path / "deep.gltf"
    p.write_text('{"asset": {"version": "2.0"}, "extras": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(AssetError, match=r"deep\.gltf: JSON: arrays or objects nested too deeply"):
        load_gltf(p)


# -- declared counts against the data -----------------------------------------------------------------------------------

def test_declared_counts_are_checked_in_every_format(tmp_path):
    cases = {
        "more.off": ("OFF\n4 5 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n", "declares 4 vertices and 5 faces"),
        "fewer.off": ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n", "holds 5 (more: extra lines would be ignored)"),
        "cut.ply": ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 4\n"
                    "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "declares 3 vertex, 4 face"),
    }
    for name, (text, fragment) in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(AssetError, match=rf"{name}: the header {'' if 'declares' in fragment else '.*'}"):
            load_model(tmp_path / name)
        with pytest.raises(AssetError) as e:
            load_model(tmp_path / name)
        assert fragment in str(e.value) and "\n" not in str(e.value)
    tri = struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0)
    (tmp_path / "short.stl").write_bytes(b"\0" * 80 + struct.pack("<I", 5) + tri)
    with pytest.raises(AssetError, match=r"short\.stl: the binary STL header declares 5 triangles \(334 bytes\), but the file has 134"):
        load_model(tmp_path / "short.stl")
    (tmp_path / "ok.stl").write_bytes(b"\0" * 80 + struct.pack("<I", 1) + tri)
    assert load_model(tmp_path / "ok.stl").triangle_count == 1
    (tmp_path / "ok.off").write_text("OFF\n# a comment\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n\n")
    assert load_model(tmp_path / "ok.off").triangle_count == 1


# -- environments: non-finite texels, one shape rule ------------------------------------------------------------------------

def equirect(h, w, value=1.0):
    return np.full((h, w, 3), value, np.float32)


def test_non_finite_environment_texels_are_counted_and_repaired_or_refused():
    img = equirect(64, 128)
    img[3, 5, 0] = np.inf
    img[10, 7, 1] = np.nan
    with pytest.warns(AssetWarning, match=r"sky: 2 of 8,192 texels of the environment are NaN or Inf; they are set to 0 \(black\)"):
        env = Environment("equirect", "sky", image=img)
    assert np.isfinite(env.image).all() and env.image[3, 5].tolist() == [0, 0, 0] and env.image.max() == 1.0  # not 65504
    third = equirect(8, 16)
    third[:3] = np.inf
    with pytest.raises(AssetError, match=r"sky: 48 of 128 texels of the environment are NaN or Inf \(more than 1%\)"):
        Environment("equirect", "sky", image=third)
    faces = [np.ones((4, 4, 3), np.float32) for _ in range(6)]
    faces[2][0, 0] = np.nan
    with pytest.raises(AssetError, match=r"cube: 1 of 16 texels of the top face are NaN or Inf"):
        Environment("cubemap", "cube", faces=faces)


def test_an_exr_environment_with_inf_warns_once_with_its_count(tmp_path):
    a = np.full((32, 64, 3), 0.5, np.float32)
    a[0, 0] = np.inf
    p = tmp_path / "inf.exr"
    with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}, {"RGB": a}) as f:
        f.write(str(p))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = Environment.from_file(p)
    lines = [str(w.message) for w in caught if issubclass(w.category, AssetWarning)]
    assert lines == [f"{p}: 1 of 2,048 texels of the environment are NaN or Inf; they are set to 0 (black)"]
    assert float(env.image.max()) == 0.5


@pytest.mark.parametrize("h,w,ok", [(1, 1, False), (16, 16, False), (1, 3, False), (8, 17, False), (1, 2, True), (8, 16, True),
                                    (512, 1025, True)])
def test_one_aspect_rule_at_every_size(tmp_path, h, w, ok):
    p = write_hdr(tmp_path / "e.hdr", equirect(h, w), rle=False)
    if ok:
        assert Environment.from_file(p).image.shape == (h, w, 3)
    else:
        with pytest.raises(AssetError, match=rf"e\.hdr: an equirectangular environment must be twice as wide as high, got {w}x{h}"):
            Environment.from_file(p)


# -- the TOML reader ---------------------------------------------------------------------------------------------------------

CUBE = '[[models]]\nbuiltin = "cube"\n'


def test_a_scene_with_a_utf8_bom_is_read_like_obj_and_gltf(tmp_path):
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + CUBE.encode())
    assert len(load_scene(p).objects) == 1


@pytest.mark.parametrize("text,fragment", [
    ("a = " + "[" * 5000 + "]" * 5000 + "\n", "arrays or tables nested too deeply to read"),
    ("x = " + "{a = " * 3000 + "1" + "}" * 3000 + "\n", "arrays or tables nested too deeply to read"),
    ("a = " + "[" * 100 + "]" * 100 + "\n", "arrays and tables nested inside each other: 101 levels, more than the cap of 64; "
                                            "a TOML scene file needs a few, or set WGPU_CARS_MAX_NESTING"),
    ("[settings]\n" + "a" + ".a" * 5000 + " = 1\n", "nested inside each other: 5,002 levels"),
])
def test_deep_nesting_is_one_line_naming_the_file(tmp_path, text, fragment):
    p = tmp_path / "deep.toml"
    p.write_text(text)
    with pytest.raises(AssetError) as e:
        load_scene(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}: ") and fragment in msg and "\n" not in msg, msg


def test_flatten_is_iterative_and_capped():
    from wgpu_cars import toml_input  # noqa: PLC0415  new module: imported here, the file's other tests run on the code before it

    deep: dict = {}
    d = deep
    for _ in range(5000):
        d["a"] = {}
        d = d["a"]
    d["b"] = 1
    with pytest.raises(SettingsError, match=r"api: a\.a\..*: tables nested more than 64 levels deep; set WGPU_CARS_MAX_NESTING"):
        toml_input.flatten(deep, source="api")
    with pytest.raises(SettingsError, match="tables nested more than 64 levels"):
        RenderSettings().with_overrides(deep)
    assert toml_input.flatten({"x": {"y": 1, "z": {"w": 2}}, "v": 3}) == {"x.y": 1, "x.z.w": 2, "v": 3}


def test_a_job_file_with_a_syntax_error_names_the_syntax_error(tmp_path):
    p = tmp_path / "job.toml"
    p.write_text('[[scenes]]\nbuiltin = "cars"\n[[cameras]\ntype = "turntable"\n')
    args = cli.build_parser(["batch"]).parse_args(["batch", str(p), "-o", str(tmp_path / "o")])
    with pytest.raises(AssetError, match=r"job\.toml: TOML syntax error: .*\(at line 3, column \d+\)"):
        job_from_args(args)


def test_one_flatten_and_one_validator():
    """Issue 20 item 4: the settings, the scene files and the job files share toml_input's flatten and Validator."""
    from wgpu_cars import toml_input  # noqa: PLC0415  new module (see above)

    root = Path(__file__).resolve().parents[2] / "wgpu_cars"
    for rel in ("settings.py", "scene/scene_file.py", "app/jobs.py"):
        text = (root / rel).read_text()
        assert "def _flatten" not in text and "class _Ctx" not in text and "import tomllib" not in text, rel
    assert "from ..scene.scene_file import _Ctx" not in (root / "app/jobs.py").read_text()
    assert json.dumps(toml_input.show([[1, 2]])) == json.dumps("[[1, 2]]")
