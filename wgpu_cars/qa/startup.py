"""Cold start: ``wgpu-cars render`` as a new process, from the command to the PNG (``wgpu-cars bench --startup``).

Each run is a fresh Python process, so nothing is warm but the disk: the IBL disk cache (environment cube,
IBL maps, BRDF LUT) and the operating system's file cache. The first run fills the IBL cache and is
reported on its own ("cold cache"); the median of the others is the figure ("warm cache"). A second kind
of process runs the same steps through the Python API and times each phase (import, adapter and device,
scene build, renderer, first frame with its pipelines, PNG write), so the total can be read by phase.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..errors import WgpuCarsError

# the phases of a start, timed inside one fresh process through the public API
_PHASES = r"""
import json, sys, time
t0 = time.perf_counter(); marks = {}
def mark(name):
    marks[name] = round((time.perf_counter() - t0) * 1000.0, 1)
from wgpu_cars.renderer import Renderer
from wgpu_cars.gpu.device import get_gpu
from wgpu_cars import output
from wgpu_cars.app.common import load
mark("import")
gpu = get_gpu(); mark("adapter_and_device")
scene = load(sys.argv[1] or None); mark("scene_build")
r = Renderer(size=(int(sys.argv[2]), int(sys.argv[3])), gpu=gpu); r.resolve_settings(scene); mark("renderer")
img = r.render(scene); mark("first_frame")
output.write_image(sys.argv[4], img); mark("png_write")
first = dict(r.last_stats)
r.render(scene)  # the same frame again: what the first frame paid once
print(json.dumps({"marks": marks, "frame_gpu_ms": first["frame_gpu_ms"], "cpu_prepare_ms": first["cpu_prepare_ms"],
                  "cpu_record_submit_ms": first["cpu_record_submit_ms"],
                  "second_record_submit_ms": r.last_stats["cpu_record_submit_ms"], "second_gpu_ms": r.last_stats["frame_gpu_ms"]}))
"""

TARGET_S = 3.0  # issue 16: the built-in scene with a warm IBL cache, command to PNG
HELP_TARGET_S = 0.5  # issue 25: `wgpu-cars --help`


def _wall(cmd: list[str]) -> tuple[float, str]:
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t
    if p.returncode != 0:  # the start's own one-line error (a bad scene, no adapter), not a traceback here
        last = (p.stderr or p.stdout).strip().splitlines()[-1:] or [f"exit status {p.returncode}"]
        raise WgpuCarsError(f"bench --startup: the start failed: {last[0].removeprefix('error: ')}")
    return wall, p.stdout


def run(scene: str | None, size: tuple[int, int], runs: int = 5, log=print) -> dict:
    """``runs`` warm-cache starts of ``wgpu-cars render`` (after one that fills the cache), and the phases."""
    with tempfile.TemporaryDirectory(prefix="wgpu-cars-startup-") as d:
        png = str(Path(d) / "start.png")
        cmd = [sys.executable, "-m", "wgpu_cars", "render", *([scene] if scene else []), "--size", f"{size[0]}x{size[1]}", "-o", png]
        first, _ = _wall(cmd)
        log(f"first start (fills the IBL disk cache if it was empty): {first:.2f} s")
        walls, phases, helps = [], [], {"wgpu-cars --help": [], "wgpu-cars render --help": []}
        for i in range(runs):  # alternate the CLI, the phase-timing process and --help, so slow spells hit all
            w, _ = _wall(cmd)
            walls.append(w)
            _, out = _wall([sys.executable, "-c", _PHASES, scene or "", str(size[0]), str(size[1]), png])
            phases.append(json.loads(out.strip().splitlines()[-1]))
            for what, args in (("wgpu-cars --help", ["--help"]), ("wgpu-cars render --help", ["render", "--help"])):
                helps[what].append(_wall([sys.executable, "-m", "wgpu_cars", *args])[0])
            log(f"  start {i + 1}/{runs}: {w:.2f} s   phases: {phases[-1]['marks']}   --help {helps['wgpu-cars --help'][-1]:.2f} s, "
                f"render --help {helps['wgpu-cars render --help'][-1]:.2f} s")
    names = list(phases[0]["marks"])
    cumulative = {k: statistics.median(p["marks"][k] for p in phases) for k in names}
    prev, each = 0.0, {}
    for k in names:  # the median mark of each phase minus the previous one's
        each[k] = round(cumulative[k] - prev, 1)
        prev = cumulative[k]
    return {
        "scene": scene or "built-in Cars scene", "size": list(size), "runs": runs,
        "first_start_s": round(first, 3), "warm_starts_s": [round(w, 3) for w in walls],
        "median_s": round(statistics.median(walls), 3), "target_s": TARGET_S,
        "phases_ms": each,
        "first_frame_cpu_prepare_ms": statistics.median(p["cpu_prepare_ms"] for p in phases),
        "first_frame_cpu_record_submit_ms": statistics.median(p["cpu_record_submit_ms"] for p in phases),
        "first_frame_gpu_ms": statistics.median(p["frame_gpu_ms"] for p in phases),
        "second_frame_cpu_record_submit_ms": statistics.median(p["second_record_submit_ms"] for p in phases),
        "second_frame_gpu_ms": statistics.median(p["second_gpu_ms"] for p in phases),
        "help_s": {k: round(statistics.median(v), 3) for k, v in helps.items()}, "help_all_s": {k: [round(x, 3) for x in v]
                                                                                               for k, v in helps.items()},
        "help_target_s": HELP_TARGET_S,
    }


def format_report(r: dict) -> str:
    lines = [f"cold start, {r['scene']} at {r['size'][0]}x{r['size'][1]}: `wgpu-cars render` as a new process, command to PNG",
             f"  warm IBL cache: median {r['median_s']:.2f} s of {r['runs']} ({', '.join(f'{w:.2f}' for w in r['warm_starts_s'])});"
             f" target <= {r['target_s']:g} s: {'met' if r['median_s'] <= r['target_s'] else 'not met'}",
             f"  first start: {r['first_start_s']:.2f} s",
             "  phases (median, API process): " + ", ".join(f"{k} {v:.0f} ms" for k, v in r["phases_ms"].items()),
             f"  first frame: prepare {r['first_frame_cpu_prepare_ms']:.0f} ms (pipelines included), record + submit"
             f" {r['first_frame_cpu_record_submit_ms']:.0f} ms, GPU {r['first_frame_gpu_ms']:.0f} ms;"
             f" the same frame again in that process: record + submit {r['second_frame_cpu_record_submit_ms']:.0f} ms,"
             f" GPU {r['second_frame_gpu_ms']:.0f} ms"]
    for what, sec in r.get("help_s", {}).items():
        met = "met" if sec <= r["help_target_s"] else "not met"
        goal = f"; target <= {r['help_target_s']:g} s: {met}" if what == "wgpu-cars --help" else ""
        lines.append(f"  {what}: median {sec:.2f} s ({', '.join(f'{x:.2f}' for x in r['help_all_s'][what])}){goal}")
    return "\n".join(lines)
