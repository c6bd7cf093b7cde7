"""Scene data: models, materials, lights, camera, environment. Pure numpy + pyglm, no wgpu.

The file readers (``load_scene``, ``load_model``, ``MODEL_SUFFIXES``: scene_file.py with glTF, OBJ/MTL, PLY/STL/OFF,
images) are imported on first use: rendering the built-in scene does not load them (start-up).
"""

from ..errors import AssetError, AssetWarning
from .camera import Camera, Frustum
from .environment import Environment, procedural_sky
from .lights import Light
from .material import Material, TextureRef
from .mesh import MeshData
from .model import Model, SubMesh
from .scene import Scene, SceneObject, transform

_LAZY = ("MODEL_SUFFIXES", "load_model", "load_scene")  # from .scene_file, on first use


def __getattr__(name):
    if name in _LAZY:
        from . import scene_file  # noqa: PLC0415  start-up: the readers only when a file is read

        return getattr(scene_file, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [
    "AssetError", "AssetWarning", "Camera", "Environment", "Frustum", "Light", "Material", "MeshData", "Model",
    "Scene", "SceneObject", "SubMesh", "TextureRef", "load_model", "load_scene", "procedural_sky", "transform",
]
