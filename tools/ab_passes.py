"""Per-pass GPU time of two revisions, A B A B in one process: a fair comparison on a loaded machine.

    .venv/bin/python tools/ab_passes.py main HEAD [--frames 40] [--scene cars|quad|peer] [--size 1280x720] [--set k=v ...]

Each revision is exported with ``git archive`` into a temporary folder as its own package (``wc_a``,
``wc_b``; the shaders beside it), both renderers are built in this process, warmed up, and then render
frames alternately (A B, B A, A B, ...), so both see the same machine load. The times are the renderer's
own per-pass timestamps (what ``--stats`` shows). Printed per pass: the median and minimum of each, and
the median (and quartiles) of B / A over adjacent frame pairs, which is steadier than either median.

``--scene cars``: the built-in scene; ``quad``: the road seen from 1.5 m, filling the screen with one
textured material (fragment-bound); ``peer``: assets/scenes/peer.toml. ``--set`` applies settings to both
(e.g. ``--set preset=high``). A revision may be ``WORKTREE`` for the uncommitted working tree. The last
line is the whole frame (render + read-back, wall clock), the same paired ratio.
"""

from __future__ import annotations

import argparse
import importlib
import shutil
import statistics as st
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def export(rev: str, dest: Path, package: str) -> None:
    dest.mkdir(parents=True)
    if rev == "WORKTREE":
        shutil.copytree(ROOT / "wgpu_cars", dest / package)
        shutil.copytree(ROOT / "shaders_wgsl", dest / "shaders_wgsl")
        return
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "wgpu_cars", "shaders_wgsl"], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=tar, check=True)
    (dest / "wgpu_cars").rename(dest / package)


def scene_of(pkg: str, which: str):
    builtin = importlib.import_module(f"{pkg}.scene.builtin")
    if which == "cars":
        return builtin.cars_scene()
    if which == "peer":
        return importlib.import_module(f"{pkg}.scene").load_scene(ROOT / "assets" / "scenes" / "peer.toml")
    scene = importlib.import_module(f"{pkg}.scene")
    road, _ = builtin.ground_models()
    sc = scene.Scene()
    sc.add("road", road)
    sc.camera = scene.Camera(position=(0, 1.5, 0), target=(10, 0, 0), fov_y=50, near=0.1, far=400)
    return sc


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--scene", choices=("cars", "quad", "peer"), default="cars")
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--set", action="append", default=[], help="a setting for both renderers (repeatable)")
    args = ap.parse_args()
    size = tuple(int(x) for x in args.size.split("x"))
    tmp = Path(tempfile.mkdtemp(prefix="ab_passes_"))
    runs = {}
    try:
        for tag, rev in (("a", args.a), ("b", args.b)):
            export(rev, tmp / tag, f"wc_{tag}")
            sys.path.insert(0, str(tmp / tag))
            renderer = importlib.import_module(f"wc_{tag}.renderer")
            r = renderer.Renderer(size, settings=list(args.set))
            sc = scene_of(f"wc_{tag}", args.scene)
            r.render(sc)
            r.render(sc)  # warm-up: shader JIT, shadow maps
            runs[tag] = (r, sc, {})
        for i in range(args.frames):
            for tag in ("a", "b") if i % 2 == 0 else ("b", "a"):
                r, sc, ms = runs[tag]
                t0 = time.perf_counter()
                r.render(sc)
                ms.setdefault("frame (wall)", []).append((time.perf_counter() - t0) * 1e3)
                for name, p in r.last_stats["passes"].items():
                    if p.get("ran"):
                        ms.setdefault(name, []).append(p["ms"])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    a, b = runs["a"][2], runs["b"][2]
    print(f"A = {args.a}, B = {args.b}: {args.scene} at {size[0]}x{size[1]}, {args.frames} frames each, alternating")
    names = [n for n in dict.fromkeys(list(a) + list(b)) if n != "frame (wall)"] + ["frame (wall)"]
    for name in names:
        line = f"{name:14s}"
        for tag, ms in (("A", a), ("B", b)):
            v = ms.get(name)
            line += f"  {tag} median {st.median(v):7.1f} min {min(v):7.1f}" if v else f"  {tag} {'not run':>24s}"
        if name in a and name in b:
            ratios = [y / x for x, y in zip(a[name], b[name]) if x > 0]
            q = st.quantiles(ratios, n=4)
            line += f"   B/A per pair {st.median(ratios):.3f} ({q[0]:.3f}..{q[2]:.3f})"
        print(line)


if __name__ == "__main__":
    main()
