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
    Command("version", "the versions of wgpu-cars, wgpu-py, wgpu-native, numpy and Python (for a bug report)",
            "wgpu_cars.app.info:add_version_arguments", needs_gpu=False),
    Command("bench", "benchmark run time against error (reference, sweep, presets, savings)", "wgpu_cars.qa.bench:add_arguments"),
    Command("truth", "path-trace a scene with Mitsuba 3 (the truth extra): the direct and full integrals, their noise, "
            "the per-pass terms; cached", "wgpu_cars.qa.truth.command:add_arguments", needs_gpu=False),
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
    """Run one command; the one error boundary of the command line (docs/reliability.md).

    * a :class:`~wgpu_cars.errors.WgpuCarsError` is its one line, ``error: <message>``, exit status 2;
    * an ``OSError`` that escaped a loader or writer (a name too long, no permission, a full disk) is one line
      naming its path and the operating system's reason; ``UnicodeError``, ``RecursionError`` and
      ``MemoryError`` are one line naming the command's input; exit status 2 for each;
    * Ctrl-C is one line, ``interrupted; nothing was written`` (or what was written), exit status 130; batch
      says how to resume;
    * anything else is a bug in wgpu-cars and keeps its traceback.
    """
    warnings.showwarning = _warning_printer
    argv = sys.argv[1:] if argv is None else list(argv)
    args = None
    try:
        parser = build_parser(argv)
        args = parser.parse_args(argv)
        args.command_line = argv  # batch's resume line
        if args.needs_gpu:
            from ..gpu.device import get_gpu  # noqa: PLC0415  start-up: wgpu is imported only by commands that need it

            get_gpu()  # no usable adapter: one line naming what was found and the fix, before any other work
        return args.func(args)
    except KeyboardInterrupt:
        print(interrupted_line(), file=sys.stderr)
        return 130
    except (OSError, UnicodeError, RecursionError, MemoryError) as exc:
        print(f"error: {boundary_line(exc, args)}", file=sys.stderr)
        return 2
    except Exception as exc:
        errors = sys.modules.get("wgpu_cars.errors")  # not imported for --help: start-up
        if errors is not None and isinstance(exc, errors.WgpuCarsError):
            print(f"error: {exc}", file=sys.stderr)
            return 2
        raise


def interrupted_line() -> str:
    """What Ctrl-C prints: whether this process wrote any of the user's files (output.WRITTEN) before it came."""
    written = list(getattr(sys.modules.get("wgpu_cars.output"), "WRITTEN", []))
    if not written:
        return "interrupted; nothing was written"
    shown = ", ".join(str(p) for p in written[:3]) + (f" and {len(written) - 3} more" if len(written) > 3 else "")
    return f"interrupted; wrote {shown} before it, nothing after"


def _input_of(args) -> str:
    for key in ("scene", "input"):
        v = getattr(args, key, None)
        if v:
            return str(v) if str(v).isprintable() else repr(str(v))
    name = getattr(args, "command", None)
    return f"wgpu-cars {name}" if name else "wgpu-cars"


def boundary_line(exc: BaseException, args) -> str:
    """One line for an OS, text, recursion or memory error that a loader did not word itself."""
    if isinstance(exc, OSError):
        name = exc.filename if exc.filename is not None else None
        where = (str(name) if str(name).isprintable() else repr(str(name))) if name is not None else _input_of(args)
        return f"{where}: {exc.strerror or type(exc).__name__}"
    where = _input_of(args)
    if isinstance(exc, UnicodeError):
        return f"{where}: text that is not valid in its encoding ({type(exc).__name__}: {str(exc)[:120]})"
    if isinstance(exc, RecursionError):
        return f"{where}: nested too deeply to process (Python's recursion limit); its structure needs fewer levels"
    return (f"{where}: out of memory: the input needs more than this machine has "
            "(the caps of docs/reliability.md bound most inputs; a lower one may refuse it at once)")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
