"""Scene data: models, materials, lights, camera, environment. Pure numpy + pyglm, no wgpu."""

from ..errors import AssetError, AssetWarning
from .camera import Camera, Frustum
from .environment import Environment, procedural_sky
from .lights import Light
from .material import Material, TextureRef
from .mesh import MeshData
from .model import Model, SubMesh
from .scene import Scene, SceneObject, transform
from .scene_file import MODEL_SUFFIXES as MODEL_SUFFIXES  # re-exported: the model files load_model reads
from .scene_file import load_model, load_scene

__all__ = [
    "AssetError", "AssetWarning", "Camera", "Environment", "Frustum", "Light", "Material", "MeshData", "Model",
    "Scene", "SceneObject", "SubMesh", "TextureRef", "load_model", "load_scene", "procedural_sky", "transform",
]
