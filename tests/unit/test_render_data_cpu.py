"""Render data without a GPU: camera intrinsics and conventions, the id table, class labels from files, the
output names, the depth conversion, and the files (EXR, 16-bit PNG) byte for byte."""

from __future__ import annotations

import io
import json
import math

import numpy as np
import OpenEXR
import pytest
from fixtures.gltf_builder import Gltf
from PIL import Image

from wgpu_cars import data as D
from wgpu_cars import output
from wgpu_cars.app.jobs import RandomViews
from wgpu_cars.errors import AssetError, SettingsError
from wgpu_cars.frame.ids import IdTable
from wgpu_cars.scene import load_scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.camera import Camera
from wgpu_cars.scene.gltf import load_gltf
from wgpu_cars.scene.material import Material
from wgpu_cars.scene.model import Model, SubMesh
from wgpu_cars.scene.scene import Scene, transform

# -- the camera ---------------------------------------------------------------------------------------------------------


def clip_to_pixel(cam, w, h, p):
    """Where the renderer's matrices put world point p, in K's convention (centre of pixel (i, j) at (i, j))."""
    rel = np.append(np.asarray(p, float) - cam.eye, 1.0)
    c = cam.projection(w / h) @ cam.rotation() @ rel
    ndc = c[:2] / c[3]
    return np.array([(ndc[0] + 1) / 2 * w - 0.5, (1 - ndc[1]) / 2 * h - 0.5])


@pytest.mark.parametrize("size", [(640, 480), (33, 17)])
def test_K_of_a_symmetric_camera_is_its_field_of_view(size):
    w, h = size
    cam = Camera(position=(1.0, 2.0, 3.0), target=(0.0, 0.5, 0.0), fov_y=40.0)
    K = cam.intrinsics(w, h)
    f = h / 2 / math.tan(math.radians(20.0))
    assert np.allclose(K, [[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1]])
    assert np.allclose(cam.intrinsics(w, h, "half")[:2, 2], [w / 2, h / 2])


def test_projecting_with_K_and_world_to_cam_is_what_the_renderer_draws():
    K = np.array([[510.0, 0.0, 300.2], [0.0, 490.0, 260.7], [0.0, 0.0, 1.0]])
    c2w = np.eye(4)
    ang = 0.4
    c2w[:3, :3] = np.array([[math.cos(ang), 0, math.sin(ang)], [0, 1, 0], [-math.sin(ang), 0, math.cos(ang)]]) @ np.diag([1, -1, -1])
    c2w[:3, 3] = (0.5, 1.0, 6.0)
    cam = Camera.from_intrinsics(K, 640, 480, cam_to_world=c2w, convention="opengl", near=0.05, far=100.0)
    rng = np.random.default_rng(3)
    w2c = cam.world_to_cam("opencv")
    for p in rng.normal(size=(20, 3)) * 2.0:
        q = w2c[:3, :3] @ p + w2c[:3, 3]
        if q[2] <= 0.1:
            continue
        expect = (K @ (q / q[2]))[:2]
        assert np.allclose(clip_to_pixel(cam, 640, 480, p), expect, atol=1e-8)
    assert np.allclose(cam.intrinsics(640, 480), K)
    assert np.allclose(cam.cam_to_world("opengl"), c2w, atol=1e-12)
    # a render at twice the size scales K
    assert np.allclose(cam.intrinsics(1280, 960, "half"), np.diag([2, 2, 1]) @ cam.intrinsics(640, 480, "half"))


def test_conventions_round_trip_and_relate_by_the_axis_flip():
    cam = Camera(position=(-3.0, 1.0, 2.0), target=(1.0, 0.0, -1.0), up=(0.1, 1.0, 0.0), fov_y=35.0)
    cv, gl = cam.cam_to_world("opencv"), cam.cam_to_world("opengl")
    assert np.allclose(cv[:3, :3], gl[:3, :3] @ np.diag([1, -1, -1]))
    assert np.allclose(cv[:3, 2], cam.forward())
    assert np.allclose(gl, np.linalg.inv(cam.view()))
    assert np.allclose(cam.world_to_cam("opencv") @ cv, np.eye(4))
    back = Camera.from_intrinsics(cam.intrinsics(320, 200), 320, 200, cam_to_world=cv, near=cam.near, far=cam.far)
    assert np.allclose(back.view(), cam.view(), atol=1e-12)
    assert np.allclose(back.projection(1.6), cam.projection(1.6))


def test_an_off_centre_camera_frustum_is_its_projection():
    K = [[200.0, 0, 40.0], [0, 260.0, 150.0], [0, 0, 1]]
    cam = Camera.from_intrinsics(K, 320, 200)
    l, r, b, t = cam.tan_extents(1.6)
    # the image's edges, through K (integer centres: the left edge is at -0.5)
    assert np.isclose(l, (-0.5 - 40.0) / 200.0) and np.isclose(r, (319.5 - 40.0) / 200.0)
    assert np.isclose(t, (150.0 + 0.5) / 260.0) and np.isclose(b, -(199.5 - 150.0) / 260.0)


@pytest.mark.parametrize("K, msg", [
    ([[100, 1, 50], [0, 100, 50], [0, 0, 1]], "no skew"),
    ([[100, 0, 50], [0, -100, 50], [0, 0, 1]], "fx and fy must be > 0"),
    ([[100, 0, 50], [0, 100], [0, 0, 1]], "3x3"),
    ([[100, 0, 50], [0, 100, np.nan], [0, 0, 1]], "finite"),
    ([[1e-3, 0, 50], [0, 1e-3, 50], [0, 0, 1]], "outside"),
])
def test_bad_intrinsics_are_one_line(K, msg):
    with pytest.raises(AssetError, match=msg):
        Camera.from_intrinsics(K, 100, 100)


def test_bad_poses_and_names_are_one_line():
    K = [[100, 0, 50], [0, 100, 50], [0, 0, 1]]
    with pytest.raises(AssetError, match="orthonormal"):
        Camera.from_intrinsics(K, 100, 100, cam_to_world=np.diag([2.0, 1, 1, 1]))
    with pytest.raises(AssetError, match="convention"):
        Camera.from_intrinsics(K, 100, 100, cam_to_world=np.eye(4), convention="directx")
    with pytest.raises(AssetError, match="whole pixels"):
        Camera().intrinsics(0, 10)
    cam = Camera.from_intrinsics(K, 100, 100)
    with pytest.raises(AssetError, match="pinhole"):
        cam.fov_y = 30.0  # its projection is its K: fov_y follows it


# -- ids and classes -------------------------------------------------------------------------------------------------------


def two_part_model():
    m = Material()
    return Model("car", [SubMesh("body", P.box(), 0, "car"), SubMesh("wheel", P.box(), 0, "wheel"), SubMesh("trim", P.box(), 0)], [m])


def test_ids_follow_the_formula_and_classes_their_precedence():
    sc = Scene()
    sc.add("ground", Model.single("plane", P.plane(), Material()), semantic_class="road")
    sc.add("cars", two_part_model(), np.stack([transform((x, 0, 0)) for x in range(3)]), semantic_class="vehicle")
    sc.add("thing", Model.single("box", P.box(), Material()))
    t = IdTable.build(sc)
    assert t.total == 1 + 3 * 3 + 1
    assert t.class_ids == {"car": 1, "road": 2, "vehicle": 3, "wheel": 4}
    assert t.lookup(1) == {"object": "ground", "instance": 0, "submesh": "plane", "class": "road"}
    # cars: first id 2, instance k, sub-mesh s -> 2 + 3 k + s; the sub-mesh's class beats the object's
    assert t.lookup(2 + 3 * 2 + 1) == {"object": "cars", "instance": 2, "submesh": "wheel", "class": "wheel"}
    assert t.lookup(2 + 3 * 1 + 2)["class"] == "vehicle"
    assert t.lookup(11) == {"object": "thing", "instance": 0, "submesh": "box", "class": None}
    assert t.lookup(0) is None and t.lookup(12) is None
    assert list(t.ids(1, [0, 2], 1)) == [3, 9]
    inst = np.array([[0, 1, 3], [9, 10, 11]], np.uint32)
    assert t.semantic(inst).tolist() == [[0, 2, 4], [4, 3, 0]]
    j = t.to_json()
    assert j["ids"]["9"] == "cars[2]/wheel" and j["count"] == 11
    assert json.loads(json.dumps(j)) == j


def test_class_numbering_can_be_fixed_and_is_checked():
    sc = Scene()
    sc.add("cars", two_part_model())
    assert IdTable.build(sc, ["wheel", "car", "tree"]).class_ids == {"wheel": 1, "car": 2, "tree": 3}
    assert IdTable.build(sc, {"car": 10, "wheel": 20}).class_ids == {"car": 10, "wheel": 20}
    for bad, msg in ((["car"], "'wheel'"), ({"car": 0, "wheel": 1}, r"\[1, 65535\]"), ({"car": 1, "wheel": 1}, "own id"),
                     ("car", "expected None")):
        with pytest.raises(SettingsError, match=msg):
            IdTable.build(sc, bad)


def test_gltf_node_extras_give_classes_to_their_subtree(tmp_path):
    g = Gltf()
    pos = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    m = g.mesh(pos, [0, 1, 2])
    wheel = g.node(root=False, mesh=m, name="wheel", extras={"class": "wheel"})
    door = g.node(root=False, mesh=m, name="door")
    g.node(name="car", mesh=m, children=[wheel, door], extras={"class": "car", "other": 1})
    g.node(name="lamp", mesh=m)
    model = load_gltf(g.write(tmp_path / "car.gltf"))
    assert {sm.name: sm.semantic_class for sm in model.submeshes} == {"car": "car", "wheel": "wheel", "door": "car", "lamp": None}
    doc = g.doc()
    doc["nodes"][0]["extras"]["class"] = 5
    with pytest.raises(AssetError, match=r"nodes\[0\]\.extras\.class: expected a class name"):
        load_gltf(g.write(tmp_path / "bad.gltf", doc))


def test_scene_file_class_key(tmp_path):
    (tmp_path / "s.toml").write_text('[[models]]\nbuiltin = "cube"\nclass = "crate"\n[[models]]\nbuiltin = "sphere"\n')
    sc = load_scene(tmp_path / "s.toml")
    assert [o.semantic_class for o in sc.objects] == ["crate", None]
    (tmp_path / "b.toml").write_text('[[models]]\nbuiltin = "cube"\nclass = ""\n')
    with pytest.raises(AssetError, match=r"models\[0\]\.class"):
        load_scene(tmp_path / "b.toml")
    (tmp_path / "c.toml").write_text('[[models]]\nbuiltin = "cube"\nclass = 3\n')
    with pytest.raises(AssetError, match=r"models\[0\]\.class"):
        load_scene(tmp_path / "c.toml")


def test_classes_survive_posing():
    sc = Scene()
    sc.add("cars", two_part_model(), semantic_class="vehicle")
    posed = sc.at(0.0)
    assert IdTable.build(posed).class_ids == IdTable.build(sc).class_ids


# -- names, depth, files -------------------------------------------------------------------------------------------------


def test_output_names_are_checked():
    assert D.parse_outputs("color, depth,instance,depth") == ("color", "depth", "instance")
    for bad, msg in (("colour", "unknown output 'colour'"), ([], "at least one"), (3, "expected names")):
        with pytest.raises(SettingsError, match=msg):
            D.parse_outputs(bad)


def test_linear_depth_inverts_the_reversed_z_projection():
    near, far = 0.05, 80.0
    z = np.array([0.05, 0.3, 1.0, 7.5, 79.0])
    proj = Camera(near=near, far=far).projection(1.0)
    d = (proj[2, 2] * -z + proj[2, 3]) / z  # clip z / clip w of view z = -z
    assert np.allclose(D.linear_depth(d.astype(np.float32), near, far), z, rtol=1e-6)
    assert D.linear_depth(np.zeros(3), near, far).tolist() == [0.0, 0.0, 0.0]


def test_data_files_are_lossless_and_deterministic(tmp_path):
    rng = np.random.default_rng(1)
    arrays = {"color": rng.integers(0, 255, (9, 13, 4), dtype=np.uint8), "depth": rng.random((9, 13)).astype(np.float32) * 40,
              "normal": rng.normal(size=(9, 13, 3)).astype(np.float32), "instance": rng.integers(0, 9000, (9, 13)).astype(np.uint32),
              "semantic": rng.integers(0, 40, (9, 13)).astype(np.uint16), "motion": rng.normal(size=(9, 13, 2)).astype(np.float32) * 30}
    data = D.RenderData(arrays, D.metadata(Camera(), (13, 9), list(arrays), "opaque", None))
    a, b = D.files(data, "f0001"), D.files(data, "f0001")
    assert a == b
    assert set(a) == {"f0001.color.png", "f0001.depth.exr", "f0001.normal.exr", "f0001.instance.png", "f0001.semantic.png",
                      "f0001.motion.exr", "f0001.camera.json"}
    for name, raw in a.items():
        (tmp_path / name).write_bytes(raw)
    with OpenEXR.File(str(tmp_path / "f0001.depth.exr"), separate_channels=True) as f:
        assert np.array_equal(f.channels()["Y"].pixels, arrays["depth"])
    with OpenEXR.File(str(tmp_path / "f0001.motion.exr"), separate_channels=True) as f:
        ch = f.channels()
        assert np.array_equal(np.stack([ch["R"].pixels, ch["G"].pixels], -1), arrays["motion"])
    for n in ("instance", "semantic"):
        img = Image.open(io.BytesIO(a[f"f0001.{n}.png"]))
        assert img.mode == "I;16" and np.array_equal(np.asarray(img), arrays[n])
    meta = json.loads(a["f0001.camera.json"])
    assert meta["files"]["depth"] == "f0001.depth.exr" and np.allclose(meta["camera"]["K"], Camera().intrinsics(13, 9))
    with pytest.raises(Exception, match="65535"):
        output.encode_png16(np.array([[70000]], np.uint32))


def test_random_views_are_uniform_on_the_band_and_in_the_shell():
    sc = Scene()
    sc.add("ball", Model.single("sphere", P.sphere(), Material()))
    sc.camera = Camera(position=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0))
    cams = RandomViews(4000, seed=3, radius=(2.0, 3.0), elevation=(-30.0, 60.0)).cameras(sc)
    p = np.array([c.position for c in cams])
    r = np.linalg.norm(p, axis=1)
    el = np.degrees(np.arcsin(p[:, 1] / r))
    assert r.min() >= 2.0 and r.max() <= 3.0 and abs(r.mean() - 2.5) < 0.02
    assert el.min() >= -30.0 and el.max() <= 60.0
    # uniform on the band: the sine of the elevation is uniform, the azimuth too
    s = np.sin(np.radians(el))
    lo, hi = math.sin(math.radians(-30)), math.sin(math.radians(60))
    assert np.histogram(s, 8, (lo, hi))[0].min() > 4000 / 8 * 0.85
    az = np.arctan2(p[:, 0], p[:, 2])
    assert np.histogram(az, 8, (-math.pi, math.pi))[0].min() > 4000 / 8 * 0.85
    assert all(np.allclose(c.target, 0) for c in cams[:5])
    same = RandomViews(5, seed=3, radius=(2.0, 3.0), elevation=(-30.0, 60.0)).cameras(sc)
    assert [c.position for c in same] == [c.position for c in RandomViews(5, seed=3, radius=(2.0, 3.0),
                                                                          elevation=(-30.0, 60.0)).cameras(sc)]
