"""Render data: the per-pixel outputs for vision and ML users, their conventions, their metadata and their files.

``Renderer.render(scene, camera, outputs=("color", "depth", "instance"))`` returns a :class:`RenderData`: a dict
of numpy arrays, one per output asked for, with ``.metadata`` (the camera's K and poses, the id table, units).
Each output is a frame-graph resource (the G-buffer's targets, or the data pass's: passes/data.py), so an output
nobody asked for costs nothing: its pass is culled, or its target is not made. docs/data.md is the user's guide.

=============  ================  =======================================================================
output         array             meaning
=============  ================  =======================================================================
color          (H, W, 4) uint8   the display image (sRGB, as ``render`` returns it)
hdr            (H, W, 4) float32 linear radiance before bloom and tone mapping
depth          (H, W) float32    distance along the optical axis (camera z, OpenCV), scene units
depth_ray      (H, W) float32    distance from the camera centre along the pixel's ray
normal         (H, W, 3) float32 world-space unit shading normal (normal maps applied, towards the camera)
normal_camera  (H, W, 3) float32 the same in the camera's OpenCV axes (x right, y down, z forward)
albedo         (H, W, 3) float32 linear base colour (8 bits sRGB in the G-buffer, decoded)
roughness      (H, W) float32    perceptual roughness as shaded (8 bits; lighting.specular_aa widens it on curved
                                 surfaces: set it false for the material's own)
metallic       (H, W) float32    metallic (8 bits)
instance       (H, W) uint32     instance id (frame/ids.py: per object, instance and sub-mesh; 0 none)
semantic       (H, W) uint16     class id (0: none, or a surface without a class)
coordinates    (H, W, 3) float32 object-space position (the model's own space), Kubric's object coordinates
motion         (H, W, 2) float32 pixels (dx right, dy down) to where the surface point was in the previous frame
motion_next    (H, W, 2) float32 pixels to where it is in the next frame
=============  ================  =======================================================================

Every output is 0 where the pixel shows no surface (the sky, the background). Which surface a pixel's data belongs
to is the ``layer``: ``"opaque"`` (default) the nearest opaque surface (a blended one in front is seen through,
as in the colour), ``"first"`` the nearest surface, blended ones included (``depth``, ``depth_ray``, ``normal``,
``normal_camera``, ``instance``, ``semantic``, ``coordinates``, ``motion``, ``motion_next``); ``albedo``,
``roughness``, ``metallic`` are always the opaque surface's, ``color`` and ``hdr`` the composite.
"""

from __future__ import annotations

import json

import numpy as np

from . import output
from .errors import SettingsError
from .frame import resources as R
from .frame.data import DataRequest, OtherFrame
from .frame.ids import IdTable
from .scene.camera import Camera
from .scene.scene import Scene

# name -> (what, unit, file extension)
OUTPUTS = {
    "color": ("the display image, sRGB-encoded 8 bits (RGBA)", "display value", ".png"),
    "hdr": ("linear radiance before bloom and tone mapping (RGBA)", "radiance", ".exr"),
    "depth": ("distance along the optical axis (camera z, OpenCV); 0 where there is no surface", "scene units", ".exr"),
    "depth_ray": ("distance from the camera centre along the pixel's ray; 0 where there is no surface", "scene units", ".exr"),
    "normal": ("world-space unit shading normal (x, y, z)", "unit vector", ".exr"),
    "normal_camera": ("unit shading normal in the camera's OpenCV axes (x right, y down, z forward)", "unit vector", ".exr"),
    "albedo": ("linear base colour (RGB)", "reflectance", ".exr"),
    "roughness": ("perceptual roughness as shaded", "[0, 1]", ".exr"),
    "metallic": ("metallic", "[0, 1]", ".exr"),
    "instance": ("instance id: metadata ids (0: no surface)", "id", ".png"),
    "semantic": ("semantic class id: metadata ids.classes (0: no surface or no class)", "id", ".png"),
    "coordinates": ("object-space position (x, y, z) in the model's own space", "model units", ".exr"),
    "motion": ("pixels (dx right, dy down) from this pixel to where its surface point was in the previous frame", "pixels", ".exr"),
    "motion_next": ("pixels (dx right, dy down) from this pixel to where its surface point is in the next frame", "pixels", ".exr"),
}
LAYERS = ("opaque", "first")
LAYERED = ("depth", "depth_ray", "normal", "normal_camera", "instance", "semantic", "coordinates", "motion", "motion_next")
NEEDS_IDS = ("instance", "semantic")
PIXEL_CENTERS_NOTE = ("K is OpenCV's: x right, y down, the centre of pixel (column i, row j) at (i, j); the rasteriser samples "
                      "pixel (i, j) at framebuffer (i + 0.5, j + 0.5), and K_half_pixel has that convention")


class RenderData(dict):
    """``{output name: numpy array}`` of one frame, with ``metadata`` (:func:`metadata`)."""

    def __init__(self, arrays: dict, metadata: dict):
        super().__init__(arrays)
        self.metadata = metadata

    @property
    def ids(self) -> IdTable | None:
        """The frame's id table (``lookup(id)``), when instance or semantic ids were asked for."""
        return self.metadata.get("_ids")


def parse_outputs(outputs, what: str = "outputs") -> tuple:
    """The output names of ``outputs`` (a sequence of names, or one comma-separated string), in the order given, each once."""
    if isinstance(outputs, str):
        names = [x.strip() for x in outputs.split(",") if x.strip()]
    else:
        try:
            names = list(outputs)
        except TypeError:
            raise SettingsError(f"{what}={outputs!r}: expected names such as ('color', 'depth', 'instance')") from None
    if not names:
        raise SettingsError(f"{what}: expected at least one of {', '.join(OUTPUTS)}")
    out = []
    for n in names:
        if not isinstance(n, str) or n not in OUTPUTS:
            raise SettingsError(f"{what}: unknown output {n!r}; valid: {', '.join(OUTPUTS)}")
        if n not in out:
            out.append(n)
    return tuple(out)


def check_layer(layer) -> str:
    if layer not in LAYERS:
        raise SettingsError(f"layer={layer!r}: expected one of {', '.join(LAYERS)} (which surface a pixel's data belongs to)")
    return layer


def needs_gpu_data(names) -> bool:
    """Whether anything beyond the colour is asked for (then the data must be at the output size: render_scale 1)."""
    return any(n not in ("color", "hdr") for n in names)


def request(names, layer: str, ids, previous: OtherFrame | None, next_: OtherFrame | None) -> DataRequest:
    """What the data pass writes for these outputs (frame/data.py DataRequest)."""
    first = layer == "first"
    return DataRequest(
        instance=any(n in names for n in NEEDS_IDS),
        coordinates="coordinates" in names,
        motion="motion" in names,
        motion_next="motion_next" in names,
        normal=first and any(n in names for n in ("normal", "normal_camera")),
        depth=first and any(n in names for n in ("depth", "depth_ray", "normal", "normal_camera", "albedo", "roughness", "metallic")),
        layer=layer, ids=ids, previous=previous, next=next_,
    )


def resources(names, layer: str, board) -> list:
    """The frame resources the outputs are read from (the graph's outputs), each once."""
    first = layer == "first"
    out = []

    def add(r):
        if r not in out:
            out.append(r)

    for n in names:
        if n == "color":
            add(board.ldr)
        elif n == "hdr":
            add(board.hdr)
        elif n in ("depth", "depth_ray"):
            add(R.DATA_DEPTH if first else R.DEPTH)
        elif n in ("normal", "normal_camera"):
            add(R.DATA_NORMAL if first else R.GB_NORMAL)
            add(R.DATA_DEPTH if first else R.DEPTH)  # the mask of where a surface is
        elif n == "albedo":
            add(R.GB_ALBEDO)
            add(R.DEPTH)
        elif n in ("roughness", "metallic"):
            add(R.GB_ARM)
            add(R.DEPTH)
        elif n in ("instance", "semantic"):
            add(R.DATA_INSTANCE)
        elif n == "coordinates":
            add(R.DATA_COORDS)
        elif n == "motion":
            add(R.DATA_MOTION)
            add(R.DATA_INSTANCE)
        elif n == "motion_next":
            add(R.DATA_MOTION_NEXT)
            add(R.DATA_INSTANCE)
    return out


def other_frame(scene: Scene, camera: Camera, other, what: str) -> OtherFrame | None:
    """The previous or next frame for motion: ``other`` is None, a Camera (this scene seen from it), a Scene (posed
    otherwise, seen from this camera or its own), or a (Scene, Camera) pair. Its objects are matched to this scene's
    by position in the list when the names agree there, else by name; one it lacks counts as not moving."""
    if other is None:
        return None
    if isinstance(other, Camera):
        o_scene, o_cam = scene, other
    elif isinstance(other, Scene):
        o_scene, o_cam = other, camera
    elif isinstance(other, (tuple, list)) and len(other) == 2 and isinstance(other[0], Scene) \
            and isinstance(other[1], (Camera, type(None))):
        o_scene, o_cam = other[0], other[1] if other[1] is not None else camera
    else:
        raise SettingsError(f"render({what}={other!r:.60}): expected None, a Camera, a Scene or a (Scene, Camera) pair")
    by_name: dict = {}
    for o in o_scene.objects:
        by_name.setdefault(o.name, o)
    mats = []
    for i, o in enumerate(scene.objects):
        match = o_scene.objects[i] if i < len(o_scene.objects) and o_scene.objects[i].name == o.name else by_name.get(o.name)
        mats.append(None if match is None else match.transforms)
    return OtherFrame(o_cam, tuple(mats))


# -- from the read-back targets to the outputs ---------------------------------------------------------------------------


def srgb8_to_linear(codes: np.ndarray) -> np.ndarray:
    """The IEC 61966-2-1 decode of 8-bit sRGB codes, in float64."""
    c = np.asarray(codes, np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_depth(d: np.ndarray, near: float, far: float) -> np.ndarray:
    """Camera z (along the optical axis) of reversed-Z depth values (float64); 0 where ``d`` is 0 (nothing drawn)."""
    d = np.asarray(d, np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = near * far / (d * (far - near) + near)
    return np.where(d > 0.0, z, 0.0)


def ray_factor(K: np.ndarray, width: int, height: int) -> np.ndarray:
    """(H, W) float64: ray distance / optical-axis distance at each pixel centre, for ``K`` with integer pixel centres."""
    u = (np.arange(width, dtype=np.float64) - K[0, 2]) / K[0, 0]
    v = (np.arange(height, dtype=np.float64) - K[1, 2]) / K[1, 1]
    return np.sqrt(1.0 + u[None, :] ** 2 + v[:, None] ** 2)


def assemble(names, layer: str, raw: dict, board, camera: Camera, size, ids: IdTable | None, extra_meta: dict) -> RenderData:
    """The outputs from the read-back resources ``raw`` ({ResourceId: (H, W, C) array}); ``board``: the frame's blackboard
    (which resources hold the display and the linear image)."""
    w, h = size
    first = layer == "first"
    K = camera.intrinsics(w, h)
    depth_raw = raw.get(R.DATA_DEPTH if first else R.DEPTH)
    if depth_raw is None and R.DEPTH in raw:
        depth_raw = raw[R.DEPTH]
    covered = {}

    def surface(opaque: bool) -> np.ndarray:
        key = "opaque" if opaque or not first else "first"
        if key not in covered:
            d = raw[R.DEPTH] if key == "opaque" else raw[R.DATA_DEPTH]
            covered[key] = d[..., 0] > 0.0
        return covered[key]

    out = {}
    z = None
    for n in names:
        if n == "color":
            out[n] = np.ascontiguousarray(raw[board.ldr])
        elif n == "hdr":
            out[n] = np.ascontiguousarray(raw[board.hdr].astype(np.float32))
        elif n in ("depth", "depth_ray"):
            if z is None:
                z = linear_depth(depth_raw[..., 0], camera.near, camera.far)
            out[n] = (z if n == "depth" else z * ray_factor(K, w, h)).astype(np.float32)
        elif n in ("normal", "normal_camera"):
            src = raw[R.DATA_NORMAL if first else R.GB_NORMAL][..., :3].astype(np.float64)
            norm = np.linalg.norm(src, axis=-1, keepdims=True)
            ok = surface(False)[..., None] & (norm > 1e-6)
            nrm = np.where(ok, src / np.where(norm > 1e-6, norm, 1.0), 0.0)
            if n == "normal_camera":
                nrm = nrm @ camera.world_to_cam("opencv")[:3, :3].T
            out[n] = nrm.astype(np.float32)
        elif n == "albedo":
            out[n] = np.where(surface(True)[..., None], srgb8_to_linear(raw[R.GB_ALBEDO][..., :3]), 0.0).astype(np.float32)
        elif n in ("roughness", "metallic"):
            ch = 1 if n == "roughness" else 2
            out[n] = np.where(surface(True), raw[R.GB_ARM][..., ch].astype(np.float64) / 255.0, 0.0).astype(np.float32)
        elif n == "instance":
            out[n] = np.ascontiguousarray(raw[R.DATA_INSTANCE][..., 0].astype(np.uint32))
        elif n == "semantic":
            out[n] = ids.semantic(raw[R.DATA_INSTANCE][..., 0])
        elif n == "coordinates":
            c = raw[R.DATA_COORDS]
            out[n] = np.where(c[..., 3:4] > 0.5, c[..., :3], 0.0).astype(np.float32)
        elif n in ("motion", "motion_next"):
            m = raw[R.DATA_MOTION if n == "motion" else R.DATA_MOTION_NEXT][..., :2]
            covered_px = raw[R.DATA_INSTANCE][..., 0] > 0
            out[n] = np.where(covered_px[..., None], np.nan_to_num(m, nan=0.0, posinf=0.0, neginf=0.0), 0.0).astype(np.float32)
    meta = metadata(camera, size, names, layer, ids)
    meta.update(extra_meta)
    data = RenderData(out, meta)
    if ids is not None:
        data.metadata["_ids"] = ids
    return data


# -- metadata -------------------------------------------------------------------------------------------------------------


def camera_json(camera: Camera, size) -> dict:
    """The camera in both conventions, with K (integer and half-pixel centres) and the renderer's projection."""
    w, h = size
    return {
        "width": w, "height": h,
        "K": camera.intrinsics(w, h).tolist(),
        "K_half_pixel": camera.intrinsics(w, h, "half").tolist(),
        "pixel_centers": PIXEL_CENTERS_NOTE,
        "cam_to_world_opencv": camera.cam_to_world("opencv").tolist(),
        "world_to_cam_opencv": camera.world_to_cam("opencv").tolist(),
        "cam_to_world_opengl": camera.cam_to_world("opengl").tolist(),
        "world_to_cam_opengl": camera.world_to_cam("opengl").tolist(),
        "projection_opengl": camera.projection(w / h).tolist(),
        "projection_note": "OpenGL camera axes (x right, y up, z backward) to clip space with reversed Z: depth 1 at near, "
                           "0 at far, clip z in [0, w] (WebGPU)",
        "position": list(camera.position), "target": list(camera.target), "up": list(camera.up),
        "fov_y_degrees": camera.fov_y, "near": camera.near, "far": camera.far,
    }


def metadata(camera: Camera, size, names, layer: str, ids: IdTable | None) -> dict:
    meta = {
        "format": "wgpu-cars render data 1",
        "camera": camera_json(camera, size),
        "layer": layer,
        "layer_note": ("opaque: each pixel's data is the nearest opaque surface's (blended ones are seen through, as in the "
                       "colour)" if layer == "opaque" else "first: each pixel's data is the nearest surface's, blended ones "
                       "included (a blended fragment counts where its coverage is above 0)") +
                      "; albedo, roughness and metallic are always the opaque surface's",
        "outputs": {n: {"meaning": OUTPUTS[n][0], "unit": OUTPUTS[n][1]} for n in names},
        "background": "every output is 0 where the pixel shows no surface",
    }
    if ids is not None:
        meta["ids"] = ids.to_json()
    return meta


# -- files --------------------------------------------------------------------------------------------------------------


def encode(data: RenderData, name: str, ids_16bit: bool = True) -> tuple[str, bytes]:
    """(extension, bytes) of one output: PNG for colour and ids (16-bit, or a uint32 EXR when ``ids_16bit`` is False),
    OpenEXR for everything else (float32 channels ``Y`` for one value, ``R G B`` for three, ``R G`` for motion)."""
    a = data[name]
    if name == "color":
        return ".png", output.encode_image(a, ".png")
    if name in ("instance", "semantic"):
        if name == "instance" and not ids_16bit:
            return ".exr", output.encode_exr({"Y": a.astype(np.uint32)})
        return ".png", output.encode_png16(a)
    if a.ndim == 2:
        return ".exr", output.encode_exr({"Y": a})
    if name in ("motion", "motion_next"):
        return ".exr", output.encode_exr({"R": a[..., 0], "G": a[..., 1]})
    chans = {"R": a[..., 0], "G": a[..., 1], "B": a[..., 2]}
    if a.shape[-1] == 4:
        chans["A"] = a[..., 3]
    return ".exr", output.encode_exr(chans)


def file_names(names, stem: str = "", ids_16bit: bool = True) -> dict:
    """``{output: file name}`` for these outputs and ``camera`` (the metadata, JSON), prefixed with ``stem.`` when given."""
    pre = f"{stem}." if stem else ""
    out = {}
    for n in names:
        ext = OUTPUTS[n][2]
        if n == "instance" and not ids_16bit:
            ext = ".exr"
        out[n] = f"{pre}{n}{ext}"
    out["camera"] = f"{pre}camera.json"
    return out


def ids_fit_16bit(ids: IdTable | None) -> bool:
    """Instance ids go in a 16-bit PNG when every id of the scene fits (up to 65535 of them), else in a uint32 EXR."""
    return ids is None or ids.total <= 65535


def files(data: RenderData, stem: str = "") -> dict:
    """``{file name: bytes}`` of every output and ``camera.json`` (the metadata, with the file names), in that order."""
    small = ids_fit_16bit(data.ids)
    names = file_names(list(data), stem, small)
    out = {}
    for name in data:
        ext, raw = encode(data, name, small)
        out[names[name]] = raw
    out[names["camera"]] = metadata_bytes(data, {k: v for k, v in names.items() if k != "camera"})
    return out


def metadata_bytes(data: RenderData, names: dict | None = None) -> bytes:
    """The metadata as JSON text (what ``camera.json`` holds); ``names``: the output files, under ``files``."""
    meta = {k: v for k, v in data.metadata.items() if not k.startswith("_")}
    if names is not None:
        meta["files"] = names
    return (compact_json(output._json_safe(meta)) + "\n").encode()


def compact_json(o, indent: int = 0) -> str:
    """JSON text with one key per line and every list of numbers (a vector, a matrix row) on one line."""
    pad = " " * (indent + 1)
    if isinstance(o, dict):
        if not o:
            return "{}"
        rows = [f"{pad}{json.dumps(str(k))}: {compact_json(v, indent + 1)}" for k, v in o.items()]
        return "{\n" + ",\n".join(rows) + "\n" + " " * indent + "}"
    if isinstance(o, list) and o and not all(isinstance(v, (int, float, str, bool)) or v is None for v in o):
        return "[\n" + ",\n".join(pad + compact_json(v, indent + 1) for v in o) + "\n" + " " * indent + "]"
    return json.dumps(o, allow_nan=False)
