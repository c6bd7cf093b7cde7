"""WGSL loading from ``shaders_wgsl/`` with ``#include`` reuse and variants.

The loader understands a few line directives, each alone on its line:

``#include "common/brdf.wgsl"``
    Inserts that file once per module (later includes of the same file are
    skipped), paths relative to the shader root.
``#if NAME`` / ``#if !NAME`` / ``#elif NAME`` / ``#else`` / ``#endif``
    Keeps or drops lines by a variant flag. Flags select features that change
    bindings (a shadow map, IBL maps); numeric tunables are WGSL ``override``
    constants set per pipeline instead.

One flag is built in: ``STRICT_HDR``, false except inside :func:`strict_hdr`
(``wgpu-cars stress``). ``common/math.wgsl`` then lets non-finite and
negative values through ``sanitize_hdr`` and ``safe_normalize`` instead of
replacing them, so a NaN made anywhere in the chain reaches a target where a
read-back counts it. Production pipelines never compile that variant: the
flag is part of every module and pipeline cache key (:func:`variant_key`).

Every output line remembers its file and line, so a naga error such as
``wgsl:212:9`` is reported as ``passes/lighting.wgsl:48:9`` with that line.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import wgpu

from ..errors import ShaderError  # part of this module's API

_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$')
_IF = re.compile(r"^\s*#(if|elif)\s+(!?)\s*([A-Za-z_][A-Za-z0-9_]*)\s*$")
_ELSE = re.compile(r"^\s*#else\s*$")
_ENDIF = re.compile(r"^\s*#endif\s*$")
# naga's codespan frame (see _frame_location): "┌─ NAME:LINE:COL", "NN │ code", "   │ ^^^ label", "   = note"
_FRAME_HEAD = re.compile(r"┌─ (.*):(\d+):(\d+)\s*$")
_FRAME_ROW = re.compile(r"^\s*(\d+) │ (.*)$")
_FRAME_MARK = re.compile(r"^\s*│ (.*\S.*)$")
_FRAME_BLANK = re.compile(r"^\s*│()\s*$")
_FRAME_NOTE = re.compile(r"^\s+= (.*)$")


# True inside strict_hdr(): a per-thread (per-context) switch, so one thread's stress run does not change another's frames
_STRICT_HDR = contextvars.ContextVar("wgpu_cars_strict_hdr", default=False)
BUILTIN_FLAGS = ("STRICT_HDR",)


@contextlib.contextmanager
def strict_hdr(on: bool = True):
    """Compile and use the STRICT_HDR variants of every shader inside this block (this thread only).

    Sanitizing becomes visible: ``sanitize_hdr`` passes NaN, Inf and negative values through (it
    still clamps finite values above the fp16 range, which is the storage's saturation, not a bug)
    and ``safe_normalize`` returns a non-finite input as it is. Pipelines built inside the block
    are cached apart from the production ones. Textures made inside (IBL maps, the environment
    cube) hold strict results: use a renderer made for the strict run.
    """
    token = _STRICT_HDR.set(bool(on))
    try:
        yield
    finally:
        _STRICT_HDR.reset(token)


def variant_key() -> tuple:
    """What, beyond a program's own flags, changes the module built from it: the shader root and the built-in flags."""
    return (str(shader_root()), _STRICT_HDR.get())


def shader_root() -> Path:
    """The WGSL folder: the installed package data, else the repository's ``shaders_wgsl``."""
    env = os.environ.get("WGPU_CARS_SHADERS")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent.parent  # wgpu_cars/
    installed = here / "_shaders"
    if installed.is_dir():
        return installed
    repo = here.parent / "shaders_wgsl"
    if repo.is_dir():
        return repo
    raise FileNotFoundError(f"shader folder not found: looked for {installed} and {repo}")



@dataclass
class ShaderSource:
    name: str
    text: str
    line_map: list = field(default_factory=list)  # output line i -> (file, line)

    def locate(self, line: int) -> tuple[str, int]:
        if 1 <= line <= len(self.line_map):
            return self.line_map[line - 1]
        return (self.name, line)


class _Builder:
    def __init__(self, root: Path, flags: dict):
        self.root = root
        self.flags = flags
        self.lines: list[str] = []
        self.line_map: list[tuple[str, int]] = []
        self.included: set[str] = set()

    def add_text(self, origin: str, text: str) -> None:
        for i, line in enumerate(text.splitlines(), 1):
            self.lines.append(line)
            self.line_map.append((origin, i))

    def add_file(self, rel: str, stack: tuple = ()) -> None:
        rel = rel.replace("\\", "/")
        if rel in self.included:
            return
        path = self.root / rel
        if not path.is_file():
            where = f" (included from {stack[-1][0]}:{stack[-1][1]})" if stack else ""
            raise ShaderError(f"{rel}: shader file not found{where}; shader root is {self.root}")
        self.included.add(rel)
        # conditional stack entries: [taking_now, some_branch_taken, parent_active]
        cond: list[list[bool]] = []
        for lineno, line in enumerate(path.read_text().splitlines(), 1):
            active = all(c[0] for c in cond)
            m = _IF.match(line)
            if m:
                kind, neg, name = m.groups()
                if name not in self.flags:
                    raise ShaderError(f"{rel}:{lineno}: unknown variant flag {name!r}; flags given: {sorted(self.flags)}")
                value = bool(self.flags[name]) != bool(neg)
                if kind == "if":
                    cond.append([value, value, active])
                else:
                    if not cond:
                        raise ShaderError(f"{rel}:{lineno}: #elif without #if")
                    top = cond[-1]
                    take = (not top[1]) and value
                    top[0], top[1] = take, top[1] or take
                continue
            if _ELSE.match(line):
                if not cond:
                    raise ShaderError(f"{rel}:{lineno}: #else without #if")
                top = cond[-1]
                top[0], top[1] = not top[1], True
                continue
            if _ENDIF.match(line):
                if not cond:
                    raise ShaderError(f"{rel}:{lineno}: #endif without #if")
                cond.pop()
                continue
            if not active:
                continue
            m = _INCLUDE.match(line)
            if m:
                self.add_file(m.group(1), stack + ((rel, lineno),))
                continue
            if line.lstrip().startswith("#"):
                raise ShaderError(f"{rel}:{lineno}: unknown directive: {line.strip()}")
            self.lines.append(line)
            self.line_map.append((rel, lineno))
        if cond:
            raise ShaderError(f"{rel}: {len(cond)} #if without #endif")


def load(entry: str, flags: dict | None = None, header: str = "", header_name: str = "<generated header>") -> ShaderSource:
    """Resolve ``entry`` (relative to the shader root) with includes and flags (and the built-in ``STRICT_HDR``)."""
    b = _Builder(shader_root(), {"STRICT_HDR": _STRICT_HDR.get(), **(flags or {})})
    if header:
        b.add_text(header_name, header)
    b.add_file(entry)
    return ShaderSource(entry, "\n".join(b.lines) + "\n", b.line_map)


def _frame_location(message: str):
    """(generated line, col, span text) of naga's most precise caret label, else of the frame header, else None.

    naga prints a codespan frame: ``┌─ NAME:LINE:COL`` (NAME is ``wgsl`` for
    parse errors, the module label for validation errors), numbered source rows
    ``24 │ code`` and caret rows ``   │     ^^^^ label`` under them. A validation
    error's header points at the enclosing function; the single-row caret label
    marks the offending expression, so it wins.
    """
    last_row = None
    for ln in message.splitlines():
        m = _FRAME_ROW.match(ln)
        if m:
            last_row = (int(m.group(1)), m.group(2))
            continue
        m = _FRAME_MARK.match(ln)
        if m and last_row and "^" in m.group(1) and "╰" not in m.group(1):
            marks = m.group(1)
            a = marks.index("^")
            b = a
            while b < len(marks) and marks[b] == "^":
                b += 1
            return last_row[0], None, last_row[1][a:b]
    m = _FRAME_HEAD.search(message)
    if m:
        return int(m.group(2)), int(m.group(3)), ""
    return None


def _strip_wgpu_scaffolding(message: str) -> str:
    """naga's own text: without wgpu's "Validation Error / Caused by / In wgpuDevice..." lines and the repeated cause chain."""
    text = message.split("parsing error:", 1)[-1] if "parsing error:" in message else message
    text = text.replace("Shader validation error:", "")
    keep = [ln for ln in text.splitlines()
            if ln.strip() not in ("Validation Error", "Caused by:") and not ln.strip().startswith("In wgpuDevice")]
    # wgpu-py appends the error's sources again after blank lines; drop them when already said
    blocks = "\n".join(keep).strip("\n").split("\n\n\n")
    seen = {ln.strip().lstrip("= ").strip() for ln in blocks[0].splitlines()}
    out = [blocks[0]] + [b for b in blocks[1:] if any(ln.strip() and ln.strip() not in seen for ln in b.splitlines())]
    return "\n\n".join(out).strip()


def _remap_frame(src: ShaderSource, body: str) -> str:
    """Frame header and row numbers in original file lines instead of generated-module lines."""
    lines = body.splitlines()
    rows = [int(m.group(1)) for m in map(_FRAME_ROW.match, lines) if m]
    head_file = None
    hm = next((m for m in map(_FRAME_HEAD.search, lines) if m), None)
    if hm:
        head_file = src.locate(int(hm.group(2)))[0]
    width = max([len(str(src.locate(r)[1])) for r in rows] + [1])
    out = []
    for ln in lines:
        m = _FRAME_HEAD.search(ln)
        if m:
            f, fl = src.locate(int(m.group(2)))
            out.append(f"{' ' * width} ┌─ {f}:{fl}:{m.group(3)}")
            continue
        m = _FRAME_ROW.match(ln)
        if m:
            f, fl = src.locate(int(m.group(1)))
            note = f"   ({f})" if head_file and f != head_file else ""
            out.append(f"{fl:>{width}} │ {m.group(2)}{note}")
            continue
        m = _FRAME_MARK.match(ln) or _FRAME_BLANK.match(ln)
        if m:
            out.append(f"{' ' * width} │ {m.group(1)}".rstrip())
            continue
        m = _FRAME_NOTE.match(ln)
        if m:
            out.append(f"{' ' * width} = {m.group(1)}")
            continue
        out.append(ln)
    return "\n".join(out)


def format_naga_error(src: ShaderSource, message: str) -> str:
    """naga's error with its location in ``file:line:col`` of the original files, the source line, and naga's text.

    Format::

        common/bad_helper.wgsl:5:12: error in shader module passes/bad_include.wgsl
            return c * vec4f(0.5, 0.5, 0.5, 1.0);
                       ^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
        naga: Function [0] 'tint' is invalid
          ┌─ common/bad_helper.wgsl:4:1
          ...
    """
    body = _strip_wgpu_scaffolding(message)
    loc = _frame_location(message)
    src_lines = src.text.splitlines()
    if loc is None:
        return body if body.startswith(src.name) else f"{src.name}: {body}"
    line, col, span = loc
    code = src_lines[line - 1] if 1 <= line <= len(src_lines) else ""
    if span.strip() and code.find(span.strip()) >= 0:
        col = code.find(span.strip()) + 1
    col = col or 1
    fname, fline = src.locate(line)
    indent = len(code) - len(code.lstrip())
    marker = " " * max(col - 1 - indent, 0) + "^" * max(len(span.strip()), 1)
    head = f"{fname}:{fline}:{col}: error in shader module {src.name}\n    {code.strip()}\n    {marker}\n"
    return head + "naga: " + _remap_frame(src, body)


def compile_module(device, src: ShaderSource, label: str | None = None):
    """``device.create_shader_module`` with errors mapped back to the original files."""
    try:
        return device.create_shader_module(label=label or src.name, code=src.text)
    except wgpu.GPUError as exc:
        raise ShaderError(format_naga_error(src, str(exc))) from None
    except Exception as exc:  # wgpu-py raises GPUValidationError, a GPUError subclass; be safe
        raise ShaderError(format_naga_error(src, str(exc))) from None
