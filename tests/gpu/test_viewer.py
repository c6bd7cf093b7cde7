"""The windowed viewer under Xvfb: screenshot equals `render`, resizes do not leak, headless runs explain.

Each windowed check runs in a subprocess against an ``Xvfb`` this module
starts (``-displayfd`` lets the server pick a free display number) and stops
by its own process handle; without Xvfb or an adapter they skip. The scene is
small and has no environment (no IBL precompute), so a run takes ~3 s.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
import wgpu
from fixtures.animated_gltf import hinge_file
from fixtures.groups import skip

from wgpu_cars.app.cli import main
from wgpu_cars.gpu import textures as T
from wgpu_cars.gpu.present import Presenter, SurfaceChoice
from wgpu_cars.settings import RenderSettings

ROOT = Path(__file__).resolve().parents[2]

SCENE = """\
name = "viewer-test"
environment = false
ambient = [0.05, 0.05, 0.05]
[[lights]]
type = "directional"
direction = [-0.4, -1, -0.3]
intensity = 3
cast_shadows = true
[[models]]
builtin = "plane"
scale = 6
[[models]]
builtin = "sphere"
position = [0, 1, 0]
[[models]]
builtin = "traffic_cone"
instances = [[2, 0, 0], [-2, 0, 1], [1, 0, -2]]
"""


@pytest.fixture(scope="module")
def xvfb(gpu):
    exe = shutil.which("Xvfb")
    if exe is None:
        skip("xvfb", "Xvfb is not installed")
    r, w = os.pipe()
    proc = subprocess.Popen([exe, "-displayfd", str(w), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
                            pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    try:
        with os.fdopen(r) as f:  # Xvfb writes the display number once it accepts connections
            number = f.readline().strip()
        if not number.isdigit():
            skip("xvfb", f"Xvfb did not start (exit code {proc.poll()})")
        yield f":{number}"
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("viewer") / "scene.toml"
    p.write_text(SCENE)
    return p


def _env(display: str | None) -> dict:
    env = dict(os.environ)
    env.pop("WAYLAND_DISPLAY", None)  # glfw would pick Wayland first
    env.pop("DISPLAY", None)
    if display:
        env["DISPLAY"] = display
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _run(args, display, timeout=120):
    p = subprocess.run([sys.executable, *args], cwd=ROOT, env=_env(display), capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, f"{' '.join(map(str, args))} failed ({p.returncode}):\n{p.stdout}\n{p.stderr}"
    return p


def _png(path):
    return iio.imread(path)[:, :, :3].astype(np.int16)


def test_screenshot_equals_render_and_hud_overlays_top_left(xvfb, scene_file, tmp_path):
    size = "256x144"
    ref, shot, hud_shot = tmp_path / "render.png", tmp_path / "view.png", tmp_path / "hud.png"
    _run(["-m", "wgpu_cars", "render", str(scene_file), "--size", size, "-o", str(ref), "--no-cache"], None)
    out = _run(["-m", "wgpu_cars", "view", str(scene_file), "--size", size, "--frames", "30", "--screenshot", str(shot),
                "--no-hud", "--no-cache"], xvfb).stdout
    assert "from the window" in out, out  # read back from the swapchain: the present blit is under test too
    assert "30 frames at 256x144" in out, out
    a, b = _png(ref), _png(shot)
    assert a.shape == b.shape == (144, 256, 3)
    diff = np.abs(a - b)
    # same camera, same settings, same machine: the blit copies bytes (no second sRGB encode)
    assert diff.mean() < 0.25 and diff.max() <= 2, (diff.mean(), diff.max())
    assert a.std() > 10  # not a blank frame

    _run(["-m", "wgpu_cars", "view", str(scene_file), "--size", size, "--frames", "10", "--screenshot", str(hud_shot),
          "--no-cache"], xvfb)
    h = _png(hud_shot)
    changed = np.abs(h - a).max(axis=2) > 8
    ys, xs = np.nonzero(changed)
    assert changed.sum() > 500  # the HUD is there ...
    assert ys.min() >= 8 and xs.min() >= 8  # ... starting at its (8, 8) corner
    assert not changed[:8, :].any() and not changed[:, :8].any()


def test_an_animation_paused_at_a_time_shows_what_render_at_that_time_writes(xvfb, tmp_path):
    # (that pose differs from the rest pose by far more than 2 levels: tests/gpu/test_animation_render.py)
    model = hinge_file(tmp_path)
    size = "128x72"
    ref, shot = tmp_path / "render.png", tmp_path / "view.png"
    quick = ["--size", size, "--no-cache", "--set", "ibl.enabled=false", "--set", "ssao.enabled=false", "--set", "environment.cube_size=32"]
    _run(["-m", "wgpu_cars", "render", str(model), "--time", "1.5", "--animation", "open", "-o", str(ref), *quick], None)
    _run(["-m", "wgpu_cars", "view", str(model), "--time", "1.5", "--animation", "open", "--frames", "4", "--screenshot", str(shot),
          "--no-hud", *quick], xvfb)
    assert np.abs(_png(ref) - _png(shot)).max() <= 2


def test_view_takes_the_camera_options_as_render_does(xvfb, scene_file, tmp_path):
    size, cam = "96x54", ["--orbit", "-60,35,9", "--look-at", "0,0.5,0", "--fov", "30"]
    ref, shot = tmp_path / "render.png", tmp_path / "view.png"
    _run(["-m", "wgpu_cars", "render", str(scene_file), "--size", size, "-o", str(ref), "--no-cache", *cam], None)
    _run(["-m", "wgpu_cars", "view", str(scene_file), "--size", size, "--frames", "3", "--screenshot", str(shot), "--no-hud",
          "--no-cache", *cam], xvfb)
    a, b = _png(ref), _png(shot)
    assert np.abs(a - b).max() <= 2  # the same camera in the window
    p = subprocess.run([sys.executable, "-m", "wgpu_cars", "view", str(scene_file), "--orbit", "10"], cwd=ROOT, env=_env(xvfb),
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stderr.strip().splitlines() == [
        "error: --orbit 10: expected AZIMUTH,ELEVATION[,DISTANCE] (degrees, degrees, world units)"]


RESIZE_SCRIPT = textwrap.dedent("""
    import json, sys
    import wgpu
    from wgpu_cars.renderer import Renderer
    from wgpu_cars.scene import load_scene
    from wgpu_cars.app.viewer import Viewer

    scene = load_scene(sys.argv[1])
    renderer = Renderer((160, 90), cache_dir=False)
    v = Viewer(scene, renderer, size=(160, 90), hud_on=True, vsync=False, fastest=True)
    sizes = [(160 + 8 * (i % 10), 90 + 6 * ((i * 3) % 10)) for i in range(50)]  # 5 cycles of 10 sizes
    log, skipped = [], []

    def step(viewer):
        i = viewer.frames - 1
        counts = wgpu.diagnostics.object_counts.get_dict()
        log.append({"size": list(renderer.size), "pool": renderer.pool.count,
                    "textures": counts["Texture"]["count"], "views": counts.get("TextureView", {}).get("count", 0),
                    "mem": counts["total"]["resource_mem"]})
        if i == 1:  # real glfw input through rendercanvas: key 3 (SSAO off), one wheel notch up (zoom in)
            import glfw
            win = viewer.canvas._window
            viewer.canvas._on_key(win, glfw.KEY_3, 0, glfw.PRESS, 0)
            viewer.canvas._on_key(win, glfw.KEY_3, 0, glfw.RELEASE, 0)
            viewer.canvas._on_scroll(win, 0.0, 1.0)
        if i == 3:  # a 0-sized (minimised) window: the frame is skipped, nothing is resized
            viewer.canvas.get_physical_size = lambda: (0, 0)
            skipped.append([viewer.frame(), list(renderer.size)])
            del viewer.canvas.get_physical_size
        if 5 <= i < 55:
            viewer.canvas.set_logical_size(*sizes[i - 5])

    v.on_frame = step
    d0 = v.controls.orbit.distance
    v.run(frames=60)
    typed = {"live": v.controls.live, "zoom": v.controls.orbit.distance / d0,
             "ssao_ran": renderer.last_stats["passes"]["ssao"]["ran"]}
    print(json.dumps({"log": log, "skipped": skipped, "sizes": sizes, "input": typed}))
""")


def test_fifty_resizes_keep_texture_count_and_memory_stable(xvfb, scene_file, tmp_path):
    script = tmp_path / "resize.py"
    script.write_text(RESIZE_SCRIPT)
    res = json.loads(_run([str(script), str(scene_file)], xvfb).stdout.strip().splitlines()[-1])
    log, sizes = res["log"], [list(s) for s in res["sizes"]]
    assert res["skipped"] == [[False, [160, 90]]]
    seen = [e["size"] for e in log]
    assert all(s in seen for s in sizes[:10])  # every size of the cycle was rendered
    assert seen[-1] == sizes[-1]
    # the same window size in cycle 2 and cycle 5 costs exactly the same: nothing accumulates
    by_size: dict = {}
    for e in log[20:]:
        by_size.setdefault(tuple(e["size"]), []).append(e)
    repeated = {k: v for k, v in by_size.items() if len(v) >= 3}
    assert len(repeated) >= 8
    for k, entries in repeated.items():
        assert len({(e["textures"], e["views"], e["pool"], e["mem"]) for e in entries}) == 1, (k, entries)
    # SSAO goes off at frame 2; the pool keeps its targets until the first resize (frame 7) clears it
    after_toggle = log[8:]
    assert len({e["textures"] for e in after_toggle}) == 1  # live textures: constant across all 50 resizes
    assert len({e["pool"] for e in after_toggle}) == 1
    # glfw key and wheel callbacks arrive as rendercanvas events and reach the controls and the renderer
    assert res["input"]["live"] == {"ssao.enabled": False} and res["input"]["ssao_ran"] is False
    assert res["input"]["zoom"] == pytest.approx(0.9)


TOGGLE_SCRIPT = textwrap.dedent("""
    import json, sys
    from wgpu_cars.app.controls import TOGGLES
    from wgpu_cars.renderer import Renderer
    from wgpu_cars.scene import load_scene
    from wgpu_cars.app.viewer import Viewer

    scene = load_scene(sys.argv[1])
    renderer = Renderer((96, 54), cache_dir=False)
    v = Viewer(scene, renderer, size=(96, 54), vsync=False, fastest=True)
    c = v.controls
    script = [("key", t.key) for t in TOGGLES for _ in c.values(t)]  # every value of every toggle, back to the start
    script += [("key", "v")] * len(c.debug_view_list())  # every debug view, back to the lit image
    script += [("zoom", 25), ("key", "f"), ("zoom", -25), ("log", "frozen"), ("key", "f"), ("log", "live")]
    out = {"notes": [], "passes": set(), "frozen": None, "live": None}

    def step(viewer):
        i = viewer.frames - 1
        if viewer._note:
            out["notes"].append(viewer._note)
        out["passes"] |= {k for k, p in renderer.last_stats["passes"].items() if p["ran"]}
        if i < len(script):
            kind, arg = script[i]
            if kind == "key":
                c.key(arg)
            elif kind == "zoom":
                c.orbit.zoom(arg)
            else:
                out[arg] = renderer.last_stats["culling"]

    v.on_frame = step
    v.run(frames=len(script) + 1)
    out["passes"] = sorted(out["passes"])
    out["frames"], out["expected"], out["toggles"] = v.frames, len(script) + 1, c.live
    print(json.dumps(out))
""")


def test_every_toggle_and_debug_view_renders_in_the_window(xvfb, scene_file, tmp_path):
    script = tmp_path / "toggles.py"
    script.write_text(TOGGLE_SCRIPT)
    res = json.loads(_run([str(script), str(scene_file)], xvfb).stdout.strip().splitlines()[-1])
    assert res["frames"] == res["expected"]
    # a full cycle of each toggle returns every setting to its start value
    assert RenderSettings().with_overrides(res["toggles"]) == RenderSettings()
    # the toggles reached the renderer: passes that only some values run did run
    assert {"post_filter", "debug_view", "bloom", "ssao"} <= set(res["passes"])
    # views this scene cannot feed (it has no environment) are reported, not fatal
    assert any("irradiance unavailable" in n for n in res["notes"])
    # culling frozen at a close-up, then zoomed out: what left the frozen frustum is culled although on screen
    assert res["frozen"]["instances_culled"] > 0
    assert res["live"]["instances_culled"] < res["frozen"]["instances_culled"]


def test_view_without_display_points_to_render(gpu, monkeypatch, capsys):
    if not sys.platform.startswith("linux"):
        pytest.skip("the DISPLAY check is for Linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "--frames", "1"]) == 2
    err = capsys.readouterr().err
    assert "DISPLAY" in err and "wgpu-cars render" in err and "xvfb-run" in err


def test_view_with_unreachable_display_does_not_abort(gpu, tmp_path):
    if importlib.util.find_spec("glfw") is None:
        skip("window", "glfw is not installed")
    # a display number nobody serves: glfw.init() fails, and the command says so instead of aborting in glfw
    p = subprocess.run([sys.executable, "-m", "wgpu_cars", "view", "--frames", "1"], cwd=ROOT, env=_env(":4093"),
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert "cannot open a window" in p.stderr and "wgpu-cars render" in p.stderr


def test_present_blit_variants_compile(gpu):
    for prog in Presenter.variants():
        assert prog.pipeline(gpu.device) is not None


@pytest.mark.parametrize("fmt,decode", [("bgra8unorm", False), ("rgba8unorm", False), ("bgra8unorm-srgb", True), ("rgba8unorm-srgb", True)])
def test_blit_copies_display_values_and_composites_the_hud(gpu, fmt, decode):
    """Offscreen: every byte survives the blit on straight and sRGB targets; the HUD is 'over', premultiplied."""
    rng = np.random.default_rng(3)
    frame = rng.integers(0, 256, (24, 40, 4), dtype=np.uint8)
    frame[..., 3] = 255
    frame[0, :16, :3] = np.arange(0, 256, 16, dtype=np.uint8)[:, None]  # dark values, where an sRGB round trip is most fragile
    src = T.upload(gpu.device, frame, "rgba8unorm", mips=False)
    target = T.create(gpu.device, (40, 24), fmt, wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC)
    p = Presenter(gpu.device, SurfaceChoice(fmt, decode, True))
    hud_img = np.zeros((4, 6, 4), np.uint8)
    hud_img[..., 3] = 128  # half-transparent black
    hud_img[1, 1] = (255, 255, 255, 255)  # one opaque white texel
    p.hud_pos = (10, 12)
    p.set_hud(hud_img)
    p.draw(src, target)
    got = p.read(target).astype(int)
    want = frame.astype(int)
    box = (slice(12, 16), slice(10, 16))
    want[box][..., :3] = np.rint(want[box][..., :3] * (1 - 128 / 255)).astype(int)
    want[13, 11, :3] = 255
    tol = 1 if decode else 0  # float decode and re-encode may round a step off; a straight copy may not
    assert np.abs(got - want).max() <= tol, np.argwhere(np.abs(got - want) > tol)[:5]
    # a frame of another size (one frame during a resize) is scaled, not read out of bounds
    half = np.ascontiguousarray(frame[::2, ::2])
    p.set_hud(None)
    p.draw(T.upload(gpu.device, half, "rgba8unorm", mips=False), target)
    nearest = np.repeat(np.repeat(half, 2, axis=0), 2, axis=1).astype(int)
    assert np.abs(p.read(target).astype(int) - nearest).max() <= tol
