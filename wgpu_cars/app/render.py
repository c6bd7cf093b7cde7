"""``wgpu-cars render``: one frame of a scene, a model or the built-in scene, to an image (and its stats)."""

from __future__ import annotations

import sys
from pathlib import Path

from .. import data as data_outputs
from .. import output
from ..errors import OutputError, SettingsError
from ..frame import views as debug_views
from ..frame.ids import IdTable
from .common import add_animation_options, add_render_options, apply_camera, camera_request, load, make_renderer, pose_for_args


def render_outputs(args) -> list:
    """``render``'s outputs as (option, path, formats) for :func:`wgpu_cars.output.check_outputs`."""
    return [("-o", args.output, output.IMAGE), ("--hdr", args.hdr, output.LINEAR), ("--stats", args.stats, output.JSON)]


def stats_json(last_stats: dict, scene) -> dict:
    """``--stats``: the frame's stats, with one shape whatever the files held.

    ``notes`` is always the frame graph's object (resource -> why it was folded away or not made), and
    ``warnings`` always a list: one line per unsupported feature the scene's model files had (each also
    printed as a warning), empty when there were none.
    """
    stats = dict(last_stats)
    stats["notes"] = dict(stats.get("notes") or {})
    stats["warnings"] = list(scene.warnings)
    return stats


def parse_classes(text):
    """``--classes car,wheel,road``: the semantic ids 1, 2, 3 ... in that order (None: the scene's names, sorted)."""
    if text is None:
        return None
    names = [x.strip() for x in str(text).split(",") if x.strip()]
    if not names:
        raise SettingsError(f"--classes {text!r}: expected class names separated by commas (they get ids 1, 2, ...)")
    return names


def data_paths(args, names, ids_16bit: bool) -> dict:
    """``{what: Path}`` of every file ``render --outputs`` writes into the ``-o`` folder, each checked."""
    folder = Path(args.output)
    if folder.suffix.lower() in output.FORMATS and not folder.is_dir():
        raise OutputError(f"-o {folder}: with --outputs, -o is a folder for the files ({', '.join(names)}, camera.json); "
                          f"give a folder name such as {folder.with_suffix('')}/")
    files = data_outputs.file_names(names, "", ids_16bit)
    fmt = {".png": (".png",), ".exr": output.EXR, ".json": output.JSON}
    outs = [(f"--outputs {n}", folder / f, fmt[Path(f).suffix]) for n, f in files.items()]
    outs += [("--stats", args.stats, output.JSON)]
    return outs


def cmd_render_data(args) -> int:
    """``render --outputs ...``: each output in its lossless file in the ``-o`` folder, and camera.json."""
    names = data_outputs.parse_outputs(args.outputs, "--outputs")
    if args.debug_view or args.hdr:
        raise OutputError(f"--outputs: give {'--debug-view' if args.debug_view else '--hdr'} without --outputs (or add 'hdr' to them)")
    classes = parse_classes(args.classes)
    request = camera_request(args)
    output.check_outputs(data_paths(args, names, True), inputs=[args.scene])  # before loading anything
    scene = load(args.scene)
    apply_camera(scene, request, args.size, args.scene or "the built-in scene")
    posed = pose_for_args(args, scene)
    ids_16bit = data_outputs.ids_fit_16bit(IdTable.build(posed)) if "instance" in names else True
    paths = output.check_outputs(data_paths(args, names, ids_16bit), inputs=[args.scene, *scene.input_files()])
    renderer = make_renderer(args, scene)
    cam = posed.camera or posed.frame_camera()
    previous = nxt = None
    if not (args.fps > 0 and args.fps <= 1000):
        raise SettingsError(f"--fps {args.fps:g}: expected frames per second in (0, 1000]")
    if any(n in names for n in ("motion", "motion_next")) and args.time is None:
        print("note: motion is 0 everywhere: one still frame has no previous or next frame (give --time with an animation, "
              "or use batch)", file=sys.stderr)
    if any(n in names for n in ("motion", "motion_next")) and args.time is not None:
        dt = 1.0 / args.fps
        previous = (pose_for_args(args, scene, args.time - dt), cam)
        nxt = (pose_for_args(args, scene, args.time + dt), cam)
    d = renderer.render(posed, cam, outputs=names, layer=args.layer, previous=previous, next=nxt, classes=classes)
    for name, raw in data_outputs.files(d).items():
        what = "--outputs camera" if name == "camera.json" else f"--outputs {name.split('.')[0]}"
        output.write_bytes(paths[what], raw)
    w, h = args.size
    print(f"wrote {', '.join(p.name for k, p in paths.items() if k != '--stats')} in {Path(args.output)} ({w}x{h}, "
          f"{renderer.last_stats['frame_gpu_ms']:.1f} ms GPU)")
    if "--stats" in paths:
        print(f"wrote {output.write_json(paths['--stats'], stats_json(renderer.last_stats, posed))}")
    return 0


def cmd_render(args) -> int:
    if getattr(args, "outputs", None) is not None:
        return cmd_render_data(args)
    for flag in ("classes",):
        if getattr(args, flag, None) is not None:
            raise SettingsError(f"--{flag}: goes with --outputs (render data)")
    if getattr(args, "layer", "opaque") != "opaque":
        raise SettingsError("--layer: goes with --outputs (render data)")
    outs = render_outputs(args)
    output.check_outputs(outs, inputs=[args.scene])  # before loading anything: a bad path fails at once
    linear = output.is_linear(args.output)
    if linear and args.debug_view:
        raise OutputError(f"-o {args.output}: --debug-view writes an 8-bit view; use {', '.join(output.LDR)}")
    request = camera_request(args)  # a bad camera option fails before anything loads
    scene = load(args.scene)
    apply_camera(scene, request, args.size, args.scene or "the built-in scene")
    paths = output.check_outputs(outs, inputs=[args.scene, *scene.input_files()])
    posed = pose_for_args(args, scene)
    renderer = make_renderer(args, scene)
    scene = posed
    img = renderer.render_hdr(scene) if linear else renderer.render(scene, debug_view=args.debug_view)
    stats = stats_json(renderer.last_stats, scene)  # the stats of the frame -o gets, whatever --hdr renders after it
    if args.time is not None or args.animation is not None:
        stats["animation"] = {"name": args.animation, "time": args.time or 0.0, "loop": bool(args.loop)}
    out = output.write_image(paths["-o"], img)
    print(f"wrote {out} ({img.shape[1]}x{img.shape[0]}, {stats['frame_gpu_ms']:.1f} ms GPU)")
    if "--hdr" in paths:
        hdr = img if linear else renderer.render_hdr(scene)
        print(f"wrote {output.write_image(paths['--hdr'], hdr)}")
    if "--stats" in paths:
        print(f"wrote {output.write_json(paths['--stats'], stats)}")
    return 0


def add_arguments(p) -> None:
    add_render_options(p)
    add_animation_options(p)
    p.add_argument("-o", "--output", default="out/render.png",
                   help="output image, format from the extension: .png, .jpg/.jpeg (tone-mapped), .hdr, .npy (linear radiance) "
                        "(default out/render.png); with --outputs, a folder for the data files")
    p.add_argument("--stats", metavar="FILE.json", help="write per-pass timing, culling and skipped passes of the -o frame as JSON")
    p.add_argument("--debug-view", metavar="NAME", help="write one internal buffer instead of the image: " + ", ".join(debug_views.names()))
    p.add_argument("--hdr", metavar="FILE.hdr", help="also write the linear HDR image (Radiance .hdr, or .npy float32)")
    g = p.add_argument_group("render data (docs/data.md)")
    g.add_argument("--outputs", metavar="LIST", help="write these outputs into the -o folder, each lossless (EXR floats, 16-bit PNG "
                                                     "ids), with camera.json: " + ",".join(data_outputs.OUTPUTS))
    g.add_argument("--layer", choices=data_outputs.LAYERS, default="opaque",
                   help="which surface a pixel's data belongs to: the nearest opaque one (default) or the first, blended ones included")
    g.add_argument("--classes", metavar="NAMES", help="semantic class ids 1, 2, ... for these class names, in order "
                                                      "(default: the scene's class names, sorted)")
    g.add_argument("--fps", type=float, default=24.0, help="with --time: motion points to the frames 1/FPS s before and after "
                                                           "(default 24)")
    p.set_defaults(func=cmd_render)
