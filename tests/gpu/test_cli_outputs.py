"""`wgpu-cars render` outputs: refused before rendering when they would be wrong, written in the format asked."""

import hashlib
import json

import numpy as np
import pytest
from PIL import Image

from wgpu_cars.app import cli, render
from wgpu_cars.scene.hdr import read_hdr, write_hdr

FAST = ["--size", "32x24", "--no-cache", "--set", "ssao.enabled=false", "--set", "ibl.prefilter_size=16", "--set", "ibl.irradiance_size=8",
        "--set", "environment.cube_size=32", "--set", "shadows.map_size=256"]


@pytest.fixture
def project(tmp_path):
    """A scene file with an OBJ, its MTL and texture, and an environment image: every kind of input."""
    Image.fromarray(np.full((8, 8, 3), (200, 40, 40), np.uint8)).save(tmp_path / "paint.png")
    (tmp_path / "box.mtl").write_text("newmtl paint\nmap_Kd paint.png\n")
    (tmp_path / "box.obj").write_text("mtllib box.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                                      "usemtl paint\nf 1/1 2/2 3/3 4/4\n")
    write_hdr(tmp_path / "sky.hdr", np.full((8, 16, 3), 0.5, np.float32))
    (tmp_path / "s.toml").write_text('[environment]\nhdr = "sky.hdr"\n[[models]]\npath = "box.obj"\n')
    return tmp_path


def digest(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.rglob("*")) if p.is_file()}


def run(capsys, *argv):
    rc = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("outputs,fragment", [
    (["-o", "{d}/o.png", "--stats", "{d}/s.toml"], "--stats {d}/s.toml: extension '.toml'"),
    (["-o", "{d}/s.json", "--stats", "{d}/s.json"], "-o {d}/s.json: extension '.json'"),
    (["-o", "{d}/x.png", "--stats", "{d}/x.json", "--hdr", "{d}/sub/../x.png"], "--hdr {d}/sub/../x.png: extension '.png'"),
    (["-o", "{d}/paint.png"], "-o {d}/paint.png: is an input of this render ({d}/paint.png)"),
    (["-o", "{d}/sky.hdr"], "-o {d}/sky.hdr: is an input of this render ({d}/sky.hdr)"),
    (["-o", "{d}/o.png", "--hdr", "{d}/sky.hdr"], "--hdr {d}/sky.hdr: is an input of this render"),
    (["-o", "{d}/a.hdr", "--hdr", "{d}/a.hdr"], "--hdr {d}/a.hdr: is the same file as -o {d}/a.hdr"),
    (["-o", "{d}/out"], "-o {d}/out: no file extension; supported: .png (PNG), .jpg"),
    (["-o", "{d}/out.exr"], "-o {d}/out.exr: extension '.exr'; supported:"),
    (["-o", "{d}/out.txt"], "-o {d}/out.txt: extension '.txt'; supported:"),
    (["-o", "{d}"], "-o {d}: is a directory"),
    (["-o", "{d}/box.obj/o.png"], "cannot create the folder: {d}/box.obj is a file"),
    (["-o", "{d}/o.png", "--stats", "{d}/o.txt"], "--stats {d}/o.txt: extension '.txt'; supported: .json (JSON)"),
    (["-o", "{d}/o.hdr", "--debug-view", "normal"], "--debug-view writes an 8-bit view"),
])
def test_bad_outputs_are_refused_before_rendering(project, capsys, monkeypatch, outputs, fragment):
    def no_render(*a, **k):
        raise AssertionError("rendered before the outputs were checked")

    monkeypatch.setattr(render, "make_renderer", no_render)
    before = digest(project)
    d = str(project)
    rc, out, err = run(capsys, "render", project / "s.toml", *FAST, *(a.format(d=d) for a in outputs))
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and fragment.format(d=d) in lines[0], err
    assert digest(project) == before  # nothing written, nothing replaced


def test_the_scene_file_is_never_overwritten(project, capsys, monkeypatch):
    monkeypatch.setattr(render, "make_renderer", lambda *a, **k: pytest.fail("rendered"))
    scene_text = (project / "s.toml").read_text()
    for flag in ("-o", "--stats", "--hdr"):
        argv = ["render", project / "s.toml", *FAST, "-o", project / "o.png", flag, project / "s.toml"]
        rc, _, err = run(capsys, *argv)
        assert rc == 2 and "Traceback" not in err
    assert (project / "s.toml").read_text() == scene_text
    rc, _, err = run(capsys, "render", project / "box.obj", *FAST, "-o", project / "box.obj")  # a bare model
    assert rc == 2 and "error: -o" in err


def test_every_format_and_the_stats_of_the_written_frame(project, capsys):
    out = project / "new" / "deeper"
    rc, o, err = run(capsys, "render", project / "s.toml", *FAST, "-o", out / "a.jpg", "--hdr", out / "b.npy",
                     "--stats", out / "c" / "s.json")
    assert rc == 0, err
    with Image.open(out / "a.jpg") as im:
        assert im.format == "JPEG" and im.mode == "RGB" and im.size == (32, 24)
    lin = np.load(out / "b.npy")
    assert lin.shape == (24, 32, 4) and lin.dtype == np.float32 and np.isfinite(lin).all()
    stats = json.loads((out / "c" / "s.json").read_text())
    assert stats["passes"]["tonemap"]["ran"]  # the stats of the JPEG's frame, not of the HDR render after it
    rc, o, err = run(capsys, "render", project / "s.toml", *FAST, "-o", out / "d.hdr", "--stats", out / "d.json")
    assert rc == 0, err
    img = read_hdr(out / "d.hdr")
    assert img.shape == (24, 32, 3) and np.isfinite(img).all() and img.max() > 0
    assert np.allclose(img, lin[..., :3], rtol=0.02, atol=1e-3)  # -o x.hdr is the linear frame, the same as --hdr
    assert not list(project.rglob("*.tmp"))


def test_stats_describe_the_png_frame_not_the_hdr_render_after_it(project, capsys):
    rc, _, err = run(capsys, "render", project / "s.toml", *FAST, "-o", project / "a.png", "--hdr", project / "b.hdr",
                     "--stats", project / "s.json")
    assert rc == 0, err
    stats = json.loads((project / "s.json").read_text())
    assert stats["passes"]["tonemap"]["ran"], stats["passes"]["tonemap"]  # on main: "outputs not read: ldr" (the HDR frame)
