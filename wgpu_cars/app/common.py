"""What several commands share: the size argument, the scene argument, the render options, the renderer."""

from __future__ import annotations

import argparse
import math
import re

from .. import cache  # noqa: F401  (plugs the built-in scene's disk cache into scene/memo.py before load() builds it)
from ..errors import SettingsError
from ..limits import MAX_COORDINATE, MAX_SIZE
from ..progress import FractionBar
from ..scene.framing import CameraRequest, reframe


def parse_size(text: str):
    """``1280x720`` -> (1280, 720), for argparse."""
    try:
        w, h = text.lower().split("x")
        w, h = int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 1280x720, got {text!r}") from None
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):  # before any work: the Renderer would refuse it after the scene loads
        raise argparse.ArgumentTypeError(f"size must be between 1x1 and {MAX_SIZE}x{MAX_SIZE}, got {w}x{h}")
    return w, h


def load(path: str | None):
    """The scene a command names: a file, or the built-in Cars scene (no path, or ``builtin``)."""
    if path is None or path == "builtin":
        from ..scene.builtin import cars_scene  # noqa: PLC0415  (on first use: `--help` loads no scene code)

        return cars_scene()
    from ..scene import load_scene  # noqa: PLC0415  start-up: the file readers only when a file is read

    return load_scene(path)


def ibl_progress():
    """The IBL precompute's progress bar on stderr (tqdm; only on a terminal, after a second: the library stays quiet)."""
    return FractionBar("IBL precompute")


def make_renderer(args, scene):
    """The renderer for a command: --set is the user layer (the scene's [settings] stay the scene layer),
    with the CLI's cache choice and progress bar."""
    from ..renderer import Renderer  # noqa: PLC0415  (on first use: `--help` starts no GPU)

    renderer = Renderer(size=args.size, settings=list(args.set), cache_dir=False if getattr(args, "no_cache", False) else None)
    renderer.resolve_settings(scene)  # a bad --set or scene setting fails here, before any GPU work
    renderer.ibl.progress = ibl_progress()
    return renderer


def pose_for_args(args, scene, time: float | None = None):
    """The scene posed at ``--time`` (seconds; ``time`` instead, when given) with ``--animation`` and ``--loop``; the scene
    itself without them."""
    if time is None and getattr(args, "time", None) is None and getattr(args, "animation", None) is None:
        return scene
    # --animation: a name, or an index given as digits (a name made of digits wins: Rig.find)
    t = time if time is not None else (args.time or 0.0)
    return scene.at(t, args.animation, loop=bool(getattr(args, "loop", False)))


def add_animation_options(p, loop: bool = True, time_help: str | None = None) -> None:
    """--time, --animation (and --loop): the pose of a scene's animated models (glTF animations)."""
    p.add_argument("--time", type=float, metavar="SECONDS",
                   help=time_help or "pose the scene's animated models (glTF animations) at this time; default: the rest pose")
    if loop:
        p.add_argument("--loop", action="store_true", help="with --time: wrap around the animation instead of holding its last pose")
    p.add_argument("--animation", metavar="NAME", help="which animation (a name or an index; default: each model's first)")


def add_camera_options(p) -> None:
    """``--look-from``, ``--look-at``, ``--fov``, ``--orbit`` and ``--camera`` (read by :func:`camera_request`)."""
    # "-2,1,3" is a value, not an option: argparse takes only plain negative numbers for values by itself
    if hasattr(p, "_negative_number_matcher"):
        p._negative_number_matcher = re.compile(r"^-\.?\d")
    g = p.add_argument_group("camera (default: the scene's camera; a bare model is framed to 80% of the frame)")
    g.add_argument("--look-from", metavar="X,Y,Z", help="put the camera here (world units)")
    g.add_argument("--look-at", metavar="X,Y,Z", help="aim the camera at this point (with --orbit: orbit round it)")
    g.add_argument("--fov", metavar="DEG", help="vertical field of view in degrees, in (0.1, 179)")
    g.add_argument("--orbit", metavar="AZ,EL[,DIST]",
                   help="a camera round the scene: azimuth (degrees about +Y from +Z towards +X), elevation (degrees above the "
                        "horizon, within +-89.9) and distance (default: framed to fit)")
    g.add_argument("--camera", metavar="NAME", help="a camera of the file: a glTF camera (its name, or its node's), "
                                                    "or a scene file's [cameras.NAME]")


def _numbers(flag: str, text: str, counts: tuple, what: str) -> tuple:
    parts = [x.strip() for x in str(text).replace(" ", ",").split(",") if x.strip()] if text is not None else []
    try:
        vals = tuple(float(x) for x in parts)
    except ValueError:
        vals = ()
    if len(vals) not in counts or not all(math.isfinite(v) for v in vals):
        raise SettingsError(f"{flag} {text}: expected {what}")
    if any(abs(v) > MAX_COORDINATE for v in vals):
        raise SettingsError(f"{flag} {text}: values must be within +-{MAX_COORDINATE:g}")
    return vals


def camera_request(args):
    """The camera the command line asks for (a :class:`~wgpu_cars.scene.framing.CameraRequest`), or None; one
    line (SettingsError) for a bad value or a combination that says two things."""
    given = {k: getattr(args, k.lstrip("-").replace("-", "_"), None) for k in ("--camera", "--look-from", "--look-at", "--fov", "--orbit")}
    if all(v is None for v in given.values()):
        return None
    if given["--camera"] is not None:
        clash = [k for k in ("--look-from", "--look-at", "--orbit") if given[k] is not None]
        if clash:
            raise SettingsError(f"--camera {given['--camera']}: the file's camera says where to look from; drop {' and '.join(clash)} "
                                "(only --fov may change it)")
        if not str(given["--camera"]).strip():
            raise SettingsError("--camera: expected the name of a camera of the file")
    if given["--look-from"] is not None and given["--orbit"] is not None:
        raise SettingsError("--look-from and --orbit both say where the camera is; give one (--look-at may go with either)")
    look_from = _numbers("--look-from", given["--look-from"], (3,), "X,Y,Z (three numbers)") if given["--look-from"] is not None else None
    look_at = _numbers("--look-at", given["--look-at"], (3,), "X,Y,Z (three numbers)") if given["--look-at"] is not None else None
    fov = None
    if given["--fov"] is not None:
        (fov,) = _numbers("--fov", given["--fov"], (1,), "degrees, a number in (0.1, 179)")
        if not 0.1 <= fov <= 179.0:
            raise SettingsError(f"--fov {given['--fov']}: expected degrees in [0.1, 179]")
    orbit = None
    if given["--orbit"] is not None:
        orbit = _numbers("--orbit", given["--orbit"], (2, 3), "AZIMUTH,ELEVATION[,DISTANCE] (degrees, degrees, world units)")
        if not -89.9 <= orbit[1] <= 89.9:
            raise SettingsError(f"--orbit {given['--orbit']}: the elevation must be within +-89.9 degrees (straight up or down has "
                                "no azimuth)")
        if len(orbit) == 3 and not orbit[2] > 0:
            raise SettingsError(f"--orbit {given['--orbit']}: the distance must be > 0")
    return CameraRequest(given["--camera"], look_from, look_at, fov, orbit)


def apply_camera(scene, request, size, what: str = "the scene") -> None:
    """The scene's camera for an output of ``size``: the request's, else a bare model's framing refitted to its aspect."""
    aspect = size[0] / size[1]
    if request is not None:
        request.apply(scene, aspect, what)
    else:
        reframe(scene, aspect)


def add_render_options(p, default_size=(1280, 720)) -> None:
    p.add_argument("scene", nargs="?", help="scene .toml or model .obj; omitted: the built-in Cars scene")
    p.add_argument("--size", type=parse_size, default=default_size, help=f"WxH (default {default_size[0]}x{default_size[1]})")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a setting (repeatable); see `wgpu-cars settings`")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the IBL disk cache")
    add_camera_options(p)
