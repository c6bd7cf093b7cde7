"""Before/after figures of issue 23's real-file defects (docs/formats-gltf.md), from files written here by hand.

    # the panels of this tree, and of another checkout (e.g. main) with the same script:
    .venv/bin/python tools/realfiles_images.py render out/rf-after
    PYTHONPATH=/path/to/main .venv/bin/python tools/realfiles_images.py render out/rf-before
    # side by side, labelled, into docs/img/realfiles/:
    .venv/bin/python tools/realfiles_images.py compose out/rf-before out/rf-after

Each panel is one small file of the kind the defect was found on, built from the glTF specification
(tests/fixtures/gltf_builder.py) or as OBJ/MTL text, loaded with ``load_scene`` (a bare model in the studio,
as ``wgpu-cars render FILE`` shows it) and rendered at 320x180. The script uses only what both versions have
(``load_scene``, ``Renderer``), plus the new framing refit when the tree has it. ``render`` prints the pixel
values the figures are about (the unlit swatch, the lamp's pool of light, the frame coverage).
"""

from __future__ import annotations

import math
import sys
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from fixtures.gltf_builder import Gltf  # noqa: E402

from wgpu_cars.renderer import Renderer  # noqa: E402
from wgpu_cars.scene import Camera, load_scene  # noqa: E402
from wgpu_cars.scene import primitives as P  # noqa: E402

SIZE = (320, 180)
OUT = ROOT / "docs" / "img" / "realfiles"
CAPTIONS = {
    "texture_transform": "KHR_texture_transform rotation 22.5 deg: the arrow must turn clockwise, to the green mark",
    "mtl_alpha": "map_Kd with junk alpha (70% of texels below 0.5), no map_d, d 1",
    "gamma_normals": "a normal map saved gamma-encoded (mean 0.75, 0.75, 0.97) in map_Bump",
    "lamp": "KHR_lights_punctual: a 1.5 cd point light 0.6 m over a white floor",
    "unlit": "KHR_materials_unlit #FF7F00 (left) next to a lit sphere",
    "framing_crate": "a bare crate: framed",
    "framing_sign": "a bare sign (a flat board facing +Z): framed",
    "phong_character": "a Phong-era character: map_Kd, map_Ka = map_Kd, Ks 0.5, Ns 12",
}


def srgb_encode(v):
    v = np.clip(np.asarray(v, np.float64), 0.0, 1.0)
    return np.where(v <= 0.0031308, v * 12.92, 1.055 * v ** (1 / 2.4) - 0.055)


def srgb_decode(v):
    v = np.asarray(v, np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def save_png(path: Path, img: np.ndarray) -> None:
    Image.fromarray(np.ascontiguousarray(img)).save(path)


def mesh_obj(path: Path, mesh, mtl: str | None = None, material: str = "m") -> Path:
    """A primitives.py mesh as OBJ text (v up, so the UVs are flipped back)."""
    lines = [f"mtllib {mtl}\n"] if mtl else []
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in mesh.positions]
    lines += [f"vt {u:.6f} {1.0 - v:.6f}\n" for u, v in mesh.uvs]
    lines += [f"vn {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in mesh.normals]
    lines.append(f"usemtl {material}\n")
    lines += ["f " + " ".join(f"{i + 1}/{i + 1}/{i + 1}" for i in tri) + "\n" for tri in mesh.indices]
    path.write_text("".join(lines))
    return path


# -- the files --------------------------------------------------------------------------------------------------------

def arrow_texture(n=128, marks: bool = False) -> np.ndarray:
    """An up arrow on grey; with ``marks``, a green and a red dot 22.5 degrees either side of its tip."""
    img = np.full((n, n, 3), 90, np.uint8)
    y, x = np.mgrid[0:n, 0:n] / n
    shaft = (np.abs(x - 0.5) < 0.06) & (y > 0.35) & (y < 0.8)
    head = (y > 0.15) & (y < 0.4) & (np.abs(x - 0.5) < (y - 0.15) * 0.8)
    img[shaft | head] = (240, 240, 240)
    if marks:
        for ang, col in ((22.5, (40, 200, 60)), (-22.5, (220, 40, 40))):
            a = math.radians(ang)
            cx, cy = 0.5 + 0.42 * math.sin(a), 0.5 - 0.42 * math.cos(a)
            img[(x - cx) ** 2 + (y - cy) ** 2 < 0.05 ** 2] = col
    return img


def texture_transform(tmp: Path) -> Path:
    """As glTF-Sample-Models' TextureTransformTest: an arrow texture turned 22.5 degrees (about the image centre:
    offset = c - R c) on a quad whose own geometry carries a green mark where a clockwise turn of the picture points
    the arrow (the extension's prose: the UVs turn counter-clockwise, the image clockwise) and a red one for the
    opposite turn. The offset centres the turn for the correct sign only, so the wrong sign also slides the arrow."""
    g = Gltf()
    tex = g.texture(arrow_texture(), {"wrapS": 33071, "wrapT": 33071})
    r = math.radians(22.5)
    c, s = math.cos(r), math.sin(r)
    off = [0.5 - (c * 0.5 + s * 0.5), 0.5 - (-s * 0.5 + c * 0.5)]
    tt = {"KHR_texture_transform": {"rotation": r, "offset": off}}
    unlit = {"KHR_materials_unlit": {}}
    mat = g.material(pbrMetallicRoughness={"baseColorTexture": {"index": tex, "extensions": tt}}, extensions=unlit)
    g.json["extensionsUsed"] = ["KHR_texture_transform", "KHR_materials_unlit"]
    g.quad(mat, TEXCOORD_0=[[0, 1], [1, 1], [1, 0], [0, 0]])
    for ang, col in ((22.5, [0.02, 0.6, 0.05, 1]), (-22.5, [0.7, 0.02, 0.02, 1])):
        a = math.radians(ang)
        cx, cy, h = 0.5 + 0.44 * math.sin(a), 0.5 + 0.44 * math.cos(a), 0.035
        pos = [[cx - h, cy - h, 0.002], [cx + h, cy - h, 0.002], [cx + h, cy + h, 0.002], [cx - h, cy + h, 0.002]]
        g.mesh(pos, [0, 1, 2, 0, 2, 3], g.material(pbrMetallicRoughness={"baseColorFactor": col}, extensions=unlit),
               NORMAL=[[0, 0, 1]] * 4)
        g.node(mesh=len(g.json["meshes"]) - 1)
    return g.write(tmp / "texture_transform.gltf")


def mtl_alpha(tmp: Path) -> Path:
    rng = np.random.default_rng(7)
    n = 64
    y, x = np.mgrid[0:n, 0:n]
    rgba = np.zeros((n, n, 4), np.uint8)
    rgba[..., 0] = 180 + 40 * ((x // 8 + y // 8) % 2)
    rgba[..., 1] = 110
    rgba[..., 2] = 70
    rgba[..., 3] = np.where(rng.uniform(size=(n, n)) < 0.7, 20, 255)  # junk alpha, as the old pack had
    save_png(tmp / "skin.png", rgba)
    (tmp / "alpha.mtl").write_text("newmtl m\nKd 0.8 0.8 0.8\nKs 0.2 0.2 0.2\nNs 30\nd 1.0\nillum 2\nmap_Kd skin.png\n")
    return mesh_obj(tmp / "alpha.obj", P.capsule(0.45, 1.0, 32, 8), "alpha.mtl")


def bumps(n=128) -> np.ndarray:
    """Unit normals of an egg-crate of 4 x 4 bumps, tilted up to about 35 degrees (mean n_z 0.9)."""
    y, x = np.mgrid[0:n, 0:n] / n
    h = 0.5 + 0.5 * np.sin(x * 2 * math.pi * 4) * np.sin(y * 2 * math.pi * 4)
    dx = np.gradient(h, axis=1) * n / 18
    dy = np.gradient(h, axis=0) * n / 18
    nrm = np.stack([-dx, dy, np.ones_like(h)], axis=2)
    return nrm / np.linalg.norm(nrm, axis=2, keepdims=True)


def gamma_normals(tmp: Path) -> Path:
    v = bumps() * 0.5 + 0.5
    save_png(tmp / "bumps_srgb.png", np.clip(np.rint(srgb_encode(v) * 255), 0, 255).astype(np.uint8))
    save_png(tmp / "stone.png", np.full((4, 4, 3), (170, 160, 150), np.uint8))
    (tmp / "gamma.mtl").write_text("newmtl m\nKd 0.8 0.8 0.8\nKs 0.1 0.1 0.1\nNs 40\nillum 2\nmap_Kd stone.png\nmap_Bump bumps_srgb.png\n")
    return mesh_obj(tmp / "gamma.obj", P.sphere(0.8, 96, 48), "gamma.mtl")


def lamp(tmp: Path) -> Path:
    g = Gltf()
    floor = g.material(pbrMetallicRoughness={"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 0.0, "roughnessFactor": 0.9})
    shade = g.material(pbrMetallicRoughness={"baseColorFactor": [0.9, 0.6, 0.2, 1], "metallicFactor": 0.0},
                       emissiveFactor=[1.0, 0.7, 0.3])
    pl = P.plane((3, 3))
    g.mesh(pl.positions, pl.indices.reshape(-1), floor, NORMAL=pl.normals)
    g.node(mesh=0)
    bulb = P.sphere(0.06, 16, 8)
    g.mesh(bulb.positions + np.array([0, 0.6, 0], np.float32), bulb.indices.reshape(-1), shade, NORMAL=bulb.normals)
    g.node(mesh=1)
    g.json["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 1.5, "color": [1.0, 0.8, 0.6]}]}}
    g.json["extensionsUsed"] = ["KHR_lights_punctual"]
    g.node(translation=[0, 0.6, 0], extensions={"KHR_lights_punctual": {"light": 0}})
    return g.write(tmp / "lamp.gltf")


def unlit(tmp: Path) -> Path:
    g = Gltf()
    lin = srgb_decode(np.array([255, 127, 0]) / 255.0).tolist()
    flat = g.material(pbrMetallicRoughness={"baseColorFactor": [*lin, 1.0]}, extensions={"KHR_materials_unlit": {}})
    lit = g.material(pbrMetallicRoughness={"baseColorFactor": [*lin, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.5})
    q = P.plane((1, 1))
    g.mesh(q.positions, q.indices.reshape(-1), flat, NORMAL=q.normals)
    g.node(mesh=0, translation=[-0.7, 0.5, 0], rotation=[math.sin(math.pi / 4), 0, 0, math.cos(math.pi / 4)])
    sph = P.sphere(0.5, 48, 24)
    g.mesh(sph.positions, sph.indices.reshape(-1), lit, NORMAL=sph.normals)
    g.node(mesh=1, translation=[0.7, 0.5, 0])
    g.json["extensionsUsed"] = ["KHR_materials_unlit"]
    return g.write(tmp / "unlit.gltf")


def framing_crate(tmp: Path) -> Path:
    (tmp / "crate.mtl").write_text("newmtl m\nKd 0.55 0.4 0.25\nKs 0.1 0.1 0.1\nNs 20\n")
    return mesh_obj(tmp / "crate.obj", P.box((2.0, 0.8, 1.0)), "crate.mtl")


def framing_sign(tmp: Path) -> Path:
    g = Gltf()
    tex = g.texture(arrow_texture(marks=True))
    mat = g.material(pbrMetallicRoughness={"baseColorTexture": {"index": tex}, "metallicFactor": 0.0, "roughnessFactor": 0.7})
    x, y = 0.8, 0.5
    g.mesh([[-x, -y, 0], [x, -y, 0], [x, y, 0], [-x, y, 0]], [0, 1, 2, 0, 2, 3], mat, NORMAL=[[0, 0, 1]] * 4,
           TEXCOORD_0=[[0, 1], [1, 1], [1, 0], [0, 0]])
    g.node(mesh=0)
    return g.write(tmp / "sign.gltf")


def phong_character(tmp: Path) -> Path:
    n = 64
    y, x = np.mgrid[0:n, 0:n]
    skin = np.zeros((n, n, 3), np.uint8)
    skin[...] = (205, 150, 120)
    skin[(y // 16) % 2 == 1] = (70, 80, 140)  # a striped shirt
    save_png(tmp / "body.png", skin)
    (tmp / "char.mtl").write_text("# 3ds Max Wavefront OBJ Exporter\nnewmtl m\nNs 12\nKa 0.6 0.6 0.6\nKd 0.6 0.6 0.6\n"
                                  "Ks 0.5 0.5 0.5\nd 1.0\nillum 2\nmap_Ka body.png\nmap_Kd body.png\n")
    body = P.capsule(0.35, 1.1, 32, 8)
    head = P.sphere(0.3, 32, 16)
    pos = np.concatenate([body.positions, head.positions + np.array([0, 1.15, 0], np.float32)])
    uv = np.concatenate([body.uvs, head.uvs])
    nrm = np.concatenate([body.normals, head.normals])
    idx = np.concatenate([body.indices, head.indices + len(body.positions)])
    return mesh_obj(tmp / "char.obj", type("M", (), {"positions": pos, "uvs": uv, "normals": nrm, "indices": idx}), "char.mtl")


def cam(position, target, fov=35.0):
    return Camera(position=position, target=target, fov_y=fov, near=0.02, far=50.0)


# name -> (the file, the camera both versions see it through; None: the version's own framing)
FILES = {
    "texture_transform": (texture_transform, cam((0.5, 0.5, 2.0), (0.5, 0.5, 0.0))),
    "mtl_alpha": (mtl_alpha, cam((1.3, 0.9, 2.6), (0.0, 0.0, 0.0))),
    "gamma_normals": (gamma_normals, cam((0.0, 0.4, 2.6), (0.0, 0.0, 0.0))),
    "lamp": (lamp, cam((0.0, 1.6, 2.4), (0.0, 0.0, 0.0))),
    "unlit": (unlit, cam((0.0, 0.6, 3.0), (0.0, 0.5, 0.0))),
    "framing_crate": (framing_crate, None),
    "framing_sign": (framing_sign, None),
    "phong_character": (phong_character, cam((1.2, 1.1, 2.8), (0.0, 0.5, 0.0))),
}


def render(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    try:
        from wgpu_cars.app.common import apply_camera  # noqa: PLC0415  optional: only this tree has the framing refit
    except ImportError:
        apply_camera = None
    r = Renderer(SIZE, settings={"ssao.samples": 16})
    with tempfile.TemporaryDirectory(prefix="rf-") as d:
        for name, (make, camera) in FILES.items():
            scene = load_scene(make(Path(d)))
            if camera is not None:
                scene.camera = camera
            elif apply_camera is not None:
                apply_camera(scene, None, SIZE)
            img = r.render(scene)[..., :3]
            save_png(out / f"{name}.png", img)
            note = ""
            if name == "unlit":
                swatch, ball = tuple(int(v) for v in img[100, 105]), tuple(int(v) for v in img[95, 215])
                note = f"unlit swatch pixel {swatch}, lit sphere's centre {ball}"
            elif name.startswith("framing"):
                dep = np.asarray(r.read_resource("depth"))
                dep = dep.reshape(dep.shape[0], dep.shape[1], -1)[..., 0] > 0
                ys, xs = np.nonzero(dep)
                note = (f"covers {100 * (xs.max() - xs.min() + 1) / SIZE[0]:.0f}% x {100 * (ys.max() - ys.min() + 1) / SIZE[1]:.0f}% "
                        f"(box), {100 * dep.mean():.0f}% of the pixels")
            elif name == "phong_character":
                lum = img[..., :3].astype(np.float64) @ [0.2126, 0.7152, 0.0722]
                note = f"body: mean {lum[60:170, 140:180].mean():.0f}/255, brightest {lum[60:170, 140:180].max():.0f}/255"
            elif name == "lamp":
                note = f"floor under the lamp: mean {img[115:135, 150:170].mean():.0f}/255, far corner {img[170:178, 5:20].mean():.0f}/255"
            print(f"{name}: {note}")


def compose(before: Path, after: Path) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name in FILES:
        a, b = (np.asarray(Image.open(p / f"{name}.png").convert("RGB")) for p in (before, after))
        gap = np.full((a.shape[0], 4, 3), 255, np.uint8)
        img = Image.fromarray(np.concatenate([a, gap, b], axis=1))
        d = ImageDraw.Draw(img)
        for x, text in ((0, "before (main)"), (a.shape[1] + 4, "after (realfiles)")):
            w = d.textlength(text)
            d.rectangle([x, 0, x + w + 10, 15], fill=(0, 0, 0))
            d.text((x + 5, 2), text, fill=(255, 255, 255))
        cap = CAPTIONS[name]
        strip = Image.new("RGB", (img.width, 18), (0, 0, 0))
        ImageDraw.Draw(strip).text((5, 3), cap, fill=(255, 255, 255))
        full = Image.new("RGB", (img.width, img.height + 18))
        full.paste(img, (0, 0))
        full.paste(strip, (0, img.height))
        path = OUT / f"{name}.png"
        full.save(path, optimize=True)
        print(f"wrote {path} ({path.stat().st_size // 1024} KB)")


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "render":
        render(Path(sys.argv[2]))
    elif len(sys.argv) == 4 and sys.argv[1] == "compose":
        compose(Path(sys.argv[2]), Path(sys.argv[3]))
    else:
        sys.exit(__doc__)
