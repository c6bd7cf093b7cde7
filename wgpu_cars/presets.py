"""Quality presets and the candidates they are chosen from.

``wgpu-cars bench --sweep`` measures every feature bundle below at every
candidate render scale (frame time and mean FLIP against its reference) and,
per tier, picks the point on the measured Pareto front that is closest to the
tier's targets: the smallest max(ms / target ms, FLIP / target FLIP)
(``bench.choose_presets``). :data:`PRESETS` holds what it picked; docs/performance.md
quotes the run. ``ultra`` is not chosen: it is the original renderer's settings.
"""

from __future__ import annotations

# The goals per tier: (median frame ms, mean FLIP), built-in scene, 1280x720, lavapipe on 2 cores.
TARGETS = {"low": (35.0, 0.08), "medium": (60.0, 0.05), "high": (100.0, 0.03)}

# Feature bundles for the preset candidates, from cheapest to most accurate. Each
# names every knob it sets, so a chosen candidate is a complete preset. The values
# come from the per-knob sweep (each lies on its own knob's front): half-resolution
# SSAO, never full; hard or PCF shadows, which are closer to the reference than the
# per-pixel-rotated Poisson disk at the same size; six bloom levels, as the
# reference (fewer change the halo's shape and save about 1 ms).
_SSAO_OFF = {"ssao.enabled": False, "ssao.samples": 16, "ssao.resolution": "half", "ssao.blur": "bilateral"}
BUNDLES = {
    "lean": {**_SSAO_OFF, "shadows.filter": "hard", "shadows.map_size": 1024, "shadows.cascades": 1,
             "bloom.mode": "mips", "bloom.levels": 6},
    "mid": {"ssao.enabled": True, "ssao.samples": 8, "ssao.resolution": "half", "ssao.blur": "box",
            "shadows.filter": "hard", "shadows.map_size": 2048, "shadows.cascades": 1, "bloom.mode": "mips", "bloom.levels": 6},
    "full": {"ssao.enabled": True, "ssao.samples": 16, "ssao.resolution": "half", "ssao.blur": "bilateral",
             "shadows.filter": "pcf", "shadows.map_size": 2048, "shadows.cascades": 1, "bloom.mode": "mips", "bloom.levels": 6},
    "fine": {"ssao.enabled": True, "ssao.samples": 32, "ssao.resolution": "half", "ssao.blur": "bilateral",
             "shadows.filter": "pcf", "shadows.map_size": 4096, "shadows.cascades": 1, "bloom.mode": "mips", "bloom.levels": 6},
}
CANDIDATE_SCALES = (0.5, 0.625, 0.75, 0.875, 1.0)


def candidate(bundle: str, render_scale: float) -> dict:
    """The complete settings of one preset candidate."""
    return {"render_scale": render_scale, "aa": "none", **BUNDLES[bundle]}


# What `wgpu-cars bench --sweep` chose (docs/performance.md, "Presets"): (bundle, render scale) per tier.
CHOSEN = {"low": ("lean", 0.5), "medium": ("lean", 0.625), "high": ("mid", 1.0)}

PRESETS = {tier: candidate(*c) for tier, c in CHOSEN.items()}
PRESETS["ultra"] = {
    # the original: 64-sample full-resolution SSAO with the 4x4 box blur, 16-tap rotated Poisson
    # shadows, 10 full-resolution Gaussian bloom passes
    "render_scale": 1.0, "aa": "none", "ssao.enabled": True, "ssao.samples": 64, "ssao.resolution": "full", "ssao.blur": "box",
    "shadows.filter": "poisson", "shadows.map_size": 2048, "bloom.mode": "gaussian", "bloom.iterations": 10, "bloom.resolution": "full",
}
