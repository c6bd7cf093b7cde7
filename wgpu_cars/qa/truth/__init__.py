"""A path-traced truth of any scene the renderer renders, with Mitsuba 3 (the ``truth`` extra). See docs/truth.md.

* :mod:`.export`: the scene as the raster draws it, flattened to numpy (no Mitsuba), and its hash;
* :mod:`.backend`: Mitsuba's variant (LLVM where a usable libLLVM is present, else scalar);
* :mod:`.tracer`: the renderer's BRDF in Dr.Jit (also as a Mitsuba BSDF) and the integrator;
* :mod:`.render`: passes, the two half-sample images, the disk cache.

``truth(scene, size, settings)`` is the one call most code needs.
"""

from __future__ import annotations

from ...settings import resolve, user_layer
from .export import TruthScene, export


def resolved_settings(scene, settings=None):
    """The renderer's settings for ``scene`` with the user layer ``settings`` (as Renderer.resolve_settings)."""
    return resolve(getattr(scene, "settings", None), user_layer(settings), None,
                   scene_source=f"scene {getattr(scene, 'name', '')!r}: settings").settings


def truth(scene, size, settings=None, camera=None, spp: int = 64, max_depth: int = 4, use_cache: bool = True, progress=None):
    """The :class:`~wgpu_cars.qa.truth.render.Truth` of ``scene`` at ``size`` under the renderer's ``settings``."""
    from .render import render  # noqa: PLC0415  Mitsuba only when a truth is rendered

    ts = export(scene, resolved_settings(scene, settings), size, camera)
    return render(ts, spp=spp, max_depth=max_depth, use_cache=use_cache, progress=progress)


__all__ = ["TruthScene", "export", "resolved_settings", "truth"]
