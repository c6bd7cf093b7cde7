"""``wgpu-cars render``: one frame of a scene, a model or the built-in scene, to an image (and its stats)."""

from __future__ import annotations

from .. import output
from ..errors import OutputError
from ..renderer import debug_view_names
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


def cmd_render(args) -> int:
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
                        "(default out/render.png)")
    p.add_argument("--stats", metavar="FILE.json", help="write per-pass timing, culling and skipped passes of the -o frame as JSON")
    p.add_argument("--debug-view", metavar="NAME", help="write one internal buffer instead of the image: " + ", ".join(debug_view_names()))
    p.add_argument("--hdr", metavar="FILE.hdr", help="also write the linear HDR image (Radiance .hdr, or .npy float32)")
    p.set_defaults(func=cmd_render)
