"""Issue 22, the boundaries (no GPU): the command line's one error boundary and Ctrl-C, stale temporary files, the
IBL cache's odd entries and records, the typed API and attributes set after construction, mesh.touch().

Each test fails on the code before the change that made it pass (a raw exception, a traceback, a file left behind,
a TypeError or an AttributeError there).
"""

from __future__ import annotations

import errno
import fcntl
import os
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from wgpu_cars import cache, output
from wgpu_cars.app import cli, info
from wgpu_cars.errors import AssetError, AssetWarning, OutputError, SettingsError
from wgpu_cars.scene import Camera, Light, Material, Model, Scene, load_model, load_scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.mesh import MeshData

LONG = "x" * 300  # one path component longer than NAME_MAX (255): ENAMETOOLONG


def run(capsys, argv):
    rc = cli.main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# -- the command line's boundary ----------------------------------------------------------------------------------

@pytest.mark.parametrize("exc,fragment", [
    (OSError(errno.ENAMETOOLONG, "File name too long", "/tmp/" + LONG), f"error: /tmp/{LONG}: File name too long"),
    (PermissionError(errno.EACCES, "Permission denied", "/root/x.toml"), "error: /root/x.toml: Permission denied"),
    (OSError(errno.ENOSPC, "No space left on device"), "error: wgpu-cars settings: No space left on device"),
    (UnicodeDecodeError("utf-8", b"\xff", 0, 1, "invalid start byte"), "error: wgpu-cars settings: text that is not valid"),
    (RecursionError("maximum recursion depth exceeded"), "error: wgpu-cars settings: nested too deeply to process"),
    (MemoryError(), "error: wgpu-cars settings: out of memory"),
])
def test_escaped_os_text_recursion_and_memory_errors_are_one_line(capsys, monkeypatch, exc, fragment):
    def boom(args):
        raise exc
    monkeypatch.setattr(info, "cmd_settings", boom)
    rc, _, err = run(capsys, ["settings"])
    assert rc == 2 and one_error_line(err).startswith(fragment), err


def test_ctrl_c_is_one_line_and_exit_130(capsys, monkeypatch):
    def interrupted(args):
        raise KeyboardInterrupt
    monkeypatch.setattr(info, "cmd_settings", interrupted)
    monkeypatch.setattr(output, "WRITTEN", [])
    rc, _, err = run(capsys, ["settings"])
    assert rc == 130 and one_error_line(err) == "interrupted; nothing was written"

    def after_a_write(args):
        output.WRITTEN.append(Path("out/a.png"))
        raise KeyboardInterrupt
    monkeypatch.setattr(info, "cmd_settings", after_a_write)
    rc, _, err = run(capsys, ["settings"])
    assert rc == 130 and one_error_line(err) == "interrupted; wrote out/a.png before it, nothing after"


def test_a_bad_cap_variable_is_one_line_not_a_traceback(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("WGPU_CARS_MAX_FRAMES", "many")
    with pytest.raises(SystemExit) as e:  # argparse's one line: the flag's type reads the cap
        cli.main(["batch", "--turntable", "3", "-o", str(tmp_path)])
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if "error:" in line]
    assert e.value.code == 2 and len(errors) == 1 and "WGPU_CARS_MAX_FRAMES='many': expected a number of frames" in errors[0]
    assert "Traceback" not in err


def test_a_toml_path_too_long_is_one_line(capsys, tmp_path):
    bad = tmp_path / (LONG + ".toml")
    rc, _, err = run(capsys, ["batch", str(bad), "--turntable", "2", "-o", str(tmp_path / "o")])
    assert rc == 2 and one_error_line(err) == f"error: {bad}: cannot read (File name too long)"


def test_a_job_nested_5000_deep_is_one_line(capsys, tmp_path):
    p = tmp_path / "job.toml"
    p.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    rc, _, err = run(capsys, ["batch", str(p), "-o", str(tmp_path / "o")])
    assert rc == 2 and one_error_line(err).startswith(f"error: {p}: arrays or tables nested too deeply to read")


def test_user_paths_too_long_or_with_nul_are_asset_errors(tmp_path):
    for suffix in (".toml", ".obj", ".gltf", ".off"):
        with pytest.raises(AssetError, match="File name too long"):
            load_scene(tmp_path / (LONG + suffix))
    with pytest.raises(AssetError, match="NUL byte"):
        load_scene(str(tmp_path / "a\0b.toml"))
    for bad in (LONG + ".png", "a\0b.png"):
        with pytest.raises(OutputError, match="-o .*(File name too long|NUL byte)"):
            output.check_outputs([("-o", str(tmp_path / bad), output.IMAGE)])
    p = tmp_path / "s.toml"
    p.write_text(f'[environment]\nhdr = "{LONG}.hdr"\n')
    with pytest.raises(AssetError, match=rf"s\.toml: environment\.hdr: cannot read .*{LONG}\.hdr \(File name too long\)"):
        load_scene(p)


def test_an_mtl_texture_name_too_long_is_a_missing_texture(tmp_path):
    (tmp_path / "m.mtl").write_text(f"newmtl a\nmap_Kd {LONG}.png\n")
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = load_model(tmp_path / "m.obj")
    assert model.triangle_count == 1 and "base_color" not in model.materials[0].textures
    assert any("not found" in str(w.message) and issubclass(w.category, AssetWarning) for w in caught)


# -- stale temporary files --------------------------------------------------------------------------------------------

def test_stale_temporary_files_go_at_the_next_write_and_live_ones_stay(tmp_path):
    old = time.time() - 3 * 3600
    stale = tmp_path / ".o.png.ab12cd_9.tmp"  # a writer killed with SIGKILL left it (mkstemp's naming)
    fresh = tmp_path / ".o.png.zz99yy88.tmp"  # a concurrent writer's, just made
    locked = tmp_path / ".b.png.qq11ww22.tmp"  # a live writer's, old but held locked
    mine = tmp_path / ".notes.tmp"  # a user's file: not our naming
    other = tmp_path / ".o.png.tmp"
    for p in (stale, fresh, locked, mine, other):
        p.write_bytes(b"x" * 1000)
    for p in (stale, locked, mine, other):
        os.utime(p, (old, old))
    fd = os.open(locked, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        output._cleaned.discard(os.path.normcase(os.path.abspath(str(tmp_path))))
        output.write_bytes(tmp_path / "o.png", b"data")
    finally:
        os.close(fd)
    assert not stale.exists()
    assert fresh.exists() and locked.exists() and mine.exists() and other.exists()
    assert (tmp_path / "o.png").read_bytes() == b"data"
    leftovers = sorted(p.name for p in tmp_path.iterdir())
    assert leftovers == sorted([".b.png.qq11ww22.tmp", ".notes.tmp", ".o.png.tmp", ".o.png.zz99yy88.tmp", "o.png"])


def test_an_interrupted_write_leaves_no_temporary_file_and_the_old_file(tmp_path):
    target = tmp_path / "o.png"
    target.write_bytes(b"old")
    with pytest.raises(KeyboardInterrupt), output.atomic_write(target) as f:
        f.write(b"half")
        raise KeyboardInterrupt
    assert target.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["o.png"]


# -- the IBL cache: odd entries, records --------------------------------------------------------------------------------

EXPECT = {"x": ((2,), np.float32)}


def test_a_cache_entry_taken_by_a_folder_or_a_link_loop_is_repaired_or_bypassed_with_one_warning(tmp_path):
    loop = tmp_path / "loop.npz"
    os.symlink(loop.name, loop)
    empty = tmp_path / "empty.npz"
    empty.mkdir()
    full = tmp_path / "full.npz"
    full.mkdir()
    (full / "keep.txt").write_text("a user's file")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for p in (loop, empty, full):  # a render: not usable, recomputed, written where it can be
            assert cache.load_entry(p, EXPECT) is None
            cache.save_entry(p, {"x": np.ones(2, np.float32)})
        for p in (loop, empty, full):  # the next render: repaired ones are hits, the bypassed one warns no more
            assert (cache.load_entry(p, EXPECT) is None) == (p is full)
            cache.save_entry(p, {"x": np.ones(2, np.float32)})
    msgs = [str(w.message) for w in caught if issubclass(w.category, AssetWarning)]
    assert len(msgs) == 3, msgs  # once per path, not at every render
    assert any("loop.npz: was a symbolic link that loops; removed it" in m for m in msgs)
    assert any("empty.npz: was an empty folder; removed it" in m for m in msgs)
    assert any("full.npz: is a folder with files in it" in m for m in msgs)
    assert cache.load_entry(loop, EXPECT)["x"].tolist() == [1, 1] and cache.load_entry(empty, EXPECT) is not None  # rewritten
    assert (full / "keep.txt").read_text() == "a user's file"


def test_a_cache_entry_records_the_environment_it_was_made_from(tmp_path, monkeypatch):
    p = tmp_path / "e.npz"
    made = {"what": "IBL maps", "environment": "studio.hdr", "environment_hash": "abc"}
    assert cache.save_entry(p, {"x": np.ones(2, np.float32)}, made)
    assert cache.entry_record(p)["made_from"] == made
    assert cache.load_entry(p, EXPECT, made) is not None
    with pytest.warns(AssetWarning, match=r"e\.npz: made from another environment \(studio\.hdr, hash abc\), not this one \(hash zzz\)"):
        assert cache.load_entry(p, EXPECT, {**made, "environment_hash": "zzz"}) is None
    assert p not in output.WRITTEN and tmp_path / "e.npz" not in output.WRITTEN  # a cache entry is not a user's output


# -- the typed API boundary -----------------------------------------------------------------------------------------------

def cube_model():
    return Model.single("c", P.box((1, 1, 1)), Material())


@pytest.mark.parametrize("call,fragment", [
    (lambda: load_scene(123), "load_scene(path=123): expected a file path"),
    (lambda: load_model(None), "load_model(path=None): expected a file path"),
    (lambda: load_model("m.obj", flip=True), "unknown option 'flip'"),
    (lambda: Scene(objects="abc"), "Scene(objects='abc'): expected a list, got str"),
    (lambda: Scene(camera="x"), "Scene(camera='x'): expected a Camera or None"),
    (lambda: Scene(ambient="red"), "Scene(ambient='red'): expected 3 numbers"),
    (lambda: Scene().add("c", "cube.obj"), "Scene.add(model='cube.obj'): expected a Model"),
    (lambda: Camera(fov_y="wide"), "camera fov_y must be a number, got 'wide'"),
    (lambda: Light("spot", inner_angle="a"), "light inner_angle must be a number"),
    (lambda: Light("point", cast_shadows="yes"), "light cast_shadows must be true or false"),
    (lambda: Material(roughness="shiny"), "roughness must be a number, got 'shiny'"),
    (lambda: Material(textures={"base_color": "t.png"}), "textures['base_color'] must be a TextureRef"),
    (lambda: Model("m", "abc", []), "Model(submeshes='abc'): expected a list of SubMesh"),
    (lambda: MeshData.build("abc", [[0, 1, 2]]), "MeshData.build(positions, indices): expected (N, 3) numbers"),
])
def test_wrong_types_name_the_argument_in_one_line(call, fragment):
    with pytest.raises((SettingsError, AssetError)) as e:
        call()
    assert fragment in str(e.value) and "\n" not in str(e.value), str(e.value)


def test_renderer_arguments_are_checked_before_the_gpu():
    from wgpu_cars.renderer import Renderer  # noqa: PLC0415  wgpu: only this test needs it imported

    for kw, fragment in (({"cache_dir": 123}, "Renderer(cache_dir=123): expected a folder path, None"),
                         ({"passes": 5}, "Renderer(passes=5): expected a sequence of pass classes"),
                         ({"gpu": "h100"}, "Renderer(gpu='h100'): expected None or the object get_gpu() returns")):
        with pytest.raises(SettingsError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
            Renderer(size=(8, 8), **kw)


def test_attributes_set_after_construction_are_checked_like_the_constructor():
    cam = Camera()
    with pytest.raises(AssetError, match=r"camera fov_y must be in \[0\.1, 179\] degrees, got 0"):
        cam.fov_y = 0  # was ZeroDivisionError at render time
    assert cam.fov_y == 50.0  # the old value stays
    cam.far = 900
    with pytest.raises(AssetError, match="near < far"):
        cam.near = 1000
    cam.position = [1, 2, 3]
    assert cam.position == (1.0, 2.0, 3.0)  # normalised as the constructor does
    light = Light("spot")
    with pytest.raises(AssetError, match="spot angles need 0 <= inner <= outer <= 89"):
        light.outer_angle = 120
    light.direction = (0, 0, -5)
    assert light.direction == (0.0, 0.0, -1.0)
    mat = Material()
    with pytest.raises(AssetError, match="alpha_mode must be one of"):
        mat.alpha_mode = "glass"
    mat.roughness = 7
    assert mat.roughness == 1.0  # clipped as the constructor clips
    scene = Scene()
    with pytest.raises(AssetError, match="Scene\\(lights=3\\): expected a list"):
        scene.lights = 3
    scene.objects.append("not an object")  # a plain list: render() checks it again
    with pytest.raises(AssetError, match=r"objects\[0\] is a str, not a SceneObject"):
        scene.validate()
    obj = Scene().add("c", cube_model())
    v = obj.version
    with pytest.raises(AssetError, match="transforms contain NaN"):
        obj.transforms = np.full((4, 4), np.nan)
    obj.transforms = np.eye(4)
    assert obj.version == v + 1  # a change the shadow caches see, as set_transforms


def test_mesh_touch_checks_the_edit_and_changes_the_model_version():
    model = cube_model()
    mesh = model.submeshes[0].mesh
    v0 = model.version
    mesh.positions[:, 1] += 2.0
    mesh.touch()
    assert model.version == v0 + 1 and model.aabb[0][1] == pytest.approx(1.5)  # the AABB follows the edit
    mesh.positions[0, 0] = np.nan
    with pytest.raises(AssetError, match="mesh positions contain NaN or Inf"):
        mesh.touch()
    mesh.positions[0, 0] = 0.0
    model.touch()
    assert model.version == v0 + 2
