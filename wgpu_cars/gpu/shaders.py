"""WGSL loading from ``shaders_wgsl/`` with ``#include`` reuse and variants.

The loader understands a few line directives, each alone on its line:

``#include "common/brdf.wgsl"``
    Inserts that file once per module (later includes of the same file are
    skipped), paths relative to the shader root.
``#if NAME`` / ``#if !NAME`` / ``#elif NAME`` / ``#else`` / ``#endif``
    Keeps or drops lines by a variant flag. Flags select features that change
    bindings (a shadow map, IBL maps); numeric tunables are WGSL ``override``
    constants set per pipeline instead.

Every output line remembers its file and line, so a naga error such as
``wgsl:212:9`` is reported as ``passes/lighting.wgsl:48:9`` with that line.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import wgpu

_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$')
_IF = re.compile(r"^\s*#(if|elif)\s+(!?)\s*([A-Za-z_][A-Za-z0-9_]*)\s*$")
_ELSE = re.compile(r"^\s*#else\s*$")
_ENDIF = re.compile(r"^\s*#endif\s*$")
# naga prints parse errors as "wgsl:LINE:COL" and validation errors as "┌─ :LINE:COL"
_NAGA_LOC = re.compile(r"(?:wgsl|(?<=─ )):(\d+):(\d+)")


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


class ShaderError(RuntimeError):
    """A shader failed to load or compile; the message names file and line."""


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
    """Resolve ``entry`` (relative to the shader root) with includes and flags."""
    b = _Builder(shader_root(), dict(flags or {}))
    if header:
        b.add_text(header_name, header)
    b.add_file(entry)
    return ShaderSource(entry, "\n".join(b.lines) + "\n", b.line_map)


def format_naga_error(src: ShaderSource, message: str) -> str:
    """Rewrite naga's ``wgsl:L:C`` locations into ``file:line:col`` with the source line."""
    m = _NAGA_LOC.search(message)
    head = ""
    if m:
        line, col = int(m.group(1)), int(m.group(2))
        fname, fline = src.locate(line)
        code = src.text.splitlines()[line - 1] if line - 1 < len(src.text.splitlines()) else ""
        head = f"{fname}:{fline}:{col}: error in shader module {src.name}\n    {code.strip()}\n"
    # drop wgpu's "Caused by" scaffolding, keep naga's own text
    body = message.split("parsing error:", 1)[-1] if "parsing error:" in message else message
    body = _NAGA_LOC.sub(lambda mm: "{}:{}".format(*src.locate(int(mm.group(1)))) + f":{mm.group(2)}", body)
    return (head + "naga: " + body.strip()) if head else f"{src.name}: " + body.strip()


def compile_module(device, src: ShaderSource, label: str | None = None):
    """``device.create_shader_module`` with errors mapped back to the original files."""
    try:
        return device.create_shader_module(label=label or src.name, code=src.text)
    except wgpu.GPUError as exc:
        raise ShaderError(format_naga_error(src, str(exc))) from None
    except Exception as exc:  # wgpu-py raises GPUValidationError, a GPUError subclass; be safe
        raise ShaderError(format_naga_error(src, str(exc))) from None
