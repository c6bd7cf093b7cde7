"""What one invocation of a WGSL entry point reads: texture loads and samples, counted from the source.

The cost model (:mod:`wgpu_cars.qa.floor`) needs, per draw, how many taps of each kind a fragment makes.
They are counted here from the program's own WGSL (after the ``#if`` variants are resolved), so a change
to a shader changes its floor without anyone retyping a number:

* functions are followed from the entry point, each call counted where it is made, texture and sampler
  parameters mapped to the caller's arguments (``filter_2d_array(t_shadow_dir, ...)``);
* an ``if`` whose condition folds from pipeline constants (``override``), ``const`` values and the
  enum constants of the generated header takes its one side; any other ``if`` counts both sides, which
  is what lavapipe runs (it masks lanes; it skips a side only when the compiler proves it dead);
  a side that returns ends the count of its function when its condition folded;
* a ``for`` loop runs ``end - start`` times when both fold (``i < SAMPLES``, ``y < 2``), else the count
  given in ``runtime`` for its end expression or for ``end - start`` (a pass's settings and frame:
  ``u_lighting.shadowed_local_count``); a ``while`` loop by its condition's text in ``runtime``; a loop
  that holds no tap needs no count;
* ``switch`` counts every case.

Taps are classified by call and by the texture binding: ``textureLoad`` is a ``load``, ``textureSample``
a filtered tap with implicit derivatives, ``textureSampleLevel`` a tap at a given level (``lod0`` when
the level is the literal 0), ``textureSampleCompare*`` a depth comparison. :func:`count` returns them
keyed by (call kind, texture name, sampler name, level); :mod:`floor` turns those into unit costs with
the textures and samplers actually bound. Pure Python: no GPU.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field

TEXTURE_CALLS = {
    "textureLoad": "load",
    "textureSample": "sample",
    "textureSampleBias": "sample",
    "textureSampleGrad": "sample_grad",
    "textureSampleLevel": "sample_level",
    "textureSampleCompare": "compare",
    "textureSampleCompareLevel": "compare",
    "textureGather": "gather",
    "textureGatherCompare": "gather",
}

_COMMENT = re.compile(r"//[^\n]*")
_FN = re.compile(r"\bfn\s+([A-Za-z_]\w*)\s*\(")
_CALL = re.compile(r"\b([A-Za-z_]\w*)\s*\(")
_CONST = re.compile(r"\b(?:const|override)\s+([A-Za-z_]\w*)\s*(?::\s*[\w<>, ]+)?\s*(?:=\s*([^;]+))?;")
_FOR = re.compile(r"^var\s+(\w+)\s*(?::\s*\w+)?\s*=\s*(.+?);\s*\1\s*(<=|<)\s*(.+?);(.*)$", re.S)
_IDENT = re.compile(r"\b[A-Za-z_]\w*\b")
_NUM = re.compile(r"\b(0x[0-9a-fA-F]+)[ui]?\b|\b(\d+\.?\d*(?:e[+-]?\d+)?)[uif]?\b")


class TapCountError(ValueError):
    """The source holds something the counter cannot follow (an entry point it cannot find, a loop with taps and no count)."""


@dataclass(frozen=True)
class Tap:
    """One kind of texture access: the call kind, the texture and sampler bindings, and the level (``lod0``, ``lod``, ``auto``)."""

    call: str  # load | sample | sample_level | sample_grad | compare | gather
    texture: str
    sampler: str = ""
    level: str = "auto"  # lod0: the literal level 0; lod: a computed level; auto: implicit derivatives


@dataclass
class _Fn:
    name: str
    params: list
    body: str


@dataclass
class Count:
    """Taps per invocation, and what had to be assumed (a loop without a count)."""

    taps: Counter = field(default_factory=Counter)
    notes: list = field(default_factory=list)

    def total(self) -> float:
        return float(sum(self.taps.values()))


def _match(text: str, i: int, open_c: str, close_c: str) -> int:
    """Index just past the bracket that closes the one at ``text[i]``."""
    depth = 0
    for j in range(i, len(text)):
        c = text[j]
        if c == open_c:
            depth += 1
        elif c == close_c:
            depth -= 1
            if depth == 0:
                return j + 1
    raise TapCountError(f"unbalanced {open_c}{close_c} at offset {i}")


def _split_args(text: str) -> list[str]:
    out, depth, cur = [], 0, []
    for c in text:
        if c in "([<" and not (c == "<" and not cur):
            depth += c in "(["
        if c in ")]":
            depth -= 1
        if c == "," and depth == 0:
            out.append("".join(cur).strip())
            cur = []
        else:
            cur.append(c)
    if "".join(cur).strip():
        out.append("".join(cur).strip())
    return out


def parse(text: str) -> tuple[dict, dict]:
    """(functions by name, constants by name with their value text) of a WGSL module."""
    text = _COMMENT.sub("", text)
    fns = {}
    for m in _FN.finditer(text):
        p_end = _match(text, m.end() - 1, "(", ")")
        params = [a.split(":")[0].strip() for a in _split_args(text[m.end():p_end - 1])]
        params = [p.split(")")[-1].strip() for p in params]  # attributes such as @builtin(position) in front
        b0 = text.index("{", p_end)
        b1 = _match(text, b0, "{", "}")
        fns[m.group(1)] = _Fn(m.group(1), params, text[b0 + 1:b1 - 1])
    consts = {}
    top = re.sub(r"\bfn\s+\w+\s*\([^{]*\{", "", text)  # only declarations outside functions matter, but a let never matches
    for m in _CONST.finditer(top):
        consts[m.group(1)] = (m.group(2) or "").strip()
    return fns, consts


class _Eval:
    """Folds WGSL scalar expressions from constants (pipeline constants first), else None."""

    def __init__(self, consts: dict, constants: dict, runtime: dict):
        self.consts = consts
        self.constants = dict(constants)
        self.runtime = dict(runtime)
        self._memo: dict = {}

    def value(self, name: str, depth: int = 0):
        if name in self.constants:
            v = self.constants[name]
            return int(v) if isinstance(v, bool) else v
        if name in self._memo:
            return self._memo[name]
        if name in self.consts and self.consts[name] and depth < 20:
            v = self.expr(self.consts[name], depth + 1)
            self._memo[name] = v
            return v
        return None

    def expr(self, text: str, depth: int = 0, runtime: bool = False):
        t = text.strip()
        if runtime and t in self.runtime:
            return self.runtime[t]
        t = re.sub(r"\b(true|false)\b", lambda m: "1" if m.group(1) == "true" else "0", t)
        t = re.sub(r"\b(?:u32|i32|f32)\s*\(", "(", t)
        t = _NUM.sub(lambda m: str(int(m.group(1), 16)) if m.group(1) else m.group(2), t)

        def sub(m):
            name = m.group(0)
            if name in ("and", "or", "not"):
                return name
            v = self.value(name, depth)
            if v is None:
                raise KeyError(name)
            return repr(v)

        try:
            t = _IDENT.sub(sub, t)
        except KeyError:
            return None
        t = t.replace("&&", " and ").replace("||", " or ").replace("!=", " __ne__ ")
        t = re.sub(r"!(?!=)", " not ", t).replace(" __ne__ ", "!=")
        if set(_IDENT.findall(re.sub(r"\d+\.?\d*(?:e[+-]?\d+)?", " ", t))) - {"and", "or", "not"}:
            return None
        try:
            return eval(t, {"__builtins__": {}}, {})
        except Exception:
            return None


class _Counter:
    def __init__(self, fns: dict, ev: _Eval):
        self.fns = fns
        self.ev = ev
        self.notes: list = []
        self._stack: list = []

    # -- expressions ---------------------------------------------------------------------------
    def expr(self, text: str, env: dict) -> Counter:
        out: Counter = Counter()
        for m in _CALL.finditer(text):
            name = m.group(1)
            if name not in TEXTURE_CALLS and name not in self.fns:
                continue
            a_end = _match(text, m.end() - 1, "(", ")")
            args = _split_args(text[m.end():a_end - 1])
            if name in TEXTURE_CALLS:
                out[self._tap(name, args, env)] += 1
            else:
                out += self.call(name, args, env)
        return out

    def _tap(self, name: str, args: list, env: dict) -> Tap:
        kind = TEXTURE_CALLS[name]
        if name == "textureGather" and args and self.ev.expr(args[0]) is not None:
            args = args[1:]  # textureGather(component, t, s, coords): the component comes first (not for depth textures)
        tex = env.get(args[0], args[0]) if args else "?"
        smp = env.get(args[1], args[1]) if kind != "load" and len(args) > 1 else ""
        level = "auto"
        if kind == "sample_level":
            lod = self.ev.expr(args[-1])
            level = "lod0" if lod == 0 else "lod"
        elif kind in ("compare", "load"):
            level = "lod0"
        return Tap(kind, tex, smp, level)

    def call(self, name: str, args: list, env: dict) -> Counter:
        if name in self._stack:
            raise TapCountError(f"recursive call of {name}")
        fn = self.fns[name]
        inner = {p: env.get(a, a) for p, a in zip(fn.params, args) if re.fullmatch(r"[A-Za-z_]\w*", a)}
        self._stack.append(name)
        try:
            c, _ = self.block(fn.body, inner)
        finally:
            self._stack.pop()
        return c

    # -- statements ----------------------------------------------------------------------------
    def block(self, text: str, env: dict) -> tuple[Counter, bool]:
        """Taps of a statement list, and whether it certainly returns (a folded path ends in ``return``)."""
        out: Counter = Counter()
        i, n = 0, len(text)
        while i < n:
            while i < n and text[i] in " \t\r\n;":
                i += 1
            if i >= n:
                break
            word = re.match(r"[A-Za-z_]\w*", text[i:])
            w = word.group(0) if word else ""
            if w == "if":
                c, ret, i = self._if(text, i, env)
                out += c
                if ret:
                    return out, True
            elif w in ("for", "while"):
                h0 = text.index("(", i)
                h1 = _match(text, h0, "(", ")")
                b0 = text.index("{", h1)
                b1 = _match(text, b0, "{", "}")
                body, _ = self.block(text[b0 + 1:b1 - 1], env)
                header = text[h0 + 1:h1 - 1]
                if w == "for":
                    init, _, _ = header.partition(";")
                    out += self.expr(init, env)
                if body:
                    out += _scale(body, self._trips(w, header))
                i = b1
            elif w == "loop":
                b0 = text.index("{", i)
                b1 = _match(text, b0, "{", "}")
                body, _ = self.block(text[b0 + 1:b1 - 1], env)
                if body:
                    out += _scale(body, self._trips("loop", "loop"))
                i = b1
            elif w == "switch":
                b0 = text.index("{", i)
                out += self.expr(text[i:b0], env)
                b1 = _match(text, b0, "{", "}")
                inner = text[b0 + 1:b1 - 1]
                j = 0
                while True:
                    k = inner.find("{", j)
                    if k < 0:
                        break
                    e = _match(inner, k, "{", "}")
                    c, _ = self.block(inner[k + 1:e - 1], env)
                    out += c
                    j = e
                i = b1
            elif text[i] == "{":
                e = _match(text, i, "{", "}")
                c, ret = self.block(text[i + 1:e - 1], env)
                out += c
                if ret:
                    return out, True
                i = e
            else:
                j = i
                depth = 0
                while j < n:
                    c = text[j]
                    if c in "({[":
                        depth += 1
                    elif c in ")}]":
                        depth -= 1
                    elif c == ";" and depth == 0:
                        break
                    j += 1
                stmt = text[i:j]
                out += self.expr(stmt, env)
                i = j + 1
                if w == "return":
                    return out, True
        return out, False

    def _if(self, text: str, i: int, env: dict) -> tuple[Counter, bool, int]:
        """An if/else-if/else chain: (taps, certainly returns, end offset)."""
        branches = []  # (condition text or None for else, body)
        while True:
            c0 = text.index("(", i)
            c1 = _match(text, c0, "(", ")")
            b0 = text.index("{", c1)
            b1 = _match(text, b0, "{", "}")
            branches.append((text[c0 + 1:c1 - 1], text[b0 + 1:b1 - 1]))
            i = b1
            m = re.match(r"\s*else\b", text[i:])
            if not m:
                break
            i += m.end()
            if re.match(r"\s*if\b", text[i:]):
                i += len(text[i:]) - len(text[i:].lstrip())
                continue
            b0 = text.index("{", i)
            b1 = _match(text, b0, "{", "}")
            branches.append((None, text[b0 + 1:b1 - 1]))
            i = b1
            break
        out: Counter = Counter()
        all_return = True
        for cond, body in branches:
            if cond is not None:
                out += self.expr(cond, env)
                v = self.ev.expr(cond)
                if v is not None and not v:
                    continue  # folded away
                c, ret = self.block(body, env)
                out += c
                if v is not None:  # folded: this side is the one taken
                    return out, ret, i
                all_return = all_return and ret
            else:
                c, ret = self.block(body, env)
                out += c
                return out, all_return and ret, i
        return out, False, i

    def _trips(self, kind: str, header: str) -> float:
        h = " ".join(header.split())
        if kind == "for":
            m = _FOR.match(h)
            if m:
                start, op, end = m.group(2), m.group(3), m.group(4)
                a = self.ev.expr(start)
                b = self.ev.expr(end)
                if a is not None and b is not None:
                    return max(0, b - a + (op == "<="))
                for key in (end.strip(), f"{end.strip()} - {start.strip()}"):
                    if key in self.ev.runtime:
                        return float(self.ev.runtime[key])
        elif h in self.ev.runtime:
            return float(self.ev.runtime[h])
        self.notes.append(f"no count for the loop `{kind} ({h})` (counted once); give it in runtime")
        return 1.0


def _scale(c: Counter, k: float) -> Counter:
    return Counter({key: v * k for key, v in c.items()})


def count(source: str, entry: str, constants: dict | None = None, runtime: dict | None = None) -> Count:
    """Taps per invocation of ``entry`` in the WGSL ``source`` under pipeline ``constants``; ``runtime``: loop counts
    by their end expression (or ``end - start``) or a while loop's condition."""
    fns, consts = parse(source)
    if entry not in fns:
        raise TapCountError(f"entry point {entry!r} not found; the module has {', '.join(sorted(fns))}")
    counter = _Counter(fns, _Eval(consts, constants or {}, runtime or {}))
    c, _ = counter.block(fns[entry].body, {})
    return Count(Counter({k: v for k, v in c.items() if v}), counter.notes)
