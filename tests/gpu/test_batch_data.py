"""batch with render data: every output's file per frame, in the manifest, byte-identical across engines and worker
counts and the same as the API's; motion points to the neighbouring frames of the camera path; random views."""

from __future__ import annotations

import hashlib
import io
import json

import numpy as np
import OpenEXR
import pytest
from PIL import Image

from wgpu_cars import data as D
from wgpu_cars.app.batch import MANIFEST, read_manifest, render_batch
from wgpu_cars.app.cli import main
from wgpu_cars.app.engines import LocalEngine
from wgpu_cars.app.jobs import Job, RandomViews, SceneEntry, Turntable, expand
from wgpu_cars.errors import SettingsError
from wgpu_cars.renderer import Renderer
from wgpu_cars.scene import load_scene

SCENE = """
name = "tiny"
environment = false
[camera]
position = [2.6, 1.6, 3.2]
target = [0, 0.45, 0]
fov = 40
[[lights]]
type = "directional"
direction = [-0.5, -1, -0.3]
intensity = 3
cast_shadows = false
[[models]]
builtin = "sphere"
segments = 12
position = [0, 0.5, 0]
class = "ball"
[[models]]
builtin = "cube"
position = [0.9, 0.25, -0.4]
scale = 0.5
class = "crate"
[[models]]
builtin = "plane"
scale = 4
[settings]
"ssao.enabled" = false
"""
OUTPUTS = ("color", "depth", "instance", "semantic", "motion", "motion_next")


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("scene")
    (d / "tiny.toml").write_text(SCENE)
    return d / "tiny.toml"


def job(scene_file, cameras, outputs=OUTPUTS):
    return Job(scenes=[SceneEntry("tiny", str(scene_file))], cameras=cameras, size=(48, 32), outputs=outputs)


def digest(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.name != MANIFEST}


def test_data_frames_are_the_same_bytes_on_every_engine_and_as_the_api(gpu, scene_file, tmp_path):
    j = job(scene_file, [Turntable(3, elevation=20)])
    one = render_batch(j, tmp_path / "one", engine="inline", cache_dir=False)
    assert one.ok and one.rendered == 3
    two = render_batch(j, tmp_path / "two", engine=LocalEngine(2), cache_dir=False)
    assert two.ok and two.rendered == 3
    ref = digest(tmp_path / "one")
    assert len(ref) == 3 * (len(OUTPUTS) + 1) and digest(tmp_path / "two") == ref
    lines, _ = read_manifest(tmp_path / "two" / MANIFEST)
    assert len({r["worker"] for r in lines.values()}) == 2
    rec = lines["tiny-turntable-default-0001"]
    assert rec["files"]["depth"] == "tiny-turntable-default-0001.depth.exr" and "file" not in rec
    assert rec["sha256"] == {n: ref[n] for n in rec["files"].values()}
    # the API gives the same arrays: frame 1's motion points to frames 0 and 2 of the path
    scene = load_scene(scene_file)
    frames = expand(j, {"tiny": scene})
    r = Renderer((48, 32), gpu=gpu, cache_dir=False)
    f = frames[1]
    d = r.render(scene, f.camera, outputs=OUTPUTS, previous=frames[0].camera, next=frames[2].camera)
    assert D.files(d, f.id) == {n: (tmp_path / "one" / n).read_bytes() for n in f.files.values()}
    assert np.abs(d["motion"]).max() > 0.5 and np.abs(d["motion_next"]).max() > 0.5
    first = r.render(scene, frames[0].camera, outputs=("motion",), next=frames[1].camera)
    with OpenEXR.File(str(tmp_path / "one" / "tiny-turntable-default-0000.motion.exr"), separate_channels=True) as fh:
        assert np.all(fh.channels()["R"].pixels == 0)  # the first frame has no previous frame
    assert first["motion"].max() == 0
    # semantic ids in the PNG: the scene's classes, sorted
    meta = json.loads((tmp_path / "one" / f.files["camera"]).read_text())
    assert meta["ids"]["classes"] == {"ball": 1, "crate": 2} and meta["files"] == {k: v for k, v in f.files.items() if k != "camera"}
    sem = np.asarray(Image.open(io.BytesIO((tmp_path / "one" / f.files["semantic"]).read_bytes())))
    assert set(np.unique(sem)) == {0, 1, 2}
    # a rerun skips every frame; a damaged file is rendered again
    again = render_batch(j, tmp_path / "one", engine="inline", cache_dir=False)
    assert again.skipped == 3 and again.rendered == 0
    (tmp_path / "one" / f.files["depth"]).write_bytes(b"damaged")
    again = render_batch(j, tmp_path / "one", engine="inline", cache_dir=False)
    assert again.rendered == 1 and digest(tmp_path / "one") == ref


def test_random_views_from_the_command_line(gpu, scene_file, tmp_path):
    argv = ["batch", str(scene_file), "--views", "3", "--seed", "7", "--radius", "3,4", "--elevations", "10,60",
            "--outputs", "color,depth,instance", "--size", "40x30", "--workers", "1", "-o", str(tmp_path / "a"), "--no-cache"]
    assert main(argv) == 0
    lines, _ = read_manifest(tmp_path / "a" / MANIFEST)
    assert len(lines) == 3
    cams = [lines[f"tiny-views-default-000{k}"]["camera"] for k in range(3)]
    assert all(c["seed"] == 7 and c["radius"] == [3.0, 4.0] for c in cams)
    target = np.array([0, 0.45, 0])
    for c in cams:
        off = np.array(c["position"]) - target
        assert 3.0 <= np.linalg.norm(off) <= 4.0 and 10 <= np.degrees(np.arcsin(off[1] / np.linalg.norm(off))) <= 60
    meta = json.loads((tmp_path / "a" / "tiny-views-default-0000.camera.json").read_text())
    assert np.allclose(meta["camera"]["cam_to_world_opencv"][0][3], cams[0]["position"][0])
    # the same seed gives the same views (the bytes too: test above), another seed others
    again = RandomViews(3, seed=7, radius=(3.0, 4.0), elevation=(10.0, 60.0)).cameras(load_scene(scene_file))
    assert [list(c.position) for c in again] == [c["position"] for c in cams]
    other = RandomViews(3, seed=8, radius=(3.0, 4.0), elevation=(10.0, 60.0)).cameras(load_scene(scene_file))
    assert all(list(c.position) != d["position"] for c, d in zip(other, cams))


def test_random_views_refuse_motion_and_bad_options(scene_file, tmp_path, capsys):
    scene = load_scene(scene_file)
    with pytest.raises(SettingsError, match="motion between random views"):
        expand(job(scene_file, [RandomViews(2)], ("color", "motion")), {"tiny": scene})
    for extra, msg in ((["--radius", "3"], "--radius: goes with --views"), (["--views", "2", "--radius", "-1"], "--radius -1"),
                       (["--views", "2", "--elevations", "50,10"], "--elevations 50,10"),
                       (["--views", "2", "--outputs", "depth,colour"], "unknown output 'colour'"),
                       (["--views", "2", "--layer", "first"], "--layer: goes with --outputs")):
        assert main(["batch", str(scene_file), "-o", str(tmp_path / "x"), *extra]) == 2, extra
        err = capsys.readouterr().err
        assert msg in err and len(err.strip().splitlines()) == 1, err
