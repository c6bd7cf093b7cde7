"""What several commands share: the size argument, the scene argument, the render options, the renderer."""

from __future__ import annotations

import argparse

from ..progress import FractionBar
from ..renderer import MAX_SIZE, Renderer
from ..scene import load_scene
from ..scene.builtin import cars_scene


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
        return cars_scene()
    return load_scene(path)


def ibl_progress():
    """The IBL precompute's progress bar on stderr (tqdm; only on a terminal, after a second: the library stays quiet)."""
    return FractionBar("IBL precompute")


def make_renderer(args, scene):
    """The renderer for a command: --set is the user layer (the scene's [settings] stay the scene layer),
    with the CLI's cache choice and progress bar."""
    renderer = Renderer(size=args.size, settings=list(args.set), cache_dir=False if getattr(args, "no_cache", False) else None)
    renderer.resolve_settings(scene)  # a bad --set or scene setting fails here, before any GPU work
    renderer.ibl.progress = ibl_progress()
    return renderer


def pose_for_args(args, scene):
    """The scene posed at ``--time`` (seconds) with ``--animation`` and ``--loop``; the scene itself without them."""
    if getattr(args, "time", None) is None and getattr(args, "animation", None) is None:
        return scene
    # --animation: a name, or an index given as digits (a name made of digits wins: Rig.find)
    return scene.at(args.time or 0.0, args.animation, loop=bool(getattr(args, "loop", False)))


def add_animation_options(p, loop: bool = True, time_help: str | None = None) -> None:
    """--time, --animation (and --loop): the pose of a scene's animated models (glTF animations)."""
    p.add_argument("--time", type=float, metavar="SECONDS",
                   help=time_help or "pose the scene's animated models (glTF animations) at this time; default: the rest pose")
    if loop:
        p.add_argument("--loop", action="store_true", help="with --time: wrap around the animation instead of holding its last pose")
    p.add_argument("--animation", metavar="NAME", help="which animation (a name or an index; default: each model's first)")


def add_render_options(p, default_size=(1280, 720)) -> None:
    p.add_argument("scene", nargs="?", help="scene .toml or model .obj; omitted: the built-in Cars scene")
    p.add_argument("--size", type=parse_size, default=default_size, help=f"WxH (default {default_size[0]}x{default_size[1]})")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a setting (repeatable); see `wgpu-cars settings`")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the IBL disk cache")
