"""Deferred lighting pass: G-buffer in, linear HDR (rgba16float) out.

Optional inputs pick the shader variant, so a frame without them compiles no
code and declares no binding for them: ``gb_emissive`` (only when something
visible emits), ``shadow_dir_map``, ``shadow_point_maps``, ``shadow_spot_maps``,
``ssao`` and the IBL maps.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from ..frame.graph import TextureDesc
from ..frame.lights import LIGHT_BLOCK
from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from ..gpu.uniforms import Enum, Struct
from .base import FRAME_GROUP, Pass, color_attachment
from .ibl import LEVEL_EXPONENT
from .shadow import FILTERS as SHADOW_FILTERS
from .shadow import SHADOW_PARAMS, shadow_uniform

HDR = TextureDesc("rgba16float")
MODELS = Enum("LIGHTING_MODEL", {"pbr": 0, "blinn_phong": 1}, doc="Cook-Torrance PBR or the original's Blinn-Phong")
OUTPUT_MODES = Enum("OUTPUT_MODE", {"lit": 0, "direct": 1, "light_count": 2, "shadow_factor": 3, "cascades": 4},
                    doc="the lit image, or a lighting debug view")

IBL_SHADE = Struct("IBLShade", [("rotation", "vec2f"), ("intensity", "f32"), ("max_lod", "f32")])  # rotation: cos, sin about +Y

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


@dataclass(frozen=True)
class Variant:
    """The structural flags of a lighting shader: which optional inputs it binds."""

    emissive: bool = False
    dir_shadows: bool = False
    point_shadows: bool = False
    spot_shadows: bool = False
    ssao: bool = False
    ibl: bool = False
    bright: bool = False

    @property
    def shadows(self) -> bool:
        return self.dir_shadows or self.point_shadows or self.spot_shadows

    def flags(self) -> dict:
        return {"EMISSIVE": self.emissive, "SHADOWS": self.shadows, "DIR_SHADOWS": self.dir_shadows,
                "POINT_SHADOWS": self.point_shadows, "SPOT_SHADOWS": self.spot_shadows, "SSAO": self.ssao, "IBL": self.ibl,
                "BRIGHT": self.bright}

    @classmethod
    def all(cls):
        return [cls(*bits) for bits in itertools.product((False, True), repeat=7)]


def group(v: Variant) -> B.BindGroupSpec:
    b = [
        B.uniform("u_lighting", LIGHTING, B.FS),
        B.texture("t_depth", sample="depth"),
        B.texture("t_gb_normal", sample="unfilterable-float"),
        B.texture("t_gb_albedo", sample="unfilterable-float"),
        B.texture("t_gb_arm", sample="unfilterable-float"),
    ]
    if v.emissive:
        b.append(B.texture("t_gb_emissive", sample="unfilterable-float"))
    b += [B.uniform("u_lights", LIGHT_BLOCK, B.FS), B.texture("t_tile_masks", sample="uint")]
    b += shading_bindings(v)
    label = "lighting" + "".join(f"+{k.lower()}" for k, on in v.flags().items() if on)
    return B.BindGroupSpec(label, b)


def shading_bindings(v: Variant) -> list:
    """The shadow maps and IBL maps of common/shading.wgsl (shared with the transparent pass)."""
    b = []
    if v.shadows:
        b.append(B.uniform("u_shadow", SHADOW_PARAMS, B.FS))
        if v.dir_shadows:
            b.append(B.texture("t_shadow_dir", dim="2d-array", sample="depth"))
        if v.point_shadows:
            b.append(B.texture("t_shadow_point", dim="cube-array", sample="depth"))
        if v.spot_shadows:
            b.append(B.texture("t_shadow_spot", dim="2d-array", sample="depth"))
        b += [B.sampler("smp_shadow", "comparison"), B.sampler("smp_shadow_hard", "comparison")]
    if v.ssao:
        b.append(B.texture("t_ssao", sample="unfilterable-float"))
    if v.ibl:
        b += [B.uniform("u_ibl_shade", IBL_SHADE, B.FS), B.texture("t_irradiance", dim="cube"), B.texture("t_prefilter", dim="cube"),
              B.texture("t_brdf_lut"), B.sampler("smp_ibl")]
    return b


def program(model: str, v: Variant, output_mode: str = "lit", shadow_filter: str = "poisson", half_ao: bool = True,
            multiscatter: bool = True, cascaded: bool = False) -> RenderProgram:
    constants = {"LIGHTING_MODEL": MODELS[model], "OUTPUT_MODE": OUTPUT_MODES[output_mode]}
    if v.shadows:
        constants["SHADOW_FILTER"] = SHADOW_FILTERS[shadow_filter]
        constants["CASCADED"] = cascaded and v.dir_shadows
    if v.ssao:
        constants["HALF_RES_AO"] = half_ao
    if v.ibl:
        constants["MULTISCATTER"] = multiscatter
        constants["IBL_LOD_EXPONENT"] = 1.0 / LEVEL_EXPONENT
    return RenderProgram.create(
        "passes/lighting.wgsl",
        [FRAME_GROUP, group(v)],
        flags=v.flags(),
        constants=constants,
        targets=[HDR.format] + ([HDR.format] if v.bright else []),
        depth_format="depth32float",
        depth_compare="less",  # z = 0 triangle passes only over geometry (depth > 0)
        vs_entry="vs_fullscreen",
    )


class LightingPass(Pass):
    """Shades every G-buffer pixel once; also the bright-pass target of Gaussian bloom and the lighting debug views."""

    name = "lighting"
    sections = ("lighting", "shadows", "ssao", "ibl")

    def setup(self, b, f):
        for r in ("depth", "gb_normal", "gb_albedo", "gb_arm", "scene_lights", "light_tiles"):
            b.read(r)
        for r in ("gb_emissive", "shadow_dir_map", "shadow_point_maps", "shadow_spot_maps", "ssao", "ibl_irradiance", "ibl_prefilter",
                  "brdf_lut"):
            b.read(r, optional=True)
        b.create("hdr", HDR)
        bright = f.settings.bloom.mode == "gaussian" and f.output_mode == "lit"
        if bright:  # Gaussian bloom's bright pass, written alongside the lit image
            b.create("bright", HDR)
        return bright

    @classmethod
    def variants(cls):
        out = [program(m, v, "lit", f) for m in MODELS for v in Variant.all() for f in (SHADOW_FILTERS if v.shadows else ["poisson"])]
        out += [program("pbr", Variant(dir_shadows=True), o, cascaded=c) for o in OUTPUT_MODES for c in (False, True)]
        out += [program("pbr", Variant(ssao=True), "lit", half_ao=h) for h in (False, True)]
        out += [program(m, Variant(ibl=True), "lit", multiscatter=ms) for m in MODELS for ms in (False, True)]
        return out

    def record(self, ctx):
        frame = ctx.frame
        s = frame.settings
        have = ctx.present
        bright = ctx.data
        lit = frame.output_mode == "lit"
        v = Variant("gb_emissive" in have, "shadow_dir_map" in have, "shadow_point_maps" in have,
                    "shadow_spot_maps" in have, "ssao" in have and lit, "ibl_irradiance" in have and lit, bright)
        mode = frame.output_mode if (v.dir_shadows or frame.output_mode not in ("shadow_factor", "cascades")) else "lit"
        sh = frame.shadows
        prog = program(s.lighting.model, v, mode, s.shadows.filter, s.ssao.resolution == "half", s.ibl.multiscatter,
                       v.dir_shadows and sh.cascaded)
        ubuf = lighting_uniform(frame, "lighting", s.bloom.threshold if bright else 0.0)
        res = {
            "u_lighting": ubuf,
            "t_depth": ctx.texture("depth"),
            "t_gb_normal": ctx.texture("gb_normal"),
            "t_gb_albedo": ctx.texture("gb_albedo"),
            "t_gb_arm": ctx.texture("gb_arm"),
            "u_lights": frame.light_buffer,
            "t_tile_masks": ctx.texture("light_tiles"),
        }
        if v.emissive:
            res["t_gb_emissive"] = ctx.texture("gb_emissive")
        res.update(shading_resources(ctx, v))
        bg = frame.bind_groups.get(prog.groups[1], res)
        targets = [color_attachment(ctx.view("hdr"), (*frame.background, 1.0))]
        if v.bright:
            targets.append(color_attachment(ctx.view("bright"), (0.0, 0.0, 0.0, 1.0)))
        rp = ctx.begin_render_pass(
            color_attachments=targets,
            depth_stencil_attachment={"view": ctx.view("depth"), "depth_read_only": True},
        )
        rp.set_pipeline(prog.pipeline(ctx.device))
        rp.set_bind_group(0, ctx.frame_group)
        rp.set_bind_group(1, bg)
        rp.draw(3)
        rp.end()


def lighting_uniform(frame, name: str, bright_threshold: float = 0.0):
    """The LightingParams uniform of this frame (the lighting and transparent passes, each its own ``name``:
    a stream buffer holds its last write for the whole frame)."""
    lp = frame.lights
    return frame.uniform(name, LIGHTING.pack(
        light_count=len(lp.lights), directional_count=lp.num_directional, shadowed_local_count=lp.num_shadowed_local,
        mask_words=-(-lp.num_binned // 32), tiles=(lp.tiles_x, lp.tiles_y), tile_size=lp.tile_size,
        bright_threshold=bright_threshold, ambient=frame.ambient,
    ))


def shading_resources(ctx, v: Variant) -> dict:
    """The resources of :func:`shading_bindings` for this frame."""
    frame = ctx.frame
    s = frame.settings
    sh = frame.shadows
    res = {}
    if v.shadows:
        res["u_shadow"] = frame.uniform("shadow", shadow_uniform(sh, s, frame.origin))
        if v.dir_shadows:
            res["t_shadow_dir"] = frame.bind_groups.view(ctx.texture("shadow_dir_map"), dimension="2d-array")
        if v.point_shadows:
            res["t_shadow_point"] = frame.bind_groups.view(ctx.texture("shadow_point_maps"), dimension="cube-array",
                                                           array_layer_count=6 * len(sh.points))
        if v.spot_shadows:
            res["t_shadow_spot"] = frame.bind_groups.view(ctx.texture("shadow_spot_maps"), dimension="2d-array")
        res["smp_shadow"] = frame.samplers["shadow"]
        res["smp_shadow_hard"] = frame.samplers["shadow_hard"]
    if v.ssao:
        res["t_ssao"] = ctx.texture("ssao")
    if v.ibl:
        mips = ctx.texture("ibl_prefilter").mip_level_count
        res["u_ibl_shade"] = frame.uniform("ibl_shade",
                                           IBL_SHADE.pack(rotation=frame.env_rotation, intensity=frame.env_intensity, max_lod=mips - 1))
        res["t_irradiance"] = frame.bind_groups.view(ctx.texture("ibl_irradiance"), dimension="cube")
        res["t_prefilter"] = frame.bind_groups.view(ctx.texture("ibl_prefilter"), dimension="cube")
        res["t_brdf_lut"] = ctx.texture("brdf_lut")
        res["smp_ibl"] = frame.samplers["linear"]
    return res
