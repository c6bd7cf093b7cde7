"""wgpu-cars batch: byte-identical frames across worker counts and engines, the same bytes as single renders,
the manifest, a failing frame, resume after SIGKILL (of the whole run, and of one worker), video, and the bench
sweep's error renders on workers.

Small on purpose: a 48x32 scene of a sphere on a plane under a 64-pixel sky, IBL and shadow maps at their
smallest useful sizes, no IBL disk cache (``cache_dir=False``: every worker builds its own maps once).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from fixtures.groups import skip

from wgpu_cars import output
from wgpu_cars.app.batch import MANIFEST, read_manifest, render_batch
from wgpu_cars.app.cli import main
from wgpu_cars.app.engines import InlineEngine, LocalEngine, RayEngine, local_ray_on_loopback
from wgpu_cars.app.jobs import Job, SceneEntry, Turntable, Variant, expand, load_job
from wgpu_cars.errors import OutputError, WgpuCarsError
from wgpu_cars.qa.bench import Bench, _ldr01
from wgpu_cars.renderer import Renderer
from wgpu_cars.scene import Camera, Light, Material, Model, Scene, load_scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.builtin import cars_scene
from wgpu_cars.scene.scene import transform

SCENE = """
name = "tiny"
[camera]
position = [2.6, 1.6, 3.2]
target = [0, 0.45, 0]
fov = 40
[environment]
sky = "procedural"
width = 64
[[lights]]
type = "directional"
direction = [-0.5, -1, -0.3]
intensity = 3
cast_shadows = true
[[models]]
builtin = "sphere"
segments = 12
position = [0, 0.5, 0]
[models.material]
base_color = [0.8, 0.25, 0.1]
roughness = 0.35
[[models]]
builtin = "cube"
position = [0.9, 0.25, -0.4]
scale = 0.5
[[models]]
builtin = "plane"
scale = 4
[settings]
"shadows.map_size" = 256
"ssao.samples" = 4
"environment.cube_size" = 32
"ibl.irradiance_size" = 4
"ibl.irradiance_samples" = 32
"ibl.prefilter_size" = 16
"ibl.prefilter_samples" = 16
"ibl.lut_size" = 16
"ibl.lut_samples" = 32
"""

JOB = """
size = [48, 32]
[[scenes]]
path = "tiny.toml"
[[cameras]]
type = "turntable"
frames = {frames}
elevation = 25
[[cameras]]
type = "list"
name = "stills"
views = [{{ position = [0, 3, 0.01], target = [0, 0, 0] }}]
[[variants]]
name = "base"
[[variants]]
name = "blinn"
settings = {{ "lighting.model" = "blinn_phong", "bloom.mode" = "off", "ssao.enabled" = false }}
"""


def write_job(folder: Path, frames: int = 3) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "tiny.toml").write_text(SCENE)
    (folder / "job.toml").write_text(JOB.format(frames=frames))
    return folder / "job.toml"


def hashes(folder: Path) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.glob("*.png"))}


@pytest.fixture(scope="module")
def job_dir(tmp_path_factory):
    return write_job(tmp_path_factory.mktemp("job"))


@pytest.fixture(scope="module")
def one_worker(gpu, job_dir, tmp_path_factory):
    """The uninterrupted reference run: one worker (the same worker code, in this process: no start-up to pay)."""
    out = tmp_path_factory.mktemp("one")
    report = render_batch(job_dir, out, engine="inline", cache_dir=False)
    assert report.ok and report.rendered == 8, report.failed
    return out


def test_two_workers_give_the_same_bytes_as_one_and_as_single_renders(gpu, job_dir, one_worker, tmp_path):
    report = render_batch(job_dir, tmp_path, engine=LocalEngine(2), cache_dir=False)
    assert report.ok and report.rendered == 8 and report.skipped == 0
    ref = hashes(one_worker)
    assert len(ref) == 8 and hashes(tmp_path) == ref
    lines = [json.loads(line) for line in (tmp_path / MANIFEST).read_text().splitlines()]
    assert len({r["worker"] for r in lines}) == 2  # both rendered, each building its IBL maps once
    assert sorted(r["worker_frame"] for r in lines if r["ibl"] == "computed") == [0, 0]
    # the independent oracle: the variant's settings as a Renderer's own (user layer), as `wgpu-cars render --set` has them
    job = load_job(job_dir)
    scene = load_scene(job_dir.parent / "tiny.toml")
    renderers = {}
    for f in expand(job, {"tiny": scene}):
        r = renderers.setdefault(f.variant, Renderer(size=job.size, settings=f.settings, gpu=gpu, cache_dir=False))
        assert hashlib.sha256(output.encode_image(r.render(scene, f.camera), ".png")).hexdigest() == ref[f.file], f.id
    # the frames differ where they should (a turntable turns; the variant changes the shading)
    a = iio.imread(one_worker / "tiny-turntable-base-0000.png")
    assert not np.array_equal(a, iio.imread(one_worker / "tiny-turntable-base-0001.png"))
    assert not np.array_equal(a, iio.imread(one_worker / "tiny-turntable-blinn-0000.png"))


def test_a_frame_does_not_depend_on_what_its_worker_rendered_before(gpu, tmp_path):
    """The built-in scene at 640x360: rendered in sequence by one Renderer, frames 1 and 5 of a 6-frame turntable
    differed from fresh renders (a cached shadow map is in the camera-relative float32 of the frame that drew it)."""
    settings = {"ssao.enabled": False, "bloom.mode": "off", "ibl.enabled": False}
    job = Job(scenes=[SceneEntry("cars")], cameras=[Turntable(6)], size=(640, 360), settings=settings)
    report = render_batch(job, tmp_path, engine="inline", cache_dir=False)  # one worker, frames 0..5 in order
    assert report.ok and report.rendered == 6
    scene = cars_scene()
    for k, cam in enumerate(Turntable(6).cameras(scene)):
        if k in (1, 5):
            img = Renderer(size=(640, 360), settings=settings, gpu=gpu, cache_dir=False).render(scene, cam)
            assert np.array_equal(iio.imread(tmp_path / f"cars-turntable-default-000{k}.png"), img), k


def test_manifest_has_one_line_per_frame_with_what_made_it(gpu, job_dir, one_worker):
    lines = [json.loads(line) for line in (one_worker / MANIFEST).read_text().splitlines()]
    assert len(lines) == 8 and len({r["frame"] for r in lines}) == 8
    for r in lines:
        assert set(r) >= {"frame", "file", "scene", "camera", "settings", "ms", "sha256", "spec", "variant", "size"}
        assert r["file"] == r["frame"] + ".png" and r["size"] == [48, 32] and r["ms"] > 0
        assert hashlib.sha256((one_worker / r["file"]).read_bytes()).hexdigest() == r["sha256"]
        assert r["scene"] == {"name": "tiny", "source": str(job_dir.parent / "tiny.toml")}
        blinn = {"lighting.model": "blinn_phong", "bloom.mode": "off", "ssao.enabled": False}
        assert r["settings"] == ({} if r["variant"] == "base" else blinn)
        cam = r["camera"]
        assert cam["path"] in ("turntable", "stills") and len(cam["position"]) == 3
        if cam["path"] == "stills":
            assert cam["position"] == [0.0, 3.0, 0.01] and cam["fov_y"] == 40.0  # the scene camera's fov
    turn = sorted((r for r in lines if r["camera"]["path"] == "turntable" and r["variant"] == "base"), key=lambda r: r["camera"]["index"])
    assert [r["frame"] for r in turn] == [f"tiny-turntable-base-{k:04d}" for k in range(3)]
    # one worker, one Renderer: the IBL maps were computed for its first frame only, then reused
    assert [r["ibl"] for r in lines] == ["computed"] + ["memory"] * 7
    assert len({r["worker"] for r in lines}) == 1 and [r["worker_frame"] for r in lines] == list(range(8))
    base = [r for r in lines if r["variant"] == "base"]
    assert all(r["pipelines_created"] == 0 for r in base[1:])  # (the first may find them made by earlier tests)


def test_ray_engine_gives_the_same_bytes(gpu, job_dir, one_worker, tmp_path):
    local_ray_on_loopback()  # before ray is imported: a Ray on this machine alone, on 127.0.0.1
    try:
        import ray  # noqa: PLC0415  optional: ray (the cluster extra); imported after local_ray_on_loopback()
    except ImportError:
        skip("ray", "Ray is not installed (the cluster extra)")
    ray.init(num_cpus=2, include_dashboard=False, logging_level=logging.WARNING)
    try:
        report = render_batch(job_dir, tmp_path, engine="ray", workers=2, cache_dir=False)
        assert report.ok and report.rendered == 8, report.failed
        assert "2 Ray actors" in report.engine
        assert hashes(tmp_path) == hashes(one_worker)
        lines = [json.loads(line) for line in (tmp_path / MANIFEST).read_text().splitlines()]
        assert len({r["worker"] for r in lines}) == 2  # both actors rendered
        assert sum(r["ibl"] == "computed" for r in lines) == 2  # once per actor
        # bench --engine ray: the error renders on actors (the reference goes through Ray's object store)
        b, configs = bench_case(gpu, tmp_path)
        b.engine = RayEngine(2)
        assert b.spread_errors(configs) == {c[0]: b.errors(c[3], c[4]) for c in configs}
    finally:
        ray.shutdown()


def test_a_failing_frame_is_recorded_and_the_job_goes_on(gpu, tmp_path, monkeypatch):
    # 60 spheres of 256 triangles at x = 8..9, outside the orbit (radius 6): only the view from -X, with all of them
    # ahead, exceeds a triangle cap of 4000; from +X they are behind the camera, from +Z and -Z outside the view
    sc = Scene(name="cap", lights=[Light("directional", direction=(0, -1, -0.2), intensity=2)],
               camera=Camera(position=(0.0, 1.0, 6.0), target=(0.0, 0.0, 0.0), fov_y=40.0, near=0.1, far=50.0))
    sc.add("balls", Model.single("ball", P.sphere(0.1, 16, 8), Material()),
           np.array([transform((8.0 + 0.2 * (i % 6), 0.1, 0.2 * (i // 6) - 1.0)) for i in range(60)]))
    sc.add("floor", Model.single("floor", P.plane((1, 1)), Material()))
    monkeypatch.setenv("WGPU_CARS_MAX_TRIANGLES", "4000")
    job = Job(scenes=[SceneEntry("cap", scene=sc)], cameras=[Turntable(4, elevation=10.0)], size=(48, 32),
              settings={"ssao.enabled": False, "bloom.mode": "off"})
    report = render_batch(job, tmp_path, engine=InlineEngine(), cache_dir=False)
    assert not report.ok and report.rendered + len(report.failed) == 4
    assert [fid for fid, _ in report.failed] == ["cap-turntable-default-0003"], report.failed  # azimuth 270: from -X
    last, _ = read_manifest(tmp_path / MANIFEST)
    for fid, err in report.failed:
        assert "triangles" in err and "WGPU_CARS_MAX_TRIANGLES" in err and "\n" not in err
        assert last[fid]["error"] == err and "sha256" not in last[fid] and not (tmp_path / f"{fid}.png").exists()
    ok = [fid for fid in last if "error" not in last[fid]]
    assert len(ok) == report.rendered and all((tmp_path / f"{fid}.png").is_file() for fid in ok)
    # a rerun renders only what failed (and fails again the same way: the cap is still there)
    again = render_batch(job, tmp_path, engine=InlineEngine(), cache_dir=False)
    assert again.skipped == report.rendered and sorted(again.failed) == sorted(report.failed)


def _children(pid: int) -> list:
    """The worker processes of a batch run (multiprocessing's spawn children; not its resource tracker)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
                if ppid == pid and b"spawn_main" in (d / "cmdline").read_bytes():
                    out.append(int(d.name))
            except (OSError, ValueError, IndexError):
                pass
    return out


def _lines(path: Path) -> int:
    try:
        return path.read_bytes().count(b"\n")
    except FileNotFoundError:
        return 0


def _run_until(cmd, manifest: Path, lines: int, kill, timeout: float = 60.0):
    """Start the batch command; when the manifest has ``lines`` lines, ``kill(process)``; return (rc, output)."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True, text=True)
    t0 = time.monotonic()
    killed = False
    while p.poll() is None and time.monotonic() - t0 < timeout:
        if not killed and _lines(manifest) >= lines:
            kill(p)
            killed = True
        time.sleep(0.002)
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGKILL)
    out = p.communicate()[0]
    assert killed, f"the run ended before the manifest had {lines} lines; output:\n{out}"
    return p.returncode, out


def test_resume_after_sigkill_of_the_run_and_of_a_worker(gpu, tmp_path, one_worker):
    if sys.platform != "linux":
        pytest.skip("reads /proc to find the worker processes")
    job = write_job(tmp_path / "in", frames=3)
    out = tmp_path / "out"
    man = out / MANIFEST
    cmd = [sys.executable, "-m", "wgpu_cars", "batch", str(job), "-o", str(out), "--no-cache", "--workers"]
    # 1. the whole run (driver and worker) killed in mid-job
    rc, text = _run_until(cmd + ["1"], man, 2, lambda p: os.killpg(p.pid, signal.SIGKILL))
    assert rc == -signal.SIGKILL, text
    done, _ = read_manifest(man)
    assert 2 <= len(done) < 8
    for f in out.glob("*.png"):  # only whole files: every one decodes (a frame not in the manifest yet may be there too)
        assert iio.imread(f).shape == (32, 48, 4)
    # 2. resumed on two workers, one of them killed while it renders: its frame is recorded as failed, the rest go on
    victim = {}

    def kill_worker(p):
        kids = _children(p.pid)
        assert kids, "no worker process found"
        victim["pid"] = kids[0]
        os.kill(kids[0], signal.SIGKILL)

    # killed near the end (6 of 8 lines), so no replacement worker has to start for the frames left
    rc, text = _run_until(cmd + ["2"], man, max(_lines(man) + 1, 6), kill_worker)
    last, _ = read_manifest(man)
    failed = [r for r in last.values() if "error" in r]
    assert rc in (0, 1), text
    assert f"{len(done)} done before" in text  # the first run's frames were skipped
    if rc == 1:  # (rc 0: the worker was between two frames, holding none)
        assert len(failed) == 1 and f"worker process {victim['pid']} died" in failed[0]["error"] and "signal 9" in failed[0]["error"]
        assert "1 frame(s) failed" in text
    assert len(last) == 8
    # 3. the rerun renders what failed, and every frame is the uninterrupted run's, byte for byte
    report = render_batch(job, out, engine="inline", cache_dir=False)
    assert report.ok and report.rendered == len(failed) and report.skipped == 8 - len(failed)
    assert hashes(out) == hashes(one_worker)
    assert not list(out.glob(".*"))  # no temporary files left
    last, _ = read_manifest(man)
    assert all(hashlib.sha256((out / r["file"]).read_bytes()).hexdigest() == r["sha256"] for r in last.values())


def test_a_changed_or_damaged_frame_is_rendered_again(gpu, job_dir, one_worker, tmp_path):
    out = tmp_path / "copy"
    shutil.copytree(one_worker, out)
    (out / "tiny-turntable-base-0001.png").write_bytes(b"not a png")  # a file that does not match its sha256
    (out / "tiny-stills-blinn-0000.png").unlink()
    report = render_batch(job_dir, out, engine="inline", cache_dir=False)
    assert report.ok and report.rendered == 2 and report.skipped == 6
    assert hashes(out) == hashes(one_worker)


def test_video_of_a_turntable(gpu, tmp_path):
    try:
        import imageio_ffmpeg  # noqa: F401, PLC0415  optional: imageio_ffmpeg (the video extra)
    except ImportError:
        skip("video", "imageio-ffmpeg is not installed (the video extra)")
    (tmp_path / "tiny.toml").write_text(SCENE)
    job = Job(scenes=[SceneEntry("tiny", str(tmp_path / "tiny.toml"))], cameras=[Turntable(4)], size=(48, 32))
    report = render_batch(job, tmp_path / "frames", engine="inline", cache_dir=False, video=tmp_path / "spin.mp4")
    assert report.ok and report.video == tmp_path / "spin.mp4"
    video = iio.imread(tmp_path / "spin.mp4", index=None)
    first = iio.imread(tmp_path / "frames" / "tiny-turntable-default-0000.png")[..., :3].astype(float)
    assert video.shape == (4, 32, 48, 3) and np.abs(video[0].astype(float) - first).mean() < 12  # H.264 is lossy
    gif = render_batch(job, tmp_path / "frames", video=tmp_path / "spin.gif")  # all done: no engine starts
    assert gif.skipped == 4 and iio.imread(tmp_path / "spin.gif", index=None).shape[:3] == (4, 32, 48)


def test_bad_outputs_and_missing_extras_are_one_line(gpu, tmp_path, monkeypatch):
    (tmp_path / "tiny.toml").write_text(SCENE)
    scene = str(tmp_path / "tiny.toml")
    job = Job(scenes=[SceneEntry("tiny", scene)], cameras=[Turntable(2)], size=(48, 32))
    with pytest.raises(OutputError, match="is a file; batch writes a folder"):
        render_batch(job, scene, engine=LocalEngine(1))
    (tmp_path / "frames").mkdir()
    (tmp_path / "frames" / "tiny-turntable-default-0000.png").mkdir()
    with pytest.raises(OutputError, match="is a directory"):
        render_batch(job, tmp_path / "frames", engine=LocalEngine(1))
    with pytest.raises(OutputError, match="a video needs exactly one"):
        two = Job(scenes=job.scenes, cameras=job.cameras, variants=[Variant("a"), Variant("b")])
        render_batch(two, tmp_path / "v", video=tmp_path / "x.mp4")
    monkeypatch.setitem(sys.modules, "ray", None)  # as if the cluster extra were not installed
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(WgpuCarsError, match=r"--engine ray needs Ray, which is not installed: pip install 'wgpu-cars\[cluster\]'"):
        render_batch(job, tmp_path / "r", engine="ray")
    with pytest.raises(OutputError, match=r"MP4 needs imageio-ffmpeg .*pip install 'wgpu-cars\[video\]'"):
        render_batch(job, tmp_path / "r", video=tmp_path / "x.mp4")
    assert not (tmp_path / "r").exists()  # refused before anything was written
    assert main(["batch", scene, "-o", str(tmp_path / "c")]) == 2  # a scene without --turntable
    assert main(["batch", scene, "--turntable", "2", "-o", str(tmp_path / "c"), "--engine", "ray"]) == 2
    assert main(["batch", scene, "--turntable", "2", "-o", str(tmp_path / "c"), "--set", "ssao.sampels=3"]) == 2


def bench_case(gpu, folder: Path):
    """A Bench on the tiny scene without its sky, with a cheap stand-in for the reference, and three configurations."""
    (folder / "nosky.toml").write_text("environment = false\n" + SCENE.replace('[environment]\nsky = "procedural"\nwidth = 64', ""))
    scene = load_scene(folder / "nosky.toml")
    b = Bench(scene, (48, 32), 1, True, gpu=gpu, log=lambda s: None)
    r = Renderer(size=(48, 32), settings={"ssao.samples": 64}, gpu=gpu, cache_dir=False)
    r.keep_resources = True
    r.render(scene, debug_view="ssao")
    b.ref = {"ldr": _ldr01(r.render(scene)), "hdr": r.render_hdr(scene)[..., :3], "ao": r.read_resource("ssao")[..., 0]}
    configs = [("ssao=16", "ssao", "16", {"ssao.samples": 16}, "ssao"), ("bloom=off", "bloom", "off", {"bloom.mode": "off"}, None),
               ("reinhard", "tonemap", "reinhard", {"tonemap.operator": "reinhard"}, None)]
    return b, configs


def test_bench_error_renders_on_workers_match_the_serial_ones(gpu, tmp_path):
    b, configs = bench_case(gpu, tmp_path)
    b.engine = InlineEngine()  # the worker code and the pickling; the processes and Ray's actors: the tests above
    spread = b.spread_errors(configs)
    serial = {c[0]: b.errors(c[3], c[4]) for c in configs}
    assert spread == serial
    assert serial["ssao=16"]["pass_error"]["ao"] > 0 and "ao" not in serial["reinhard"]["pass_error"]
    assert all(v["flip"] > 0 for v in serial.values()) and len({v["flip"] for v in serial.values()}) == 3
