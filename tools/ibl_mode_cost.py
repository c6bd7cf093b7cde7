"""Cost of ibl.mode = fis against the split sum: the built-in scene, frames alternated per configuration in one run.

    python tools/ibl_mode_cost.py [--size 1280x720] [--samples 16,64] [--rounds 3] [--frames 3]

Each round renders every configuration in turn (bench.time_frames: 2 warm-up frames, then ``--frames`` timed), so a
change of the host's load falls on all of them alike; it prints each configuration's median frame and lighting pass
over the rounds (wall ms, and the GPU timer's ms where the adapter has one). docs/accuracy.md, "IBL past the split sum".
"""

from __future__ import annotations

import argparse
import statistics

from wgpu_cars.app.common import load
from wgpu_cars.gpu.device import get_gpu
from wgpu_cars.qa.bench import time_frames
from wgpu_cars.renderer import Renderer


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python tools/ibl_mode_cost.py", description=__doc__.splitlines()[0])
    p.add_argument("--size", default="1280x720")
    p.add_argument("--samples", default="16,64", help="ibl.samples of the fis rows, comma separated")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--frames", type=int, default=3)
    a = p.parse_args(argv)
    size = tuple(int(x) for x in a.size.lower().split("x"))
    scene = load(None)
    gpu = get_gpu()
    cfgs = [("split_sum", {})] + [(f"fis/{n}", {"ibl.mode": "fis", "ibl.samples": int(n)}) for n in a.samples.split(",")]
    renderers = {name: Renderer(size=size, settings=ov, gpu=gpu) for name, ov in cfgs}
    frame = {name: [] for name, _ in cfgs}
    lighting = {name: [] for name, _ in cfgs}
    for k in range(a.rounds):
        for name, _ in cfgs:
            wall, _, per = time_frames(renderers[name], scene, a.frames)
            frame[name].append(wall)
            lighting[name].append(per.get("lighting", float("nan")))
            print(f"round {k} {name}: frame {wall:.1f} ms, lighting pass {per.get('lighting', float('nan')):.1f} ms", flush=True)
    for name, _ in cfgs:
        f, li = statistics.median(frame[name]), statistics.median(lighting[name])
        # the ratio to the split sum within each round (the same load), then its median over the rounds
        rf = statistics.median(a / b for a, b in zip(frame[name], frame["split_sum"]))
        rl = statistics.median(a / b for a, b in zip(lighting[name], lighting["split_sum"]))
        print(f"{name}: frame median {f:.1f} ms (rounds {[round(x) for x in frame[name]]}), lighting pass median {li:.1f} ms; "
              f"per-round ratio to split_sum, median: frame {rf:.2f}, lighting pass {rl:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
