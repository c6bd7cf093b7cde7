"""``wgpu-cars`` command line: a thin layer over the Python API; no GPU code of its own."""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path


def _size(text: str):
    try:
        w, h = text.lower().split("x")
        return int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 1280x720, got {text!r}") from None


def _load(path: str | None):
    from .scene import load_scene
    from .scene.builtin import cars_scene

    if path is None or path == "builtin":
        return cars_scene()
    return load_scene(path)


def _warning_printer(message, category, filename, lineno, file=None, line=None):
    print(f"warning: {message}", file=sys.stderr)


def cmd_render(args) -> int:
    from .gpu.textures import save_png
    from .renderer import Renderer
    from .settings import RenderSettings

    scene = _load(args.scene)
    settings = RenderSettings.from_strings(args.set, base=RenderSettings().with_overrides(scene.settings, source=f"scene {scene.name}"))
    renderer = Renderer(size=args.size, settings=settings)
    img = renderer.render(scene, debug_view=args.debug_view)
    out = save_png(args.output, img)
    print(f"wrote {out} ({img.shape[1]}x{img.shape[0]}, {renderer.last_stats['frame_gpu_ms']:.1f} ms GPU)")
    if args.hdr:
        from .scene.hdr import write_hdr

        write_hdr(args.hdr, renderer.render_hdr(scene)[:, :, :3])
        print(f"wrote {args.hdr}")
    if args.stats:
        Path(args.stats).parent.mkdir(parents=True, exist_ok=True)
        Path(args.stats).write_text(json.dumps(renderer.last_stats, indent=2))
        print(f"wrote {args.stats}")
    return 0


def cmd_info(args) -> int:
    from .gpu.device import report

    info = report()
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    a = info["adapter"]
    print(f"adapter:  {a.get('device')} ({a.get('adapter_type')}, {a.get('backend_type')}){'  [software]' if info['software'] else ''}")
    print(f"driver:   {a.get('description')}")
    print(f"wgpu-py:  {info['wgpu_py']}   python {info['python']}")
    print("features enabled: " + ", ".join(info["features_enabled"]))
    print("limits:")
    for k in ("max-texture-dimension-2d", "max-texture-array-layers", "max-color-attachments", "max-bind-groups",
              "max-storage-buffer-binding-size", "max-compute-invocations-per-workgroup"):
        if k in info["limits"]:
            print(f"  {k}: {info['limits'][k]}")
    return 0


def cmd_settings(args) -> int:
    from .settings import describe

    print(describe())
    return 0


def build_parser() -> argparse.ArgumentParser:
    from .passes.debug import VIEWS

    p = argparse.ArgumentParser(prog="wgpu-cars", description="Deferred PBR renderer on wgpu: render, inspect and measure.")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("render", help="render a scene (TOML), a model (OBJ) or the built-in scene to PNG")
    r.add_argument("scene", nargs="?", help="scene .toml or model .obj; omitted: the built-in Cars scene")
    r.add_argument("-o", "--output", default="out/render.png", help="output PNG (default out/render.png)")
    r.add_argument("--size", type=_size, default=(1280, 720), help="WxH (default 1280x720)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a setting (repeatable); see `wgpu-cars settings`")
    r.add_argument("--stats", metavar="FILE", help="write per-pass timing, culling and skipped passes as JSON")
    r.add_argument("--debug-view", choices=sorted(VIEWS), help="write one internal buffer instead of the image")
    r.add_argument("--hdr", metavar="FILE.hdr", help="also write the linear HDR image (Radiance .hdr)")
    r.set_defaults(func=cmd_render)

    i = sub.add_parser("info", help="adapter, features and limits")
    i.add_argument("--json", action="store_true")
    i.set_defaults(func=cmd_info)

    s = sub.add_parser("settings", help="list every setting with its default and valid values")
    s.set_defaults(func=cmd_settings)
    return p


def main(argv=None) -> int:
    from .gpu.device import NoAdapterError
    from .gpu.shaders import ShaderError
    from .scene.images import AssetError
    from .settings import SettingsError

    warnings.showwarning = _warning_printer
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (AssetError, SettingsError, NoAdapterError, ShaderError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
