"""Models: sub-meshes, each with its own material, and the model's AABB.

A model file can bring more than geometry (glTF): ``lights`` and ``cameras``
in model space (a scene places them with the object's transform: see
:meth:`wgpu_cars.scene.lights.Light.transformed`), and ``warnings``, one line
for each feature of the file that is not supported (the loader has also
issued each as an :class:`~wgpu_cars.errors.AssetWarning`); ``Scene.warnings``
gathers them for ``--stats``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from .material import Material
from .mesh import MeshData

_ids = itertools.count(1)


@dataclass
class SubMesh:
    name: str
    mesh: MeshData
    material: int  # index into Model.materials


@dataclass
class Model:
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

    def __post_init__(self):
        if not self.materials:
            self.materials = [Material()]
        for sm in self.submeshes:
            if not 0 <= sm.material < len(self.materials):
                raise ValueError(f"model {self.name!r}: sub-mesh {sm.name!r} uses material {sm.material} of {len(self.materials)}")
        self._aabb = None

    @property
    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) over all sub-meshes in model space, computed once at load."""
        if self._aabb is None:
            if not self.submeshes:
                self._aabb = (np.zeros(3), np.zeros(3))
            else:
                boxes = [sm.mesh.aabb() for sm in self.submeshes]
                self._aabb = (np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0))
        return self._aabb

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
