"""The render data figures of docs/data.md: a glTF model, a 100-view dataset from one command, and frames/s next to pyrender.

    .venv/bin/python tools/data_bench.py model out/data/racer.glb        # the glTF model (from assets/models/racer)
    .venv/bin/wgpu-cars batch out/data/racer.glb --views 100 --seed 0 --radius 4,7 --elevations 5,70 \\
        --outputs color,depth,instance --size 640x480 -o out/data/dataset      # the dataset (its own frames/s)
    .venv/bin/python tools/data_bench.py compare out/data/racer.glb --pyrender .venv-pyrender/bin/python --views 20
    .venv/bin/python tools/data_bench.py sheet out/data/dataset docs/img/data-dataset.png   # the figure of docs/data.md

``model`` writes the racer (assets/models/racer, read through wgpu-cars's OBJ/MTL reader) as a GLB: one node per
sub-mesh, its material's base colour factor and texture, metallic and roughness factors, BLEND for the glass, and a
semantic class in each node's ``extras``. ``compare`` renders the same views of that file (the batch's --views seed
0 cameras) with wgpu-cars (``Renderer.render(outputs=("color", "depth", "instance"))``, in this process) and with
pyrender (a child process of the other interpreter: ``OffscreenRenderer.render`` for colour and depth, and a second
render with ``RenderFlags.SEG`` for the instance mask), alternating frame by frame, one view each in turn, and prints
the medians. The machine is shared: the figures are medians of alternated frames, and rough.
"""

from __future__ import annotations

import argparse
import io
import json
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
CLASSES = {"paint": "body", "glass": "glass", "interior": "body", "chrome": "trim", "rubber": "tyre", "trim": "trim", "eye": "face",
           "iris": "face", "pupil": "face", "headlight": "light", "taillight": "light", "neon": "light"}


def write_glb(path: Path) -> Path:
    """The racer as a GLB (module docstring)."""
    from wgpu_cars.scene import load_model  # noqa: PLC0415

    model = load_model(ROOT / "assets/models/racer/racer.obj")
    blob = bytearray()
    doc: dict = {"asset": {"version": "2.0", "generator": "wgpu-cars tools/data_bench.py"}, "buffers": [], "bufferViews": [],
                 "accessors": [], "meshes": [], "nodes": [], "materials": [], "images": [], "textures": [],
                 "scenes": [{"nodes": []}], "scene": 0}

    def view(raw: bytes, target=None) -> int:
        while len(blob) % 4:
            blob.append(0)
        v = {"buffer": 0, "byteOffset": len(blob), "byteLength": len(raw)}
        if target:
            v["target"] = target
        blob.extend(raw)
        doc["bufferViews"].append(v)
        return len(doc["bufferViews"]) - 1

    def accessor(a: np.ndarray, kind: str, ctype: int, target) -> int:
        acc = {"bufferView": view(a.tobytes(), target), "componentType": ctype, "count": len(a), "type": kind}
        if kind == "VEC3" and ctype == 5126:
            acc["min"], acc["max"] = a.min(axis=0).tolist(), a.max(axis=0).tolist()
        doc["accessors"].append(acc)
        return len(doc["accessors"]) - 1

    images: dict = {}
    for mat in model.materials:
        m: dict = {"name": mat.name, "pbrMetallicRoughness": {"baseColorFactor": [*mat.base_color[:3], mat.base_color[3] * mat.opacity],
                                                                "metallicFactor": mat.metallic, "roughnessFactor": mat.roughness}}
        ref = mat.textures.get("base_color")
        if ref is not None:
            key = id(ref.image)
            if key not in images:
                buf = io.BytesIO()
                Image.fromarray(np.asarray(ref.image)).save(buf, format="PNG")
                doc["images"].append({"bufferView": view(buf.getvalue()), "mimeType": "image/png"})
                doc["textures"].append({"source": len(doc["images"]) - 1})
                images[key] = len(doc["textures"]) - 1
            m["pbrMetallicRoughness"]["baseColorTexture"] = {"index": images[key]}
        if any(mat.emissive):
            m["emissiveFactor"] = [min(1.0, c) for c in mat.emissive]
        if mat.alpha_mode == "blend":
            m["alphaMode"] = "BLEND"
        doc["materials"].append(m)
    for sm in model.submeshes:
        me = sm.mesh
        attrs = {"POSITION": accessor(np.asarray(me.positions, np.float32), "VEC3", 5126, 34962),
                 "NORMAL": accessor(np.asarray(me.normals, np.float32), "VEC3", 5126, 34962),
                 "TEXCOORD_0": accessor(np.asarray(me.uvs, np.float32), "VEC2", 5126, 34962)}
        idx = accessor(np.asarray(me.indices, np.uint32).reshape(-1), "SCALAR", 5125, 34963)
        doc["meshes"].append({"name": sm.name, "primitives": [{"attributes": attrs, "indices": idx, "material": sm.material}]})
        doc["nodes"].append({"name": sm.name, "mesh": len(doc["meshes"]) - 1, "extras": {"class": CLASSES.get(sm.name, "body")}})
        doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)
    while len(blob) % 4:
        blob.append(0)
    doc["buffers"] = [{"byteLength": len(blob)}]
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    out = b"glTF" + struct.pack("<II", 2, 12 + 8 + len(js) + 8 + len(blob))
    out += struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(blob), b"BIN\0") + bytes(blob)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(out)
    return path


# pyrender's side: a child process of the pyrender interpreter, fed one view per line on stdin
PYRENDER_CHILD = r"""
import json, os, sys, time
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
import numpy as np, pyrender, trimesh
path, w, h = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
tm = trimesh.load(path, force="scene")
scene = pyrender.Scene(ambient_light=[0.1, 0.1, 0.1], bg_color=[0.0, 0.0, 0.0, 0.0])
nodes = {}
for name, geom in tm.geometry.items():
    for node_name in tm.graph.geometry_nodes.get(name, [name]):
        pose = tm.graph.get(node_name)[0]
        nodes[scene.add(pyrender.Mesh.from_trimesh(geom, smooth=True), pose=pose)] = len(nodes) + 1
seg = {n: np.full(3, i, np.uint8) for n, i in nodes.items()}
sun = scene.add(pyrender.DirectionalLight(color=np.ones(3), intensity=3.0), pose=np.eye(4))
cam = None
r = pyrender.OffscreenRenderer(w, h)
from OpenGL.GL import GL_RENDERER, GL_VERSION, glGetString
import OpenGL
gl = {"renderer": glGetString(GL_RENDERER).decode(), "version": glGetString(GL_VERSION).decode(), "pyopengl": OpenGL.__version__,
      "numpy": np.__version__, "trimesh": trimesh.__version__}
print(json.dumps({"ready": True, "pyrender": pyrender.__version__, "gl": gl}), flush=True)
for line in sys.stdin:
    v = json.loads(line)
    K, c2w = np.array(v["K_half_pixel"]), np.array(v["cam_to_world_opengl"])
    if cam is not None:
        scene.remove_node(cam)
    cam = scene.add(pyrender.IntrinsicsCamera(K[0, 0], K[1, 1], K[0, 2], K[1, 2], znear=v["near"], zfar=v["far"]), pose=c2w)
    scene.set_pose(sun, c2w)
    t0 = time.perf_counter()
    color, depth = r.render(scene)
    t1 = time.perf_counter()
    ids, _ = r.render(scene, pyrender.RenderFlags.SEG, seg)
    t2 = time.perf_counter()
    if v.get("save"):
        from PIL import Image
        Image.fromarray(color).save(v["save"])
    print(json.dumps({"color_depth_ms": (t1 - t0) * 1e3, "seg_ms": (t2 - t1) * 1e3, "covered": int((depth > 0).sum()),
                      "ids": int(len(np.unique(ids[..., 0])))}), flush=True)
"""


def compare(model: Path, pyrender_python: str, views: int, size, seed: int, save: str | None = None, settings=()) -> dict:
    from wgpu_cars.app.jobs import RandomViews  # noqa: PLC0415
    from wgpu_cars.data import camera_json  # noqa: PLC0415
    from wgpu_cars.renderer import Renderer  # noqa: PLC0415
    from wgpu_cars.scene import load_scene  # noqa: PLC0415
    from wgpu_cars.scene.framing import reframe  # noqa: PLC0415

    w, h = size
    scene = load_scene(model)
    reframe(scene, w / h)
    cams = RandomViews(views, seed=seed, radius=(4.0, 7.0), elevation=(5.0, 70.0)).cameras(scene)
    child = subprocess.Popen([pyrender_python, "-c", PYRENDER_CHILD, str(model), str(w), str(h)], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    hello = json.loads(child.stdout.readline())
    r = Renderer(size, settings=list(settings))  # --set: e.g. the configuration that compares with pyrender's
    warm = r.render(scene, cams[0], outputs=("color", "depth", "instance"))  # pipelines, IBL maps: not timed (nor pyrender's first)
    if save:
        Image.fromarray(warm["color"]).save(str(save).replace(".png", "-wgpu-cars.png"))
    child.stdin.write(json.dumps({**camera_json(cams[0], size), "save": save}) + "\n")  # the warm-up frame, kept to look at
    child.stdin.flush()
    json.loads(child.stdout.readline())
    ours, ours_color, theirs, theirs_cd = [], [], [], []
    for cam in cams:
        t0 = time.perf_counter()
        r.render(scene, cam, outputs=("color", "depth", "instance"))
        ours.append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        r.render(scene, cam)
        ours_color.append((time.perf_counter() - t0) * 1e3)
        child.stdin.write(json.dumps(camera_json(cam, size)) + "\n")
        child.stdin.flush()
        rec = json.loads(child.stdout.readline())
        theirs.append(rec["color_depth_ms"] + rec["seg_ms"])
        theirs_cd.append(rec["color_depth_ms"])
    child.stdin.close()
    child.wait()
    med = {k: float(np.median(v)) for k, v in (("wgpu_cars_color_depth_instance_ms", ours), ("wgpu_cars_color_ms", ours_color),
                                               ("pyrender_color_depth_seg_ms", theirs), ("pyrender_color_depth_ms", theirs_cd))}
    rng = {k: [float(np.percentile(v, 10)), float(np.percentile(v, 90))] for k, v in (("wgpu_cars_color_depth_instance_ms", ours),
                                                                                       ("pyrender_color_depth_seg_ms", theirs))}
    return {"views": views, "size": list(size), "wgpu_cars_settings": list(settings),
            "pyrender": hello.get("pyrender"), "pyrender_gl": hello.get("gl"),
            "median_ms": med, "p10_p90_ms": rng,
            "frames_per_second": {k.replace("_ms", ""): 1000.0 / v for k, v in med.items()},
            "triangles": int(sum(o.model.triangle_count for o in scene.objects))}


def sheet(folder: Path, out: Path, frames=(0, 7, 42, 99), width: int = 240) -> Path:
    """Colour, depth (1 / z, grey) and instance ids (random colours) of a few dataset frames, one row each."""
    import OpenEXR  # noqa: PLC0415

    rows = []
    rng = np.random.default_rng(0)
    pal = rng.integers(40, 255, (65536, 3)).astype(np.uint8)
    pal[0] = 0
    for k in frames:
        stem = next(folder.glob(f"*-{k:04d}.camera.json")).name[: -len(".camera.json")]
        col = np.asarray(Image.open(folder / f"{stem}.color.png"))[..., :3]
        with OpenEXR.File(str(folder / f"{stem}.depth.exr"), separate_channels=True) as f:
            z = f.channels()["Y"].pixels
        inv = np.where(z > 0, 1.0 / np.where(z > 0, z, 1.0), 0.0)
        g = (255 * inv / max(inv.max(), 1e-9)).astype(np.uint8)
        inst = np.asarray(Image.open(folder / f"{stem}.instance.png")).astype(np.int64)
        row = np.concatenate([col, np.stack([g] * 3, -1), pal[inst]], axis=1)
        h = int(row.shape[0] * width * 3 / row.shape[1])
        rows.append(np.asarray(Image.fromarray(row).resize((width * 3, h), Image.BILINEAR)))
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.concatenate(rows, axis=0)).save(out)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("model")
    m.add_argument("out", type=Path)
    c = sub.add_parser("compare")
    c.add_argument("model", type=Path)
    c.add_argument("--pyrender", required=True, help="the python of a venv with pyrender")
    c.add_argument("--views", type=int, default=30)
    c.add_argument("--size", default="640x480")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--json", type=Path)
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="wgpu-cars settings for its frames (repeatable), e.g. the configuration that compares with pyrender's")
    c.add_argument("--save", help="PNG path for the first view of each renderer (NAME.png: pyrender, NAME-wgpu-cars.png)")
    sh = sub.add_parser("sheet")
    sh.add_argument("folder", type=Path)
    sh.add_argument("out", type=Path)
    a = p.parse_args(argv)
    if a.cmd == "sheet":
        print(f"wrote {sheet(a.folder, a.out)}")
        return 0
    if a.cmd == "model":
        print(f"wrote {write_glb(a.out)}")
        return 0
    size = tuple(int(x) for x in a.size.split("x"))
    res = compare(a.model, a.pyrender, a.views, size, a.seed, a.save, a.set)
    print(json.dumps(res, indent=1))
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
