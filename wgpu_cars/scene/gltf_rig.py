"""The glTF reader's animation, skin and morph-target part: a :class:`~wgpu_cars.scene.animation.Rig` per file.

Kept apart from :mod:`wgpu_cars.scene.gltf`, which calls it at four points of its walk over the scene's
nodes (:class:`RigReader`: ``visit`` each node, ``wants_local`` / ``primitive`` for each primitive, ``finish``
once). What it reads (glTF 2.0: "Animations", "Skins", "Morph Targets", "Skinned Mesh Attributes"):

* the node hierarchy of the loaded scene, with each node's rest TRS or matrix;
* ``animations``: channels for ``translation``, ``rotation``, ``scale`` and ``weights``; samplers with
  ``STEP``, ``LINEAR`` and ``CUBICSPLINE``; key times from float accessors, values from float accessors or
  (rotations, weights) normalised integers;
* ``skins``: ``joints``, ``inverseBindMatrices`` (identity when absent), ``skeleton``;
* per primitive ``JOINTS_n`` (unsigned byte or short) and ``WEIGHTS_n`` (float, or normalised unsigned byte
  or short), every set n = 0, 1, ... of the pair; morph ``targets`` (POSITION, NORMAL, TANGENT deltas, float
  or normalised) and default weights (``node.weights``, else ``mesh.weights``, else zeros).

A node's primitives are kept a second time in the node's own space (:class:`RigPart`) when an animation
moves the node or one of its ancestors, when they are skinned or when they have morph targets; the model's
sub-meshes stay baked into the rest pose.

A broken animation or skin does not refuse a file that draws: it is one warning that names the key and the
problem (``animations[0].samplers[1].output: ...; animation 0 is not played``) and the rest pose is shown.
Skinned and morphed shapes are deformed on the GPU (:mod:`wgpu_cars.gpu.deform`); what the device's limits
cannot hold is warned there, at upload, naming the file.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import AssetError
from .animation import PATHS, Animation, Channel, MorphTargets, Rig, RigPart, Sampler, Skin, SkinVertices

OUTPUT_TYPES = {"translation": ("VEC3",), "rotation": ("VEC4",), "scale": ("VEC3",), "weights": ("SCALAR",)}
JOINT_TYPES = (5121, 5123)  # unsigned byte, unsigned short
WEIGHT_INT_TYPES = (5121, 5123)  # normalised unsigned byte, unsigned short
MORPH_READ = ("POSITION", "NORMAL", "TANGENT")


class _Skip(Exception):
    """An animation, channel or skin that cannot be used: warned, and left out."""


class RigReader:
    """Collects the rig of one file while :func:`wgpu_cars.scene.gltf.load_gltf` walks its scene."""

    def __init__(self, reader):
        self.r = reader
        self.nodes = reader.array("nodes")
        n = len(self.nodes)
        self.parents = np.full(n, -1, np.int64)
        for i, nd in enumerate(self.nodes):
            kids = nd.get("children", []) if isinstance(nd, dict) else []
            for c in kids if isinstance(kids, list) else []:
                if isinstance(c, int) and not isinstance(c, bool) and 0 <= c < n and self.parents[c] < 0 and c != i:
                    self.parents[c] = i  # the walk refuses a second parent or a cycle among the scene's nodes
        self.targets = self._animated_nodes()
        self.order: list = []
        self.moving: dict = {}
        self.parts: dict = {}  # node -> RigPart
        self.skins = self._skins()

    # -- before the walk ----------------------------------------------------------------------------------------
    def _animated_nodes(self) -> set:
        """Nodes some channel moves (translation, rotation or scale), from the JSON alone."""
        out = set()
        anims = self.r.doc.get("animations", [])
        for a in anims if isinstance(anims, list) else []:
            chans = a.get("channels", []) if isinstance(a, dict) else []
            for c in chans if isinstance(chans, list) else []:
                t = c.get("target") if isinstance(c, dict) else None
                if isinstance(t, dict) and t.get("path") in ("translation", "rotation", "scale") and isinstance(t.get("node"), int):
                    out.add(t["node"])
        return out

    def _warn(self, exc: AssetError, what: str) -> None:
        msg = str(exc)
        prefix = f"{self.r.path}: "
        self.r.unsupported(f"{msg[len(prefix):] if msg.startswith(prefix) else msg}; {what}")

    # -- during the walk -------------------------------------------------------------------------------------------
    def visit(self, ni: int, nd: dict) -> None:
        self.order.append(ni)
        p = int(self.parents[ni])
        self.moving[ni] = ni in self.targets or (p >= 0 and self.moving.get(p, False))
        if self.moving[ni] and ("camera" in nd or "KHR_lights_punctual" in (nd.get("extensions") or {})):
            self.r.unsupported("cameras and lights on animated nodes stay at their rest place", f"nodes[{ni}]")

    def _skin_of(self, nd: dict):
        si = nd.get("skin")
        if isinstance(si, int) and not isinstance(si, bool) and 0 <= si < len(self.skins) and self.skins[si] is not None:
            return si
        return None

    def wants_local(self, ni: int, nd: dict, prim: dict) -> bool:
        """Whether this primitive of node ``ni`` is also kept in the node's own space."""
        attrs = prim.get("attributes", {}) if isinstance(prim, dict) else {}
        skinned = self._skin_of(nd) is not None and "JOINTS_0" in attrs
        return bool(self.moving.get(ni) or skinned or (isinstance(prim, dict) and prim.get("targets")))

    def primitive(self, ni: int, nd: dict, mi: int, prim: dict, where: str, submesh: int, local, vertex_map) -> None:
        """Record one primitive of node ``ni``: its sub-mesh index, its node-space mesh, skin and morph data.

        ``vertex_map``: which of the file's vertices each of the mesh's vertices is (the reader splits corners
        for flat normals), or None when they are the file's vertices in order.
        """
        attrs = prim.get("attributes", {})
        si = self._skin_of(nd)
        sv = None
        if si is not None and "JOINTS_0" in attrs:
            try:
                sv = self._skin_vertices(attrs, where, si, vertex_map)
            except AssetError as exc:
                self._warn(exc, f"{where} is drawn unskinned")
        mt = None
        if prim.get("targets"):
            try:
                mt = self._morph(prim, where, mi, vertex_map)
            except AssetError as exc:
                self._warn(exc, f"{where}: its morph targets are not applied")
        skinned = sv is not None
        key = (ni, skinned)
        part = self.parts.get(key)
        if part is None:
            part = self.parts[key] = RigPart(ni, [], [], skinned, si if skinned else None, [], [])
        part.submeshes.append(submesh)
        part.local.append(local)
        part.skin_vertices.append(sv)
        part.morph.append(mt)

    def _skin_vertices(self, attrs: dict, where: str, si: int, vertex_map) -> SkinVertices:
        r = self.r
        aw = f"{where}.attributes"
        joints, weights = [], []
        count = self._vertex_count(attrs)
        k = 0
        while f"JOINTS_{k}" in attrs or f"WEIGHTS_{k}" in attrs:
            jk, wk = f"JOINTS_{k}", f"WEIGHTS_{k}"
            if jk not in attrs or wk not in attrs:
                r.fail(f"{aw}.{jk if jk not in attrs else wk}", f"missing: {jk} and {wk} come in pairs")
            jacc = r.item("accessors", attrs[jk], f"{aw}.{jk}")
            if jacc.get("componentType") not in JOINT_TYPES or jacc.get("normalized"):
                r.fail(f"{aw}.{jk}", f"accessor {attrs[jk]} has componentType {jacc.get('componentType')}; joints must be "
                                     "unsigned byte (5121) or unsigned short (5123), not normalised")
            j = r.accessor(attrs[jk], f"{aw}.{jk}", ("VEC4",), normalize=False)
            wacc = r.item("accessors", attrs[wk], f"{aw}.{wk}")
            wct = wacc.get("componentType")
            if not (wct == 5126 or (wct in WEIGHT_INT_TYPES and wacc.get("normalized") is True)):
                r.fail(f"{aw}.{wk}", f"accessor {attrs[wk]} has componentType {wct}"
                                     f"{'' if wacc.get('normalized') else ' (not normalised)'}; weights must be float (5126) "
                                     "or normalised unsigned byte (5121) or short (5123)")
            w = r.accessor(attrs[wk], f"{aw}.{wk}", ("VEC4",))
            for name, a in ((jk, j), (wk, w)):
                if len(a) != count:
                    r.fail(f"{aw}.{name}", f"{len(a)} elements, but POSITION has {count}")
            joints.append(j.astype(np.int64))
            weights.append(w.astype(np.float64))
            k += 1
        j = np.concatenate(joints, axis=1)
        w = np.concatenate(weights, axis=1)
        if vertex_map is not None:
            j, w = j[vertex_map], w[vertex_map]
        if not np.all(np.isfinite(w)):
            r.fail(f"{aw}.WEIGHTS_0", "contains NaN or Inf")
        if np.any(w < 0.0):
            r.fail(f"{aw}.WEIGHTS_0", f"negative weight {float(w.min()):g} (weights must be >= 0)")
        n_joints = len(self.skins[si].joints)
        used = w > 0.0
        if used.any() and int(j[used].max()) >= n_joints:
            r.fail(f"{aw}.JOINTS_0", f"joint {int(j[used].max())} for skin {si} of {n_joints} joints")
        j = np.where(used, j, 0)
        total = w.sum(axis=1, keepdims=True)
        empty = total[:, 0] <= 0.0
        w = np.where(total > 0.0, w / np.where(total > 0.0, total, 1.0), 0.0)
        w[empty, 0] = 1.0  # no influence at all: joint 0 takes it (three.js does the same), never a collapse to the origin
        return SkinVertices(np.ascontiguousarray(j, np.uint16), np.ascontiguousarray(w, np.float32))

    def _vertex_count(self, attrs: dict) -> int:
        acc = self.r.item("accessors", attrs["POSITION"], "POSITION")
        return int(acc.get("count", 0))

    def _morph(self, prim: dict, where: str, mi: int, vertex_map) -> MorphTargets:
        r = self.r
        targets = prim["targets"]
        tw = f"{where}.targets"
        if not isinstance(targets, list) or not all(isinstance(t, dict) for t in targets):
            r.fail(tw, "expected an array of objects (attribute -> accessor)")
        count = self._vertex_count(prim["attributes"])
        expect = self._target_count(mi)
        if len(targets) != expect:
            r.fail(tw, f"{len(targets)} targets, but the mesh's first primitive has {expect} "
                       "(every primitive of a mesh has the same number)")
        out = {}
        for name in MORPH_READ:
            if not any(name in t for t in targets):
                continue
            stack = np.zeros((len(targets), count, 3), np.float64)
            for k, t in enumerate(targets):
                if name in t:
                    d = r.accessor(t[name], f"{tw}[{k}].{name}", ("VEC3",))
                    if len(d) != count:
                        r.fail(f"{tw}[{k}].{name}", f"{len(d)} elements, but POSITION has {count}")
                    if not np.all(np.isfinite(d)):
                        r.fail(f"{tw}[{k}].{name}", "contains NaN or Inf")
                    stack[k] = d
            if vertex_map is not None:
                stack = stack[:, vertex_map]
            out[name] = np.ascontiguousarray(stack, np.float32)
        others = sorted({key for t in targets for key in t if key not in MORPH_READ})
        if others:
            r.unsupported(f"morphed {', '.join(others)} are not read", where)
        attrs = prim["attributes"]
        return MorphTargets(out.get("POSITION"), out.get("NORMAL"), out.get("TANGENT"),
                            flat_normals="NORMAL" not in attrs, computed_tangents="TANGENT" not in attrs)

    def _target_count(self, mi: int) -> int:
        meshes = self.r.array("meshes")
        mesh = meshes[mi] if 0 <= mi < len(meshes) and isinstance(meshes[mi], dict) else {}
        prims = mesh.get("primitives") or [{}]
        first = prims[0] if isinstance(prims[0], dict) else {}
        t = first.get("targets", [])
        return len(t) if isinstance(t, list) else 0

    # -- skins and animations -------------------------------------------------------------------------------------
    def _skins(self) -> list:
        out = []
        for si, s in enumerate(self.r.array("skins")):
            try:
                out.append(self._skin(si, s))
            except AssetError as exc:
                self._warn(exc, f"skin {si} is not applied")
                out.append(None)
        return out

    def _skin(self, si: int, s) -> Skin:
        r = self.r
        w = f"skins[{si}]"
        if not isinstance(s, dict):
            r.fail(w, "expected an object")
        joints = s.get("joints")
        if not isinstance(joints, list) or not joints:
            r.fail(f"{w}.joints", "expected a non-empty array of node indices")
        for k, j in enumerate(joints):
            r.item("nodes", j, f"{w}.joints[{k}]")
        if len(set(joints)) != len(joints):
            r.fail(f"{w}.joints", "lists a node more than once")
        n = len(joints)
        if "inverseBindMatrices" in s:
            a = r.accessor(s["inverseBindMatrices"], f"{w}.inverseBindMatrices", ("MAT4",))
            if len(a) < n:
                r.fail(f"{w}.inverseBindMatrices", f"{len(a)} matrices for {n} joints")
            ibm = a[:n].astype(np.float64).reshape(n, 4, 4).transpose(0, 2, 1)  # column-major
            if not np.all(np.isfinite(ibm)):
                r.fail(f"{w}.inverseBindMatrices", "contains NaN or Inf")
            if not np.allclose(ibm[:, 3], [0.0, 0.0, 0.0, 1.0], atol=1e-5):
                bad = int(np.argmax(~np.all(np.isclose(ibm[:, 3], [0.0, 0.0, 0.0, 1.0], atol=1e-5), axis=1)))
                r.fail(f"{w}.inverseBindMatrices", f"matrix {bad}'s fourth row is {ibm[bad, 3].tolist()}, not [0, 0, 0, 1]")
            ibm[:, 3] = (0.0, 0.0, 0.0, 1.0)
        else:
            ibm = np.repeat(np.eye(4)[None], n, axis=0)
        skeleton = None
        if "skeleton" in s:
            skeleton = r.integer(s, "skeleton", w, lo=0)
            r.item("nodes", skeleton, f"{w}.skeleton")
        name = s.get("name") if isinstance(s.get("name"), str) and s.get("name") else f"skin{si}"
        return Skin(name, np.asarray(joints, np.int64), ibm, skeleton)

    def _animations(self, morphed: dict) -> list:
        out = []
        names: set = set()
        for ai, a in enumerate(self.r.array("animations")):
            try:
                anim = self._animation(ai, a, morphed)
            except AssetError as exc:
                self._warn(exc, f"animation {ai} is not played")
                continue
            if anim.name in names:  # names select animations: the later one keeps its index as its name too
                anim.name = f"{anim.name}#{ai}"
            names.add(anim.name)
            out.append(anim)
        return out

    def _animation(self, ai: int, a, morphed: dict) -> Animation:
        r = self.r
        w = f"animations[{ai}]"
        if not isinstance(a, dict):
            r.fail(w, "expected an object")
        chans, samps = a.get("channels"), a.get("samplers")
        if not isinstance(chans, list) or not chans:
            r.fail(f"{w}.channels", "expected a non-empty array")
        if not isinstance(samps, list) or not samps:
            r.fail(f"{w}.samplers", "expected a non-empty array")
        name = a.get("name") if isinstance(a.get("name"), str) and a.get("name") else f"animation{ai}"
        anim = Animation(name)
        cache: dict = {}
        seen: set = set()
        for ci, c in enumerate(chans):
            cw = f"{w}.channels[{ci}]"
            if not isinstance(c, dict) or not isinstance(c.get("target"), dict):
                r.fail(cw, "expected an object with a target")
            t = c["target"]
            if "node" not in t:
                continue  # the spec: a channel without a node is ignored (KHR_animation_pointer uses that)
            node = r.integer(t, "node", f"{cw}.target", lo=0)
            r.item("nodes", node, f"{cw}.target.node")
            path = t.get("path")
            if path not in PATHS:
                r.unsupported(f"animation channels with path {str(path)[:30]!r} are not played", f"{cw}.target.path")
                continue
            nd = self.nodes[node]
            if path != "weights" and "matrix" in nd:
                r.unsupported("animation channels on a node given by a matrix are not played (the spec forbids them)", cw)
                continue
            if path == "weights" and node not in morphed:
                r.unsupported("weights channels on a node without morph targets are not played", cw)
                continue
            if (node, path) in seen:
                r.unsupported("a second channel for the same node and path in one animation is not played", cw)
                continue
            seen.add((node, path))
            si = r.integer(c, "sampler", cw, lo=0)
            if si >= len(samps):
                r.fail(f"{cw}.sampler", f"{si} is not an index into {w}.samplers ({len(samps)} entries)")
            key = (si, path)
            if key not in cache:
                cache[key] = self._sampler(samps[si], f"{w}.samplers[{si}]", path, morphed.get(node, 0))
            anim.channels.append(Channel(node, path, cache[key]))
        return anim

    def _sampler(self, s, sw: str, path: str, targets: int) -> Sampler:
        r = self.r
        if not isinstance(s, dict):
            r.fail(sw, "expected an object")
        interp = s.get("interpolation", "LINEAR")
        if interp not in ("LINEAR", "STEP", "CUBICSPLINE"):
            r.fail(f"{sw}.interpolation", f"{str(interp)[:30]!r} is not LINEAR, STEP or CUBICSPLINE")
        for key in ("input", "output"):
            if key not in s:
                r.fail(sw, f"{key} is required")
        iacc = r.item("accessors", s["input"], f"{sw}.input")
        if iacc.get("componentType") != 5126:
            r.fail(f"{sw}.input", f"accessor {s['input']} has componentType {iacc.get('componentType')}; key times are float (5126)")
        times = r.accessor(s["input"], f"{sw}.input", ("SCALAR",))[:, 0].astype(np.float64)
        oacc = r.item("accessors", s["output"], f"{sw}.output")
        ct = oacc.get("componentType")
        if ct != 5126 and not (path in ("rotation", "weights") and oacc.get("normalized") is True):
            r.fail(f"{sw}.output", f"accessor {s['output']} has componentType {ct}; {path} values are float (5126)"
                                   + (" or normalised integers" if path in ("rotation", "weights") else ""))
        out = r.accessor(s["output"], f"{sw}.output", OUTPUT_TYPES[path]).astype(np.float64)
        k = len(times)
        per = 3 if interp == "CUBICSPLINE" else 1
        if path == "weights":
            if targets <= 0:
                r.fail(f"{sw}.output", "weights for a mesh without morph targets")
            if out.size != k * per * targets:
                r.fail(f"{sw}.output", f"{out.size} weights; {k} keys x {per} x {targets} targets need {k * per * targets}")
            out = out.reshape(k, per, targets) if per == 3 else out.reshape(k, targets)
        else:
            if len(out) != k * per:
                r.fail(f"{sw}.output", f"{len(out)} values for {k} keys ({per} per key with {interp})")
            out = out.reshape(k, 3, -1) if per == 3 else out
        if path == "rotation":
            vals = out[:, 1] if per == 3 else out
            norms = np.linalg.norm(vals, axis=1)
            if not np.all(norms > 1e-6):
                r.fail(f"{sw}.output", f"key {int(np.argmax(~(norms > 1e-6)))} is a zero quaternion, not a rotation")
        try:
            return Sampler(times, out, interp)
        except ValueError as exc:
            r.fail(sw, str(exc))

    # -- after the walk ------------------------------------------------------------------------------------------------
    def _rest(self):
        n = len(self.nodes)
        t = np.zeros((n, 3))
        q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        s = np.ones((n, 3))
        m = np.repeat(np.eye(4)[None], n, axis=0)
        has_m = np.zeros(n, bool)
        for i in self.order:
            nd = self.nodes[i]
            w = f"nodes[{i}]"
            m[i] = self.r.node_matrix(nd, w)
            if "matrix" in nd:
                has_m[i] = True
            else:
                t[i] = self.r.numbers(nd, "translation", w, [0.0, 0.0, 0.0], 3)
                rq = np.asarray(self.r.numbers(nd, "rotation", w, [0.0, 0.0, 0.0, 1.0], 4))
                q[i] = rq / np.linalg.norm(rq)
                s[i] = self.r.numbers(nd, "scale", w, [1.0, 1.0, 1.0], 3)
        return t, q, s, m, has_m

    def _default_weights(self, morphed: dict) -> dict:
        out = {}
        meshes = self.r.array("meshes")
        for ni, count in morphed.items():
            nd = self.nodes[ni]
            mesh = meshes[nd["mesh"]]
            src, where = None, None
            if "weights" in nd:
                src, where = nd, f"nodes[{ni}]"
            elif isinstance(mesh, dict) and "weights" in mesh:
                src, where = mesh, f"meshes[{nd['mesh']}]"
            w = np.zeros(count)
            if src is not None:
                v = src["weights"]
                if isinstance(v, list) and len(v) == count and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                                   and math.isfinite(x) for x in v):
                    w = np.asarray(v, np.float64)
                else:
                    self.r.unsupported(f"morph weights that are not {count} finite numbers (one per target) are read as zeros",
                                       f"{where}.weights")
            out[ni] = w
        return out

    def finish(self, model) -> Rig | None:
        """The rig, or None when the file has nothing to pose (no animation, skin or morph target in its scene)."""
        in_scene = set(self.order)
        morphed = {}
        for ni in self.order:
            nd = self.nodes[ni]
            if isinstance(nd.get("mesh"), int) and (c := self._target_count(nd["mesh"])):
                morphed[ni] = c
        animations = self._animations(morphed) if self.r.array("animations") else []
        for p in self.parts.values():
            if p.skinned:
                missing = [int(j) for j in self.skins[p.skin].joints if int(j) not in in_scene]
                if missing:
                    self.r.unsupported(f"skin {p.skin}: joints outside the loaded scene (nodes {missing[:4]}); drawn unskinned",
                                       f"skins[{p.skin}].joints")
                    p.skinned, p.skin, p.skin_vertices = False, None, [None] * len(p.submeshes)
        if not animations and not self.parts:
            return None
        t, q, s, m, has_m = self._rest()
        names = [nd.get("name") if isinstance(nd, dict) and isinstance(nd.get("name"), str) and nd.get("name") else f"node{i}"
                 for i, nd in enumerate(self.nodes)]
        parents = np.where(np.isin(np.arange(len(self.nodes)), list(in_scene)), self.parents, -1)
        parts = [p for _, p in sorted(self.parts.items())]
        return Rig(names, parents, np.asarray(self.order, np.int64), t, q, s, m, has_m, self._default_weights(morphed),
                   animations, [sk if sk is not None else Skin(f"skin{i}", np.zeros(0, np.int64), np.zeros((0, 4, 4)))
                                for i, sk in enumerate(self.skins)], parts)
