"""Models: sub-meshes, each with its own material, and the model's AABB.

A model file can bring more than geometry (glTF): ``lights`` and ``cameras``
in model space (a scene places them with the object's transform: see
:meth:`wgpu_cars.scene.lights.Light.transformed`), and ``warnings``, one line
for each feature of the file that is not supported (the loader has also
issued each as an :class:`~wgpu_cars.errors.AssetWarning`); ``Scene.warnings``
gathers them for ``--stats``.

Edits: a renderer uploads a model once and keeps its GPU copy. After editing a
mesh's arrays in place (``mesh.positions[:] = ...``) or a model's materials or
sub-meshes, say so with ``mesh.touch()`` (one mesh) or ``model.touch()`` (all
of it): :attr:`Model.version` changes, and the next frame of every renderer
uploads the model again (its AABB and shadow maps follow). Without a touch the
old copy is drawn: the renderer does not compare arrays every frame.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from ..checks import instance
from ..errors import AssetError
from .material import Material
from .mesh import MeshData

_ids = itertools.count(1)
MAX_CLASS_NAME = 256


def check_class(value, where: str):
    """A semantic class name (the ``semantic`` output's labels): None or a non-empty string of printable characters."""
    if value is None:
        return None
    if not isinstance(value, str) or not value.strip() or len(value) > MAX_CLASS_NAME or not value.isprintable():
        raise AssetError(f"{where}: class must be a non-empty name of at most {MAX_CLASS_NAME} printable characters, got {value!r:.80}")
    return value


@dataclass
class SubMesh:
    DIGEST_OPTIONAL = ("semantic_class",)  # batch fingerprints (app/jobs.py) leave it out while None

    name: str
    mesh: MeshData
    material: int  # index into Model.materials
    semantic_class: str | None = None  # its class for the ``semantic`` output (glTF node extras "class"); None: its object's


@dataclass
class Model:
    DIGEST_OPTIONAL = ("rig", "lods")  # batch fingerprints (app/jobs.py) leave these out while None (not a field: no annotation)

    name: str
    submeshes: list
    materials: list
    source: str = ""
    uid: int = field(default_factory=lambda: next(_ids))  # GPU upload cache key
    lights: list = field(default_factory=list)  # Light, model space (glTF KHR_lights_punctual)
    cameras: list = field(default_factory=list)  # Camera, model space (glTF perspective cameras), file order
    camera_names: list = field(default_factory=list)  # their names (the camera's, else its node's, else cameraN), unique
    warnings: list = field(default_factory=list)  # one line per unsupported feature: "file: what"
    files: list = field(default_factory=list)  # the files it was read from (model, MTL, textures): Scene.input_files()
    rig: object = None  # animation.Rig: node hierarchy, animations, skins, morph targets (glTF); None: nothing to pose
    # levels of detail: [(max_pixels, coarser Model), ...], max_pixels decreasing; an instance whose bounding sphere spans
    # at most max_pixels of the render height is drawn with that model (the last such entry) when culling.lod is on
    lods: list = None

    def __post_init__(self):
        instance(self.name, str, "Model", "name", "a string", AssetError)
        instance(self.submeshes, list, "Model", "submeshes", "a list of SubMesh", AssetError)
        instance(self.materials, list, "Model", "materials", "a list of Material", AssetError)
        if not self.materials:
            self.materials = [Material()]
        for i, m in enumerate(self.materials):
            instance(m, Material, "Model", f"materials[{i}]", "a Material", AssetError)
        for i, sm in enumerate(self.submeshes):
            instance(sm, SubMesh, "Model", f"submeshes[{i}]", "a SubMesh", AssetError)
            instance(sm.mesh, MeshData, "SubMesh", "mesh", "a MeshData (MeshData.build(positions, indices))", AssetError)
            if isinstance(sm.material, bool) or not isinstance(sm.material, int) or not 0 <= sm.material < len(self.materials):
                raise AssetError(f"model {self.name!r}: sub-mesh {sm.name!r} uses material {sm.material!r} of {len(self.materials)}")
            check_class(sm.semantic_class, f"model {self.name!r}: sub-mesh {sm.name!r}")
        if self.lods is not None:
            instance(self.lods, list, "Model", "lods", "a list of (max_pixels, Model) pairs", AssetError)
            last = float("inf")
            for i, entry in enumerate(self.lods):
                ok = isinstance(entry, tuple) and len(entry) == 2 and isinstance(entry[1], Model) and not isinstance(entry[0], bool)
                px = entry[0] if ok else None
                if not ok or not isinstance(px, (int, float)) or not 0 < px < last:
                    raise AssetError(f"model {self.name!r}: lods[{i}] must be (max_pixels, Model) with max_pixels > 0 and below the "
                                     f"entry before it, got {entry!r}")
                last = px
        self._aabb = None
        self._aabb_version = None
        self._version = 0

    @property
    def version(self) -> int:
        """Changes whenever the model or one of its meshes is touched (:meth:`touch`, ``MeshData.touch``): the key
        the renderers' upload caches and shadow maps compare."""
        return self._version + sum(sm.mesh.version for sm in self.submeshes)

    def touch(self) -> None:
        """Say that the model changed (its meshes' arrays, its materials, its sub-meshes): every renderer uploads it
        again on its next frame. Each mesh is checked as ``MeshData.touch`` checks it."""
        self._version += 1
        for sm in self.submeshes:
            sm.mesh.check()

    @property
    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) over all sub-meshes in model space, computed once at load."""
        if self._aabb is None or self._aabb_version != self.version:
            self._aabb_version = self.version
            if not self.submeshes:
                self._aabb = (np.zeros(3), np.zeros(3))
            else:
                boxes = [sm.mesh.aabb() for sm in self.submeshes]
                self._aabb = (np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0))
        return self._aabb

    def level(self, pixels: float) -> Model:
        """The model to draw for an instance whose bounding sphere spans ``pixels`` of the render height (:attr:`lods`)."""
        out = self
        for px, m in self.lods or ():
            if pixels <= px:
                out = m
        return out

    @property
    def triangle_count(self) -> int:
        return sum(sm.mesh.triangle_count for sm in self.submeshes)

    @property
    def has_unlit(self) -> bool:
        """True when a sub-mesh's material is unlit (KHR_materials_unlit, MTL illum 0): the tone mapper keeps its colour."""
        return any(self.materials[sm.material].unlit for sm in self.submeshes)

    @property
    def emits(self) -> bool:
        return any(self.materials[sm.material].emits for sm in self.submeshes)

    @classmethod
    def single(cls, name: str, mesh: MeshData, material: Material) -> Model:
        return cls(name=name, submeshes=[SubMesh(name, mesh, 0)], materials=[material])
