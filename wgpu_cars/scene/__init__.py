"""Scene data: models, materials, lights, camera, environment. Pure numpy + pyglm, no wgpu."""

from .camera import Camera, Frustum
from .environment import Environment, procedural_sky
from ..errors import AssetError, AssetWarning
from .lights import Light
from .material import Material, TextureRef
from .mesh import MeshData
from .model import Model, SubMesh
from .scene import Scene, SceneObject, transform


MODEL_SUFFIXES = (".obj", ".glb", ".gltf", ".ply", ".stl", ".off")


def load_model(path, image_cache: dict | None = None, **options):
    """Load a model into a :class:`Model`; every sub-mesh keeps its material.

    Wavefront OBJ (+ MTL) through our own reader (``options`` go to
    :func:`wgpu_cars.scene.obj.load_obj`, e.g. ``specular_map="metallic"``);
    glTF 2.0 through our own reader (:mod:`wgpu_cars.scene.gltf`); PLY, STL and
    OFF through trimesh. ``image_cache`` shares decoded textures between models.
    """
    from pathlib import Path

    from .formats import TRIMESH_SUFFIXES, gltf_files, load_with_trimesh
    from .gltf import load_gltf
    from .obj import load_obj

    suffix = Path(path).suffix.lower()
    if suffix == ".obj":
        return load_obj(path, image_cache=image_cache, **options)
    if options:
        raise TypeError(f"load_model: options {sorted(options)} apply to OBJ files only")
    if suffix in (".gltf", ".glb"):
        model = load_gltf(path, image_cache=image_cache)
        model.files = model.files or gltf_files(Path(path))  # its buffers and images: outputs must not replace them
        return model
    if suffix in TRIMESH_SUFFIXES:
        return load_with_trimesh(path)
    raise AssetError(f"{path}: unsupported model format {suffix or '(no suffix)'!r}; use one of {', '.join(MODEL_SUFFIXES)}")


def load_scene(path):
    """Load a TOML scene file, or a bare OBJ model framed with the default sky and lights."""
    from .scene_file import load_scene as _load

    return _load(path)


__all__ = [
    "AssetError", "AssetWarning", "Camera", "Environment", "Frustum", "Light", "Material", "MeshData", "Model",
    "Scene", "SceneObject", "SubMesh", "TextureRef", "load_model", "load_scene", "procedural_sky", "transform",
]
