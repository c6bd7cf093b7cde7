"""A bare model framed as model viewers frame it, and the camera options of render, batch and view.

Models are written here by hand (OBJ text, tests/fixtures/gltf_builder.py). Coverage is measured on the
depth buffer (every pixel a surface covers), at 64x36 (16:9) and 48x48.
"""

from __future__ import annotations

import json
import math

import imageio.v3 as iio
import numpy as np
import pytest
from fixtures.gltf_builder import Gltf

from wgpu_cars.app.batch import job_from_args
from wgpu_cars.app.cli import build_parser, main
from wgpu_cars.app.common import apply_camera
from wgpu_cars.app.jobs import expand
from wgpu_cars.scene import Camera, framing, load_scene
from wgpu_cars.scene import primitives as P

QUIET = {"ssao.enabled": False, "bloom.mode": "off", "shadows.enabled": False, "ibl.enabled": False}
QUIET_ARGS = [a for k, v in QUIET.items() for a in ("--set", f"{k}={str(v).lower()}")]

BOX_OBJ = "".join(f"v {x} {y} {z}\n" for x in (-1, 1) for y in (0, 0.8) for z in (-0.5, 0.5)) + """\
f 1 2 4 3
f 5 7 8 6
f 1 5 6 2
f 3 4 8 7
f 1 3 7 5
f 2 6 8 4
"""  # a 2 x 0.8 x 1 crate standing on y = 0, off-centre in y


def box(tmp_path):
    p = tmp_path / "crate.obj"
    p.write_text(BOX_OBJ)
    return p


def sphere(tmp_path):
    m = P.sphere(0.7, 24, 12)
    g = Gltf()
    g.mesh(m.positions + np.array([3.0, 1.0, -2.0], np.float32), m.indices.reshape(-1), NORMAL=m.normals)
    g.node(mesh=0)
    return g.write(tmp_path / "ball.gltf")


def board(tmp_path, facing=+1):
    """A 1.6 x 1 sign standing in XY (2 cm thick: two faces), its picture facing +Z (or -Z)."""
    g = Gltf()
    x, y = 0.8, 0.5
    pos = [[-x, -y, 0], [x, -y, 0], [x, y, 0], [-x, y, 0]]
    idx = [0, 1, 2, 0, 2, 3] if facing > 0 else [0, 2, 1, 0, 3, 2]
    g.mesh(pos, idx, NORMAL=[[0, 0, facing]] * 4)
    g.node(mesh=0)
    return g.write(tmp_path / f"sign{facing:+d}.gltf")


def coverage(renderer, scene):
    renderer.render(scene)
    d = np.asarray(renderer.read_resource("depth"))
    d = d.reshape(d.shape[0], d.shape[1], -1)[..., 0]
    ys, xs = np.nonzero(d > 0)
    h, w = d.shape
    return (xs.max() - xs.min() + 1) / w, (ys.max() - ys.min() + 1) / h, (xs.min(), xs.max(), ys.min(), ys.max())


@pytest.mark.parametrize("make", [box, sphere, board])
def test_a_bare_model_fills_80_percent_of_the_frame(renderer_factory, tmp_path, make):
    r = renderer_factory((64, 36), QUIET)
    scene = load_scene(make(tmp_path))  # the studio's own camera, framed for 16:9
    scene.environment = None  # coverage only: no sky to convert
    w, h, (x0, x1, y0, y1) = coverage(r, scene)
    assert 0.72 <= max(w, h) <= 0.86, (w, h)  # the tighter direction: about 80% (1/36 of a pixel row each)
    assert abs((x0 + x1) / 2 - 31.5) <= 2.0 and abs((y0 + y1) / 2 - 17.5) <= 1.5  # centred
    square = renderer_factory((48, 48), QUIET)
    apply_camera(scene, None, (48, 48))  # refitted for the output's aspect
    w, h, _ = coverage(square, scene)
    assert 0.72 <= max(w, h) <= 0.86, (w, h)


def test_the_framed_view_is_three_quarter_and_a_board_is_seen_square_on(tmp_path):
    crate = load_scene(box(tmp_path))
    az, el = framing.angles_of(crate.camera.eye - np.asarray(crate.camera.target))
    assert az == pytest.approx(framing.THREE_QUARTER[0], abs=0.5) and el == pytest.approx(framing.THREE_QUARTER[1], abs=0.5)
    for facing in (+1, -1):
        sign = load_scene(board(tmp_path, facing))
        view = sign.camera.eye - np.asarray(sign.camera.target)
        angle = math.degrees(math.acos(view[2] * facing / np.linalg.norm(view)))
        assert angle < 12.0, (facing, angle)  # from the side the picture faces, nearly square on: not skewed


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def png(path):
    return iio.imread(path)[..., :3].astype(np.int16)


def test_look_from_look_at_and_fov_set_the_camera(renderer_factory, tmp_path, capsys, gpu):
    model = box(tmp_path)
    out = tmp_path / "a.png"
    rc, _, err = run(capsys, "render", model, "--size", "48x32", "--no-cache", "-o", out, *QUIET_ARGS,
                     "--look-from", "-3,2.5,4", "--look-at", "-0.5,0.4,0", "--fov", "35")
    assert rc == 0, err
    scene = load_scene(model)
    eye, target = np.array([-3.0, 2.5, 4.0]), np.array([-0.5, 0.4, 0.0])
    scene.camera = Camera(tuple(eye), tuple(target), fov_y=35.0, near=0.01, far=50.0)
    r = renderer_factory((48, 32), QUIET)
    ref = r.render(scene)[..., :3].astype(np.int16)
    assert np.abs(png(out) - ref).max() <= 2  # the same view as that camera (near/far aside)


def test_orbit_places_the_camera_round_the_model(tmp_path):
    scene = load_scene(box(tmp_path))
    lo, hi = scene.bounds()
    c = (lo + hi) / 2
    cam = framing.CameraRequest(orbit=(90.0, 30.0, 5.0)).camera(scene, 1.5)
    assert np.allclose(cam.target, c) and np.allclose(cam.eye, c + 5.0 * np.array([math.cos(math.radians(30)), 0.5, 0.0]))
    fitted = framing.CameraRequest(orbit=(-45.0, 10.0)).camera(scene, 1.5)  # no distance: the tight fit at that angle
    az, el = framing.angles_of(fitted.eye - np.asarray(fitted.target))
    assert az == pytest.approx(-45.0) and el == pytest.approx(10.0)
    around = framing.CameraRequest(orbit=(0.0, 0.0, 3.0), look_at=(1.0, 0.0, 0.0)).camera(scene, 1.5)
    assert np.allclose(around.eye, (1.0, 0.0, 3.0)) and np.allclose(around.target, (1.0, 0.0, 0.0))


def test_camera_names_a_gltf_camera_and_a_scene_files_camera(renderer_factory, tmp_path, capsys, gpu):
    g = Gltf()
    g.quad()
    g.json["cameras"] = [{"type": "perspective", "name": "front", "perspective": {"yfov": 0.6, "znear": 0.05}},
                         {"type": "perspective", "perspective": {"yfov": 0.9, "znear": 0.05}}]
    g.node(translation=[0.5, 0.5, 3.0], camera=0)
    g.node(name="overhead", translation=[0.5, 4.0, 0.0], rotation=[-math.sqrt(0.5), 0, 0, math.sqrt(0.5)], camera=1)
    path = g.write(tmp_path / "cams.gltf")
    scene = load_scene(path)
    assert list(scene.cameras) == ["front", "overhead"]  # the camera's name, else its node's
    req = framing.CameraRequest(name="overhead")
    cam = req.camera(scene, 1.0)
    assert np.allclose(cam.eye, (0.5, 4.0, 0.0)) and cam.fov_y == pytest.approx(math.degrees(0.9))
    toml = tmp_path / "s.toml"
    toml.write_text('[[models]]\npath = "cams.gltf"\n[camera]\nposition = [0, 1, 5]\n[cameras.side]\nposition = [6, 1, 0]\n'
                    'target = [0, 0.5, 0]\nfov = 30\n')
    sc = load_scene(toml)
    side = framing.CameraRequest(name="side", fov=20.0).camera(sc, 1.0)
    assert np.allclose(side.eye, (6, 1, 0)) and side.fov_y == 20.0  # --fov may change a named camera's field of view
    out = tmp_path / "o.png"
    rc, _, err = run(capsys, "render", toml, "--size", "32x18", "--no-cache", "-o", out, "--camera", "side", *QUIET_ARGS)
    assert rc == 0 and out.is_file(), err
    rc, _, err = run(capsys, "render", path, "--size", "32x18", "--no-cache", "-o", out, "--camera", "back")
    assert rc == 2 and err.strip() == f"error: --camera back: no camera of that name in {path}; its cameras: front, overhead"


@pytest.mark.parametrize("argv, message", [
    (["--look-from", "1,2"], "error: --look-from 1,2: expected X,Y,Z (three numbers)"),
    (["--look-at", "a,b,c"], "error: --look-at a,b,c: expected X,Y,Z (three numbers)"),
    (["--fov", "200"], "error: --fov 200: expected degrees in [0.1, 179]"),
    (["--orbit", "30"], "error: --orbit 30: expected AZIMUTH,ELEVATION[,DISTANCE] (degrees, degrees, world units)"),
    (["--orbit", "30,95"], "error: --orbit 30,95: the elevation must be within +-89.9 degrees"),
    (["--orbit", "30,20,-1"], "error: --orbit 30,20,-1: the distance must be > 0"),
    (["--orbit", "30,20", "--look-from", "1,2,3"], "error: --look-from and --orbit both say where the camera is"),
    (["--camera", "x", "--look-at", "0,0,0"], "error: --camera x: the file's camera says where to look from; drop --look-at"),
    (["--look-from", "0.5,0.4,0", "--look-at", "0.5,0.4,0"], "error: --look-from and --look-at are the same point"),
])
def test_bad_camera_options_are_one_line(tmp_path, capsys, gpu, argv, message):
    out = tmp_path / "o.png"
    rc, _, err = run(capsys, "render", box(tmp_path), "--size", "16x16", "--no-cache", "-o", out, *argv)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and err.startswith(message), err
    assert not out.exists()


def test_batch_takes_the_camera_options(tmp_path, capsys, gpu):
    model = box(tmp_path)
    rc, _, err = run(capsys, "batch", model, "-o", tmp_path / "one", "--size", "24x16", "--no-cache", "--workers", "1",
                     "--look-from", "0,3,5", *QUIET_ARGS)
    assert rc == 0, err
    recs = [json.loads(x) for x in (tmp_path / "one" / "manifest.jsonl").read_text().splitlines()]
    assert len(recs) == 1 and recs[0]["camera"]["type"] == "still" and np.allclose(recs[0]["camera"]["position"], (0, 3, 5))
    # with --turntable the orbit starts where the options put the camera (expanded without rendering)
    args = build_parser(["batch"]).parse_args(["batch", str(model), "-o", str(tmp_path / "turn"), "--turntable", "2",
                                               "--orbit", "90,30,6"])
    job = job_from_args(args)
    scene = load_scene(model)
    apply_camera(scene, job.camera, job.size)
    frames = expand(job, {job.scenes[0].name: scene})
    lo, hi = scene.bounds()
    first = np.asarray(frames[0].camera.position) - (lo + hi) / 2
    assert len(frames) == 2 and np.allclose(first, 6.0 * np.array([math.cos(math.radians(30)), 0.5, 0.0]), atol=1e-6)
    rc, _, err = run(capsys, "batch", model, "-o", tmp_path / "bad", "--orbit", "1")
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "--orbit 1: expected" in err
