"""The built-in "Cars" scene, procedural, and the defaults for a bare model.

Everything here is generated from code (deterministic), so the scene needs
no downloads and carries the project's licence.
"""

from __future__ import annotations

import math

import numpy as np

from . import primitives as P
from .camera import Camera
from .environment import procedural_sky
from .lights import Light
from .material import Material
from .mesh import merge
from .model import Model, SubMesh
from .scene import Scene, transform

SUN_DIRECTION = (-0.45, 0.55, -0.35)  # towards the sun


def default_environment(width: int = 512):
    return procedural_sky(width, sun_direction=SUN_DIRECTION)


def default_lights() -> list:
    s = np.asarray(SUN_DIRECTION, dtype=np.float64)
    return [Light("directional", color=(1.0, 0.95, 0.88), intensity=3.0, direction=tuple(-s / np.linalg.norm(s)), cast_shadows=True, name="sun")]


def scene_for_model(model: Model) -> Scene:
    """A bare model: framed automatically, lit by the default sky and sun."""
    sc = Scene(name=model.name)
    sc.add(model.name, model)
    sc.lights = default_lights()
    sc.environment = default_environment()
    sc.camera = sc.frame_camera()
    return sc


def _car(name: str, paint, neon) -> Model:
    body = P.box((1.9, 0.45, 4.2)).transformed(transform((0, 0.55, 0)))
    cabin = P.box((1.6, 0.45, 2.0)).transformed(transform((0, 1.0, -0.25)))
    wheels = [P.torus(0.3, 0.14, 32, 12).transformed(transform((x, 0.44, z), (0, 0, 90))) for x in (-0.95, 0.95) for z in (-1.35, 1.35)]
    strip = P.box((2.0, 0.06, 3.8)).transformed(transform((0, 0.26, 0)))
    subs = [SubMesh("body", merge([body, cabin]), 0), SubMesh("wheels", merge(wheels), 1), SubMesh("neon", strip, 2)]
    mats = [
        Material("paint", base_color=(*paint, 1.0), roughness=0.25, metallic=0.6),
        Material("rubber", base_color=(0.03, 0.03, 0.03, 1.0), roughness=0.9),
        Material("neon", base_color=(0.05, 0.05, 0.05, 1.0), emissive=neon, emissive_strength=6.0, roughness=0.5),
    ]
    return Model(name, subs, mats)


def _cone() -> Model:
    shell = P.cone(0.18, 0.7, 24, base=False, top_radius=0.02)
    foot = P.box((0.45, 0.04, 0.45)).transformed(transform((0, 0.02, 0)))
    return Model("cone", [SubMesh("shell", shell, 0), SubMesh("foot", foot, 1)],
                 [Material("orange", base_color=(0.9, 0.28, 0.03, 1.0), roughness=0.45), Material("black", base_color=(0.04, 0.04, 0.04, 1.0), roughness=0.8)])


def cars_scene(cone_count: int = 320) -> Scene:
    """Four cars under a sky, with neon underglow, street lights and instanced cones."""
    sc = Scene(name="cars")
    ground = Model.single("ground", P.plane((120, 120), (8, 8), (30, 30)), Material("asphalt", base_color=(0.12, 0.12, 0.13, 1.0), roughness=0.85))
    sc.add("ground", ground, cast_shadows=False)
    paints = [((0.55, 0.02, 0.02), (1.0, 0.1, 0.05)), ((0.02, 0.1, 0.6), (0.1, 0.5, 1.0)), ((0.6, 0.4, 0.02), (1.0, 0.6, 0.1)), ((0.05, 0.45, 0.12), (0.2, 1.0, 0.3))]
    for i, (paint, neon) in enumerate(paints):
        x = (i - 1.5) * 3.2
        sc.add(f"car{i}", _car(f"car{i}", paint, neon), transform((x, 0, 0), (0, 8 * (i - 1.5), 0)))
    rng = np.random.default_rng(7)
    mats = []
    for k in range(cone_count):
        ring = 9 + (k % 4) * 2.2
        a = 2 * math.pi * k / cone_count * 4 + rng.uniform(-0.02, 0.02)
        mats.append(transform((ring * math.cos(a), 0, ring * math.sin(a) * 0.8), (0, rng.uniform(0, 360), 0)))
    sc.add("cones", _cone(), np.array(mats))
    sc.lights = default_lights()
    for i in range(8):
        a = 2 * math.pi * i / 8
        sc.lights.append(Light("point", color=(1.0, 0.75, 0.45), intensity=18.0, position=(7.5 * math.cos(a), 3.0, 6.0 * math.sin(a)), range=9.0))
    sc.lights.append(Light("spot", color=(0.7, 0.85, 1.0), intensity=120.0, position=(0, 8, 7), direction=(0, -1, -0.9), range=22.0, inner_angle=18, outer_angle=28))
    sc.environment = default_environment()
    sc.camera = Camera(position=(9.0, 4.2, 11.0), target=(0.0, 0.6, 0.0), fov_y=45.0, near=0.1, far=300.0)
    return sc
