"""``wgpu-cars view``: the scene in a window (rendercanvas + glfw), with camera controls, live toggles and a HUD.

The window's wgpu context is configured with the renderer's device; each
frame the renderer draws offscreen (``Renderer.render_texture``) at the
window's physical size and the present blit (gpu/present.py) copies the
result, HUD on top, to the swapchain. Input handling, toggles and HUD text
live in :mod:`wgpu_cars.app.controls`, without a window, so they are unit-tested.

glfw aborts the process when it cannot reach a display server only once a
window is requested, so the command checks ``DISPLAY`` / ``WAYLAND_DISPLAY``
and ``glfw.init()`` first, and points at ``wgpu-cars render`` instead.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import wgpu

from .. import limits, output
from ..frame.graph import GraphError
from ..gpu import textures as T
from ..gpu.present import Presenter, choose_surface, surface_capabilities
from ..gpu.shaders import ShaderError
from ..settings import SettingsError
from . import hud
from .common import add_animation_options, add_render_options, apply_camera, camera_request, load, make_renderer
from .controls import AnimationClock, Controls, OrbitCamera, help_text

HEADLESS_HINT = ("`wgpu-cars render` writes the same image to a PNG without a window; "
                 "or run the viewer under a virtual X server: `xvfb-run -a wgpu-cars view ...`")
HUD_EVERY_S = 0.25  # the HUD's text changes this often, so it can be read


def display_problem() -> str | None:
    """Why no window can be opened here (None if one can be tried)."""
    if sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            return "no display: neither DISPLAY nor WAYLAND_DISPLAY is set (a headless machine or an SSH session without X forwarding)"
    return None


def init_glfw() -> str | None:
    """Import and initialise glfw; the reason it failed, or None."""
    try:
        import glfw  # noqa: PLC0415  optional: glfw (the window extra)
    except ImportError as exc:
        return f"the window backend is not installed ({exc}); install it with `pip install 'wgpu-cars[window]'` (glfw)"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ok = glfw.init()
    if not ok:
        why = "; ".join(str(w.message) for w in caught) or "glfw.init() failed"
        return f"cannot open a window: {why}"
    return None


class Viewer:
    """One window showing ``scene`` through ``renderer``; ``run()`` enters the event loop."""

    def __init__(self, scene, renderer, size=(1280, 720), hud_on: bool = True, vsync: bool = True, max_fps: float = 60.0,
                 fastest: bool = False, screenshot_dir: str | Path = "out", animation: str | None = None, time: float | None = None):
        from rendercanvas.glfw import RenderCanvas, loop  # noqa: PLC0415  optional: glfw (the window extra)

        self.scene = scene
        self.renderer = renderer
        self.device = renderer.device
        self.loop = loop
        self.canvas = RenderCanvas(size=tuple(size), title=f"wgpu-cars: {scene.name}",
                                   update_mode="fastest" if fastest else "continuous", max_fps=max_fps, vsync=vsync)
        self.context = self.canvas.get_context("wgpu")
        self.surface = choose_surface(surface_capabilities(self.context, renderer.gpu.adapter))
        self.context.configure(device=self.device, format=self.surface.format, usage=self.surface.usage)
        self.presenter = Presenter(self.device, self.surface)
        lo, hi = scene.bounds()
        center = (np.asarray(lo) + np.asarray(hi)) * 0.5
        radius = max(float(np.linalg.norm(np.asarray(hi) - np.asarray(lo))) * 0.5, 1e-3)
        start = scene.camera or scene.frame_camera()
        # toggles write into the live settings layer, handed to the renderer with each frame
        live: dict = {}
        clock = AnimationClock(scene.animations, animation, time)  # glTF animations: played, paused, scrubbed (controls.py)
        self.controls = Controls(OrbitCamera(start, center, radius), lambda: renderer.resolve_settings(scene, live).settings, live,
                                 animation=clock)
        if not hud_on:
            self.controls.hud_level = 0
        self.screenshot_dir = Path(screenshot_dir)
        self.frames = 0
        self.frame_times: list[float] = []  # seconds between successive presented frames
        self.last_image_source = ""  # "window" or "renderer": what the last screenshot read
        self.error: BaseException | None = None
        self.on_frame = None  # callback(viewer) after each presented frame (scripted use, tests)
        self._last_t: float | None = None
        self._hud_t = -1e9
        self._hud_key = None
        self._note = ""  # a frame-level note (an unavailable debug view, a refused toggle)
        self._stop_after: int | None = None
        self._final_shot: Path | None = None
        self.canvas.add_event_handler(self._on_event, "key_down", "key_up", "pointer_down", "pointer_move", "pointer_up", "wheel", "resize")
        self.canvas.request_draw(self._draw_callback)

    # -- events and frames -------------------------------------------------------
    def _on_event(self, ev: dict) -> None:
        self.controls.handle(ev)

    def _draw_callback(self) -> None:
        if self.error is not None:
            raise wgpu.DrawCancelled("stopped after an error")
        try:
            drew = self.frame()
        except wgpu.DrawCancelled:
            raise
        except Exception as exc:  # rendercanvas would log and retry every frame: stop instead, re-raised by run()
            self.error = exc
            self.loop.call_soon(self.canvas.close)
            raise wgpu.DrawCancelled(f"error: {exc}") from None
        if not drew:
            raise wgpu.DrawCancelled("nothing to draw")  # rendercanvas then skips the present

    def frame(self) -> bool:
        """Render one frame into the swapchain texture (rendercanvas presents it after this returns).

        False, with nothing drawn or resized, for a 0-sized or minimised window, or after quit.
        """
        w, h = self.canvas.get_physical_size()
        if w < 1 or h < 1 or self.canvas.get_closed():
            self._last_t = None  # the pause is not a frame time
            return False
        c = self.controls
        if c.quit_requested:
            self.loop.call_soon(self.canvas.close)
            return False
        now = time.perf_counter()
        if self._last_t is not None:
            dt = now - self._last_t
            if self.frames > 1:  # the first frames include pipeline creation and IBL: not the frame rate
                self.frame_times.append(dt)
            c.update(dt)
        self._last_t = now
        if (w, h) != tuple(self.renderer.size):
            self.renderer.resize((w, h))  # the renderer's pool recreates its size-dependent targets
        tex = self._render(c.orbit.camera())
        target = self.context.get_current_texture()
        self._update_hud(now, target.width)
        self.presenter.draw(tex, target)
        self.frames += 1
        last = self._stop_after is not None and self.frames >= self._stop_after
        if c.screenshot_requested or (last and self._final_shot is not None):
            self._screenshot(target, tex, self._final_shot if last else None)
            c.screenshot_requested = False
        if self.on_frame is not None:
            self.on_frame(self)
        if last:
            self.loop.call_soon(self.canvas.close)
        return True

    def posed_scene(self):
        """The scene at the animation clock's time (the scene itself when nothing is animated)."""
        a = self.controls.anim
        return self.scene.at(a.time, a.name) if a else self.scene

    def _render(self, cam):
        c = self.controls
        scene = self.posed_scene()
        try:
            tex = self.renderer.render_texture(scene, cam, debug_view=c.debug_view, cull_camera=c.cull_camera, live=c.live)
            self._note = ""
            return tex
        except (GraphError, SettingsError, ShaderError) as exc:
            if c.debug_view is not None:
                # a view whose input this scene or these settings do not produce (no environment, SSAO off, ...)
                self._set_note(f"debug view {c.debug_view} unavailable: {exc}")
                return self.renderer.render_texture(scene, cam, cull_camera=c.cull_camera, live=c.live)
            key = c.undo()
            if key is None:
                raise
            self._set_note(f"{key}: refused by the renderer ({exc}); reverted")
            c.message = self._note  # stays on the HUD after this frame
            return self.renderer.render_texture(scene, cam, cull_camera=c.cull_camera, live=c.live)

    def _set_note(self, note: str) -> None:
        if note != self._note:  # once, not every frame; also on the HUD
            print(f"note: {note}", file=sys.stderr)
        self._note = note

    def frame_ms(self) -> float | None:
        """Mean time between frames over the last half second or so (milliseconds)."""
        if not self.frame_times:
            return None
        recent, total = [], 0.0
        for dt in reversed(self.frame_times):
            recent.append(dt)
            total += dt
            if total > 0.5:
                break
        return 1e3 * total / len(recent)

    def _update_hud(self, now: float, width_px: int) -> None:
        c = self.controls
        key = (c.hud_level, c.debug_view, c.cull_camera is not None, c.message, self._note, tuple(sorted(c.live.items(), key=str)),
               width_px, c.anim.index, c.anim.playing, None if c.anim.playing else c.anim.time)
        if now - self._hud_t < HUD_EVERY_S and key == self._hud_key:
            return
        self._hud_t, self._hud_key = now, key
        stats = self.renderer.last_stats
        ms = self.frame_ms()
        max_w = max(width_px - 2 * self.presenter.hud_pos[0], 16)
        lines = c.hud_lines(stats, ms, width=max_w - 2 * hud.PAD, measure=hud.text_width)
        if self._note and lines:
            lines.append(self._note[:200])
        self.presenter.set_hud(hud.render(lines, max_width=max_w))
        self.canvas.set_title(f"wgpu-cars: {self.scene.name} | {c.summary(stats, ms)}")

    def _screenshot(self, target, tex, path: Path | None) -> Path:
        if self.surface.readable:
            img, self.last_image_source = self.presenter.read(target), "window"
        else:  # the surface cannot be read back: the renderer's frame (no HUD)
            img, self.last_image_source = T.read(self.device, tex), "renderer"
        if path is None:
            self.screenshot_dir.mkdir(parents=True, exist_ok=True)
            n = 1
            while (self.screenshot_dir / f"screenshot-{n:03d}.png").exists():
                n += 1
            path = self.screenshot_dir / f"screenshot-{n:03d}.png"
        out = output.write_image(path, img)
        self.controls.message = f"wrote {out}"
        print(f"wrote {out} ({img.shape[1]}x{img.shape[0]}, from the {self.last_image_source})")
        return out

    # -- the loop ------------------------------------------------------------------
    def run(self, frames: int | None = None, screenshot: str | Path | None = None) -> None:
        """Enter the event loop until the window closes, or for ``frames`` frames (then save ``screenshot``)."""
        self._stop_after = frames
        self._final_shot = None
        if screenshot and frames:
            self._final_shot = Path(screenshot)
        elif screenshot:  # interactive: the folder the P key writes numbered PNGs to
            self.screenshot_dir = Path(screenshot)
        self.loop.run()
        if self.error is not None:
            raise self.error

    def fps(self) -> float | None:
        """Mean frames per second over the frames after the first two."""
        if not self.frame_times:
            return None
        return len(self.frame_times) / sum(self.frame_times)


def cmd_view(args) -> int:
    shots = [("--screenshot", args.screenshot if args.frames else None, output.LDR)]
    output.check_outputs(shots, inputs=[args.scene])
    if args.screenshot and not args.frames and Path(args.screenshot).exists() and not Path(args.screenshot).is_dir():
        raise output.OutputError(f"--screenshot {args.screenshot}: without --frames this is the folder the P key writes to, "
                                 "and it is a file")
    request = camera_request(args)  # a bad camera option is one line, display or not
    problem = display_problem() or init_glfw()
    if problem:
        print(f"error: {problem}.\n{HEADLESS_HINT}", file=sys.stderr)
        return 2
    if args.frames is not None and args.frames < 1:
        print("error: --frames must be at least 1", file=sys.stderr)
        return 2
    if not args.max_fps >= 1.0:
        print("error: --max-fps must be at least 1", file=sys.stderr)
        return 2
    scene = load(args.scene)
    apply_camera(scene, request, args.size, args.scene or "the built-in scene")
    output.check_outputs(shots, inputs=[args.scene, *scene.input_files()])
    if args.animation is not None or args.time is not None:
        scene.at(0.0 if args.time is None else args.time, args.animation)  # an unknown animation or a bad time: one line, now
    renderer = make_renderer(args, scene)
    viewer = Viewer(scene, renderer, size=args.size, hud_on=not args.no_hud, vsync=not args.no_vsync,
                    max_fps=args.max_fps, fastest=args.frames is not None, animation=args.animation, time=args.time)
    if args.frames is None:
        print(f"wgpu-cars view: {scene.name}, {viewer.surface.format} swapchain\nkeys:\n{help_text()}")
    viewer.run(frames=args.frames, screenshot=args.screenshot)
    fps = viewer.fps()
    if fps is not None:
        print(f"{viewer.frames} frames at {renderer.size[0]}x{renderer.size[1]}: {fps:.1f} fps ({1e3 / fps:.1f} ms per frame)")
    return 0


def add_arguments(p) -> None:
    p.description = "Render continuously in a window. Keys:\n" + help_text()
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    add_render_options(p, default_size=(1280, 720))
    add_animation_options(p, loop=False, time_help="start the animation paused at this time (default: playing from 0)")
    p.add_argument("--frames", type=limits.MAX_FRAMES.arg("--frames"), metavar="N",
                   help="render N frames as fast as possible, then exit (scripted use)")
    p.add_argument("--screenshot", metavar="PATH",
                   help="with --frames: save the last frame to PATH; otherwise the folder the P key writes to (default out/)")
    p.add_argument("--no-hud", action="store_true", help="start with the HUD hidden (H toggles it)")
    p.add_argument("--no-vsync", action="store_true", help="present without waiting for vertical sync")
    p.add_argument("--max-fps", type=float, default=60.0, help="frame-rate cap when interactive (default 60)")
    p.set_defaults(func=cmd_view)
