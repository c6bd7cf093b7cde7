"""Instance and semantic ids: which surface a pixel of the ``instance`` and ``semantic`` outputs shows. Pure numpy.

Every (object, instance, sub-mesh) of a scene has one instance id, numbered in scene order from 1::

    id = first_id(object) + instance * len(object's sub-meshes) + sub-mesh index        (0: no surface)

so an id depends only on the scene's objects, their instance counts and their models' sub-meshes, never on the
camera, on culling or on what is in view: the same scene gives the same ids in every frame and every run (a scene
posed by its animation, ``Scene.at``, is numbered the same at every time: its parts are the same objects).

Semantic classes: a sub-mesh's own ``semantic_class`` (glTF node ``extras.class``), else its object's (a scene
file's ``class`` key), else none. Class ids are uint16: 0 is no surface and surfaces without a class; the scene's
class names get 1, 2, ... in sorted order, unless the caller fixes the numbering (``classes``: a list, whose
names get 1, 2, ... in its order, or a ``{name: id}`` dict), which a dataset of several scenes should do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SettingsError

MAX_ID = 2**32 - 2  # uint32, and 0 for no surface
MAX_CLASS = 2**16 - 1  # uint16
FLAT_TABLE_MAX = 10000  # to_json lists every id by name up to this many (the ranges always)


@dataclass(frozen=True)
class ObjectIds:
    """The ids of one scene object: ``first`` + instance * len(submeshes) + sub-mesh index."""

    name: str
    index: int  # in scene.objects
    first: int
    instances: int
    submeshes: tuple  # sub-mesh names
    classes: tuple  # class id per sub-mesh (0: none)

    @property
    def count(self) -> int:
        return self.instances * len(self.submeshes)


class IdTable:
    """The scene's instance ids and class ids (module docstring)."""

    def __init__(self, objects: list, class_ids: dict):
        self.objects = objects
        self.class_ids = class_ids  # name -> class id
        self.total = sum(o.count for o in objects)

    @classmethod
    def build(cls, scene, classes=None) -> IdTable:
        names = {label for o in scene.objects for label in _labels(o) if label is not None}
        class_ids = _class_ids(names, classes)
        out, first = [], 1
        for i, o in enumerate(scene.objects):
            subs = tuple(sm.name for sm in o.model.submeshes)
            labels = tuple(class_ids[label] if label is not None else 0 for label in _labels(o))
            entry = ObjectIds(o.name, i, first, len(o.transforms), subs, labels)
            first += entry.count
            out.append(entry)
        if first - 1 > MAX_ID:
            raise SettingsError(f"instance ids: the scene has {first - 1:,} (object, instance, sub-mesh) surfaces, more than the "
                                f"{MAX_ID:,} a uint32 id can number")
        return cls(out, class_ids)

    # -- lookups ---------------------------------------------------------------------------------------------------
    def first_ids(self) -> np.ndarray:
        """(objects,) int64: each object's first id."""
        return np.array([o.first for o in self.objects], np.int64)

    def lookup(self, ident: int) -> dict | None:
        """``{"object", "instance", "submesh", "class"}`` of an id; None for 0 (no surface) or an id the scene lacks."""
        ident = int(ident)
        if ident < 1 or ident > self.total:
            return None
        firsts = self.first_ids()
        o = self.objects[int(np.searchsorted(firsts, ident, side="right")) - 1]
        k, s = divmod(ident - o.first, len(o.submeshes))
        return {"object": o.name, "instance": k, "submesh": o.submeshes[s], "class": self.class_name(o.classes[s])}

    def class_name(self, class_id: int) -> str | None:
        for name, c in self.class_ids.items():
            if c == class_id:
                return name
        return None

    def semantic_lut(self) -> np.ndarray:
        """(total + 1,) uint16: the class id of every instance id (0 -> 0), for ``semantic = lut[instance]``."""
        lut = np.zeros(self.total + 1, np.uint16)
        for o in self.objects:
            if o.count:
                lut[o.first:o.first + o.count] = np.tile(np.asarray(o.classes, np.uint16), o.instances)
        return lut

    def semantic(self, instance: np.ndarray) -> np.ndarray:
        """The ``semantic`` image (uint16) of an ``instance`` image (uint32) of this scene."""
        inst = np.asarray(instance)
        lut = self.semantic_lut()
        return lut[np.minimum(inst, self.total)]  # an id beyond the table cannot come from this scene's draw; clamp, never raise

    def ids(self, object_index: int, instances: np.ndarray, submesh: int) -> np.ndarray:
        """The uint32 ids of ``instances`` (indices into the object's transforms) for one sub-mesh of one object."""
        o = self.objects[object_index]
        return (o.first + np.asarray(instances, np.int64) * len(o.submeshes) + submesh).astype(np.uint32)

    def to_json(self) -> dict:
        """The table for metadata files: the ranges (always), the classes, and each id by name while there are few."""
        out = {
            "background": 0,
            "formula": "id = first_id + instance * len(submeshes) + submesh_index (0: no surface)",
            "count": self.total,
            "objects": [{"name": o.name, "first_id": o.first, "instances": o.instances,
                         "submeshes": [{"name": n, "class_id": c} for n, c in zip(o.submeshes, o.classes)]} for o in self.objects],
            "classes": dict(sorted(self.class_ids.items(), key=lambda kv: kv[1])),
            "class_background": 0,
        }
        if self.total <= FLAT_TABLE_MAX:
            out["ids"] = {str(o.first + k * len(o.submeshes) + s): f"{o.name}[{k}]/{sub}" for o in self.objects
                          for k in range(o.instances) for s, sub in enumerate(o.submeshes)}
        return out


def _labels(obj) -> list:
    """The class name of each sub-mesh of a scene object: the sub-mesh's own, else the object's, else None."""
    own = getattr(obj, "semantic_class", None)
    return [sm.semantic_class if sm.semantic_class is not None else own for sm in obj.model.submeshes]


def _class_ids(names: set, classes) -> dict:
    if classes is None:
        if len(names) > MAX_CLASS:
            raise SettingsError(f"semantic classes: the scene has {len(names):,} class names, more than the {MAX_CLASS:,} a uint16 holds")
        return {n: i + 1 for i, n in enumerate(sorted(names))}
    if isinstance(classes, dict):
        out = {}
        for n, c in classes.items():
            if not isinstance(n, str) or isinstance(c, bool) or not isinstance(c, (int, np.integer)) or not 1 <= int(c) <= MAX_CLASS:
                raise SettingsError(f"classes: {n!r}: {c!r} must be a class id in [1, {MAX_CLASS}] (0 is no surface / no class)")
            out[n] = int(c)
        if len(set(out.values())) != len(out):
            raise SettingsError("classes: two names have one id; give each class its own id")
    elif isinstance(classes, (list, tuple)):
        if not all(isinstance(n, str) for n in classes) or len(set(classes)) != len(classes):
            raise SettingsError(f"classes: expected a list of distinct class names, got {classes!r:.80}")
        if len(classes) > MAX_CLASS:
            raise SettingsError(f"classes: {len(classes):,} names, more than the {MAX_CLASS:,} a uint16 holds")
        out = {n: i + 1 for i, n in enumerate(classes)}
    else:
        raise SettingsError(f"classes: expected None (the scene's names, sorted), a list of names or a {{name: id}} dict, "
                            f"got {type(classes).__name__}")
    missing = sorted(names - set(out))
    if missing:
        raise SettingsError(f"classes: the scene has class {', '.join(map(repr, missing[:5]))}{' ...' if len(missing) > 5 else ''}, "
                            f"which the given classes do not number; add {'it' if len(missing) == 1 else 'them'}")
    return out
