"""``wgpu-cars batch``: turntables, camera paths and settings sweeps, on local workers or a Ray cluster.

::

    wgpu-cars batch [SCENE_OR_MODEL] --turntable N [--elevation DEG] [--size WxH] -o DIR [--set ...]
    wgpu-cars batch SCENE_OR_MODEL --animation NAME [--fps F] [--loop] [--turntable N] -o DIR
                                                     (the scene's camera, or a turntable, posed at k / F s)
    wgpu-cars batch JOB.toml -o DIR                  (scenes x cameras x variants: wgpu_cars/app/jobs.py)
        [--engine local|ray] [--workers K] [--address ADDR] [--format png|jpg|hdr|npy] [--video OUT.mp4|.gif]

Python: ``render_batch(job, out_dir, engine="local")`` with a :class:`~wgpu_cars.app.jobs.Job` or a job file.

How a run goes::

    driver: load each scene once, expand the frames (jobs.expand), check every output path,
            read DIR/manifest.jsonl: a frame is done when its last line there has its spec and
            sha256 and the file has that sha256; the rest are tasks
    engine: each worker holds one Renderer for the run (pipelines and IBL maps built once per
            worker) and gets each scene once; a task is a camera and settings -> encoded image bytes
    driver: as each frame comes back, write its file atomically, then append its manifest line

Outputs, in ``DIR``:

* one file per frame, ``{scene}-{camera}-{variant}-{index}.{ext}`` (see :mod:`wgpu_cars.app.jobs`), written
  atomically (a temporary file renamed over it): a kill at any moment leaves whole files only;
* ``manifest.jsonl``, one JSON line per finished frame, appended with a single ``write`` on an
  ``O_APPEND`` descriptor and fsynced, after its file is in place::

      {"frame": "cars-turntable-default-0003", "file": "cars-turntable-default-0003.png",
       "scene": {"name": "cars", "source": "builtin:cars"},
       "camera": {"path": "turntable", "type": "turntable", "index": 3, "position": [...], "target": [...],
                  "up": [...], "fov_y": 30.0, "near": 0.1, "far": 450.0},
       "variant": "default", "settings": {"ssao.samples": 16}, "size": [640, 360],
       ["animation": "Walk", "time": 0.125, "loop": false,]   (with an animation: what the frame is posed at)
       "ms": 812.4, "gpu_ms": 690.1, "sha256": "...", "spec": "...",
       "worker": "host:pid", "worker_frame": 3, "ibl": "memory", "pipelines_created": 0}

  or, for a frame that failed, ``"error": "<one line>"`` instead of ``sha256``. A rerun appends; the
  last line of a frame wins. A torn last line (a kill in mid-write) is ignored and ended with a newline.

``ms`` is the frame's wall time in its worker (render and read-back, plus encoding); ``gpu_ms`` the
GPU's own; ``spec`` the sha256 of everything the image depends on (the scene's data, the camera, the
settings, size, format, wgpu-cars version). Frames that failed are listed at the end and the command exits
with status 1; a rerun renders them again (and whatever was not finished), and skips the rest.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import imageio.v2 as imageio
import imageio.v3 as iio
import numpy as np

from .. import data as data_outputs
from .. import limits, output, progress
from ..errors import OutputError, SettingsError, WgpuCarsError
from ..renderer import Renderer
from ..scene import model as model_module
from ..scene.camera import Camera
from ..settings import resolve, user_layer
from . import engines
from . import split as S
from .common import add_camera_options, apply_camera, camera_request, parse_size
from .jobs import AnimationSpec, Job, RandomViews, SceneEntry, Still, Turntable, expand, load_job, read_toml_kind, safe_name

MANIFEST = "manifest.jsonl"
VIDEO_EXTRA = "pip install 'wgpu-cars[video]'"
FORMAT_SUFFIX = {"png": ".png", "jpg": ".jpg", "jpeg": ".jpg", "hdr": ".hdr", "npy": ".npy"}


# -- the frame task: the same code on every engine -----------------------------------------------------------------

class FrameWorker:
    """What each worker process or Ray actor holds: one Renderer for the whole run.

    ``run(task, shared)``: ``task`` is a dict (``scene`` key, ``camera`` parameters, ``settings``,
    ``suffix``); ``shared`` maps scene keys to Scenes. Returns the encoded image bytes and the frame's
    figures, or an ``error`` line (the worker goes on; after an unexpected exception it starts a new
    Renderer for the next frame).
    """

    def __init__(self, size, cache_dir=None):
        self.size = tuple(size)
        self.cache_dir = cache_dir
        self.frames = 0
        self.scenes: set = set()  # the scenes given so far (by id), their models re-keyed for this process
        self.renderer = self._renderer()  # fails here (no adapter, bad size): the run stops with that line
        self.where = f"{os.uname().nodename}:{os.getpid()}"

    def _renderer(self):
        return Renderer(size=self.size, cache_dir=self.cache_dir)

    def run(self, task: dict, shared: dict) -> dict:
        t0 = time.perf_counter()
        self.frames += 1
        info = {"worker": self.where, "worker_frame": self.frames - 1}
        try:
            if self.renderer is None:
                self.renderer = self._renderer()
            r = self.renderer
            scene = shared[task["scene"]]
            if id(scene) not in self.scenes:
                _own_models(scene)
                self.scenes.add(id(scene))
            cam = Camera(**task["camera"])
            base = scene
            if task.get("time") is not None:  # the scene posed at the frame's time (scene/animation.py): a pure function
                scene = scene.at(task["time"], task.get("animation"), task.get("loop", False))
            # A frame is a function of its scene, camera and settings alone, the same on any worker, engine or
            # order (tests/gpu/test_batch.py): cached shadow maps are drawn relative to their own origin, not to
            # the camera of the frame that drew them (frame/shadows.ShadowView).
            result: dict = {}
            if task.get("outputs"):  # render data: every output's file and the metadata (wgpu_cars/data.py)
                def other(o):
                    if o is None:
                        return None
                    posed = base.at(o["time"], task.get("animation"), task.get("loop", False)) if o.get("time") is not None else base
                    return (posed, Camera(**o["camera"]))

                d = r.render(scene, cam, outputs=task["outputs"], live=task["settings"], layer=task.get("layer", "opaque"),
                             previous=other(task.get("previous")), next=other(task.get("next")), classes=task.get("classes"))
                result["files"] = data_outputs.files(d, task["stem"])
            elif output.is_linear(task["suffix"]):
                result["data"] = output.encode_image(r.render_hdr(scene, cam, live=task["settings"]), task["suffix"])
            else:
                result["data"] = output.encode_image(r.render(scene, cam, live=task["settings"]), task["suffix"])
            s = r.last_stats
            return {**info, **result, "ms": round((time.perf_counter() - t0) * 1e3, 2), "gpu_ms": s.get("frame_gpu_ms"),
                    "ibl": (s.get("ibl") or {}).get("source"), "pipelines_created": s.get("created_this_frame", {}).get("pipelines")}
        except WgpuCarsError as exc:
            return {**info, "error": str(exc), "ms": round((time.perf_counter() - t0) * 1e3, 2)}
        except Exception as exc:  # a driver or wgpu failure: start clean for the next frame
            self.renderer = None
            return {**info, "error": f"{type(exc).__name__}: {exc}", "ms": round((time.perf_counter() - t0) * 1e3, 2)}


def _own_models(scene) -> None:
    """New upload-cache ids (``Model.uid``) from this process's counter for a scene made in another process,
    so they cannot meet a model this process makes itself."""
    done: set = set()
    for o in scene.objects:
        if id(o.model) not in done:
            o.model.uid = next(model_module._ids)
            done.add(id(o.model))


# -- the manifest ------------------------------------------------------------------------------------------------------

def read_manifest(path) -> tuple[dict, int]:
    """``{frame id: its last line}`` and the number of lines that are not JSON objects (a torn last line)."""
    last: dict = {}
    bad = 0
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        return {}, 0
    for line in raw.split(b"\n"):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except ValueError:
            bad += 1
            continue
        if isinstance(rec, dict) and isinstance(rec.get("frame"), str):
            last[rec["frame"]] = rec
        else:
            bad += 1
    return last, bad


class Manifest:
    """``DIR/manifest.jsonl``, held open for appending (and locked: one run per folder at a time)."""

    def __init__(self, path: Path):
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        except OSError as exc:
            raise OutputError(f"{path}: cannot open the manifest ({exc.strerror or exc})") from None
        try:
            import fcntl  # noqa: PLC0415  optional: fcntl (POSIX only)

            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # pragma: no cover - not POSIX
            pass
        except OSError:
            os.close(self.fd)
            raise OutputError(f"{path.parent}: another wgpu-cars batch is writing into this folder; "
                              "wait for it or use another -o") from None
        size = os.fstat(self.fd).st_size
        if size:
            with open(path, "rb") as f:
                f.seek(size - 1)
                if f.read(1) != b"\n":  # a torn last line: end it, so the next line starts whole
                    self._write(b"\n")

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:  # one write for a line in practice; a short write is finished (and a kill then leaves a torn line)
            n = os.write(self.fd, view)
            view = view[n:]
        os.fsync(self.fd)

    def append(self, record: dict) -> None:
        self._write((json.dumps(output._json_safe(record), allow_nan=False, separators=(", ", ": ")) + "\n").encode())

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


def _sha256_file(path: Path) -> str | None:
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
    except OSError:
        return None
    return h.hexdigest()


def _remove_leftovers(out_dir: Path, names: set) -> int:
    """Delete the temporary files a killed run left (``.{name}.XXXX.tmp`` of our own frames and video)."""
    n = 0
    if not out_dir.is_dir():
        return 0
    for p in list(out_dir.glob(".*.tmp")) + list(out_dir.glob(".*.w.*")):
        base = p.name[1:].rsplit(".", 3 if ".w." in p.name else 2)[0]
        if base in names:
            with contextlib.suppress(OSError):
                p.unlink()
                n += 1
    return n


# -- the run ---------------------------------------------------------------------------------------------------------------

@dataclass
class BatchReport:
    out_dir: Path
    frames: int
    skipped: int = 0
    rendered: int = 0
    failed: list = field(default_factory=list)  # (frame id, error)
    seconds: float = 0.0
    engine: str = ""
    video: Path | None = None
    video_error: str | None = None
    damaged_lines: int = 0
    total_seconds: float = 0.0  # with loading the scenes and checking what was done
    split: object = None  # software Vulkan, local workers: the split.Split chosen (workers x LP_NUM_THREADS, the rates)

    @property
    def ok(self) -> bool:
        return not self.failed and self.video_error is None

    @property
    def frames_per_second(self) -> float:
        return (self.rendered + len(self.failed)) / self.seconds if self.seconds > 0 else 0.0


def _video_check(path, job: Job) -> Path:
    p = output.check_output(path, output.VIDEO, "--video")
    if job.outputs is not None and "color" not in job.outputs:
        raise OutputError(f"--video {p}: a video is made of the colour frames; add color to the outputs")
    if FORMAT_SUFFIX[job.format] not in output.LDR:
        raise OutputError(f"--video {p}: a video is made of 8-bit frames; use --format png or jpg, not {job.format}")
    if job.sequences() != 1:
        raise OutputError(f"--video {p}: the job has {job.sequences()} sequences (scenes x cameras x variants); a video needs exactly one")
    if p.suffix.lower() == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401, PLC0415  optional: imageio_ffmpeg (the video extra)
        except ImportError:
            raise OutputError(f"--video {p}: MP4 needs imageio-ffmpeg (it ships ffmpeg): {VIDEO_EXTRA}") from None
    return p


def write_video(path: Path, files: list, fps: float) -> Path:
    """The frames, in order, as an MP4 (H.264 through imageio's ffmpeg plugin) or a GIF (Pillow); atomically."""
    frames = (np.asarray(iio.imread(f))[..., :3] for f in files)
    with output.atomic_path(path) as tmp:
        if path.suffix.lower() == ".gif":
            iio.imwrite(tmp, list(frames), extension=".gif", duration=1000.0 / fps, loop=0)
        else:
            w = imageio.get_writer(tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264", pixelformat="yuv420p",
                                   quality=8, macro_block_size=1, ffmpeg_log_level="error")
            try:
                for img in frames:
                    h, wd = img.shape[:2]
                    if h % 2 or wd % 2:  # yuv420p needs even sizes: repeat the last row/column
                        img = np.pad(img, ((0, h % 2), (0, wd % 2), (0, 0)), mode="edge")
                    w.append_data(img)
            finally:
                w.close()
    return path


def render_batch(job, out_dir, engine="local", workers: int | None = None, address: str | None = None, cache_dir=None,
                 video=None, fps: float = 24.0, on_frame=None, on_start=None, split="auto") -> BatchReport:
    """Render every frame of ``job`` (a :class:`~wgpu_cars.app.jobs.Job` or a job file) into ``out_dir``.

    ``engine``: ``"local"`` (worker processes), ``"ray"`` (Ray actors; ``address`` a cluster, default: start
    Ray here) or an engine object from :func:`wgpu_cars.app.engines.make_engine`. ``cache_dir``: the IBL disk
    cache (``False``: none). ``video``: an .mp4 or .gif of the frames (a job of one sequence).
    ``on_start(todo, skipped, engine)`` and ``on_frame(record)`` are called in this process (the CLI's
    progress bar); the library prints nothing. Frames already done (manifest and file agree) are skipped.
    Failed frames are in the report; they do not stop the run. Bad input raises a WgpuCarsError first.
    ``split``: on software Vulkan with local workers and no ``workers`` given, how many workers and lavapipe threads
    (app/split.py): ``"auto"`` (this machine's last measurement at this size, else measured on the first frames),
    ``"measure"``, ``(workers, threads)``, or None (the engine's default); the choice is ``report.split``.
    """
    if not isinstance(job, Job):
        job = load_job(job)
    if not (isinstance(fps, (int, float)) and 0 < fps <= 1000):
        raise SettingsError(f"--fps {fps}: expected frames per second in (0, 1000]")
    if job.format not in FORMAT_SUFFIX:
        raise SettingsError(f"format {job.format!r}: expected one of {', '.join(FORMAT_SUFFIX)}")
    out = Path(os.path.expanduser(str(out_dir)))
    if out.exists() and not out.is_dir():
        raise OutputError(f"-o {out}: is a file; batch writes a folder of frames (give a folder name)")
    t0 = time.perf_counter()
    scenes = {e.name: e.load() for e in job.scenes}
    for e in job.scenes:  # the command line's camera, else a bare model framed for this size
        apply_camera(scenes[e.name], job.camera, job.size, e.source)
    inputs = [job.path] + [p for s in scenes.values() for p in s.input_files()]
    for e in job.scenes:
        if not e.source.startswith("builtin:") and e.scene is None:
            inputs.append(e.source)
    _check_settings(job, scenes)
    frames = expand(job, scenes)
    fmt = {".png": (".png",), ".exr": output.EXR, ".json": output.JSON}
    outs = [(f"frame {f.id}", out / f.file, output.IMAGE) for f in frames if not f.files]
    outs += [(f"frame {f.id} {k}", out / name, fmt[Path(name).suffix]) for f in frames if f.files for k, name in f.files.items()]
    outs += [("manifest", out / MANIFEST, output.JSONL)]
    if video is not None:
        outs.append(("--video", _video_check(video, job), output.VIDEO))
    paths = output.check_outputs(outs, inputs=inputs)
    video_path = paths.get("--video")
    for what, p in paths.items():
        if p.is_dir():
            raise OutputError(f"{what} {p}: is a directory")

    if engine == "ray":
        engines.require_ray()  # without the extra: one line, before anything is written
    manifest = Manifest(out / MANIFEST)
    report = BatchReport(out, len(frames))
    try:
        ours = {n for f in frames for n in f.all_files()} | ({video_path.name} if video_path is not None and video_path.parent == out
                                                             else set())
        _remove_leftovers(out, ours)
        done, report.damaged_lines = read_manifest(out / MANIFEST)
        todo = []
        for f in frames:
            if _done(done.get(f.id), f, out):
                report.skipped += 1
            else:
                todo.append(f)
        plan = S.parse(split) if isinstance(split, str) else split
        if not (todo and engine == "local" and workers is None and plan is not None and engines.device.gpu_count() == 0):
            plan = None
        eng = engines.make_engine(engine, workers, address) if todo and plan is None else None
        report.engine = (eng.describe() if eng is not None else
                         "local workers on the CPU (software Vulkan), the split of workers and lavapipe threads chosen first"
                         if todo else "none: every frame was done")
        if on_start is not None:
            on_start(len(todo), report.skipped, report.engine)
        t_render = time.perf_counter()
        if plan is not None:
            todo = _choose_split(plan, job, todo, scenes, out, manifest, report, on_frame, cache_dir)
            eng = engines.LocalEngine(report.split.workers, report.split.lp_threads, gpus=0) if todo else None
            report.engine = engines.LocalEngine(report.split.workers, report.split.lp_threads, gpus=0).describe()
        if todo:
            try:
                _run(eng, job, todo, scenes, out, manifest, report, on_frame, cache_dir)
            finally:
                eng.close()
        report.seconds = time.perf_counter() - t_render
    finally:
        manifest.close()
    if video_path is not None:
        if report.failed:
            report.video_error = f"{video_path}: not written: {len(report.failed)} frame(s) failed; rerun to finish them"
        else:
            report.video = write_video(video_path, [out / (f.files["color"] if f.files else f.file) for f in frames], fps)
    report.total_seconds = time.perf_counter() - t0
    return report


def _done(rec, f, out: Path) -> bool:
    """Whether a frame's last manifest line says it is done, and its files are still what that line says."""
    if not rec or "error" in rec or rec.get("spec") != f.spec or not rec.get("sha256"):
        return False
    if f.files:
        shas = rec["sha256"]
        return rec.get("files") == f.files and isinstance(shas, dict) and \
            all(shas.get(n) is not None and _sha256_file(out / n) == shas[n] for n in f.files.values())
    return rec.get("file") == f.file and _sha256_file(out / f.file) == rec["sha256"]


def _choose_split(plan, job, todo, scenes, out, manifest, report, on_frame, cache_dir) -> list:
    """Set ``report.split`` (app/split.py); a measurement renders the first frames of ``todo`` (kept, as every frame).
    Returns the frames still to render."""
    cores = engines.cpu_count()
    if isinstance(plan, tuple):
        report.split = S.Split(plan[0], plan[1], {}, "given with --split")
        return todo
    known = S.cached(job.size) if plan == "auto" else None
    if known is not None:
        report.split = known
        return todo
    splits = S.candidates(cores)
    if len(todo) < S.needed(splits) + 1:
        report.split = S.Split(cores, 1, {}, f"not measured: {len(todo)} frames to render, a measurement needs more than "
                                             f"{S.needed(splits)}; {cores} workers of one thread each")
        return todo
    rates = {}
    for k, t in splits:
        chunk, todo = todo[:k * S.FRAMES_PER_WORKER], todo[k * S.FRAMES_PER_WORKER:]
        records: list = []

        def seen(rec, records=records):
            records.append(rec)
            if on_frame is not None:
                on_frame(rec)

        e = engines.LocalEngine(k, t, gpus=0)
        try:
            _run(e, job, chunk, scenes, out, manifest, report, seen, cache_dir)
        finally:
            e.close()
        rates[f"{k}x{t}"] = round(S.rate(records, k), 3)
    best = max(rates, key=rates.get)
    k, t = (int(x) for x in best.split("x"))
    report.split = S.Split(k, t, rates, f"measured on this batch's first {S.needed(splits)} frames")
    S.remember(job.size, report.split)
    return todo


def _check_settings(job: Job, scenes: dict) -> None:
    """Every frame's settings, resolved once per scene and variant before any work: a bad key fails now."""
    for var in job.variants:
        merged = {**job.settings, **var.settings, **job.overrides}
        for name, scene in scenes.items():
            resolve(scene.settings, user_layer(merged, f"variant {var.name!r}"), scene_source=f"scene {name!r}: settings")


def _run(eng, job: Job, todo: list, scenes: dict, out: Path, manifest: Manifest, report: BatchReport, on_frame, cache_dir) -> None:
    suffix = FORMAT_SUFFIX[job.format]
    sources = {e.name: e.source for e in job.scenes}
    tasks = [{"scene": f.scene, "camera": _camera_args(f.camera), "settings": f.settings, "suffix": suffix, "time": f.time,
              "animation": f.animation, "loop": f.loop} for f in todo]
    if job.outputs is not None:  # render data: the outputs, and the frames its motion points to
        for t, f in zip(tasks, todo):
            t.update(outputs=list(job.outputs), layer=job.layer, classes=job.classes, stem=f.id,
                     previous={"camera": _camera_args(f.previous.camera), "time": f.previous.time} if f.previous else None,
                     next={"camera": _camera_args(f.next.camera), "time": f.next.time} if f.next else None)
    spec = engines.WorkerSpec("wgpu_cars.app.batch:FrameWorker", {"size": tuple(job.size), "cache_dir": cache_dir})
    for i, ok, value in eng.run(spec, tasks, scenes, needs=lambda t: (t["scene"],)):
        f = todo[i]
        rec = {"frame": f.id, "file": f.file, "scene": {"name": f.scene, "source": sources[f.scene]}, "camera": f.camera_dict(),
               "variant": f.variant, "settings": f.settings, "size": list(job.size)}
        if f.time is not None:
            rec.update(animation=f.animation, time=f.time, loop=f.loop)
        if f.files:
            rec.pop("file")  # render data: "files" says which (below)
        if ok and "files" in value:  # render data: every file, then one manifest line with each file's sha256
            files = value.pop("files")
            try:
                if set(files) != set(f.files.values()):
                    raise OutputError(f"frame {f.id}: the worker made {sorted(files)}, expected {sorted(f.files.values())}")
                for name, raw in files.items():
                    output.write_bytes(out / name, raw)
                rec.update(files=f.files, ms=value.pop("ms"), gpu_ms=value.pop("gpu_ms"),
                           sha256={n: hashlib.sha256(raw).hexdigest() for n, raw in files.items()}, spec=f.spec, **value)
                report.rendered += 1
            except OutputError as exc:
                rec.update(error=str(exc), ms=value.get("ms"))
                report.failed.append((f.id, str(exc)))
        elif ok and "data" in value:
            data = value.pop("data")
            try:
                output.write_bytes(out / f.file, data)
                rec.update(ms=value.pop("ms"), gpu_ms=value.pop("gpu_ms"), sha256=hashlib.sha256(data).hexdigest(), spec=f.spec, **value)
                report.rendered += 1
            except OutputError as exc:
                rec.update(error=str(exc), ms=value.get("ms"))
                report.failed.append((f.id, str(exc)))
        else:
            err = value.get("error", "") if isinstance(value, dict) else str(value)
            rec.update(error=err, ms=value.get("ms") if isinstance(value, dict) else None,
                       **({k: value[k] for k in ("worker", "worker_frame") if k in value} if isinstance(value, dict) else {}))
            report.failed.append((f.id, err))
        manifest.append(rec)
        if on_frame is not None:
            on_frame(rec)


def _camera_args(c: Camera) -> dict:
    """A camera as the keyword arguments that make it again in a worker."""
    out = {"position": c.position, "target": c.target, "up": c.up, "fov_y": c.fov_y, "near": c.near, "far": c.far}
    if c.pinhole is not None:
        out["pinhole"] = c.pinhole
    return out


# -- the command line ----------------------------------------------------------------------------------------------------

def job_from_args(args) -> Job:
    """The job a command line asks for: a job file, or a turntable of a scene, a model or the built-in scene."""
    src = args.input
    overrides = user_layer(list(args.set))
    request = camera_request(args)
    # a .toml that cannot be read (a syntax error, say) is that one line, whether it was meant as a job or a scene
    kind = read_toml_kind(src) if src not in (None, "builtin") else None
    views = getattr(args, "views", None)
    if kind == "job":
        flags = [("--turntable", args.turntable), ("--elevation", args.elevation), ("--animation", args.animation), ("--views", views)]
        flags += [(f, getattr(args, f[2:].replace("-", "_"))) for f in ("--camera", "--look-from", "--look-at", "--fov", "--orbit")]
        for flag, val in flags:
            if val is not None:
                raise SettingsError(f"{flag}: {src} is a job file, whose [[cameras]] say how to move the camera; "
                                    f"give {flag} with a scene or model instead")
        job = load_job(src)
        job.overrides = overrides
    else:
        for flag in ("--seed", "--radius", "--elevations"):
            if getattr(args, flag[2:], None) is not None and views is None:
                raise SettingsError(f"{flag}: goes with --views N (random views)")
        if views is not None and args.turntable is not None:
            raise SettingsError("--views and --turntable both say where the cameras go; give one")
        if args.turntable is None and args.animation is None and request is None and views is None:
            what = "the built-in scene" if src in (None, "builtin") else src
            raise SettingsError(f"batch {what}: give --turntable N (frames around it), --views N (random views around it), "
                                "--animation NAME (its frames), a camera option (--look-from, --orbit, --camera) for one frame, "
                                "or a job file with [[scenes]] and [[cameras]]")

        if args.turntable is not None:
            limits.MAX_FRAMES.count(args.turntable, "--turntable")  # parsed with this check already; API callers too
        if args.elevation is not None and args.turntable is None:
            raise SettingsError(f"--elevation {args.elevation:g}: the turntable's elevation; give --turntable N (or --orbit AZ,EL)")
        if args.elevation is not None and not -89.9 <= args.elevation <= 89.9:
            raise SettingsError(f"--elevation {args.elevation:g}: expected degrees in [-89.9, 89.9]")
        if src in (None, "builtin"):
            entry = SceneEntry("cars", "builtin:cars")
        else:
            if kind is None and not _exists(src):
                raise WgpuCarsError(f"{src}: file not found")
            entry = SceneEntry(safe_name(Path(src).stem), str(Path(src)))
        if views is not None:
            path = RandomViews(views, seed=args.seed if args.seed is not None else 0, radius=_parse_radius(args.radius),
                               elevation=_parse_elevations(args.elevations))
        else:
            path = Turntable(args.turntable, elevation=args.elevation) if args.turntable is not None else Still()
        job = Job(scenes=[entry], cameras=[path], settings=overrides, camera=request)
        if args.animation is not None:
            job.animation = AnimationSpec(args.animation, 24.0 if args.fps is None else args.fps, loop=args.loop)
        elif args.loop:
            raise SettingsError("--loop: give --animation NAME too")
    if args.size is not None:
        job.size = args.size
    if args.format is not None:
        job.format = args.format
    if getattr(args, "outputs", None) is not None:
        job.outputs = data_outputs.parse_outputs(args.outputs, "--outputs")
    if getattr(args, "layer", None) is not None:
        job.layer = args.layer
    if getattr(args, "classes", None) is not None:
        job.classes = [x.strip() for x in args.classes.split(",") if x.strip()] or None
    for flag, val in (("--layer", getattr(args, "layer", None)), ("--classes", getattr(args, "classes", None))):
        if val is not None and job.outputs is None:
            raise SettingsError(f"{flag}: goes with --outputs (render data)")
    return job


def _numbers(flag: str, text, n: tuple) -> list:
    try:
        vals = [float(x) for x in str(text).split(",") if x.strip()]
    except ValueError:
        vals = []
    if len(vals) not in n or not all(math.isfinite(v) for v in vals):
        raise SettingsError(f"{flag} {text}: expected {' or '.join(str(k) for k in n)} numbers separated by a comma")
    return vals


def _parse_radius(text):
    """``--radius R`` (a sphere) or ``R0,R1`` (a shell); None: the scene camera's distance to its target."""
    if text is None:
        return None
    r = _numbers("--radius", text, (1, 2))
    if min(r) <= 0 or max(r) > limits.MAX_COORDINATE or r[-1] < r[0]:
        raise SettingsError(f"--radius {text}: expected R > 0, or R0,R1 with 0 < R0 <= R1 (world units)")
    return (r[0], r[-1])


def _parse_elevations(text):
    """``--elevations LO,HI`` in degrees (default the whole sphere, -89.9 to 89.9)."""
    if text is None:
        return (-89.9, 89.9)
    lo, hi = _numbers("--elevations", text, (2,))
    if not -89.9 <= lo <= hi <= 89.9:
        raise SettingsError(f"--elevations {text}: expected LO,HI degrees with -89.9 <= LO <= HI <= 89.9")
    return (lo, hi)


def _exists(path) -> bool:
    try:
        return Path(path).exists()
    except (OSError, ValueError):  # a name too long, a NUL: the loader says what is wrong with it
        return True


def cmd_batch(args) -> int:
    job = job_from_args(args)
    bar = None

    def start(todo, skipped, engine):
        nonlocal bar
        total = todo + skipped
        if todo:
            print(f"{total} frames: {skipped} done before, {todo} to render on {engine}", flush=True)
        else:
            print(f"{total} frames: all done before (manifest and files agree)", flush=True)
        bar = progress.bar(total, "frames", unit="frame", initial=skipped)

    def frame(rec):
        if "error" in rec:
            progress.printer(bar)(f"failed: {rec['frame']}: {rec['error']}")
        bar.update(1)

    finished = [0]

    def counted(rec):
        finished[0] += 1
        frame(rec)

    fps = args.fps if args.fps is not None else job.animation.fps if job.animation is not None else 24.0  # the video's rate
    try:
        report = render_batch(job, args.output, engine=args.engine, workers=args.workers, address=args.address,
                              cache_dir=False if args.no_cache else None, video=args.video, fps=fps, on_frame=counted, on_start=start,
                              split=args.split)
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
            bar = None
        line = getattr(args, "command_line", None)
        again = "wgpu-cars " + shlex.join(line) if line else "the same command"
        print(f"interrupted; resume with: {again} ({finished[0]} frame(s) of this run were written, the manifest has them)",
              file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()
    n = report.rendered + len(report.failed)
    rate = f", {report.frames_per_second:.2f} frames/s" if n else ""
    print(f"{report.frames} frames: {report.rendered} rendered, {report.skipped} skipped (done before), {len(report.failed)} failed"
          f" in {report.seconds:.1f} s{rate}; manifest {report.out_dir / MANIFEST}")
    if report.split is not None:
        print(report.split.describe())
    if report.damaged_lines:
        print(f"note: {report.damaged_lines} damaged line(s) in the manifest were ignored (a run killed while writing one)")
    if report.video is not None:
        print(f"wrote {report.video}")
    if report.failed:
        print(f"{len(report.failed)} frame(s) failed:", file=sys.stderr)
        for fid, err in report.failed:
            print(f"  {fid}: {err}", file=sys.stderr)
        print("rerun the same command to render them again (the others are skipped)", file=sys.stderr)
    if report.video_error:
        print(f"error: {report.video_error}", file=sys.stderr)
    return 0 if report.ok else 1


def add_arguments(p) -> None:
    p.add_argument("input", nargs="?", help="a job .toml (scenes x cameras x variants), or a scene .toml or model for --turntable; "
                                            "omitted: the built-in Cars scene")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for the frames and manifest.jsonl (a rerun resumes)")
    p.add_argument("--turntable", type=limits.MAX_FRAMES.arg("--turntable"), metavar="N",
                   help="N frames once around the scene (not with a job file)")
    p.add_argument("--elevation", type=float, metavar="DEG", help="the turntable's elevation (default: the scene camera's)")
    p.add_argument("--size", type=parse_size, default=None, help="WxH (default: the job's, or 1280x720)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a setting in every frame (repeatable)")
    p.add_argument("--format", choices=sorted(FORMAT_SUFFIX), default=None, help="frame files (default: the job's, or png)")
    p.add_argument("--engine", choices=engines.ENGINES, default="local",
                   help="local: worker processes here (default); ray: Ray actors (pip install 'wgpu-cars[cluster]')")
    p.add_argument("--workers", type=limits.MAX_WORKERS.arg("--workers"), default=None, metavar="K",
                   help="workers (default: the GPU count; on software Vulkan the measured split, see --split; for ray the cluster's)")
    p.add_argument("--split", type=S.parse, default="auto", metavar="auto|measure|K,T",
                   help="local workers on software Vulkan without --workers: K worker processes of T lavapipe threads "
                        "(LP_NUM_THREADS) each; auto (default): this machine's last measurement at this size, else measured on "
                        "the first frames; measure: measure again")
    p.add_argument("--address", default=None, help="--engine ray: the cluster (default: start Ray on this machine)")
    p.add_argument("--video", metavar="OUT.mp4|OUT.gif", help="also write the frames as a video (mp4 needs the video extra)")
    p.add_argument("--animation", metavar="NAME", help="render an animation (glTF; a name or an index): frame k is the scene posed at "
                                                       "k / FPS seconds, through its end (with the scene's camera, or --turntable N)")
    p.add_argument("--loop", action="store_true", help="--animation: past its end, wrap around instead of holding the last pose")
    p.add_argument("--fps", type=float, default=None, help="--animation's frames per second and the --video rate "
                                                           "(default: the job's [animation] fps, or 24)")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the IBL disk cache")
    g = p.add_argument_group("render data and datasets (docs/data.md)")
    g.add_argument("--outputs", metavar="LIST", help="per frame, these outputs (lossless files) and FRAME.camera.json instead of "
                                                     "one image, each in the manifest: " + ",".join(data_outputs.OUTPUTS))
    g.add_argument("--layer", choices=data_outputs.LAYERS, default=None,
                   help="with --outputs: the nearest opaque surface's data (default) or the first surface's, blended ones included")
    g.add_argument("--classes", metavar="NAMES", help="with --outputs: semantic class ids 1, 2, ... for these names, in order")
    g.add_argument("--views", type=limits.MAX_FRAMES.arg("--views"), metavar="N",
                   help="N random views around the scene (uniform over the sphere, looking at its camera's target), for datasets")
    g.add_argument("--seed", type=int, default=None, help="--views: the random seed (default 0; recorded in the manifest)")
    g.add_argument("--radius", metavar="R|R0,R1", help="--views: the distance, or a shell of distances (uniform in [R0, R1]); "
                                                       "default: the scene camera's distance to its target")
    g.add_argument("--elevations", metavar="LO,HI", help="--views: the band of elevations in degrees (default -89.9,89.9)")
    add_camera_options(p)  # with --turntable: where the orbit starts; without: one frame
    p.set_defaults(func=cmd_batch)
