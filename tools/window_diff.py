"""How much the blended car windows change the built-in scene outside the windows.

    .venv/bin/python tools/window_diff.py BEFORE.png AFTER.png [--dilate N]

BEFORE and AFTER are 1280x720 renders of the built-in scene (``wgpu-cars render``). The window mask is
where the glass is the nearest surface: the scene is rendered once more with the glass opaque and unlit
magenta. Prints the largest per-channel difference outside the mask (and outside the mask grown by N
pixels, for what SSAO's and bloom's neighbourhoods carry across the window edges), and how many pixels
differ at all.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import imageio.v3 as iio  # noqa: E402

from wgpu_cars.renderer import Renderer  # noqa: E402
from wgpu_cars.scene.builtin import cars_scene  # noqa: E402


def window_mask(size=(1280, 720)) -> np.ndarray:
    sc = cars_scene()
    for obj in sc.objects:
        for m in obj.model.materials:
            if m.name == "glass":
                m.alpha_mode, m.unlit, m.base_color = "opaque", True, (1.0, 0.0, 1.0, 1.0)
    hdr = Renderer(size, settings={"bloom.mode": "off"}).render_hdr(sc)
    return (np.abs(hdr[..., 0] - 1.0) < 1e-3) & (hdr[..., 1] < 1e-3) & (np.abs(hdr[..., 2] - 1.0) < 1e-3)


def grow(mask: np.ndarray, n: int) -> np.ndarray:
    out = mask.copy()
    for _ in range(n):
        g = out.copy()
        g[1:] |= out[:-1]
        g[:-1] |= out[1:]
        g[:, 1:] |= out[:, :-1]
        g[:, :-1] |= out[:, 1:]
        out = g
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--dilate", type=int, default=8)
    a = ap.parse_args()
    before = iio.imread(a.before)[..., :3].astype(int)
    after = iio.imread(a.after)[..., :3].astype(int)
    mask = window_mask((before.shape[1], before.shape[0]))
    d = np.abs(before - after).max(axis=2)
    print(f"window pixels: {int(mask.sum())}; pixels that differ: {int((d > 0).sum())}, "
          f"of them inside the windows: {int((d[mask] > 0).sum())}")
    print(f"largest difference inside the windows: {int(d[mask].max()) if mask.any() else 0}")
    print(f"largest difference outside the windows: {int(d[~mask].max())} (pixels > 2 levels: {int((d[~mask] > 2).sum())})")
    big = grow(mask, a.dilate)
    print(f"largest difference more than {a.dilate} px from the windows: {int(d[~big].max())} "
          f"(pixels > 2 levels: {int((d[~big] > 2).sum())})")


if __name__ == "__main__":
    main()
