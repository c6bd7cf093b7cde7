"""The disk cache of the built-in scene's procedural geometry and textures, keyed by the code that makes them.

Building the built-in scene is numpy work: five cars (and their levels of detail) of lofts, lathes and tangent
frames, and the procedural maps (asphalt, road markings, liveries, treads, cone bands, sandstone strata). A new
process would pay it at every start. Here each expensive product (one car's merged meshes at one detail, one
procedural map set) is an entry of the disk cache (:mod:`wgpu_cars.cache`'s conventions: one ``.npz`` with a
checked record, atomic writes, a size cap, one warning for a bad entry, which is then rebuilt), named by a hash of

* the source of the modules that make it (:data:`CODE_FILES`: a change to any of them is a new key, so a stale
  entry is never read; the old one ages out under the cap), and
* what is made, with every argument (``car racer detail 0.5 CarSpec(...)``).

Where: ``$XDG_CACHE_HOME/wgpu-cars/scene`` beside the IBL cache; ``wgpu-cars cache`` lists and clears both.
``WGPU_CARS_SCENE_CACHE=0`` switches it off (everything is built in the process, as before). A cached product is
the same arrays, bit for bit, as the one built (tests/unit/test_scene_cache.py).

The scene package stays pure data: this module names the entries, and the disk store is plugged in from above
(``wgpu_cars.cache`` calls :func:`set_store` when it is imported, as the renderer and the commands do); without a
store everything is built in the process.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path

import numpy as np

CODE_FILES = ("builtin.py", "proctex.py", "primitives.py", "mesh.py", "color.py", "environment.py", "memo.py")
ENV = "WGPU_CARS_SCENE_CACHE"
HERE = Path(__file__).resolve().parent


@functools.cache
def code_digest() -> str:
    """SHA-256 of the source of the modules that make the built-in scene's geometry and textures."""
    h = hashlib.sha256()
    for name in CODE_FILES:
        h.update(name.encode() + b"\0" + (HERE / name).read_bytes() + b"\0")
    return h.hexdigest()


def enabled() -> bool:
    return os.environ.get(ENV, "1").strip() not in ("0", "false", "no", "off")


def entry_name(what: str) -> str:
    """The file name of the entry of ``what``: a hash of the code and of what is made."""
    return f"{hashlib.sha256((code_digest() + what).encode()).hexdigest()[:32]}.npz"


def made_from(what: str) -> dict:
    """What an entry records it was made from (``wgpu-cars cache --info`` lists it)."""
    return {"what": f"built-in scene: {what[:200]}", "code": code_digest()[:16]}


_store = None  # (what, build) -> arrays: the disk cache, plugged in by wgpu_cars.cache


def set_store(store) -> None:
    global _store
    _store = store


def cached(what: str, build) -> dict:
    """``build()`` (a dict of arrays), or the same arrays from the disk cache when it made them with this code."""
    if _store is None or not enabled():
        return build()
    return _store(what, build)


MESH_ARRAYS = ("positions", "normals", "uvs", "tangents", "bitangents", "indices", "colors", "uvs1")


def pack_meshes(meshes: dict, prefix: str = "") -> dict:
    """``{name: MeshData}`` as a few arrays (each attribute of every mesh concatenated, the names and lengths beside):
    an entry of a few large arrays reads much faster than one of hundreds of small ones."""
    names = list(meshes)
    out = {prefix + "names": np.frombuffer(json.dumps(names).encode(), np.uint8).copy(),
           prefix + "lengths": np.array([[len(m.positions), len(m.indices)] for m in meshes.values()], np.int64).reshape(-1, 2)}
    for a in MESH_ARRAYS:
        parts = [getattr(m, a) for m in meshes.values()]
        if all(p is None for p in parts):
            continue
        if any(p is None for p in parts):
            raise ValueError(f"pack_meshes: {a} present on some meshes only")
        out[prefix + a] = np.concatenate(parts) if parts else np.zeros((0,), np.float32)
    return out


def unpack_meshes(arrays: dict, prefix: str = "") -> dict:
    """The inverse of :func:`pack_meshes`: the same arrays, bit for bit, as separate MeshData."""
    from .mesh import MeshData  # noqa: PLC0415  (mesh.py is one of the files this module hashes; no cycle at import)

    names = json.loads(bytes(arrays[prefix + "names"]).decode())
    lengths = arrays[prefix + "lengths"]
    out = {}
    v0 = i0 = 0
    for name, (nv, ni) in zip(names, lengths):
        vals = []
        for a in MESH_ARRAYS:
            arr = arrays.get(prefix + a)
            if arr is None:
                vals.append(None)
            else:
                vals.append(arr[i0:i0 + ni] if a == "indices" else arr[v0:v0 + nv])
        out[name] = MeshData(*vals)
        v0 += int(nv)
        i0 += int(ni)
    return out


def disk_maps(fn):
    """A procedural map generator (returning ``{name: array}``) through the disk cache; the arrays are read-only."""

    @functools.wraps(fn)
    def wrapper(*args, **kw):
        what = f"proctex.{fn.__name__} {args!r} {sorted(kw.items())!r}"
        out = dict(cached(what, lambda: dict(fn(*args, **kw))))
        for a in out.values():
            a.flags.writeable = False
        return out

    return wrapper
