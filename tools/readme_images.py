"""Render the pictures of the README and docs/techniques.md into docs/img/ (small JPEG contact sheets).

    .venv/bin/python tools/readme_images.py [--demo-only]

Every sheet is the built-in scene (or a sphere sweep) with one setting varied,
labelled; together they stay well under 1 MB.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from PIL import Image, ImageDraw  # noqa: E402  (Pillow comes with imageio)

from wgpu_cars.renderer import Renderer  # noqa: E402
from wgpu_cars.scene import Camera, Material, Model, Scene, procedural_sky  # noqa: E402
from wgpu_cars.scene import primitives as P  # noqa: E402
from wgpu_cars.scene.builtin import cars_scene  # noqa: E402
from wgpu_cars.scene.scene import transform  # noqa: E402

OUT = ROOT / "docs" / "img"
TILE = (384, 216)


def label(img: np.ndarray, text: str) -> np.ndarray:
    im = Image.fromarray(img[..., :3])
    d = ImageDraw.Draw(im)
    w = d.textlength(text) if hasattr(d, "textlength") else 8 * len(text)
    d.rectangle([0, 0, w + 10, 16], fill=(0, 0, 0))
    d.text((5, 2), text, fill=(255, 255, 255))
    return np.asarray(im)


def sheet(name: str, tiles: list, cols: int) -> Path:
    rows = [tiles[i : i + cols] for i in range(0, len(tiles), cols)]
    blank = np.zeros_like(tiles[0])
    rows = [np.concatenate(r + [blank] * (cols - len(r)), axis=1) for r in rows]
    img = np.concatenate(rows, axis=0)
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"{name}.jpg"
    Image.fromarray(img).save(path, quality=82, optimize=True)
    print(f"wrote {path} ({path.stat().st_size // 1024} KB)")
    return path


def variants(scene, items, size=TILE, camera=None, debug=None):
    out = []
    for text, settings in items:
        r = Renderer(size, settings=settings)
        out.append(label(r.render(scene, camera, debug_view=debug), text))
    return out


def close_camera():
    """Low, beside the blue coupe, with the sun's shadow falling towards the camera."""
    return Camera(position=(-4.5, 1.1, 1.8), target=(-1.4, 0.45, -2.45), fov_y=40.0, near=0.05, far=300.0)


def sphere_sweep() -> Scene:
    sc = Scene(name="sweep")
    sph = P.sphere(0.42, 48, 24)
    for row, (metal, colour) in enumerate(((1.0, (0.95, 0.64, 0.54, 1.0)), (0.0, (0.75, 0.08, 0.06, 1.0)))):
        for i, r in enumerate(np.linspace(0.0, 1.0, 7)):
            sc.add(f"s{row}{i}", Model.single("s", sph, Material(base_color=colour, roughness=float(r), metallic=metal)),
                   transform(((i - 3) * 1.0, 1.55 - row * 1.0, 0.0)))
    sc.environment = procedural_sky(512)
    sc.camera = Camera(position=(0.0, 1.05, 6.6), target=(0.0, 1.05, 0.0), fov_y=42.0)
    return sc


def main() -> None:
    sc = cars_scene()
    big = Renderer((960, 540)).render(sc)
    OUT.mkdir(parents=True, exist_ok=True)
    Image.fromarray(big[..., :3]).save(OUT / "demo.jpg", quality=85, optimize=True)
    print(f"wrote {OUT / 'demo.jpg'}")
    if "--demo-only" in sys.argv[1:]:  # the README's picture alone
        return
    sheet("tonemap", variants(sc, [(f"tonemap.operator={op}", {"tonemap.operator": op})
                                   for op in ("exposure", "reinhard", "aces", "agx", "neutral")]), 3)
    sheet("post", variants(sc, [(f"post.filter={f}", {"post.filter": f}) for f in ("none", "grayscale", "inverse", "sharpen")]), 2)
    cam = close_camera()
    sheet("shadows", variants(sc, [(f"shadows.filter={f}", {"shadows.filter": f}) for f in ("hard", "pcf", "poisson")], camera=cam), 3)
    sheet("ssao", variants(sc, [("ssao.enabled=false", {"ssao.enabled": False}), ("ssao.enabled=true", {})], camera=cam)
          + [label(Renderer(TILE).render(sc, cam, debug_view="ssao"), "--debug-view ssao")], 3)
    sheet("bloom", variants(sc, [(f"bloom.mode={m}", {"bloom.mode": m}) for m in ("off", "gaussian", "mips")]), 3)
    sheet("lighting", variants(sc, [(f"lighting.model={m}", {"lighting.model": m}) for m in ("blinn_phong", "pbr")], camera=cam), 2)
    sw = sphere_sweep()
    r = Renderer((768, 432))
    img = label(r.render(sw), "metal (top) and dielectric (bottom), roughness 0 -> 1")
    Image.fromarray(img).save(OUT / "ibl_sweep.jpg", quality=85, optimize=True)
    print(f"wrote {OUT / 'ibl_sweep.jpg'}")
    views = ["normal", "albedo", "arm", "emissive", "depth", "position", "shadow_factor", "cascades", "ssao",
             "light_count", "hdr_luminance", "irradiance", "prefilter_mip3", "brdf_lut", "bloom"]
    dv = []
    for v in views:
        settings = {"shadows.cascades": 3} if v == "cascades" else {}
        dv.append(label(Renderer((256, 144), settings=settings).render(sc, debug_view=v), v))
    sheet("debug_views", dv, 5)
    total = sum(p.stat().st_size for p in OUT.glob("*.jpg"))
    print(f"total {total // 1024} KB")


if __name__ == "__main__":
    main()
