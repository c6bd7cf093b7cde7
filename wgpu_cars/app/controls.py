"""The viewer's input logic, with no window and no GPU: camera controller, key bindings, HUD text.

:class:`OrbitCamera` holds the view as a pivot, a distance and an orientation
quaternion (pyglm, float64) and turns mouse and key input into a
:class:`~wgpu_cars.scene.camera.Camera` each frame. :class:`Controls` takes
rendercanvas-style event dicts (``{"event_type": "key_down", "key": "1",
"modifiers": ()}``, ``pointer_down`` / ``pointer_move`` / ``pointer_up``,
``wheel``, ``resize``), toggles settings by writing dotted keys into its
``live`` dict (the top settings layer, which the viewer hands the renderer
each frame), and writes the HUD lines. The viewer
(:mod:`wgpu_cars.app.viewer`) only wires these to a window and a renderer, so all
of this is tested without either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from pyglm import glm

from ..scene.camera import Camera
from ..settings import RenderSettings

# Sensitivities: radians per logical pixel of drag; distance factor per wheel notch (100 units, see rendercanvas).
ROTATE_PER_PIXEL = 0.005
ZOOM_PER_NOTCH = 0.9
MAX_ELEVATION = math.radians(89.0)  # stay off the poles, where look-at with a fixed up is undefined
FLY_SPEED = 0.5  # scene radii per second
FAST_FACTOR = 4.0  # with Shift held

_FORWARD = glm.dvec3(0.0, 0.0, -1.0)
_X = glm.dvec3(1.0, 0.0, 0.0)


class OrbitCamera:
    """Orbit (about a pivot), look (about the eye), pan, zoom and fly, on one state.

    ``center`` and ``radius`` describe the scene's bounding sphere: they scale
    movement and keep the near and far planes around the scene wherever the
    camera goes (the start camera's planes are kept as the tightest values).
    """

    def __init__(self, camera: Camera, center=(0.0, 0.0, 0.0), radius: float = 1.0):
        self.start = camera
        self.center = glm.dvec3(*map(float, center))
        self.radius = float(radius) if math.isfinite(radius) and radius > 0 else 1.0
        up = glm.dvec3(*camera.up)
        self.up = glm.normalize(up) if glm.length(up) > 0 else glm.dvec3(0.0, 1.0, 0.0)
        self.reset()

    def reset(self) -> None:
        c = self.start
        eye, target = glm.dvec3(*c.position), glm.dvec3(*c.target)
        d = target - eye
        self.distance = float(glm.length(d))
        self.pivot = target
        if not self.distance > 1e-12:  # eye on the target: look down -Z from the eye
            self.distance = self.radius
            d = glm.dvec3(0.0, 0.0, -1.0)
            self.pivot = eye + d * self.distance
        f = glm.normalize(d)
        # quatLookAtRH maps -Z onto f, its +X (the camera's right) stays horizontal (GLM's convention)
        self.q = glm.normalize(glm.quatLookAtRH(f, _safe_up(f, self.up)))
        self._turn(0.0, 0.0)  # clamps a start camera that looks straight up or down

    # -- derived vectors -------------------------------------------------------
    @property
    def forward(self) -> glm.dvec3:
        return glm.normalize(self.q * _FORWARD)

    @property
    def right(self) -> glm.dvec3:
        return glm.normalize(glm.cross(self.forward, _safe_up(self.forward, self.up)))

    @property
    def cam_up(self) -> glm.dvec3:
        return glm.cross(self.right, self.forward)

    @property
    def eye(self) -> glm.dvec3:
        return self.pivot - self.forward * self.distance

    def elevation(self) -> float:
        """Angle of the view direction above the horizon (radians)."""
        return math.asin(max(-1.0, min(1.0, float(glm.dot(self.forward, self.up)))))

    # -- input -----------------------------------------------------------------
    def _turn(self, yaw: float, pitch: float) -> None:
        """Yaw about the world up, pitch about the camera's right, elevation clamped."""
        if not (math.isfinite(yaw) and math.isfinite(pitch)):
            return
        e = self.elevation()
        pitch = max(-MAX_ELEVATION, min(MAX_ELEVATION, e + pitch)) - e
        self.q = glm.normalize(glm.angleAxis(yaw, self.up) * self.q * glm.angleAxis(pitch, _X))

    def orbit(self, yaw: float, pitch: float) -> None:
        """Rotate the eye about the pivot (radians); the pivot stays put."""
        self._turn(yaw, pitch)

    def look(self, yaw: float, pitch: float) -> None:
        """Rotate the view about the eye (fly mode); the pivot moves with it."""
        eye = self.eye
        self._turn(yaw, pitch)
        self.pivot = eye + self.forward * self.distance

    def pan(self, dx_px: float, dy_px: float, viewport_h_px: float) -> None:
        """Move eye and pivot in the view plane so the pivot's depth follows the cursor."""
        if not (math.isfinite(dx_px) and math.isfinite(dy_px)):
            return
        per_px = 2.0 * self.distance * math.tan(math.radians(self.start.fov_y) * 0.5) / max(float(viewport_h_px), 1.0)
        self.pivot = self.pivot - self.right * (dx_px * per_px) + self.cam_up * (dy_px * per_px)

    def zoom(self, notches: float) -> None:
        """Dolly towards the pivot (positive notches) or away, multiplicatively; never through it."""
        n = float(notches)
        if not math.isfinite(n):
            return
        d = self.distance * ZOOM_PER_NOTCH ** max(-1000.0, min(1000.0, n))  # clamped: 0.9**-1e6 overflows
        self.distance = min(max(d, self.radius * 1e-3), self.radius * 1e3)

    def move(self, right: float, up: float, forward: float) -> None:
        """Translate eye and pivot: along the view's right and forward, and the world up."""
        if not all(math.isfinite(x) for x in (right, up, forward)):
            return
        self.pivot = self.pivot + self.right * right + self.up * up + self.forward * forward

    # -- output ----------------------------------------------------------------
    def camera(self) -> Camera:
        eye = self.eye
        dc = float(glm.length(eye - self.center))
        r = self.radius
        # the planes frame_camera() would pick from here, never tighter than the start camera's
        near = min(self.start.near, max(dc - 1.5 * r, dc * 1e-3, r * 1e-5, 1e-6))
        far = max(self.start.far, dc + 3.0 * r, near * 2.0)
        return Camera(position=tuple(eye), target=tuple(self.pivot), up=tuple(self.up), fov_y=self.start.fov_y, near=near, far=far)


def _safe_up(f, up):
    """``up``, or another axis when ``f`` is (nearly) parallel to it."""
    if abs(float(glm.dot(f, up))) < 0.999999:
        return up
    return glm.dvec3(1.0, 0.0, 0.0) if abs(f.x) < 0.9 else glm.dvec3(0.0, 0.0, 1.0)


# -- key bindings ----------------------------------------------------------------


@dataclass(frozen=True)
class Toggle:
    """A key that cycles one setting through its valid values (read from the settings spec)."""

    key: str
    label: str
    setting: str


TOGGLES = (
    Toggle("1", "lighting", "lighting.model"),
    Toggle("2", "shadow filter", "shadows.filter"),
    Toggle("3", "ssao", "ssao.enabled"),
    Toggle("4", "bloom", "bloom.mode"),
    Toggle("5", "tonemap", "tonemap.operator"),
    Toggle("6", "post", "post.filter"),
    Toggle("7", "face culling", "culling.face"),
    Toggle("8", "preset", "preset"),
)

# key -> what it does, for the help text (and the tests: every key here is handled)
KEYS = {
    **{t.key: f"cycle {t.label} ({t.setting}); Shift: backwards" for t in TOGGLES},
    "f": "freeze frustum culling at the current camera (fly out to see what is culled); again: release",
    "v": "next debug view (Shift+V: previous); the last one returns to the lit image",
    "h": "HUD: full / one line / off",
    "p": "screenshot (PNG, what the window shows)",
    "Tab": "left drag: orbit about the pivot / look around (fly)",
    "r": "reset the camera",
    "w a s d": "fly forward / left / back / right (Shift: faster)",
    "q e": "fly down / up",
    "Space": "play / pause the animation (glTF)",
    "[ ]": "step the animation back / forward one frame (1/30 s; Shift: 1 s)",
    "n": "next animation (Shift+N: previous)",
    "Home": "the animation's start",
    "Escape": "quit",
}
MOUSE = "left drag: orbit (or look, Tab), right or middle drag: pan, wheel: zoom"
_FLY_KEYS = {"w": (0, 0, 1), "s": (0, 0, -1), "a": (-1, 0, 0), "d": (1, 0, 0), "e": (0, 1, 0), "q": (0, -1, 0)}


class AnimationClock:
    """The viewer's animation time: play / pause, step, next animation; playback wraps around the duration.

    ``animations``: [(name, duration in seconds)] (``Scene.animations``); none: every call is a no-op.
    """

    STEP = 1.0 / 30.0

    def __init__(self, animations=(), start: str | None = None, time: float | None = None):
        self.animations = [(str(n), float(d)) for n, d in animations]
        names = [n for n, _ in self.animations]
        self.index = 0
        if start in names:
            self.index = names.index(start)
        elif start is not None and str(start).isdigit() and int(start) < len(names):
            self.index = int(start)
        self.time = 0.0
        self.playing = time is None  # a start time given: hold that pose (scripted screenshots are then deterministic)
        if time is not None:
            self.seek(time)

    def __bool__(self) -> bool:
        return bool(self.animations)

    @property
    def name(self) -> str | None:
        return self.animations[self.index][0] if self.animations else None

    @property
    def duration(self) -> float:
        return self.animations[self.index][1] if self.animations else 0.0

    def seek(self, t: float) -> None:
        """To ``t`` seconds, clamped to [0, duration] (a scrub does not wrap)."""
        if math.isfinite(t):
            self.time = min(max(float(t), 0.0), self.duration)

    def advance(self, dt: float) -> None:
        """Playback: ``dt`` seconds on, wrapping around the duration."""
        if self.playing and self.duration > 0.0 and dt > 0.0 and math.isfinite(dt):
            self.time = (self.time + min(dt, 0.25)) % self.duration  # a stalled frame does not skip the animation ahead

    def select(self, step: int) -> None:
        if self.animations:
            self.index = (self.index + step) % len(self.animations)
            self.time = 0.0

    def status(self) -> str:
        return f"{self.time:.2f} / {self.duration:.2f} s {'playing' if self.playing else 'paused'}"


def setting_values(key: str, spec: dict) -> tuple | None:
    """The values a toggle cycles through: the setting's choices, or (False, True); None if it has neither."""
    if key not in spec:
        return None
    typ, _, meta = spec[key]
    if meta.get("choices"):
        return tuple(meta["choices"])
    if typ is bool or typ == "bool":
        return (False, True)
    return None


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "on" if v else "off"
    return str(v)


class Controls:
    """Window-independent state of the viewer: camera, toggled settings, debug view, culling freeze, HUD.

    ``settings()`` returns the effective settings (all layers, the toggles
    on top); ``live`` is the dict toggles write to, the settings layer above
    the user's (``Renderer.render_texture(..., live=controls.live)``);
    ``debug_views(settings)`` lists every debug view; ``spec`` is the
    settings spec (``RenderSettings.spec()`` by default).
    """

    def __init__(self, orbit: OrbitCamera, settings, live: dict | None = None, debug_views=None, spec: dict | None = None,
                 animation: AnimationClock | None = None):
        self.orbit = orbit
        self.anim = animation if animation is not None else AnimationClock()
        self._settings = settings
        self.live = {} if live is None else live
        self._debug_views = debug_views or _default_debug_views
        self.spec = spec if spec is not None else RenderSettings.spec()
        self.debug_view: str | None = None
        self.cull_camera: Camera | None = None
        self.hud_level = 2  # 2 full, 1 one line, 0 off
        self.fly = False  # what a left drag does: orbit (False) or look (True)
        self.viewport = (1.0, 1.0)  # logical size, for panning
        self.held: set[str] = set()
        self.fast = False
        self.screenshot_requested = False
        self.quit_requested = False
        self.message = ""  # the last action, shown on the HUD
        self.last_change: tuple | None = None  # (setting, the live layer before it) for undo()
        self._drag = None  # (button, x, y)

    # -- events ----------------------------------------------------------------
    def handle(self, ev: dict) -> None:
        kind = ev.get("event_type")
        mods = ev.get("modifiers", ()) or ()
        if "modifiers" in ev:
            self.fast = "Shift" in mods
        if kind == "key_down":
            self.key(ev.get("key", ""), "Shift" in mods)
        elif kind == "key_up":
            self.held.discard(str(ev.get("key", "")).lower())
        elif kind == "pointer_down":
            self._drag = (ev.get("button", 0), float(ev.get("x", 0.0)), float(ev.get("y", 0.0)))
        elif kind == "pointer_up":
            self._drag = None
        elif kind == "pointer_move" and self._drag is not None:
            button, x0, y0 = self._drag
            x, y = float(ev.get("x", x0)), float(ev.get("y", y0))
            self.drag(button, x - x0, y - y0)
            self._drag = (button, x, y)
        elif kind == "wheel":
            self.orbit.zoom(-float(ev.get("dy", 0.0)) / 100.0)
        elif kind == "resize":
            self.viewport = (max(float(ev.get("width", 1.0)), 1.0), max(float(ev.get("height", 1.0)), 1.0))

    def drag(self, button: int, dx: float, dy: float) -> None:
        """A drag of (dx, dy) logical pixels with ``button`` (1 left, 2 right, 3 middle)."""
        if button == 1:
            turn = self.orbit.look if self.fly else self.orbit.orbit
            # drag right/down: the scene follows the cursor (the eye swings left/up about the pivot)
            turn(-dx * ROTATE_PER_PIXEL, -dy * ROTATE_PER_PIXEL)
        elif button in (2, 3):
            self.orbit.pan(dx, dy, self.viewport[1])

    def key(self, key: str, shift: bool = False) -> None:
        low = key.lower() if len(key) == 1 else key
        for t in TOGGLES:
            if low == t.key:
                self.cycle(t, -1 if shift else 1)
                return
        if low in _FLY_KEYS:
            self.held.add(low)
        elif low == "f":
            self.toggle_freeze()
        elif low == "v":
            self.cycle_debug_view(-1 if (shift or key == "V") else 1)
        elif low == "h":
            self.hud_level = (self.hud_level - 1) % 3
        elif low == "p":
            self.screenshot_requested = True
        elif key == "Tab":
            self.fly = not self.fly
            self.message = "left drag: look (fly)" if self.fly else "left drag: orbit"
        elif low == "r":
            self.orbit.reset()
            self.message = "camera reset"
        elif key in (" ", "Space", "[", "]", "{", "}", "Home") or low == "n":
            self.animation_key(key, shift)
        elif key == "Escape":
            self.quit_requested = True

    def animation_key(self, key: str, shift: bool = False) -> None:
        a = self.anim
        if not a:
            self.message = "no animation in this scene"
            return
        if key in (" ", "Space"):
            a.playing = not a.playing
        elif key in ("[", "]", "{", "}"):
            big = shift or key in ("{", "}")
            a.playing = False  # stepping pauses, so the frame stays where it was put
            a.seek(a.time + (1.0 if big else a.STEP) * (-1 if key in ("[", "{") else 1))
        elif key == "Home":
            a.seek(0.0)
        else:
            a.select(-1 if (shift or key == "N") else 1)
        self.message = f"animation {a.name}: {a.status()}"

    def update(self, dt: float) -> None:
        """Advance the animation and held fly keys by ``dt`` seconds."""
        self.anim.advance(dt)
        if not self.held or not (dt > 0.0):
            return
        dt = min(dt, 0.25)  # a stalled frame does not teleport the camera
        step = FLY_SPEED * self.orbit.radius * dt * (FAST_FACTOR if self.fast else 1.0)
        r = sum(_FLY_KEYS[k][0] for k in self.held)
        u = sum(_FLY_KEYS[k][1] for k in self.held)
        f = sum(_FLY_KEYS[k][2] for k in self.held)
        self.orbit.move(r * step, u * step, f * step)

    # -- toggles ---------------------------------------------------------------
    def values(self, t: Toggle) -> tuple | None:
        return setting_values(t.setting, self.spec)

    def current(self, t: Toggle):
        return self._settings().get(t.setting)

    def cycle(self, t: Toggle, step: int = 1) -> None:
        vals = self.values(t)
        if not vals:
            self.message = f"{t.label}: no '{t.setting}' setting in this build (key inert)"
            return
        cur = self.current(t)
        i = vals.index(cur) if cur in vals else -step
        new = vals[(i + step) % len(vals)]
        self.last_change = (t.setting, dict(self.live))
        self.live[t.setting] = new
        self.message = f"{t.setting} = {_fmt(new)}"

    def undo(self) -> str | None:
        """Revert the last toggle (after the renderer refused it); returns the setting's key."""
        if self.last_change is None:
            return None
        key, before = self.last_change
        self.live.clear()
        self.live.update(before)
        self.last_change = None
        return key

    def toggle_freeze(self) -> None:
        if self.cull_camera is None:
            self.cull_camera = replace(self.orbit.camera())
            self.message = "culling frozen: fly out to see what is culled"
        else:
            self.cull_camera = None
            self.message = "culling follows the camera"

    def debug_view_list(self) -> list:
        return [None] + list(self._debug_views(self._settings()))

    def cycle_debug_view(self, step: int = 1) -> None:
        views = self.debug_view_list()
        i = views.index(self.debug_view) if self.debug_view in views else 0
        self.debug_view = views[(i + step) % len(views)]
        self.message = f"debug view: {self.debug_view or 'off (lit image)'}"

    # -- HUD ---------------------------------------------------------------------
    def hud_lines(self, stats: dict, frame_ms: float | None = None, width: float = 80, measure=len) -> list[str]:
        """The HUD text for the last frame's ``renderer.last_stats`` and the measured frame time.

        Lines are wrapped to ``width`` as ``measure(text)`` counts (characters by default, pixels in the viewer).
        """
        if self.hud_level == 0:
            return []
        lines = _wrap("", self.summary_items(stats, frame_ms), width, measure)
        if self.hud_level == 1:
            return lines
        passes = [f"{name} {p['ms']:.1f}" for name, p in (stats.get("passes") or {}).items()
                  if p.get("ran") and isinstance(p.get("ms"), (int, float)) and math.isfinite(p["ms"])]
        timing = "GPU timestamps" if stats.get("timing") == "gpu-timestamps" else "CPU per pass"
        lines += _wrap(f"pass ms ({timing}):", passes, width, measure)
        parts = []
        for t in TOGGLES:
            vals = self.values(t)
            parts.append(f"[{t.key}] {t.label} {_fmt(self.current(t))}" if vals else f"[{t.key}] {t.label}: n/a (no '{t.setting}' setting)")
        parts.append(f"[f] cull {'FROZEN' if self.cull_camera is not None else 'live'}")
        parts.append(f"[v] debug {self.debug_view or 'off'}")
        parts.append(f"[tab] drag {'look' if self.fly else 'orbit'}")
        lines += _wrap("", parts, width, measure)
        if self.anim:
            a = self.anim
            lines += _wrap("", [f"[space] animation {a.name} ({a.index + 1}/{len(a.animations)}) {a.status()}", "[ ] step", "[n] next"],
                           width, measure)
        if self.message:
            lines.append(self.message)
        return lines

    def summary_items(self, stats: dict, frame_ms: float | None = None) -> list[str]:
        c = stats.get("culling") or {}
        drawn = int(c.get("instances_drawn", 0))
        culled = int(c.get("instances_culled", 0))
        items = [f"{frame_ms:.1f} ms ({1000.0 / frame_ms:.1f} fps)" if frame_ms and frame_ms > 0 else "-- ms"]
        gpu = stats.get("frame_gpu_ms")
        if isinstance(gpu, (int, float)):
            items.append(f"GPU {gpu:.1f} ms")
        items += [f"draws {int(c.get('draws', 0))}", f"instances culled {culled}/{drawn + culled}"]
        if self.anim:
            items.append(f"t {self.anim.time:.2f} s")
        return items

    def summary(self, stats: dict, frame_ms: float | None = None) -> str:
        """One line: frame time, GPU time, draws, culled instances (the window title)."""
        return "  ".join(self.summary_items(stats, frame_ms))


def _wrap(head: str, items: list, width: float, measure=len) -> list:
    """Join ``items`` with two spaces into lines no wider than ``width``; continuation lines are indented."""
    lines, cur = [], head
    for it in items:
        joined = f"{cur}  {it}" if cur else it
        if cur and measure(joined) > width:
            lines.append(cur)
            cur = "  " + it
        else:
            cur = joined
    if cur:
        lines.append(cur)
    return lines


def _default_debug_views(settings) -> list:
    from ..renderer import debug_view_names  # noqa: PLC0415  (on first use: `view --help` starts no GPU)

    return debug_view_names(settings)


def help_text() -> str:
    return "\n".join([f"  {k:<8} {v}" for k, v in KEYS.items()] + [f"  mouse    {MOUSE}"])
