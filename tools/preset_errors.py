"""FLIP of every preset (and the defaults) against its reference, for two revisions: what a change does to the error.

    .venv/bin/python tools/preset_errors.py main HEAD [--size 640x360] [--scene cars|peer]

Each revision is exported as its own package (as tools/ab_passes.py does) and runs ``bench``'s own error code
(``Bench.reference`` and ``Bench.errors``: mean FLIP and its 99th percentile on the display image against the
reference of that revision, every knob at its most accurate value and 2x supersampling). ``bench --quick --json``
reports the same errors at 640x360 among its other figures; this runs only these. A revision may be ``WORKTREE``.
"""

from __future__ import annotations

import argparse
import importlib
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ab_passes import ROOT, export, scene_of


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--size", default="640x360")
    ap.add_argument("--scene", choices=("cars", "peer"), default="cars")
    args = ap.parse_args()
    size = tuple(int(x) for x in args.size.split("x"))
    tmp = Path(tempfile.mkdtemp(prefix="preset_errors_"))
    rows = {}
    try:
        for tag, rev in (("a", args.a), ("b", args.b)):
            export(rev, tmp / tag, f"wc_{tag}")
            sys.path.insert(0, str(tmp / tag))
            bench = importlib.import_module(f"wc_{tag}.qa.bench")
            presets = importlib.import_module(f"wc_{tag}.settings").PRESETS
            b = bench.Bench(scene_of(f"wc_{tag}", args.scene), size, 1, True, log=lambda s: None)
            b.reference()
            for name, ov in [("defaults", {})] + [(p, {"preset": p}) for p in presets]:
                e = b.errors(ov)
                rows.setdefault(name, {})[tag] = (e["flip"], e["flip_p99"])
                print(f"{rev:>10} {name:<9} FLIP {e['flip']:.4f}  p99 {e['flip_p99']:.3f}", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"\nA = {args.a}, B = {args.b}: {args.scene} at {size[0]}x{size[1]}, each against its own reference")
    for name, r in rows.items():
        (fa, pa), (fb, pb) = r["a"], r["b"]
        print(f"  {name:<9} FLIP A {fa:.4f}  B {fb:.4f}  ({'no worse' if fb <= fa else 'worse'}: B - A {fb - fa:+.5f})"
              f"   p99 A {pa:.3f}  B {pb:.3f}")


if __name__ == "__main__":
    _ = ROOT
    main()
