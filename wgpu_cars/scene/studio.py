"""The model-viewer default: a bare model (a model file with no scene file) in a neutral photo studio.

A model file on its own is shown the way Blender's material preview or the
three.js editor would show it, not under the Cars scene's golden-hour sky:

* :func:`studio_environment`: an HDR equirectangular room, generated in numpy
  (deterministic; no downloads, no randomness): a neutral grey cyclorama
  brightening towards the ceiling, a floor whose radiance is what a grey
  floor of albedo :data:`FLOOR_ALBEDO` reflects of the room's light and the key
  light (on average over the lower hemisphere; brighter straight down, under
  the lights, than towards the horizon), so metals reflect a lit floor, not a
  black one; and four softboxes: a large key box
  above-left of the default camera, a fill strip on the right, a rim strip
  behind and a dim overhead panel. Each softbox is a rectangle in a plane
  facing the centre (a gnomonic rectangle in angle), with a soft falloff at
  its edges.
* :func:`key_light`: a shadow-casting directional light from the key
  softbox's direction, so the model casts a shadow and has a clear main light
  direction.
* :func:`scene_for_model`: the model, framed tightly as model viewers do (80%
  of the frame, from a three-quarter view, flat boards nearly square on:
  :mod:`wgpu_cars.scene.framing`), or seen through the file's own camera when a
  glTF has one, lit by the studio environment and the key light; a glTF's own
  lights replace the key light.

The Cars scene keeps its own sky (:mod:`wgpu_cars.scene.builtin`); scene files
get the procedural sky unless they name an environment.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from . import framing
from .builtin import sky_ambient
from .environment import Environment, equirect_directions
from .lights import Light
from .model import Model
from .scene import Scene

FLOOR_ALBEDO = 0.25  # the studio floor: a darker grey than the walls, so the model stands out
KEY_DIRECTION = (-0.42, 0.72, 0.55)  # towards the key softbox: above, left of and in front of the framed view
KEY_INTENSITY = 2.2  # irradiance of the key light on a surface facing it
KEY_COLOR = (1.0, 0.97, 0.93)

# softboxes: (direction towards the centre, half width, half height in degrees, radiance, "up" hint)
SOFTBOXES = (
    (KEY_DIRECTION, 20.0, 14.0, 5.0, (0.0, 1.0, 0.0)),  # key: a large box
    ((0.92, 0.28, 0.27), 7.0, 26.0, 2.6, (0.0, 1.0, 0.0)),  # fill: a tall strip on the right
    ((-0.25, 0.35, -0.90), 9.0, 28.0, 3.2, (0.0, 1.0, 0.0)),  # rim: a strip behind the model
    ((0.0, 1.0, 0.0), 28.0, 28.0, 1.2, (0.0, 0.0, 1.0)),  # overhead: a dim panel
)


def _unit(v) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    return a / np.linalg.norm(a)


def _smoothstep(e0: float, e1: float, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _softbox(d: np.ndarray, center, half_w: float, half_h: float, up_hint, soft: float = 0.15) -> np.ndarray:
    """Coverage in [0, 1] of a rectangular softbox seen along directions ``d`` (H,W,3)."""
    c = _unit(center)
    right = np.cross(_unit(up_hint), c)
    right = right / np.linalg.norm(right)
    up = np.cross(c, right)
    facing = d @ c
    ok = facing > 1e-3
    f = np.where(ok, facing, 1.0)
    x = np.abs((d @ right) / f) / math.tan(math.radians(half_w))
    y = np.abs((d @ up) / f) / math.tan(math.radians(half_h))
    cover = (1.0 - _smoothstep(1.0 - soft, 1.0, x)) * (1.0 - _smoothstep(1.0 - soft, 1.0, y))
    return np.where(ok, cover, 0.0)


@functools.lru_cache(maxsize=4)
def studio_environment(width: int = 512) -> Environment:
    """The studio room as an equirectangular HDR image, ``width`` x ``width / 2`` (cached per width)."""
    width = int(width)
    if width < 16 or width % 2:
        raise ValueError(f"studio environment: width must be even and at least 16, got {width}")
    h = width // 2
    d = equirect_directions(h, width)
    y = d[..., 1]
    # the cyclorama: 0.22 at the horizon to 0.40 at the ceiling, neutral
    wall = 0.22 + 0.18 * np.clip(y, 0.0, 1.0) ** 0.7
    img = np.repeat(wall[..., None], 3, axis=2)
    for center, hw, hh, radiance, up in SOFTBOXES:
        img = img + _softbox(d, center, hw, hh, up)[..., None] * radiance
    # the floor reflects what reaches it: the upper hemisphere's irradiance plus the key light's
    theta = (np.arange(h) + 0.5) / h * math.pi
    d_omega = (math.pi / h) * (2 * math.pi / width) * np.sin(theta)[:, None]
    upper = np.clip(y, 0.0, None) * d_omega
    e_room = (img * upper[..., None]).reshape(-1, 3).sum(axis=0)
    e_key = KEY_INTENSITY * _unit(KEY_DIRECTION)[1] * np.asarray(KEY_COLOR)
    floor = FLOOR_ALBEDO * (e_room + e_key) / math.pi
    # brighter under the lights than far away: 0.45 at the horizon to 1.55 straight down, a cosine-weighted mean of 1
    pool = (0.45 + 1.1 * np.clip(-y, 0.0, 1.0) ** 2)[..., None]
    below = _smoothstep(0.0, 0.04, -y)[..., None]  # a soft horizon line instead of a seam
    img = img * (1.0 - below) + floor * pool * below
    return Environment("equirect", f"studio(w={width})", image=img.astype(np.float32))


def key_light() -> Light:
    """The studio's key: a directional light from the key softbox, casting shadows."""
    return Light("directional", color=KEY_COLOR, intensity=KEY_INTENSITY, direction=tuple(-_unit(KEY_DIRECTION)),
                 cast_shadows=True, name="studio_key")


def scene_for_model(model: Model) -> Scene:
    """A bare model in the studio: framed (or the file's first camera), the studio environment, the key light.

    A model that brings lights (glTF KHR_lights_punctual) is lit by them
    instead of the key light; the environment stays.
    """
    sc = Scene(name=model.name)
    sc.add(model.name, model)
    sc.lights = list(model.lights) if model.lights else [key_light()]
    sc.environment = studio_environment()
    sc.ambient = sky_ambient(sc.environment)
    names = list(getattr(model, "camera_names", []))
    names += [f"camera{i}" for i in range(len(names), len(model.cameras))]
    sc.cameras = dict(zip(names, model.cameras))
    if model.cameras:
        sc.camera = model.cameras[0]
    else:
        sc.camera = framing.frame_scene(sc)  # for 16:9; a command refits it for its output (framing.reframe)
        sc.auto_camera = True
    return sc
