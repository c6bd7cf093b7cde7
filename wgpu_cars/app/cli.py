"""``wgpu-cars`` command line: a table of commands, each in its own module, imported only when it runs.

``wgpu-cars --help`` imports nothing but this module (no wgpu, no numpy); ``wgpu-cars render ...``
imports the render command's module and what it needs, never the quality tools. A new command is one
row of :data:`COMMANDS` and a module with ``add_arguments(parser)`` that sets ``func`` (docs/architecture.md).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from dataclasses import dataclass


@dataclass(frozen=True)
class Command:
    """One subcommand: its name and one-line help, and ``module:function`` that adds its arguments."""

    name: str
    help: str
    arguments: str  # "module:function", the function takes the subcommand's ArgumentParser
    needs_gpu: bool = True  # check for a usable adapter before running (one line naming the fix when there is none)

    def add_arguments(self, p) -> None:
        module, func = self.arguments.split(":")
        getattr(importlib.import_module(module), func)(p)


COMMANDS = (
    Command("render", "render a scene (TOML), a model (OBJ, glTF, ...) or the built-in scene to an image",
            "wgpu_cars.app.render:add_arguments"),
    Command("view", "open a window: orbit/fly camera, live toggles, HUD, screenshots (needs a display)",
            "wgpu_cars.app.viewer:add_arguments"),
    Command("batch", "render many frames: a turntable, or a job of scenes x cameras x settings variants, "
            "on local worker processes or a Ray cluster; resumable", "wgpu_cars.app.batch:add_arguments", needs_gpu=False),
    Command("info", "adapter, features and limits", "wgpu_cars.app.info:add_info_arguments", needs_gpu=False),
    Command("settings", "list every setting with its default and valid values", "wgpu_cars.app.info:add_settings_arguments",
            needs_gpu=False),
    Command("cache", "show (--info) or empty (--clear) the IBL disk cache", "wgpu_cars.app.info:add_cache_arguments", needs_gpu=False),
    Command("bench", "benchmark run time against error (reference, sweep, presets, savings)", "wgpu_cars.qa.bench:add_arguments"),
    Command("truth", "path-trace a scene with Mitsuba 3 (the truth extra): the direct and full integrals, their noise, "
            "the per-pass terms; cached", "wgpu_cars.app.truth:add_arguments", needs_gpu=False),
    Command("validate", "compile every WGSL shader variant and the GLSL ES reference set, build every pipeline",
            "wgpu_cars.qa.validate:add_arguments"),
    Command("stress", "render randomised edge cases with strict (non-sanitizing) shaders; check every target for NaN/Inf, the direct "
            "light against the numpy mirror and every pixel against the bound of the lights present", "wgpu_cars.qa.stress:add_arguments"),
)


def _warning_printer(message, category, filename, lineno, file=None, line=None):
    print(f"warning: {message}", file=sys.stderr)


def _chosen(argv) -> str | None:
    """The subcommand named on the command line (the first word that is not an option), if any."""
    for a in argv:
        if not a.startswith("-"):
            return a
    return None


def build_parser(argv=None, full: bool = False) -> argparse.ArgumentParser:
    """The parser; only the command that ``argv`` names gets its arguments (its module is imported), or every
    command with ``full`` (tests, documentation)."""
    chosen = _chosen(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(prog="wgpu-cars", description="Deferred PBR renderer on wgpu: render, inspect and measure.")
    sub = p.add_subparsers(dest="command", required=True)
    for c in COMMANDS:
        sp = sub.add_parser(c.name, help=c.help, description=c.help)
        sp.set_defaults(needs_gpu=c.needs_gpu)
        if full or c.name == chosen:
            c.add_arguments(sp)
    return p


def main(argv=None) -> int:
    warnings.showwarning = _warning_printer
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    from ..errors import WgpuCarsError  # noqa: PLC0415  start-up: only once a command runs

    try:
        if args.needs_gpu:
            from ..gpu.device import get_gpu  # noqa: PLC0415  start-up: wgpu is imported only by commands that need it

            get_gpu()  # no usable adapter: one line naming what was found and the fix, before any other work
        return args.func(args)
    except (WgpuCarsError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
