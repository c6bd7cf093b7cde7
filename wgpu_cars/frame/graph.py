"""The frame graph: passes declare what they read and write; the graph decides what runs.

::

    scene inputs (imports)     persistent textures (history)     transient targets
          |                           |                                 |
          v                           v                                 v
    add(pass, frame): the pass's setup(builder, frame) declares its reads, the targets it
                      creates, the persistent textures it renders (with a content key per
                      part), what it could write but folds away this frame, and, when off,
                      why (Filament's addPass(name, setup, execute)). Resources are typed
                      ids (frame/resources.py), never strings
          |
    compile():  0. every read names a resource that some pass can write or the scene
                   imports (an optional read too: a misspelled one is an error, not a
                   feature silently off)
                1. passes switched off in their setup are culled with their reason
                2. a pass whose persistent outputs hold what their keys say (nothing
                   changed since they were rendered) is culled as "up to date"; the
                   textures stay available, as imports
                3. availability, to a fixed point: a pass whose required input nobody
                   provides is culled ("missing input ...")
                4. liveness, backwards from the outputs: a pass whose writes nobody
                   reads is culled ("outputs not read ...")
                5. order: topological sort (writers before readers; several writers of
                   one resource apply in declaration order, and a reader declared between
                   them sees the writes declared before it)
                6. allocation: transient targets get physical slots; targets with equal
                   descriptions and disjoint lifetimes share one
          |
          v
    CompiledGraph(order, culled, slots, persistent) -> the renderer records `order`,
                                                       then commit() stores the keys
                                                       of what was rendered

A pass records commands; it never decides whether it runs. The graph is pure
Python and knows nothing about wgpu, so all of this is unit-tested without a
GPU. Staleness of persistent textures (shadow maps) is an input of the graph,
kept in :class:`History`, not a plan of the pass.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

from .resources import ResourceId


class GraphError(RuntimeError):
    """A graph that cannot be compiled: a cycle, an unknown resource, an unreachable output.

    ``reason``: for an output that cannot be produced, why (the culled passes' reasons)."""

    def __init__(self, message: str, reason: str = ""):
        super().__init__(message)
        self.reason = reason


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
    data: object = None  # what the pass's setup returned, for its record
    persistent: dict = field(default_factory=dict)  # persistent resource -> (desc, keys) it renders
    fresh_reason: str = ""  # the reason given when its persistent outputs are up to date


class History:
    """What each persistent texture holds: its description and one content key per part (a cascade set,
    a cube face group, a spot map). Owned by the renderer, so it outlives frames; pure data."""

    def __init__(self):
        self._entries: dict = {}  # name -> (desc, tuple of keys)

    def stale(self, name: ResourceId, desc, keys) -> list:
        """Indices of ``keys`` whose part does not hold that content (all of them for a new description)."""
        held = self._entries.get(name)
        if held is None or held[0] != desc:
            return list(range(len(keys)))
        old = held[1]
        return [i for i, k in enumerate(keys) if i >= len(old) or old[i] != k]

    def commit(self, name: ResourceId, desc, keys) -> None:
        self._entries[name] = (desc, tuple(keys))


def _rid(r, what: str) -> ResourceId:
    """``r`` itself, when it is a typed resource id; a string (or anything else) is refused."""
    if not isinstance(r, ResourceId):
        raise TypeError(f"{what}: expected a ResourceId (wgpu_cars.frame.resources), got {r!r}")
    return r


class PassBuilder:
    """What a pass's ``setup`` uses to declare itself (Filament's FrameGraph::Builder). Every method takes and
    returns typed ids: keep them (in the data setup returns) and resolve them in record (``ctx.texture(id)``)."""

    def __init__(self, graph: FrameGraph, name: str):
        self.graph = graph
        self.name = name
        self.reads: list = []
        self.optional: list = []
        self.writes: list = []
        self.folded: list = []  # resources this pass can write, but not this frame
        self.persistent_writes: dict = {}  # id -> (desc, keys)
        self.reason: str | None = None
        self.fresh_reason = ""

    def read(self, r: ResourceId, optional: bool = False) -> ResourceId:
        """A resource this pass samples; ``optional``: used when present (it picks a shader variant)."""
        (self.optional if optional else self.reads).append(_rid(r, f"pass {self.name!r} read"))
        return r

    def create(self, r: ResourceId, desc: TextureDesc) -> ResourceId:
        """A transient target this pass writes first (allocated by the graph, aliased when it can be)."""
        self.graph.declare(_rid(r, f"pass {self.name!r} create"), desc)
        self.writes.append(r)
        return r

    def write(self, r: ResourceId) -> ResourceId:
        """A resource another pass created, which this pass draws onto (load, not clear)."""
        self.writes.append(_rid(r, f"pass {self.name!r} write"))
        return r

    def fold(self, r: ResourceId, why: str) -> None:
        """A resource this pass writes in other frames but not in this one, because ``why``: its optional readers see
        it absent (and a required reader is culled with ``why``), and the graph knows that the name is real."""
        self.folded.append((_rid(r, f"pass {self.name!r} fold"), why))

    def persistent(self, r: ResourceId, desc: TextureDesc, keys, fresh_reason: str = "up to date") -> list:
        """A texture kept across frames that this pass renders; ``keys`` says what each part of it must hold.
        Returns the stale parts, the ones to render this frame ([] when all are up to date)."""
        keys = tuple(keys)
        self.graph._persistent[_rid(r, f"pass {self.name!r} persistent")] = desc
        self.persistent_writes[r] = (desc, keys)
        self.writes.append(r)
        self.fresh_reason = fresh_reason
        return self.graph.history.stale(r, desc, keys)

    def off(self, reason: str) -> None:
        """This pass does not run this frame, because ``reason`` (shown in --stats). The first reason wins."""
        if self.reason is None:
            self.reason = reason

    def note(self, r: ResourceId, text: str) -> None:
        self.graph.note(r, text)


@dataclass
class CompiledGraph:
    order: list  # PassNode in execution order
    culled: dict  # pass name -> reason
    available: set  # resources that exist this frame
    slots: dict  # transient resource -> physical slot id
    slot_descs: dict  # slot id -> TextureDesc
    notes: dict  # resource name -> note (e.g. folded away)
    lifetimes: dict  # resource -> (first, last) position in order
    persistent: dict = field(default_factory=dict)  # persistent resource available this frame -> desc
    imports: tuple = ()  # imported resources with a handle (scene inputs)

    def ran(self, name: str) -> bool:
        return any(p.name == name for p in self.order)

    def describe(self) -> dict:
        return {
            "ran": [p.name for p in self.order],
            "culled": dict(self.culled),
            "resources": sorted(r.name for r in self.available),
            "transient_slots": len(self.slot_descs),
            "notes": dict(self.notes),
        }


class FrameGraph:
    def __init__(self, history: History | None = None):
        self.history = history if history is not None else History()
        self._persistent: dict[ResourceId, TextureDesc] = {}
        self._passes: list[PassNode] = []
        self._imports: dict[ResourceId, object] = {}
        self._missing: dict[ResourceId, str] = {}
        self._transients: dict[ResourceId, TextureDesc] = {}
        self._outputs: list[ResourceId] = []
        self._notes: dict[str, str] = {}
        self._folded: dict[ResourceId, str] = {}  # resource -> why its writer folded it away this frame

    # -- declaration -------------------------------------------------------
    def import_resource(self, name: ResourceId, handle=None, missing_reason: str | None = None) -> None:
        """A resource owned outside the graph (scene data, cached shadow maps, IBL maps).

        ``handle=None`` declares that the scene lacks it; passes that require it
        are culled with ``missing_reason``.
        """
        _rid(name, "import_resource")
        if handle is None:
            self._missing[name] = missing_reason or f"{name} is not in the scene"
        else:
            self._imports[name] = handle

    def declare(self, name: ResourceId, desc: TextureDesc) -> None:
        if name in self._transients and self._transients[name] != desc:
            raise GraphError(f"resource {name.name!r} declared twice with different descriptions")
        self._transients[name] = desc

    def add(self, pass_obj, frame=None) -> PassNode:
        """Add a pass object: its ``setup(builder, frame)`` declares it and returns what its record needs."""
        b = PassBuilder(self, pass_obj.name)
        data = pass_obj.setup(b, frame)
        node = self.add_pass(pass_obj.name, pass_obj, b.reads, b.writes, b.optional, b.reason is None, b.reason or "",
                             folded=[r for r, _ in b.folded])
        node.data = data
        node.persistent = b.persistent_writes
        node.fresh_reason = b.fresh_reason
        self._folded.update(b.folded)
        return node

    def add_pass(self, name, obj=None, reads=(), writes=(), optional=(), enabled=True, reason="", folded=()):
        """``folded``: what the pass writes in other frames (see PassBuilder.fold); a pass with neither is an error."""
        if any(p.name == name for p in self._passes):
            raise GraphError(f"pass {name!r} added twice")
        if not writes and not folded:
            raise GraphError(f"pass {name!r} writes nothing; every pass must produce a resource")
        for r in (*reads, *writes, *optional):
            _rid(r, f"pass {name!r}")
        node = PassNode(name, obj, tuple(reads), tuple(writes), tuple(optional), bool(enabled), reason, len(self._passes))
        self._passes.append(node)
        return node

    def commit(self, compiled: CompiledGraph) -> None:
        """After recording: the persistent textures of the passes that ran hold what their keys say."""
        for p in compiled.order:
            for name, (desc, keys) in p.persistent.items():
                self.history.commit(name, desc, keys)

    def output(self, name: ResourceId) -> None:
        self._outputs.append(_rid(name, "output"))

    def note(self, resource: ResourceId, text: str) -> None:
        self._notes[_rid(resource, "note").name] = text

    # -- compilation -------------------------------------------------------
    def compile(self, alias: bool = True) -> CompiledGraph:
        """``alias=False`` gives every transient its own texture (to read them all back after the frame)."""
        passes = self._passes
        culled: dict[str, str] = {}
        known = set(self._imports) | set(self._missing) | set(self._transients) | set(self._persistent) | set(self._folded)
        for p in passes:
            for r in p.writes:
                if r not in self._transients and r not in self._imports and r not in self._missing and r not in self._persistent:
                    raise GraphError(f"pass {p.name!r} writes {r.name!r}, which is neither declared nor imported")
            # a required read, and an optional one too: a resource this frame lacks is fine (some pass folded it, or
            # the scene declared it missing), a name that nothing can ever provide is a mistake
            for r, kind in [(r, "reads") for r in p.reads] + [(r, "reads (optional)") for r in p.optional]:
                if r not in known and not any(r in q.writes for q in passes):
                    raise GraphError(f"pass {p.name!r} {kind} {r.name!r}, which no pass writes and the scene does not import")
        for p in passes:
            if not p.enabled:
                culled[p.name] = p.reason or "disabled"
        # 2. persistent outputs that already hold this frame's content
        fresh: set = set()
        for p in passes:
            if p.name in culled or not p.persistent or set(p.writes) - set(p.persistent):
                continue
            if not any(self.history.stale(n, d, k) for n, (d, k) in p.persistent.items()):
                culled[p.name] = p.fresh_reason
                fresh.update(p.persistent)
        # 3. availability to a fixed point
        changed = True
        while changed:
            changed = False
            avail = set(self._imports) | fresh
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
                        culled[p.name] = f"missing input {r.name}: {why}"
                        changed = True
                        break
        writers: dict[str, list[PassNode]] = {}
        for p in passes:
            if p.name not in culled:
                for r in p.writes:
                    writers.setdefault(r, []).append(p)
        available = set(self._imports) | fresh | set(writers)
        for out in self._outputs:
            if out not in available:
                why = self._missing.get(out) or self._why_unavailable(out, culled)
                raise GraphError(f"output {out.name!r} cannot be produced: {why}", culled.get(self._writer_name(out), why))
        # 4. liveness from the outputs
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
                culled[p.name] = f"outputs not read: {', '.join(r.name for r in p.writes)}"
        live = [p for p in passes if p.name in needed]
        order = self._toposort(live, available)
        lifetimes, slots, slot_descs = self._allocate(order, available, alias)
        persistent = {n: d for n, d in self._persistent.items() if n in available}
        return CompiledGraph(order, culled, available, slots, slot_descs, dict(self._notes), lifetimes, persistent, tuple(self._imports))

    def _writer_name(self, r: ResourceId) -> str:
        return next((p.name for p in self._passes if r in p.writes), "")

    def _why_unavailable(self, r: ResourceId, culled: dict) -> str:
        producers = [p.name for p in self._passes if r in p.writes]
        if not producers:
            return self._folded.get(r, "no pass writes it")
        return "; ".join(f"{n} was culled ({culled.get(n, '?')})" for n in producers)

    @staticmethod
    def _toposort(live, available):
        by_name = {p.name: p for p in live}
        deps: dict[str, set[str]] = {p.name: set() for p in live}
        for p in live:
            reads = set(p.reads) | {o for o in p.optional if o in available}
            for r in reads:
                # a read sees the writes declared before it (a copy of the lit image before the transparent pass
                # draws onto it); a resource only later passes write is read after all of them
                ws = [q for q in live if q is not p and r in q.writes]
                before = [q for q in ws if q.index < p.index]
                deps[p.name].update(q.name for q in (before or ws))
            for q in live:
                if q is not p and set(p.writes) & set(q.writes) and q.index < p.index:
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
        for r, (first, last) in sorted(lifetimes.items(), key=lambda kv: (kv[1][0], kv[0].name)):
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

    def knows(self, name: ResourceId) -> bool:
        """Whether ``name`` is declared, imported, persistent, folded, or declared missing."""
        return (name in self._transients or name in self._imports or name in self._missing or name in self._persistent
                or name in self._folded)

    def desc(self, name: ResourceId) -> TextureDesc:
        return self._transients[name]

    def imported(self, name: ResourceId):
        return self._imports[name]
