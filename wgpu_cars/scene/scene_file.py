"""Scene files (TOML) and bare models.

``load_scene(path)`` takes a model file (``.obj``, ``.gltf``, ...: framed
automatically in the model-viewer studio, see :func:`wgpu_cars.scene.studio.scene_for_model`)
or a ``.toml`` scene file. A glTF model's lights join the scene's lights,
placed with the model (not for instanced entries: a warning). A scene file; every table and
key is optional, and the example is valid TOML as it stands::

    name = "showroom"                 # default: the file name without .toml
    ambient = [0.03, 0.03, 0.03]      # constant ambient radiance, standing in for the sky's diffuse
                                      # light where there is no IBL; default: from the sky (or 0.03)
    background = [0.02, 0.02, 0.025]  # radiance behind everything when there is no environment

    [camera]                  # absent: framed on the scene's bounds (Scene.frame_camera)
    position = [6, 3, 8]      # absent: framed, looking at `target`
    target = [0, 0.5, 0]      # absent: the centre of the scene's bounds
    up = [0, 1, 0]
    fov = 45                  # vertical field of view, degrees
    near = 0.1
    far = 300

    [cameras.side]            # more cameras, by name: `--camera side` (the keys of [camera])
    position = [8, 1.5, 0]
    target = [0, 0.5, 0]

    [environment]             # absent: the default procedural sky
    hdr = "studio.hdr"        # an equirectangular image (2:1; .hdr or .exr, or an sRGB .png/.jpg)
    # or: cubemap = ["px.png", "nx.png", "py.png", "ny.png", "pz.png", "nz.png"]
    #     (right, left, top, bottom, front, back = +X, -X, +Y, -Y, +Z, -Z)
    # or: sky = "procedural", with optional sun_direction = [x, y, z] (towards the sun),
    #     sun_radiance = 600, turbidity = 1, width = 512 (the equirect width, even)
    # or: none = true         # no environment: no sky, no image-based lighting;
    #                         # `environment = false` at the top level says the same

    [[lights]]                # absent: the default sun; `lights = []` means no lights at all
    type = "spot"             # directional | point | spot (required)
    color = [1, 0.9, 0.8]     # linear RGB
    intensity = 80            # directional: irradiance; point/spot: intensity / d^2
    position = [0, 6, 4]      # point, spot
    direction = [0, -1, -0.6] # directional, spot: where the light travels
    range = 20                # point, spot: the light reaches exactly 0 here
    inner_angle = 15          # spot: half angles in degrees
    outer_angle = 25
    cast_shadows = false
    name = "key"

    [[models]]
    path = "car.obj"          # relative to this file; each file is loaded once however often it is used
    name = "car"              # default: the file stem or the builtin name
    position = [0, 0, 0]
    rotation = [0, 90, 0]     # degrees, applied X, then Y, then Z
    scale = 1.0               # a number, or [x, y, z] (not 0)
    cast_shadows = true
    class = "car"             # its semantic class (the `semantic` output, docs/data.md); a glTF node's extras.class wins
    # instancing, one of: a list, [models.scatter] or [models.grid] (below)
    instances = [[0, 0, 0], [2, 0, 0, 45, 1.5]]  # [x, y, z] or [x, y, z, yaw_degrees, scale]

    [[models]]
    builtin = "traffic_cone"  # cube, sphere, plane, cone, cylinder, torus, capsule, traffic_cone, lamp_post
    segments = 16             # sphere, cone, cylinder, torus, capsule, traffic_cone: tessellation
    [models.scatter]          # uniform random positions in a box, random yaw; deterministic for a seed
    count = 10000
    center = [0, 0, 0]
    size = [100, 0, 100]      # box extents; 0 on an axis keeps it flat
    seed = 1
    yaw = true                # true: uniform in [0, 360); false: 0; or [min, max] degrees
    scale = 1.0               # a number, or [min, max] for a uniform random scale

    [[models]]
    builtin = "sphere"
    [models.material]         # builtin primitives only; linear colours
    name = "red"
    base_color = [0.8, 0.1, 0.1]   # RGB or RGBA, in [0, 1]
    roughness = 0.3
    metallic = 0.0
    emissive = [0, 0, 0]
    emissive_strength = 1.0
    [models.grid]             # a regular grid centred on `center`
    count = [10, 10]          # [nx, nz] or [nx, ny, nz]
    spacing = 2.0             # a number or [dx, dy, dz]
    center = [0, 0.5, 0]

    [settings]                # render settings: nested tables or dotted keys (see `wgpu-cars info`)
    tonemap.operator = "agx"
    "lighting.ambient" = 0.5

Built-in primitives fit a unit cube: ``cube`` 1 x 1 x 1; ``sphere`` and
``cylinder`` of diameter 1 (height 1) centred on the origin; ``plane`` 1 x 1
in XZ facing +Y; ``cone`` of base diameter 1 standing on y = 0, apex at
y = 1; ``torus`` of outer diameter 1 lying in XZ; ``capsule`` 1 high.
``traffic_cone`` (70 cm, about 50 triangles: made for batches of 10,000) and
``lamp_post`` are the Cars scene's props, with their own materials.

An instanced entry places each copy as ``T(position) . T(p_i) . Ry(yaw_i) .
S(s_i) . R(rotation) . S(scale)``: ``position`` moves the whole batch,
``rotation`` and ``scale`` orient and size every copy.

Errors name the file and the key path, counting entries from 0, e.g.
``scene.toml: models[2].scale: expected a number or 3 numbers, got "big"``.
Unknown keys are errors that list the valid ones. The file is read by
:func:`wgpu_cars.toml_input.read` (a UTF-8 byte-order mark is skipped; TOML
syntax errors keep tomllib's line and column; nesting is capped). Errors from an OBJ or an image keep their own
``file:line`` after the key path.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .. import limits, toml_input, userpath
from ..errors import AssetError, warn
from ..limits import MAX_COORDINATE
from ..settings import RenderSettings, SettingsError
from ..toml_input import InputError as _SceneError
from ..toml_input import Validator as _Ctx
from ..toml_input import show as _show
from . import builtin
from . import primitives as P
from .builtin import SUN_DIRECTION, default_environment, default_lights, sky_ambient
from .camera import Camera
from .environment import Environment, procedural_sky
from .formats import TRIMESH_SUFFIXES, gltf_files, load_with_trimesh
from .gltf import load_gltf
from .lights import Light
from .material import Material
from .model import MAX_CLASS_NAME, Model
from .obj import load_obj
from .scene import Scene, transform
from .studio import scene_for_model  # the model-viewer default: a neutral studio and a key light

MODEL_SUFFIXES = (".obj", ".glb", ".gltf", ".ply", ".stl", ".off")

_TOP_KEYS = ("name", "camera", "cameras", "environment", "ambient", "background", "lights", "models", "settings")
_CAMERA_KEYS = ("position", "target", "up", "fov", "near", "far")
_LIGHT_KEYS = {
    "directional": ("type", "color", "intensity", "direction", "cast_shadows", "name"),
    "point": ("type", "color", "intensity", "position", "range", "cast_shadows", "name"),
    "spot": ("type", "color", "intensity", "position", "direction", "range", "inner_angle", "outer_angle", "cast_shadows", "name"),
}
_MODEL_KEYS = ("path", "builtin", "name", "position", "rotation", "scale", "cast_shadows", "material", "segments",
               "instances", "scatter", "grid", "class")
_MATERIAL_KEYS = ("name", "base_color", "roughness", "metallic", "emissive", "emissive_strength")
_SCATTER_KEYS = ("count", "center", "size", "seed", "yaw", "scale")
_GRID_KEYS = ("count", "spacing", "center")
_ENV_SOURCES = ("hdr", "cubemap", "sky", "none")
_SKY_KEYS = ("sun_direction", "sun_radiance", "turbidity", "width")
BUILTINS = ("cube", "sphere", "plane", "cone", "cylinder", "torus", "capsule", "traffic_cone", "lamp_post")
_SEGMENTED = ("sphere", "cone", "cylinder", "torus", "capsule", "traffic_cone")
_OWN_MATERIALS = ("traffic_cone", "lamp_post")


# -- sections -------------------------------------------------------------------

def _cameras(ctx: _Ctx, data: dict, scene) -> dict:
    """``[cameras.NAME]`` tables: named cameras (``--camera NAME``), each with the keys of ``[camera]``."""
    t = data.get("cameras", {})
    if not isinstance(t, dict):
        ctx.fail("cameras", f"expected tables [cameras.NAME], got {_show(t)}")
    return {name: _camera(ctx, v, scene, f"cameras.{name}") for name, v in t.items()}


def _camera(ctx: _Ctx, t, scene, where: str = "camera"):
    if t is None:
        return scene.frame_camera()
    ctx.keys(t, _CAMERA_KEYS, where)
    fov = ctx.number(t["fov"], f"{where}.fov", 0.1, 179.0) if "fov" in t else 40.0
    framed = scene.frame_camera(fov_y=fov)
    lo, hi = scene.bounds()
    center = (lo + hi) * 0.5
    radius = max(float(np.linalg.norm(hi - lo)) * 0.5, 1e-3)
    position = ctx.vector(t["position"], f"{where}.position") if "position" in t else framed.position
    target = ctx.vector(t["target"], f"{where}.target") if "target" in t else tuple(center)
    up = ctx.vector(t["up"], f"{where}.up") if "up" in t else (0.0, 1.0, 0.0)
    if np.linalg.norm(np.subtract(target, position)) < 1e-9:
        ctx.fail(where, "position and target are the same point")
    if np.linalg.norm(up) < 1e-12:
        ctx.fail(f"{where}.up", "must not be the zero vector")
    if "position" in t:
        dist = float(np.linalg.norm(np.subtract(position, center)))
        near, far = 0.1, max(500.0, 2.0 * (dist + radius))
    else:
        near, far = framed.near, framed.far
    near = ctx.number(t["near"], f"{where}.near", lo=0.0) if "near" in t else near
    far = ctx.number(t["far"], f"{where}.far", lo=0.0) if "far" in t else far
    if not 0.0 < near < far:
        ctx.fail(where, f"needs 0 < near < far, got near = {near}, far = {far}")
    try:
        return Camera(position=position, target=target, up=up, fov_y=fov, near=near, far=far)
    except AssetError as exc:  # the framed defaults can still fail for a scene at the edge of the range
        ctx.fail(where, str(exc))


def _environment(ctx: _Ctx, data: dict):
    if "environment" not in data:
        return default_environment()
    t = data["environment"]
    if isinstance(t, bool):
        return default_environment() if t else None
    if not isinstance(t, dict):
        ctx.fail("environment", f"expected a table or true/false, got {_show(t)}")
    ctx.keys(t, _ENV_SOURCES + _SKY_KEYS, "environment")
    sources = [k for k in _ENV_SOURCES if k in t]
    if len(sources) > 1:
        ctx.fail("environment", f"give one of {', '.join(_ENV_SOURCES)}, not {' and '.join(sources)}")
    src = sources[0] if sources else "sky"
    extra = [k for k in _SKY_KEYS if k in t]
    if extra and src != "sky":
        ctx.fail(f"environment.{extra[0]}", f"only applies to sky = \"procedural\", not to {src}")
    try:
        if src == "none":
            if ctx.boolean(t["none"], "environment.none"):
                return None
            return default_environment() if not extra else _sky(ctx, t)
        if src == "hdr":
            return Environment.from_file(ctx.file(t["hdr"], "environment.hdr"))
        if src == "cubemap":
            faces = t["cubemap"]
            if not (isinstance(faces, list) and len(faces) == 6):
                ctx.fail("environment.cubemap", f"expected 6 file names (right, left, top, bottom, front, back), got {_show(faces)}")
            return Environment.from_faces([ctx.file(f, f"environment.cubemap[{i}]") for i, f in enumerate(faces)])
        return _sky(ctx, t)
    except _SceneError:
        raise
    except AssetError as exc:  # from the image reader: keep its own file name after the key path
        ctx.fail(f"environment.{src}", str(exc))


def _sky(ctx: _Ctx, t: dict):
    if "sky" in t:
        ctx.string(t["sky"], "environment.sky", choices=("procedural",))
    kw = {}
    kw["sun_direction"] = ctx.vector(t["sun_direction"], "environment.sun_direction") if "sun_direction" in t else SUN_DIRECTION
    if np.linalg.norm(kw["sun_direction"]) < 1e-9:
        ctx.fail("environment.sun_direction", "must not be the zero vector")
    if "sun_radiance" in t:
        kw["sun_radiance"] = ctx.number(t["sun_radiance"], "environment.sun_radiance", 0.0, 1e6)
    if "turbidity" in t:
        kw["turbidity"] = ctx.number(t["turbidity"], "environment.turbidity", 0.0, 100.0)
    width = ctx.number(t["width"], "environment.width", 16, 8192, integer=True) if "width" in t else 512
    if width % 2:
        ctx.fail("environment.width", f"must be even (the image is width x width/2), got {width}")
    return procedural_sky(width, **kw)


def _lights(ctx: _Ctx, data: dict):
    if "lights" not in data:
        return default_lights()
    items = data["lights"]
    if not isinstance(items, list):
        ctx.fail("lights", f"expected an array of tables ([[lights]]), got {_show(items)}")
    out = []
    for i, t in enumerate(items):
        where = f"lights[{i}]"
        if not isinstance(t, dict):
            ctx.fail(where, f"expected a table, got {_show(t)}")
        if "type" not in t:
            ctx.fail(where, f"needs a type: one of {', '.join(_LIGHT_KEYS)}")
        kind = ctx.string(t["type"], f"{where}.type", choices=tuple(_LIGHT_KEYS))
        ctx.keys(t, _LIGHT_KEYS[kind], where)
        kw = {"kind": kind}
        for key in ("color", "position", "direction"):
            if key in t:
                kw[key] = ctx.vector(t[key], f"{where}.{key}", lo=0.0 if key == "color" else None)
        if "direction" in kw and np.linalg.norm(kw["direction"]) < 1e-12:
            ctx.fail(f"{where}.direction", "must not be the zero vector")
        if "intensity" in t:
            kw["intensity"] = ctx.number(t["intensity"], f"{where}.intensity", lo=0.0)
        if "range" in t:
            kw["range"] = ctx.number(t["range"], f"{where}.range", lo=1e-6)
        for key in ("inner_angle", "outer_angle"):
            if key in t:
                kw[key] = ctx.number(t[key], f"{where}.{key}", 0.0, 89.0)
        if "cast_shadows" in t:
            kw["cast_shadows"] = ctx.boolean(t["cast_shadows"], f"{where}.cast_shadows")
        kw["name"] = ctx.string(t["name"], f"{where}.name") if "name" in t else f"{kind}{i}"
        try:
            out.append(Light(**kw))
        except ValueError as exc:
            ctx.fail(where, str(exc))
    return out


def _primitive(ctx: _Ctx, t: dict, where: str):
    name = t["builtin"]
    if "segments" in t and name not in _SEGMENTED:
        ctx.fail(f"{where}.segments", f"only applies to builtin {', '.join(_SEGMENTED)}, not {name}")
    seg = ctx.number(t["segments"], f"{where}.segments", 3, 512, integer=True) if "segments" in t else None
    if name in _OWN_MATERIALS:
        if "material" in t:
            ctx.fail(f"{where}.material", f"{name} has its own materials; a material table only applies to simple primitives")
        return builtin.cone_model(seg or 16) if name == "traffic_cone" else builtin.lamp_post_model()
    mesh = {
        "cube": lambda: P.box((1.0, 1.0, 1.0)),
        "sphere": lambda: P.sphere(0.5, seg or 48, max(3, (seg or 48) // 2)),
        "plane": lambda: P.plane((1.0, 1.0)),
        "cone": lambda: P.cone(0.5, 1.0, seg or 24),
        "cylinder": lambda: P.cylinder(0.5, 1.0, seg or 32),
        "torus": lambda: P.torus(0.35, 0.15, seg or 48, max(3, (seg or 48) // 3)),
        "capsule": lambda: P.capsule(0.25, 0.5, seg or 32),
    }[name]()
    m = t.get("material", {})
    mw = f"{where}.material"
    ctx.keys(m, _MATERIAL_KEYS, mw)
    kw = {"name": ctx.string(m["name"], f"{mw}.name") if "name" in m else name}
    if "base_color" in m:
        c = ctx.vector(m["base_color"], f"{mw}.base_color", lo=0.0, hi=1.0, sizes=(3, 4))
        kw["base_color"] = c if len(c) == 4 else (*c, 1.0)
    for key in ("roughness", "metallic"):
        if key in m:
            kw[key] = ctx.number(m[key], f"{mw}.{key}", 0.0, 1.0)
    if "emissive" in m:
        kw["emissive"] = ctx.vector(m["emissive"], f"{mw}.emissive", lo=0.0)
    if "emissive_strength" in m:
        kw["emissive_strength"] = ctx.number(m["emissive_strength"], f"{mw}.emissive_strength", lo=0.0)
    try:
        return Model.single(name, mesh, Material(**kw))
    except AssetError as exc:
        ctx.fail(mw, str(exc))


def _instances(ctx: _Ctx, t: dict, where: str) -> np.ndarray | None:
    """(K,4,4) instance placements T(p) Ry(yaw) S(s), or None for a single copy."""
    forms = [k for k in ("instances", "scatter", "grid") if k in t]
    if len(forms) > 1:
        ctx.fail(where, f"give one of instances, scatter or grid, not {' and '.join(forms)}")
    if not forms:
        return None
    form = forms[0]
    w = f"{where}.{form}"
    if form == "instances":
        items = t["instances"]
        if not isinstance(items, list) or not items:
            ctx.fail(w, f"expected a non-empty array of [x, y, z] or [x, y, z, yaw_degrees, scale], got {_show(items)}")
        if len(items) > limits.MAX_INSTANCES.value:
            ctx.count(len(items), w, limits.MAX_INSTANCES)
        rows = np.zeros((len(items), 5))
        rows[:, 4] = 1.0
        for i, it in enumerate(items):
            if not (isinstance(it, list) and len(it) in (3, 5)
                    and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in it)):
                ctx.fail(f"{w}[{i}]", f"expected [x, y, z] or [x, y, z, yaw_degrees, scale], got {_show(it)}")
            rows[i, : len(it)] = it
        if not np.all(np.abs(rows) <= MAX_COORDINATE):
            i = int(np.argmax(~np.all(np.abs(rows) <= MAX_COORDINATE, axis=1)))
            ctx.fail(f"{w}[{i}]", f"values must be finite and within +-{MAX_COORDINATE:g}, got {_show(items[i])}")
        if np.any(np.abs(rows[:, 4]) < 1e-12):
            i = int(np.argmax(np.abs(rows[:, 4]) < 1e-12))
            ctx.fail(f"{w}[{i}]", "a scale of 0 flattens the model and breaks its normals")
        return _placements(rows[:, :3], rows[:, 3], rows[:, 4])
    if form == "scatter":
        s = t["scatter"]
        ctx.keys(s, _SCATTER_KEYS, w)
        if "count" not in s:
            ctx.fail(w, "needs a count")
        count = ctx.count(s["count"], f"{w}.count", limits.MAX_INSTANCES)
        center = np.array(ctx.vector(s["center"], f"{w}.center")) if "center" in s else np.zeros(3)
        size = np.array(ctx.vector(s["size"], f"{w}.size", lo=0.0)) if "size" in s else np.array([10.0, 0.0, 10.0])
        seed = ctx.number(s["seed"], f"{w}.seed", lo=0, integer=True) if "seed" in s else 0
        rng = np.random.default_rng(seed)
        pos = center + (rng.random((count, 3)) - 0.5) * size
        yaw_spec = s.get("yaw", True)
        if isinstance(yaw_spec, bool):
            yaw = rng.random(count) * 360.0 if yaw_spec else np.zeros(count)
        else:
            lo, hi = ctx.vector(yaw_spec, f"{w}.yaw", n=2)
            yaw = lo + rng.random(count) * (hi - lo)
        sc = s.get("scale", 1.0)
        if isinstance(sc, list):
            lo, hi = ctx.vector(sc, f"{w}.scale", n=2, lo=1e-6)
            if lo > hi:
                ctx.fail(f"{w}.scale", f"expected [min, max] with min <= max, got {_show(sc)}")
            scale = lo + rng.random(count) * (hi - lo)
        else:
            scale = np.full(count, ctx.number(sc, f"{w}.scale", lo=1e-6))
        return _placements(pos, yaw, scale)
    g = t["grid"]
    ctx.keys(g, _GRID_KEYS, w)
    if "count" not in g:
        ctx.fail(w, "needs a count: [nx, nz] or [nx, ny, nz]")
    cnt = g["count"]
    if not (isinstance(cnt, list) and len(cnt) in (2, 3)):
        ctx.fail(f"{w}.count", f"expected [nx, nz] or [nx, ny, nz], got {_show(cnt)}")
    n = [ctx.count(c, f"{w}.count[{i}]", limits.MAX_INSTANCES) for i, c in enumerate(cnt)]
    nx, ny, nz = (n[0], 1, n[1]) if len(n) == 2 else n
    if nx * ny * nz > limits.MAX_INSTANCES.value:
        ctx.count(nx * ny * nz, f"{w}.count", limits.MAX_INSTANCES)
    sp = g.get("spacing", 1.0)
    spacing = np.array((ctx.number(sp, f"{w}.spacing", lo=0.0),) * 3 if not isinstance(sp, list)
                       else ctx.vector(sp, f"{w}.spacing", lo=0.0))
    center = np.array(ctx.vector(g["center"], f"{w}.center")) if "center" in g else np.zeros(3)
    ii, jj, kk = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    idx = np.stack([ii.ravel(), jj.ravel(), kk.ravel()], axis=1).astype(np.float64)
    pos = center + (idx - (np.array([nx, ny, nz]) - 1) / 2.0) * spacing
    return _placements(pos, np.zeros(len(pos)), np.ones(len(pos)))


def _placements(pos: np.ndarray, yaw_deg: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """(K,4,4) = T(pos) . Ry(yaw) . S(scale), vectorised (same Ry as scene.transform)."""
    k = len(pos)
    a = np.radians(yaw_deg)
    c, s = np.cos(a) * scale, np.sin(a) * scale
    m = np.zeros((k, 4, 4))
    m[:, 0, 0], m[:, 0, 2] = c, s
    m[:, 1, 1] = scale
    m[:, 2, 0], m[:, 2, 2] = -s, c
    m[:, :3, 3] = pos
    m[:, 3, 3] = 1.0
    return m


def _models(ctx: _Ctx, data: dict, scene) -> None:
    items = data.get("models", [])
    if not isinstance(items, list):
        ctx.fail("models", f"expected an array of tables ([[models]]), got {_show(items)}")
    loaded: dict = {}  # resolved OBJ path -> Model, so a file used twice is read (and uploaded) once
    images: dict = {}  # texture cache shared by every OBJ of the scene
    names: dict = {}
    for i, t in enumerate(items):
        where = f"models[{i}]"
        if not isinstance(t, dict):
            ctx.fail(where, f"expected a table, got {_show(t)}")
        ctx.keys(t, _MODEL_KEYS, where)
        has = [k for k in ("path", "builtin") if k in t]
        if len(has) != 1:
            ctx.fail(where, "give exactly one of path (an .obj file) or builtin (" + ", ".join(BUILTINS) + ")")
        if "path" in t:
            for key in ("material", "segments"):
                if key in t:
                    ctx.fail(f"{where}.{key}", "only applies to builtin primitives; edit the model's MTL file instead")
            p = ctx.file(t["path"], f"{where}.path")
            if p.suffix.lower() not in MODEL_SUFFIXES:
                ctx.fail(f"{where}.path", f"expected a model file ({', '.join(MODEL_SUFFIXES)}), got {p.name}")
            key = str(p.resolve())
            if key not in loaded:
                try:
                    loaded[key] = load_model(p, image_cache=images)
                except AssetError as exc:
                    ctx.fail(f"{where}.path", str(exc))
            model = loaded[key]
            default_name = p.stem
        else:
            ctx.string(t["builtin"], f"{where}.builtin", choices=BUILTINS)
            model = _primitive(ctx, t, where)
            default_name = t["builtin"]
        name = ctx.string(t["name"], f"{where}.name") if "name" in t else default_name
        if name in names:
            names[name] += 1
            name = f"{name}#{names[name]}"
        else:
            names[name] = 0
        position = ctx.vector(t["position"], f"{where}.position") if "position" in t else (0.0, 0.0, 0.0)
        rotation = ctx.vector(t["rotation"], f"{where}.rotation") if "rotation" in t else (0.0, 0.0, 0.0)
        scale = ctx.scale(t["scale"], f"{where}.scale") if "scale" in t else (1.0, 1.0, 1.0)
        cast = ctx.boolean(t["cast_shadows"], f"{where}.cast_shadows") if "cast_shadows" in t else True
        label = None
        if "class" in t:
            label = ctx.string(t["class"], f"{where}.class")
            if not label.strip() or len(label) > MAX_CLASS_NAME or not label.isprintable():
                ctx.fail(f"{where}.class", f"expected a non-empty name of at most {MAX_CLASS_NAME} printable characters, got {label!r:.80}")
        place = _instances(ctx, t, where)
        if place is None:
            mats = transform(position, rotation, scale)
        else:
            local = transform((0.0, 0.0, 0.0), rotation, scale)
            mats = place @ local
            mats[:, :3, 3] += position
        form = next((f".{k}" for k in ("instances", "scatter", "grid") if k in t), "")
        _check_work(ctx, f"{where}{form}", model, mats)
        try:
            scene.add(name, model, mats, cast_shadows=cast, semantic_class=label)
        except AssetError as exc:  # the product of position, scale, placement and model size left the safe range
            ctx.fail(f"{where}{form}" if form else where, str(exc))
        if model.lights:  # a glTF's KHR_lights_punctual lights join the scene's, placed with the model
            if place is not None and len(mats) > 1:
                warn(f"{ctx.path}: {where}: the model's {len(model.lights)} lights are not copied for its {len(mats)} instances")
            else:
                scene.lights.extend(light.transformed(mats.reshape(-1, 4, 4)[0]) for light in model.lights)


def max_overlap(aabb, mats: np.ndarray) -> tuple[int, float]:
    """(the most copies whose centres share one cell the size of a copy, that size): copies drawn over each other."""
    lo, hi = aabb
    c = (np.asarray(lo) + np.asarray(hi)) * 0.5
    centers = mats[:, :3, :3] @ c + mats[:, :3, 3]
    ext = np.abs(mats[:, :3, :3]) @ ((np.asarray(hi) - np.asarray(lo)) * 0.5)
    size = float(np.median(ext.max(axis=1))) * 2.0
    cell = max(size, 1e-9, float(np.abs(centers).max()) * 1e-12)  # a point-sized model still gets a cell
    q = np.floor((centers - centers.min(axis=0)) / cell)
    span = q.max(axis=0) + 1
    if float(np.prod(span)) < 2.0 ** 62:  # one int64 key per copy: a 1-D unique is fast
        key = ((q[:, 0] * span[1] + q[:, 1]) * span[2] + q[:, 2]).astype(np.int64)
        _, counts = np.unique(key, return_counts=True)
    else:
        _, counts = np.unique(q, axis=0, return_counts=True)
    return int(counts.max()), size


def _check_work(ctx: _Ctx, where: str, model, mats: np.ndarray) -> None:
    """Caps on one entry: instances x triangles, and copies stacked in one place (limits.py)."""
    k = len(mats)
    limits.MAX_TRIANGLES.check(k * model.triangle_count, f"{ctx.path}: {where}", f"{k:,} copies x {model.triangle_count:,} triangles each",
                               f"use fewer copies ({where}.count) or a simpler model")
    if k > limits.MAX_OVERLAP.value:
        with np.errstate(over="ignore", invalid="ignore"):
            if not np.all(np.isfinite(mats)):
                return  # scene.add says what is wrong with these
            n, size = max_overlap(model.aabb, mats)
        fix = (f"spread them out ({where}.spacing)" if where.endswith(".grid") else
               f"spread them out ({where}.size)" if where.endswith(".scatter") else "spread them out")
        limits.MAX_OVERLAP.check(n, f"{ctx.path}: {where}", f"copies of {model.name!r} ({size:.3g} across) in one place, "
                                 "each pixel they cover drawn once per copy", fix)


def _check_scene(where: str, scene) -> None:
    """Caps on the whole scene: triangles of every instance, GPU memory of every texture."""
    tris = sum(len(o.transforms) * o.model.triangle_count for o in scene.objects)
    limits.MAX_TRIANGLES.check(tris, where, "the scene's instances x triangles", "use fewer copies or simpler models")
    images = {}
    for o in scene.objects:
        for m in o.model.materials:
            for ref in m.textures.values():
                images.setdefault(ref.key, ref.image)
    mb = limits.texture_mb(a.shape[:2] for a in images.values())
    limits.MAX_TEXTURE_MB.check(int(mb), where, f"the scene's {len(images)} textures need {mb:,.0f} MB of GPU memory with mips",
                                "use smaller textures")


def _settings(ctx: _Ctx, data: dict) -> dict:
    """Dotted-key overrides, checked now so a typo names this file (SettingsError becomes AssetError)."""
    t = data.get("settings", {})
    if not isinstance(t, dict):
        ctx.fail("settings", f"expected a table, got {_show(t)}")
    try:
        flat = toml_input.flatten(t, source=f"{ctx.path}: settings")
        RenderSettings().with_overrides(flat, source=f"{ctx.path}: settings")
    except SettingsError as exc:
        raise _SceneError(str(exc)) from None
    return flat


def load_toml_scene(path):
    """A :class:`Scene` from a TOML scene file (format in the module docstring)."""
    path = Path(path)
    ctx = _Ctx(path)
    data = toml_input.read(path, "TOML scene file")
    ctx.keys(data, _TOP_KEYS, "")
    scene = Scene(name=ctx.string(data["name"], "name") if "name" in data else path.stem, files=[path])
    for key in ("ambient", "background"):
        if key in data:
            setattr(scene, key, ctx.vector(data[key], key, lo=0.0))
    scene.settings = _settings(ctx, data)  # cheap checks first: a typo fails before any model loads
    scene.lights = _lights(ctx, data)
    _models(ctx, data, scene)
    scene.environment = _environment(ctx, data)
    if "ambient" not in data and scene.environment is not None:
        scene.ambient = sky_ambient(scene.environment)  # as for a bare model: the sky's diffuse light, until IBL
    scene.camera = _camera(ctx, data.get("camera"), scene)
    scene.cameras = _cameras(ctx, data, scene)
    _check_scene(str(path), scene)
    return scene


def load_model(path, image_cache: dict | None = None, **options):
    """Load a model into a :class:`Model`; every sub-mesh keeps its material.

    Wavefront OBJ (+ MTL) through our own reader (``options`` go to
    :func:`wgpu_cars.scene.obj.load_obj`, e.g. ``specular_map="metallic"``);
    glTF 2.0 through our own reader (:mod:`wgpu_cars.scene.gltf`); PLY, STL and
    OFF through trimesh. ``image_cache`` shares decoded textures between models.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise SettingsError(f"load_model(path={path!r}): expected a file path (str or os.PathLike), got {type(path).__name__}")
    if image_cache is not None and not isinstance(image_cache, dict):
        raise SettingsError(f"load_model(image_cache={image_cache!r}): expected a dict (shared between models) or None")
    suffix = Path(path).suffix.lower()
    if suffix == ".obj":
        unknown = sorted(set(options) - {"specular_map"})
        if unknown:
            raise SettingsError(f"load_model: unknown option {unknown[0]!r} for an OBJ file; the option is specular_map")
        if options.get("specular_map", "specular") not in ("specular", "metallic"):
            raise SettingsError(f"load_model(specular_map={options['specular_map']!r}): expected 'specular' or 'metallic'")
        return load_obj(path, image_cache=image_cache, **options)
    if options:
        raise SettingsError(f"load_model: options {sorted(options)} apply to OBJ files only")
    if suffix in (".gltf", ".glb"):
        model = load_gltf(path, image_cache=image_cache)
        model.files = model.files or gltf_files(Path(path))  # its buffers and images: outputs must not replace them
        return model
    if suffix in TRIMESH_SUFFIXES:
        return load_with_trimesh(path)
    raise AssetError(f"{path}: unsupported model format {suffix or '(no suffix)'!r}; use one of {', '.join(MODEL_SUFFIXES)}")


def load_scene(path):
    """A :class:`Scene` from a ``.toml`` scene file, or a bare model file framed in the studio (:mod:`.studio`)."""
    if not isinstance(path, (str, os.PathLike)):
        raise SettingsError(f"load_scene(path={path!r}): expected a file path (str or os.PathLike), got {type(path).__name__}")
    path = Path(path)
    if not userpath.exists(path):
        raise AssetError(f"{path}: file not found")
    if path.is_dir():
        raise AssetError(f"{path}: is a directory; give a .toml scene or an .obj model")
    suffix = path.suffix.lower()
    if suffix in MODEL_SUFFIXES:
        scene = scene_for_model(load_model(path))
        _check_scene(str(path), scene)
        return scene
    if suffix == ".toml":
        return load_toml_scene(path)
    raise AssetError(f"{path}: unsupported scene format {suffix or '(no suffix)'!r}; "
                     f"use a .toml scene or a model ({', '.join(MODEL_SUFFIXES)})")
