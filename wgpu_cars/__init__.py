"""wgpu-cars: a deferred PBR renderer on wgpu, measured for speed and error."""

from .scene import Camera, Light, Material, Model, Scene, load_model, load_scene
from .settings import RenderSettings, SettingsError

__version__ = "0.1.0"


def __getattr__(name):
    # The renderer imports wgpu; keep `import wgpu_cars` light for pure-data use.
    if name == "Renderer":
        from .renderer import Renderer  # noqa: PLC0415  start-up: wgpu and its native library cost 1.3 s (measured)

        return Renderer
    raise AttributeError(name)


__all__ = ["Camera", "Light", "Material", "Model", "Renderer", "RenderSettings", "Scene", "SettingsError", "load_model", "load_scene"]
