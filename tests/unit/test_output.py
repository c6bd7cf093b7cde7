"""Outputs: checked before any work, written atomically, format from the extension (no GPU)."""

import json
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from wgpu_cars import output
from wgpu_cars.app.cli import main
from wgpu_cars.errors import OutputError
from wgpu_cars.scene.hdr import read_hdr


@pytest.mark.parametrize("name,fragment", [
    ("out", "no file extension; supported: .png (PNG), .jpg (JPEG (no alpha)), .jpeg (JPEG (no alpha)), .hdr (Radiance HDR (linear)), "
            ".npy (NumPy float32 (linear))"),
    ("out.exr", "extension '.exr'; supported: .png"),
    ("out.txt", "extension '.txt'; supported: .png"),
    ("out.PNG.bak", "extension '.bak'"),
])
def test_unsupported_extensions_list_what_is_supported(tmp_path, name, fragment):
    with pytest.raises(OutputError) as e:
        output.check_output(tmp_path / name, output.IMAGE, "-o")
    assert fragment in str(e.value) and str(e.value).startswith(f"-o {tmp_path / name}: ")


def test_directories_and_files_in_the_way(tmp_path):
    (tmp_path / "d.png").mkdir()
    with pytest.raises(OutputError, match="is a directory"):
        output.check_output(tmp_path / "d.png")
    (tmp_path / "f").write_text("x")
    for p in (tmp_path / "f" / "o.png", tmp_path / "f" / "sub" / "deeper" / "o.png"):
        with pytest.raises(OutputError, match=f"{tmp_path / 'f'} is a file"):
            output.check_output(p)
    assert output.check_output(tmp_path / "new" / "folders" / "o.PNG") == tmp_path / "new" / "folders" / "o.PNG"  # missing folders are fine
    assert not (tmp_path / "new").exists()  # ... and are only made when something is written


def test_unwritable_places(tmp_path, monkeypatch):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    f = tmp_path / "locked.png"
    f.write_bytes(b"x")
    f.chmod(0o400)
    if os.geteuid() == 0:  # root may write anywhere: ask os.access what an ordinary user would be told
        real = os.access
        monkeypatch.setattr(output.os, "access", lambda p, mode: False if Path(p) in (ro, f) else real(p, mode))
    try:
        with pytest.raises(OutputError, match="is not writable"):
            output.check_output(ro / "o.png")
        with pytest.raises(OutputError, match="read-only"):
            output.check_output(f)
    finally:
        ro.chmod(0o700)


def test_an_output_that_is_an_input_or_another_output_is_refused(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text("")
    tex = tmp_path / "tex.png"
    tex.write_bytes(b"png")
    (tmp_path / "sub").mkdir()
    os.link(tex, tmp_path / "hard.png")
    os.symlink(tex, tmp_path / "soft.png")
    J, I = output.JSON, output.IMAGE
    cases = [
        ([("-o", tmp_path / "o.png", I), ("--stats", scene, (".toml",))], "is an input of this render"),
        ([("-o", tmp_path / "sub" / ".." / "tex.png", I)], "is an input of this render"),
        ([("-o", tmp_path / "hard.png", I)], "is an input of this render"),  # a hard link: the same file
        ([("-o", tmp_path / "soft.png", I)], "is an input of this render"),  # a symbolic link to it
        ([("-o", tmp_path / "x.json", (".json",)), ("--stats", tmp_path / "x.json", J)], "is the same file as -o"),
        ([("-o", tmp_path / "a.png", I), ("--hdr", tmp_path / "sub" / ".." / "a.png", I)], "is the same file as -o"),
    ]
    for outs, fragment in cases:
        with pytest.raises(OutputError, match=fragment):
            output.check_outputs(outs, inputs=[scene, tex])
    ok = output.check_outputs([("-o", tmp_path / "o.png", I), ("--stats", tmp_path / "o.json", J), ("--hdr", None, I)], inputs=[scene, tex])
    assert set(ok) == {"-o", "--stats"}


def test_atomic_write_keeps_the_old_file_when_writing_fails(tmp_path):
    p = tmp_path / "keep.json"
    p.write_text('{"old": true}')
    p.chmod(0o640)
    with pytest.raises(RuntimeError), output.atomic_write(p) as f:
        f.write(b'{"new": ')
        raise RuntimeError("disk full, say")
    assert p.read_text() == '{"old": true}'
    assert sorted(x.name for x in tmp_path.iterdir()) == ["keep.json"]  # no temporary file left
    output.write_json(p, {"new": [1.5, float("nan")]})
    assert json.loads(p.read_text()) == {"new": [1.5, None]}  # NaN is not JSON: null
    assert (p.stat().st_mode & 0o777) == 0o640  # the user's permissions survive the replace


def test_atomic_write_through_a_symlink_keeps_the_link(tmp_path):
    real = tmp_path / "real.json"
    real.write_text("{}")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    output.write_json(link, {"a": 1})
    assert link.is_symlink() and json.loads(real.read_text()) == {"a": 1}


def test_missing_folders_are_created_for_every_kind(tmp_path):
    img = np.zeros((4, 6, 4), np.uint8)
    for name in ("a/b/x.png", "c/x.jpg", "d/e/x.npy"):
        output.write_image(tmp_path / name, img if not name.endswith(".npy") else img.astype(np.float32))
        assert (tmp_path / name).is_file()
    output.write_image(tmp_path / "f/g/x.hdr", np.ones((4, 6, 4), np.float32))
    output.write_json(tmp_path / "h/i/x.json", {})
    assert (tmp_path / "f/g/x.hdr").is_file() and (tmp_path / "h/i/x.json").is_file()


def test_formats_follow_the_extension(tmp_path):
    rgba = np.zeros((16, 16, 4), np.uint8)
    rgba[..., 0] = 200
    rgba[..., 3] = 255
    rgba[:8, :8] = (255, 255, 255, 0)  # transparent white: JPEG flattens it onto the background
    output.write_image(tmp_path / "x.png", rgba)
    with Image.open(tmp_path / "x.png") as im:
        assert im.format == "PNG" and im.mode == "RGBA" and np.array_equal(np.asarray(im), rgba)
    output.write_image(tmp_path / "x.JPG", rgba)
    with Image.open(tmp_path / "x.JPG") as im:
        assert im.format == "JPEG" and im.mode == "RGB"
        a = np.asarray(im).astype(int)
    assert a[2, 2].max() < 40 and abs(a[12, 12, 0] - 200) < 8  # onto black; the opaque pixels keep their colour
    output.write_image(tmp_path / "w.jpeg", rgba, background=(1.0, 1.0, 1.0))
    with Image.open(tmp_path / "w.jpeg") as im:
        assert np.asarray(im)[2, 2].min() > 215
    hdr = np.random.default_rng(0).random((4, 6, 4)).astype(np.float32) * 100
    output.write_image(tmp_path / "x.hdr", hdr)
    back = read_hdr(tmp_path / "x.hdr")
    ref = hdr[..., :3]
    assert back.shape == (4, 6, 3) and np.all(np.abs(back - ref) <= 0.01 * ref.max(axis=2, keepdims=True))  # RGBE: one exponent per pixel
    output.write_image(tmp_path / "x.npy", hdr)
    assert np.array_equal(np.load(tmp_path / "x.npy"), hdr)
    with pytest.raises(OutputError, match="linear radiance"):
        output.write_image(tmp_path / "y.hdr", rgba)  # an 8-bit display image is not radiance
    with pytest.raises(OutputError, match="supported"):
        output.write_image(tmp_path / "y.exr", hdr)
    assert not (tmp_path / "y.hdr").exists()


@pytest.mark.parametrize("argv,fragment", [
    (["view", "--frames", "1", "--screenshot", "{d}/shot.txt"], "--screenshot {d}/shot.txt: extension '.txt'; supported: .png (PNG)"),
    (["view", "--screenshot", "{d}/afile"], "--screenshot {d}/afile: without --frames this is the folder"),
    (["bench", "--quick", "--json", "{d}/r.txt"], "--json {d}/r.txt: extension '.txt'; supported: .json (JSON)"),
    (["bench", "--quick", "--plot", "{d}/p.gif"], "--plot {d}/p.gif: extension '.gif'; supported: .png (PNG), .svg (SVG), .pdf (PDF)"),
    (["bench", "{d}/s.toml", "--quick", "--json", "{d}/s.toml"], "--json {d}/s.toml: extension '.toml'"),
    (["stress", "--cases", "1", "--json", "{d}"], "--json {d}: is a directory"),
    (["validate", "--json", "{d}/afile/v.json"], "cannot create the folder: {d}/afile is a file"),
])
def test_every_command_checks_its_outputs_before_any_work(tmp_path, capsys, argv, fragment):
    (tmp_path / "afile").write_text("x")
    (tmp_path / "s.toml").write_text("")
    d = str(tmp_path)
    rc = main([a.format(d=d) for a in argv])  # each would take seconds to minutes (or a display) before failing to write
    err = capsys.readouterr().err
    assert rc == 2 and err.count("error:") == 1 and fragment.format(d=d) in err, err
