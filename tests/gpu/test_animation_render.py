"""Rigid glTF animation rendered (lavapipe): a pose drawn as the same pose baked into a file, shadow maps of a
moving caster redrawn and of a still one kept, and the command line's --time / --animation."""

from __future__ import annotations

import argparse
import hashlib
import json

import imageio.v3 as iio
import numpy as np
from fixtures.animated_gltf import hinge_file

from wgpu_cars import output
from wgpu_cars.app import batch
from wgpu_cars.app.batch import MANIFEST, job_from_args, render_batch
from wgpu_cars.app.cli import main
from wgpu_cars.renderer import Renderer
from wgpu_cars.scene import Camera, Light, Scene, load_scene
from wgpu_cars.scene.gltf import load_gltf

SIZE = (48, 32)
FAST = {"ssao.enabled": False, "bloom.mode": "off", "shadows.map_size": 256}
SUN = Light("directional", intensity=3.0, direction=(-0.4, -1.0, -0.3), cast_shadows=True)
CAM = Camera(position=(6.0, 3.0, 5.0), target=(2.0, 1.2, 0.0), fov_y=45.0, near=0.1, far=50.0)


def scene(model) -> Scene:
    sc = Scene(lights=[SUN], camera=CAM)
    sc.add("m", model)
    return sc


def test_a_sampled_pose_draws_as_the_same_pose_baked_into_a_file(tmp_path, renderer_factory):
    animated = scene(load_gltf(hinge_file(tmp_path)))
    baked = scene(load_gltf(hinge_file(tmp_path, "baked.gltf", rest_angle=45.0)))  # half way through 0 -> 90 degrees
    r = renderer_factory(SIZE, FAST)
    no_shadow = {"shadows.enabled": False}
    posed = r.render(animated, time=1.0, live=no_shadow)[..., :3].astype(int)
    want = r.render(baked, live=no_shadow)[..., :3].astype(int)
    rest = r.render(animated, live=no_shadow)[..., :3].astype(int)
    diff = np.abs(posed - want)
    assert diff.max() <= 1, f"posed vs baked: max {diff.max()} levels at {int((diff > 1).sum())} pixel channels"
    assert np.abs(rest - want).max() > 40  # the rest pose (0 degrees) looks different: the test sees the lid move
    # with shadows: the map is fitted to the casters' boxes, and a posed part's box is its own box turned (looser
    # than the baked mesh's): texel edges move, nothing else
    diff = np.abs(r.render(animated, time=1.0)[..., :3].astype(int) - r.render(baked)[..., :3].astype(int))
    assert (diff.max(axis=2) > 1).mean() < 0.01


def test_a_moving_caster_redraws_its_shadow_map_and_a_still_pose_keeps_it(tmp_path, renderer_factory):
    sc = scene(load_gltf(hinge_file(tmp_path)))
    r = renderer_factory(SIZE, FAST)

    def shadow_ran(t):
        r.render(sc, time=t)
        return r.last_stats["passes"]["shadow_dir"]["ran"]

    assert [shadow_ran(t) for t in (0.5, 1.0, 2.0, 3.0, 3.5)] == [True, True, True, False, False]  # ends at 2 s, then holds
    assert shadow_ran(1.0)  # back to a pose that moved
    static = scene(load_gltf(hinge_file(tmp_path, "still.gltf", rest_angle=30.0)))
    r.render(static, time=0.0)
    r.render(static, time=5.0)
    assert not r.last_stats["passes"]["shadow_dir"]["ran"]


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_render_command_time_and_animation(tmp_path, capsys, gpu):
    model = hinge_file(tmp_path)
    stats = tmp_path / "s.json"
    common = ["--size", "32x18", "--no-cache", "--set", "ssao.enabled=false", "--set", "bloom.mode=off"]
    rc, out, err = run(capsys, "render", str(model), "--time", "1.5", "--animation", "open", "-o", str(tmp_path / "a.png"),
                       "--stats", str(stats), *common)
    assert rc == 0, err
    assert json.loads(stats.read_text())["animation"] == {"name": "open", "time": 1.5, "loop": False}
    assert "animation" not in err  # a supported animation: no warning
    rc, out, err = run(capsys, "render", str(model), "--time", "1", "--animation", "walk", "-o", str(tmp_path / "b.png"), *common)
    assert rc == 2
    assert err.strip().splitlines() == ["error: animation 'walk': no model of scene 'hinge' has it; its animations: 'open' (2 s)"]


def test_batch_animation_frames_are_the_same_bytes_on_every_engine_and_as_single_renders(tmp_path, capsys, gpu):
    model = hinge_file(tmp_path)
    fast = {"ssao.enabled": False, "bloom.mode": "off", "ibl.enabled": False, "environment.cube_size": 32}
    sets = [a for k, v in fast.items() for a in ("--set", f"{k}={v}")]
    common = ["--animation", "open", "--fps", "2", "--size", "32x18", "--no-cache", *sets]
    # in this process (the same worker code: the inline engine), then on two worker processes
    report = render_batch(job_from_args(_args(model, common)), tmp_path / "one", engine="inline", cache_dir=False)
    assert report.ok and report.rendered == 5  # 0, 0.5, 1, 1.5 and 2 s
    rc, out, err = run(capsys, "batch", str(model), "-o", str(tmp_path / "two"), "--workers", "2", "--video", str(tmp_path / "v.mp4"),
                       *common)
    assert rc == 0, err
    one, two = (sorted((tmp_path / d).glob("*.png")) for d in ("one", "two"))
    assert [p.name for p in one] == [f"hinge-still-default-{k:04d}.png" for k in range(5)]
    assert [hashlib.sha256(p.read_bytes()).hexdigest() for p in one] == [hashlib.sha256(p.read_bytes()).hexdigest() for p in two]
    lines = [json.loads(line) for line in (tmp_path / "two" / MANIFEST).read_text().splitlines()]
    assert sorted((r["frame"][-4:], r["time"], r["animation"]) for r in lines) == [(f"{k:04d}", k / 2, "open") for k in range(5)]
    assert len({r["worker"] for r in lines}) == 2
    assert iio.imread(tmp_path / "v.mp4", index=None).shape == (5, 18, 32, 3)
    # each frame is what a single render of the scene at its time gives (the independent path: Renderer.render(time=))
    sc = load_scene(model)
    r = Renderer(size=(32, 18), settings=fast, gpu=gpu, cache_dir=False)
    for k, p in enumerate(one):
        assert output.encode_image(r.render(sc, time=k / 2, animation="open"), ".png") == p.read_bytes(), p.name
    assert len({p.read_bytes() for p in one}) == 5  # the lid moves: every frame differs
    # resumable: a rerun skips every frame
    rc, out, err = run(capsys, "batch", str(model), "-o", str(tmp_path / "two"), *common)
    assert rc == 0 and "all done before" in out


def _args(model, argv):
    p = argparse.ArgumentParser()
    batch.add_arguments(p)
    return p.parse_args([str(model), "-o", "unused", *argv])
