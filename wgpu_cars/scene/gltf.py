"""glTF 2.0 reader (``.gltf`` JSON and ``.glb`` binary), written from the specification.

What is read (Khronos glTF 2.0 specification; the KHR extension specifications):

* **Containers**: ``.glb`` (12-byte header, a JSON chunk, an optional BIN
  chunk that is buffer 0 when that buffer has no ``uri``) and ``.gltf`` JSON.
  Buffers and images from ``data:`` URIs (base64) or files next to the model
  (percent-decoded relative URIs); remote URIs are refused.
* **Accessors** of every ``componentType`` (5120-5126) and ``type`` (SCALAR to
  MAT4, with the column padding of 1- and 2-byte matrices), ``byteStride``,
  ``normalized`` integers, accessors without a ``bufferView`` (zeros), and
  ``sparse`` accessors. Every range is checked against its bufferView and
  buffer: a bad file gives one :class:`AssetError` that names the file and the
  key, e.g. ``x.gltf: accessors[3].count: 12 (x 12 bytes, stride 12, from byte 0)
  exceeds bufferView 1 (96 bytes)``.
* **Scene graph**: the default scene (``scene``, else the first of
  ``scenes``, else every root node), nodes with ``matrix`` or TRS, children
  (cycles are errors). Node transforms are baked into the vertices (mirroring
  nodes keep outward faces), one sub-mesh per (node, primitive): the rest pose.
  A node's ``extras.class`` (a string) is the semantic class of its sub-meshes
  and of its descendants' without their own (``SubMesh.semantic_class``).
* **Animations, skins, morph targets** (:mod:`wgpu_cars.scene.gltf_rig`): the
  node hierarchy, animations, skins, ``JOINTS_n`` / ``WEIGHTS_n`` and morph
  targets become ``Model.rig`` (:mod:`wgpu_cars.scene.animation`); what an
  animation moves is kept again in its node's own space, for ``Scene.at(t)``.
* **Primitives**: mode 4 triangles; 5 strips and 6 fans converted to
  triangles (the spec's vertex orders); points and lines skipped with a
  warning. Indices optional. ``POSITION``, ``NORMAL`` (flat normals when
  missing, as the spec requires), ``TANGENT`` (else computed from the UV set
  of the normal texture), ``TEXCOORD_0``, ``TEXCOORD_1``, ``COLOR_0`` (vec3 or
  vec4, float or normalised integers).
* **Materials**: ``pbrMetallicRoughness`` factors and textures (roughness from
  G, metallic from B; one ORM image shared with the occlusion texture is the
  renderer's packed ARM texture), ``normalTexture.scale``,
  ``occlusionTexture.strength``, emission, ``alphaMode`` OPAQUE / MASK
  (``alphaCutoff``) / BLEND, ``doubleSided``; per texture the ``texCoord`` set,
  the sampler (wrap S/T 33071 clamp-to-edge, 33648 mirror-repeat, 10497 repeat;
  mag/min filters and mipmaps) and ``KHR_texture_transform`` (offset,
  rotation, scale, texCoord override). A primitive without a material gets the
  spec's default material (white, metallic 1, roughness 1).
* **Extensions**: ``KHR_texture_transform``, ``KHR_materials_emissive_strength``,
  ``KHR_materials_unlit`` (``Material.unlit``), ``KHR_materials_ior`` (F0 =
  ((ior-1)/(ior+1))^2 = 0.08 x ``Material.specular``, an F0 above 0.08 and ior 0's
  F0 = 1 carried by a specular colour; the refraction of a transmissive one),
  ``KHR_materials_specular`` (``Material.specular_color``: specularColorFactor and
  specularFactor with their textures, the specular texture's A channel the
  ``specular_weight`` map), ``KHR_materials_clearcoat``, ``KHR_materials_sheen``,
  ``KHR_materials_transmission`` and ``KHR_materials_volume`` (``Material.clearcoat``,
  ``.sheen``, ``.transmission``, each map's channel as the extension says: clearcoat
  R, clearcoat roughness G, sheen roughness A, transmission R, thickness G),
  ``KHR_lights_punctual`` (``Model.lights``), ``KHR_mesh_quantization`` (the
  integer component types it allows for POSITION, NORMAL, TANGENT and
  TEXCOORD_n), ``EXT_texture_webp``.
* **Component types per attribute**, as the specification's table (3.7.2.1)
  allows them: POSITION, NORMAL and TANGENT float; TEXCOORD_n, COLOR_n and
  WEIGHTS_n float, unsigned byte normalized or unsigned short normalized;
  JOINTS_n unsigned byte or short. ``KHR_mesh_quantization`` (in
  ``extensionsUsed`` or ``extensionsRequired``) adds its own table: POSITION
  any byte or short type, normalized or not; NORMAL and TANGENT byte or short
  normalized; TEXCOORD_n byte (normalized or not), unsigned byte, short
  (normalized or not), unsigned short. Any other combination is refused with
  the key (``x.gltf: meshes[0].primitives[0].attributes.POSITION: accessor 0
  is unsigned byte (5121); glTF allows float for POSITION, ...``): read
  as it is, unsigned bytes for positions put every vertex within 255 units
  of the origin, a picture that is silently wrong.
* **Caps** (:mod:`wgpu_cars.limits`): the node hierarchy is walked once,
  linearly, and refused past ``MAX_NODE_DEPTH`` levels; the triangles baked
  from every node's meshes are counted as they are made and refused past
  ``MAX_TRIANGLES``; an accessor without a bufferView (zeros) is refused past
  ``MAX_VERTICES`` elements before it is allocated.
* **Cameras**: perspective cameras become ``Model.cameras``, named in
  ``Model.camera_names`` (the camera's ``name``, else its node's, else cameraN:
  ``--camera NAME``; the node's -Z is
  the view direction, +Y up; ``aspectRatio`` is not kept, the output size sets
  it; a missing ``zfar`` is fitted to the model).

Lights: KHR_lights_punctual gives photometric units, candela (lm/sr) for point and
spot lights and lux (lm/m^2) for directional ones. Our :class:`Light` is defined
the same way up to the unit of light: a directional light's ``intensity`` is the
irradiance it gives a surface facing it, a point or spot light's ``intensity / d^2``
the irradiance at distance d, and that irradiance times the BRDF is the radiance
the tone mapper sees (exposure 1). So the file's value is the intensity as it
stands (1 lux -> 1, 1 cd -> 1 at a metre), which is what the Khronos sample
viewer (``punctual.glsl``: ``light.intensity`` times the range and cone
attenuation), three.js (``PointLight.intensity`` in candela, ``DirectionalLight``
in lux, no photometric exposure) and Filament's glTF viewer without a camera
exposure show; Blender's importer alone divides by 683 lm/W, to turn them back
into its own Watts. ``range`` is kept; without one (infinite in glTF) it is where
the irradiance falls to :data:`RANGE_IRRADIANCE` (our lights need a finite
range). Spot cone half-angles are converted to degrees (an outer angle above 89
degrees is clamped, with a warning); the node's -Z is the direction.
Directional lights cast shadows, point and spot lights do not (shadow maps for
every file light would cost too much).

Everything else is reported, never silently dropped: an extension in
``extensionsRequired`` that is not listed above refuses the file in one line;
every other unsupported feature (an unknown ``extensionsUsed`` entry,
skinned and morphed shapes (read, drawn undeformed), orthographic cameras, points and lines,
``TEXCOORD_2`` and above, ``COLOR_1`` and above, KTX2/Basis textures, ...) is
one :class:`AssetWarning` naming the feature, where it is used and the file,
and the same line is kept in ``Model.warnings`` for ``--stats``.

UVs: glTF's (0, 0) is the top-left of the image, which is already the
renderer's sampling space, so UVs are stored as given
(``MeshData.build(..., uv_origin="top")``).
"""

from __future__ import annotations

import base64
import binascii
import json
import math
import struct
import tempfile
from pathlib import Path
from urllib.parse import unquote, unquote_to_bytes

import numpy as np

from .. import limits
from ..errors import AssetError, warn
from .camera import Camera
from .gltf_rig import RigReader
from .images import load_ldr
from .lights import Light
from .material import MAX_SPECULAR_COLOR, Clearcoat, Material, Sampler, Sheen, SpecularColor, TextureRef, Transmission, uv_transform_matrix
from .mesh import MeshData, compute_tangents, vertex_normals
from .model import MAX_CLASS_NAME, Model, SubMesh

RANGE_IRRADIANCE = 0.005  # a light without a range reaches to where its irradiance falls to this
MAX_SPOT_DEG = 89.0  # our spot lights' widest outer half-angle

COMPONENTS = {  # componentType -> (numpy dtype, bytes)
    5120: (np.dtype("<i1"), 1), 5121: (np.dtype("<u1"), 1), 5122: (np.dtype("<i2"), 2),
    5123: (np.dtype("<u2"), 2), 5125: (np.dtype("<u4"), 4), 5126: (np.dtype("<f4"), 4),
}
TYPES = {"SCALAR": (1, 1), "VEC2": (1, 2), "VEC3": (1, 3), "VEC4": (1, 4), "MAT2": (2, 2), "MAT3": (3, 3), "MAT4": (4, 4)}
WRAP = {33071: "clamp-to-edge", 33648: "mirror-repeat", 10497: "repeat"}
MAG = {9728: "nearest", 9729: "linear"}
MIN = {  # minFilter -> (min filter, mipmap filter, mipmaps)
    9728: ("nearest", "linear", False), 9729: ("linear", "linear", False),
    9984: ("nearest", "nearest", True), 9985: ("linear", "nearest", True),
    9986: ("nearest", "linear", True), 9987: ("linear", "linear", True),
}
MODES = {0: "POINTS", 1: "LINES", 2: "LINE_LOOP", 3: "LINE_STRIP", 4: "TRIANGLES", 5: "TRIANGLE_STRIP", 6: "TRIANGLE_FAN"}
IMAGE_SUFFIX = {"image/png": ".png", "image/jpeg": ".jpg", "image/webp": ".webp"}

# The component types the specification allows per attribute (3.7.2.1), as (componentType, normalized) pairs, and
# those KHR_mesh_quantization adds. Attributes this reader does not use (JOINTS_n, WEIGHTS_n) are checked too.
_F = {(5126, False)}
_UNORM = {(5121, True), (5123, True)}
ATTRIBUTE_TYPES = {"POSITION": _F, "NORMAL": _F, "TANGENT": _F, "TEXCOORD": _F | _UNORM, "COLOR": _F | _UNORM,
                   "JOINTS": {(5121, False), (5123, False)}, "WEIGHTS": _F | _UNORM}
QUANTIZED_TYPES = {
    "POSITION": {(c, n) for c in (5120, 5121, 5122, 5123) for n in (False, True)},
    "NORMAL": {(5120, True), (5122, True)},
    "TANGENT": {(5120, True), (5122, True)},
    "TEXCOORD": {(5120, False), (5120, True), (5121, False), (5122, False), (5122, True), (5123, False)},
}
COMPONENT_NAMES = {5120: "byte", 5121: "unsigned byte", 5122: "short", 5123: "unsigned short", 5125: "unsigned int", 5126: "float"}


def _type_name(ctype: int, normalized: bool) -> str:
    return f"{COMPONENT_NAMES.get(ctype, ctype)}{' normalized' if normalized else ''} ({ctype})"

SUPPORTED_EXTENSIONS = {
    "KHR_texture_transform", "KHR_materials_emissive_strength", "KHR_lights_punctual", "KHR_materials_unlit",
    "KHR_mesh_quantization", "KHR_materials_ior", "KHR_materials_specular", "EXT_texture_webp", "KHR_materials_clearcoat",
    "KHR_materials_sheen", "KHR_materials_transmission", "KHR_materials_volume",
}
# what an unsupported extension means for the picture, for its one warning
EXTENSION_EFFECT = {
    "KHR_draco_mesh_compression": "Draco-compressed geometry; the file's uncompressed fallback is used",
    "EXT_meshopt_compression": "meshopt-compressed buffers; the uncompressed fallback is used",
    "KHR_texture_basisu": "KTX2/Basis textures; the PNG/JPEG fallback is used where there is one",
    "EXT_mesh_gpu_instancing": "GPU instancing; each node is drawn once, at its own transform",
    "KHR_materials_variants": "material variants; the default materials are used",
    "KHR_materials_pbrSpecularGlossiness": "specular-glossiness materials; the metallic-roughness fallback is used",
    "KHR_animation_pointer": "animations",
    "KHR_materials_iridescence": "iridescence; ignored",
    "KHR_materials_anisotropy": "anisotropic highlights; an isotropic lobe is drawn",
    "KHR_materials_dispersion": "dispersion; ignored",
    "KHR_materials_diffuse_transmission": "diffuse transmission; ignored",
    "KHR_xmp_json_ld": "XMP metadata; ignored",
}

_GLB_MAGIC = 0x46546C67
_CHUNK_JSON = 0x4E4F534A
_CHUNK_BIN = 0x004E4942


def _glb_chunks(path: Path, raw: bytes):
    """(json dict, BIN chunk bytes or None) from a .glb file."""
    if len(raw) < 12:
        raise AssetError(f"{path}: not a glTF binary (.glb): {len(raw)} bytes, the header alone is 12")
    magic, version, length = struct.unpack_from("<III", raw, 0)
    if magic != _GLB_MAGIC:
        raise AssetError(f"{path}: not a glTF binary (.glb): the file does not start with 'glTF'")
    if version != 2:
        raise AssetError(f"{path}: header: glTF binary version {version}; only version 2 is read")
    if length > len(raw):
        raise AssetError(f"{path}: header: length {length} exceeds the file ({len(raw)} bytes)")
    pos, chunks = 12, []
    while pos + 8 <= length:
        clen, ctype = struct.unpack_from("<II", raw, pos)
        if pos + 8 + clen > length:
            raise AssetError(f"{path}: chunk {len(chunks)}: length {clen} at byte {pos} runs past the end ({length} bytes)")
        chunks.append((ctype, raw[pos + 8: pos + 8 + clen]))
        pos += 8 + clen
    if not chunks or chunks[0][0] != _CHUNK_JSON:
        raise AssetError(f"{path}: chunk 0: the first chunk of a .glb must be JSON")
    binary = next((data for ctype, data in chunks[1:] if ctype == _CHUNK_BIN), None)
    return _json(path, chunks[0][1]), binary


def _json(path: Path, data: bytes) -> dict:
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise AssetError(f"{path}: JSON: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise AssetError(f"{path}: JSON syntax error: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except RecursionError:  # json recurses per nesting level; glTF itself nests a handful
        raise AssetError(f"{path}: JSON: arrays or objects nested too deeply to read (hundreds of levels)") from None
    if not isinstance(doc, dict):
        raise AssetError(f"{path}: JSON: the top level must be an object, got {type(doc).__name__}")
    return doc


def _trs(t, r, s) -> np.ndarray:
    x, y, z, w = r
    m = np.eye(4)
    m[:3, :3] = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]) @ np.diag(s)
    m[:3, 3] = t
    return m


def strip_triangles(seq: np.ndarray) -> np.ndarray:
    """Triangle strip -> triangles, the spec's order: triangle i is (v_i, v_{i+1+i%2}, v_{i+2-i%2})."""
    n = len(seq) - 2
    if n <= 0:
        return np.zeros((0, 3), np.int64)
    i = np.arange(n)
    odd = i % 2
    return np.stack([seq[i], seq[i + 1 + odd], seq[i + 2 - odd]], axis=1)


def fan_triangles(seq: np.ndarray) -> np.ndarray:
    """Triangle fan -> triangles, the spec's order: triangle i is (v_{i+1}, v_{i+2}, v_0)."""
    n = len(seq) - 2
    if n <= 0:
        return np.zeros((0, 3), np.int64)
    i = np.arange(n)
    return np.stack([seq[i + 1], seq[i + 2], np.full(n, seq[0])], axis=1)


class _Reader:
    def __init__(self, path: Path, doc: dict, binary: bytes | None, image_cache: dict | None):
        self.path = path
        self.vertex_map = None  # set by primitive()
        self.dir = path.parent
        self.doc = doc
        self.binary = binary
        self.image_cache = image_cache if image_cache is not None else {}
        self._buffers: dict = {}
        self._images: dict = {}
        self._channels: dict = {}
        self._unsupported: dict = {}  # feature -> list of places, one warning each at the end
        used = [e for key in ("extensionsUsed", "extensionsRequired") for e in (doc.get(key) or []) if isinstance(doc.get(key), list)]
        self.quantized = "KHR_mesh_quantization" in used
        self.triangles = 0  # baked so far, against limits.MAX_TRIANGLES

    # -- messages ------------------------------------------------------------
    def fail(self, where: str, msg: str):
        raise AssetError(f"{self.path}: {where}: {msg}" if where else f"{self.path}: {msg}")

    def unsupported(self, feature: str, where: str = "") -> None:
        places = self._unsupported.setdefault(feature, [])
        if where and where not in places:
            places.append(where)

    def extension(self, name: str, where: str = "") -> None:
        """An unsupported extension, wherever it appears (extensionsUsed, a material, a node, ...): one line per file."""
        self.unsupported(f"{name} is not supported ({EXTENSION_EFFECT.get(name, 'ignored')})", where)

    def report(self) -> list:
        lines = []
        for feature, places in self._unsupported.items():
            at = ""
            if places:
                shown = ", ".join(places[:4]) + (f" and {len(places) - 4} more" if len(places) > 4 else "")
                at = f" ({shown})"
            line = f"{self.path}: {feature}{at}"
            warn(line)
            lines.append(line)
        return lines

    # -- JSON access ---------------------------------------------------------
    def array(self, name: str) -> list:
        v = self.doc.get(name, [])
        if not isinstance(v, list):
            self.fail(name, f"expected an array, got {type(v).__name__}")
        return v

    def item(self, name: str, index, where: str) -> dict:
        items = self.array(name)
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(items):
            self.fail(where, f"{index!r} is not an index into {name} ({len(items)} entries)")
        obj = items[index]
        if not isinstance(obj, dict):
            self.fail(f"{name}[{index}]", f"expected an object, got {type(obj).__name__}")
        return obj

    def integer(self, obj: dict, key: str, where: str, default=None, lo=None, hi=None):
        if key not in obj:
            if default is None:
                self.fail(where, f"{key} is required")
            return default
        v = obj[key]
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(f"{where}.{key}", f"expected an integer, got {json.dumps(v)[:40]}")
        if lo is not None and v < lo or hi is not None and v > hi:
            rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
            self.fail(f"{where}.{key}", f"must be {rng}, got {v}")
        return v

    def number(self, obj: dict, key: str, where: str, default: float, lo=None, hi=None) -> float:
        v = obj.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.fail(f"{where}.{key}", f"expected a finite number, got {json.dumps(v)[:40]}")
        if lo is not None and v < lo or hi is not None and v > hi:
            self.fail(f"{where}.{key}", f"must be in [{lo}, {hi}], got {v}")
        return float(v)

    def numbers(self, obj: dict, key: str, where: str, default, n: int, lo=None, hi=None) -> tuple:
        if key not in obj and default is not None:
            return tuple(float(x) for x in default)
        v = obj.get(key, default)
        if not (isinstance(v, list) and len(v) == n and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
            self.fail(f"{where}.{key}", f"expected {n} numbers, got {json.dumps(v)[:60]}")
        if not all(math.isfinite(x) for x in v):
            self.fail(f"{where}.{key}", f"values must be finite, got {v}")
        tol = 1e-4  # exporters write 1.0000001: clip rounding, refuse real excursions
        if lo is not None and any(x < lo - tol for x in v) or hi is not None and any(x > hi + tol for x in v):
            self.fail(f"{where}.{key}", f"values must be in [{lo}, {hi}], got {v}")
        low, high = -math.inf if lo is None else lo, math.inf if hi is None else hi
        return tuple(float(min(max(x, low), high)) for x in v)  # Python floats: np.clip per scalar cost 40 us a number

    def extensions(self, obj: dict, where: str) -> dict:
        ext = obj.get("extensions", {})
        if not isinstance(ext, dict):
            self.fail(f"{where}.extensions", "expected an object")
        return ext

    # -- buffers -------------------------------------------------------------
    def _uri_bytes(self, uri, where: str) -> bytes:
        if not isinstance(uri, str) or not uri:
            self.fail(where, f"expected a URI string, got {json.dumps(uri)[:40]}")
        if uri.startswith("data:"):
            head, sep, payload = uri.partition(",")
            if not sep:
                self.fail(where, "a data URI without ',' before its data")
            if head.endswith(";base64"):
                try:
                    return base64.b64decode(payload, validate=True)
                except (binascii.Error, ValueError) as exc:
                    self.fail(where, f"bad base64 data ({exc})")
            return unquote_to_bytes(payload)
        if "://" in uri.split("?", 1)[0]:
            self.fail(where, f"remote URIs are not fetched: {uri[:80]}")
        p = self._uri_path(uri, where)
        try:
            return p.read_bytes()
        except FileNotFoundError:
            self.fail(where, f"file not found: {p}")
        except OSError as exc:
            self.fail(where, f"cannot read {p} ({exc.strerror or exc})")

    def _uri_path(self, uri: str, where: str) -> Path:
        """The file a relative (percent-encoded) URI names; a NUL in it (raw or as %00) names no file."""
        rel = unquote(uri)
        if "\0" in rel:
            self.fail(where, f"the URI {json.dumps(uri)[:80]} contains a NUL byte; no file has such a name")
        p = Path(rel)
        return p if p.is_absolute() else self.dir / p

    def buffer(self, index: int, where: str) -> bytes:
        if index in self._buffers:
            return self._buffers[index]
        b = self.item("buffers", index, where)
        w = f"buffers[{index}]"
        length = self.integer(b, "byteLength", w, lo=1)
        if "uri" in b:
            data = self._uri_bytes(b["uri"], f"{w}.uri")
        elif index == 0 and self.binary is not None:
            data = self.binary
        else:
            self.fail(w, "has no uri" + (" and is not the .glb's binary chunk" if index else " and the file has no binary chunk"))
        if len(data) < length:
            self.fail(f"{w}.byteLength", f"{length}, but the data has {len(data)} bytes")
        self._buffers[index] = data[:length]
        return self._buffers[index]

    def view(self, index: int, where: str):
        """(bytes of bufferView ``index``, its byteStride or None)."""
        v = self.item("bufferViews", index, where)
        w = f"bufferViews[{index}]"
        bi = self.integer(v, "buffer", w, lo=0)
        data = self.buffer(bi, f"{w}.buffer")
        off = self.integer(v, "byteOffset", w, 0, lo=0)
        length = self.integer(v, "byteLength", w, lo=1)
        stride = self.integer(v, "byteStride", w, 0, lo=4, hi=252) if "byteStride" in v else None
        if stride is not None and stride % 4:
            self.fail(f"{w}.byteStride", f"must be a multiple of 4, got {stride}")
        if off + length > len(data):
            self.fail(f"{w}.byteLength", f"byteOffset {off} + byteLength {length} exceeds buffer {bi} ({len(data)} bytes)")
        return data[off: off + length], stride

    # -- accessors -----------------------------------------------------------
    def _read(self, view_index, off: int, count: int, ctype: int, cols: int, rows: int, where: str, view_where: str):
        dtype, size = COMPONENTS[ctype]
        data, stride = self.view(view_index, view_where)
        col_bytes = rows * size
        col_stride = (col_bytes + 3) // 4 * 4 if cols > 1 else col_bytes  # matrix columns start on 4-byte boundaries
        elem = col_stride * (cols - 1) + col_bytes
        step = stride or elem
        if stride is not None and stride < elem:
            self.fail(where, f"elements of {elem} bytes do not fit bufferView {view_index}'s byteStride {stride}")
        need = off + step * (count - 1) + elem
        if need > len(data):
            self.fail(f"{where}.count", f"{count} (x {elem} bytes, stride {step}, from byte {off}) "
                                        f"exceeds bufferView {view_index} ({len(data)} bytes)")
        a = np.ndarray((count, cols, rows), dtype=dtype, buffer=data, offset=off, strides=(step, col_stride, size))
        return np.ascontiguousarray(a).reshape(count, cols * rows)  # a copy: the buffer's bytes are read-only

    def accessor(self, index, where: str, kinds=None, normalize: bool = True) -> np.ndarray:
        """(count, components) array of accessor ``index``: float32 when normalised or float, else its integer type."""
        acc = self.item("accessors", index, where)
        w = f"accessors[{index}]"
        ctype = self.integer(acc, "componentType", w)
        if ctype not in COMPONENTS:
            self.fail(f"{w}.componentType", f"{ctype} is not a component type ({', '.join(map(str, COMPONENTS))})")
        atype = acc.get("type")
        if not isinstance(atype, str) or atype not in TYPES:  # a list or object is not hashable
            self.fail(f"{w}.type", f"{json.dumps(atype)[:30]} is not an accessor type ({', '.join(TYPES)})")
        if kinds is not None and atype not in kinds:
            self.fail(where, f"accessor {index} is {atype}, expected {' or '.join(kinds)}")
        count = self.integer(acc, "count", w, lo=1)
        cols, rows = TYPES[atype]
        normalized = acc.get("normalized", False)
        if not isinstance(normalized, bool):
            self.fail(f"{w}.normalized", f"expected true or false, got {json.dumps(normalized)[:30]}")
        if normalized and ctype in (5125, 5126):
            self.fail(f"{w}.normalized", "must not be true for FLOAT or UNSIGNED_INT components")
        if "bufferView" in acc:
            off = self.integer(acc, "byteOffset", w, 0, lo=0)
            data = self._read(self.integer(acc, "bufferView", w, lo=0), off, count, ctype, cols, rows, w, f"{w}.bufferView")
        else:
            if acc.get("byteOffset"):
                self.fail(f"{w}.byteOffset", "given without a bufferView")
            limits.MAX_VERTICES.check(count, f"{self.path}: {w}.count", "elements of an accessor without a bufferView")
            data = np.zeros((count, cols * rows), COMPONENTS[ctype][0])
        if "sparse" in acc:
            data = self._sparse(acc["sparse"], data, ctype, cols, rows, f"{w}.sparse")
        if normalize and (normalized or ctype == 5126):
            return _to_float(data, ctype, normalized)
        return data

    def _sparse(self, sp, data: np.ndarray, ctype: int, cols: int, rows: int, w: str) -> np.ndarray:
        if not isinstance(sp, dict):
            self.fail(w, "expected an object")
        n = self.integer(sp, "count", w, lo=1)
        ind, val = sp.get("indices"), sp.get("values")
        if not isinstance(ind, dict) or not isinstance(val, dict):
            self.fail(w, "needs indices and values objects")
        ictype = self.integer(ind, "componentType", f"{w}.indices")
        if ictype not in (5121, 5123, 5125):
            self.fail(f"{w}.indices.componentType", f"must be 5121, 5123 or 5125 (unsigned), got {ictype}")
        idx = self._read(self.integer(ind, "bufferView", f"{w}.indices", lo=0), self.integer(ind, "byteOffset", f"{w}.indices", 0, lo=0),
                         n, ictype, 1, 1, f"{w}.indices", f"{w}.indices.bufferView")[:, 0].astype(np.int64)
        if idx.max() >= len(data):
            self.fail(f"{w}.indices", f"index {int(idx.max())} out of range for {len(data)} elements")
        if np.any(np.diff(idx) <= 0):
            self.fail(f"{w}.indices", "must be strictly increasing")
        vals = self._read(self.integer(val, "bufferView", f"{w}.values", lo=0), self.integer(val, "byteOffset", f"{w}.values", 0, lo=0),
                          n, ctype, cols, rows, f"{w}.values", f"{w}.values.bufferView")
        out = data.copy()
        out[idx] = vals
        return out

    # -- images and textures -------------------------------------------------
    def image(self, index: int, where: str):
        """(H,W,4) uint8 RGBA of images[index], or None (warned) when it cannot be decoded."""
        if index in self._images:
            return self._images[index]
        im = self.item("images", index, where)
        w = f"images[{index}]"
        key = None
        if "uri" in im:
            uri = im["uri"]
            if isinstance(uri, str) and not uri.startswith("data:") and "://" not in uri:
                p = self._uri_path(uri, f"{w}.uri")
                try:
                    key = str(p.resolve()) if p.exists() else None
                    found = p.is_file()
                except OSError as exc:  # a name too long, a loop of links
                    self.fail(f"{w}.uri", f"cannot read {p} ({exc.strerror or exc})")
                if key is not None and key in self.image_cache:
                    self._images[index] = self.image_cache[key]
                    return self._images[index]
                if not found:
                    warn(f"{self.path}: {w}.uri: texture file not found: {p}; using a neutral default")
                    self._images[index] = None
                    return None
                img = self._decode_file(p, w)
            else:
                data = self._uri_bytes(uri, f"{w}.uri")
                mime = uri[5:].split(";", 1)[0].split(",", 1)[0] if uri.startswith("data:") else ""
                img = self._decode_bytes(data, im.get("mimeType", mime), w)
        elif "bufferView" in im:
            data, _ = self.view(self.integer(im, "bufferView", w, lo=0), f"{w}.bufferView")
            img = self._decode_bytes(data, im.get("mimeType", ""), w)
        else:
            self.fail(w, "needs a uri or a bufferView")
        if img is not None:
            img = _rgba(img)
        if key is not None:
            self.image_cache[key] = img
        self._images[index] = img
        return img

    def _decode_file(self, p: Path, w: str):
        try:
            return load_ldr(p)
        except AssetError as exc:
            warn(f"{self.path}: {w}: {exc}; using a neutral default")
            return None

    def _decode_bytes(self, data: bytes, mime, w: str):
        suffix = IMAGE_SUFFIX.get(str(mime).lower())
        if suffix is None:
            if data[:8] == b"\x89PNG\r\n\x1a\n":
                suffix = ".png"
            elif data[:3] == b"\xff\xd8\xff":
                suffix = ".jpg"
            elif data[:4] == b"RIFF" and data[8:12] == b"WEBP":
                suffix = ".webp"
            else:
                self.unsupported(f"images of type {mime or 'unknown'} are not decoded; their textures use neutral defaults", w)
                return None
        with tempfile.TemporaryDirectory(prefix="wgpu-cars-gltf-") as tmp:  # the same decoder and checks as image files
            p = Path(tmp) / f"image{suffix}"
            p.write_bytes(data)
            try:
                return load_ldr(p)
            except AssetError as exc:
                warn(f"{self.path}: {w}: {str(exc).replace(str(p), 'embedded image')}; using a neutral default")
                return None

    def channel(self, index: int, ch: int, img: np.ndarray) -> tuple:
        """(name, grey image) of one channel of images[index] (our single-channel slots read R)."""
        k = (index, ch)
        if k not in self._channels:
            grey = np.ascontiguousarray(np.repeat(img[:, :, ch: ch + 1], 3, axis=2))
            self._channels[k] = (f"{self.path}#images[{index}]#{'RGBA'[ch]}", grey)
        return self._channels[k]

    def sampler(self, index, where: str) -> Sampler:
        if index is None:
            return Sampler()
        s = self.item("samplers", index, where)
        w = f"samplers[{index}]"
        kw = {}
        for key, axis in (("wrapS", "wrap_u"), ("wrapT", "wrap_v")):
            v = self.integer(s, key, w, 10497)
            if v not in WRAP:
                self.fail(f"{w}.{key}", f"{v} is not a wrap mode (33071 clamp, 33648 mirrored repeat, 10497 repeat)")
            kw[axis] = WRAP[v]
        if "magFilter" in s:
            v = self.integer(s, "magFilter", w)
            if v not in MAG:
                self.fail(f"{w}.magFilter", f"{v} is not a magnification filter (9728, 9729)")
            kw["mag_filter"] = MAG[v]
        if "minFilter" in s:
            v = self.integer(s, "minFilter", w)
            if v not in MIN:
                self.fail(f"{w}.minFilter", f"{v} is not a minification filter (9728, 9729, 9984-9987)")
            kw["min_filter"], kw["mipmap_filter"], kw["mipmaps"] = MIN[v]
        return Sampler(**kw)

    def texture_info(self, info, where: str):
        """(image index, image, texcoord, 2x3 transform or None, Sampler) for a textureInfo, or None."""
        if not isinstance(info, dict):
            self.fail(where, "expected a textureInfo object")
        ti = self.integer(info, "index", where, lo=0)
        tex = self.item("textures", ti, f"{where}.index")
        tw = f"textures[{ti}]"
        text = self.extensions(tex, tw)
        source = None
        if "EXT_texture_webp" in text and isinstance(text["EXT_texture_webp"], dict):
            source = self.integer(text["EXT_texture_webp"], "source", f"{tw}.extensions.EXT_texture_webp", lo=0)
        if "KHR_texture_basisu" in text:
            self.extension("KHR_texture_basisu", tw)
        if source is None and "source" in tex:
            source = self.integer(tex, "source", tw, lo=0)
        if source is None:
            self.unsupported("textures without a PNG, JPEG or WebP source use neutral defaults", tw)
            return None
        img = self.image(source, f"{tw}.source")
        if img is None:
            return None
        texcoord = self.integer(info, "texCoord", where, 0, lo=0)
        transform = None
        ext = self.extensions(info, where)
        if "KHR_texture_transform" in ext:
            t = ext["KHR_texture_transform"]
            tw2 = f"{where}.extensions.KHR_texture_transform"
            if not isinstance(t, dict):
                self.fail(tw2, "expected an object")
            transform = uv_transform_matrix(self.numbers(t, "offset", tw2, [0.0, 0.0], 2), self.number(t, "rotation", tw2, 0.0),
                                            self.numbers(t, "scale", tw2, [1.0, 1.0], 2))
            texcoord = self.integer(t, "texCoord", tw2, texcoord, lo=0)
        if texcoord > 1:
            self.unsupported(f"texCoord {texcoord} (only TEXCOORD_0 and TEXCOORD_1 are read; TEXCOORD_0 is used)", where)
            texcoord = 0
        return source, img, texcoord, transform, self.sampler(tex.get("sampler"), f"{tw}.sampler")

    # -- materials -----------------------------------------------------------
    def material(self, index: int) -> Material:
        m = self.item("materials", index, f"materials[{index}]")
        w = f"materials[{index}]"
        name = m.get("name") if isinstance(m.get("name"), str) and m.get("name") else f"material_{index}"
        kw: dict = {"name": name, "source": f"{self.path}:{w}"}
        textures: dict = {}
        pbr = m.get("pbrMetallicRoughness", {})
        if not isinstance(pbr, dict):
            self.fail(f"{w}.pbrMetallicRoughness", "expected an object")
        pw = f"{w}.pbrMetallicRoughness"
        kw["base_color"] = self.numbers(pbr, "baseColorFactor", pw, [1.0, 1.0, 1.0, 1.0], 4, 0.0, 1.0)
        kw["metallic"] = self.number(pbr, "metallicFactor", pw, 1.0, 0.0, 1.0)
        kw["roughness"] = self.number(pbr, "roughnessFactor", pw, 1.0, 0.0, 1.0)

        def ref(name_, img, info, channel=0):
            _, _, texcoord, transform, sampler = info
            return TextureRef(name_, img, channel, {}, texcoord, transform, sampler)

        if "baseColorTexture" in pbr and (info := self.texture_info(pbr["baseColorTexture"], f"{pw}.baseColorTexture")):
            textures["base_color"] = ref(f"{self.path}#images[{info[0]}]", info[1], info)
        mr = occ = None
        if "metallicRoughnessTexture" in pbr:
            mr = self.texture_info(pbr["metallicRoughnessTexture"], f"{pw}.metallicRoughnessTexture")
        if "occlusionTexture" in m:
            occ_info = m["occlusionTexture"]
            occ = self.texture_info(occ_info, f"{w}.occlusionTexture")
            kw["occlusion_strength"] = self.number(occ_info, "strength", f"{w}.occlusionTexture", 1.0, 0.0, 1.0)
        if mr and occ and mr[0] == occ[0]:  # one ORM image: the renderer's packed ARM texture (R = AO, G = roughness, B = metallic)
            name_ = f"{self.path}#images[{mr[0]}]"
            textures["ao"] = ref(name_, occ[1], occ, 0)
            textures["roughness"] = ref(name_, mr[1], mr, 1)
            textures["metallic"] = ref(name_, mr[1], mr, 2)
        else:
            if mr:
                textures["roughness"] = ref(*self.channel(mr[0], 1, mr[1]), mr)
                textures["metallic"] = ref(*self.channel(mr[0], 2, mr[1]), mr)
            if occ:
                textures["ao"] = ref(*self.channel(occ[0], 0, occ[1]), occ)
        if "normalTexture" in m:
            info = self.texture_info(m["normalTexture"], f"{w}.normalTexture")
            kw["normal_scale"] = self.number(m["normalTexture"], "scale", f"{w}.normalTexture", 1.0)
            if info:
                textures["normal"] = ref(f"{self.path}#images[{info[0]}]", info[1], info)
        kw["emissive"] = self.numbers(m, "emissiveFactor", w, [0.0, 0.0, 0.0], 3, 0.0, None)  # > 1 read as written
        if "emissiveTexture" in m and (info := self.texture_info(m["emissiveTexture"], f"{w}.emissiveTexture")):
            textures["emissive"] = ref(f"{self.path}#images[{info[0]}]", info[1], info)

        mode = m.get("alphaMode", "OPAQUE")
        if mode not in ("OPAQUE", "MASK", "BLEND"):
            self.fail(f"{w}.alphaMode", f"{json.dumps(mode)[:30]} is not OPAQUE, MASK or BLEND")
        kw["alpha_mode"] = mode.lower()
        if mode == "MASK":
            kw["alpha_cutoff"] = self.number(m, "alphaCutoff", w, 0.5, 0.0, None)
        ds = m.get("doubleSided", False)
        if not isinstance(ds, bool):
            self.fail(f"{w}.doubleSided", f"expected true or false, got {json.dumps(ds)[:30]}")
        kw["double_sided"] = ds

        ext = self.extensions(m, w)
        ew = f"{w}.extensions"
        if "KHR_materials_emissive_strength" in ext:
            kw["emissive_strength"] = self.number(ext["KHR_materials_emissive_strength"], "emissiveStrength",
                                                  f"{ew}.KHR_materials_emissive_strength", 1.0, 0.0, None)
        if "KHR_materials_unlit" in ext:
            kw["unlit"] = True
        ior = 1.5
        if "KHR_materials_ior" in ext:
            iw = f"{ew}.KHR_materials_ior"
            if not isinstance(ext["KHR_materials_ior"], dict):
                self.fail(iw, "expected an object")
            ior = self.number(ext["KHR_materials_ior"], "ior", iw, 1.5, 0.0, None)
            if 0.0 < ior < 1.0:
                self.fail(f"{iw}.ior", f"must be 0 or at least 1 (KHR_materials_ior), got {ior:g}")
        # F0 of the dielectric part from the ior; ior 0 is the specular-glossiness conversion's F0 = 1 (KHR_materials_specular)
        f0 = ((ior - 1.0) / (ior + 1.0)) ** 2 if ior >= 1.0 else 1.0
        level = min(f0 / 0.08, 1.0)
        weight, spec_color, spec_tex = 1.0, (1.0, 1.0, 1.0), False
        if "KHR_materials_specular" in ext:
            sp = ext["KHR_materials_specular"]
            sw = f"{ew}.KHR_materials_specular"
            if not isinstance(sp, dict):
                self.fail(sw, "expected an object")
            spec_color = self.numbers(sp, "specularColorFactor", sw, [1.0, 1.0, 1.0], 3, 0.0, None)
            weight = self.number(sp, "specularFactor", sw, 1.0, 0.0, 1.0)
            if "specularColorTexture" in sp and (info := self.texture_info(sp["specularColorTexture"], f"{sw}.specularColorTexture")):
                textures["specular_color"] = ref(f"{self.path}#images[{info[0]}]", info[1], info)
                spec_tex = True
            if "specularTexture" in sp and (info := self.texture_info(sp["specularTexture"], f"{sw}.specularTexture")):
                textures["specular_weight"] = ref(*self.channel(info[0], 3, info[1]), info)
                spec_tex = True
        # what the level (F0 up to 0.08) cannot hold goes into the specular colour
        tint = f0 / (0.08 * level) if level > 0.0 else 1.0
        color = tuple(min(c * tint, MAX_SPECULAR_COLOR) for c in spec_color)
        kw["specular"] = float(np.clip(level, 0.0, 1.0))
        if spec_tex or weight != 1.0 or any(abs(c - 1.0) > 1e-6 for c in color):
            kw["specular_color"] = SpecularColor(color, weight)
        self.layers(m, ext, ew, w, textures, ref, ior, kw)
        for key in ext:
            if key not in SUPPORTED_EXTENSIONS:
                self.extension(key, w)

        _fold_uv_transforms(kw, textures)
        kw["textures"] = textures
        try:
            return Material(**kw)
        except ValueError as exc:
            self.fail(w, str(exc))

    def layers(self, m: dict, ext: dict, ew: str, w: str, textures: dict, ref, ior: float, kw: dict) -> None:
        """KHR_materials_clearcoat, _sheen, _transmission and _volume into ``kw`` (Material's layers) and ``textures``."""

        def obj(name):
            o = ext[name]
            if not isinstance(o, dict):
                self.fail(f"{ew}.{name}", "expected an object")
            return o, f"{ew}.{name}"

        def tex(o, key, where, slot, channel=None):
            if key in o and (info := self.texture_info(o[key], f"{where}.{key}")):
                if channel is None:
                    textures[slot] = ref(f"{self.path}#images[{info[0]}]", info[1], info)
                else:
                    textures[slot] = ref(*self.channel(info[0], channel, info[1]), info)

        if "KHR_materials_clearcoat" in ext:
            o, cw = obj("KHR_materials_clearcoat")
            factor = self.number(o, "clearcoatFactor", cw, 0.0, 0.0, 1.0)
            rough = self.number(o, "clearcoatRoughnessFactor", cw, 0.0, 0.0, 1.0)
            scale = 1.0
            if "clearcoatNormalTexture" in o:
                nt = o["clearcoatNormalTexture"]
                scale = self.number(nt, "scale", f"{cw}.clearcoatNormalTexture", 1.0) if isinstance(nt, dict) else 1.0
            if factor > 0.0:  # a factor of 0 disables the layer (the extension)
                kw["clearcoat"] = Clearcoat(factor, rough, scale)
                tex(o, "clearcoatTexture", cw, "clearcoat", 0)
                tex(o, "clearcoatRoughnessTexture", cw, "clearcoat_roughness", 1)
                tex(o, "clearcoatNormalTexture", cw, "clearcoat_normal")
        if "KHR_materials_sheen" in ext:
            o, shw = obj("KHR_materials_sheen")
            color = self.numbers(o, "sheenColorFactor", shw, [0.0, 0.0, 0.0], 3, 0.0, 1.0)
            rough = self.number(o, "sheenRoughnessFactor", shw, 0.0, 0.0, 1.0)
            if max(color) > 0.0:  # a colour of 0 disables the layer
                kw["sheen"] = Sheen(color, rough)
                tex(o, "sheenColorTexture", shw, "sheen_color")
                tex(o, "sheenRoughnessTexture", shw, "sheen_roughness", 3)
        if "KHR_materials_transmission" in ext:
            o, tw = obj("KHR_materials_transmission")
            factor = self.number(o, "transmissionFactor", tw, 0.0, 0.0, 1.0)
            t = {"factor": factor, "ior": ior if ior >= 1.0 else 1.0}
            if "KHR_materials_volume" in ext:
                vo, vw = obj("KHR_materials_volume")
                t["thickness"] = self.number(vo, "thicknessFactor", vw, 0.0, 0.0, None)
                t["attenuation_color"] = self.numbers(vo, "attenuationColor", vw, [1.0, 1.0, 1.0], 3, 0.0, 1.0)
                dist = vo.get("attenuationDistance", math.inf)
                if dist != math.inf:
                    dist = self.number(vo, "attenuationDistance", vw, math.inf, 0.0, None)
                    if dist <= 0.0:
                        self.fail(f"{vw}.attenuationDistance", f"must be > 0, got {dist:g}")
                t["attenuation_distance"] = dist
                tex(vo, "thicknessTexture", vw, "thickness", 1)
            if factor > 0.0:
                kw["transmission"] = Transmission(**t)
                tex(o, "transmissionTexture", tw, "transmission", 0)
            elif "thickness" in textures:
                del textures["thickness"]
        elif "KHR_materials_volume" in ext:
            self.unsupported("KHR_materials_volume without KHR_materials_transmission (no light enters the volume: no effect)", w)

    # -- meshes ----------------------------------------------------------------
    def attribute_type(self, name: str, index, where: str) -> None:
        """Refuse a component type the specification does not allow for the attribute (module docstring)."""
        semantic = name.split("_", 1)[0] if name.startswith(("TEXCOORD_", "COLOR_", "JOINTS_", "WEIGHTS_")) else name
        allowed = ATTRIBUTE_TYPES.get(semantic)
        if allowed is None:
            return
        acc = self.item("accessors", index, where)
        got = (acc.get("componentType"), acc.get("normalized", False))
        extra = QUANTIZED_TYPES.get(semantic, set())
        if got in allowed or self.quantized and got in extra:
            return
        ok = allowed | (extra if self.quantized else set())
        names = ", ".join(_type_name(*t) for t in sorted(ok, key=lambda t: (t[0] != 5126, t)))
        hint = (" (KHR_mesh_quantization allows it, but the file does not use that extension: add it to extensionsUsed and "
                "extensionsRequired)") if got in extra and not self.quantized else ""
        self.fail(where, f"accessor {index} is {_type_name(*got)}; glTF 2.0 allows {names} for {name}{hint}")

    def primitive(self, prim, where: str, matrix: np.ndarray, materials) -> MeshData | None:
        if not isinstance(prim, dict):
            self.fail(where, "expected an object")
        mode = self.integer(prim, "mode", where, 4)
        if mode not in MODES:
            self.fail(f"{where}.mode", f"{mode} is not a primitive mode (0-6)")
        if mode < 4:
            self.unsupported("points and lines are not drawn; skipped", f"{where} ({MODES[mode]})")
            return None
        attrs = prim.get("attributes")
        if not isinstance(attrs, dict):
            self.fail(f"{where}.attributes", "expected an object")
        aw = f"{where}.attributes"
        if "POSITION" not in attrs:
            self.fail(aw, "no POSITION")
        pos = self.accessor(attrs["POSITION"], f"{aw}.POSITION", ("VEC3",)).astype(np.float64)
        self.attribute_type("POSITION", attrs["POSITION"], f"{aw}.POSITION")
        n = len(pos)

        def attribute(name, kinds):
            if name not in attrs:
                return None
            a = self.accessor(attrs[name], f"{aw}.{name}", kinds)
            self.attribute_type(name, attrs[name], f"{aw}.{name}")
            if len(a) != n:
                self.fail(f"{aw}.{name}", f"{len(a)} elements, but POSITION has {n}")
            return a.astype(np.float64)

        normals = attribute("NORMAL", ("VEC3",))
        tangents = attribute("TANGENT", ("VEC4",))
        uv0 = attribute("TEXCOORD_0", ("VEC2",))
        uv1 = attribute("TEXCOORD_1", ("VEC2",))
        colors = None
        if "COLOR_0" in attrs:
            acc = self.item("accessors", attrs["COLOR_0"], f"{aw}.COLOR_0")
            c = self.accessor(attrs["COLOR_0"], f"{aw}.COLOR_0", ("VEC3", "VEC4"), normalize=False)
            self.attribute_type("COLOR_0", attrs["COLOR_0"], f"{aw}.COLOR_0")
            colors = _to_float(c, acc.get("componentType"), True)  # the spec: COLOR_0 integers are normalised
            if len(colors) != n:
                self.fail(f"{aw}.COLOR_0", f"{len(colors)} elements, but POSITION has {n}")
        for key in attrs:
            if key.startswith("TEXCOORD_") and key not in ("TEXCOORD_0", "TEXCOORD_1"):
                self.unsupported("TEXCOORD_2 and above are not read", f"{aw}.{key}")
            elif key.startswith("COLOR_") and key != "COLOR_0":
                self.unsupported("COLOR_1 and above are not read", f"{aw}.{key}")
        for key in self.extensions(prim, where):
            if key not in SUPPORTED_EXTENSIONS:
                self.extension(key, where)

        if "indices" in prim:
            idx = self.accessor(prim["indices"], f"{where}.indices", ("SCALAR",), normalize=False)
            ictype = self.item("accessors", prim["indices"], f"{where}.indices").get("componentType")
            if ictype not in (5121, 5123, 5125):
                self.fail(f"{where}.indices", f"accessor {prim['indices']} has componentType {ictype}; indices must be 5121, 5123 or 5125")
            seq = idx[:, 0].astype(np.int64)
            if len(seq) and seq.max() >= n:
                self.fail(f"{where}.indices", f"index {int(seq.max())} out of range for {n} vertices")
        else:
            seq = np.arange(n, dtype=np.int64)
        if mode == 4:
            if len(seq) % 3:
                self.fail(f"{where}.indices" if "indices" in prim else f"{aw}.POSITION",
                          f"{len(seq)} vertices is not a whole number of triangles")
            tri = seq.reshape(-1, 3)
        elif mode == 5:
            tri = strip_triangles(seq)
        else:
            tri = fan_triangles(seq)
        if not len(tri):
            return None
        self.triangles += len(tri)  # every node's copy is baked: counted before it is made
        limits.MAX_TRIANGLES.check(self.triangles, f"{self.path}: {where}", "triangles baked from the file's nodes so far",
                                   "use fewer nodes or simpler meshes")

        # the material decides which UV set computed tangents follow (its normal texture's)
        mi = prim.get("material")
        mat = materials(mi, where) if mi is not None else None
        normal_ref = mat.textures.get("normal") if mat is not None else None
        self.vertex_map = None  # which file vertex each mesh vertex is (gltf_rig reads skin and morph data by it)
        if normals is None:  # the spec: flat normals; corners are split so every face has its own
            flat = tri.reshape(-1)
            self.vertex_map = flat
            pos, uv0, uv1, colors, tangents = (None if a is None else a[flat] for a in (pos, uv0, uv1, colors, tangents))
            tri = np.arange(len(flat), dtype=np.int64).reshape(-1, 3)
            fn = np.cross(pos[tri[:, 1]] - pos[tri[:, 0]], pos[tri[:, 2]] - pos[tri[:, 0]])
            normals = np.repeat(fn, 3, axis=0)
        m3 = matrix[:3, :3]
        det = float(np.linalg.det(m3))
        wpos = pos @ m3.T + matrix[:3, 3]
        wnrm = normals @ np.linalg.inv(m3) if abs(det) > 1e-300 else normals
        if det < 0:
            tri = tri[:, ::-1]  # a mirroring node keeps outward faces
        if tangents is None and normal_ref is not None and normal_ref.texcoord == 1 and uv1 is not None:
            n_unit = vertex_normals(wpos, tri) if not np.all(np.isfinite(wnrm)) else wnrm
            t, b = compute_tangents(wpos, n_unit, _obj_v(uv1), tri)
            handed = np.sign(np.sum(np.cross(n_unit, t) * b, axis=1))
            tangents = np.concatenate([t, np.where(handed < 0, -1.0, 1.0)[:, None]], axis=1)
        elif tangents is not None:
            tangents = np.concatenate([tangents[:, :3] @ m3.T, tangents[:, 3:4] * (1.0 if det >= 0 else -1.0)], axis=1)
        if not np.all(np.isfinite(wpos)):
            self.fail(f"{aw}.POSITION", "contains NaN or Inf")
        try:
            return MeshData.build(wpos, tri, wnrm, uv0, colors=colors, uvs1=uv1, tangents=tangents, uv_origin="top")
        except ValueError as exc:
            self.fail(where, str(exc))

    # -- the scene -------------------------------------------------------------
    def root_nodes(self) -> list:
        scenes = self.array("scenes")
        nodes = self.array("nodes")
        if "scene" in self.doc:
            si = self.doc["scene"]
            sc = self.item("scenes", si, "scene")
        elif scenes:
            si, sc = 0, self.item("scenes", 0, "scenes[0]")
        else:
            children = {c for nd in nodes if isinstance(nd, dict) for c in nd.get("children", []) if isinstance(c, int)}
            return [i for i in range(len(nodes)) if i not in children]
        if len(scenes) > 1:
            self.unsupported(f"{len(scenes)} scenes: only scene {si} (the default) is loaded")
        roots = sc.get("nodes", [])
        if not isinstance(roots, list):
            self.fail(f"scenes[{si}].nodes", "expected an array of node indices")
        for k, r in enumerate(roots):
            self.item("nodes", r, f"scenes[{si}].nodes[{k}]")
        return roots

    def node_matrix(self, nd: dict, w: str) -> np.ndarray | None:
        """The node's local matrix, or None for the identity (no matrix and no TRS: nothing to multiply)."""
        if not ("matrix" in nd or "translation" in nd or "rotation" in nd or "scale" in nd):
            return None
        if "matrix" in nd:
            v = self.numbers(nd, "matrix", w, None, 16)
            return np.array(v, dtype=np.float64).reshape(4, 4).T  # column-major
        t = self.numbers(nd, "translation", w, [0.0, 0.0, 0.0], 3)
        r = self.numbers(nd, "rotation", w, [0.0, 0.0, 0.0, 1.0], 4)
        s = self.numbers(nd, "scale", w, [1.0, 1.0, 1.0], 3)
        qn = math.sqrt(sum(x * x for x in r))
        if qn < 1e-12:
            self.fail(f"{w}.rotation", "a zero quaternion is not a rotation")
        return _trs(t, tuple(x / qn for x in r), s)

    def walk(self):
        """Yield (node index, node, world matrix) in depth-first scene order, once per node: linear in the nodes.

        Cycles and nodes with two parents are errors; so is a hierarchy deeper than ``limits.MAX_NODE_DEPTH``
        levels (each level multiplies one more matrix into every vertex below it)."""
        cap = limits.MAX_NODE_DEPTH.value
        stack = [(r, np.eye(4), 1, None) for r in reversed(self.root_nodes())]
        parent_of: dict = {}  # node -> the node it was reached from (None for a root): ancestors without copying paths
        while stack:
            i, parent, level, up = stack.pop()
            w = f"nodes[{i}]"
            if i in parent_of:
                a = up
                while a is not None and a != i:  # is i an ancestor of the node that lists it? once, then fail
                    a = parent_of[a]
                if a == i:
                    self.fail(f"nodes[{up}].children", f"node {i} is its own ancestor")
                self.fail(w, "has more than one parent (the node hierarchy must be a forest)")
            if level > cap:
                limits.MAX_NODE_DEPTH.check(level, f"{self.path}: {w}", "the node hierarchy is deeper than the cap",
                                            "flatten the hierarchy")
            parent_of[i] = up
            nd = self.item("nodes", i, w)
            local = self.node_matrix(nd, w)
            world = parent if local is None else parent @ local
            yield i, nd, world
            kids = nd.get("children", [])
            if not isinstance(kids, list):
                self.fail(f"{w}.children", "expected an array of node indices")
            for k, c in reversed(list(enumerate(kids))):
                self.item("nodes", c, f"{w}.children[{k}]")
                stack.append((c, world, level + 1, i))


def _to_float(a: np.ndarray, ctype, normalized: bool) -> np.ndarray:
    """Accessor data as float32; normalised integers as the spec maps them."""
    if ctype == 5126 or not normalized:
        return a.astype(np.float32)
    bits = COMPONENTS[ctype][1] * 8
    if ctype in (5120, 5122):  # signed: max(c / (2^(b-1) - 1), -1)
        return np.maximum(a.astype(np.float64) / (2 ** (bits - 1) - 1), -1.0).astype(np.float32)
    return (a.astype(np.float64) / (2 ** bits - 1)).astype(np.float32)


def _obj_v(uv: np.ndarray) -> np.ndarray:
    out = np.array(uv, dtype=np.float64, copy=True)
    out[:, 1] = 1.0 - out[:, 1]
    return out


def _rgba(img: np.ndarray) -> np.ndarray:
    c = img.shape[2]
    if c == 4:
        return np.ascontiguousarray(img)
    if c == 3:
        return np.ascontiguousarray(np.concatenate([img, np.full(img.shape[:2] + (1,), 255, np.uint8)], axis=2))
    grey = np.repeat(img[:, :, :1], 3, axis=2)
    alpha = img[:, :, 1:2] if c == 2 else np.full(img.shape[:2] + (1,), 255, np.uint8)
    return np.ascontiguousarray(np.concatenate([grey, alpha], axis=2))


def _fold_uv_transforms(kw: dict, textures: dict) -> None:
    """When every map has the same transform without rotation, it becomes the material-wide uv_scale/uv_offset.

    The G-buffer shader applies ``uv * uv_scale + uv_offset`` to every map
    today, which is exactly such a transform; ``Material.uv_matrix`` gives the
    same matrix either way.
    """
    mats = {ref.transform for ref in textures.values()}
    if len(mats) != 1 or None in mats:
        return
    (a, b, ou), (c, d, ov) = next(iter(mats))
    if b != 0.0 or c != 0.0:
        return
    kw["uv_scale"], kw["uv_offset"] = (a, d), (ou, ov)
    for ref in textures.values():
        ref.transform = None


def _camera(reader: _Reader, cam: dict, ci: int, world: np.ndarray, bounds) -> Camera | None:
    w = f"cameras[{ci}]"
    kind = cam.get("type")
    if kind == "orthographic":
        reader.unsupported("orthographic cameras are not supported; ignored", w)
        return None
    if kind != "perspective":
        reader.fail(f"{w}.type", f"{json.dumps(kind)[:30]} is not perspective or orthographic")
    p = cam.get("perspective")
    if not isinstance(p, dict):
        reader.fail(f"{w}.perspective", "expected an object")
    pw = f"{w}.perspective"
    if "yfov" not in p or "znear" not in p:
        reader.fail(pw, "needs yfov and znear")
    yfov = reader.number(p, "yfov", pw, 0.0)
    znear = reader.number(p, "znear", pw, 0.0)
    if yfov <= 0 or znear <= 0:
        reader.fail(pw, f"yfov and znear must be > 0, got {yfov}, {znear}")
    pos = world[:3, 3]
    fwd = world[:3, :3] @ np.array([0.0, 0.0, -1.0])
    up = world[:3, :3] @ np.array([0.0, 1.0, 0.0])
    if np.linalg.norm(fwd) < 1e-12 or np.linalg.norm(np.cross(fwd, up)) < 1e-12:
        reader.fail(f"cameras[{ci}]", "its node's transform collapses the view direction")
    fwd /= np.linalg.norm(fwd)
    lo, hi = bounds
    center = (lo + hi) * 0.5
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    reach = float(np.max(np.linalg.norm(corners - pos, axis=1)))
    far = reader.number(p, "zfar", pw, 0.0) if "zfar" in p else max(2.0 * reach, 1000.0 * znear)
    if far <= znear:
        reader.fail(f"{pw}.zfar", f"must be > znear ({znear}), got {far}")
    dist = max(float(np.dot(center - pos, fwd)), znear * 10.0, 1e-3)  # the look-at target (the viewer's orbit pivot)
    return Camera(position=tuple(pos), target=tuple(pos + fwd * dist), up=tuple(up / np.linalg.norm(up)),
                  fov_y=float(np.clip(math.degrees(yfov), 0.1, 179.0)), near=znear, far=far)


def _light(reader: _Reader, li: int, world: np.ndarray) -> Light:
    ext = reader.extensions(reader.doc, "").get("KHR_lights_punctual", {})
    lights = ext.get("lights", []) if isinstance(ext, dict) else []
    w = f"extensions.KHR_lights_punctual.lights[{li}]"
    if isinstance(li, bool) or not isinstance(li, int) or not 0 <= li < len(lights) or not isinstance(lights[li], dict):
        reader.fail(w, f"no such light ({len(lights)} defined)")
    d = lights[li]
    kind = d.get("type")
    if kind not in ("directional", "point", "spot"):
        reader.fail(f"{w}.type", f"{json.dumps(kind)[:30]} is not directional, point or spot")
    color = reader.numbers(d, "color", w, [1.0, 1.0, 1.0], 3, 0.0, None)
    intensity = reader.number(d, "intensity", w, 1.0, 0.0, None)  # lux / candela, as they stand (module docstring)
    kw = {"kind": kind, "color": color, "intensity": intensity, "name": d.get("name") if isinstance(d.get("name"), str) else f"light{li}"}
    kw["position"] = tuple(world[:3, 3])
    direction = world[:3, :3] @ np.array([0.0, 0.0, -1.0])
    if kind != "point":
        if np.linalg.norm(direction) < 1e-12:
            reader.fail(w, "its node's transform collapses the light's direction")
        kw["direction"] = tuple(direction / np.linalg.norm(direction))
    kw["cast_shadows"] = kind == "directional"
    if kind != "directional":
        if "range" in d:
            kw["range"] = reader.number(d, "range", w, 1.0)
            if kw["range"] <= 0:
                reader.fail(f"{w}.range", f"must be > 0, got {kw['range']}")
        else:
            kw["range"] = max(math.sqrt(max(color) * intensity / RANGE_IRRADIANCE), 1e-3)
    if kind == "spot":
        s = d.get("spot", {})
        if not isinstance(s, dict):
            reader.fail(f"{w}.spot", "expected an object")
        inner = math.degrees(reader.number(s, "innerConeAngle", f"{w}.spot", 0.0, 0.0, math.pi / 2))
        outer = math.degrees(reader.number(s, "outerConeAngle", f"{w}.spot", math.pi / 4, 0.0, math.pi / 2))
        if inner > outer:
            reader.fail(f"{w}.spot", f"innerConeAngle ({math.radians(inner):g}) must not exceed outerConeAngle ({math.radians(outer):g})")
        if outer > MAX_SPOT_DEG:
            reader.unsupported(f"spot cones wider than {MAX_SPOT_DEG:g} degrees are narrowed to {MAX_SPOT_DEG:g}", w)
            outer, inner = MAX_SPOT_DEG, min(inner, MAX_SPOT_DEG)
        kw["inner_angle"], kw["outer_angle"] = inner, outer
    try:
        return Light(**kw)
    except ValueError as exc:
        reader.fail(w, str(exc))


def _node_class(r: _Reader, nd: dict, w: str, inherited):
    """A node's semantic class: its ``extras.class`` (a string), else its nearest ancestor's (``inherited``), else None."""
    extras = nd.get("extras")
    if not isinstance(extras, dict) or "class" not in extras:
        return inherited
    label = extras["class"]
    if not isinstance(label, str) or not label.strip() or len(label) > MAX_CLASS_NAME or not label.isprintable():
        r.fail(f"{w}.extras.class", f"expected a class name (a non-empty string of at most {MAX_CLASS_NAME} printable characters), "
                                    f"got {json.dumps(label)[:40]}")
    return label


def load_gltf(path, image_cache: dict | None = None) -> Model:
    """A :class:`Model` from a ``.gltf`` or ``.glb`` file (see the module docstring for what is read)."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise AssetError(f"{path}: file not found") from None
    except OSError as exc:
        raise AssetError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if raw[:4] == b"glTF":
        doc, binary = _glb_chunks(path, raw)
    elif path.suffix.lower() == ".glb":
        raise AssetError(f"{path}: not a glTF binary (.glb): the file does not start with 'glTF'")
    else:
        doc, binary = _json(path, raw), None
    r = _Reader(path, doc, binary, image_cache)

    asset = doc.get("asset", {})
    if isinstance(asset, dict):
        for key in ("version", "minVersion"):
            v = asset.get(key)
            if v is not None and not (isinstance(v, str) and v.split(".", 1)[0] == "2"):
                r.fail(f"asset.{key}", f"{json.dumps(v)[:20]} is not glTF 2.x")
    for key in ("extensionsUsed", "extensionsRequired"):
        v = doc.get(key, [])
        if not (isinstance(v, list) and all(isinstance(x, str) for x in v)):
            r.fail(key, "expected an array of extension names")
    missing = [e for e in doc.get("extensionsRequired", []) if e not in SUPPORTED_EXTENSIONS]
    if missing:
        what = "; ".join(f"{e} ({EXTENSION_EFFECT[e].split(';')[0]})" if e in EXTENSION_EFFECT else e for e in missing)
        r.fail("extensionsRequired", f"{what} {'is' if len(missing) == 1 else 'are'} not supported; the file cannot be shown without")
    for e in doc.get("extensionsUsed", []):
        if e not in SUPPORTED_EXTENSIONS:
            r.extension(e)
    rig = RigReader(r)  # animations, skins, morph targets: gltf_rig.py

    materials: list = []
    index: dict = {}

    def material_for(mi, where):
        if not isinstance(mi, str):
            r.item("materials", mi, f"{where}.material")  # checked before it is a dict key (a list is not hashable)
        if mi not in index:
            if mi == "default":
                # the spec's default material: every property at its default (white, metallic 1, roughness 1)
                materials.append(Material(name="default", base_color=(1.0, 1.0, 1.0, 1.0), metallic=1.0, roughness=1.0, source=str(path)))
            else:
                r.item("materials", mi, f"{where}.material")
                materials.append(r.material(mi))
            index[mi] = len(materials) - 1
        return materials[index[mi]]

    submeshes: list = []
    camera_nodes, light_nodes = [], []
    inherited: dict = {}  # node -> the semantic class its nearest ancestor with one gave it (walk visits parents first)
    for ni, nd, world in r.walk():
        w = f"nodes[{ni}]"
        rig.visit(ni, nd)
        label = _node_class(r, nd, w, inherited.get(ni))
        if label is not None and isinstance(nd.get("children"), list):
            for c in nd["children"]:
                if isinstance(c, int) and not isinstance(c, bool):
                    inherited[c] = label
        if "camera" in nd:
            camera_nodes.append((r.integer(nd, "camera", w, lo=0), world, nd.get("name")))
        next_ext = r.extensions(nd, w)
        for key, val in next_ext.items():
            if key == "KHR_lights_punctual":
                if not isinstance(val, dict) or "light" not in val:
                    r.fail(f"{w}.extensions.KHR_lights_punctual", "needs a light index")
                light_nodes.append((val["light"], world))
            elif key not in SUPPORTED_EXTENSIONS:
                r.extension(key, w)
        if "mesh" not in nd:
            continue
        mi = r.integer(nd, "mesh", w, lo=0)
        mesh = r.item("meshes", mi, f"{w}.mesh")
        prims = mesh.get("primitives")
        if not isinstance(prims, list) or not prims:
            r.fail(f"meshes[{mi}].primitives", "expected a non-empty array")
        node_name = nd.get("name") if isinstance(nd.get("name"), str) and nd.get("name") else f"node{ni}"
        for pi, prim in enumerate(prims):
            where = f"meshes[{mi}].primitives[{pi}]"
            md = r.primitive(prim, where, world, material_for)
            if md is None:
                continue
            mat = prim.get("material", "default") if isinstance(prim, dict) else "default"
            material_for(mat, where)
            submeshes.append(SubMesh(node_name if len(prims) == 1 else f"{node_name}/{pi}", md, index[mat], label))
            if rig.wants_local(ni, nd, prim):  # the primitive again, in its node's own space, for posing
                vertex_map = r.vertex_map
                rig.primitive(ni, nd, mi, prim, where, len(submeshes) - 1, r.primitive(prim, where, np.eye(4), material_for), vertex_map)

    if not submeshes:
        r.report()
        raise AssetError(f"{path}: no triangle meshes found")
    model = Model(name=path.stem, submeshes=submeshes, materials=materials, source=str(path))
    for ci, world, node_name in camera_nodes:
        cd = r.item("cameras", ci, "cameras")
        cam = _camera(r, cd, ci, world, model.aabb)
        if cam is not None:
            name = next((x for x in (cd.get("name"), node_name) if isinstance(x, str) and x), f"camera{len(model.cameras)}")
            base, k = name, 1
            while name in model.camera_names:  # two cameras of one name (or one camera on two nodes): name#2, ...
                k += 1
                name = f"{base}#{k}"
            model.cameras.append(cam)
            model.camera_names.append(name)
    for li, world in light_nodes:
        model.lights.append(_light(r, li, world))
    model.rig = rig.finish(model)
    model.warnings = r.report()
    return model
