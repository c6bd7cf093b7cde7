"""``wgpu-cars bench --materials``: what each glTF material extension costs a frame, used and unused.

One scene: a row of spheres on a floor under a shadowed sun and the procedural sky (IBL), SSAO and bloom on, the
renderer's defaults otherwise. Configurations:

* ``base``: every sphere a plain metallic-roughness material;
* one per extension (``clearcoat``, ``sheen``, ``specular_color``, ``transmission``) and ``all``: every sphere
  with it;
* ``<extension> unused``: the base spheres in view and, out of view, one more sphere with the extension: the
  scene has the feature, the frame does not draw it. It must cost nothing: the same targets and the same
  pipelines as ``base`` (checked: the frame graph's resources and ran passes, the pipeline cache's programs) and
  a frame time equal to ``base``'s within noise.

Timing: each configuration is timed against ``base`` in paired frames (base, config, config, base, ...: one
wall-clock frame each, record, submit and wait, no read-back); the cost is the median of the per-pair ratios
(a load that changes between pairs cancels), with their quartiles as its spread, next to the medians of each side
and of the per-pass GPU times; ``base`` against itself gives the noise of the run. The machine may be shared with
other work: read differences within the base's own quartiles as noise.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from ..scene import Camera, Light, Material, Model, Scene, procedural_sky, transform
from ..scene import primitives as P
from ..scene.material import Clearcoat, Sheen, SpecularColor, Transmission

LAYERS = {
    "clearcoat": {"clearcoat": Clearcoat(1.0, 0.05)},
    "sheen": {"sheen": Sheen((0.9, 0.7, 0.5), 0.4)},
    "specular_color": {"specular_color": SpecularColor((1.0, 0.6, 0.4), 0.8)},
    "transmission": {"transmission": Transmission(1.0, 1.5, 0.2, (0.8, 0.9, 0.85), 0.5)},
}
LAYERS["all"] = {k: v for d in LAYERS.values() for k, v in d.items()}
COLOURS = [(0.8, 0.1, 0.1), (0.1, 0.5, 0.8), (0.9, 0.8, 0.2), (0.2, 0.7, 0.3), (0.6, 0.3, 0.8)]


def scene(layers: dict | None = None, unused: dict | None = None) -> Scene:
    """The spheres with ``layers`` on every one (None: plain), and ``unused`` on one more sphere out of view."""
    sc = Scene(name="materials", ambient=(0.03, 0.03, 0.03))
    for i, c in enumerate(COLOURS):
        m = Material(f"m{i}", base_color=(*c, 1.0), roughness=0.35, metallic=0.3 if i % 2 else 0.0, **(layers or {}))
        sc.add(f"s{i}", Model.single(f"s{i}", P.sphere(0.45, 48, 24), m), transform((i * 1.0 - 2.0, 0.45, 0.0)))
    sc.add("floor", Model.single("floor", P.plane((12.0, 12.0)), Material("floor", base_color=(0.4, 0.4, 0.42, 1.0), roughness=0.8)))
    if unused:
        m = Material("hidden", base_color=(0.5, 0.5, 0.5, 1.0), **unused)
        sc.add("hidden", Model.single("hidden", P.sphere(0.45, 48, 24), m), transform((0.0, 0.45, 40.0)))  # behind the camera
    sc.lights = [Light("directional", direction=(-0.4, -0.8, -0.45), intensity=3.0, cast_shadows=True)]
    sc.camera = Camera(position=(0.0, 1.6, 4.2), target=(0.0, 0.35, 0.0), fov_y=45.0, near=0.1, far=100.0)
    sc.environment = procedural_sky(256)
    return sc


def _frame_ms(renderer, sc, frames: int) -> tuple[float, dict]:
    walls, per = [], {}
    for _ in range(frames):
        t0 = time.perf_counter()
        renderer.render_texture(sc)
        renderer.timer.wait_idle()
        walls.append((time.perf_counter() - t0) * 1e3)
        for k, v in renderer.last_stats["passes"].items():
            if v["ran"]:
                per.setdefault(k, []).append(v["ms"])
    return statistics.median(walls), {k: statistics.median(v) for k, v in per.items()}


def run(size=(960, 540), frames: int = 5, rounds: int = 3, gpu=None, log=print) -> dict:
    from ..renderer import Renderer  # noqa: PLC0415

    def renderer():
        return Renderer(size, gpu=gpu)

    base_sc = scene()
    configs = [(name, scene(layers)) for name, layers in LAYERS.items()]
    configs += [(f"{name} unused", scene(unused=layers)) for name, layers in LAYERS.items()]
    rb = renderer()
    rb.render_texture(base_sc)  # warm-up: pipelines, IBL
    base_struct = _used_programs(rb, base_sc)
    rows = []
    # the noise of the run: base against base
    noise = _alternate(rb, base_sc, renderer(), base_sc, frames, rounds)
    rows.append({"config": "base (against itself)", "base_ms": noise["a_ms"], "ms": noise["b_ms"], "delta_ms": noise["delta_ms"],
                 "delta_pct": noise["delta_pct"], "ratio_quartiles": noise["ratio_quartiles"], "passes_ms": noise["b_passes"],
                 "same_pipelines_and_targets": True})
    log(_line(rows[-1]))
    for name, sc in configs:
        r = renderer()
        r.render_texture(sc)
        res = _alternate(rb, base_sc, r, sc, frames, rounds)
        st = _used_programs(r, sc)
        same = st == base_struct
        rows.append({"config": name, "base_ms": res["a_ms"], "ms": res["b_ms"], "delta_ms": res["delta_ms"], "delta_pct": res["delta_pct"],
                     "ratio_quartiles": res["ratio_quartiles"], "passes_ms": res["b_passes"], "base_passes_ms": res["a_passes"],
                     "same_pipelines_and_targets": same,
                     "targets": [x for x in st["resources"] if x not in base_struct["resources"]],
                     "passes_run": [x for x in st["ran"] if x not in base_struct["ran"]]})
        log(_line(rows[-1]))
    return {"size": list(size), "frames": frames, "rounds": rounds, "rows": rows,
            "note": "paired frames on a machine that may be shared: differences within the base's own quartiles are noise"}


def _used_programs(renderer, sc) -> dict:
    """The frame's graph resources, ran passes, and the set of pipelines its passes set (by their program keys)."""
    from ..gpu import pipelines  # noqa: PLC0415

    seen = []
    orig = pipelines.RenderProgram.pipeline

    def spy(self, device, cache=pipelines.CACHE):
        seen.append(self)
        return orig(self, device, cache)

    pipelines.RenderProgram.pipeline = spy
    try:
        renderer.render_texture(sc)
    finally:
        pipelines.RenderProgram.pipeline = orig
    d = renderer.last_graph.describe()
    return {"resources": sorted(d["resources"]), "ran": list(d["ran"]), "programs": frozenset(seen)}


def _alternate(ra, sa, rb, sb, frames: int, rounds: int) -> dict:
    """Paired frames, A B B A in each of ``frames x rounds`` pairs: the median of the per-pair ratios B / A (a load
    that changes between pairs cancels; the quartiles of the ratios are its spread) and the medians of each side."""
    a, b, ratios, pa, pb = [], [], [], {}, {}
    for i in range(frames * rounds):
        order = ((ra, sa, a, pa), (rb, sb, b, pb)) if i % 2 == 0 else ((rb, sb, b, pb), (ra, sa, a, pa))
        for r, sc, walls, per in order:
            ms, passes = _frame_ms(r, sc, 1)
            walls.append(ms)
            for k, v in passes.items():
                per.setdefault(k, []).append(v)
        ratios.append(b[-1] / a[-1])
    q1, med, q3 = (float(x) for x in np.percentile(ratios, [25, 50, 75]))
    am, bm = statistics.median(a), statistics.median(b)
    return {"a_ms": round(am, 2), "b_ms": round(bm, 2), "delta_ms": round(am * (med - 1.0), 2), "delta_pct": round(100.0 * (med - 1.0), 1),
            "ratio_quartiles": [round(q1, 3), round(q3, 3)],
            "a_passes": {k: round(statistics.median(v), 2) for k, v in pa.items()},
            "b_passes": {k: round(statistics.median(v), 2) for k, v in pb.items()}}


def _line(row: dict) -> str:
    extra = ""
    if row.get("targets"):
        extra += f"  + targets {', '.join(row['targets'])}"
    if row.get("passes_run"):
        extra += f"  + passes {', '.join(row['passes_run'])}"
    same = "same pipelines and targets as base" if row["same_pipelines_and_targets"] else "own pipelines"
    q = row.get("ratio_quartiles", [math.nan, math.nan])
    return (f"{row['config']:<26} {row['ms']:8.1f} ms  (base {row['base_ms']:7.1f}; paired {row['delta_pct']:+5.1f}%, "
            f"quartiles {100 * (q[0] - 1):+.1f}..{100 * (q[1] - 1):+.1f}%)  {same}{extra}")


def format_table(report: dict) -> str:
    w, h = report["size"]
    lines = [f"material extensions, {w}x{h}, {report['frames'] * report['rounds']} paired frames per configuration (median ratio):"]
    lines += ["  " + _line(r) for r in report["rows"]]
    passes = ("gbuffer", "lighting", "transparent", "backdrop")
    lines.append("  per-pass GPU ms (base -> config): " + ", ".join(passes))
    for r in report["rows"][1:]:
        b, c = r.get("base_passes_ms", {}), r["passes_ms"]
        cells = [f"{p} {b.get(p, 0.0):.1f}->{c.get(p, 0.0):.1f}" for p in passes if p in b or p in c]
        lines.append(f"    {r['config']:<24} " + "  ".join(cells))
    lines.append("  " + report["note"])
    return "\n".join(lines)
