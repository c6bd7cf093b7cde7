"""``wgpu-cars truth SCENE -o truth.exr``: the path-traced truth of a scene (wgpu_cars/qa/truth, docs/truth.md).

The output's R, G, B is the integral ``--integral`` names (``full``, path traced, by default; ``direct``:
what the raster claims to compute). An ``.exr`` also holds the layers ``direct``, ``full``, ``gi`` (full -
direct), ``ambient`` (environment and emission only), ``noise`` (the standard error of the R, G, B, from
the two half-sample renders), ``ao.Y`` (ray-traced ambient visibility within ``ssao.radius``), ``sun.Y``
(the sun's visibility) and ``normal``. ``.hdr``/``.npy`` hold the R, G, B only; ``.png``/``.jpg`` are
tone-mapped as the renderer's tonemap pass does (operator, exposure and encoding from the settings, no bloom).
"""

from __future__ import annotations

import json

import numpy as np

from ... import output, progress
from ...app.common import load, parse_size
from ...errors import SettingsError
from ..reference.tonemap import tonemap_pass
from . import export, resolved_settings

FORMATS = output.EXR + output.LINEAR + output.LDR


def write_truth(path, t, integral: str, settings) -> None:
    rgb = t.rgb(integral)
    suffix = str(path).lower().rsplit(".", 1)[-1]
    if suffix == "exr":
        ch = {c: rgb[..., i] for i, c in enumerate("RGB")}
        se = 0.5 * np.abs(t.rgb(integral, "a") - t.rgb(integral, "b"))
        for layer, img in (("full", t.rgb("full")), ("direct", t.rgb("direct")), ("gi", t.rgb("gi")), ("ambient", t.rgb("ambient")),
                           ("noise", se), ("normal", t.normal * t.hit[..., None])):
            ch.update({f"{layer}.{c}": img[..., i] for i, c in enumerate("RGB")})
        ch["ao.Y"] = t.channel("ao")
        ch["sun.Y"] = t.channel("sun")
        output.write_exr(path, ch)
    elif "." + suffix in output.LINEAR:
        output.write_image(path, rgb.astype(np.float32))
    else:
        output.write_image(path, tonemap_pass(rgb, settings.tonemap.operator, settings.output.encoding, settings.tonemap.exposure))


def cmd_truth(args) -> int:
    outs = [("-o", args.output, FORMATS), ("--json", args.json, output.JSON)]
    output.check_outputs(outs, inputs=[args.scene])
    scene = load(args.scene)
    paths = output.check_outputs(outs, inputs=[args.scene, *scene.input_files()])
    if args.spp < 2 or args.spp % 2:
        raise SettingsError(f"--spp must be even and at least 2 (two half-sample renders), got {args.spp}")
    settings = resolved_settings(scene, list(args.set))
    from . import backend  # noqa: PLC0415  Mitsuba: only now
    from .render import render  # noqa: PLC0415

    print(f"truth: {backend.describe()}", flush=True)
    ts = export(scene, settings, args.size)
    for note in ts.notes:
        print(f"  note: {note}")
    bar = progress.bar(None, "truth passes", unit="pass")
    try:
        t = render(ts, spp=args.spp, max_depth=1 if args.integral == "direct" and args.direct_only else args.max_depth,
                   use_cache=not args.no_cache, progress=bar)
    finally:
        bar.close()
    noise = {k: t.noise(k) for k in ("full", "direct")}
    full, direct = t.rgb("full"), t.rgb("direct")
    gi = float(np.mean(full - direct)) / max(float(np.mean(full)), 1e-12)
    print(f"{ts.width}x{ts.height}, {t.spp} spp, {ts.triangles} triangles, {len(ts.lights)} lights: "
          f"{t.seconds:.1f} s{' (cached)' if t.cached else ''}")
    print(f"  noise (standard error of the mean, relative): full {noise['full']['rel_rmse']:.4f} RMS, "
          f"direct {noise['direct']['rel_rmse']:.4f} RMS; per pixel p99 {noise['full']['rel_p99']:.3f}")
    print(f"  interreflection (full - direct): {100 * gi:.1f} % of the mean radiance")
    if "-o" in paths:
        write_truth(paths["-o"], t, args.integral, settings)
        print(f"wrote {paths['-o']}")
    if "--json" in paths:
        report = {"size": [ts.width, ts.height], "spp": t.spp, "seconds": round(t.seconds, 2), "cached": t.cached, "variant": t.variant,
                  "digest": t.digest, "triangles": ts.triangles, "lights": len(ts.lights), "noise": noise, "gi_fraction": gi,
                  "notes": ts.notes, "settings": json.loads(json.dumps(settings.to_dict(), default=str))}
        print(f"wrote {output.write_json(paths['--json'], report)}")
    return 0


def add_arguments(p) -> None:
    p.add_argument("scene", nargs="?", help="scene .toml, a model (OBJ, glTF, ...) or 'builtin' (the default)")
    p.add_argument("-o", "--output", default=None, metavar="OUT", help=f"the truth image ({', '.join(FORMATS)})")
    p.add_argument("--size", type=parse_size, default=(640, 360), help="WxH (default 640x360)")
    p.add_argument("--spp", type=int, default=64, help="samples per pixel, even: two halves of spp/2 give the noise (default 64)")
    p.add_argument("--integral", choices=("full", "direct"), default="full",
                   help="what R, G, B hold: full (path traced) or direct (direct + environment light, exact visibility)")
    p.add_argument("--max-depth", type=int, default=4, help="path vertices of the full integral (default 4)")
    p.add_argument("--direct-only", action="store_true", help="with --integral direct: trace one vertex only (faster; no gi layer)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a render setting (repeatable), as for render: ibl.multiscatter, environment.*, ssao.radius, ...")
    p.add_argument("--json", metavar="OUT", help="write the noise, time and notes as JSON")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the truth's disk cache")
    p.set_defaults(func=cmd_truth)
