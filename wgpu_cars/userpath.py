"""A user's path, probed without an exception escaping: names too long, NUL bytes, loops of links, folders.

``pathlib``'s ``is_file()`` and ``exists()`` return False for a missing file but raise ``OSError`` for a name that
is too long (ENAMETOOLONG) or a permission problem, and ``open()`` raises ``ValueError`` for a NUL byte. The
loaders call :func:`is_file` instead, which turns each of those into one :class:`~wgpu_cars.errors.AssetError`
line naming the path and the operating system's reason. Imports only :mod:`wgpu_cars.errors`.
"""

from __future__ import annotations

from pathlib import Path

from .errors import AssetError


def os_reason(exc: BaseException) -> str:
    """The operating system's reason, without the path (the message names it once): ``File name too long``."""
    if isinstance(exc, OSError):
        return exc.strerror or type(exc).__name__
    return str(exc) or type(exc).__name__


def show(path) -> str:
    """A path for a message: as it is, unless it holds characters a terminal would hide or mangle (NUL, newlines)."""
    text = str(path)
    return text if text.isprintable() else repr(text)


def is_file(path, error=AssetError) -> bool:
    """Whether ``path`` is a file; False when nothing is there. A path no file can have (a NUL byte, a name too
    long) or that cannot be looked at (no permission) is ``error``: ``path: cannot read (reason)``."""
    text = str(path)
    if "\0" in text:
        raise error(f"{show(path)}: cannot read: the path contains a NUL byte")
    try:
        return Path(text).is_file()
    except OSError as exc:
        raise error(f"{show(path)}: cannot read ({os_reason(exc)})") from None


def exists(path, error=AssetError) -> bool:
    """Like :func:`is_file`, for anything (a folder too)."""
    text = str(path)
    if "\0" in text:
        raise error(f"{show(path)}: cannot read: the path contains a NUL byte")
    try:
        return Path(text).exists()
    except OSError as exc:
        raise error(f"{show(path)}: cannot read ({os_reason(exc)})") from None
