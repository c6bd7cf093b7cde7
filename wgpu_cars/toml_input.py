"""The one reader of the project's TOML files (scene files and job files): read, flatten, validate.

::

    data = toml_input.read(path, "scene file")      # a dict, or one AssetError line naming the file
    flat = toml_input.flatten(data["settings"])     # {"ssao.samples": 16, ...}, nested tables as dotted keys
    v = toml_input.Validator(path)                   # checks values, and fails naming the file and key path
    v.keys(data, ("name", "models"), "")             # unknown keys -> "file: key: unknown key (did you mean ...)"
    n = v.number(data["count"], "count", lo=1, integer=True)

What :func:`read` accepts and refuses, each refusal one :class:`~wgpu_cars.errors.AssetError` line that
names the file:

* a UTF-8 byte-order mark is skipped (as the OBJ, MTL and glTF readers do);
* a TOML syntax error keeps tomllib's line and column (``x.toml: TOML syntax error: Expected '=' after a key
  in a key/value pair (at line 3, column 5)``);
* text that is not UTF-8 names the byte;
* a file that cannot be read names the operating system's reason (a name too long, a folder, no permission, a
  NUL in the path);
* nesting deeper than :data:`~wgpu_cars.limits.MAX_NESTING` levels (``WGPU_CARS_MAX_NESTING``, default 64;
  no scene or job file needs more than 4) is refused before anything walks it, and so is nesting too deep for
  tomllib itself (it recurses, and Python stops it after a few hundred levels).

:func:`flatten` is iterative: a table nested thousands of levels deep (dotted keys ``a.a.a...`` are not nested
syntax, tomllib reads them without recursion) is refused with the cap, never a ``RecursionError``.

This module imports only :mod:`wgpu_cars.errors`, :mod:`wgpu_cars.limits` and :mod:`wgpu_cars.userpath`, so the settings, the scene
loader and the batch jobs all use it without an import cycle.
"""

from __future__ import annotations

import codecs
import difflib
import json
import math
from pathlib import Path

from . import limits
from .errors import AssetError, SettingsError
from .limits import MAX_COORDINATE
from .userpath import os_reason
from .userpath import show as show_path

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib


class InputError(AssetError):
    """An error already worded as ``file.toml: key.path: problem`` (loaders re-raise it as it is)."""


def read(path, what: str = "TOML file") -> dict:
    """The table of a TOML file (``what`` names the kind of file in messages); see the module docstring."""
    path = Path(path)
    shown = show_path(path)
    try:
        raw = path.read_bytes()
    except ValueError:  # a NUL byte in the path: no file can have that name
        raise AssetError(f"{shown}: cannot read: the path contains a NUL byte") from None
    except OSError as exc:
        raise AssetError(f"{shown}: cannot read ({os_reason(exc)})") from None
    bom = len(codecs.BOM_UTF8) if raw.startswith(codecs.BOM_UTF8) else 0
    try:
        text = raw[bom:].decode("utf-8")
    except UnicodeDecodeError as exc:
        raise AssetError(f"{shown}: not UTF-8 text ({exc.reason} at byte {exc.start + bom}); is this a {what}?") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise AssetError(f"{shown}: TOML syntax error: {exc}") from None
    except RecursionError:
        raise AssetError(f"{shown}: arrays or tables nested too deeply to read (hundreds of levels); a {what} needs a few") from None
    deepest = depth(data)
    cap = limits.MAX_NESTING.value
    if deepest > cap:
        limits.MAX_NESTING.check(deepest, shown, "arrays and tables nested inside each other", f"a {what} needs a few")
    return data


def depth(value) -> int:
    """How many tables and arrays are nested inside each other in ``value`` (0 for a scalar); iterative."""
    deepest = 0
    stack = [(value, 0)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, dict):
            items = v.values()
        elif isinstance(v, list):
            items = v
        else:
            continue
        d += 1
        deepest = max(deepest, d)
        stack.extend((x, d) for x in items if isinstance(x, (dict, list)))
    return deepest


def flatten(table: dict, prefix: str = "", source: str = "") -> dict:
    """``{"a": {"b": 1}, "c": 2}`` -> ``{"a.b": 1, "c": 2}``, in the table's order. Iterative; nesting deeper
    than :data:`~wgpu_cars.limits.MAX_NESTING` is a :class:`SettingsError` (``source`` names where it came from)."""
    out: dict = {}
    cap = limits.MAX_NESTING.value
    stack = [(prefix, iter(table.items()))]
    while stack:
        pre, items = stack[-1]
        for k, v in items:
            if isinstance(v, dict):
                if len(stack) >= cap:
                    where = f"{source}: " if source else ""
                    raise SettingsError(f"{where}{pre}{k}: tables nested more than {cap} levels deep; "
                                        f"set {limits.MAX_NESTING.env} to raise the cap")
                stack.append((f"{pre}{k}.", iter(v.items())))
                break
            out[f"{pre}{k}"] = v
        else:
            stack.pop()
    return out


def show(v) -> str:
    """A value as TOML-ish text for messages (at most 60 characters)."""
    if isinstance(v, dict):
        return "a table"
    try:
        text = json.dumps(v)
    except (TypeError, ValueError, RecursionError):
        text = repr(v) if not isinstance(v, list) else f"an array of {len(v)}"
    return text if len(text) <= 60 else text[:57] + "..."


class Validator:
    """The file being read: checks values and turns problems into one line naming the file and the key path."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.dir = self.path.parent

    def fail(self, where: str, msg: str):
        raise InputError(f"{self.path}: {where}: {msg}" if where else f"{self.path}: {msg}")

    def keys(self, table, allowed, where: str):
        if not isinstance(table, dict):
            self.fail(where, f"expected a table, got {show(table)}")
        for k in table:
            if k not in allowed:
                near = difflib.get_close_matches(k, allowed, n=1)
                hint = f" (did you mean {near[0]!r}?)" if near else ""
                self.fail(f"{where}.{k}" if where else k, f"unknown key{hint}; valid keys: {', '.join(allowed)}")

    # -- values ---------------------------------------------------------------
    def number(self, v, where, lo=None, hi=None, integer=False):
        ok = isinstance(v, (int, float)) and not isinstance(v, bool)
        if integer and not (isinstance(v, int) and not isinstance(v, bool)):
            self.fail(where, f"expected an integer, got {show(v)}")
        if not ok:
            self.fail(where, f"expected a number, got {show(v)}")
        if not math.isfinite(v):
            self.fail(where, f"expected a finite number, got {v}")
        if abs(v) > MAX_COORDINATE and (hi is None or hi > MAX_COORDINATE) and (lo is None or lo < -MAX_COORDINATE or v > 0):
            self.fail(where, f"must be within +-{MAX_COORDINATE:g} (larger numbers overflow float32 on the GPU), got {v:g}")
        if lo is not None and v < lo or hi is not None and v > hi:
            rng = f">= {lo}" if hi is None else (f"<= {hi}" if lo is None else f"in [{lo}, {hi}]")
            self.fail(where, f"must be {rng}, got {v}")
        return int(v) if integer else float(v)

    def count(self, v, where, cap, lo: int = 1) -> int:
        """A whole number >= ``lo`` within a :class:`~wgpu_cars.limits.Cap` (the message names its variable)."""
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(where, f"expected a whole number, got {show(v)}")
        if v < lo:
            self.fail(where, f"must be in [{lo}, {cap.value}], got {v}")
        if v > cap.value:
            self.fail(where, f"{v:,} {cap.unit}, more than the cap of {cap.value:,}; set {cap.env} to raise the cap")
        return v

    def vector(self, v, where, n=3, lo=None, hi=None, sizes=None):
        sizes = sizes or (n,)
        if not (isinstance(v, list) and len(v) in sizes and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
            want = " or ".join(str(s) for s in sizes)
            self.fail(where, f"expected {want} numbers, got {show(v)}")
        return tuple(self.number(x, f"{where}[{i}]", lo, hi) for i, x in enumerate(v))

    def boolean(self, v, where):
        if not isinstance(v, bool):
            self.fail(where, f"expected true or false, got {show(v)}")
        return v

    def string(self, v, where, choices=None):
        if not isinstance(v, str) or not v:
            self.fail(where, f"expected a non-empty string, got {show(v)}")
        if choices is not None and v not in choices:
            self.fail(where, f"expected one of {', '.join(choices)}, got {show(v)}")
        return v

    def file(self, v, where) -> Path:
        text = self.string(v, where)
        if "\0" in text:
            self.fail(where, f"the path {show_path(text)} contains a NUL byte")
        p = Path(text).expanduser()
        p = p if p.is_absolute() else self.dir / p
        try:
            found = p.is_file()
        except OSError as exc:  # a name too long, a loop of links: is_file() raises these
            self.fail(where, f"cannot read {show_path(p)} ({os_reason(exc)})")
        if not found:
            self.fail(where, f"file not found: {show_path(p)}")
        return p

    def scale(self, v, where):
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            s = (self.number(v, where),) * 3
        elif isinstance(v, list) and len(v) == 3 and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            s = tuple(self.number(x, f"{where}[{i}]") for i, x in enumerate(v))
        else:
            self.fail(where, f"expected a number or 3 numbers, got {show(v)}")
        if any(abs(x) < 1e-12 for x in s):
            self.fail(where, f"a scale of 0 flattens the model and breaks its normals; got {show(v)}")
        return s
