"""The disk cache (IBL maps and BRDF LUTs): checked entries, atomic writes, a size cap, and ``wgpu-cars cache``.

Where: ``$XDG_CACHE_HOME/wgpu-cars/ibl`` (``~/.cache/wgpu-cars/ibl`` when
``XDG_CACHE_HOME`` is unset). What: one ``.npz`` file per entry, holding its
arrays and a ``__meta__`` record (JSON): the cache format version, and per
array its shape, dtype and SHA-256. An entry is used only when it opens, its
version is this one, every array it should hold is there with the expected
shape and dtype, every checksum matches and every value is finite. Anything
else (a truncated or empty file, flipped bytes, NaN, a wrong shape, an older
format) is one warning naming the file and the problem; the entry is then
recomputed and rewritten. It is never an error: the cache only saves time.

Writes go to a temporary file in the cache folder and are renamed into place,
so a crash never leaves half an entry. The folder is kept under a size cap,
least recently used first (a hit refreshes the entry's modification time):
``WGPU_CARS_CACHE_MB`` megabytes, default 512 (the default IBL entry is about
1.3 MB, a 1024-sample 256² prefilter about 5 MB).

Each entry records what it was made from (``made_from`` in its record: the
environment's source and content hash, or "BRDF LUT"); ``wgpu-cars cache
--info`` lists it per entry. An entry whose record names another environment
than the one asked for (a hash collision, a file copied under another name) is
not used.

An entry's name taken by something that is not a file is repaired or bypassed,
with one warning per path and process: a symbolic link that loops or points
nowhere is removed (the link itself, never what it points to) and the entry
rewritten; an empty folder is removed and the entry rewritten; a folder with
files in it, or a device or pipe, is left alone and the cache is not used for
that entry (the warning says what to remove). Before, such an entry was
recomputed at every render and never written, without a word.

``wgpu-cars cache --info`` prints the folder, entries, size and cap;
``wgpu-cars cache --clear`` deletes the entries (only the files this cache
writes: ``*.npz``, ``*.npy`` from format 1, and leftover temporary files).
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import io
import json
import os
import stat
import time
from pathlib import Path

import numpy as np

from . import output
from .errors import OutputError, SettingsError, warn
from .scene import memo

FORMAT_VERSION = 2  # 1: bare .npz / .npy files without metadata
DEFAULT_CAP_MB = 512
CAP_ENV = "WGPU_CARS_CACHE_MB"
_META = "__meta__"
_ENTRY_SUFFIXES = (".npz", ".npy")
_STALE_TMP_S = 3600.0  # a temporary file older than this is from a writer that died


def default_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "wgpu-cars" / "ibl"


def scene_cache_dir() -> Path:
    """The built-in scene's geometry and textures (wgpu_cars/scene/memo.py), beside the IBL cache."""
    return default_cache_dir().parent / "scene"


def cap_bytes() -> int:
    """The size cap, from ``WGPU_CARS_CACHE_MB`` (default 512)."""
    raw = os.environ.get(CAP_ENV)
    if raw is None or raw.strip() == "":
        return DEFAULT_CAP_MB * 1024 * 1024
    try:
        mb = float(raw)
    except ValueError:
        mb = float("nan")
    if not (mb >= 0.0 and mb < 1e9):
        raise SettingsError(f"{CAP_ENV}={raw!r}: expected a cache size in megabytes (a number >= 0)")
    return int(mb * 1024 * 1024)


_warned: set = set()  # paths already warned about (repairs and bypasses), once per process


def environment_record(env, what: str) -> dict:
    """What an entry made from ``env`` records (its ``made_from``): the kind of maps, the environment's source and hash."""
    return {"what": what, "environment": str(getattr(env, "source", "")), "environment_hash": str(getattr(env, "content_hash", ""))}


def _not_a_file(path: Path) -> str | None:
    """None when ``path`` is a regular file (or a link to one) or nothing; else what it is (for the warning), after a
    repair where one is safe."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        return f"cannot be looked at ({exc.strerror}); the cache is not used for it"
    if stat.S_ISLNK(st.st_mode):
        try:
            target = os.stat(path)
        except OSError as exc:
            if exc.errno not in (errno.ELOOP, errno.ENOENT):
                return f"is a link that cannot be followed ({exc.strerror}); the cache is not used for it"
            what = "a symbolic link that loops" if exc.errno == errno.ELOOP else "a symbolic link to nothing"
            try:
                os.unlink(path)  # the link itself: nothing it points to is touched
            except OSError as e2:
                return f"is {what} and cannot be removed ({e2.strerror}); the cache is not used for it"
            return f"was {what}; removed it, the entry is recomputed and rewritten"
        if stat.S_ISREG(target.st_mode):
            return None
        st = target
    if stat.S_ISREG(st.st_mode):
        return None
    if stat.S_ISDIR(st.st_mode):
        try:
            os.rmdir(path)  # only when empty: a folder with files in it is not ours to delete
        except OSError:
            return "is a folder with files in it, not a cache entry; the cache is not used for it (remove the folder to use it again)"
        return "was an empty folder; removed it, the entry is recomputed and rewritten"
    return "is not a regular file (a device, a pipe or a socket); the cache is not used for it (remove it to use it again)"


def _warn_once(path: Path, message: str) -> None:
    key = str(path)
    if key not in _warned:
        _warned.add(key)
        warn(f"IBL cache entry {path}: {message}")


class _Bad(Exception):
    """An entry that is plainly not one of ours."""


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def save_entry(path, arrays: dict, made_from: dict | None = None) -> bool:
    """Write one entry atomically, recording ``made_from`` (what it was computed from); False when it cannot be
    written (the cache is then skipped for it; a name taken by a folder or a link that loops has been warned about)."""
    meta = {"format": FORMAT_VERSION, "made_from": made_from or {},
            "arrays": {k: {"shape": list(a.shape), "dtype": str(a.dtype), "sha256": _digest(a)} for k, a in arrays.items()}}
    if _not_a_file(Path(path)) is not None:
        return False
    buf = io.BytesIO()
    np.savez(buf, **arrays, **{_META: np.frombuffer(json.dumps(meta).encode(), np.uint8)})
    try:
        output.write_bytes(path, buf.getvalue(), record=False)
    except (OutputError, OSError):
        return False
    return True


def entry_record(path) -> dict:
    """The record of an entry (its format, ``made_from`` and arrays), or {} when it is not a readable entry."""
    try:
        with np.load(io.BytesIO(Path(path).read_bytes()), allow_pickle=False) as z:
            return json.loads(bytes(z[_META]).decode()) if _META in z.files else {}
    except Exception:  # a broken file: load_entry says what is wrong with it
        return {}


def load_entry(path, expect: dict | None, made_from: dict | None = None, label: str = "IBL cache entry") -> dict | None:
    """The arrays of a valid entry, or None (no file, or a bad one: then a warning says why).

    ``expect``: ``{name: (shape, dtype)}`` of every array the entry must hold; None: the arrays its record lists, as
    recorded (checksums, finiteness and the record itself are checked all the same). ``made_from``: when given, an
    entry that records another ``environment_hash`` is not used (a warning names both). ``label`` begins the warnings.
    """
    path = Path(path)
    odd = _not_a_file(path)
    if odd is not None:
        _warn_once(path, odd)
        return None
    if not path.is_file():
        return None
    problem = None
    arrays: dict = {}
    try:
        data = path.read_bytes()  # entries are small; reading them whole leaves no file open when numpy gives up
        if not data:
            raise _Bad("the file is empty")
        if not data.startswith(b"PK"):
            raise _Bad("not an .npz archive (overwritten by something else?)")
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            if _META not in z.files:
                problem = "no format record (an older cache format)"
            else:
                meta = json.loads(bytes(z[_META]).decode())
                recorded = (meta.get("made_from") or {}).get("environment_hash") if isinstance(meta, dict) else None
                wanted = (made_from or {}).get("environment_hash")
                if meta.get("format") != FORMAT_VERSION:
                    problem = f"cache format {meta.get('format')!r}, expected {FORMAT_VERSION}"
                elif wanted and recorded and recorded != wanted:
                    problem = (f"made from another environment ({(meta.get('made_from') or {}).get('environment', '?')}, "
                               f"hash {recorded}), not this one (hash {wanted})")
                else:
                    if expect is None:
                        expect = {k: (tuple(v.get("shape", ())), v.get("dtype", "?")) for k, v in meta.get("arrays", {}).items()}
                    for name, (shape, dtype) in expect.items():
                        if name not in z.files or name not in meta.get("arrays", {}):
                            problem = f"array {name!r} is missing"
                            break
                        a = z[name]
                        if a.shape != tuple(shape) or str(a.dtype) != str(np.dtype(dtype)):
                            problem = f"array {name!r} is {a.dtype}{list(a.shape)}, expected {np.dtype(dtype)}{list(shape)}"
                            break
                        if meta["arrays"][name].get("sha256") != _digest(a):
                            problem = f"array {name!r} fails its checksum (the file is corrupt)"
                            break
                        if not np.all(np.isfinite(a)):
                            problem = f"array {name!r} holds NaN or Inf"
                            break
                        arrays[name] = a
    except _Bad as exc:
        problem = str(exc)
    except Exception as exc:  # a broken file raises whatever its decoder meets: BadZipFile, EOFError, zlib.error, ...
        problem = f"unreadable ({type(exc).__name__}: {str(exc)[:120]})"
    if problem is not None:
        warn(f"{label} {path}: {problem}; recomputing it")
        return None
    with contextlib.suppress(OSError):
        os.utime(path)  # recently used: the size cap removes the oldest first
    return arrays


def entries(folder) -> list:
    """(path, size, mtime) of the cache's files, oldest first."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    out = []
    for p in folder.iterdir():
        if p.is_file() and (p.suffix in _ENTRY_SUFFIXES or p.name.endswith(".tmp")):
            with contextlib.suppress(OSError):
                st = p.stat()
                out.append((p, st.st_size, st.st_mtime))
    return sorted(out, key=lambda e: e[2])


def prune(folder, cap: int | None = None, keep=()) -> int:
    """Delete the least recently used entries until the folder is under ``cap`` bytes; returns the bytes freed.

    Temporary files of writers that died (older than an hour) always go; ``keep`` (paths) are never deleted.
    """
    cap = cap_bytes() if cap is None else cap
    keep = {str(Path(k)) for k in keep}
    items = entries(folder)
    now = time.time()
    freed = 0
    live = []
    for p, size, mtime in items:
        if p.name.endswith(".tmp"):
            if now - mtime > _STALE_TMP_S:
                with contextlib.suppress(OSError):
                    p.unlink()
                    freed += size
            continue
        live.append((p, size))
    total = sum(s for _, s in live)
    for p, size in live:
        if total <= cap:
            break
        if str(p) in keep:
            continue
        with contextlib.suppress(OSError):
            p.unlink()
            total -= size
            freed += size
    return freed


def clear(folder) -> tuple[int, int]:
    """Delete every cache file; returns (files, bytes)."""
    n = size = 0
    for p, s, _ in entries(folder):
        with contextlib.suppress(OSError):
            p.unlink()
            n += 1
            size += s
    return n, size


def info(folder) -> dict:
    items = entries(folder)
    return {"folder": str(folder), "entries": sum(1 for p, _, _ in items if not p.name.endswith(".tmp")),
            "bytes": sum(s for _, s, _ in items), "cap_bytes": cap_bytes()}


def scene_entry(what: str, build) -> dict:
    """The built-in scene's store (scene/memo.py): the arrays of ``what`` from its entry, else ``build()`` written as one."""
    path = scene_cache_dir() / memo.entry_name(what)
    arrays = load_entry(path, None, label="scene cache entry")
    if arrays is not None:
        return arrays
    arrays = {k: np.ascontiguousarray(v) for k, v in build().items()}
    if save_entry(path, arrays, memo.made_from(what)):
        prune(path.parent, keep=[path])
    return arrays


memo.set_store(scene_entry)
