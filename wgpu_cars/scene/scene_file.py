"""Scene files (TOML) and bare models.

Minimal loader for now: a bare ``.obj`` model is framed with the default
environment and lights. The TOML format is documented in the README.
"""

from __future__ import annotations

from pathlib import Path

from .images import AssetError


def load_scene(path):
    path = Path(path)
    if not path.exists():
        raise AssetError(f"{path}: file not found")
    suffix = path.suffix.lower()
    if suffix == ".obj":
        from .builtin import scene_for_model
        from .obj import load_obj

        return scene_for_model(load_obj(path))
    raise AssetError(f"{path}: unsupported scene format {suffix!r}; use a .toml scene or an .obj model")
