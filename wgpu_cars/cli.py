"""``wgpu-cars`` command line: a thin layer over the Python API; no GPU code of its own."""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import sys
import warnings

from . import output
from .errors import OutputError, WgpuCarsError
from .gpu.device import describe_adapter, get_gpu, report
from .progress import FractionBar
from .renderer import Renderer, debug_view_names
from .scene import load_scene
from .scene.builtin import cars_scene
from .settings import describe


def _size(text: str):
    try:
        w, h = text.lower().split("x")
        return int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 1280x720, got {text!r}") from None


def _load(path: str | None):
    if path is None or path == "builtin":
        return cars_scene()
    return load_scene(path)


def _warning_printer(message, category, filename, lineno, file=None, line=None):
    print(f"warning: {message}", file=sys.stderr)


def ProgressBar():
    """The IBL precompute's progress bar on stderr (tqdm; only on a terminal, after a second: the library stays quiet)."""
    return FractionBar("IBL precompute")


def make_renderer(args, scene):
    """The renderer for a command: --set is the user layer (the scene's [settings] stay the scene layer),
    with the CLI's cache choice and progress bar."""
    renderer = Renderer(size=args.size, settings=list(args.set), cache_dir=False if getattr(args, "no_cache", False) else None)
    renderer.resolve_settings(scene)  # a bad --set or scene setting fails here, before any GPU work
    renderer.ibl.progress = ProgressBar()
    return renderer


def add_render_options(p, default_size=(1280, 720)) -> None:
    p.add_argument("scene", nargs="?", help="scene .toml or model .obj; omitted: the built-in Cars scene")
    p.add_argument("--size", type=_size, default=default_size, help=f"WxH (default {default_size[0]}x{default_size[1]})")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a setting (repeatable); see `wgpu-cars settings`")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the IBL disk cache")


def render_outputs(args) -> list:
    """``render``'s outputs as (option, path, formats) for :func:`wgpu_cars.output.check_outputs`."""
    return [("-o", args.output, output.IMAGE), ("--hdr", args.hdr, output.LINEAR), ("--stats", args.stats, output.JSON)]


def cmd_render(args) -> int:
    outs = render_outputs(args)
    output.check_outputs(outs, inputs=[args.scene])  # before loading anything: a bad path fails at once
    linear = output.is_linear(args.output)
    if linear and args.debug_view:
        raise OutputError(f"-o {args.output}: --debug-view writes an 8-bit view; use {', '.join(output.LDR)}")
    scene = _load(args.scene)
    paths = output.check_outputs(outs, inputs=[args.scene, *scene.input_files()])
    renderer = make_renderer(args, scene)
    img = renderer.render_hdr(scene) if linear else renderer.render(scene, debug_view=args.debug_view)
    stats = dict(renderer.last_stats)  # the stats of the frame -o gets, whatever --hdr renders after it
    if scene.warnings:  # what the model files had that is not supported (each also printed as a warning)
        stats["notes"] = list(stats.get("notes", [])) + list(scene.warnings)
    out = output.write_image(paths["-o"], img)
    print(f"wrote {out} ({img.shape[1]}x{img.shape[0]}, {stats['frame_gpu_ms']:.1f} ms GPU)")
    if "--hdr" in paths:
        hdr = img if linear else renderer.render_hdr(scene)
        print(f"wrote {output.write_image(paths['--hdr'], hdr)}")
    if "--stats" in paths:
        print(f"wrote {output.write_json(paths['--stats'], stats)}")
    return 0


def cmd_info(args) -> int:
    """Every adapter wgpu finds, its backend and whether wgpu-cars can use it; exit 1 when none is usable."""
    info = report()
    if args.json:
        print(json.dumps(info, indent=2))
        return 0 if info["usable"] else 1
    print(f"wgpu-py:  {info['wgpu_py']}   python {info['python']}"
          + (f"   WGPU_BACKEND_TYPE={info['forced_backend']}" if info["forced_backend"] else ""))
    for a in info["adapters"]:
        print(f"found:    {describe_adapter(a)}  {'usable' if a['usable'] else 'not usable: ' + a['why_not']}")
    if not info["usable"]:
        print(f"error: {info['error']}", file=sys.stderr)
        return 1
    a = info["adapter"]
    print(f"adapter:  {describe_adapter(a)}{'  [software]' if info['software'] else ''}")
    print(f"driver:   {a.get('description')}")
    print("features enabled: " + ", ".join(info["features_enabled"]))
    print("limits:")
    for k in ("max-texture-dimension-2d", "max-texture-array-layers", "max-color-attachments", "max-bind-groups",
              "max-storage-buffer-binding-size", "max-compute-invocations-per-workgroup"):
        if k in info["limits"]:
            print(f"  {k}: {info['limits'][k]}")
    return 0


def cmd_settings(args) -> int:
    print(describe())
    return 0


# Commands that live in their own modules: each module has add_parser(subparsers).
COMMAND_MODULES = ("wgpu_cars.validate", "wgpu_cars.viewer", "wgpu_cars.bench", "wgpu_cars.stress", "wgpu_cars.cache", "wgpu_cars.batch")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="wgpu-cars", description="Deferred PBR renderer on wgpu: render, inspect and measure.")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("render", help="render a scene (TOML), a model (OBJ) or the built-in scene to an image")
    add_render_options(r)
    r.add_argument("-o", "--output", default="out/render.png",
                   help="output image, format from the extension: .png, .jpg/.jpeg (tone-mapped), .hdr, .npy (linear radiance) "
                        "(default out/render.png)")
    r.add_argument("--stats", metavar="FILE.json", help="write per-pass timing, culling and skipped passes of the -o frame as JSON")
    r.add_argument("--debug-view", metavar="NAME", help="write one internal buffer instead of the image: " + ", ".join(debug_view_names()))
    r.add_argument("--hdr", metavar="FILE.hdr", help="also write the linear HDR image (Radiance .hdr, or .npy float32)")
    r.set_defaults(func=cmd_render)

    i = sub.add_parser("info", help="adapter, features and limits")
    i.add_argument("--json", action="store_true")
    i.set_defaults(func=cmd_info, needs_gpu=False)

    s = sub.add_parser("settings", help="list every setting with its default and valid values")
    s.set_defaults(func=cmd_settings, needs_gpu=False)

    for name in COMMAND_MODULES:
        if importlib.util.find_spec(name) is not None:
            importlib.import_module(name).add_parser(sub)
    return p


def main(argv=None) -> int:
    warnings.showwarning = _warning_printer
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if getattr(args, "needs_gpu", True):
            get_gpu()  # no usable adapter: one line naming what was found and the fix, before any other work
        return args.func(args)
    except (WgpuCarsError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
