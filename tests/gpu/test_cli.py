"""The command line: renders, writes stats, and rejects bad input with a clear message (exit 2)."""

import json

import pytest

from wgpu_cars.app.cli import main


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_render_writes_png_and_stats(tmp_path, capsys, gpu):
    png, stats = tmp_path / "x.png", tmp_path / "s.json"
    rc, out, err = run(capsys, "render", "--size", "64x36", "--no-cache", "-o", str(png), "--stats", str(stats),
                       "--set", "ssao.enabled=false")
    assert rc == 0 and png.is_file()
    s = json.loads(stats.read_text())
    assert s["passes"]["ssao"] == {"ran": False, "reason": "ssao.enabled=false"}
    assert s["passes"]["gbuffer"]["ran"] and s["passes"]["gbuffer"]["ms"] >= 0
    assert {"draws", "instances_drawn", "instances_culled", "triangles_submitted"} <= set(s["culling"])


@pytest.mark.parametrize("argv,fragment", [
    (["render", "nope.obj"], "nope.obj: file not found"),
    (["render", "--set", "ssao.smaples=8"], "unknown setting 'ssao.smaples'"),
    (["render", "--set", "bloom.mode=huge"], "bloom.mode: 'huge' is not one of off, gaussian, mips"),
    (["render", "--debug-view", "colour"], "unknown debug view 'colour'"),
])
def test_bad_input_is_a_clear_error(tmp_path, capsys, argv, fragment, gpu):
    rc, out, err = run(capsys, *argv, "--size", "32x18", "-o", str(tmp_path / "o.png"))
    assert rc == 2
    assert fragment in err and "Traceback" not in err


def test_malformed_obj_names_file_and_line(tmp_path, capsys, gpu):
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    rc, out, err = run(capsys, "render", str(bad), "--size", "32x18", "-o", str(tmp_path / "o.png"))
    assert rc == 2 and f"{bad}:4:" in err and "out of range" in err


def test_bad_size_is_rejected_by_the_parser(capsys):
    with pytest.raises(SystemExit):
        main(["render", "--size", "big"])
    assert "size must look like 1280x720" in capsys.readouterr().err


def test_info_and_settings(capsys, gpu):
    rc, out, _ = run(capsys, "info")
    assert rc == 0 and "adapter:" in out
    rc, out, _ = run(capsys, "settings")
    assert rc == 0 and "ssao.samples" in out and "preset" in out


def test_set_beats_the_scene_file_even_at_the_default_value(tmp_path, capsys, gpu):
    # issue repro: a scene's [settings] ssao.samples = 32 and --set ssao.samples=16 (the default) rendered 32
    scene = tmp_path / "s.toml"
    scene.write_text('[[models]]\nbuiltin = "cube"\n\n[settings]\n"ssao.samples" = 32\n"tonemap.operator" = "agx"\n')
    stats = tmp_path / "s.json"
    rc, out, err = run(capsys, "render", str(scene), "--size", "32x18", "--no-cache", "-o", str(tmp_path / "o.png"),
                       "--set", "ssao.samples=16", "--stats", str(stats))
    assert rc == 0, err
    s = json.loads(stats.read_text())
    assert s["settings"]["ssao.samples"] == 16 and s["settings_source"]["ssao.samples"] == "user"
    assert s["settings"]["tonemap.operator"] == "agx" and s["settings_source"]["tonemap.operator"] == "scene"
