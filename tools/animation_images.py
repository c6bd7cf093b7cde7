"""docs/animation.md's figure: a hand-built animated glTF truck, as frames of `wgpu-cars batch --animation`.

    .venv/bin/python tools/animation_images.py            # writes out/animation/truck.gltf and docs/img/animation_truck.jpg
    wgpu-cars batch out/animation/truck.gltf --animation drive --fps 12 -o out/animation/frames --video out/animation/truck.mp4

The truck (tests/fixtures/gltf_builder.py, from the specification): a chassis node driving 4 m along +X in
2 s (translation, LINEAR), four wheels under it rolling without slipping (rotation, LINEAR, a key every
quarter turn, 0.4 m radius: 4 / (2 pi 0.4) = 1.59 turns), a cab bouncing on the chassis (translation,
CUBICSPLINE, tangents in m/s), and a tailgate that drops open at 1 s (rotation, STEP). A sun casts the
moving shadows on a static floor. The sheet is 8 frames of that batch (inline engine), each labelled with
its time.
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
RADIUS = 0.4
DISTANCE = 4.0
DURATION = 2.0


def quat(axis, deg):
    a = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    h = math.radians(deg) / 2
    return [*(a * math.sin(h)), math.cos(h)]


def mesh(g: Gltf, m, material: int) -> int:
    return g.mesh(m.positions, m.indices.reshape(-1), material, NORMAL=m.normals, TEXCOORD_0=m.uvs.astype(np.float32))


def truck(path: Path) -> Path:
    g = Gltf()
    red = g.material(pbrMetallicRoughness={"baseColorFactor": [0.75, 0.08, 0.05, 1], "metallicFactor": 0.0, "roughnessFactor": 0.45})
    grey = g.material(pbrMetallicRoughness={"baseColorFactor": [0.6, 0.6, 0.62, 1], "metallicFactor": 1.0, "roughnessFactor": 0.35})
    black = g.material(pbrMetallicRoughness={"baseColorFactor": [0.03, 0.03, 0.03, 1], "metallicFactor": 0.0, "roughnessFactor": 0.8})
    chassis = g.node(name="chassis", translation=[-DISTANCE / 2, RADIUS, 0.0])
    bed = g.node(root=False, name="bed", mesh=mesh(g, P.box((2.2, 0.35, 1.3)), grey), translation=[-0.35, 0.35, 0.0])
    cab = g.node(root=False, name="cab", mesh=mesh(g, P.box((0.9, 0.8, 1.25)), red), translation=[1.0, 0.75, 0.0])
    gate_mesh = mesh(g, P.box((0.06, 0.5, 1.3)), red)
    gate_mesh_node = g.node(root=False, name="gate_panel", mesh=gate_mesh, translation=[0.0, 0.25, 0.0])
    gate = g.node(root=False, name="tailgate", children=[gate_mesh_node], translation=[-1.45, 0.2, 0.0])
    wheel = P.cylinder(RADIUS, 0.3, 24)  # along Y: turned onto Z below
    wheel_mesh = mesh(g, wheel, black)
    spoke_mesh = mesh(g, P.box((0.62, 0.1, 0.32)), grey)  # across the hub, so the roll shows
    wheels = []
    for x in (-1.0, 0.95):
        for z in (-0.7, 0.7):
            hub = g.node(root=False, name=f"wheel_{'rf'[x > 0]}{'lr'[z > 0]}", translation=[x, 0.0, z])
            tyre = g.node(root=False, name=f"tyre_{len(wheels)}", mesh=wheel_mesh, rotation=quat((1, 0, 0), 90))
            spoke = g.node(root=False, name=f"spoke_{len(wheels)}", mesh=spoke_mesh)
            g.json["nodes"][hub]["children"] = [tyre, spoke]
            wheels.append(hub)
    g.json["nodes"][chassis]["children"] = [bed, cab, gate, *wheels]
    # drive: along +X (LINEAR); the wheels roll about -Z at distance / radius radians, a key every quarter turn
    g.animate(chassis, "translation", [0.0, DURATION], [[-DISTANCE / 2, RADIUS, 0.0], [DISTANCE / 2, RADIUS, 0.0]], animation="drive")
    turns = math.degrees(DISTANCE / RADIUS)
    n = int(math.ceil(turns / 90.0))
    times = np.linspace(0.0, DURATION, n + 1)
    for hub in wheels:
        g.animate(hub, "rotation", times, [quat((0, 0, 1), -turns * k / n) for k in range(n + 1)], animation="drive")
    # the cab bounces on its springs: CUBICSPLINE, (in-tangent, value, out-tangent) per key, tangents in m/s
    y0 = 0.75
    keys = [0.0, 0.5, 1.0, 1.5, 2.0]
    bounce = []
    for k in range(len(keys)):
        up = 0.06 if k % 2 else 0.0
        slope = 0.0 if k % 2 else 0.4 * (-1 if k % 4 == 2 else 1)
        bounce += [[0.0, slope, 0.0], [1.0, y0 + up, 0.0], [0.0, slope, 0.0]]
    g.animate(cab, "translation", keys, bounce, "CUBICSPLINE", animation="drive")
    # the tailgate drops open at 1 s: STEP
    g.animate(gate, "rotation", [0.0, 1.0], [quat((0, 0, 1), 0), quat((0, 0, 1), 100)], "STEP", animation="drive")
    return g.write(path)


def scene(path: Path) -> Scene:
    sc = Scene(name="truck")
    sc.add("truck", load_gltf(path))
    sc.add("floor", Model.single("floor", P.plane((14, 8)), Material(base_color=(0.45, 0.45, 0.45, 1.0), roughness=0.85)),
           transform((0, 0, 0)), cast_shadows=False)
    sc.environment = procedural_sky(256, ground=(0.2, 0.2, 0.2))
    sc.lights = [Light("directional", intensity=3.0, direction=(-0.35, -0.8, -0.5), cast_shadows=True)]
    sc.camera = Camera(position=(0.6, 2.6, 7.8), target=(0.0, 0.7, 0.0), fov_y=42.0, near=0.1, far=60.0)
    return sc


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    path = truck(OUT / "truck.gltf")
    sc = scene(path)
    fps = 3.5
    job = Job(scenes=[SceneEntry("truck", scene=sc)], cameras=[Still()], size=(320, 180), animation=AnimationSpec("drive", fps))
    report = render_batch(job, OUT / "sheet_frames", engine="inline")
    assert report.ok, report.failed
    files = sorted((OUT / "sheet_frames").glob("truck-still-default-*.png"))
    tiles = [label(np.asarray(iio.imread(f))[..., :3], f"t = {k / fps:.2f} s") for k, f in enumerate(files)]
    sheet("animation_truck", tiles, 4)


if __name__ == "__main__":
    main()
