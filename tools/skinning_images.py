"""docs/animation.md's skinning figure: a hand-built skinned and morphed glTF, as frames of `wgpu-cars batch --animation`.

    .venv/bin/python tools/skinning_images.py        # writes out/animation/tentacle.gltf and docs/img/animation_skinning.jpg
    wgpu-cars batch out/animation/tentacle.gltf --animation sway --fps 12 -o out/animation/sway --video out/animation/sway.mp4

The file (tests/fixtures/gltf_builder.py, from the specification): a tube 3 m tall (a lathe of 31 rings) skinned
to a chain of 5 joints 0.75 m apart, each vertex on its two nearest joints (weights falling linearly between
them, JOINTS_0 unsigned byte, WEIGHTS_0 normalised unsigned short), every joint swinging about Z and X
(rotation, LINEAR, 9 keys over 2 s); beside it a sphere with two morph targets (a squash that lowers its top and
widens it, and a bulge towards the camera, with their normal deltas), its weights animated (CUBICSPLINE). A sun
casts the moving shadows on a static floor. The sheet is 8 frames of that batch, each labelled with its time.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tools"))

import imageio.v3 as iio  # noqa: E402
from fixtures.gltf_builder import Gltf  # noqa: E402
from readme_images import label, sheet  # noqa: E402

from wgpu_cars.app.batch import render_batch  # noqa: E402
from wgpu_cars.app.jobs import AnimationSpec, Job, SceneEntry, Still  # noqa: E402
from wgpu_cars.scene import Camera, Light, Material, Model, Scene, procedural_sky  # noqa: E402
from wgpu_cars.scene import primitives as P  # noqa: E402
from wgpu_cars.scene.gltf import load_gltf  # noqa: E402
from wgpu_cars.scene.scene import transform  # noqa: E402

OUT = ROOT / "out" / "animation"
JOINTS = 5
SPACING = 0.75
DURATION = 2.0


def quat(axis, deg):
    a = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    h = math.radians(deg) / 2
    return [*(a * math.sin(h)), math.cos(h)]


def qmul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return [aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz]


def tentacle(g: Gltf, material: int) -> None:
    ys = np.linspace(0.0, SPACING * (JOINTS - 1) + 0.001, 31)
    radius = 0.28 * (1.0 - 0.75 * ys / ys[-1]) + 0.02
    tube = P.lathe(np.stack([radius, ys], axis=1), segments=24)
    y = tube.positions[:, 1].astype(np.float64)
    j0 = np.clip(np.floor(y / SPACING), 0, JOINTS - 1).astype(np.uint8)
    j1 = np.clip(j0 + 1, 0, JOINTS - 1).astype(np.uint8)
    w1 = np.where(j1 != j0, np.clip(y / SPACING - j0, 0.0, 1.0), 0.0)
    z = np.zeros_like(y)
    joints = np.stack([j0, j1, j0 * 0, j0 * 0], axis=1).astype(np.uint8)
    weights = np.round(np.stack([1.0 - w1, w1, z, z], axis=1) * 65535).astype(np.uint16)
    m = g.mesh(tube.positions, tube.indices.reshape(-1), material, NORMAL=tube.normals,
               JOINTS_0=g.accessor(joints), WEIGHTS_0=g.accessor(weights, normalized=True))
    nodes = []
    for k in range(JOINTS):
        nodes.append(g.node(root=k == 0, name=f"joint{k}", translation=[0.0, 0.0 if k == 0 else SPACING, 0.0]))
        if k:
            g.json["nodes"][nodes[k - 1]]["children"] = [nodes[k]]
    inverse = [np.array([[1, 0, 0, 0], [0, 1, 0, -SPACING * k], [0, 0, 1, 0], [0, 0, 0, 1.0]]) for k in range(JOINTS)]
    skin = g.skin(nodes, inverse)
    g.node(name="tentacle", mesh=m, skin=skin)
    times = np.linspace(0.0, DURATION, 9)
    for k, n in enumerate(nodes[1:], 1):
        keys = [qmul(quat((0, 0, 1), 24.0 * math.sin(2 * math.pi * t / DURATION - 0.6 * k)),
                     quat((1, 0, 0), 12.0 * math.cos(2 * math.pi * t / DURATION - 0.4 * k))) for t in times]
        g.animate(n, "rotation", times, keys, animation="sway")


def blob(g: Gltf, material: int) -> None:
    s = P.sphere(0.45, 32, 16)
    p = s.positions.astype(np.float64)
    squash = np.stack([p[:, 0] * 0.35, -0.45 * p[:, 1], p[:, 2] * 0.35], axis=1)  # lower and wider
    bulge = np.zeros_like(p)
    front = np.clip(p[:, 2] / 0.45, 0.0, 1.0) ** 2
    bulge[:, 2] = 0.35 * front
    n = s.normals.astype(np.float64)
    dn_squash = np.stack([n[:, 0] * 0.0, n[:, 1] * 0.8, n[:, 2] * 0.0], axis=1)
    m = g.mesh(s.positions, s.indices.reshape(-1), material, NORMAL=s.normals)
    g.json["meshes"][m]["primitives"][0]["targets"] = [
        {"POSITION": g.accessor(squash.astype(np.float32)), "NORMAL": g.accessor(dn_squash.astype(np.float32))},
        {"POSITION": g.accessor(bulge.astype(np.float32))}]
    node = g.node(name="blob", mesh=m, translation=[1.3, 0.45, 0.3])
    t = np.linspace(0.0, DURATION, 5)
    vals = [[0.0, 0.0], [0.8, 0.0], [0.0, 0.0], [0.0, 1.0], [0.0, 0.0]]
    out = []
    for v in vals:  # CUBICSPLINE: per key in-tangents, values, out-tangents (zero tangents: eased)
        out += [0.0, 0.0] + v + [0.0, 0.0]
    g.animate(node, "weights", t, out, "CUBICSPLINE", animation="sway")


def build(path: Path) -> Path:
    g = Gltf()
    orange = g.material(pbrMetallicRoughness={"baseColorFactor": [0.85, 0.32, 0.08, 1], "metallicFactor": 0.0, "roughnessFactor": 0.4})
    teal = g.material(pbrMetallicRoughness={"baseColorFactor": [0.1, 0.55, 0.6, 1], "metallicFactor": 0.0, "roughnessFactor": 0.3})
    tentacle(g, orange)
    blob(g, teal)
    return g.write(path)


def scene(path: Path) -> Scene:
    sc = Scene(name="tentacle")
    sc.add("tentacle", load_gltf(path))
    sc.add("floor", Model.single("floor", P.plane((10, 6)), Material(base_color=(0.45, 0.45, 0.45, 1.0), roughness=0.85)),
           transform((0, 0, 0)), cast_shadows=False)
    sc.environment = procedural_sky(256, ground=(0.2, 0.2, 0.2))
    sc.lights = [Light("directional", intensity=3.0, direction=(-0.45, -0.8, -0.4), cast_shadows=True)]
    sc.camera = Camera(position=(0.9, 2.2, 6.2), target=(0.6, 1.3, 0.0), fov_y=40.0, near=0.1, far=60.0)
    return sc


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    path = build(OUT / "tentacle.gltf")
    sc = scene(path)
    fps = 3.5
    job = Job(scenes=[SceneEntry("tentacle", scene=sc)], cameras=[Still()], size=(256, 192), animation=AnimationSpec("sway", fps))
    report = render_batch(job, OUT / "skinning_frames", engine="inline")
    assert report.ok, report.failed
    files = sorted((OUT / "skinning_frames").glob("tentacle-still-default-*.png"))
    tiles = [label(np.asarray(iio.imread(f))[..., :3], f"t = {k / fps:.2f} s") for k, f in enumerate(files)]
    sheet("animation_skinning", tiles, 4)


if __name__ == "__main__":
    main()
