"""Batch jobs without a GPU: job files, the frames they expand to, camera paths, and the manifest's torn lines and lock."""

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
from fixtures.animated_gltf import hinge
from fixtures.gltf_builder import Gltf

from wgpu_cars import __version__
from wgpu_cars.app.batch import Manifest, read_manifest
from wgpu_cars.app.jobs import (
    AnimationSpec,
    Job,
    Keyframes,
    SceneEntry,
    Still,
    Turntable,
    Variant,
    Views,
    expand,
    is_job_file,
    load_job,
    scene_fingerprint,
)
from wgpu_cars.errors import AssetError, OutputError, SettingsError
from wgpu_cars.scene import Camera, Material, Model, Scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.gltf import load_gltf

ROOT = Path(__file__).resolve().parents[2]


def small_scene(camera=None):
    sc = Scene(name="small", camera=camera)
    sc.add("ball", Model.single("ball", P.sphere(0.5, 8, 4), Material()))
    return sc


def test_example_job_expands_to_every_scene_camera_and_variant():
    job = load_job(ROOT / "assets/jobs/example.toml")
    cam = Camera(position=(15.0, 3.4, 11.0), target=(-4.6, 0.45, -0.6), fov_y=30.0, near=0.1, far=450.0)
    frames = expand(job, {"cars": small_scene(cam)})
    per_variant = 12 + 12 + 2
    assert len(frames) == per_variant * 2
    ids = [f.id for f in frames]
    assert len(set(ids)) == len(ids)
    assert ids[0] == "cars-orbit-default-0000" and ids[-1] == "cars-stills-low-0001"
    assert all(f.file == f.id + ".png" for f in frames)
    low = [f for f in frames if f.variant == "low"]
    assert all(f.settings == {"tonemap.operator": "agx", "preset": "low"} for f in low)
    # the ids do not depend on the rest of the job: drop a camera path and a variant, the same frames keep their ids
    job2 = load_job(ROOT / "assets/jobs/example.toml")
    job2.cameras = job2.cameras[1:]
    job2.variants = job2.variants[:1]
    again = {f.id: f.spec for f in expand(job2, {"cars": small_scene(cam)})}
    assert all(again[f.id] == f.spec for f in frames if f.id in again) and len(again) == 14


def test_settings_layers_job_variant_set():
    job = Job(scenes=[SceneEntry("s", scene=small_scene())], cameras=[Turntable(2)],
              variants=[Variant("a", {"ssao.samples": 8, "bloom.mode": "off"}), Variant("b")],
              settings={"ssao.samples": 16, "tonemap.operator": "aces"}, overrides={"bloom.mode": "mips"})
    frames = expand(job, {"s": job.scenes[0].scene})
    a = next(f for f in frames if f.variant == "a")
    b = next(f for f in frames if f.variant == "b")
    assert a.settings == {"ssao.samples": 8, "tonemap.operator": "aces", "bloom.mode": "mips"}
    assert b.settings == {"ssao.samples": 16, "tonemap.operator": "aces", "bloom.mode": "mips"}
    assert a.spec != b.spec  # settings are part of what a frame depends on


def test_turntable_orbits_the_scene_camera_target():
    cam = Camera(position=(4.0, 3.0, 0.0), target=(1.0, -1.0, 0.0), fov_y=33.0, near=0.2, far=90.0)
    n = 8
    cams = Turntable(n).cameras(small_scene(cam))
    assert len(cams) == n
    np.testing.assert_allclose(cams[0].position, cam.position, atol=1e-9)  # starts at the scene camera
    t = np.array(cam.target)
    az = []
    for c in cams:
        off = np.array(c.position) - t
        assert math.isclose(np.linalg.norm(off), 5.0, rel_tol=1e-9)  # |(3, 4, 0)|
        assert math.isclose(off[1], 4.0, rel_tol=1e-9)  # the same elevation
        assert (c.fov_y, c.near, c.far, c.target) == (33.0, 0.2, 90.0, tuple(t))
        az.append(math.atan2(off[0], off[2]))
    steps = np.diff(np.unwrap(az))
    np.testing.assert_allclose(steps, 2 * math.pi / n, atol=1e-9)  # evenly, and no repeated last frame
    low = Turntable(4, elevation=-30.0, distance=10.0).cameras(small_scene(cam))
    off = np.array(low[1].position) - t
    assert math.isclose(np.linalg.norm(off), 10.0) and math.isclose(off[1], -5.0, abs_tol=1e-9)


def test_keyframes_pass_through_every_key_at_its_time():
    keys = [{"position": (0.0, 1.0, 5.0), "target": (0.0, 0.0, 0.0), "fov": 30.0, "time": 0.0},
            {"position": (5.0, 2.0, 0.0), "target": (1.0, 0.0, 0.0), "time": 1.0},
            {"position": (0.0, 3.0, -5.0), "target": (0.0, 1.0, 0.0), "fov": 60.0, "time": 3.0}]
    sc = small_scene(Camera(fov_y=45.0))
    for interp in ("smooth", "linear"):
        cams = Keyframes(7, keys, interpolation=interp).cameras(sc)  # t = 0, 0.5, 1, ..., 3: the keys at frames 0, 2, 6
        for frame, key in ((0, keys[0]), (2, keys[1]), (6, keys[2])):
            np.testing.assert_allclose(cams[frame].position, key["position"], atol=1e-12)
            np.testing.assert_allclose(cams[frame].target, key["target"], atol=1e-12)
        assert [round(c.fov_y, 6) for c in cams] == [30.0, 37.5, 45.0, 48.75, 52.5, 56.25, 60.0]  # linear in time
    smooth = Keyframes(7, keys).cameras(sc)[1].position
    linear = Keyframes(7, keys, interpolation="linear").cameras(sc)[1].position
    np.testing.assert_allclose(linear, (2.5, 1.5, 2.5))
    assert np.linalg.norm(np.subtract(smooth, linear)) > 0.1  # the spline bends towards the next key


def test_views_are_taken_as_given():
    sc = small_scene(Camera(fov_y=45.0, near=0.3, far=30.0))
    views = [{"position": (1.0, 2.0, 3.0), "target": (0.0, 0.0, 0.0)},
             {"position": (0.0, 9.0, 1.0), "target": (0.0, 0.0, 0.0), "fov": 20.0}]
    cams = Views(views).cameras(sc)
    assert cams[0] == Camera(position=(1.0, 2.0, 3.0), target=(0.0, 0.0, 0.0), fov_y=45.0, near=0.3, far=30.0)
    assert cams[1].fov_y == 20.0


CARS = '[[scenes]]\nbuiltin = "cars"\n'
TURN = '[[cameras]]\ntype = "turntable"\n'
BAD_JOBS = [
    ('size = [64, 32]\n' + CARS + TURN + 'framez = 3\n', "cameras[0].framez: unknown key"),
    (CARS + TURN, "cameras[0]: needs frames"),
    (CARS + '[[cameras]]\ntype = "orbit"\nframes = 3\n', "cameras[0].type: expected one of turntable, keyframes, list"),
    (CARS + TURN + 'frames = 0\n', "cameras[0].frames: must be in [1,"),
    (CARS + TURN + 'frames = 2\nelevation = 90\n', "cameras[0].elevation: must be in [-89.9, 89.9]"),
    (CARS + TURN + 'frames = 2\n[[cameras]]\ntype = "turntable"\nframes = 3\n',
     "cameras[1].name: 'turntable' is also the name of cameras[0]"),
    (CARS + 'name = "my scene"\n[[cameras]]\ntype = "turntable"\nframes = 2\n', "scenes[0].name: 'my scene': use letters"),
    ('[[scenes]]\npath = "missing.toml"\n[[cameras]]\ntype = "turntable"\nframes = 2\n', "scenes[0].path: file not found"),
    ((CARS + '[[cameras]]\ntype = "keyframes"\nframes = 4\nkeys = [{position = [0, 1, 2], target = [0, 0, 0], time = 1},'
      ' {position = [1, 1, 2], target = [0, 0, 0], time = 1}]\n'), "cameras[0].keys[1].time: 1 must be after the previous key's 1"),
    (CARS + '[[cameras]]\ntype = "list"\nviews = [{position = [0, 1, 2]}]\n', "cameras[0].views[0]: needs target"),
    (CARS + TURN + 'frames = 2\n[[variants]]\nname = "x"\nsettings = { "ssao.sampels" = 4 }\n',
     "variants[0].settings"),
    (CARS + TURN + 'frames = 2\nformat = "tiff"\n', "cameras[0].format: unknown key"),
    ('format = "tiff"\n' + CARS + TURN + 'frames = 2\n', "format: expected one of png, jpg, hdr, npy"),
]


@pytest.mark.parametrize("text,message", BAD_JOBS)
def test_bad_job_files_are_one_line_naming_the_key(tmp_path, text, message):
    p = tmp_path / "job.toml"
    p.write_text(text)
    assert is_job_file(p)
    with pytest.raises((AssetError, SettingsError)) as exc:
        load_job(p)
    msg = str(exc.value)
    assert "\n" not in msg and str(p) in msg and message in msg, msg


def test_a_scene_file_is_not_a_job(tmp_path):
    p = tmp_path / "scene.toml"
    p.write_text('name = "x"\n[camera]\nposition = [1, 2, 3]\n')
    assert not is_job_file(p)
    assert is_job_file(ROOT / "assets/jobs/example.toml")


def test_manifest_tolerates_a_torn_last_line_and_ends_it(tmp_path):
    path = tmp_path / "manifest.jsonl"
    whole = {"frame": "a-0000", "sha256": "x"}
    path.write_bytes((json.dumps(whole) + "\n").encode() + b'{"frame": "a-0001", "sha')  # killed in mid-write
    last, bad = read_manifest(path)
    assert last == {"a-0000": whole} and bad == 1
    m = Manifest(path)
    m.append({"frame": "a-0001", "sha256": "y"})
    m.close()
    lines = path.read_bytes().split(b"\n")
    assert lines[1] == b'{"frame": "a-0001", "sha' and json.loads(lines[2]) == {"frame": "a-0001", "sha256": "y"}
    last, bad = read_manifest(path)
    assert set(last) == {"a-0000", "a-0001"} and bad == 1


def test_one_run_per_folder(tmp_path):
    m = Manifest(tmp_path / "manifest.jsonl")
    try:
        with pytest.raises(OutputError, match="another wgpu-cars batch is writing into this folder"):
            Manifest(tmp_path / "manifest.jsonl")
    finally:
        m.close()
    Manifest(tmp_path / "manifest.jsonl").close()  # free again once the first is closed


# ---------------------------------------------------------------- animation frames


def animated_scene(tmp_path):
    g = Gltf()
    hinge(g, name="open")  # 0 -> 90 degrees in 2 s
    sc = Scene(name="hinge", camera=Camera(position=(6.0, 3.0, 5.0), target=(2.0, 1.0, 0.0)))
    sc.add("m", load_gltf(g.write(tmp_path / "hinge.gltf")))
    return sc


def test_an_animation_job_has_a_time_per_frame_through_the_end(tmp_path):
    sc = animated_scene(tmp_path)
    job = Job(scenes=[SceneEntry("h", scene=sc)], cameras=[Still()], animation=AnimationSpec("open", fps=4.0))
    frames = expand(job, {"h": sc})
    assert [f.time for f in frames] == [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0]  # 2 s at 4 fps, both ends
    assert [f.id for f in frames][:2] == ["h-still-default-0000", "h-still-default-0001"]
    assert all(f.camera == sc.camera and f.animation == "open" for f in frames)
    assert len({f.spec for f in frames}) == len(frames)  # the time is part of what a frame depends on
    # a turntable under an animation: its own frame count, frame k at k / fps
    job.cameras = [Turntable(3)]
    assert [f.time for f in expand(job, {"h": sc})] == [0.0, 0.25, 0.5]
    # a still path with frames = N, and an end before the animation's
    job.cameras, job.animation = [Still(2)], AnimationSpec("open", fps=10.0, start=0.5, end=0.7)
    assert [f.time for f in expand(job, {"h": sc})] == [0.5, 0.6]
    job.cameras = [Still()]
    assert [round(f.time, 9) for f in expand(job, {"h": sc})] == [0.5, 0.6, 0.7]


def test_frames_without_animation_keep_the_spec_they_had():
    sc = small_scene(Camera(position=(3.0, 2.0, 3.0), target=(0.0, 0.0, 0.0)))
    f = expand(Job(scenes=[SceneEntry("s", scene=sc)], cameras=[Turntable(1)]), {"s": sc})[0]
    old = hashlib.sha256(json.dumps({"scene": scene_fingerprint(sc), "camera": f.camera_dict(), "settings": {}, "size": [1280, 720],
                                     "format": "png", "version": __version__}, sort_keys=True, default=str).encode()).hexdigest()
    assert f.spec == old and f.time is None
    # and the scene's fingerprint is what it was before models had a rig and objects a deform (None: left out)
    before = scene_fingerprint(sc)
    for o in sc.objects:
        del o.__dict__["deform"], o.model.__dict__["rig"]
    assert scene_fingerprint(sc) == before


def test_an_animation_a_scene_lacks_is_one_line_before_any_frame(tmp_path):
    sc = animated_scene(tmp_path)
    job = Job(scenes=[SceneEntry("h", scene=sc)], cameras=[Still()], animation=AnimationSpec("walk"))
    with pytest.raises(SettingsError, match=r"animation 'walk': no model of scene 'hinge' has it; its animations: 'open' \(2 s\)"):
        expand(job, {"h": sc})
    plain = small_scene()
    job = Job(scenes=[SceneEntry("s", scene=plain)], cameras=[Still()], animation=AnimationSpec())
    with pytest.raises(SettingsError, match="animation: scene 's' has no animations"):
        expand(job, {"s": plain})


ANIM_JOBS = [
    ('[animation]\nname = "a"\nfps = 0\n', "animation.fps: must be in [0.001, 1000"),
    ('[animation]\nname = "a"\nspeed = 2\n', "animation.speed: unknown key"),
    ('[animation]\nstart = 2\nend = 1\n', "animation.end: 1 s is before start (2 s)"),
    ('[animation]\nloop = "yes"\n', "animation.loop"),
]


@pytest.mark.parametrize("text,message", ANIM_JOBS)
def test_bad_animation_tables_are_one_line_naming_the_key(tmp_path, text, message):
    p = tmp_path / "job.toml"
    p.write_text(CARS + '[[cameras]]\ntype = "still"\n' + text)
    with pytest.raises((AssetError, SettingsError)) as exc:
        load_job(p)
    assert message in str(exc.value) and "\n" not in str(exc.value), str(exc.value)


def test_animation_table_and_still_camera_are_read(tmp_path):
    p = tmp_path / "job.toml"
    p.write_text(CARS + '[[cameras]]\ntype = "still"\nname = "front"\nframes = 3\n'
                 '[animation]\nname = 1\nfps = 30\nstart = 0.5\nloop = true\n')
    job = load_job(p)
    assert job.cameras == [Still(3, "front")] and job.animation == AnimationSpec("1", 30.0, 0.5, None, True)
