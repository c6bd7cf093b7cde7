"""Batch jobs: scenes x cameras x settings variants, expanded into frames with stable ids. Pure data, no wgpu.

A job file (TOML; ``assets/jobs/example.toml`` is a complete example)::

    size = [640, 360]            # every frame's size (default 1280x720; `--size` beats it)
    format = "png"               # png | jpg | hdr | npy (default png; `--format` beats it)

    [settings]                   # the whole job's settings (dotted keys or tables, as in a scene file);
    "ssao.samples" = 16          # a variant's beat them, `--set` beats both; the scene's own are below all

    [[scenes]]
    builtin = "cars"             # the built-in scene; or path = "showroom.toml" / "car.glb" (relative to this file)
    name = "cars"                # default: the file stem, or the builtin's name

    [[cameras]]
    type = "turntable"           # once around the scene's target (its camera's, or the centre of its bounds)
    name = "orbit"               # default: the type
    frames = 24
    elevation = 15               # degrees above the target; default: the scene camera's
    distance = 20                # default: the scene camera's distance to its target
    start = 0                    # azimuth of the first frame, degrees about +Y; default: the scene camera's
    target = [0, 0.5, 0]         # default: the scene camera's target
    fov = 30                     # default: the scene camera's

    [[cameras]]
    type = "keyframes"           # a path through keys, `frames` frames from the first key to the last
    name = "flyby"
    frames = 48
    interpolation = "smooth"     # smooth (Catmull-Rom through every key) | linear
    keys = [                     # position and target required; up, fov, near, far and time optional
      { position = [20, 4, 12], target = [0, 0.5, 0], fov = 30 },
      { position = [6, 2, 14],  target = [-4, 0.5, 0], time = 1.5 },
    ]

    [[cameras]]
    type = "list"                # these views, one frame each
    name = "stills"
    views = [ { position = [15, 3.4, 11], target = [-4.6, 0.45, -0.6], fov = 30 } ]

    [[cameras]]
    type = "still"               # the scene's own camera (framed on its rest pose when it has none), held
    name = "still"               # frames = N: N frames; default: one per [animation] frame, or 1

    [[cameras]]
    type = "random"              # random viewpoints around the target, for datasets (`batch --views N --seed S`)
    name = "views"
    frames = 100
    seed = 0                     # the same seed gives the same views (numpy's PCG64), recorded in the manifest
    radius = [3, 5]              # a shell of these radii (uniform in radius), or one number (a sphere);
                                 # default: the scene camera's distance to its target
    elevation = [-89.9, 89.9]    # degrees above the target's horizontal plane (uniform on the sphere's band)
    target = [0, 0.5, 0]         # default: the scene camera's target
    fov = 40                     # default: the scene camera's

    outputs = ["color", "depth", "instance"]  # top level: render data per frame instead of one image (docs/data.md)
    layer = "opaque"             # which surface a pixel's data belongs to: opaque | first
    classes = ["car", "wheel"]   # semantic class ids 1, 2, ... (default: each scene's class names, sorted)

    [animation]                  # optional: frame k of every camera path is at time start + k / fps
    name = "Walk"                # the glTF animation, by name or index; default: each model's first
    fps = 24                     # frames per second (also the --video rate)
    start = 0                    # seconds; default 0
    end = 2.5                    # seconds; default: the animation's duration (a still path's last frame)
    loop = false                 # past the end: wrap around (true) or hold the last pose (false, default)

    [[variants]]                 # default: one variant "default" with no settings
    name = "default"
    [[variants]]
    name = "low"
    settings = { preset = "low" }

Every frame is one scene, one camera of one camera path, one variant. Its id
is ``{scene}-{camera}-{variant}-{index:04d}`` (names are letters, digits and
``_``), the same whatever else the job holds, and its file is the id plus the
format's extension. With ``[animation]`` every frame also has a time (and the
animation's name): the scene posed then (``Scene.at``) is what it shows, and
both are in its spec and its manifest line.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__, limits, toml_input
from ..errors import AssetError, SettingsError
from ..scene import load_scene
from ..scene.animation import animation_duration, check_animation
from ..scene.builtin import cars_scene
from ..scene.camera import Camera
from ..settings import user_layer
from ..toml_input import Validator, show

FORMATS = ("png", "jpg", "hdr", "npy")
CAMERA_TYPES = ("turntable", "keyframes", "list", "still", "random")
_TOP_KEYS = ("size", "format", "settings", "scenes", "cameras", "variants", "animation", "outputs", "layer", "classes")
_SCENE_KEYS = ("name", "path", "builtin")
_CAMERA_KEYS = {
    "turntable": ("type", "name", "frames", "elevation", "distance", "start", "target", "fov"),
    "keyframes": ("type", "name", "frames", "interpolation", "keys"),
    "list": ("type", "name", "views"),
    "still": ("type", "name", "frames"),
    "random": ("type", "name", "frames", "seed", "radius", "elevation", "target", "fov"),
}
_ANIMATION_KEYS = ("name", "fps", "start", "end", "loop")
_VIEW_KEYS = ("position", "target", "up", "fov", "near", "far")
_KEY_KEYS = _VIEW_KEYS + ("time",)
_VARIANT_KEYS = ("name", "settings")
BUILTIN_SCENES = ("cars",)
_NAME = re.compile(r"^[A-Za-z0-9_]+$")


def safe_name(text: str) -> str:
    """A default name made from a file stem: every run of other characters becomes ``_``."""
    return re.sub(r"[^A-Za-z0-9_]+", "_", text).strip("_") or "scene"


# -- the parts of a job ---------------------------------------------------------------------------------------------

@dataclass
class SceneEntry:
    """One scene of a job: ``source`` is ``"builtin:cars"`` or a file path; ``scene`` a Scene given in code."""

    name: str
    source: str = "builtin:cars"
    scene: object = None

    def load(self):
        if self.scene is not None:
            return self.scene
        if self.source.startswith("builtin:"):
            return cars_scene()
        return load_scene(self.source)


@dataclass
class Turntable:
    frames: int
    name: str = "turntable"
    elevation: float | None = None
    distance: float | None = None
    start: float | None = None
    target: tuple | None = None
    fov: float | None = None
    kind = "turntable"

    def cameras(self, scene) -> list[Camera]:
        """``frames`` cameras evenly around the target (the first at ``start``; no repeated last frame)."""
        base = scene.camera or scene.frame_camera()
        target = np.asarray(self.target if self.target is not None else base.target, np.float64)
        off = base.eye - target
        base_dist = float(np.linalg.norm(off))
        if base_dist < 1e-9:  # the scene camera sits on its target: frame the bounds instead
            base = scene.frame_camera()
            off = base.eye - target
            base_dist = float(np.linalg.norm(off)) or 1.0
        dist = self.distance if self.distance is not None else base_dist
        elev = self.elevation if self.elevation is not None else math.degrees(math.asin(max(-1.0, min(1.0, off[1] / base_dist))))
        start = self.start if self.start is not None else math.degrees(math.atan2(off[0], off[2]))
        lo, hi = scene.bounds()
        radius = float(np.linalg.norm(hi - lo)) * 0.5
        # the scene camera's clip planes, unless the orbit is farther or nearer than it
        far = base.far if self.distance is None else max(base.far, dist + 2.0 * radius)
        near = base.near if self.distance is None else min(base.near, dist * 0.5)
        out = []
        el = math.radians(elev)
        for k in range(self.frames):
            az = math.radians(start + 360.0 * k / self.frames)
            d = np.array([math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)])
            out.append(Camera(position=tuple(target + dist * d), target=tuple(target), up=(0.0, 1.0, 0.0),
                              fov_y=self.fov if self.fov is not None else base.fov_y, near=near, far=far))
        return out


@dataclass
class Keyframes:
    frames: int
    keys: list  # dicts: position, target, [up, fov, near, far, time]
    name: str = "keyframes"
    interpolation: str = "smooth"
    kind = "keyframes"

    def cameras(self, scene) -> list[Camera]:
        """``frames`` cameras from the first key to the last, evenly in time (keys at ``time``, default 0, 1, 2 ...)."""
        base = scene.camera or scene.frame_camera()
        keys = self.keys
        times = np.array([k.get("time", i) for i, k in enumerate(keys)], np.float64)
        pos = np.array([k["position"] for k in keys], np.float64)
        tgt = np.array([k["target"] for k in keys], np.float64)
        up = np.array([k.get("up", (0.0, 1.0, 0.0)) for k in keys], np.float64)
        fov = np.array([k.get("fov", base.fov_y) for k in keys], np.float64)
        near = np.array([k.get("near", base.near) for k in keys], np.float64)
        far = np.array([k.get("far", base.far) for k in keys], np.float64)
        out = []
        for f in range(self.frames):
            t = times[0] if self.frames == 1 else times[0] + (times[-1] - times[0]) * f / (self.frames - 1)
            i = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, max(len(keys) - 2, 0)))
            if len(keys) == 1:
                i, u = 0, 0.0
            else:
                u = float(np.clip((t - times[i]) / (times[i + 1] - times[i]), 0.0, 1.0))
            j = min(i + 1, len(keys) - 1)
            if self.interpolation == "smooth" and len(keys) > 1:
                p, q = _catmull_rom(pos, i, u), _catmull_rom(tgt, i, u)
            else:
                p, q = _lerp(pos, i, j, u), _lerp(tgt, i, j, u)
            out.append(Camera(position=tuple(p), target=tuple(q), up=tuple(_lerp(up, i, j, u)), fov_y=float(_lerp(fov, i, j, u)),
                              near=float(min(near[i], near[j])), far=float(max(far[i], far[j]))))
        return out


def _lerp(a: np.ndarray, i: int, j: int, u: float):
    return a[i] + (a[j] - a[i]) * u


def _catmull_rom(p: np.ndarray, i: int, u: float) -> np.ndarray:
    """The uniform Catmull-Rom spline through the points ``p`` on segment i -> i+1 at ``u``; ends mirrored."""
    p1, p2 = p[i], p[i + 1]
    p0 = p[i - 1] if i > 0 else 2 * p1 - p2
    p3 = p[i + 2] if i + 2 < len(p) else 2 * p2 - p1
    return 0.5 * (2 * p1 + (p2 - p0) * u + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u * u + (3 * p1 - p0 - 3 * p2 + p3) * u ** 3)


@dataclass
class Views:
    views: list  # dicts: position, target, [up, fov, near, far]
    name: str = "views"
    kind = "list"

    def cameras(self, scene) -> list[Camera]:
        base = scene.camera or scene.frame_camera()
        return [Camera(position=tuple(v["position"]), target=tuple(v["target"]), up=tuple(v.get("up", (0.0, 1.0, 0.0))),
                       fov_y=float(v.get("fov", base.fov_y)), near=float(v.get("near", base.near)), far=float(v.get("far", base.far)))
                for v in self.views]


@dataclass
class Still:
    """The scene's camera (framed on the rest pose when it has none), ``frames`` times; None: one per animation frame."""

    frames: int | None = None
    name: str = "still"
    kind = "still"

    def cameras(self, scene, default_frames: int = 1) -> list[Camera]:
        base = scene.camera or scene.frame_camera()
        return [base] * (self.frames if self.frames is not None else default_frames)


@dataclass
class RandomViews:
    """``frames`` views from random points around the target: directions uniform over the sphere's band of elevations
    (uniform in azimuth and in the sine of the elevation), distances uniform in ``radius`` (a shell (r0, r1), or one
    radius); always looking at the target, up +Y. The same seed gives the same views (numpy's PCG64)."""

    frames: int
    seed: int = 0
    radius: tuple | None = None  # (r0, r1); None: the scene camera's distance to its target
    elevation: tuple = (-89.9, 89.9)
    target: tuple | None = None  # None: the scene camera's target
    fov: float | None = None
    name: str = "views"
    kind = "random"

    def cameras(self, scene) -> list[Camera]:
        base = scene.camera or scene.frame_camera()
        lo, hi = scene.bounds()
        target = np.asarray(self.target if self.target is not None else base.target, np.float64)
        size = float(np.linalg.norm(hi - lo)) * 0.5 or 1.0
        if self.radius is None:
            r0 = r1 = float(np.linalg.norm(base.eye - np.asarray(base.target))) or 3.0 * size
        else:
            r0, r1 = self.radius
        rng = np.random.Generator(np.random.PCG64(self.seed))
        az = rng.uniform(0.0, 2.0 * math.pi, self.frames)
        z = rng.uniform(math.sin(math.radians(self.elevation[0])), math.sin(math.radians(self.elevation[1])), self.frames)
        dist = rng.uniform(r0, r1, self.frames) if r1 > r0 else np.full(self.frames, r0)
        out = []
        for a, s, d in zip(az, z, dist):
            c = math.sqrt(max(0.0, 1.0 - s * s))
            eye = target + d * np.array([c * math.sin(a), s, c * math.cos(a)])
            near = max(d - 1.5 * size, d * 1e-3)
            out.append(Camera(position=tuple(eye), target=tuple(target), up=(0.0, 1.0, 0.0),
                              fov_y=self.fov if self.fov is not None else base.fov_y, near=near, far=d + 3.0 * size))
        return out


@dataclass
class AnimationSpec:
    """Which animation a job plays and how: frame k of a camera path is at ``start + k / fps`` seconds."""

    name: str | None = None  # a name or an index as digits; None: each model's first animation
    fps: float = 24.0
    start: float = 0.0
    end: float | None = None  # default: the animation's duration
    loop: bool = False

    def frame_count(self, scene) -> int:
        """Frames from ``start`` to ``end`` inclusive (a still path's length), at least 1."""
        end = self.end if self.end is not None else animation_duration(scene, self.name)
        return max(1, int(math.floor((end - self.start) * self.fps + 1e-9)) + 1)

    def time(self, k: int) -> float:
        return self.start + k / self.fps

    def check(self, scene, scene_name: str) -> None:
        check_animation(scene, self.name)
        if not scene.animations:
            raise SettingsError(f"animation: scene {scene_name!r} has no animations (its models are not animated)")


@dataclass
class Variant:
    name: str = "default"
    settings: dict = field(default_factory=dict)


@dataclass
class Job:
    """What to render. ``settings``: the job's settings (a variant's beat them); ``overrides``: ``--set`` (beats all)."""

    scenes: list
    cameras: list
    variants: list = field(default_factory=lambda: [Variant()])
    size: tuple = (1280, 720)
    format: str = "png"
    settings: dict = field(default_factory=dict)
    overrides: dict = field(default_factory=dict)
    path: Path | None = None  # the job file, when there is one
    animation: AnimationSpec | None = None  # frames posed at times (Scene.at), when given
    camera: object = None  # a framing.CameraRequest (the command line's camera options) applied to each scene once loaded
    outputs: tuple | None = None  # render data per frame (wgpu_cars/data.py names) instead of one image; None: the image
    layer: str = "opaque"  # with outputs: which surface a pixel's data belongs to
    classes: object = None  # with outputs: the semantic class numbering (a list of names), None: each scene's, sorted

    def sequences(self) -> int:
        return len(self.scenes) * len(self.cameras) * len(self.variants)


@dataclass
class Frame:
    id: str
    file: str
    scene: str  # the SceneEntry's name
    camera_path: str
    camera_kind: str
    index: int
    camera: Camera
    variant: str
    settings: dict  # the frame's user settings: job < variant < --set
    spec: str = ""  # sha256 of everything the image depends on (resume compares it)
    time: float | None = None  # seconds, with the job's animation
    animation: str | None = None  # the animation's name or index as given (None: each model's first)
    loop: bool = False
    files: dict | None = None  # with render data: {output: file name} (and "camera": the metadata JSON)
    previous: Frame | None = field(default=None, repr=False, compare=False)  # the frame before this one on its path (motion)
    next: Frame | None = field(default=None, repr=False, compare=False)
    path_info: dict | None = None  # what the manifest records of the camera path beyond its type (a random path's seed)

    def camera_dict(self) -> dict:
        c = self.camera
        out = {"path": self.camera_path, "type": self.camera_kind, "index": self.index, "position": list(c.position),
               "target": list(c.target), "up": list(c.up), "fov_y": c.fov_y, "near": c.near, "far": c.far}
        if c.pinhole is not None:
            out["pinhole"] = list(c.pinhole)
        if self.path_info:
            out.update(self.path_info)
        return out

    def all_files(self) -> list:
        """Every file of the frame: the image, or each output's and the metadata's."""
        return list(self.files.values()) if self.files else [self.file]


def scene_fingerprint(scene) -> str:
    """sha256 of the scene's data (every mesh, texture, light, the environment): a frame is redone when it changes.

    It is the data only: not the models' upload-cache ids (``Model.uid``, from a process-wide counter) nor
    what is cached lazily (attributes starting with ``_``), so the same scene built again hashes the same.
    A class's ``DIGEST_OPTIONAL`` fields count only when they are not None (``Model.rig``, ``SceneObject.deform``):
    adding such a field leaves the fingerprints of scenes without it as they were.
    """
    h = hashlib.sha256()
    _digest(scene, h, {})
    return h.hexdigest()


def _digest(o, h, seen: dict) -> None:
    if o is None or isinstance(o, (bool, int, float, str, bytes, complex)):
        h.update(f"{type(o).__name__}:{o!r};".encode())
        return
    if isinstance(o, Path):
        h.update(f"path:{o};".encode())
        return
    if isinstance(o, np.generic):
        h.update(f"{o.dtype}:{o.item()!r};".encode())
        return
    key = id(o)
    if key in seen:  # shared data (one model in several objects, one texture in several slots): hashed once
        h.update(f"ref:{seen[key][0]};".encode())
        return
    seen[key] = (len(seen), o)  # holding o keeps its id from being reused by a later temporary
    if isinstance(o, np.ndarray):
        h.update(f"nd:{o.dtype.str}:{o.shape};".encode())
        h.update(np.ascontiguousarray(o).tobytes())
    elif isinstance(o, dict):
        h.update(f"dict:{len(o)};".encode())
        for k, v in o.items():
            _digest(k, h, seen)
            _digest(v, h, seen)
    elif isinstance(o, (list, tuple, set, frozenset)):
        items = sorted(o, key=repr) if isinstance(o, (set, frozenset)) else o
        h.update(f"{type(o).__name__}:{len(items)};".encode())
        for v in items:
            _digest(v, h, seen)
    else:
        optional = getattr(type(o), "DIGEST_OPTIONAL", ())  # fields added later, left out while None: old fingerprints stay
        attrs = {k: v for k, v in vars(o).items() if not k.startswith("_") and k != "uid" and not (v is None and k in optional)} \
            if hasattr(o, "__dict__") else {"repr": repr(o)}
        h.update(f"obj:{type(o).__module__}.{type(o).__qualname__}:{len(attrs)};".encode())
        for k, v in attrs.items():
            _digest(k, h, seen)
            _digest(v, h, seen)


def expand(job: Job, scenes: dict) -> list[Frame]:
    """Every frame of the job, scene by scene, camera path by path, variant by variant, in camera order.

    ``scenes``: name -> loaded Scene (the turntable needs the scene's camera and bounds).
    """
    anim = job.animation

    def path_frames(path) -> int:  # counted before any frame is made: a huge job fails at once
        if not hasattr(path, "frames"):
            return len(path.views)
        if path.frames is not None:
            return path.frames
        return max((anim.frame_count(scenes[e.name]) for e in job.scenes), default=1) if anim is not None else 1  # a still: per frame

    per_path = [path_frames(path) for path in job.cameras]
    limits.MAX_FRAMES.check(len(job.scenes) * sum(per_path) * len(job.variants), str(job.path) if job.path else "the job",
                            "scenes x camera frames x variants", "split it into several jobs", error=SettingsError)
    frames = []
    ext = "jpg" if job.format == "jpeg" else job.format
    if job.outputs is not None:
        from .. import data as data_outputs  # noqa: PLC0415  (names and file names only: no GPU)

        names = data_outputs.parse_outputs(job.outputs, "outputs")
        data_outputs.check_layer(job.layer)
        if any(n in names for n in ("motion", "motion_next")) and any(p.kind == "random" for p in job.cameras):
            raise SettingsError("outputs: motion between random views means nothing (each is its own view); leave motion out "
                                "of a random camera path's outputs")
    for entry in job.scenes:
        scene = scenes[entry.name]
        fp = scene_fingerprint(scene)
        if anim is not None:
            anim.check(scene, entry.name)
        ids_16bit = True
        if job.outputs is not None:
            from ..frame.ids import IdTable  # noqa: PLC0415

            posed = scene.at(anim.time(0), anim.name, anim.loop) if anim is not None else scene
            table = IdTable.build(posed, job.classes)  # a bad class numbering fails here, before any work
            ids_16bit = data_outputs.ids_fit_16bit(table)
        for path in job.cameras:
            cams = path.cameras(scene, anim.frame_count(scene) if anim is not None else 1) if path.kind == "still" else path.cameras(scene)
            width = max(4, len(str(len(cams) - 1)))
            info = {"seed": path.seed, "radius": list(path.radius) if path.radius else None, "elevation": list(path.elevation)} \
                if path.kind == "random" else None
            for var in job.variants:
                settings = {**job.settings, **var.settings, **job.overrides}
                seq = []
                for k, cam in enumerate(cams):
                    fid = f"{entry.name}-{path.name}-{var.name}-{k:0{width}d}"
                    f = Frame(fid, f"{fid}.{ext}", entry.name, path.name, path.kind, k, cam, var.name, settings, path_info=info)
                    what = {"scene": fp, "camera": f.camera_dict(), "settings": settings, "size": list(job.size), "format": ext,
                            "version": __version__}
                    if anim is not None:  # only then: the specs of frames without animation stay as they were
                        f.time, f.animation, f.loop = anim.time(k), anim.name, anim.loop
                        what["animation"] = {"name": anim.name, "time": f.time, "loop": anim.loop}
                    if job.outputs is not None:  # likewise: render data is part of the spec only when asked for
                        f.files = data_outputs.file_names(names, fid, ids_16bit)
                        what["data"] = {"outputs": list(names), "layer": job.layer, "classes": job.classes}
                    seq.append((f, what))
                for k, (f, what) in enumerate(seq):
                    if job.outputs is not None and any(n in names for n in ("motion", "motion_next")):
                        f.previous = seq[k - 1][0] if k > 0 else None
                        f.next = seq[k + 1][0] if k + 1 < len(seq) else None
                        what["data"]["previous"] = f.previous.camera_dict() if f.previous else None
                        what["data"]["next"] = f.next.camera_dict() if f.next else None
                        what["data"]["times"] = [g.time if g else None for g in (f.previous, f.next)]
                    f.spec = hashlib.sha256(json.dumps(what, sort_keys=True, default=str).encode()).hexdigest()
                    frames.append(f)
    return frames


# -- job files --------------------------------------------------------------------------------------------------------

def is_job_file(path) -> bool:
    """A ``.toml`` with ``scenes`` or ``cameras`` at the top is a job; a scene file has neither. A .toml that cannot
    be read is neither (see :func:`read_toml_kind`, which says why)."""
    try:
        return read_toml_kind(path) == "job"
    except AssetError:
        return False


def read_toml_kind(path) -> str | None:
    """``"job"`` or ``"scene"`` for a ``.toml`` file, None for any other path; a .toml that cannot be read (a syntax
    error, not UTF-8, a name too long) is its one AssetError line, whatever kind it was meant to be."""
    p = Path(path)
    try:
        if p.suffix.lower() != ".toml" or not p.is_file():
            return None
    except (OSError, ValueError):
        pass  # read() below says what is wrong with the path
    data = toml_input.read(p, "TOML file")
    return "job" if "scenes" in data or "cameras" in data else "scene"


def _names(ctx: Validator, items: list, what: str) -> None:
    seen: dict = {}
    for i, it in enumerate(items):
        if not _NAME.match(it.name):
            ctx.fail(f"{what}[{i}].name", f"{it.name!r}: use letters, digits and _ only (it is part of every frame's file name)")
        if it.name in seen:
            ctx.fail(f"{what}[{i}].name", f"{it.name!r} is also the name of {what}[{seen[it.name]}]; give each its own name")
        seen[it.name] = i


def _frames(ctx: Validator, t: dict, where: str) -> int:
    if "frames" not in t:
        ctx.fail(where, "needs frames = N")
    return ctx.count(t["frames"], f"{where}.frames", limits.MAX_FRAMES)


def _view(ctx: Validator, v, where: str, allowed) -> dict:
    ctx.keys(v, allowed, where)
    out = {}
    for key in ("position", "target"):
        if key not in v:
            ctx.fail(where, f"needs {key} = [x, y, z]")
    for key in ("position", "target", "up"):
        if key in v:
            out[key] = ctx.vector(v[key], f"{where}.{key}")
    if "fov" in v:
        out["fov"] = ctx.number(v["fov"], f"{where}.fov", lo=0.1, hi=179.0)
    for key in ("near", "far", "time"):
        if key in v:
            out[key] = ctx.number(v[key], f"{where}.{key}", lo=0.0 if key == "time" else 1e-9)
    try:
        Camera(position=out["position"], target=out["target"], up=out.get("up", (0.0, 1.0, 0.0)), fov_y=out.get("fov", 45.0),
               near=out.get("near", 0.1), far=out.get("far", max(out.get("near", 0.1) * 10, 500.0)))
    except AssetError as exc:
        ctx.fail(where, str(exc))
    return out


def _camera_path(ctx: Validator, t, where: str):
    if not isinstance(t, dict):
        ctx.fail(where, f"expected a table, got {show(t)}")
    if "type" not in t:
        ctx.fail(where, f"needs type = one of {', '.join(CAMERA_TYPES)}")
    kind = ctx.string(t["type"], f"{where}.type", CAMERA_TYPES)
    ctx.keys(t, _CAMERA_KEYS[kind], where)
    name = ctx.string(t["name"], f"{where}.name") if "name" in t else kind
    if kind == "still":
        return Still(_frames(ctx, t, where) if "frames" in t else None, name)
    if kind == "random":
        kw = {}
        if "seed" in t:
            kw["seed"] = int(ctx.number(t["seed"], f"{where}.seed", lo=0, hi=2**63 - 1))
            if not float(t["seed"]).is_integer():
                ctx.fail(f"{where}.seed", f"expected a whole number, got {show(t['seed'])}")
        if "radius" in t:
            kw["radius"] = _radius(ctx, t["radius"], f"{where}.radius")
        if "elevation" in t:
            kw["elevation"] = _elevation_range(ctx, t["elevation"], f"{where}.elevation")
        if "target" in t:
            kw["target"] = ctx.vector(t["target"], f"{where}.target")
        if "fov" in t:
            kw["fov"] = ctx.number(t["fov"], f"{where}.fov", lo=0.1, hi=179.0)
        return RandomViews(_frames(ctx, t, where), name=name, **kw)
    if kind == "turntable":
        kw = {}
        if "elevation" in t:
            kw["elevation"] = ctx.number(t["elevation"], f"{where}.elevation", lo=-89.9, hi=89.9)
        if "distance" in t:
            kw["distance"] = ctx.number(t["distance"], f"{where}.distance", lo=1e-6)
        if "start" in t:
            kw["start"] = ctx.number(t["start"], f"{where}.start")
        if "target" in t:
            kw["target"] = ctx.vector(t["target"], f"{where}.target")
        if "fov" in t:
            kw["fov"] = ctx.number(t["fov"], f"{where}.fov", lo=0.1, hi=179.0)
        return Turntable(_frames(ctx, t, where), name, **kw)
    if kind == "keyframes":
        keys = t.get("keys")
        if not isinstance(keys, list) or not keys:
            ctx.fail(f"{where}.keys", f"expected a list of keys (tables with position and target), got {show(keys)}")
        keys = [_view(ctx, k, f"{where}.keys[{i}]", _KEY_KEYS) for i, k in enumerate(keys)]
        if any("time" in k for k in keys):
            if not all("time" in k for k in keys):
                ctx.fail(f"{where}.keys", "give every key a time, or none (then they are 0, 1, 2, ...)")
            for i in range(1, len(keys)):
                if keys[i]["time"] <= keys[i - 1]["time"]:
                    ctx.fail(f"{where}.keys[{i}].time", f"{keys[i]['time']:g} must be after the previous key's {keys[i - 1]['time']:g}")
        interp = ctx.string(t["interpolation"], f"{where}.interpolation", ("smooth", "linear")) if "interpolation" in t else "smooth"
        return Keyframes(_frames(ctx, t, where), keys, name, interp)
    views = t.get("views")
    if not isinstance(views, list) or not views:
        ctx.fail(f"{where}.views", f"expected a list of views (tables with position and target), got {show(views)}")
    return Views([_view(ctx, v, f"{where}.views[{i}]", _VIEW_KEYS) for i, v in enumerate(views)], name)


def _radius(ctx: Validator, v, where: str) -> tuple:
    """One radius (a sphere) or [r0, r1] (a shell), each > 0."""
    vals = [v] if isinstance(v, (int, float)) and not isinstance(v, bool) else v
    if not isinstance(vals, list) or len(vals) not in (1, 2):
        ctx.fail(where, f"expected a radius or [r0, r1] (a shell), got {show(v)}")
    r = [ctx.number(x, where, lo=1e-9, hi=limits.MAX_COORDINATE) for x in vals]
    if len(r) == 2 and r[1] < r[0]:
        ctx.fail(where, f"[{r[0]:g}, {r[1]:g}]: the outer radius must not be below the inner one")
    return (r[0], r[-1])


def _elevation_range(ctx: Validator, v, where: str) -> tuple:
    if not isinstance(v, list) or len(v) != 2:
        ctx.fail(where, f"expected [lowest, highest] in degrees, got {show(v)}")
    lo, hi = (ctx.number(x, where, lo=-89.9, hi=89.9) for x in v)
    if hi < lo:
        ctx.fail(where, f"[{lo:g}, {hi:g}]: the highest must not be below the lowest")
    return (lo, hi)


def _settings_table(ctx: Validator, t, where: str) -> dict:
    if not isinstance(t, dict):
        ctx.fail(where, f"expected a table of settings, got {show(t)}")
    try:
        return user_layer(toml_input.flatten(t, source=f"{ctx.path}: {where}"), source=f"{ctx.path}: {where}")
    except SettingsError as exc:
        raise SettingsError(str(exc)) from None


def _animation_table(ctx: Validator, t, where: str) -> AnimationSpec:
    if not isinstance(t, dict):
        ctx.fail(where, f"expected a table (name, fps, start, end, loop), got {show(t)}")
    ctx.keys(t, _ANIMATION_KEYS, where)
    spec = AnimationSpec()
    if "name" in t:
        v = t["name"]
        if isinstance(v, int) and not isinstance(v, bool) and v >= 0:
            spec.name = str(v)
        else:
            spec.name = ctx.string(v, f"{where}.name")
    if "fps" in t:
        spec.fps = ctx.number(t["fps"], f"{where}.fps", lo=1e-3, hi=1000.0)
    if "start" in t:
        spec.start = ctx.number(t["start"], f"{where}.start")
    if "end" in t:
        spec.end = ctx.number(t["end"], f"{where}.end")
        if spec.end < spec.start:
            ctx.fail(f"{where}.end", f"{spec.end:g} s is before start ({spec.start:g} s)")
    if "loop" in t:
        spec.loop = ctx.boolean(t["loop"], f"{where}.loop")
    return spec


def load_job(path) -> Job:
    """A :class:`Job` from a job file (the format is in this module's docstring); one-line errors naming the key."""
    path = Path(path)
    ctx = Validator(path)
    data = toml_input.read(path, "job file")
    ctx.keys(data, _TOP_KEYS, "")
    job = Job(scenes=[], cameras=[], path=path)
    if "size" in data:
        w, h = ctx.vector(data["size"], "size", n=2, lo=1, hi=16384)
        if not (float(w).is_integer() and float(h).is_integer()):
            ctx.fail("size", f"expected whole pixels, got {show(data['size'])}")
        job.size = (int(w), int(h))
    if "format" in data:
        job.format = ctx.string(data["format"], "format", FORMATS)
    if "settings" in data:
        job.settings = _settings_table(ctx, data["settings"], "settings")
    scenes = data.get("scenes")
    if not isinstance(scenes, list) or not scenes:
        ctx.fail("scenes", f"expected [[scenes]] tables (builtin = \"cars\" or path = \"...\"), got {show(scenes)}")
    for i, t in enumerate(scenes):
        where = f"scenes[{i}]"
        ctx.keys(t, _SCENE_KEYS, where)
        if ("path" in t) == ("builtin" in t):
            ctx.fail(where, "needs either path = \"scene.toml or model\" or builtin = \"cars\"")
        if "builtin" in t:
            b = ctx.string(t["builtin"], f"{where}.builtin", BUILTIN_SCENES)
            entry = SceneEntry(b, f"builtin:{b}")
        else:
            p = ctx.file(t["path"], f"{where}.path")
            entry = SceneEntry(safe_name(p.stem), str(p))
        if "name" in t:
            entry.name = ctx.string(t["name"], f"{where}.name")
        job.scenes.append(entry)
    cams = data.get("cameras")
    if not isinstance(cams, list) or not cams:
        ctx.fail("cameras", f"expected [[cameras]] tables (type = turntable, keyframes or list), got {show(cams)}")
    job.cameras = [_camera_path(ctx, t, f"cameras[{i}]") for i, t in enumerate(cams)]
    if "variants" in data:
        vs = data["variants"]
        if not isinstance(vs, list) or not vs:
            ctx.fail("variants", f"expected [[variants]] tables (name, settings), got {show(vs)}")
        job.variants = []
        for i, t in enumerate(vs):
            ctx.keys(t, _VARIANT_KEYS, f"variants[{i}]")
            name = ctx.string(t["name"], f"variants[{i}].name") if "name" in t else f"v{i}"
            job.variants.append(Variant(name, _settings_table(ctx, t.get("settings", {}), f"variants[{i}].settings")))
    if "animation" in data:
        job.animation = _animation_table(ctx, data["animation"], "animation")
    if "outputs" in data:
        from .. import data as data_outputs  # noqa: PLC0415  (names only: no GPU)

        v = data["outputs"]
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            ctx.fail("outputs", f"expected a list of output names, got {show(v)}")
        try:
            job.outputs = data_outputs.parse_outputs(v, "outputs")
        except SettingsError as exc:
            ctx.fail("outputs", str(exc).split(": ", 1)[-1])
    if "layer" in data:
        job.layer = ctx.string(data["layer"], "layer", ("opaque", "first"))
    if "classes" in data:
        v = data["classes"]
        if not isinstance(v, list) or not v or not all(isinstance(x, str) and x for x in v) or len(set(v)) != len(v):
            ctx.fail("classes", f"expected a list of distinct class names (ids 1, 2, ...), got {show(v)}")
        job.classes = list(v)
    for key in ("layer", "classes"):
        if key in data and job.outputs is None:
            ctx.fail(key, "goes with outputs = [...] (render data)")
    _names(ctx, job.scenes, "scenes")
    _names(ctx, job.cameras, "cameras")
    _names(ctx, job.variants, "variants")
    return job
