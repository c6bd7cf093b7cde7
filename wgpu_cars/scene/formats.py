"""Model formats beyond OBJ and glTF, through trimesh: PLY, STL, OFF.

OBJ/MTL has its own reader (:mod:`wgpu_cars.scene.obj`): trimesh returns
untriangulated quads for all-quad OBJ groups, orders groups by name and knows
none of the MTL conventions the original renderer relied on. glTF 2.0 has its
own reader too (:mod:`wgpu_cars.scene.gltf`): trimesh drops most of the glTF
material model (vertex colours, texCoord sets, samplers, texture transforms,
double-sided, the KHR extensions, lights and cameras). For the other formats
trimesh is the loader: each mesh of the file's scene graph becomes a
sub-mesh, with its node transform baked in; a colour (PLY, OFF) becomes the
material's base colour, and a PBR material trimesh may attach maps as below:

=========================  ==========================================
trimesh PBRMaterial        Material
=========================  ==========================================
baseColorFactor / Texture  base_color (sRGB texture)
metallicRoughnessTexture   roughness (G), metallic (B), one image
occlusionTexture           ao (R)
normalTexture              normal
emissiveFactor / Texture   emissive
alphaMode MASK / BLEND     alpha_mode mask (cutoff) / blend
=========================  ==========================================

Declared counts are checked against the data before trimesh reads a file
(:func:`check_declared_counts`): trimesh renders what is there when an OFF
or ASCII PLY header promises more (or fewer) vertices and faces than the file
holds, and reports a binary STL whose triangle count overruns the file as
"no triangle meshes". Each mismatch is one :class:`AssetError` that names the
file, what the header declares and what the data holds.
"""

from __future__ import annotations

import contextlib
import json
import logging
import struct
from pathlib import Path
from urllib.parse import unquote

import numpy as np

from .. import userpath
from ..errors import AssetError, warn
from ..limits import MAX_COORDINATE
from .material import Material, TextureRef
from .mesh import MeshData
from .model import Model, SubMesh

TRIMESH_SUFFIXES = {".ply", ".stl", ".off"}


def _image(img, name: str) -> np.ndarray | None:
    if img is None:
        return None
    try:
        return np.ascontiguousarray(np.asarray(img.convert("RGBA"), dtype=np.uint8))
    except Exception as exc:  # a texture trimesh could not decode
        warn(f"{name}: texture could not be decoded ({exc}); using a neutral default")
        return None


def _channel(img: np.ndarray, c: int) -> np.ndarray:
    """One channel of an RGBA image as a grey image (our single-channel slots read R)."""
    return np.repeat(img[:, :, c : c + 1], 3, axis=2)


def _material(mat, name: str, path: Path) -> Material:
    kw: dict = {"name": name, "source": str(path)}
    textures: dict = {}
    base = getattr(mat, "baseColorFactor", None)
    if base is None and getattr(mat, "main_color", None) is not None:  # SimpleMaterial (PLY/STL/OFF with colours)
        base = np.asarray(mat.main_color, dtype=np.float64)
    if base is not None:
        b = np.asarray(base, dtype=np.float64).reshape(-1)
        b = b / 255.0 if b.max() > 1.0 else b
        kw["base_color"] = tuple(float(x) for x in (list(b[:3]) + [b[3] if len(b) > 3 else 1.0]))
    if getattr(mat, "metallicFactor", None) is not None:
        kw["metallic"] = float(mat.metallicFactor)
    if getattr(mat, "roughnessFactor", None) is not None:
        kw["roughness"] = float(mat.roughnessFactor)
    em = getattr(mat, "emissiveFactor", None)
    if em is not None:
        kw["emissive"] = tuple(float(x) for x in np.asarray(em, dtype=np.float64).reshape(-1)[:3])
    tag = f"{path.name}:{name}"
    if (img := _image(getattr(mat, "baseColorTexture", None), tag)) is not None:
        textures["base_color"] = TextureRef(f"{tag}:baseColor", img)
    if (img := _image(getattr(mat, "normalTexture", None), tag)) is not None:
        textures["normal"] = TextureRef(f"{tag}:normal", img)
    if (img := _image(getattr(mat, "emissiveTexture", None), tag)) is not None:
        textures["emissive"] = TextureRef(f"{tag}:emissive", img)
        if "emissive" not in kw or max(kw["emissive"]) == 0.0:
            kw["emissive"] = (1.0, 1.0, 1.0)
    if (img := _image(getattr(mat, "metallicRoughnessTexture", None), tag)) is not None:
        textures["roughness"] = TextureRef(f"{tag}:roughness", _channel(img, 1))
        textures["metallic"] = TextureRef(f"{tag}:metallic", _channel(img, 2))
        kw.setdefault("metallic", 1.0)
        kw.setdefault("roughness", 1.0)
    if (img := _image(getattr(mat, "occlusionTexture", None), tag)) is not None:
        textures["ao"] = TextureRef(f"{tag}:occlusion", _channel(img, 0))
    mode = str(getattr(mat, "alphaMode", "OPAQUE") or "OPAQUE").upper()
    if mode == "MASK":
        kw["alpha_mode"] = "mask"
        kw["alpha_cutoff"] = float(getattr(mat, "alphaCutoff", 0.5) or 0.5)
    elif mode == "BLEND":
        kw["alpha_mode"] = "blend"  # coverage: base_color alpha (Material.alpha_factor)
    kw["textures"] = textures
    return Material(**kw)


def load_with_trimesh(path) -> Model:
    import trimesh  # noqa: PLC0415  start-up: importing trimesh costs 1.3 s (measured), paid only for PLY/STL/OFF

    path = Path(path)
    if not userpath.is_file(path):
        raise AssetError(f"{path}: file not found")
    check_declared_counts(path)
    try:
        with _quiet_trimesh():
            scene = trimesh.load(str(path), force="scene", process=False)
    except Exception as exc:
        raise AssetError(f"{path}: cannot be read as {path.suffix.lower()} ({type(exc).__name__}: {str(exc)[:200]})") from None
    submeshes, materials, mat_index = [], [], {}
    for node in scene.graph.nodes_geometry:
        matrix, gname = scene.graph[node]
        geom = scene.geometry.get(gname)
        if geom is None or not hasattr(geom, "faces") or len(geom.faces) == 0:
            continue
        vis = getattr(geom, "visual", None)
        mat = getattr(vis, "material", None)
        key = id(mat) if mat is not None else None
        if key not in mat_index:
            name = getattr(mat, "name", None) or f"material_{len(materials)}"
            mat_index[key] = len(materials)
            materials.append(_material(mat, name, path) if mat is not None else Material(name="default"))
        uv = getattr(vis, "uv", None)
        m = np.asarray(matrix, dtype=np.float64)
        with np.errstate(over="ignore", invalid="ignore"):
            verts = np.asarray(geom.vertices, dtype=np.float64) @ m[:3, :3].T + m[:3, 3]
        bad = ~(np.abs(verts) <= MAX_COORDINATE).all(axis=1)  # NaN and Inf fail too
        if bad.any():
            i = int(np.argmax(bad))
            raise AssetError(f"{path}: mesh {gname!r}: vertex {i} is {tuple(float(x) for x in np.asarray(geom.vertices)[i])}; "
                             f"vertices must be finite and within +-{MAX_COORDINATE:g}")
        faces = np.asarray(geom.faces, dtype=np.int64)
        if len(faces) and (faces.min() < 0 or faces.max() >= len(verts)):
            raise AssetError(f"{path}: mesh {gname!r}: a face uses vertex {int(faces.max())} of {len(verts)}")
        if np.linalg.det(m[:3, :3]) < 0:
            faces = faces[:, ::-1]  # a mirroring node keeps outward faces
        # the file's normals, or trimesh's area-weighted smooth normals when it has none
        with _quiet_trimesh():
            normals = np.asarray(geom.vertex_normals, dtype=np.float64) @ np.linalg.inv(m[:3, :3])
        mesh = MeshData.build(verts, faces, normals, None if uv is None or len(uv) != len(verts) else np.asarray(uv))
        submeshes.append(SubMesh(str(node), mesh, mat_index[key]))
    if not submeshes:
        raise AssetError(f"{path}: no triangle meshes found")
    return Model(name=path.stem, submeshes=submeshes, materials=materials, source=str(path), files=gltf_files(path))


def check_declared_counts(path: Path) -> None:
    """Refuse an OFF, PLY or binary STL file whose header declares other counts than its data holds (AssetError)."""
    suffix = path.suffix.lower()
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise AssetError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if suffix == ".off":
        _off_counts(path, raw)
    elif suffix == ".ply":
        _ply_counts(path, raw)
    elif suffix == ".stl":
        _stl_counts(path, raw)


def _off_counts(path: Path, raw: bytes) -> None:
    lines = [line.split(b"#", 1)[0].strip() for line in raw.splitlines()]
    lines = [line for line in lines if line]
    if not lines or not lines[0].split()[0].upper().endswith(b"OFF") or b"BINARY" in lines[0].upper():
        return  # not a text OFF: trimesh says what it is
    counts, first = lines[0].split()[1:], 1
    if not counts and len(lines) > 1:
        counts, first = lines[1].split(), 2
    try:
        nv, nf = int(counts[0]), int(counts[1])
    except (IndexError, ValueError):
        raise AssetError(f"{path}: the OFF header has no vertex and face counts (expected 'OFF' then 'vertices faces edges')") from None
    held = len(lines) - first
    if nv < 0 or nf < 0 or held != nv + nf:
        what = "more" if held > nv + nf else "fewer"
        raise AssetError(f"{path}: the header declares {nv:,} vertices and {nf:,} faces ({nv + nf:,} lines of data), but the file holds "
                         f"{held:,} ({what}: {'extra lines would be ignored' if what == 'more' else 'it is cut short'})")


def _ply_counts(path: Path, raw: bytes) -> None:
    end = raw.find(b"end_header")
    if not raw.startswith(b"ply") or end < 0:
        return  # trimesh says what is wrong
    header = raw[:end].decode("ascii", "replace").splitlines()
    body = raw[raw.find(b"\n", end) + 1:] if raw.find(b"\n", end) >= 0 else b""
    fmt = next((line.split()[1] for line in header if line.startswith("format ") and len(line.split()) > 1), "ascii")
    elements: list = []  # [name, count, fixed bytes, list count bytes]
    sizes = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2, "uint16": 2, "int": 4, "uint": 4,
             "int32": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8}
    for line in header:
        t = line.split()
        if len(t) == 3 and t[0] == "element":
            try:
                elements.append([t[1], int(t[2]), 0, 0])
            except ValueError:
                return
        elif len(t) >= 3 and t[0] == "property" and elements:
            if t[1] == "list" and len(t) >= 5:
                elements[-1][3] += sizes.get(t[2], 1)
            else:
                elements[-1][2] += sizes.get(t[1], 4)
    declared = ", ".join(f"{n:,} {name}" for name, n, _, _ in elements)
    if fmt == "ascii":
        held = sum(1 for line in body.splitlines() if line.strip())
        want = sum(n for _, n, _, _ in elements)
        if held != want:
            raise AssetError(f"{path}: the header declares {declared} ({want:,} lines of data), but the file holds {held:,}")
        return
    least = sum(n * (fixed + lists) for _, n, fixed, lists in elements)  # every list empty: the fewest bytes possible
    if len(body) < least:
        raise AssetError(f"{path}: the header declares {declared} (at least {least:,} bytes of data), but the file holds {len(body):,}")


def _stl_counts(path: Path, raw: bytes) -> None:
    if len(raw) < 84:
        return  # an ASCII STL, or too short to be anything: trimesh says which
    n = struct.unpack_from("<I", raw, 80)[0]
    if len(raw) == 84 + 50 * n:
        return
    if raw[:5].lower() == b"solid" and b"facet" in raw[:4096]:
        return  # ASCII STL (no declared count)
    raise AssetError(f"{path}: the binary STL header declares {n:,} triangles ({84 + 50 * n:,} bytes), but the file has {len(raw):,} bytes")


@contextlib.contextmanager
def _quiet_trimesh():
    """trimesh logs a traceback when scipy is missing (it falls back to numpy, which is fine): keep stderr to one line.

    Its numpy warnings (NaN vertices make NaN face normals) are silenced too: the vertices are checked after loading.
    """
    log = logging.getLogger("trimesh")
    level = log.level
    log.setLevel(logging.CRITICAL)
    try:
        with np.errstate(all="ignore"):
            yield
    finally:
        log.setLevel(level)


def gltf_files(path: Path) -> list:
    """The files a model reads: itself and, for a ``.gltf``, the buffers and images its URIs name."""
    files = [path]
    if path.suffix.lower() == ".gltf":
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return files
        for item in list(data.get("buffers") or []) + list(data.get("images") or []):
            uri = item.get("uri") if isinstance(item, dict) else None
            if isinstance(uri, str) and uri and not uri.startswith("data:"):
                files.append(path.parent / unquote(uri))
    return files
