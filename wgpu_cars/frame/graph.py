"""The frame graph: passes declare what they read and write; the graph decides what runs.

::

    scene inputs (imports)            transient targets (declared)
          |                                  |
          v                                  v
    add_pass(name, reads, writes, optional, enabled)  ...  output(name)
          |
    compile():  1. settings-disabled passes are culled with their reason
                2. availability, to a fixed point: a pass whose required
                   input nobody provides is culled ("missing input ...")
                3. liveness, backwards from the outputs: a pass whose writes
                   nobody reads is culled ("outputs not read ...")
                4. order: topological sort (writers before readers; several
                   writers of one resource apply in declaration order)
                5. allocation: transient targets get physical slots; targets
                   with equal descriptions and disjoint lifetimes share one
          |
          v
    CompiledGraph(order, culled, slots)  -> the renderer records `order`

A pass records commands; it never decides whether it runs. The graph is pure
Python and knows nothing about wgpu, so all of this is unit-tested without a
GPU.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field


class GraphError(RuntimeError):
    """A graph that cannot be compiled: a cycle, an unknown resource, an unreachable output."""


@dataclass(frozen=True)
class TextureDesc:
    """A transient target: format plus size, absolute or relative to the render size."""

    format: str
    scale: float = 1.0
    size: tuple | None = None
    mips: int = 1
    layers: int = 1
    usage: tuple = ("render", "sampled")

    def extent(self, render_size) -> tuple[int, int]:
        if self.size is not None:
            return int(self.size[0]), int(self.size[1])
        return max(1, int(round(render_size[0] * self.scale))), max(1, int(round(render_size[1] * self.scale)))


@dataclass
class PassNode:
    name: str
    obj: object
    reads: tuple
    writes: tuple
    optional: tuple
    enabled: bool
    reason: str
    index: int


@dataclass
class CompiledGraph:
    order: list  # PassNode in execution order
    culled: dict  # pass name -> reason
    available: set  # resources that exist this frame
    slots: dict  # transient resource -> physical slot id
    slot_descs: dict  # slot id -> TextureDesc
    notes: dict  # resource -> note (e.g. folded away)
    lifetimes: dict  # resource -> (first, last) position in order

    def ran(self, name: str) -> bool:
        return any(p.name == name for p in self.order)

    def describe(self) -> dict:
        return {
            "ran": [p.name for p in self.order],
            "culled": dict(self.culled),
            "resources": sorted(self.available),
            "transient_slots": len(self.slot_descs),
            "notes": dict(self.notes),
        }


class FrameGraph:
    def __init__(self):
        self._passes: list[PassNode] = []
        self._imports: dict[str, object] = {}
        self._missing: dict[str, str] = {}
        self._transients: dict[str, TextureDesc] = {}
        self._outputs: list[str] = []
        self._notes: dict[str, str] = {}

    # -- declaration -------------------------------------------------------
    def import_resource(self, name: str, handle=None, missing_reason: str | None = None) -> None:
        """A resource owned outside the graph (scene data, cached shadow maps, IBL maps).

        ``handle=None`` declares that the scene lacks it; passes that require it
        are culled with ``missing_reason``.
        """
        if handle is None:
            self._missing[name] = missing_reason or f"{name} is not in the scene"
        else:
            self._imports[name] = handle

    def declare(self, name: str, desc: TextureDesc) -> None:
        if name in self._transients and self._transients[name] != desc:
            raise GraphError(f"resource {name!r} declared twice with different descriptions")
        self._transients[name] = desc

    def add_pass(self, name, obj=None, reads=(), writes=(), optional=(), enabled=True, reason=""):
        if any(p.name == name for p in self._passes):
            raise GraphError(f"pass {name!r} added twice")
        if not writes:
            raise GraphError(f"pass {name!r} writes nothing; every pass must produce a resource")
        node = PassNode(name, obj, tuple(reads), tuple(writes), tuple(optional), bool(enabled), reason, len(self._passes))
        self._passes.append(node)
        return node

    def output(self, name: str) -> None:
        self._outputs.append(name)

    def note(self, resource: str, text: str) -> None:
        self._notes[resource] = text

    # -- compilation -------------------------------------------------------
    def compile(self, alias: bool = True) -> CompiledGraph:
        """``alias=False`` gives every transient its own texture (to read them all back after the frame)."""
        passes = self._passes
        culled: dict[str, str] = {}
        known = set(self._imports) | set(self._missing) | set(self._transients)
        for p in passes:
            for r in p.writes:
                if r not in self._transients and r not in self._imports and r not in self._missing:
                    raise GraphError(f"pass {p.name!r} writes {r!r}, which is neither declared nor imported")
            for r in p.reads:  # optional reads may name resources this frame never has
                if r not in known and not any(r in q.writes for q in passes):
                    raise GraphError(f"pass {p.name!r} reads unknown resource {r!r}")
        for p in passes:
            if not p.enabled:
                culled[p.name] = p.reason or "disabled"
        # 2. availability to a fixed point
        changed = True
        while changed:
            changed = False
            avail = set(self._imports)
            for p in passes:
                if p.name not in culled:
                    avail.update(p.writes)
            for p in passes:
                if p.name in culled:
                    continue
                for r in p.reads:
                    if r not in avail:
                        why = self._missing.get(r)
                        if why is None:
                            why = self._why_unavailable(r, culled)
                        culled[p.name] = f"missing input {r}: {why}"
                        changed = True
                        break
        writers: dict[str, list[PassNode]] = {}
        for p in passes:
            if p.name not in culled:
                for r in p.writes:
                    writers.setdefault(r, []).append(p)
        available = set(self._imports) | set(writers)
        for out in self._outputs:
            if out not in available:
                raise GraphError(f"output {out!r} cannot be produced: {self._missing.get(out) or self._why_unavailable(out, culled)}")
        # 3. liveness from the outputs
        needed: set[str] = set()
        stack = [w for out in self._outputs for w in writers.get(out, [])]
        while stack:
            p = stack.pop()
            if p.name in needed:
                continue
            needed.add(p.name)
            for r in p.reads + tuple(o for o in p.optional if o in available):
                stack.extend(writers.get(r, []))
            for r in p.writes:  # a later writer loads what earlier writers left
                stack.extend(w for w in writers.get(r, []) if w.index < p.index)
        for p in passes:
            if p.name not in culled and p.name not in needed:
                culled[p.name] = f"outputs not read: {', '.join(p.writes)}"
        live = [p for p in passes if p.name in needed]
        order = self._toposort(live, available)
        lifetimes, slots, slot_descs = self._allocate(order, available, alias)
        return CompiledGraph(order, culled, available, slots, slot_descs, dict(self._notes), lifetimes)

    def _why_unavailable(self, r: str, culled: dict) -> str:
        producers = [p.name for p in self._passes if r in p.writes]
        if not producers:
            return "no pass writes it"
        return "; ".join(f"{n} was culled ({culled.get(n, '?')})" for n in producers)

    @staticmethod
    def _toposort(live, available):
        by_name = {p.name: p for p in live}
        deps: dict[str, set[str]] = {p.name: set() for p in live}
        for p in live:
            for q in live:
                if q is p:
                    continue
                reads = set(p.reads) | {o for o in p.optional if o in available}
                if reads & set(q.writes):
                    deps[p.name].add(q.name)  # q writes what p reads
                if set(p.writes) & set(q.writes) and q.index < p.index:
                    deps[p.name].add(q.name)  # writers of one resource keep declaration order
        indeg = {n: len(d) for n, d in deps.items()}
        users: dict[str, list[str]] = {n: [] for n in deps}
        for n, d in deps.items():
            for m in d:
                users[m].append(n)
        heap = [(by_name[n].index, n) for n, k in indeg.items() if k == 0]
        heapq.heapify(heap)
        order = []
        while heap:
            _, n = heapq.heappop(heap)
            order.append(by_name[n])
            for u in users[n]:
                indeg[u] -= 1
                if indeg[u] == 0:
                    heapq.heappush(heap, (by_name[u].index, u))
        if len(order) != len(live):
            stuck = sorted(n for n, k in indeg.items() if k > 0)
            raise GraphError(f"cycle between passes: {', '.join(stuck)}")
        return order

    def _allocate(self, order, available, alias=True):
        lifetimes: dict[str, list[int]] = {}
        for i, p in enumerate(order):
            for r in p.reads + p.optional + p.writes:
                if r in self._transients and r in available:
                    span = lifetimes.setdefault(r, [i, i])
                    span[0] = min(span[0], i)
                    span[1] = max(span[1], i)
        for out in self._outputs:
            if out in lifetimes:
                lifetimes[out][1] = len(order)  # outputs live past the last pass
        # greedy interval colouring per identical description
        slots: dict[str, int] = {}
        slot_descs: dict[int, TextureDesc] = {}
        slot_free_at: dict[int, int] = {}
        for r, (first, last) in sorted(lifetimes.items(), key=lambda kv: (kv[1][0], kv[0])):
            desc = self._transients[r]
            chosen = None
            for sid, d in slot_descs.items():
                if alias and d == desc and slot_free_at[sid] < first:
                    chosen = sid
                    break
            if chosen is None:
                chosen = len(slot_descs)
                slot_descs[chosen] = desc
            slots[r] = chosen
            slot_free_at[chosen] = last
        return {r: tuple(v) for r, v in lifetimes.items()}, slots, slot_descs

    def knows(self, name: str) -> bool:
        """Whether ``name`` is declared, imported, or declared missing."""
        return name in self._transients or name in self._imports or name in self._missing

    def desc(self, name: str) -> TextureDesc:
        return self._transients[name]

    def imported(self, name: str):
        return self._imports[name]
