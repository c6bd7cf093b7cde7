"""The cost of posing (``Scene.at``) and loading animated glTF files, by the number of animated nodes.

    .venv/bin/python tools/animation_bench.py [N ...]      (default 10 100 1000)

Each file (built by hand with tests/fixtures/gltf_builder.py into a temporary folder) has N nodes under one
root, each with a one-triangle mesh and one rotation channel of 9 LINEAR keys (a full turn in 2 s). Prints the
load time and the median and minimum of 7 calls of ``Scene.at`` at different times (after one warm-up call,
which makes the part models). CPU only; on a shared machine the numbers are rough.
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from fixtures.gltf_builder import Gltf  # noqa: E402

from wgpu_cars.scene import Scene  # noqa: E402
from wgpu_cars.scene.gltf import load_gltf  # noqa: E402


def build(n: int, path: Path) -> Path:
    g = Gltf()
    tri = g.mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0]], [0, 1, 2], NORMAL=[[0, 0, 1]] * 3)
    kids = [g.node(root=False, mesh=tri, translation=[i * 1.5, 0, 0]) for i in range(n)]
    g.node(children=kids)
    times = np.linspace(0.0, 2.0, 9)
    keys = [[0.0, 0.0, math.sin(a / 2), math.cos(a / 2)] for a in np.linspace(0.0, 2 * math.pi, 9)]
    for k in kids:
        g.animate(k, "rotation", times, keys)
    return g.write(path)


def main(counts) -> None:
    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory() as tmp:
        for n in counts:
            path = build(n, Path(tmp) / f"nodes{n}.gltf")
            t0 = time.perf_counter()
            model = load_gltf(path)
            load_s = time.perf_counter() - t0
            sc = Scene()
            sc.add("m", model)
            sc.at(0.1)
            ts = []
            for i in range(7):
                t0 = time.perf_counter()
                sc.at(0.1 + 0.2 * i)
                ts.append(time.perf_counter() - t0)
            print(f"{n:6d} animated nodes: load {load_s * 1e3:7.0f} ms, Scene.at median {np.median(ts) * 1e3:7.2f} ms "
                  f"(min {min(ts) * 1e3:.2f})")


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [10, 100, 1000])
