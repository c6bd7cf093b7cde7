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
"""

from __future__ import annotations

import contextlib
import json
import logging
from pathlib import Path
from urllib.parse import unquote

import numpy as np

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
    if not path.is_file():
        raise AssetError(f"{path}: file not found")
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
