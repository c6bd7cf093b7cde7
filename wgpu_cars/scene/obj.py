"""Wavefront OBJ loading through trimesh, with a validating pre-pass.

trimesh's OBJ reader is fast (vectorised) but lenient: it skips lines it does
not understand and knows no line numbers. So a pre-pass reads every line once,
reports the first malformed one as ``file:line: problem``, turns negative
(relative) indices into absolute ones, and collects ``mtllib`` and ``usemtl``
names. trimesh then parses the checked text, triangulates polygons and splits
it into one sub-mesh per (object, material), as Assimp does. Materials come
from our own MTL parser (:mod:`wgpu_cars.scene.mtl`); trimesh only sees a stub
library naming the materials, so it never touches the textures.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from .images import AssetError, warn
from .material import Material
from .mesh import MeshData
from .model import Model, SubMesh
from .mtl import parse_mtl

_FLOAT = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:nan|inf)"
_FLOAT_RE = re.compile(rf"^(?:{_FLOAT})$", re.IGNORECASE)
_REF_RE = re.compile(r"^(-?\d+)(?:/(-?\d*)(?:/(-?\d+))?)?$")
_IGNORED = {"s", "g", "l", "p", "vp", "cstype", "deg", "bmat", "step", "curv", "curv2", "surf", "parm", "trim", "hole",
            "scrv", "sp", "end", "con", "mg", "bevel", "c_interp", "d_interp", "lod", "shadow_obj", "trace_obj", "ctech", "stech"}


def _check_floats(parts, lo, hi, where, raw, what):
    n = len(parts) - 1
    if n < lo:
        raise AssetError(f"{where}: {what} needs at least {lo} numbers: {raw.strip()!r}")
    for t in parts[1 : 1 + hi]:
        if not _FLOAT_RE.match(t):
            raise AssetError(f"{where}: {what} has a value that is not a number ({t!r}): {raw.strip()!r}")
        if t.lower().lstrip("+-") in ("nan", "inf"):
            raise AssetError(f"{where}: {what} has a non-finite value ({t!r})")


def _preprocess(path: Path, text: str):
    """Validate; return (clean text for trimesh, mtllib names, usemtl names, counts)."""
    out: list[str] = []
    nv = nvt = nvn = 0
    mtllibs: list[str] = []
    usemtl: list[str] = []
    faces = 0
    warned: set[str] = set()
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        key = parts[0]
        where = f"{path}:{lineno}"
        if key == "v":
            _check_floats(parts, 3, 6, where, raw, "vertex 'v'")
            nv += 1
            out.append(" ".join(parts[:4]))
        elif key == "vt":
            _check_floats(parts, 1, 3, where, raw, "texture coordinate 'vt'")
            nvt += 1
            out.append("vt " + " ".join((parts[1:3] + ["0"])[:2]))
        elif key == "vn":
            _check_floats(parts, 3, 3, where, raw, "normal 'vn'")
            nvn += 1
            out.append(" ".join(parts[:4]))
        elif key == "f":
            if len(parts) < 4:
                raise AssetError(f"{where}: face 'f' needs at least 3 vertices: {raw.strip()!r}")
            refs = []
            shape = None
            for tok in parts[1:]:
                m = _REF_RE.match(tok)
                if not m:
                    raise AssetError(f"{where}: bad face vertex {tok!r} (expected v, v/vt, v//vn or v/vt/vn)")
                iv, it, inn = m.group(1), m.group(2), m.group(3)
                this_shape = (bool(it), inn is not None)
                if shape is None:
                    shape = this_shape
                elif shape != this_shape:
                    raise AssetError(f"{where}: face mixes vertex formats ({raw.strip()!r})")
                ref = [_abs_index(int(iv), nv, where, "vertex")]
                if it:
                    ref.append(_abs_index(int(it), nvt, where, "texture coordinate"))
                elif inn is not None:
                    ref.append("")
                if inn is not None:
                    ref.append(_abs_index(int(inn), nvn, where, "normal"))
                refs.append("/".join(str(r) for r in ref))
            faces += 1
            out.append("f " + " ".join(refs))
        elif key == "usemtl":
            name = line[6:].strip() or "default"
            if name not in usemtl:
                usemtl.append(name)
            out.append(f"usemtl {name}")
        elif key == "mtllib":
            mtllibs.append(line[6:].strip())
        elif key == "o":
            out.append(f"o {line[1:].strip() or 'object'}")
        elif key in _IGNORED:
            if key in ("l", "p", "curv", "surf") and key not in warned:
                warn(f"{where}: {key!r} elements are not rendered (only faces are)")
                warned.add(key)
        else:
            raise AssetError(f"{where}: unknown OBJ statement {key!r}; is this a Wavefront OBJ file?")
    # trimesh only asks its resolver for materials when it sees an mtllib line
    return "mtllib __names__.mtl\n" + "\n".join(out) + "\n", mtllibs, usemtl, (nv, nvt, nvn, faces)


def _abs_index(i: int, count: int, where: str, what: str) -> int:
    if i == 0:
        raise AssetError(f"{where}: {what} index 0 is invalid (OBJ indices start at 1)")
    a = i if i > 0 else count + 1 + i
    if a < 1 or a > count:
        raise AssetError(f"{where}: {what} index {i} is out of range (only {count} defined so far)")
    return a


class _StubResolver:
    """Gives trimesh an MTL that only names the materials, so it keeps usemtl groups."""

    def __init__(self, names, file_name):
        self._text = "".join(f"newmtl {n}\n" for n in names).encode()
        self.file_name = file_name

    def get(self, name):
        return self._text

    def __getitem__(self, name):
        return self._text


def load_obj(path, image_cache: dict | None = None) -> Model:
    """Load an OBJ and its MTL libraries into a :class:`Model`."""
    from trimesh.exchange.obj import load_obj as trimesh_load_obj

    path = Path(path)
    if not path.is_file():
        raise AssetError(f"{path}: file not found")
    data = path.read_bytes()
    if b"\x00" in data[:4096]:
        raise AssetError(f"{path}: binary data; this is not a Wavefront OBJ text file")
    text = data.decode("utf-8", errors="replace")
    clean, mtllibs, usemtl, (nv, _, _, nf) = _preprocess(path, text)
    if nv == 0 or nf == 0:
        raise AssetError(f"{path}: no faces found ({nv} vertices, {nf} faces)")

    materials: dict[str, Material] = {}
    cache = image_cache if image_cache is not None else {}
    for lib in mtllibs:
        lib_path = _find_mtl(path.parent, lib)
        if lib_path is None:
            warn(f"{path}: material library {lib!r} not found; using default materials")
            continue
        materials.update(parse_mtl(lib_path, model_dir=path.parent, image_cache=cache))

    names = usemtl or ["default"]
    import logging

    logging.getLogger("trimesh").setLevel(logging.ERROR)
    kw = trimesh_load_obj(io.BytesIO(clean.encode()), resolver=_StubResolver(names, path.name),
                          group_material=True, split_objects=True, maintain_order=False)
    geometry = kw.get("geometry", {})
    if not geometry:
        raise AssetError(f"{path}: trimesh found no geometry in the file")

    mat_list: list[Material] = []
    mat_index: dict[str, int] = {}
    submeshes: list[SubMesh] = []
    missing_warned: set[str] = set()
    for gname in sorted(geometry):
        g = geometry[gname]
        vis = g.get("visual")
        mname = getattr(getattr(vis, "material", None), "name", None) or "default"
        if mname not in mat_index:
            if mname in materials:
                mat = materials[mname]
            else:
                if usemtl and mname not in missing_warned:
                    warn(f"{path}: material {mname!r} is used but not defined in any MTL library; using a default material")
                    missing_warned.add(mname)
                mat = Material(name=mname)
            mat_index[mname] = len(mat_list)
            mat_list.append(mat)
        uv = getattr(vis, "uv", None)
        faces = np.asarray(g["faces"], dtype=np.int64)
        verts = np.asarray(g["vertices"], dtype=np.float64)
        if not len(faces):
            continue
        normals = g.get("vertex_normals")
        mesh = MeshData.build(verts, faces, normals=None if normals is None else np.asarray(normals),
                              uvs=None if uv is None else np.asarray(uv, dtype=np.float64))
        submeshes.append(SubMesh(name=gname, mesh=mesh, material=mat_index[mname]))
    return Model(name=path.stem, submeshes=submeshes, materials=mat_list, source=str(path))


def _find_mtl(folder: Path, name: str) -> Path | None:
    cand = [folder / name.replace("\\", "/"), folder / Path(name.replace("\\", "/")).name]
    for c in cand:
        if c.is_file():
            return c
    low = Path(name.replace("\\", "/")).name.lower()
    for f in folder.iterdir():
        if f.name.lower() == low:
            return f
    return None
