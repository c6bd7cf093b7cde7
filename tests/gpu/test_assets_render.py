"""What the loaders bring reaches the renderer safely: blend as dither under transparency.mode=dither, and a glTF
using every loaded feature renders finite pixels (each feature's own test is in test_gltf_features.py)."""

import json
import math

import numpy as np
from fixtures.gltf_builder import Gltf

from wgpu_cars.app.cli import main
from wgpu_cars.scene import Camera, Material, Model, Scene, load_scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.scene import transform

SIZE = 64


def coverage(renderer_factory, material, settings=None):
    sc = Scene()
    sc.add("quad", Model.single("quad", P.plane((1, 1)), material), transform((0, 0, 0), (90, 0, 0)))
    sc.camera = Camera(position=(0, 0, 3), target=(0, 0, 0), fov_y=40, near=0.1, far=100.0)
    r = renderer_factory((SIZE, SIZE), settings)
    r.keep_resources = True
    r.render(sc)
    return r.read_resource("depth")[..., 0] > 0


def test_blend_under_transparency_mode_dither_is_the_screen_door_of_its_coverage(renderer_factory):
    # the cheap option draws a blended material in the G-buffer, dithered by coverage = base alpha x opacity
    dither = {"transparency.mode": "dither"}
    before = coverage(renderer_factory, Material(base_color=(1, 0, 0, 1.0), opacity=0.5, alpha_mode="dither"))
    now = coverage(renderer_factory, Material(base_color=(1, 0, 0, 0.5), alpha_mode="blend"), dither)
    assert np.array_equal(before, now) and 0.1 < now.mean() < 0.4  # the same screen-door pixels, about half the quad
    mtl = coverage(renderer_factory, Material(base_color=(1, 0, 0, 1.0), opacity=0.5, alpha_mode="blend"), dither)  # MTL d 0.5
    assert np.array_equal(before, mtl)
    # blended (the default): not in the G-buffer at all, drawn by the transparent pass
    assert not coverage(renderer_factory, Material(base_color=(1, 0, 0, 0.5), alpha_mode="blend")).any()


def test_a_gltf_with_every_loaded_feature_renders(renderer_factory, tmp_path):
    g = Gltf()
    rgba = np.zeros((4, 4, 4), np.uint8)
    rgba[..., 1], rgba[..., 3] = 200, 128
    tex = g.texture(rgba, {"wrapS": 33071, "wrapT": 33648, "minFilter": 9728})
    tt = {"KHR_texture_transform": {"offset": [0.1, 0.2], "rotation": 0.5, "scale": [2, 2], "texCoord": 1}}
    orm = g.texture(np.full((2, 2, 3), (255, 128, 0), np.uint8))
    mat = g.material(pbrMetallicRoughness={"baseColorTexture": {"index": tex, "extensions": tt},
                                           "metallicRoughnessTexture": {"index": orm}},
                     occlusionTexture={"index": orm, "strength": 0.5}, alphaMode="BLEND", doubleSided=True,
                     emissiveFactor=[1, 0.5, 0], extensions={"KHR_materials_emissive_strength": {"emissiveStrength": 3.0}})
    g.quad(mat, TEXCOORD_0=[[0, 0], [1, 0], [1, 1], [0, 1]], TEXCOORD_1=[[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]],
           COLOR_0=[[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1], [1, 1, 1, 0.5]])
    g.json["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "spot", "intensity": 5.0, "range": 10.0},
                                                               {"type": "directional", "intensity": 2.0}]}}
    h = math.sin(math.radians(-20) / 2), math.cos(math.radians(-20) / 2)
    g.node(translation=[0.5, 0.5, 3], extensions={"KHR_lights_punctual": {"light": 0}})
    g.node(rotation=[h[0], 0, 0, h[1]], extensions={"KHR_lights_punctual": {"light": 1}})
    g.json["cameras"] = [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.05}}]
    g.node(translation=[0.5, 0.5, 2.5], camera=0)
    sc = load_scene(g.write(tmp_path / "all.gltf"))
    assert [l.kind for l in sc.lights] == ["spot", "directional"]
    r = renderer_factory((SIZE, SIZE))
    img = r.render_hdr(sc)
    assert np.all(np.isfinite(img)) and img[..., :3].max() > 0.05


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_gltf_warnings_reach_the_stats_notes(tmp_path, capsys, gpu):
    g = Gltf()
    g.quad(COLOR_0=[[1, 0, 0, 1]] * 4)
    g.json["animations"] = [{"channels": [], "samplers": []}]
    model = g.write(tmp_path / "anim.gltf")
    stats = tmp_path / "s.json"
    rc, out, err = run(capsys, "render", str(model), "--size", "32x18", "--no-cache", "-o", str(tmp_path / "o.png"), "--stats", str(stats),
                       "--set", "ssao.enabled=false")
    assert rc == 0
    line = f"{model}: animations[0].channels: expected a non-empty array; animation 0 is not played"
    assert f"warning: {line}" in err and err.count("animations[0]") == 1
    with_warnings = json.loads(stats.read_text())
    assert with_warnings["warnings"] == [line]
    extra = tmp_path / "s2.json"
    run(capsys, "render", "--size", "32x18", "--no-cache", "-o", str(tmp_path / "b.png"), "--stats", str(extra),
        "--set", "ssao.enabled=false")
    without = json.loads(extra.read_text())
    assert without["warnings"] == []
    # one shape with and without model warnings: notes is the frame graph's object (resource -> note) in both
    assert isinstance(with_warnings["notes"], dict) and isinstance(without["notes"], dict)
    assert "gb_emissive" in with_warnings["notes"]  # the quad does not emit: the graph says what it folded away
    assert all(isinstance(v, str) for v in (*with_warnings["notes"].values(), *without["notes"].values()))
