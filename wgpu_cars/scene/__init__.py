"""Scene data: models, materials, lights, camera, environment. Pure numpy + pyglm, no wgpu."""

from .camera import Camera, Frustum
from .environment import Environment, procedural_sky
from .images import AssetError, AssetWarning
from .lights import Light
from .material import Material, TextureRef
from .mesh import MeshData
from .model import Model, SubMesh
from .scene import Scene, SceneObject, transform


def load_model(path):
    """Load a Wavefront OBJ (+ MTL) into a :class:`Model`; every sub-mesh keeps its material."""
    from .obj import load_obj

    return load_obj(path)


def load_scene(path):
    """Load a TOML scene file, or a bare OBJ model framed with the default sky and lights."""
    from .scene_file import load_scene as _load

    return _load(path)


__all__ = [
    "AssetError", "AssetWarning", "Camera", "Environment", "Frustum", "Light", "Material", "MeshData", "Model",
    "Scene", "SceneObject", "SubMesh", "TextureRef", "load_model", "load_scene", "procedural_sky", "transform",
]
