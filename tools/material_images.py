"""Figures of docs/formats-gltf.md's material extensions section.

    .venv/bin/python tools/material_images.py render out/mat-after            # this tree
    (cd /work/main && .venv/bin/python /this/tree/tools/material_images.py render out/mat-before)   # main, before
    .venv/bin/python tools/material_images.py compose out/mat-before out/mat-after

``render`` writes ``racer.png`` (a close-up of the built-in scene's racer: its lacquered paint and its glass) with
whatever wgpu_cars the interpreter imports, and, where that checkout has the extensions, ``spheres.png``: five
spheres under the procedural sky and a sun, in front of a chequered wall, each with one extension (none, clear
coat, sheen, specular colour, transmission with a volume). ``compose`` writes docs/img/materials/: the racer before
and after, one above the other, and the spheres.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "img" / "materials"


def racer(out: Path) -> None:
    # imported here: the script also runs under another checkout (main, for the "before" panel)
    from wgpu_cars.app.common import load  # noqa: PLC0415
    from wgpu_cars.renderer import Renderer  # noqa: PLC0415
    from wgpu_cars.scene import Camera  # noqa: PLC0415

    sc = load(None)
    car = next(o for o in sc.objects if "racer" in o.model.name)
    lo, hi = car.world_aabbs()
    c = (lo[0] + hi[0]) / 2
    cam = Camera(position=tuple(c + np.array([3.2, 1.6, 4.4])), target=tuple(c + np.array([0.0, -0.1, 0.0])), fov_y=30.0, near=0.1,
                 far=300.0)
    Image.fromarray(Renderer((640, 360)).render(sc, camera=cam)[..., :3]).save(out / "racer.png")


def spheres(out: Path) -> None:
    try:
        from wgpu_cars.scene.material import Clearcoat, Sheen, SpecularColor, Transmission  # noqa: PLC0415 (main has none)
    except ImportError:
        print("this checkout has no material extensions: spheres.png not made")
        return
    from wgpu_cars.renderer import Renderer  # noqa: PLC0415
    from wgpu_cars.scene import Camera, Light, Material, Model, Scene, TextureRef, procedural_sky, transform  # noqa: PLC0415
    from wgpu_cars.scene import primitives as P  # noqa: PLC0415

    red = (0.6, 0.05, 0.04, 1.0)
    mats = [("none", Material("none", base_color=red, roughness=0.45)),
            ("clear coat", Material("coat", base_color=red, roughness=0.45, clearcoat=Clearcoat(1.0, 0.03))),
            ("sheen", Material("sheen", base_color=(0.15, 0.02, 0.04, 1.0), roughness=0.9, sheen=Sheen((1.0, 0.6, 0.6), 0.35))),
            ("specular colour", Material("spec", base_color=(0.05, 0.05, 0.05, 1.0), roughness=0.3,
                                         specular_color=SpecularColor((12.0, 6.0, 1.0), 1.0))),
            ("transmission", Material("glass", base_color=(0.9, 0.95, 1.0, 1.0), roughness=0.08,
                                      transmission=Transmission(1.0, 1.5, 0.9, (0.55, 0.8, 0.7), 1.0)))]
    checker = (np.indices((8, 8)).sum(axis=0) % 2)[..., None] * np.array([200, 200, 200, 255]) + np.array([30, 30, 30, 0])
    checker = np.kron(checker, np.ones((16, 16, 1))).astype(np.uint8)
    sc = Scene(name="spheres", ambient=(0.02, 0.02, 0.02))
    for i, (_, m) in enumerate(mats):
        sc.add(m.name, Model.single(m.name, P.sphere(0.42, 64, 32), m), transform((i * 1.0 - 2.0, 0.45, 0.0)))
    wall = Material("wall", base_color=(1, 1, 1, 1), roughness=0.9, textures={"base_color": TextureRef("checker", checker)})
    sc.add("wall", Model.single("wall", P.plane((7.0, 2.5)), wall), transform((0.0, 1.0, -1.0), (90, 0, 0)))
    sc.add("floor", Model.single("floor", P.plane((8.0, 4.0)), Material("floor", base_color=(0.35, 0.35, 0.37, 1.0), roughness=0.7)))
    sc.lights = [Light("directional", direction=(-0.5, -0.7, -0.5), intensity=3.0, cast_shadows=True)]
    sc.camera = Camera(position=(0.0, 0.7, 3.6), target=(0.0, 0.55, 0.0), fov_y=34.0, near=0.1, far=100.0)
    sc.environment = procedural_sky(256)
    Image.fromarray(Renderer((960, 300)).render(sc)[..., :3]).save(out / "spheres.png")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("render")
    r.add_argument("out")
    c = sub.add_parser("compose")
    c.add_argument("before")
    c.add_argument("after")
    args = ap.parse_args()
    if args.cmd == "render":
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        racer(out)
        spheres(out)
        print(f"wrote {out} with {sys.modules['wgpu_cars'].__file__}")
        return
    OUT.mkdir(parents=True, exist_ok=True)
    a, b = Image.open(Path(args.before) / "racer.png"), Image.open(Path(args.after) / "racer.png")
    both = Image.new("RGB", (a.width, a.height + b.height))
    both.paste(a, (0, 0))
    both.paste(b, (0, a.height))
    both.save(OUT / "racer_before_after.png")
    Image.open(Path(args.after) / "spheres.png").save(OUT / "spheres.png")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
