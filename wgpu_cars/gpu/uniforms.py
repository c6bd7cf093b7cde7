"""The Python <-> WGSL contracts, each declared once: structs and enums.

A :class:`Struct` is declared once in Python. It produces both the numpy dtype
used to pack the bytes (offsets follow the WGSL host-shareable layout rules,
so scalars, vec2 and vec3 members pack as WGSL packs them) and the WGSL
``struct`` text that the shader loader prepends. The two can therefore not
drift apart. Matrices are given in the usual mathematical convention
(``m[row, col]``) and written column-major, as WGSL reads them.

The enums (:mod:`wgpu_cars.vocab`) are the other half: a shader module whose
text names one of their members gets ``const LIGHTING_MODEL_BLINN_PHONG: u32 = 1u;``
in its generated header (:func:`enums_used`, :func:`wgsl_enums`), so no number is
written on both sides.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..vocab import Enum

# WGSL scalar/vector/matrix types: (align, size, numpy base, shape)
_PRIMS = {
    "f32": (4, 4, np.float32, ()),
    "i32": (4, 4, np.int32, ()),
    "u32": (4, 4, np.uint32, ()),
    "vec2f": (8, 8, np.float32, (2,)),
    "vec3f": (16, 12, np.float32, (3,)),
    "vec4f": (16, 16, np.float32, (4,)),
    "vec2i": (8, 8, np.int32, (2,)),
    "vec4i": (16, 16, np.int32, (4,)),
    "vec2u": (8, 8, np.uint32, (2,)),
    "vec4u": (16, 16, np.uint32, (4,)),
    "mat4x4f": (16, 64, np.float32, (4, 4)),
}

_ARRAY_RE = re.compile(r"^array<\s*([A-Za-z0-9_]+)\s*,\s*(\d+)\s*>$")


def _round_up(align: int, n: int) -> int:
    return (n + align - 1) // align * align


@dataclass(frozen=True)
class _Field:
    name: str
    wgsl: str
    offset: int
    align: int
    size: int
    np_format: object
    is_matrix: bool
    natural_align: int  # what WGSL itself aligns the type to (a nested uniform struct is aligned to 16 by @align)


class Struct:
    """A WGSL struct with its numpy mirror.

    ``fields`` is a sequence of ``(name, type)``; a type is a WGSL primitive
    name, another :class:`Struct`, or ``"array<T, N>"`` where T is a primitive
    or the name of a Struct passed in ``structs``.
    """

    def __init__(self, name: str, fields, structs: dict | None = None, uniform: bool = True):
        self.name = name
        self.uniform = uniform
        structs = dict(structs or {})
        laid = []
        offset = 0
        max_align = 4
        for fname, ftype in fields:
            align, size, fmt, wgsl, is_mat = self._resolve(ftype, structs)
            offset = _round_up(align, offset)
            laid.append(_Field(fname, wgsl, offset, align, size, fmt, is_mat, self._natural_align(ftype, structs)))
            offset += size
            max_align = max(max_align, align)
        self.natural_align = max(f.natural_align for f in laid)
        if uniform:
            max_align = max(max_align, 16)  # structs in uniform space align to 16
        self.align = max_align
        self.size = _round_up(max_align, offset)
        self.fields = tuple(laid)
        self.dtype = np.dtype(
            {
                "names": [f.name for f in laid],
                "formats": [f.np_format for f in laid],
                "offsets": [f.offset for f in laid],
                "itemsize": self.size,
            }
        )
        self._deps = [t for _, t in fields if isinstance(t, Struct)] + list(structs.values())

    @staticmethod
    def _natural_align(ftype, structs) -> int:
        if isinstance(ftype, Struct):
            return ftype.natural_align
        m = _ARRAY_RE.match(ftype)
        elem = m.group(1) if m else ftype
        return structs[elem].natural_align if elem in structs else _PRIMS[elem][0]

    def _resolve(self, ftype, structs):
        if isinstance(ftype, Struct):
            return ftype.align, ftype.size, ftype.dtype, ftype.name, False
        m = _ARRAY_RE.match(ftype)
        if m:
            elem, count = m.group(1), int(m.group(2))
            if elem in _PRIMS:
                align, size, base, shape = _PRIMS[elem]
                elem_fmt = (base, shape) if shape else base
            elif elem in structs:
                s = structs[elem]
                align, size, elem_fmt = s.align, s.size, s.dtype
            else:
                raise ValueError(f"struct {self.name}: unknown array element type {elem!r}")
            stride = _round_up(align, size)
            if self.uniform and stride % 16:
                raise ValueError(f"struct {self.name}: array<{elem}> has stride {stride}, uniform arrays need a multiple of 16")
            if stride != size:
                raise ValueError(f"struct {self.name}: array<{elem}> would need padding between elements; use a vec4 type")
            return align, stride * count, (elem_fmt, (count,)), ftype, elem.startswith("mat")
        if ftype in structs:
            s = structs[ftype]
            return s.align, s.size, s.dtype, s.name, False
        if ftype not in _PRIMS:
            raise ValueError(f"struct {self.name}: unknown WGSL type {ftype!r}")
        align, size, base, shape = _PRIMS[ftype]
        fmt = (base, shape) if shape else base
        return align, size, fmt, ftype, ftype.startswith("mat")

    # -- WGSL text ---------------------------------------------------------
    def wgsl(self) -> str:
        # Offsets are ours; where WGSL's own rules would put a member elsewhere (a nested struct in
        # uniform space is aligned to 16) or end the struct sooner, @align / @size say so explicitly.
        lines, end = [], 0
        last = self.fields[-1]
        natural_size = _round_up(self.natural_align, last.offset + last.size)
        for f in self.fields:
            attrs = f"@align({f.align}) " if f.offset != _round_up(f.natural_align, end) else ""
            if f is last and natural_size != self.size:
                attrs += f"@size({self.size - f.offset}) "
            lines.append(f"    {attrs}{f.name}: {f.wgsl},")
            end = f.offset + f.size
        body = "\n".join(lines)
        return f"struct {self.name} {{  // {self.size} bytes, mirrored by wgpu_cars.gpu.uniforms\n{body}\n}};\n"

    # -- packing -----------------------------------------------------------
    def zeros(self, count: int = 1) -> np.ndarray:
        return np.zeros(count, dtype=self.dtype)

    def set(self, arr: np.ndarray, index: int | slice, **values) -> None:
        names = {f.name: f for f in self.fields}
        for key, value in values.items():
            if key not in names:
                raise KeyError(f"struct {self.name} has no field {key!r}; fields: {', '.join(names)}")
            value = np.asarray(value)
            if names[key].is_matrix:
                value = np.swapaxes(value, -1, -2)  # math convention -> column-major
            arr[key][index] = value

    def pack(self, **values) -> bytes:
        arr = self.zeros()
        self.set(arr, 0, **values)
        return arr.tobytes()


def wgsl_structs(*structs: Struct) -> str:
    """WGSL declarations for ``structs`` and the structs they depend on, each once."""
    seen, out = set(), []

    def visit(s: Struct):
        if s.name in seen:
            return
        for dep in s._deps:
            visit(dep)
        seen.add(s.name)
        out.append(s.wgsl())

    for s in structs:
        visit(s)
    return "\n".join(out)


_IDENT = re.compile(r"\b[A-Z][A-Z0-9_]*\b")


def enums_used(text: str) -> list:
    """The declared enums one of whose member names appears in WGSL ``text``."""
    names = set(_IDENT.findall(text))
    return [e for e in Enum.registry.values() if any(e.const(m) in names for m in e.members)]


def wgsl_enums(enums) -> str:
    """WGSL consts for ``enums``, each once, in name order (the same header whatever the order given)."""
    unique = {e.name: e for e in enums}
    return "".join(unique[n].wgsl() for n in sorted(unique))
