"""The typed API boundary: argument checks that name the argument, and attributes checked like the constructor's.

Every public constructor and function checks what it is given before it uses it, and says which argument is
wrong in one line (:class:`~wgpu_cars.errors.SettingsError` for the renderer's and functions' arguments,
:class:`~wgpu_cars.errors.AssetError` for scene data, as the constructors' value checks already were)::

    Renderer(cache_dir=123)     -> SettingsError: Renderer(cache_dir=123): expected a folder path, None or False, got int
    renderer.render("s.toml")   -> SettingsError: render(scene='s.toml'): expected a Scene (load_scene(path) makes one ...)
    camera.fov_y = 0            -> AssetError: camera fov_y must be in [0.1, 179] degrees, got 0

:class:`Checked` makes a dataclass check an attribute set after construction exactly as its constructor does
(the constructor runs on the changed values; the object takes the checked result, or keeps its old values and
raises). It costs one construction per assignment (Camera: about 20 us), nothing per frame.
"""

from __future__ import annotations

import math
import os
from dataclasses import fields

from .errors import SettingsError


def type_name(v) -> str:
    return type(v).__name__


def show(v) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def instance(value, types, call: str, arg: str, expected: str, error=SettingsError, none: bool = False):
    """``value`` when it is one of ``types`` (or None, with ``none``); else ``error``: ``call(arg=value): expected ...``."""
    types = types if isinstance(types, tuple) else (types,)
    if none and value is None:
        return value
    if isinstance(value, types) and not (isinstance(value, bool) and bool not in types):
        return value
    raise error(f"{call}({arg}={show(value)}): expected {expected}, got {type_name(value)}")


def number(value, what: str, error=SettingsError, finite: bool = True) -> float:
    """A real number (not a bool, not a string), finite unless ``finite`` is False (the caller's range check says
    more); else ``error``: ``what must be a number, got ...``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) and not _is_numpy_number(value):
        raise error(f"{what} must be a number, got {show(value)} ({type_name(value)})")
    v = float(value)
    if finite and not math.isfinite(v):
        raise error(f"{what} must be finite, got {v}")
    return v


def _is_numpy_number(value) -> bool:
    t = type(value)
    return t.__module__ == "numpy" and hasattr(value, "dtype") and value.dtype.kind in "iuf" and getattr(value, "ndim", 1) == 0


def path(value, call: str, arg: str, error=SettingsError):
    """A file or folder path: ``str`` or ``os.PathLike``; else ``error`` naming the argument."""
    if isinstance(value, (str, os.PathLike)):
        return value
    raise error(f"{call}({arg}={show(value)}): expected a file path (str or os.PathLike), got {type_name(value)}")


class Checked:
    """Mixin for dataclasses: a field set after construction goes through the constructor's checks (module docstring).

    The class's ``__post_init__`` ends with ``self._checked_ready()``; before that, assignments are plain (the
    constructor's own)."""

    def _checked_ready(self) -> None:
        object.__setattr__(self, "_checked_done", True)

    def __setattr__(self, name, value):
        if not self.__dict__.get("_checked_done") or name not in getattr(self, "__dataclass_fields__", {}):
            object.__setattr__(self, name, value)
            return
        kw = {f.name: getattr(self, f.name) for f in fields(self) if f.init}
        kw[name] = value
        new = type(self)(**kw)  # raises, naming the attribute, and leaves self as it was
        for f in fields(self):
            object.__setattr__(self, f.name, getattr(new, f.name))
