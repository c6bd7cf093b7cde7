"""The debug views: a G-buffer target, the depth, an HDR buffer, a shadow map, an IBL map or a bloom level as an image.

Which frame resource each view shows, and how (the debug pass's shader ``VIEW`` index). Names with a
number select a level: ``prefilter_mip0`` .. ``prefilter_mipN`` (roughness 0 .. 1) and ``bloom_mip_1``
.. ``bloom_mip_N``. Cube maps are shown unwrapped as an equirectangular panorama. Pure data: the
command line lists the names without loading the GPU modules.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from . import resources as R

# debug view name -> (shader VIEW index, input resource or None)
VIEWS = {
    "normal": (0, R.GB_NORMAL),
    "albedo": (1, R.GB_ALBEDO),
    "arm": (2, R.GB_ARM),
    "emissive": (3, R.GB_EMISSIVE),
    "depth": (4, None),
    "position": (5, None),
    "lighting_direct": (6, R.HDR),
    "hdr_luminance": (7, R.HDR),
    "light_count": (8, R.HDR),
    "shadow_factor": (9, R.HDR),
    "cascades": (10, R.HDR),
    "shadow_map": (11, R.SHADOW_DIR_MAP),
    "ssao_raw": (12, R.SSAO_RAW),
    "ssao": (12, R.SSAO),
    "irradiance": (13, R.IBL_IRRADIANCE),
    "brdf_lut": (14, R.BRDF_LUT),
    "bloom": (6, R.BLOOM),
}
CUBES = {R.IBL_IRRADIANCE, R.IBL_PREFILTER}

# debug views that the lighting pass renders itself (its OUTPUT_MODE), shown through the display chain
LIGHTING_MODES = {"lighting_direct": "direct", "light_count": "light_count", "shadow_factor": "shadow_factor", "cascades": "cascades"}


@dataclass(frozen=True)
class View:
    name: str
    index: int  # the shader's VIEW constant
    input: R.ResourceId | None  # resource shown
    lod: float = 0.0  # mip level, for cube maps

    @property
    def lighting_mode(self) -> str:
        return LIGHTING_MODES.get(self.name, "lit")


def resolve(name: str, prefilter_mips: int = 6, bloom_levels: int = 6) -> View:
    """The view for a debug-view name; numbered names pick a mip or a bloom level."""
    if name in VIEWS:
        return View(name, *VIEWS[name])
    m = re.fullmatch(r"prefilter_mip(\d+)", name)
    if m and int(m.group(1)) < prefilter_mips:
        return View(name, 13, R.IBL_PREFILTER, float(m.group(1)))
    m = re.fullmatch(r"bloom_mip_(\d+)", name)
    if m and 1 <= int(m.group(1)) <= bloom_levels:
        level = int(m.group(1))
        # level 1 is the accumulated chain, the bloom that is added to the image
        return View(name, 6, R.BLOOM if level == 1 else R.bloom_mip(level))
    raise KeyError(name)


def names(prefilter_mips: int = 6, bloom_levels: int = 6) -> list[str]:
    """Every view name (the defaults are those of the default settings: a 128 prefiltered cube, 6 bloom levels)."""
    return list(VIEWS) + [f"prefilter_mip{i}" for i in range(prefilter_mips)] + [f"bloom_mip_{i}" for i in range(1, bloom_levels + 1)]


def input_kind(resource: R.ResourceId | None) -> str:
    if resource is None:
        return "none"
    if resource == R.SHADOW_DIR_MAP:
        return "shadow_map"
    return "cube" if resource in CUBES else "texture"
