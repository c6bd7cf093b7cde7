"""The viewer's input logic without a window: camera maths, key bindings, cycling order, HUD text.

Events are the dicts rendercanvas emits (``key_down`` with ``key`` and
``modifiers``, ``pointer_*`` with ``x``/``y``/``button``, ``wheel`` with ``dy``).
Also the window-free helpers of the viewer: surface format choice, the HUD
raster, the display check.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
import wgpu

from wgpu_cars.app import controls as C
from wgpu_cars.app import hud
from wgpu_cars.app.controls import TOGGLES, Controls, OrbitCamera, setting_values
from wgpu_cars.app.viewer import display_problem
from wgpu_cars.gpu.present import choose_surface
from wgpu_cars.presets import PRESETS
from wgpu_cars.renderer import debug_view_names
from wgpu_cars.scene.builtin import cars_scene
from wgpu_cars.scene.camera import Camera
from wgpu_cars.settings import RenderSettings, resolve, user_layer

START = Camera(position=(6.0, 3.0, 8.0), target=(0.0, 0.5, 0.0), fov_y=45.0, near=0.1, far=300.0)
RADIUS = 4.0


def make(spec=None, overrides=None):
    ov = {} if overrides is None else overrides
    ctl = Controls(OrbitCamera(START, (0.0, 0.5, 0.0), RADIUS), lambda: RenderSettings().with_overrides(ov), ov, spec=spec)
    ctl.viewport = (320.0, 180.0)
    return ctl


def key(ctl, k, shift=False):
    mods = ("Shift",) if shift else ()
    ctl.handle({"event_type": "key_down", "key": k, "modifiers": mods})
    ctl.handle({"event_type": "key_up", "key": k, "modifiers": mods})


def drag(ctl, button, dx, dy, x0=100.0, y0=80.0):
    ctl.handle({"event_type": "pointer_down", "x": x0, "y": y0, "button": button, "modifiers": ()})
    ctl.handle({"event_type": "pointer_move", "x": x0 + dx / 2, "y": y0 + dy / 2, "button": 0, "modifiers": ()})
    ctl.handle({"event_type": "pointer_move", "x": x0 + dx, "y": y0 + dy, "button": 0, "modifiers": ()})
    ctl.handle({"event_type": "pointer_up", "x": x0 + dx, "y": y0 + dy, "button": button, "modifiers": ()})


def v(c):
    return np.asarray(c, dtype=np.float64)


# -- camera ------------------------------------------------------------------------


def test_start_camera_is_reproduced():
    cam = OrbitCamera(START, (0.0, 0.5, 0.0), RADIUS).camera()
    assert np.allclose(cam.position, START.position, atol=1e-12)
    assert np.allclose(cam.target, START.target, atol=1e-12)
    assert (cam.fov_y, cam.near, cam.far) == (START.fov_y, START.near, START.far)


def test_frame_camera_planes_are_kept():
    scene = cars_scene()
    start = scene.frame_camera()
    lo, hi = scene.bounds()
    cam = OrbitCamera(start, (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2).camera()
    assert np.allclose(cam.position, start.position, rtol=1e-12)
    assert cam.near == pytest.approx(start.near, rel=1e-9) and cam.far == pytest.approx(start.far, rel=1e-9)


def test_orbit_keeps_pivot_and_distance_and_clamps_elevation():
    o = OrbitCamera(START, (0.0, 0.5, 0.0), RADIUS)
    d0 = o.distance
    o.orbit(0.7, 0.3)
    cam = o.camera()
    assert np.allclose(cam.target, START.target)
    assert np.linalg.norm(v(cam.position) - v(cam.target)) == pytest.approx(d0, rel=1e-12)
    o.orbit(0.0, 100.0)  # far past the pole
    assert o.elevation() == pytest.approx(C.MAX_ELEVATION, abs=1e-9)
    o.orbit(0.0, -100.0)
    assert o.elevation() == pytest.approx(-C.MAX_ELEVATION, abs=1e-9)
    cam = o.camera()
    assert np.all(np.isfinite(cam.view())) and np.all(np.isfinite(cam.projection(16 / 9)))


def test_yaw_turns_about_world_up_without_roll():
    o = OrbitCamera(START, (0.0, 0.5, 0.0), RADIUS)
    e0 = o.elevation()
    for _ in range(7):
        o.orbit(0.9, 0.0)
    assert o.elevation() == pytest.approx(e0, abs=1e-12)
    assert abs(float(o.right.y)) < 1e-12  # the camera's right stays horizontal: no roll
    o.orbit(2 * math.pi - 7 * 0.9, 0.0)  # a full turn in total
    assert np.allclose(o.camera().position, START.position, atol=1e-9)


def test_look_keeps_the_eye():
    o = OrbitCamera(START, (0.0, 0.5, 0.0), RADIUS)
    eye = v(o.camera().position)
    o.look(-0.4, 0.2)
    cam = o.camera()
    assert np.allclose(cam.position, eye, atol=1e-12)
    assert not np.allclose(cam.target, START.target)


def test_pan_moves_eye_and_pivot_in_the_view_plane():
    o = OrbitCamera(START, (0.0, 0.5, 0.0), RADIUS)
    before = o.camera()
    f = before.forward()
    o.pan(0.0, 180.0, 180.0)  # one viewport height down: the camera rises by the visible height at the pivot
    after = o.camera()
    de, dt = v(after.position) - v(before.position), v(after.target) - v(before.target)
    assert np.allclose(de, dt, atol=1e-12)
    assert abs(float(np.dot(de, f))) < 1e-9
    assert np.linalg.norm(de) == pytest.approx(2 * o.distance * math.tan(math.radians(45.0) / 2), rel=1e-9)
    assert de[1] > 0


def test_zoom_is_multiplicative_and_bounded():
    o = OrbitCamera(START, (0.0, 0.5, 0.0), RADIUS)
    d0 = o.distance
    o.zoom(2)
    assert o.distance == pytest.approx(d0 * C.ZOOM_PER_NOTCH ** 2)
    o.zoom(1e6)
    assert o.distance == pytest.approx(RADIUS * 1e-3)
    o.zoom(-1e6)
    assert o.distance == pytest.approx(RADIUS * 1e3)
    cam = o.camera()
    assert 0 < cam.near < cam.far and math.isfinite(cam.far)
    dc = np.linalg.norm(v(cam.position) - v((0.0, 0.5, 0.0)))
    assert cam.far >= dc + RADIUS  # the far plane follows the camera out, the scene stays inside


def test_degenerate_start_camera():
    o = OrbitCamera(Camera(position=(0.0, 5.0, 0.0), target=(0.0, 0.0, 0.0)), (0, 0, 0), 1.0)  # straight down
    assert o.elevation() == pytest.approx(-C.MAX_ELEVATION, abs=1e-9)
    assert np.all(np.isfinite(o.camera().view()))


# -- events ------------------------------------------------------------------------


def test_left_drag_orbits_with_the_scene_following_the_cursor():
    ctl = make()
    ref = OrbitCamera(START, (0.0, 0.5, 0.0), RADIUS)
    drag(ctl, 1, 40.0, -20.0)
    ref.orbit(-40.0 * C.ROTATE_PER_PIXEL, 20.0 * C.ROTATE_PER_PIXEL)
    assert np.allclose(ctl.orbit.camera().position, ref.camera().position, atol=1e-12)
    # in fly mode (Tab) the same drag turns the view about the eye
    eye = v(ctl.orbit.camera().position)
    key(ctl, "Tab")
    assert ctl.fly
    drag(ctl, 1, 30.0, 10.0)
    assert np.allclose(ctl.orbit.camera().position, eye, atol=1e-12)


def test_right_drag_pans_and_wheel_zooms():
    ctl = make()
    t0 = v(ctl.orbit.camera().target)
    drag(ctl, 2, 50.0, 0.0)
    assert np.linalg.norm(v(ctl.orbit.camera().target) - t0) > 0.1
    d0 = ctl.orbit.distance
    ctl.handle({"event_type": "wheel", "dx": 0.0, "dy": -100.0, "x": 0, "y": 0, "modifiers": ()})  # one notch up: closer
    assert ctl.orbit.distance == pytest.approx(d0 * C.ZOOM_PER_NOTCH)
    ctl.handle({"event_type": "resize", "width": 640, "height": 360, "pixel_ratio": 1.0})
    assert ctl.viewport == (640.0, 360.0)


def test_wasd_flies_while_held():
    ctl = make()
    f = ctl.orbit.camera().forward()
    p0 = v(ctl.orbit.camera().position)
    ctl.handle({"event_type": "key_down", "key": "w", "modifiers": ()})
    ctl.update(0.1)
    p1 = v(ctl.orbit.camera().position)
    assert np.allclose(p1 - p0, f * C.FLY_SPEED * RADIUS * 0.1, atol=1e-12)
    ctl.handle({"event_type": "key_down", "key": "Shift", "modifiers": ("Shift",)})
    ctl.update(0.1)
    p2 = v(ctl.orbit.camera().position)
    assert np.linalg.norm(p2 - p1) == pytest.approx(C.FAST_FACTOR * np.linalg.norm(p1 - p0))
    ctl.handle({"event_type": "key_up", "key": "W", "modifiers": ("Shift",)})  # released with Shift down: still "w"
    ctl.update(0.1)
    assert np.allclose(ctl.orbit.camera().position, p2)
    ctl.handle({"event_type": "key_down", "key": "d", "modifiers": ()})
    ctl.handle({"event_type": "key_down", "key": "e", "modifiers": ()})
    ctl.update(10.0)  # a stalled frame moves at most 0.25 s worth
    step = v(ctl.orbit.camera().position) - p2
    assert np.linalg.norm(step) == pytest.approx(C.FLY_SPEED * RADIUS * 0.25 * math.sqrt(2))
    assert step[1] > 0


def test_reset_restores_the_start_camera():
    ctl = make()
    drag(ctl, 1, 80.0, 30.0)
    key(ctl, "r")
    assert np.allclose(ctl.orbit.camera().position, START.position, atol=1e-12)


# -- toggles ---------------------------------------------------------------------------


def test_toggle_keys_cycle_spec_values_in_order():
    ctl = make()
    spec = RenderSettings.spec()
    for t in TOGGLES:
        vals = setting_values(t.setting, spec)
        assert vals, t.setting
        start = RenderSettings().get(t.setting)
        seen = []
        for _ in vals:
            key(ctl, t.key)
            seen.append(ctl.live[t.setting])
            RenderSettings().with_overrides(ctl.live)  # always a valid combination
        i = vals.index(start)
        assert seen == [vals[(i + k) % len(vals)] for k in range(1, len(vals) + 1)], t.setting
        assert seen[-1] == start  # a full cycle comes back
    assert setting_values("ssao.enabled", spec) == (False, True)
    assert setting_values("lighting.model", spec) == tuple(spec["lighting.model"][2]["choices"])
    assert setting_values("ssao.samples", spec) is None


def test_shift_cycles_backwards():
    ctl = make()
    vals = setting_values("tonemap.operator", RenderSettings.spec())
    start = vals.index("aces")
    key(ctl, "5", shift=True)
    assert ctl.live["tonemap.operator"] == vals[start - 1]
    key(ctl, "5")
    assert ctl.live["tonemap.operator"] == "aces"


def test_each_toggle_is_on_the_hud():
    ctl = make()
    key(ctl, "1")
    key(ctl, "3")
    key(ctl, "7")
    text = "\n".join(ctl.hud_lines({}, 20.0, width=400))
    assert "[1] lighting blinn_phong" in text
    assert "[3] ssao off" in text
    assert "[7] face culling front" in text
    assert "[2] shadow filter poisson" in text and "[4] bloom mips" in text and "[5] tonemap aces" in text
    assert "[6] post none" in text and "[8] preset none" in text
    assert "culling.face = front" in text  # the last action


def test_preset_key_reads_the_spec_or_is_inert():
    spec = RenderSettings.spec()
    if "preset" in spec:
        ctl = make()
        vals = setting_values("preset", spec)
        for expected in vals[1:] + vals[:1]:
            key(ctl, "8")
            assert ctl.live["preset"] == expected
    # a build without the setting: the key changes nothing and the HUD says why
    no_preset = {k: val for k, val in spec.items() if k != "preset"}
    ov = {}
    ctl = Controls(OrbitCamera(START), lambda: RenderSettings(), ov, spec=no_preset)
    key(ctl, "8")
    assert ov == {}
    assert "no 'preset' setting" in ctl.message
    assert "[8] preset: n/a (no 'preset' setting)" in "\n".join(ctl.hud_lines({}, None, width=500))


def test_preset_from_the_command_line_does_not_pin_its_values():
    # `--set preset=low --set lighting.model=blinn_phong` is the user layer; the toggles are the live layer above it
    user = user_layer(["preset=low", "lighting.model=blinn_phong"])
    live: dict = {}
    ctl = Controls(OrbitCamera(START), lambda: resolve(None, user, live).settings, live)
    start = ctl._settings()
    assert start.preset == "low" and start.render_scale == PRESETS["low"]["render_scale"]
    key(ctl, "8")
    assert live == {"preset": "medium"}
    got = resolve(None, user, live).settings.to_dict()
    want = RenderSettings().with_overrides({"preset": "medium", "lighting.model": "blinn_phong"}).to_dict()
    assert got == want  # medium's values everywhere, the explicit lighting choice kept
    ctl.undo()
    assert resolve(None, user, live).settings.to_dict() == start.to_dict()


def test_undo_restores_the_previous_override():
    ov = {"lighting.model": "blinn_phong"}
    ctl = make(overrides=ov)
    key(ctl, "1")
    assert ov["lighting.model"] == "pbr"
    assert ctl.undo() == "lighting.model"
    assert ov == {"lighting.model": "blinn_phong"}
    key(ctl, "2")
    ctl.undo()
    assert "shadows.filter" not in ov
    assert ctl.undo() is None


def test_debug_view_cycles_through_every_view_and_back():
    ctl = make()
    names = debug_view_names(RenderSettings())
    seen = []
    for _ in range(len(names) + 1):
        key(ctl, "v")
        seen.append(ctl.debug_view)
    assert seen == names + [None]
    key(ctl, "V", shift=True)  # what glfw sends for Shift+V
    assert ctl.debug_view == names[-1]
    assert f"[v] debug {names[-1]}" in "\n".join(ctl.hud_lines({}, None, width=1000))


def test_freeze_locks_a_copy_of_the_camera():
    ctl = make()
    key(ctl, "f")
    frozen = ctl.cull_camera
    assert frozen is not None and np.allclose(frozen.position, START.position)
    drag(ctl, 1, 100.0, 0.0)
    ctl.handle({"event_type": "key_down", "key": "s", "modifiers": ()})
    ctl.update(0.2)
    assert ctl.cull_camera is frozen and np.allclose(frozen.position, START.position)  # not moved with the view
    assert "cull FROZEN" in "\n".join(ctl.hud_lines({}, None, width=1000))
    key(ctl, "f")
    assert ctl.cull_camera is None


def test_action_keys():
    ctl = make()
    key(ctl, "p")
    assert ctl.screenshot_requested
    key(ctl, "Escape")
    assert ctl.quit_requested
    assert [ctl.hud_level] + [(key(ctl, "h"), ctl.hud_level)[1] for _ in range(3)] == [2, 1, 0, 2]


def test_every_documented_key_does_something():
    for entry in C.KEYS:
        for k in entry.split():
            ctl = make()
            before = (dict(ctl.live), ctl.debug_view, ctl.cull_camera, ctl.hud_level, ctl.fly, ctl.screenshot_requested,
                      ctl.quit_requested, ctl.message, tuple(ctl.orbit.camera().position))
            ctl.handle({"event_type": "key_down", "key": k, "modifiers": ()})
            ctl.update(0.1)
            after = (dict(ctl.live), ctl.debug_view, ctl.cull_camera, ctl.hud_level, ctl.fly, ctl.screenshot_requested,
                     ctl.quit_requested, ctl.message, tuple(ctl.orbit.camera().position))
            assert before != after, k


# -- HUD text -------------------------------------------------------------------------------

STATS = {
    "timing": "gpu-timestamps",
    "frame_gpu_ms": 12.25,
    "passes": {"gbuffer": {"ran": True, "ms": 3.5}, "lighting": {"ran": True, "ms": 4.25},
               "bloom": {"ran": False, "reason": "bloom.mode=off"}, "ssao": {"ran": True, "ms": float("nan")}},
    "culling": {"draws": 7, "instances_drawn": 40, "instances_culled": 10, "triangles_submitted": 1000},
}


def test_hud_reports_frame_passes_draws_and_culling():
    ctl = make()
    lines = ctl.hud_lines(STATS, 25.0, width=300)
    text = "\n".join(lines)
    assert lines[0].startswith("25.0 ms (40.0 fps)")
    assert "GPU 12.2 ms" in text and "draws 7" in text and "instances culled 10/50" in text
    assert "gbuffer 3.5" in text and "lighting 4.2" in text and "GPU timestamps" in text
    assert "bloom" not in text.split("[1]")[0]  # a culled pass has no time
    assert "nan" not in text
    key(ctl, "h")
    assert ctl.hud_lines(STATS, 25.0, width=300) == [ctl.summary(STATS, 25.0)]
    key(ctl, "h")
    assert ctl.hud_lines(STATS, 25.0) == []
    assert ctl.summary({}, None) == "-- ms  draws 0  instances culled 0/0"


def test_hud_lines_wrap_to_the_width():
    ctl = make()
    for width in (40, 60, 120):
        lines = ctl.hud_lines(STATS, 16.7, width=width)
        assert all(len(ln) <= width for ln in lines[:-1]), lines  # the last line is the free-form message
        assert len(lines) > 3


# -- window-free helpers of the viewer ------------------------------------------------------


def test_surface_choice_prefers_a_straight_format():
    copy = int(wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC)
    c = choose_surface({"formats": ["bgra8unorm-srgb", "bgra8unorm"], "usages": copy})
    assert (c.format, c.decode, c.readable) == ("bgra8unorm", False, True)
    c = choose_surface({"formats": ["rgba8unorm-srgb"], "usages": int(wgpu.TextureUsage.RENDER_ATTACHMENT)})
    assert (c.format, c.decode, c.readable) == ("rgba8unorm-srgb", True, False)
    assert c.usage == wgpu.TextureUsage.RENDER_ATTACHMENT
    c = choose_surface({"formats": ["rgba16float"], "usages": copy})
    assert c.decode and not c.readable  # linear float: decoded, and its bytes are not display values
    with pytest.raises(RuntimeError):
        choose_surface({"formats": []})


def test_hud_raster_is_premultiplied_and_bounded():
    img = hud.render(["12.0 ms (83.3 fps)", "[1] lighting pbr"])
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 4
    assert np.all(img[:, :, :3] <= img[:, :, 3:4])  # premultiplied: colour never exceeds alpha
    assert img[:, :, 0].max() == 255 and img[:, :, 3].min() >= int(hud.BOX_ALPHA * 255) - 1
    assert hud.render(["x" * 500], max_width=100).shape[1] == 100
    assert hud.render([]) is None


def test_display_problem(monkeypatch):
    monkeypatch.setenv("DISPLAY", ":0")
    assert display_problem() is None
    monkeypatch.delenv("DISPLAY")
    monkeypatch.setenv("WAYLAND_DISPLAY", "wayland-0")
    assert display_problem() is None
    monkeypatch.delenv("WAYLAND_DISPLAY")
    if sys.platform.startswith("linux"):
        assert "DISPLAY" in display_problem()


# -- animation ----------------------------------------------------------------------------------


def animated(time=None, start=None):
    ctl = make()
    ctl.anim = C.AnimationClock([("open", 2.0), ("slide", 4.0)], start, time)
    return ctl


def test_animation_plays_wraps_pauses_and_steps():
    ctl = animated()
    assert ctl.anim.playing and ctl.anim.name == "open"
    ctl.update(0.25)
    ctl.update(0.25)
    assert ctl.anim.time == pytest.approx(0.5)
    ctl.update(5.0)
    assert ctl.anim.time == pytest.approx(0.75)  # a stalled frame moves it on by at most 0.25 s, like the fly keys
    ctl.anim.time = 0.5
    ctl.update(0.2)
    ctl.update(0.2)
    assert ctl.anim.time == pytest.approx(0.9)
    for _ in range(6):
        ctl.update(0.2)
    assert ctl.anim.time == pytest.approx(0.1)  # 2.1 s wraps around the 2 s animation
    key(ctl, "Space")
    ctl.update(0.2)
    assert not ctl.anim.playing and ctl.anim.time == pytest.approx(0.1)
    key(ctl, "]")
    assert ctl.anim.time == pytest.approx(0.1 + 1 / 30)
    key(ctl, "]", shift=True)
    assert ctl.anim.time == pytest.approx(1.1 + 1 / 30)
    key(ctl, "[")
    assert ctl.anim.time == pytest.approx(1.1)
    key(ctl, "]", shift=True)
    key(ctl, "]", shift=True)
    assert ctl.anim.time == 2.0  # a scrub stops at the end, it does not wrap
    key(ctl, "Home")
    assert ctl.anim.time == 0.0
    key(ctl, " ")  # rendercanvas names the space bar " "
    assert ctl.anim.playing


def test_next_animation_and_the_time_on_the_hud():
    ctl = animated(time=0.5)
    assert not ctl.anim.playing and ctl.anim.time == 0.5  # a start time holds that pose
    assert "t 0.50 s" in ctl.summary(STATS, 20.0)
    assert any("animation open (1/2) 0.50 / 2.00 s paused" in line for line in ctl.hud_lines(STATS, 20.0, width=400))
    key(ctl, "n")
    assert ctl.anim.name == "slide" and ctl.anim.time == 0.0
    key(ctl, "n", shift=True)
    assert ctl.anim.name == "open"
    assert C.AnimationClock([("a", 1.0), ("b", 3.0)], "b").index == 1 and C.AnimationClock([("a", 1.0), ("b", 3.0)], "1").index == 1
    plain = make()
    key(plain, "Space")
    assert plain.message == "no animation in this scene" and "t " not in plain.summary(STATS, 20.0)
