"""What the shading passes share: the lighting, transparent and shadow passes import this, not each other.

* the uniforms of ``common/shading.wgsl``: :data:`LIGHTING` (light counts, tiles, ambient), :data:`SHADOW_PARAMS`
  (every shadow map's matrices) and :data:`IBL_SHADE` (the environment's rotation and intensity), each with the
  function that packs it from the frame;
* :class:`Variant`: which optional inputs a shading program binds (emission, each kind of shadow map, AO, IBL),
  and how it uses them (``fis``: ``ibl.mode = fis``), and :func:`shading_bindings`, the bindings of the shadow and
  IBL maps with their sources;
* :func:`shading_constants`: the pipeline constants that follow from a variant and the settings;
* the tiled light masks' program (``passes/light_tiles.wgsl``), run by the light-tile pass for the opaque depth
  and by the transparent pass for what lies in front of it;
* the prefiltered cube's level layout (:data:`LEVEL_EXPONENT`), shared by the IBL precompute and the sampling, and
  the filter width of ``ibl.mode = fis``'s samples (:data:`FIS_SPREAD`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..frame import resources as R
from ..frame import shadows as geo
from ..frame.data import FrameBuffer, Sampler, Uniform
from ..frame.graph import TextureDesc
from ..frame.lights import LIGHT_BLOCK
from ..frame.shadows import LOCAL_NEAR, MAX_CASCADES, MAX_SPOT_SHADOWS
from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from ..gpu.uniforms import Struct
from ..vocab import SHADOW_FILTER
from .base import FRAME_GROUP

# Level m of M holds roughness (m / (M - 1))^LEVEL_EXPONENT; common/ibl.wgsl reads lod = r^(1 / LEVEL_EXPONENT) (M - 1).
# With 1.5 the levels are roughness 0, 0.09, 0.25, 0.47, 0.72, 1 (6 levels): a lobe narrows fastest at low roughness
# (width ~ r^2), and linear levels (0, 0.2, ..) made roughness 0.1 a half-and-half blend of a mirror and r = 0.2.
LEVEL_EXPONENT = 1.5
# ibl.mode = fis: a sample reads the prefiltered level whose GGX lobe (solid angle 4 pi r^4) covers this many times
# v.h times the solid angle the sample stands for, 1 / (N pdf) (common/ibl.wgsl fis_specular; numpy mirror
# qa/reference/fis.py). Measured (docs/accuracy.md, "IBL past the split sum"): mean FLIP at 64 samples 0.061 room /
# 0.033 sky with 0.5, against 0.062 / 0.040 with 1 and 0.066 / 0.030 with 0.25; GPU Gems' 4 put +10 % into grazing bands.
FIS_SPREAD = 0.5

# -- uniforms -----------------------------------------------------------------------------------------

LIGHTING = Struct(
    "LightingParams",
    [
        ("light_count", "u32"),
        ("directional_count", "u32"),  # lights [0, this) are directional
        ("shadowed_local_count", "u32"),  # then this many shadowed point/spot lights; then the tiled ones
        ("mask_words", "u32"),  # 32-bit words of the tile masks in use
        ("tiles", "vec2u"),  # tiles in x and y
        ("tile_size", "u32"),  # pixels
        ("bright_threshold", "f32"),  # Gaussian bloom's bright pass (luminance)
        ("ambient", "vec3f"),  # constant ambient radiance (no IBL)
    ],
)

IBL_SHADE = Struct("IBLShade", [("rotation", "vec2f"), ("intensity", "f32"), ("max_lod", "f32")])  # rotation: cos, sin about +Y

CASCADE_INFO = Struct("CascadeInfo", [
    ("texel", "f32"),  # world size of one texel
    ("depth_range", "f32"),  # world distance covered by depth 0..1
    ("split_end", "f32"),  # view distance where the slice ends
])
SPOT_INFO = Struct("SpotInfo", [("tan_half_fov", "f32")])
SHADOW_PARAMS = Struct(
    "ShadowParams",
    [
        ("dir_vp", f"array<mat4x4f, {MAX_CASCADES}>"),  # camera-relative world -> cascade clip
        ("cascades", f"array<CascadeInfo, {MAX_CASCADES}>"),
        ("spot_vp", f"array<mat4x4f, {MAX_SPOT_SHADOWS}>"),
        ("spots", f"array<SpotInfo, {MAX_SPOT_SHADOWS}>"),
        ("bias", "f32"),  # constant depth bias, texels
        ("normal_bias", "f32"),  # texels
        ("poisson_radius", "f32"),  # texels
        ("cascade_blend", "f32"),  # fraction of a slice blended into the next
        ("cascade_count", "u32"),
        ("dir_map_size", "u32"),
        ("cube_size", "u32"),
        ("spot_size", "u32"),
    ],
    structs={"CascadeInfo": CASCADE_INFO, "SpotInfo": SPOT_INFO},
)


def lighting_params(frame, bright_threshold: float = 0.0) -> bytes:
    """The LightingParams uniform of this frame (the lighting pass gives its bloom threshold; 0: no bright pass)."""
    lp = frame.lights
    return LIGHTING.pack(
        light_count=len(lp.lights), directional_count=lp.num_directional, shadowed_local_count=lp.num_shadowed_local,
        mask_words=-(-lp.num_binned // 32), tiles=(lp.tiles_x, lp.tiles_y), tile_size=lp.tile_size,
        bright_threshold=bright_threshold, ambient=frame.ambient,
    )


def shadow_uniform(sh, s, origin) -> bytes:
    """The ShadowParams uniform: camera-relative matrices of every map (``sh``: frame.shadows.ShadowSetup)."""
    arr = SHADOW_PARAMS.zeros()
    dir_vp = np.tile(np.eye(4), (MAX_CASCADES, 1, 1))
    cascades = CASCADE_INFO.zeros(MAX_CASCADES)
    for i, c in enumerate(sh.cascades):
        dir_vp[i] = geo.with_origin(c.view_proj, origin)
        CASCADE_INFO.set(cascades, i, texel=c.texel, depth_range=c.depth_range, split_end=c.far if math.isfinite(c.far) else 1e30)
    spot_vp = np.tile(np.eye(4), (MAX_SPOT_SHADOWS, 1, 1))
    spots = SPOT_INFO.zeros(MAX_SPOT_SHADOWS)
    for i, light in enumerate(sh.spots):
        spot_vp[i] = geo.with_origin(geo.spot_view_proj(light.position, light.direction, light.outer_angle, LOCAL_NEAR, light.range),
                                     origin)
        SPOT_INFO.set(spots, i, tan_half_fov=math.tan(math.radians(min(light.outer_angle * 1.05 + 1.0, 89.0))))
    p = s.shadows
    SHADOW_PARAMS.set(arr, 0, dir_vp=dir_vp, cascades=cascades, spot_vp=spot_vp, spots=spots, bias=p.bias, normal_bias=p.normal_bias,
                      poisson_radius=p.poisson_radius, cascade_blend=p.cascade_blend, cascade_count=max(1, len(sh.cascades)),
                      dir_map_size=p.map_size, cube_size=p.cube_size, spot_size=p.spot_size)
    return arr.tobytes()


def _shadow_params(ctx) -> bytes:
    f = ctx.frame
    return shadow_uniform(f.shadows, f.settings, f.origin)


def _ibl_shade(ctx) -> bytes:
    f = ctx.frame
    mips = ctx.texture(R.IBL_PREFILTER).mip_level_count
    return IBL_SHADE.pack(rotation=f.env_rotation, intensity=f.env_intensity, max_lod=mips - 1)


# -- variants -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Variant:
    """The structural flags of a shading program: which optional inputs it binds."""

    emissive: bool = False
    dir_shadows: bool = False
    point_shadows: bool = False
    spot_shadows: bool = False
    ssao: bool = False
    ibl: bool = False
    bright: bool = False
    fis: bool = False  # with ibl: the specular IBL by filtered importance sampling (ibl.mode = fis), not the split sum

    @property
    def shadows(self) -> bool:
        return self.dir_shadows or self.point_shadows or self.spot_shadows

    def flags(self) -> dict:
        return {"EMISSIVE": self.emissive, "SHADOWS": self.shadows, "DIR_SHADOWS": self.dir_shadows,
                "POINT_SHADOWS": self.point_shadows, "SPOT_SHADOWS": self.spot_shadows, "SSAO": self.ssao, "IBL": self.ibl,
                "BRIGHT": self.bright, "IBL_FIS": self.ibl and self.fis}

    @property
    def label(self) -> str:
        return "".join(f"+{k.lower()}" for k, on in self.flags().items() if on)

    @classmethod
    def all(cls):
        """Every combination of the inputs, with the split sum (the passes' variants() add the FIS programs)."""
        return [cls(*bits) for bits in itertools.product((False, True), repeat=7)]

    @classmethod
    def present(cls, ctx, emissive: bool = False, ssao: bool = False, ibl: bool = True, bright: bool = False) -> Variant:
        """The variant of what this frame has: the shadow maps present, and the other inputs where asked for; with
        the IBL maps, the frame's ``ibl.mode``."""
        has_ibl = ibl and ctx.has(R.IBL_IRRADIANCE)
        return cls(emissive and ctx.has(R.GB_EMISSIVE), ctx.has(R.SHADOW_DIR_MAP), ctx.has(R.SHADOW_POINT_MAPS),
                   ctx.has(R.SHADOW_SPOT_MAPS), ssao and ctx.has(R.SSAO), has_ibl, bright,
                   has_ibl and ctx.frame.settings.ibl.mode == "fis")


# what a shading pass may read, optionally: the shadow maps and the IBL maps
OPTIONAL_INPUTS = (R.SHADOW_DIR_MAP, R.SHADOW_POINT_MAPS, R.SHADOW_SPOT_MAPS, R.IBL_IRRADIANCE, R.IBL_PREFILTER, R.BRDF_LUT)


def shading_bindings(v: Variant) -> list:
    """The shadow maps and IBL maps of common/shading.wgsl, with their sources."""
    b = []
    if v.shadows:
        b.append(B.uniform("u_shadow", SHADOW_PARAMS, B.FS, source=Uniform(_shadow_params)))
        if v.dir_shadows:
            b.append(B.texture("t_shadow_dir", dim="2d-array", sample="depth", source=R.SHADOW_DIR_MAP))
        if v.point_shadows:
            b.append(B.texture("t_shadow_point", dim="cube-array", sample="depth", source=R.SHADOW_POINT_MAPS))
        if v.spot_shadows:
            b.append(B.texture("t_shadow_spot", dim="2d-array", sample="depth", source=R.SHADOW_SPOT_MAPS))
        b += [B.sampler("smp_shadow", "comparison", source=Sampler("shadow")),
              B.sampler("smp_shadow_hard", "comparison", source=Sampler("shadow_hard"))]
    if v.ssao:  # gathered (passes/lighting.wgsl screen_ao): a filterable view and a sampler (gathers do not filter)
        b += [B.texture("t_ssao", source=R.SSAO), B.sampler("smp_ao", source=Sampler("nearest"))]
    if v.ibl:
        b += [B.uniform("u_ibl_shade", IBL_SHADE, B.FS, source=Uniform(_ibl_shade)),
              B.texture("t_irradiance", dim="cube", source=R.IBL_IRRADIANCE),
              B.texture("t_prefilter", dim="cube", source=R.IBL_PREFILTER),
              B.texture("t_brdf_lut", source=R.BRDF_LUT), B.sampler("smp_ibl", source=Sampler("linear"))]
    return b


def lighting_binding(bright: bool = False) -> B.Binding:
    """The LightingParams uniform (``bright``: with the bloom threshold of the lighting pass's bright target)."""
    return B.uniform("u_lighting", LIGHTING, B.FS, source=Uniform(bright_params if bright else params))


def lights_bindings(masks: R.ResourceId) -> list:
    """The light array and its per-tile masks (``masks``: the opaque tiles, or the transparent pass's front tiles)."""
    return [B.uniform("u_lights", LIGHT_BLOCK, B.FS, source=FrameBuffer("lights")), B.texture("t_tile_masks", sample="uint", source=masks)]


def params(ctx) -> bytes:
    return lighting_params(ctx.frame)


def bright_params(ctx) -> bytes:
    return lighting_params(ctx.frame, ctx.frame.settings.bloom.threshold)


def shading_constants(v: Variant, shadow_filter: str = "poisson", cascaded: bool = False, multiscatter: bool = True,
                      ibl_samples: int = 16) -> dict:
    """The pipeline constants of ``v``: the shadow filter and cascades (``cascaded``: the frame has 2-4 of them), multiple
    scattering, the prefiltered cube's level layout and, with ``v.fis``, the samples per pixel (``ibl.samples``)."""
    out = {}
    if v.shadows:
        out["SHADOW_FILTER"] = SHADOW_FILTER[shadow_filter]
        out["CASCADED"] = cascaded and v.dir_shadows
    if v.ibl:
        out["MULTISCATTER"] = multiscatter
        out["IBL_LOD_EXPONENT"] = 1.0 / LEVEL_EXPONENT
        if v.fis:
            out["IBL_SAMPLES"] = int(ibl_samples)
            out["FIS_SPREAD"] = FIS_SPREAD
    return out


# -- tiled light masks --------------------------------------------------------------------------------

TILE_FORMAT = "rgba32uint"
MAX_TILED = 128  # bits in one rgba32uint texel
TILES = Struct("TileParams", [("candidates", "u32"), ("first", "u32")])  # tiled lights, and the light index of the first


def _tile_params(ctx) -> bytes:
    lp = ctx.frame.lights
    return TILES.pack(candidates=lp.num_binned, first=lp.num_directional + lp.num_shadowed_local)


TILES_GROUP = B.BindGroupSpec("light_tiles", [
    B.uniform("u_tiles", TILES, B.FS, source=Uniform(_tile_params)),
    B.texture("t_depth", sample="depth", source=R.DEPTH),
    B.uniform("u_lights", LIGHT_BLOCK, B.FS, source=FrameBuffer("lights")),
])


def tiles_target(tiles_x: int, tiles_y: int) -> TextureDesc:
    return TextureDesc(TILE_FORMAT, size=(tiles_x, tiles_y))


def tiles_program(tile: int, front: bool = False) -> RenderProgram:
    """``front``: masks for blended surfaces (passes/transparent.py), the tile's frustum in front of its opaque depth."""
    return RenderProgram.create("passes/light_tiles.wgsl", [FRAME_GROUP, TILES_GROUP], constants={"TILE": tile, "FRONT": front},
                                targets=[TILE_FORMAT], vs_entry="vs_fullscreen")


# -- the bloom the tone mapper adds -------------------------------------------------------------------


def bloom_chain_levels(levels: int, render_scale: float) -> tuple[int, float]:
    """(levels of the bloom mip chain, tent radius factor) that keep the halo's size in output pixels."""
    extra = math.log2(render_scale)
    n = max(1, levels + int(round(extra)))
    return n, 2.0 ** (extra - round(extra))


def bloom_strength(s) -> float:
    """What the tone mapper multiplies the bloom target by, for the settings ``s`` (0 without bloom)."""
    b = s.bloom
    if b.mode == "gaussian":
        return b.intensity
    if b.mode == "mips":
        return b.intensity / bloom_chain_levels(b.levels, s.render_scale)[0]
    return 0.0
