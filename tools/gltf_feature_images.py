"""Render the glTF feature sheet of docs/formats.md into docs/img/gltf_features.jpg.

    .venv/bin/python tools/gltf_feature_images.py

Every model is a small glTF file built here with the tests' builder (tests/fixtures/gltf_builder.py), loaded
by our reader, and rendered under the procedural sky and a sun: a vertex-coloured sphere; an open
half-cylinder with doubleSided false and true (its inside is its back faces); blended panes over a checker;
a two-UV-set tile (colour on TEXCOORD_0 repeated 4x, an occlusion blob on TEXCOORD_1 once); and a strip per
wrap mode at u in [0, 3], the last with a rotated KHR_texture_transform.
"""

from __future__ import annotations

import math
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tools"))

from fixtures.gltf_builder import Gltf  # noqa: E402
from readme_images import label, sheet  # noqa: E402

from wgpu_cars.renderer import Renderer  # noqa: E402
from wgpu_cars.scene import Camera, Light, Material, Model, Scene, TextureRef, load_model, procedural_sky  # noqa: E402
from wgpu_cars.scene import primitives as P  # noqa: E402
from wgpu_cars.scene.scene import transform  # noqa: E402

TILE = (320, 240)
REPEAT, CLAMP, MIRROR, LINEAR = 10497, 33071, 33648, 9729


def add_mesh(g: Gltf, mesh, material: int, **extra) -> int:
    """A primitives.py mesh as a glTF mesh + node (its UVs back to glTF's v-down convention)."""
    uv = mesh.uvs.astype(np.float32)  # MeshData.uvs are in sampling space already: v down, as glTF
    m = g.mesh(mesh.positions, mesh.indices.reshape(-1), material, NORMAL=mesh.normals, TEXCOORD_0=uv, **extra)
    return g.node(mesh=m)


def stage(model: Model, camera: Camera, floor: bool = True, at=None) -> Scene:
    sc = Scene(name="gltf")
    sc.add("model", model, at if at is not None else np.eye(4))
    if floor:
        sc.add("floor", Model.single("floor", P.plane((12, 12)), Material(base_color=(0.5, 0.5, 0.5, 1.0), roughness=0.8)),
               transform((0, -0.01, 0)), cast_shadows=False)
    sc.environment = procedural_sky(256, ground=(0.2, 0.2, 0.2))
    sc.lights = [Light("directional", intensity=3.0, direction=(-0.4, -0.8, -0.45), cast_shadows=True)]
    sc.camera = camera
    return sc


def vertex_coloured(tmp: Path) -> Scene:
    g = Gltf()
    sph = P.sphere(0.6, 48, 24)
    rgb = (sph.normals * 0.5 + 0.5) ** 3  # linear RGB from the direction, saturated
    colours = np.concatenate([rgb, np.ones((sph.vertex_count, 1))], axis=1).astype(np.float32)
    mat = g.material(pbrMetallicRoughness={"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0, "roughnessFactor": 0.35})
    add_mesh(g, sph, mat, COLOR_0=colours)
    model = load_model(g.write(tmp / "vertex_colours.gltf"))
    return stage(model, Camera(position=(1.3, 1.3, 2.0), target=(0, 0.55, 0), fov_y=40), at=transform((0, 0.6, 0)))


def half_pipe(tmp: Path, double_sided: bool) -> Scene:
    g = Gltf()
    n = 24
    a = np.linspace(0, math.pi, n + 1)
    pos, nrm, idx = [], [], []
    for t in a:
        for z in (-0.7, 0.7):
            pos.append([math.cos(t) * 0.7, math.sin(t) * 0.7, z])
            nrm.append([math.cos(t), math.sin(t), 0.0])  # outward: the inside is the back
    for i in range(n):
        k = 2 * i
        idx += [k, k + 2, k + 1, k + 1, k + 2, k + 3]
    checker = np.zeros((8, 8, 3), np.uint8)
    checker[(np.add.outer(np.arange(8), np.arange(8)) % 2) == 0] = (230, 120, 30)
    checker[(np.add.outer(np.arange(8), np.arange(8)) % 2) == 1] = (240, 230, 210)
    uv = [[i / n, float(side)] for i in range(n + 1) for side in (0, 1)]
    tex = g.texture(checker, {"magFilter": 9728, "minFilter": 9987})  # NEAREST, LINEAR_MIPMAP_LINEAR
    mat = g.material(pbrMetallicRoughness={"baseColorTexture": {"index": tex}, "metallicFactor": 0.0, "roughnessFactor": 0.5},
                     doubleSided=double_sided)
    m = g.mesh(np.array(pos, np.float32), np.array(idx), mat, NORMAL=np.array(nrm, np.float32), TEXCOORD_0=np.array(uv, np.float32))
    g.node(mesh=m)
    model = load_model(g.write(tmp / f"half_pipe_{int(double_sided)}.gltf"))
    # turned over into a trough on the floor, seen from above one end: its inside (the back faces) faces the camera
    return stage(model, Camera(position=(0.9, 1.9, 2.1), target=(0, 0.3, 0), fov_y=40), at=transform((0, 0.75, 0), (0, 0, 180)))


def blended(tmp: Path) -> Scene:
    g = Gltf()
    for i, colour in enumerate(([1, 0.1, 0.1, 0.45], [0.1, 0.9, 0.2, 0.45], [0.15, 0.3, 1.0, 0.6])):
        mat = g.material(pbrMetallicRoughness={"baseColorFactor": colour, "metallicFactor": 0.0, "roughnessFactor": 0.15},
                         alphaMode="BLEND", doubleSided=True)
        pane = P.box((0.8, 0.8, 0.02)).transformed(transform((-0.45 + 0.45 * i, 0.55 + 0.12 * i, -0.35 * i), (0, 20, 0)))
        add_mesh(g, pane, mat)
    model = load_model(g.write(tmp / "blended.gltf"))
    sc = stage(model, Camera(position=(0.3, 1.1, 2.6), target=(0, 0.6, -0.3), fov_y=40))
    check = np.zeros((2, 2, 4), np.uint8)
    check[..., 3] = 255
    check[0, 0, :3] = check[1, 1, :3] = 230
    check[0, 1, :3] = check[1, 0, :3] = 40
    wall = Material(base_color=(1, 1, 1, 1), roughness=0.8,
                    textures={"base_color": TextureRef("checker", np.repeat(np.repeat(check, 4, 0), 4, 1))},
                    uv_scale=(4.0, 4.0))
    sc.add("wall", Model.single("wall", P.plane((4, 4)), wall), transform((0, 1.0, -1.3), (90, 0, 0)), cast_shadows=False)
    return sc


def two_uv_sets(tmp: Path) -> Scene:
    g = Gltf()
    colour = np.zeros((4, 4, 3), np.uint8)
    colour[::2, ::2] = colour[1::2, 1::2] = (40, 110, 200)
    colour[1::2, ::2] = colour[::2, 1::2] = (235, 225, 200)
    y, x = np.mgrid[0:64, 0:64]
    r = np.hypot(x - 31.5, y - 31.5) / 32.0
    blob = np.clip(255 * (0.15 + 0.85 * np.clip(r, 0, 1) ** 0.7), 0, 255).astype(np.uint8)
    ao = np.repeat(blob[..., None], 3, axis=2)
    ao = 255 - ao + 40  # dark in the middle: an occlusion blob
    t_col = g.texture(colour, {"magFilter": 9728, "minFilter": 9728})
    t_ao = g.texture(np.clip(ao, 0, 255).astype(np.uint8))
    mat = g.material(pbrMetallicRoughness={"baseColorTexture": {"index": t_col, "texCoord": 0}, "metallicFactor": 0.0},
                     occlusionTexture={"index": t_ao, "texCoord": 1, "strength": 1.0})
    tile = P.plane((1.6, 1.6))
    uv0 = tile.uvs * 4.0  # the colour checker repeated 4 times
    m = g.mesh(tile.positions, tile.indices.reshape(-1), mat, NORMAL=tile.normals, TEXCOORD_0=uv0.astype(np.float32),
               TEXCOORD_1=tile.uvs.astype(np.float32))  # the occlusion once, over the whole tile
    g.node(mesh=m)
    model = load_model(g.write(tmp / "two_uv_sets.gltf"))
    sc = stage(model, Camera(position=(0.0, 1.9, 1.6), target=(0, 0, 0), fov_y=42), floor=False, at=transform((0, 0.01, 0)))
    sc.lights = []  # ambient only: occlusion multiplies the ambient term
    sc.settings = {"environment.intensity": 2.5}
    return sc


def wrap_modes(tmp: Path) -> Scene:
    g = Gltf()
    arrow = np.full((16, 16, 3), 235, np.uint8)
    arrow[6:10, 2:11] = (200, 40, 30)  # a red arrow pointing right
    for k in range(5):
        arrow[3 + k: 13 - k, 10 + k] = (200, 40, 30)
    strip = P.plane((2.4, 0.6))
    uv = strip.uvs.copy()
    uv[:, 0] *= 3.0  # u from 0 to 3
    for i, (wrap, rot) in enumerate(((REPEAT, 0.0), (MIRROR, 0.0), (CLAMP, 0.0), (REPEAT, math.pi / 2))):
        tex = g.texture(arrow, {"magFilter": LINEAR, "minFilter": LINEAR, "wrapS": wrap, "wrapT": CLAMP})
        info = {"index": tex}
        if rot:
            info["extensions"] = {"KHR_texture_transform": {"rotation": rot, "scale": [1.0, 3.0]}}
        mat = g.material(pbrMetallicRoughness={"baseColorTexture": info, "metallicFactor": 0.0}, extensions={"KHR_materials_unlit": {}})
        m = g.mesh(strip.positions + [0, 0, -1.05 + 0.7 * i], strip.indices.reshape(-1), mat, NORMAL=strip.normals,
                   TEXCOORD_0=uv.astype(np.float32))
        g.node(mesh=m)
    model = load_model(g.write(tmp / "wrap_modes.gltf"))
    return stage(model, Camera(position=(0.0, 3.6, 0.6), target=(0, 0, 0.05), fov_y=42), floor=False)


def main() -> None:
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        items = [
            (vertex_coloured(tmp), "COLOR_0 (vertex colours)"),
            (half_pipe(tmp, False), "doubleSided: false (inside culled)"),
            (half_pipe(tmp, True), "doubleSided: true"),
            (blended(tmp), "alphaMode BLEND, sorted"),
            (two_uv_sets(tmp), "colour on TEXCOORD_0, AO on TEXCOORD_1"),
            (wrap_modes(tmp), "repeat / mirror / clamp / rotated"),
        ]
        tiles = [label(Renderer(TILE).render(sc), text) for sc, text in items]
    path = sheet("gltf_features", tiles, 3)
    assert path.stat().st_size < 150 * 1024, f"{path} is {path.stat().st_size // 1024} KB"


if __name__ == "__main__":
    main()
