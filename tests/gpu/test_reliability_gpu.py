"""Issue 22 on the GPU (lavapipe, tiny sizes): an in-place mesh edit is drawn after mesh.touch() by the same
Renderer; render's arguments are checked; the command line's one line for paths too long and NULs in glTF URIs;
Ctrl-C (SIGINT to the process group, as a terminal sends it) in render and in batch with worker processes.

Each test fails on the code before the change: the stale buffer was drawn (and there was no touch()), wrong types
raised TypeError or AttributeError, a long -o name raised OSError, Ctrl-C printed a KeyboardInterrupt traceback.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from wgpu_cars.app.cli import main
from wgpu_cars.errors import SettingsError
from wgpu_cars.renderer import Renderer
from wgpu_cars.scene import Camera, Light, Material, Model, Scene
from wgpu_cars.scene import primitives as P

CHEAP = {"shadows.enabled": False, "ssao.enabled": False, "bloom.mode": "off", "ibl.enabled": False}
LONG = "x" * 300


def small_scene():
    scene = Scene(lights=[Light("directional", direction=(-0.3, -1.0, -0.5), intensity=3.0)], environment=None)
    scene.add("cube", Model.single("cube", P.box((1, 1, 1)), Material(base_color=(0.9, 0.2, 0.1, 1.0), roughness=0.5)))
    scene.camera = Camera(position=(0.0, 0.5, 4.0), target=(0.0, 0.0, 0.0), fov_y=40.0, near=0.1, far=50.0)
    return scene


def test_an_in_place_mesh_edit_is_drawn_after_touch_by_the_same_renderer(gpu):
    r = Renderer(size=(32, 24), settings=CHEAP, cache_dir=False)
    scene = small_scene()
    before = r.render(scene)
    mesh = scene.objects[0].model.submeshes[0].mesh
    mesh.positions[:, 0] += 1.2  # moved right, in place
    stale = r.render(scene)  # not told: the uploaded copy is drawn (documented: the renderer compares no arrays)
    assert np.array_equal(stale, before)
    mesh.touch()
    after = r.render(scene)
    fresh = Renderer(size=(32, 24), settings=CHEAP, cache_dir=False).render(scene)
    assert not np.array_equal(after, before)
    assert np.array_equal(after, fresh)  # the same pixels as a renderer that never saw the old mesh
    cols = np.nonzero((after[:, :, 0].astype(int) - after[:, :, 2]) > 40)[1]  # the red cube's columns
    old_cols = np.nonzero((before[:, :, 0].astype(int) - before[:, :, 2]) > 40)[1]
    assert cols.mean() > old_cols.mean() + 2  # and it moved to the right


@pytest.mark.parametrize("call,fragment", [
    (lambda r, s: r.render(None), "render(scene=None): expected a Scene"),
    (lambda r, s: r.render("s.toml"), "render(scene='s.toml'): expected a Scene (load_scene(path) makes one"),
    (lambda r, s: r.render(s, camera="x"), "render(camera='x'): expected a Camera or None"),
    (lambda r, s: r.render(s, debug_view=3), "render(debug_view=3): expected the name of a debug view"),
    (lambda r, s: r.render_hdr(s, live="ssao.enabled=false"), "render_hdr(live='ssao.enabled=false'): expected a dict"),
    (lambda r, s: r.read_resource("nope"), "read_resource(name='nope'): not a resource of the last frame"),
])
def test_render_arguments_name_the_wrong_one(gpu, call, fragment):
    r = Renderer(size=(16, 16), settings=CHEAP, cache_dir=False)
    with pytest.raises(SettingsError) as e:
        call(r, small_scene())
    assert fragment in str(e.value) and "\n" not in str(e.value), str(e.value)


def test_a_camera_fov_set_to_zero_never_reaches_the_gpu(gpu):
    scene = small_scene()
    with pytest.raises(Exception, match=r"camera fov_y must be in \[0\.1, 179\]"):
        scene.camera.fov_y = 0
    img = Renderer(size=(16, 16), settings=CHEAP, cache_dir=False).render(scene)  # the old fov: renders
    assert img.shape == (16, 16, 4)


def cli(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    return rc, lines, err


def test_an_output_name_too_long_is_one_line(gpu, tmp_path, capsys):
    rc, lines, err = cli(capsys, "render", "--size", "16x16", "--no-cache", "-o", str(tmp_path / (LONG + ".png")))
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err
    assert lines[0] == f"error: -o {tmp_path / (LONG + '.png')}: cannot be written (File name too long)"
    assert list(tmp_path.iterdir()) == []


def test_a_nul_in_a_gltf_uri_is_one_line(gpu, tmp_path, capsys):
    p = tmp_path / "m.gltf"
    p.write_text('{"asset": {"version": "2.0"}, "buffers": [{"byteLength": 36, "uri": "a\\u0000.bin"}], "bufferViews": '
                 '[{"buffer": 0, "byteLength": 36}], "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, '
                 '"type": "VEC3"}], "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}], "nodes": [{"mesh": 0}]}')
    rc, lines, err = cli(capsys, "render", str(p), "--size", "16x16", "--no-cache", "-o", str(tmp_path / "o.png"))
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err
    assert "buffers[0].uri: the URI" in lines[0] and "contains a NUL byte" in lines[0]


# -- Ctrl-C ---------------------------------------------------------------------------------------------------------

def interrupt_when(cmd, cwd: Path, ready, timeout: float = 120.0):
    """Start ``cmd`` in its own process group; once ``ready()`` (or after ``timeout``), SIGINT the whole group as a
    terminal's Ctrl-C does; return (exit status, stdout, stderr)."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    # SIGINT at its default in the child, as in a terminal: a test run started in the background of a shell (`make
    # test &`) has it ignored, and an ignored signal stays ignored across exec
    p = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, env=env,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    t0 = time.monotonic()
    while p.poll() is None and not ready() and time.monotonic() - t0 < timeout:
        time.sleep(0.01)
    assert p.poll() is None, "the command ended before it was interrupted:\n" + "".join(p.communicate())
    os.killpg(p.pid, signal.SIGINT)
    try:
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    return p.returncode, out, err


def test_ctrl_c_in_render_is_one_line_exit_130_and_nothing_written(gpu, tmp_path):
    t0 = time.monotonic()
    rc, out, err = interrupt_when([sys.executable, "-m", "wgpu_cars", "render", "--size", "320x180", "--no-cache", "-o", "o.png"],
                                  tmp_path, lambda: time.monotonic() - t0 > 4.0)
    assert rc == 130 and err.strip() == "interrupted; nothing was written", err
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no output, no temporary file


def test_ctrl_c_in_batch_with_workers_says_how_to_resume(gpu, tmp_path):
    (tmp_path / "s.toml").write_text('environment = false\n[camera]\nposition = [0, 1, 4]\ntarget = [0, 0, 0]\n'
                                     '[[models]]\nbuiltin = "cube"\n[settings]\n"shadows.map_size" = 128\n"ssao.samples" = 4\n')
    out_dir = tmp_path / "out"
    man = out_dir / "manifest.jsonl"
    cmd = [sys.executable, "-m", "wgpu_cars", "batch", "s.toml", "--turntable", "6", "--size", "24x16", "-o", "out",
           "--workers", "2", "--no-cache"]
    rc, out, err = interrupt_when(cmd, tmp_path, lambda: man.is_file() and man.read_bytes().count(b"\n") >= 1)
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == 130 and len(lines) == 1 and "Traceback" not in err + out, err + out
    assert lines[0].startswith("interrupted; resume with: wgpu-cars batch s.toml --turntable 6 --size 24x16 -o out --workers 2")
    leftovers = [p.name for p in out_dir.iterdir() if p.name.endswith(".tmp")]
    assert not leftovers
    rc2 = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)  # the line it printed resumes
    assert rc2.returncode == 0 and "done before" in rc2.stdout, rc2.stdout + rc2.stderr
    assert len(list(out_dir.glob("*.png"))) == 6
