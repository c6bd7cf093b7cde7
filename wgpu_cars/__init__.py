"""wgpu-cars: a deferred PBR renderer on wgpu, measured for speed and error.

The public names are imported on first use (PEP 562), so ``import wgpu_cars`` and ``wgpu-cars --help``
cost nothing: the scene layer (numpy, trimesh) and the renderer (wgpu and its native library) load
only when a name of theirs is used.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    "Camera": "wgpu_cars.scene",
    "Light": "wgpu_cars.scene",
    "Material": "wgpu_cars.scene",
    "Model": "wgpu_cars.scene",
    "Scene": "wgpu_cars.scene",
    "load_model": "wgpu_cars.scene",
    "load_scene": "wgpu_cars.scene",
    "RenderSettings": "wgpu_cars.settings",
    "SettingsError": "wgpu_cars.errors",
    "Renderer": "wgpu_cars.renderer",
}


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'wgpu_cars' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(list(globals()) + list(_EXPORTS))


__all__ = ["Camera", "Light", "Material", "Model", "Renderer", "RenderSettings", "Scene", "SettingsError", "load_model", "load_scene"]
