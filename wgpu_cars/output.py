"""Every file wgpu-cars writes for a user goes through here: checked before any work, then written atomically.

A render that cannot write its result should fail in the first millisecond,
not after the whole frame, and it must never replace a file the user needs
(the scene it reads, a texture, the PNG it just wrote). So every command
checks all its outputs first, with the files the render reads, and writes
each one to a temporary file in the same folder that is renamed over the
target only once it is complete: a crash, a full disk or Ctrl-C leaves the
old file as it was.

Public API (used by the command line and by batch renderers)::

    from wgpu_cars import output

    outs = output.check_outputs([("-o", "out/a.png", output.IMAGE), ("--stats", "out/a.json", output.JSON)],
                                inputs=scene.input_files())       # OutputError before any rendering
    output.write_image(outs["-o"], rgba)                          # format from the extension
    output.write_json(outs["--stats"], stats)
    with output.atomic_write("out/x.bin") as f:                   # any other bytes, atomically
        f.write(data)

``check_output(path, formats, what)`` checks one path. ``is_linear(path)``
says whether an image path wants linear (HDR) data rather than a
display-encoded 8-bit image.

Formats, chosen by the (case-insensitive) extension; nothing else is written:

=============  ===========================================================
``.png``       8-bit RGBA PNG (uint8 as it is; float is read as display values in [0, 1])
``.jpg``       8-bit RGB JPEG, quality 95; alpha is flattened onto ``background`` (black by default)
``.jpeg``      the same
``.hdr``       Radiance RGBE, linear RGB (alpha dropped); needs float data
``.npy``       NumPy array, float32 for linear data (H x W x 4)
``.json``      JSON text (``write_json``)
``.svg/.pdf``  plots only (``PLOT``, written by matplotlib)
=============  ===========================================================

What a check refuses, each as one :class:`OutputError` line naming the option
and the path: a missing or unsupported extension (the message lists what is
supported), an existing directory, a parent that is a file, a folder that
cannot be written, a read-only file, one of the render's input files, and two
outputs of one command that are the same file (paths are resolved through
``..`` and symbolic links; existing files are compared with
``os.path.samefile``, so hard links are caught too), and a path no file can
have (a name too long, a NUL byte). Missing folders are fine: every write
creates them.

Temporary files: a write goes to ``.NAME.XXXXXXXX.tmp`` beside its target,
held open and locked (``flock``) until it has been renamed over the target.
A writer killed with SIGKILL cannot remove its temporary file; the next write
into the same folder (by any wgpu-cars process, once per folder and process)
removes such leftovers: files of exactly that naming that no writer holds
locked and that are older than :data:`STALE_TMP_S` seconds (a concurrent
writer's file is locked, and fresh). Where ``flock`` is not available, only
files older than :data:`STALE_TMP_NO_LOCK_S` (an hour) go.

:data:`WRITTEN` lists the files this process wrote for its user (not cache
entries), so an interrupted command can say what it did and did not write.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image  # Pillow comes with imageio

from .errors import OutputError
from .scene.hdr import encode_hdr

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

STALE_TMP_S = 60.0  # an unlocked temporary file this old belongs to a writer that died
STALE_TMP_NO_LOCK_S = 3600.0  # without flock: only this old
_TMP_NAME = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$")  # tempfile.mkstemp(prefix=".NAME.", suffix=".tmp")
_cleaned: set = set()  # folders whose leftovers this process has removed
WRITTEN: list = []  # the user's files this process wrote, in order (Path); see the module docstring

FORMATS = {
    ".png": "PNG",
    ".jpg": "JPEG (no alpha)",
    ".jpeg": "JPEG (no alpha)",
    ".hdr": "Radiance HDR (linear)",
    ".npy": "NumPy float32 (linear)",
    ".exr": "OpenEXR float32 (linear, with layers: wgpu-cars truth)",
    ".json": "JSON",
    ".svg": "SVG",
    ".pdf": "PDF",
    ".jsonl": "JSON lines",
    ".mp4": "MP4 video, H.264 (the video extra)",
    ".gif": "GIF animation",
}
LDR = (".png", ".jpg", ".jpeg")  # display-encoded 8-bit images
LINEAR = (".hdr", ".npy")  # linear radiance
EXR = (".exr",)  # OpenEXR with layers (wgpu-cars truth; scene/exr.py write_exr)
IMAGE = LDR + LINEAR  # what `render -o` takes
JSON = (".json",)
PLOT = (".png", ".svg", ".pdf")  # matplotlib figures
JSONL = (".jsonl",)  # batch manifests (appended line by line, not through atomic_write)
VIDEO = (".mp4", ".gif")  # batch --video


def describe(formats) -> str:
    """``.png (PNG), .jpg (JPEG, no alpha), ...`` for messages."""
    return ", ".join(f"{ext} ({FORMATS[ext]})" for ext in formats)


def is_linear(path) -> bool:
    """True when an image path takes linear float data (.hdr, .npy) rather than an 8-bit display image."""
    return Path(path).suffix.lower() in LINEAR


def _key(path: Path) -> str:
    return os.path.normcase(os.path.realpath(os.path.abspath(path)))


def _same(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return _key(a) == _key(b)


def check_output(path, formats=IMAGE, what: str = "output") -> Path:
    """The path, checked: a supported extension, a writable place, not a directory. Raises OutputError."""
    if path is None or str(path) == "":
        raise OutputError(f"{what}: no output path given")
    if "\0" in str(path):
        raise OutputError(f"{what} {str(path)!r}: the path contains a NUL byte; no file can have that name")
    try:
        return _check_output(Path(os.path.expanduser(str(path))), formats, what)
    except OSError as exc:  # a name too long (ENAMETOOLONG), a loop of links, no permission to look
        raise OutputError(f"{what} {path}: cannot be written ({exc.strerror or type(exc).__name__})") from None


def _check_output(p: Path, formats, what: str) -> Path:
    suffix = p.suffix.lower()
    if p.is_dir():
        raise OutputError(f"{what} {p}: is a directory; give a file name ending in one of {', '.join(formats)}")
    if suffix not in formats:
        got = f"extension {p.suffix!r}" if p.suffix else "no file extension"
        raise OutputError(f"{what} {p}: {got}; supported: {describe(formats)}")
    # the nearest folder that exists must be a folder we may write into
    parent = Path(os.path.abspath(p)).parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{what} {p}: cannot create the folder: {parent} is a file")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{what} {p}: the folder {parent} is not writable")
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputError(f"{what} {p}: the file exists and is read-only")
    return p


def check_outputs(outputs, inputs=()) -> dict:
    """Check every output of one command before it does any work; returns ``{what: Path}``.

    ``outputs``: ``(what, path, formats)`` triples (``what`` names the option
    in messages, e.g. ``"--stats"``; a ``None`` path is skipped). ``inputs``:
    the files the command reads (``Scene.input_files()``, the scene path).
    Raises :class:`OutputError` for the first problem.
    """
    checked: dict = {}
    seen: list = []
    ins = [Path(os.path.expanduser(str(i))) for i in inputs if i is not None and str(i) not in ("", "builtin")]
    for what, path, formats in outputs:
        if path is None:
            continue
        p = check_output(path, formats, what)
        for other_what, other in seen:
            if _same(p, other):
                raise OutputError(f"{what} {p}: is the same file as {other_what} {other}; give each output its own file")
        for i in ins:
            if _same(p, i):
                raise OutputError(f"{what} {p}: is an input of this render ({i}); writing it would destroy it")
        seen.append((what, p))
        checked[what] = p
    return checked


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb", record: bool = True):
    """Open a temporary file beside ``path``; on success it replaces ``path`` in one rename.

    Missing folders are created. On any exception the temporary file is
    removed and ``path`` is untouched. A symbolic link is written through (the
    file it points to is replaced, the link stays). The new file gets the old
    file's permissions, or the usual ones for a new file (0666 minus the umask).
    The temporary file is locked while it exists and renamed while still open,
    so :func:`remove_stale` never takes a live writer's file (module docstring).
    ``record``: list the file in :data:`WRITTEN` (False for cache entries).
    """
    if "\0" in str(path):
        raise OutputError(f"{str(path)!r}: the path contains a NUL byte; no file can have that name")
    try:
        target = Path(os.path.realpath(os.path.abspath(os.path.expanduser(str(path)))))
        target.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(f"{path}: cannot create the folder {Path(path).parent}: a file is in the way") from None
    except OSError as exc:
        raise OutputError(f"{path}: cannot create the folder {Path(path).parent} ({exc.strerror or exc})") from None
    remove_stale(target.parent)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write in {target.parent} ({exc.strerror or exc})") from None
    replaced = False
    try:
        if fcntl is not None:
            with contextlib.suppress(OSError):  # a file system without locks: remove_stale goes by age alone
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
            try:
                perm = target.stat().st_mode & 0o7777
            except FileNotFoundError:
                umask = os.umask(0)
                os.umask(umask)
                perm = 0o666 & ~umask
            os.chmod(tmp, perm)
            os.replace(tmp, target)  # while still open and locked
            replaced = True
        if record:
            WRITTEN.append(Path(path))
    except BaseException as exc:
        if not replaced:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        if isinstance(exc, OSError):
            raise OutputError(f"{path}: cannot write ({exc.strerror or exc})") from None
        raise


def remove_stale(folder, force: bool = False) -> int:
    """Remove the temporary files that killed writers left in ``folder`` (module docstring); once per folder and
    process unless ``force``. Returns how many were removed. Never raises."""
    key = os.path.normcase(os.path.abspath(str(folder)))
    if key in _cleaned and not force:
        return 0
    _cleaned.add(key)
    removed = 0
    now = time.time()
    try:
        names = [e for e in os.scandir(folder) if e.name.startswith(".") and _TMP_NAME.match(e.name)]
    except OSError:
        return 0
    for entry in names:
        try:
            st = entry.stat(follow_symlinks=False)
            if not entry.is_file(follow_symlinks=False):
                continue
            age = now - st.st_mtime
            if fcntl is None:
                if age > STALE_TMP_NO_LOCK_S:
                    os.unlink(entry.path)
                    removed += 1
                continue
            if age <= STALE_TMP_S:
                continue  # a writer that has just made it may not have locked it yet
            fd = os.open(entry.path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # held by a live writer: BlockingIOError, keep it
            except OSError:
                continue
            finally:
                os.close(fd)  # closing drops the lock we took
            os.unlink(entry.path)
            removed += 1
        except OSError:
            continue
    return removed


@contextlib.contextmanager
def atomic_path(path):
    """A temporary path beside ``path``, with the same extension, for writers that want a file name (ffmpeg);
    on success it replaces ``path`` in one rename, on any exception it is removed and ``path`` is untouched."""
    target = Path(os.path.realpath(os.path.abspath(os.path.expanduser(str(path)))))
    with atomic_write(path) as f:  # the same folder checks, permissions and clean-up
        tmp = target.parent / f".{target.name}.{os.getpid()}.w{target.suffix}"
        try:
            yield tmp
            with open(tmp, "rb") as src:
                while chunk := src.read(1 << 20):
                    f.write(chunk)
        finally:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def write_bytes(path, data: bytes, record: bool = True) -> Path:
    with atomic_write(path, record=record) as f:
        f.write(data)
    return Path(path)


def write_json(path, obj, indent: int = 2) -> Path:
    """JSON text; NaN and Inf (not valid JSON) are written as null."""
    text = json.dumps(_json_safe(obj), indent=indent, allow_nan=False)
    return write_bytes(path, (text + "\n").encode("utf-8"))


def _json_safe(o):
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {str(k): _json_safe(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_json_safe(v) for v in o]
    if isinstance(o, np.generic):
        return _json_safe(o.item())
    if isinstance(o, np.ndarray):
        return _json_safe(o.tolist())
    if isinstance(o, Path):
        return str(o)
    return o


def _to_uint8(a: np.ndarray) -> np.ndarray:
    if a.dtype == np.uint8:
        return a
    if np.issubdtype(a.dtype, np.floating):
        return np.clip(np.rint(np.nan_to_num(a, nan=0.0) * 255.0), 0, 255).astype(np.uint8)
    raise OutputError(f"an 8-bit image needs uint8 or float data, got {a.dtype}")


def encode_image(img, suffix: str, background=(0.0, 0.0, 0.0)) -> bytes:
    """The bytes of ``img`` in the format of ``suffix`` (see the module docstring)."""
    suffix = suffix.lower()
    a = np.asarray(img)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3 or a.shape[2] not in (1, 2, 3, 4) or a.shape[0] < 1 or a.shape[1] < 1:
        raise OutputError(f"an image must be (H, W) or (H, W, 1..4), got shape {a.shape}")
    if suffix == ".npy":
        buf = io.BytesIO()
        np.save(buf, np.ascontiguousarray(a), allow_pickle=False)
        return buf.getvalue()
    if suffix == ".hdr":
        if not np.issubdtype(a.dtype, np.floating):
            raise OutputError("a .hdr file holds linear radiance: give float data (Renderer.render_hdr), not an 8-bit display image")
        rgb = a[:, :, :3] if a.shape[2] >= 3 else np.repeat(a[:, :, :1], 3, axis=2)
        return encode_hdr(rgb)
    if suffix not in LDR:
        raise OutputError(f"cannot write {suffix or 'a file without extension'} images; supported: {describe(IMAGE)}")
    u8 = _to_uint8(a)
    c = u8.shape[2]
    buf = io.BytesIO()
    if suffix == ".png":
        mode = {1: "L", 2: "LA", 3: "RGB", 4: "RGBA"}[c]
        Image.fromarray(np.ascontiguousarray(u8 if c > 1 else u8[:, :, 0]), mode).save(buf, format="PNG", compress_level=PNG_LEVEL)
        return buf.getvalue()
    # JPEG has no alpha: flatten onto the background (display values in [0, 1])
    if c in (2, 4):
        alpha = u8[:, :, -1:].astype(np.float32) / 255.0
        col = u8[:, :, :-1].astype(np.float32)
        bg = np.asarray(background, dtype=np.float32).reshape(-1)[: col.shape[2]] * 255.0
        u8 = np.clip(np.rint(col * alpha + bg * (1.0 - alpha)), 0, 255).astype(np.uint8)
    mode = "L" if u8.shape[2] == 1 else "RGB"
    Image.fromarray(np.ascontiguousarray(u8 if mode == "RGB" else u8[:, :, 0]), mode).save(buf, format="JPEG", quality=95)
    return buf.getvalue()


# zlib level of PNG files: 1 writes a 1280x720 frame 4.6x faster than Pillow's default 6 (186 against 854 ms on this
# project's loaded 2-core host) for a 16% larger file (884 against 763 KB); the file is the same valid PNG, the pixels
# the same (docs/performance.md, cold start)
PNG_LEVEL = 1


def write_image(path, img, background=(0.0, 0.0, 0.0)) -> Path:
    """Write ``img`` in the format its extension names; atomically. Returns the path.

    ``img``: (H, W[, C]) uint8 display values, or float (display values in
    [0, 1] for .png/.jpg; linear radiance for .hdr; stored as given in .npy).
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in IMAGE:
        got = f"extension {p.suffix!r}" if p.suffix else "no file extension"
        raise OutputError(f"{p}: {got}; supported: {describe(IMAGE)}")
    return write_bytes(p, encode_image(img, suffix, background))


def encode_png16(img) -> bytes:
    """A 16-bit greyscale PNG of (H, W) unsigned integers below 65536 (ids: the render data's ``instance`` and ``semantic``)."""
    a = np.asarray(img)
    if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] < 1 or a.dtype.kind not in "ui":
        raise OutputError(f"a 16-bit PNG holds (H, W) integers, got {a.dtype} {a.shape}")
    if a.size and (int(a.min()) < 0 or int(a.max()) > 65535):
        raise OutputError(f"a 16-bit PNG holds integers in [0, 65535], got up to {int(a.max())}")
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(a.astype(np.uint16))).save(buf, format="PNG")
    return buf.getvalue()


def encode_exr(channels: dict) -> bytes:
    """The bytes of a ZIP-compressed scanline OpenEXR file of ``{name: (H, W)}`` channels: uint32 arrays as UINT channels,
    everything else as FLOAT (NaN as 0, +-Inf as +-float32 max: a file never holds a non-finite value). The same
    channels give the same bytes."""
    try:
        import OpenEXR  # noqa: PLC0415  a dependency, imported only by the writers that need it
    except ImportError:
        raise OutputError("writing OpenEXR needs the OpenEXR package (pip install 'OpenEXR>=3.2')") from None
    big = float(np.finfo(np.float32).max)
    data = {}
    for k, v in channels.items():
        a = np.asarray(v)
        if a.dtype == np.uint32:
            data[k] = np.ascontiguousarray(a)
        else:
            data[k] = np.ascontiguousarray(np.nan_to_num(a.astype(np.float32), nan=0.0, posinf=big, neginf=-big))
    shapes = {a.shape for a in data.values()}
    if not data or len(shapes) != 1 or len(next(iter(shapes))) != 2:
        raise OutputError(f"EXR channels must all be (H, W) and the same size, got {sorted(shapes)}")
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with tempfile.TemporaryDirectory(prefix="wgpu-cars-exr-") as d:
        tmp = os.path.join(d, "image.exr")
        with OpenEXR.File(header, data) as f:
            f.write(tmp)
        with open(tmp, "rb") as f:
            return f.read()


def write_exr(path, channels: dict) -> Path:
    """Write float32 channels ``{name: (H, W)}`` (``R G B`` at the top level, layers as ``layer.R``) as a
    ZIP-compressed scanline OpenEXR file, atomically (:func:`atomic_path`). Returns the path."""
    try:
        import OpenEXR  # noqa: PLC0415  a dependency, imported only by the one writer that needs it
    except ImportError:
        raise OutputError(f"{path}: writing OpenEXR needs the OpenEXR package (pip install 'OpenEXR>=3.2')") from None
    data = {k: np.ascontiguousarray(np.nan_to_num(np.asarray(v, np.float32), nan=0.0, posinf=65504.0, neginf=0.0))
            for k, v in channels.items()}
    shapes = {a.shape for a in data.values()}
    if len(shapes) != 1 or len(next(iter(shapes))) != 2:
        raise OutputError(f"{path}: EXR channels must all be (H, W) and the same size, got {sorted(shapes)}")
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with atomic_path(path) as tmp, OpenEXR.File(header, data) as f:
        f.write(str(tmp))
    return Path(path)
