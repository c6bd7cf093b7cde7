"""Before/after pictures of the model-viewer default (docs/techniques.md, "Models and scenes").

    .venv/bin/python tools/bare_model_images.py            # writes docs/img/bare_model.jpg

Two bare models, each shown as a bare model file was shown before (the Cars
scene's procedural sky and sun: :func:`wgpu_cars.scene.builtin.scene_for_model`)
and as it is shown now (the studio: :func:`wgpu_cars.scene.studio.scene_for_model`):
the racer OBJ from ``assets/models/racer`` and a row of spheres (gold and red
plastic, roughness 0.1 / 0.4 / 0.8) written to a temporary glTF file by the
same code path a user's file takes.
"""

from __future__ import annotations

import json
import struct
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from PIL import Image, ImageDraw  # noqa: E402

from wgpu_cars.renderer import Renderer  # noqa: E402
from wgpu_cars.scene import builtin, load_model, studio  # noqa: E402
from wgpu_cars.scene import primitives as P  # noqa: E402

OUT = ROOT / "docs" / "img"
TILE = (480, 270)


def sphere_row_glb(path: Path) -> Path:
    """Six spheres (3 gold metal, 3 red plastic) as a .glb: one mesh, six nodes, six materials."""
    s = P.sphere(0.42, 48, 24)
    pos, nrm, idx = s.positions.astype(np.float32), s.normals.astype(np.float32), s.indices.astype(np.uint32).reshape(-1)
    blob = pos.tobytes() + nrm.tobytes() + idx.tobytes()
    views = [{"buffer": 0, "byteOffset": 0, "byteLength": pos.nbytes},
             {"buffer": 0, "byteOffset": pos.nbytes, "byteLength": nrm.nbytes},
             {"buffer": 0, "byteOffset": pos.nbytes + nrm.nbytes, "byteLength": idx.nbytes}]
    acc = [{"bufferView": 0, "componentType": 5126, "count": len(pos), "type": "VEC3",
            "min": pos.min(0).tolist(), "max": pos.max(0).tolist()},
           {"bufferView": 1, "componentType": 5126, "count": len(nrm), "type": "VEC3"},
           {"bufferView": 2, "componentType": 5125, "count": len(idx), "type": "SCALAR"}]
    mats, meshes, nodes = [], [], []
    for k, (metal, colour) in enumerate(((1.0, [0.95, 0.64, 0.54, 1.0]), (0.0, [0.75, 0.08, 0.06, 1.0]))):
        for i, rough in enumerate((0.1, 0.4, 0.8)):
            mats.append({"pbrMetallicRoughness": {"baseColorFactor": colour, "metallicFactor": metal, "roughnessFactor": rough}})
            meshes.append({"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "material": len(mats) - 1}]})
            nodes.append({"mesh": len(meshes) - 1, "translation": [(i - 1) * 1.0, 0.45, (k - 0.5) * 1.1]})
    doc = {"asset": {"version": "2.0"}, "buffers": [{"byteLength": len(blob)}], "bufferViews": views, "accessors": acc,
           "materials": mats, "meshes": meshes, "nodes": nodes, "scenes": [{"nodes": list(range(len(nodes)))}], "scene": 0}
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    blob += b"\0" * (-len(blob) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(blob), 0x004E4942) + blob
    path.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
    return path


def label(img: np.ndarray, text: str) -> np.ndarray:
    im = Image.fromarray(img[..., :3])
    d = ImageDraw.Draw(im)
    d.rectangle([0, 0, d.textlength(text) + 10, 16], fill=(0, 0, 0))
    d.text((5, 2), text, fill=(255, 255, 255))
    return np.asarray(im)


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        models = [load_model(ROOT / "assets" / "models" / "racer" / "racer.obj"), load_model(sphere_row_glb(Path(tmp) / "spheres.glb"))]
    rows = []
    for model in models:
        tiles = []
        looks = (("before: procedural sky + sun", builtin.scene_for_model), ("after: studio + key light", studio.scene_for_model))
        for text, make in looks:
            tiles.append(label(Renderer(TILE, cache_dir=False).render(make(model)), f"{model.name}, {text}"))
        rows.append(np.concatenate(tiles, axis=1))
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "bare_model.jpg"
    Image.fromarray(np.concatenate(rows, axis=0)).save(path, quality=85, optimize=True)
    print(f"wrote {path} ({path.stat().st_size // 1024} KB)")


if __name__ == "__main__":
    main()
