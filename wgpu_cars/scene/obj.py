"""Wavefront OBJ loading: one validating pass over the lines, then numpy.

The pass checks every statement and reports the first malformed one as
``file:line: problem`` (bad number, index 0, index out of range, a face that
mixes ``v``, ``v/vt``, ``v//vn`` and ``v/vt/vn``, an unknown statement).
Numbers are collected as text and converted in bulk afterwards; a value that
does not convert is traced back to its line.

Geometry follows what Assimp gives the original renderer with
``aiProcess_Triangulate``:

- polygons (quads, n-gons) are fan-triangulated;
- negative indices are relative to the elements read so far, as the spec says;
- the file is split into one sub-mesh per (``o`` object, ``usemtl`` material),
  in the order they first appear; faces of the same pair that come back later
  join their sub-mesh. ``g`` groups do not split (they often mark vertex groups);
- each sub-mesh gets one vertex per distinct (position, texcoord, normal) corner;
- UVs keep the OBJ convention (v = 0 at the bottom of the image);
  :meth:`MeshData.build` flips them for sampling.

Faces without ``vn`` get normals here: faces in a smoothing group (``s 1``,
``s 2``... or no ``s`` statement at all) share area-weighted normals per
position; faces after ``s 0`` / ``s off`` are flat, as the spec intends.

Materials come from :mod:`wgpu_cars.scene.mtl`. A missing MTL library or a
``usemtl`` of a material no library defines is a warning and a default
material. ``l``, ``p`` and free-form curve statements are skipped with one
warning, since only faces are rendered.

This replaces an earlier pre-pass + trimesh reader: trimesh hands back
un-triangulated quads when every face of a group is a quad, orders groups by
name rather than by the file, and needs a stub MTL to keep material groups;
the pre-pass already tokenised every line, so building the arrays directly
costs less than handing the text to a second parser.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .. import userpath
from ..errors import AssetError, warn
from ..limits import MAX_COORDINATE
from .material import Material
from .mesh import MeshData
from .model import Model, SubMesh
from .mtl import decode_text, parse_mtl

_NUMBER_RE = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$")
# statements with no effect on triangle meshes: grouping, smoothing-independent
# attributes, free-form geometry and the pre-MTL texture statements
_IGNORED = {"g", "mg", "vp", "cstype", "deg", "bmat", "step", "curv", "curv2", "surf", "parm", "trim", "hole", "scrv",
            "sp", "end", "con", "bevel", "c_interp", "d_interp", "lod", "shadow_obj", "trace_obj", "ctech", "stech",
            "usemap", "maplib", "l", "p"}
_NOT_RENDERED = {"l": "line", "p": "point", "curv": "curve", "curv2": "curve", "surf": "free-form surface"}
_FLAT_BASE = 1 << 40  # smoothing keys at or above this are per-face (flat shading)
_MAX_INDEX = 2**32 - 1  # vertex indices are uint32 on the GPU


def _logical_lines(text: str):
    """(line number, text) with ``\\`` continuations joined; comment lines never continue."""
    pending = None
    start = 0
    for lineno, raw in enumerate(text.splitlines(), 1):
        if raw.endswith("\\") and not raw.lstrip().startswith("#"):
            if pending is None:
                pending, start = raw[:-1], lineno
            else:
                pending += " " + raw[:-1]
            continue
        if pending is not None:
            yield start, pending + " " + raw
            pending = None
        else:
            yield lineno, raw
    if pending is not None:
        yield start, pending


class _Reader:
    """The line pass: collects tokens, corners and groups; raises on the first bad line."""

    def __init__(self, path: Path):
        self.path = path
        self.v: list[str] = []
        self.vt: list[str] = []
        self.vn: list[str] = []
        self.v_line: list[int] = []
        self.vt_line: list[int] = []
        self.vn_line: list[int] = []
        self.cv: list[int] = []  # per face corner, 0-based; -1 = absent
        self.ct: list[int] = []
        self.cn: list[int] = []
        self.f_size: list[int] = []
        self.f_line: list[int] = []
        self.f_group: list[int] = []
        self.f_smooth: list[int] = []
        self.groups: dict = {}  # (object, material or None) -> index, in order of first use
        self.mtllibs: list[tuple[str, int]] = []
        self._warned: set = set()

    def error(self, lineno: int, msg: str):
        raise AssetError(f"{self.path}:{lineno}: {msg}")

    def _numbers(self, parts, lineno, what, raw):
        for t in parts:
            if not _NUMBER_RE.match(t):
                self.error(lineno, f"{what} has a value that is not a finite number ({t!r}): {raw.strip()!r}")

    def read(self, text: str) -> None:
        obj_name = self.path.stem
        mat_name = None
        smooth = -1  # no 's' statement yet: smooth, as most readers do
        group = None
        v, vt, vn, v_line = self.v, self.vt, self.vn, self.v_line
        cv, ct, cn = self.cv, self.ct, self.cn
        for lineno, raw in _logical_lines(text):
            if "#" in raw:
                raw = raw.split("#", 1)[0]
            parts = raw.split()
            if not parts:
                continue
            key = parts[0]
            if key == "v":
                if len(parts) < 4:
                    self.error(lineno, f"vertex 'v' needs 3 numbers: {raw.strip()!r}")
                v += parts[1:4]
                v_line.append(lineno)
                if len(parts) > 4:  # a w, or a Blender/ZBrush vertex colour: checked, not used
                    self._numbers(parts[4:], lineno, "vertex 'v'", raw)
            elif key == "f":
                nv, nvt, nvn = len(v_line), len(self.vt_line), len(self.vn_line)
                toks = parts[1:]
                if len(toks) < 3:
                    self.error(lineno, f"face 'f' needs at least 3 vertices: {raw.strip()!r}")
                first = toks[0].split("/")
                shape = len(first)
                has_t = shape >= 2 and first[1] != ""
                has_n = shape == 3
                for tok in toks:
                    a = tok.split("/")
                    if len(a) != shape or (shape >= 2 and (a[1] != "") != has_t):
                        if 1 <= len(a) <= 3:
                            self.error(lineno,
                                       f"face mixes vertex formats ({toks[0]!r} and {tok!r}); use one of v, v/vt, v//vn, v/vt/vn per face")
                        self.error(lineno, f"bad face vertex {tok!r} (expected v, v/vt, v//vn or v/vt/vn)")
                    try:
                        iv = int(a[0])
                        it = int(a[1]) if has_t else 0
                        inn = int(a[2]) if has_n else 0
                    except ValueError:
                        self.error(lineno, f"bad face vertex {tok!r} (expected v, v/vt, v//vn or v/vt/vn with integer indices)")
                    cv.append(self._index(iv, nv, lineno, "vertex"))
                    ct.append(self._index(it, nvt, lineno, "texture coordinate") if has_t else -1)
                    cn.append(self._index(inn, nvn, lineno, "normal") if has_n else -1)
                if group is None:
                    group = self.groups.setdefault((obj_name, mat_name), len(self.groups))
                self.f_size.append(len(toks))
                self.f_line.append(lineno)
                self.f_group.append(group)
                self.f_smooth.append(smooth)
            elif key == "vt":
                if len(parts) < 2:
                    self.error(lineno, f"texture coordinate 'vt' needs at least 1 number: {raw.strip()!r}")
                vt += parts[1:3] if len(parts) >= 3 else [parts[1], "0"]
                self.vt_line.append(lineno)
                if len(parts) > 3:
                    self._numbers(parts[3:], lineno, "texture coordinate 'vt'", raw)
            elif key == "vn":
                if len(parts) < 4:
                    self.error(lineno, f"normal 'vn' needs 3 numbers: {raw.strip()!r}")
                vn += parts[1:4]
                self.vn_line.append(lineno)
            elif key == "usemtl":
                mat_name = raw.strip()[6:].strip() or None  # Blender writes an empty name for "no material"
                group = None
            elif key == "o":
                obj_name = raw.strip()[1:].strip() or "object"
                group = None
            elif key == "s":
                arg = parts[1].lower() if len(parts) > 1 else "off"
                if arg in ("off", "0"):
                    smooth = 0
                elif arg.isdigit():
                    smooth = int(arg)
                else:
                    self.error(lineno, f"smoothing group 's' expects a number or 'off', got {parts[1]!r}")
            elif key == "mtllib":
                self.mtllibs.append((raw.strip()[6:].strip(), lineno))
            elif key in _IGNORED:
                if key in _NOT_RENDERED and key not in self._warned:
                    warn(f"{self.path}:{lineno}: {_NOT_RENDERED[key]} elements ({key!r}) are not rendered; only faces are")
                    self._warned.add(key)
            else:
                shown = key if key.isprintable() and len(key) <= 20 else key[:20].encode("unicode_escape").decode()
                self.error(lineno, f"unknown OBJ statement {shown!r}; is this a Wavefront OBJ file?")

    def _index(self, i: int, count: int, lineno: int, what: str) -> int:
        if abs(i) > _MAX_INDEX:  # no file holds that many elements; an int64 could not hold some of these
            self.error(lineno, f"{what} index {i if abs(i) < 10**30 else f'{i:.3g}'} is out of range")
        if i > 0:
            return i - 1  # checked against the final count afterwards (forward references are legal)
        if i == 0:
            self.error(lineno, f"{what} index 0 is invalid (OBJ indices start at 1)")
        if count + i < 0:
            self.error(lineno, f"relative {what} index {i} is out of range (only {count} defined so far)")
        return count + i


def _floats(tokens: list, k: int, lines: list, path: Path, what: str) -> np.ndarray:
    """(N, k) float64 from tokens, or an error naming the line of the first bad value."""
    if not tokens:
        return np.zeros((0, k))
    try:
        a = np.array(tokens, dtype=np.float64)
    except ValueError:
        for idx, t in enumerate(tokens):
            try:
                float(t)
            except ValueError:
                raise AssetError(f"{path}:{lines[idx // k]}: {what} has a value that is not a number ({t!r})") from None
        raise
    a = a.reshape(-1, k)
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        r = int(np.argmax(bad))
        raise AssetError(f"{path}:{lines[r]}: {what} has a non-finite value ({' '.join(tokens[r * k:(r + 1) * k])})")
    big = ~(np.abs(a) <= MAX_COORDINATE).all(axis=1)
    if big.any():
        r = int(np.argmax(big))
        raise AssetError(f"{path}:{lines[r]}: {what} has a value beyond +-{MAX_COORDINATE:g} ({' '.join(tokens[r * k:(r + 1) * k])}); "
                         "float32 on the GPU cannot hold it")
    return a


def _distinct_rows(cols: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(first index of each distinct row, row -> distinct id), ids in order of first appearance."""
    stack = np.stack([c.astype(np.int64) for c in cols], axis=1)
    lo = stack.min(axis=0)
    span = stack.max(axis=0) - lo + 1
    if float(np.prod(span.astype(np.float64))) < 2.0 ** 62:  # pack into one int64 key: a 1-D unique is much faster
        key = np.zeros(len(stack), np.int64)
        for c in range(stack.shape[1]):
            key = key * span[c] + (stack[:, c] - lo[c])
        _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    else:
        _, first, inv = np.unique(stack, axis=0, return_index=True, return_inverse=True)
    inv = inv.reshape(-1)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return first[order], rank[inv]


def _build_group(tri: np.ndarray, tri_face: np.ndarray, cv, ct, cn, smooth, V, VT, VN) -> MeshData:
    """One sub-mesh from its triangles (as corner ids) and the file's attribute arrays."""
    corners = tri.reshape(-1)
    v, t, n = cv[corners], ct[corners], cn[corners]
    face = np.repeat(tri_face, 3)
    lacks_n = n < 0
    # corners without a normal are told apart by smoothing group; s 0 makes each face its own group
    sk = np.where(lacks_n, smooth[face], -1)
    sk = np.where(lacks_n & (sk == 0), _FLAT_BASE + face, sk)
    first, vid = _distinct_rows([v, t, n, sk])
    positions = V[v[first]]
    uvs = np.where((t[first] >= 0)[:, None], VT[np.maximum(t[first], 0)], 0.0) if len(VT) else np.zeros((len(first), 2))
    normals = VN[np.maximum(n[first], 0)] if len(VN) else np.zeros((len(first), 3))
    if lacks_n.any():
        # area-weighted normals shared by the corners of one (position, smoothing key)
        p = V[v].reshape(-1, 3, 3)
        fn = np.repeat(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), 3, axis=0)
        sel = np.nonzero(lacks_n)[0]
        nfirst, nid = _distinct_rows([v[sel], sk[sel]])
        acc = np.stack([np.bincount(nid, weights=fn[sel, c], minlength=len(nfirst)) for c in range(3)], axis=1)
        owner = np.full(len(first), -1, np.int64)  # distinct vertex -> its normal id
        owner[vid[sel]] = nid
        missing = owner >= 0
        normals = np.array(normals, dtype=np.float64)
        normals[missing] = acc[owner[missing]]
    return MeshData.build(positions, vid.reshape(-1, 3), normals=normals, uvs=uvs)


def _find_mtl(folder: Path, name: str) -> Path | None:
    try:
        return _find_mtl_in(folder, name)
    except (OSError, ValueError):  # a name too long or holding a NUL names no file: not found (the caller warns)
        return None


def _find_mtl_in(folder: Path, name: str) -> Path | None:
    unix = name.replace("\\", "/")
    for c in (folder / unix, folder / Path(unix).name):
        if c.is_file():
            return c
    low = Path(unix).name.lower()
    if folder.is_dir():
        for f in folder.iterdir():
            if f.name.lower() == low and f.is_file():
                return f
    return None


def _material_libraries(path: Path, mtllibs, cache: dict, specular_map: str = "specular", files: list | None = None) -> dict:
    materials: dict[str, Material] = {}
    for lib, lineno in mtllibs:
        found = [_find_mtl(path.parent, lib)] if lib else []
        if lib and found[0] is None and len(lib.split()) > 1:
            # "mtllib a.mtl b.mtl" names several libraries; a single name may also contain spaces
            found = [_find_mtl(path.parent, part) for part in lib.split()]
        if not found or any(f is None for f in found):
            warn(f"{path}:{lineno}: material library {lib!r} not found next to the model; using default materials")
            found = [f for f in found if f is not None]
        for f in found:
            if files is not None:
                files.append(f)
            materials.update(parse_mtl(f, model_dir=path.parent, image_cache=cache, specular_map=specular_map, files=files))
    return materials


def load_obj(path, image_cache: dict | None = None, specular_map: str = "specular") -> Model:
    """Load an OBJ and its MTL libraries into a :class:`Model`, one sub-mesh per (object, material).

    ``specular_map`` picks how MTL files without PBR keys are read (see
    :mod:`wgpu_cars.scene.mtl`): ``"specular"`` (the default, the classic
    conversion) or ``"metallic"`` (the original's Assimp mapping).
    """
    path = Path(path)
    if not userpath.is_file(path):
        raise AssetError(f"{path}: file not found")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise AssetError(f"{path}: cannot read ({userpath.os_reason(exc)})") from None
    if b"\x00" in data[:4096]:
        raise AssetError(f"{path}: binary data; this is not a Wavefront OBJ text file")
    text = decode_text(data)  # UTF-8 (a BOM is not part of the first statement), else Latin-1
    r = _Reader(path)
    r.read(text)
    nv, nf = len(r.v_line), len(r.f_size)
    if nv == 0 or nf == 0:
        raise AssetError(f"{path}: no faces found ({nv} vertices, {nf} faces); nothing to render")

    V = _floats(r.v, 3, r.v_line, path, "vertex 'v'")
    VT = _floats(r.vt, 2, r.vt_line, path, "texture coordinate 'vt'")
    VN = _floats(r.vn, 3, r.vn_line, path, "normal 'vn'")
    cv, ct, cn = (np.asarray(a, dtype=np.int64) for a in (r.cv, r.ct, r.cn))
    sizes = np.asarray(r.f_size, dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    for arr, count, what in ((cv, nv, "vertex"), (ct, len(VT), "texture coordinate"), (cn, len(VN), "normal")):
        bad = arr >= count
        if bad.any():
            c = int(np.argmax(bad))
            f = int(np.searchsorted(starts, c, side="right") - 1)
            raise AssetError(f"{path}:{r.f_line[f]}: {what} index {int(arr[c]) + 1} is out of range (the file defines {count})")

    # fan triangulation: face with corners c0..c(n-1) -> (c0, ck, ck+1)
    ntri = sizes - 2
    tri_face = np.repeat(np.arange(nf), ntri)
    k = np.arange(int(ntri.sum())) - np.repeat(np.cumsum(ntri) - ntri, ntri)
    s0 = starts[tri_face]
    tri = np.stack([s0, s0 + k + 1, s0 + k + 2], axis=1)
    tri_group = np.asarray(r.f_group, dtype=np.int64)[tri_face]
    smooth = np.asarray(r.f_smooth, dtype=np.int64)
    order = np.argsort(tri_group, kind="stable")
    bounds = np.searchsorted(tri_group[order], np.arange(len(r.groups) + 1))

    cache = image_cache if image_cache is not None else {}
    files = [path]
    materials = _material_libraries(path, r.mtllibs, cache, specular_map, files)
    mat_list: list[Material] = []
    mat_index: dict = {}
    per_object: dict = {}
    for obj_name, _ in r.groups:
        per_object[obj_name] = per_object.get(obj_name, 0) + 1
    submeshes = []
    for g, (obj_name, mat_name) in enumerate(r.groups):
        if mat_name not in mat_index:
            if mat_name is None:
                mat = Material(name="default")
            elif mat_name in materials:
                mat = materials[mat_name]
            else:
                where = "any MTL library" if r.mtllibs else "an MTL library (the file has no mtllib)"
                warn(f"{path}: material {mat_name!r} is used but not defined in {where}; using a default material")
                mat = Material(name=mat_name)
            mat_index[mat_name] = len(mat_list)
            mat_list.append(mat)
        sel = order[bounds[g]:bounds[g + 1]]
        mesh = _build_group(tri[sel], tri_face[sel], cv, ct, cn, smooth, V, VT, VN)
        name = obj_name if per_object[obj_name] == 1 else f"{obj_name}/{mat_name or 'default'}"
        submeshes.append(SubMesh(name=name, mesh=mesh, material=mat_index[mat_name]))
    return Model(name=path.stem, submeshes=submeshes, materials=mat_list, source=str(path), files=files)
