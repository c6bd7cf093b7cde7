"""The scene: pure data (numpy + pyglm), no wgpu.

A :class:`Scene` holds objects (a model plus one or more instance transforms),
lights, a camera, an optional environment and render-setting overrides.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..checks import Checked, instance, number
from ..errors import AssetError
from ..limits import MAX_COORDINATE
from .animation import pose_scene, scene_animations
from .camera import Camera
from .environment import Environment
from .lights import Light
from .model import Model, check_class


def transform(position=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0), scale=1.0) -> np.ndarray:
    """4x4 from translation, XYZ Euler angles in degrees (applied X, then Y, then Z) and scale."""
    rx, ry, rz = (math.radians(a) for a in rotation)
    cx, sx, cy, sy, cz, sz = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry), math.cos(rz), math.sin(rz)
    RX = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    RY = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    RZ = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    s = np.broadcast_to(np.asarray(scale, dtype=np.float64), (3,))
    m = np.eye(4)
    m[:3, :3] = RZ @ RY @ RX @ np.diag(s)
    m[:3, 3] = position
    return m


@dataclass
class SceneObject:
    # batch fingerprints (app/jobs.py) leave these out while None (not a field: no annotation)
    DIGEST_OPTIONAL = ("deform", "semantic_class")

    name: str
    model: Model
    transforms: np.ndarray  # (K,4,4) float64; K > 1 means an instanced batch
    cast_shadows: bool = True
    version: int = 0  # bump when transforms change, so shadow caches see it
    deform: object = None  # animation.Deform of a posed skinned or morphed part (Scene.at); None: drawn as it is
    semantic_class: str | None = None  # its class for the ``semantic`` output (a scene file's ``class``); a sub-mesh's own wins

    def __post_init__(self):
        instance(self.name, str, "SceneObject", "name", "a string", AssetError)
        instance(self.model, Model, "SceneObject", "model", "a Model", AssetError)
        check_class(self.semantic_class, f"object {self.name!r}")
        if not isinstance(self.cast_shadows, (bool, np.bool_)):
            raise AssetError(f"object {self.name!r}: cast_shadows must be true or false, got {self.cast_shadows!r}")
        self.transforms = self._checked(self.transforms)
        object.__setattr__(self, "_ready", True)

    def __setattr__(self, name, value):
        """``obj.transforms = t`` is checked like the constructor's and counts as a change (``version``), as
        :meth:`set_transforms`; ``obj.model = m`` must be a Model."""
        if self.__dict__.get("_ready"):
            if name == "transforms":
                value = self._checked(value)
                object.__setattr__(self, "version", self.version + 1)
            elif name == "model":
                instance(value, Model, "SceneObject", "model", "a Model", AssetError)
            elif name == "semantic_class":
                check_class(value, f"object {self.name!r}")
        object.__setattr__(self, name, value)

    def _checked(self, transforms) -> np.ndarray:
        """(K,4,4) float64, finite, and placing the model within +-MAX_COORDINATE (checked after the product)."""
        try:
            t = np.asarray(transforms, dtype=np.float64)
        except (TypeError, ValueError):
            raise AssetError(f"object {self.name!r}: transforms must be numbers") from None
        if t.shape == (4, 4):
            t = t[None]
        if t.ndim != 3 or t.shape[1:] != (4, 4):
            raise AssetError(f"object {self.name!r}: transforms must be (K,4,4), got {t.shape}")
        if not np.all(np.isfinite(t)):
            raise AssetError(f"object {self.name!r}: transforms contain NaN or Inf")
        if isinstance(self.model, Model) and len(t):
            with np.errstate(over="ignore", invalid="ignore"):
                lo, hi = _world_aabbs(self.model.aabb, t)
                reach = max(float(np.abs(lo).max()), float(np.abs(hi).max()))
            if not reach <= MAX_COORDINATE:  # also NaN
                i = int(np.argmax(~(np.maximum(np.abs(lo), np.abs(hi)) <= MAX_COORDINATE).all(axis=1)))
                raise AssetError(f"object {self.name!r}: instance {i} places the model at {reach:.3g}, beyond +-{MAX_COORDINATE:g} "
                                 f"(position, scale and the model's size multiply; float32 on the GPU needs less)")
        return np.ascontiguousarray(t)

    @classmethod
    def trusted(cls, name: str, model: Model, transforms: np.ndarray, cast_shadows: bool = True,
                semantic_class: str | None = None) -> SceneObject:
        """An object whose (K,4,4) float64 transforms the caller has already checked (finite, placing the model within
        +-MAX_COORDINATE): Scene.at makes one per moving part every frame, checked all at once."""
        o = cls.__new__(cls)
        o.__dict__.update(name=name, model=model, transforms=transforms, cast_shadows=cast_shadows, version=0, deform=None,
                          semantic_class=semantic_class)
        return o

    @property
    def instanced(self) -> bool:
        return len(self.transforms) > 1

    def set_transforms(self, transforms) -> None:
        try:
            t = np.asarray(transforms, dtype=np.float64).reshape(-1, 4, 4)
        except (TypeError, ValueError):
            raise AssetError(f"object {self.name!r}: transforms must be (K,4,4) numbers, got {np.shape(transforms)}") from None
        self.transforms = t  # checked, and the version bumped, by __setattr__

    @property
    def local_aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """The box its instance transforms place: the model's, or a deformed part's posed box (``deform.aabb``)."""
        d = self.deform
        return d.aabb if d is not None and d.aabb is not None else self.model.aabb

    def world_aabbs(self) -> tuple[np.ndarray, np.ndarray]:
        """(K,3) min and max of each instance's transformed box (:attr:`local_aabb`)."""
        return _world_aabbs(self.local_aabb, self.transforms)


def _world_aabbs(aabb, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = aabb
    c = (lo + hi) * 0.5
    e = (hi - lo) * 0.5
    centers = m[:, :3, :3] @ c + m[:, :3, 3]
    ext = np.abs(m[:, :3, :3]) @ e
    return centers - ext, centers + ext


@dataclass
class Scene(Checked):
    """What a frame shows. Its fields are checked when it is made and when one is set (:mod:`wgpu_cars.checks`);
    the lists (``objects``, ``lights``) are checked again, cheaply, by every render (:meth:`validate`)."""

    name: str = "scene"
    objects: list = field(default_factory=list)
    lights: list = field(default_factory=list)
    camera: Camera | None = None
    environment: Environment | None = None
    settings: dict = field(default_factory=dict)  # dotted-key overrides, e.g. {"ssao.samples": 32}
    ambient: tuple = (0.03, 0.03, 0.03)  # constant ambient radiance when there is no environment
    background: tuple = (0.02, 0.02, 0.025)  # radiance behind everything when there is no environment
    files: list = field(default_factory=list)  # the scene file itself, when loaded from one
    cameras: dict = field(default_factory=dict)  # name -> Camera: the file's own cameras (glTF cameras, [cameras.NAME] tables)
    auto_camera: bool = False  # camera framed automatically (a bare model): commands refit it for their aspect ratio

    def __post_init__(self):
        instance(self.name, str, "Scene", "name", "a string", AssetError)
        for key in ("objects", "lights", "files"):
            instance(getattr(self, key), list, "Scene", key, "a list", AssetError)
        instance(self.camera, Camera, "Scene", "camera", "a Camera or None", AssetError, none=True)
        instance(self.environment, Environment, "Scene", "environment", "an Environment or None", AssetError, none=True)
        instance(self.settings, dict, "Scene", "settings", "a dict of setting -> value", AssetError)
        for key in ("ambient", "background"):
            v = getattr(self, key)
            if not (isinstance(v, (tuple, list, np.ndarray)) and len(v) == 3):
                raise AssetError(f"Scene({key}={v!r}): expected 3 numbers (linear RGB radiance)")
            rgb = tuple(number(x, f"Scene {key}", AssetError) for x in v)
            if min(rgb) < 0:
                raise AssetError(f"Scene({key}={v!r}): radiance must be >= 0")
            setattr(self, key, rgb)
        self.validate()
        self._checked_ready()

    def input_files(self) -> list:
        """Every file this scene was read from: the scene file, models, MTL libraries, textures, environment images.

        Outputs are checked against these (:mod:`wgpu_cars.output`) so a render never overwrites its own inputs.
        Loaders fill ``files`` on the scene, its models and its environment; a model or environment made by another
        loader counts its ``source`` when that names a file.
        """
        out: dict = {}

        def add(p):
            if p:
                path = Path(p)
                out.setdefault(str(path), path)

        for p in self.files:
            add(p)
        for o in self.objects:
            for p in o.model.files:
                add(p)
            if not o.model.files and o.model.source and Path(o.model.source).is_file():
                add(o.model.source)
        env = self.environment
        if env is not None:
            for p in env.files:
                add(p)
            if not env.files and env.kind == "equirect" and Path(env.source).is_file():
                add(env.source)
        return list(out.values())

    def add(self, name: str, model: Model, transforms=None, cast_shadows: bool = True, semantic_class: str | None = None) -> SceneObject:
        """``semantic_class``: the object's class for the ``semantic`` output (docs/data.md)."""
        instance(name, str, "Scene.add", "name", "a string", AssetError)
        instance(model, Model, "Scene.add", "model", "a Model (Model.single(name, mesh, material), or load_model(path))", AssetError)
        if transforms is None:
            transforms = np.eye(4)
        obj = SceneObject(name, model, transforms, cast_shadows, semantic_class=semantic_class)
        self.objects.append(obj)
        return obj

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        los, his = [], []
        for o in self.objects:
            lo, hi = o.world_aabbs()
            los.append(lo.min(axis=0))
            his.append(hi.max(axis=0))
        if not los:
            return np.zeros(3), np.zeros(3)
        return np.min(los, axis=0), np.max(his, axis=0)

    def frame_camera(self, fov_y: float = 40.0, direction=(0.55, 0.38, 0.75)) -> Camera:
        """A camera that frames the whole scene from ``direction``."""
        lo, hi = self.bounds()
        center = (lo + hi) * 0.5
        radius = max(float(np.linalg.norm(hi - lo)) * 0.5, 1e-3)
        d = np.asarray(direction, dtype=np.float64)
        d /= np.linalg.norm(d)
        dist = radius / math.sin(math.radians(fov_y) * 0.5) * 1.05
        near = max(dist - radius * 1.5, dist * 1e-3, 1e-4)
        return Camera(position=tuple(center + d * dist), target=tuple(center), fov_y=fov_y, near=near, far=dist + radius * 3.0)

    def at(self, time: float, animation=None, loop: bool = False) -> Scene:
        """This scene posed at ``time`` seconds (a new Scene; this one is not changed): see
        :func:`wgpu_cars.scene.animation.pose_scene`. ``animation``: a name or index (default: each model's
        first); ``loop``: wrap time around the animation's duration instead of holding its last pose."""
        return pose_scene(self, time, animation, loop)

    @property
    def animations(self) -> list:
        """[(name, duration in seconds)] of the animations of the scene's models (glTF), each name once."""
        return scene_animations(self)

    @property
    def warnings(self) -> list:
        """Every unsupported feature the scene's model files reported, once each (``--stats`` lists them)."""
        out: dict = {}
        for o in self.objects:
            for w in getattr(o.model, "warnings", ()):
                out.setdefault(w, None)
        return list(out)

    @property
    def shadow_lights(self) -> list:
        return [l for l in self.lights if l.cast_shadows]

    def validate(self) -> None:
        """Cheap type checks of what the lists hold (every render calls it: they are plain lists, open to anything)."""
        for i, o in enumerate(self.objects):
            if not isinstance(o, SceneObject):
                raise AssetError(f"scene {self.name!r}: objects[{i}] is a {type(o).__name__}, not a SceneObject (use Scene.add)")
            if not isinstance(o.model, Model):
                raise AssetError(f"object {o.name!r} has no model")
        for i, l in enumerate(self.lights):
            if not isinstance(l, Light):
                raise AssetError(f"scene {self.name!r}: lights[{i}] is a {type(l).__name__}, not a Light")
        if self.camera is not None and not isinstance(self.camera, Camera):
            raise AssetError(f"scene {self.name!r}: camera is a {type(self.camera).__name__}, not a Camera")
        if self.environment is not None and not isinstance(self.environment, Environment):
            raise AssetError(f"scene {self.name!r}: environment is a {type(self.environment).__name__}, not an Environment")
