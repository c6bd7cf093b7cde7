"""Render tests/fixtures/layers_off.py's scene with the checkout whose wgpu_cars is imported (run it with main's
venv to remake the reference of the exact "no layers, no change" golden):

    cd /work/main && .venv/bin/python /path/to/this/tree/tools/layers_off_reference.py --out tests/refs/layers_off.npz

Writes ``ldr`` (the display image, uint8) and ``hdr`` (the linear image as float16, the HDR target's own values).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from fixtures.layers_off import SETTINGS, SIZE, layers_off_scene

from wgpu_cars.renderer import Renderer


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    r = Renderer(SIZE, SETTINGS, cache_dir=False)
    sc = layers_off_scene()
    ldr = r.render(sc)
    hdr = r.render_hdr(sc).astype(np.float16)
    np.savez_compressed(args.out, ldr=ldr, hdr=hdr)
    print(f"wrote {args.out} with {Renderer.__module__} from {sys.modules['wgpu_cars'].__file__}")


if __name__ == "__main__":
    main()
