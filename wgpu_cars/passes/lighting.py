"""Deferred lighting pass: G-buffer in, linear HDR (rgba16float) out.

Optional inputs pick the shader variant, so a frame without them compiles no
code and declares no binding for them: ``gb_emissive`` (only when something
visible emits), the shadow maps, ``ssao``, the IBL maps, and the glTF extensions'
layer targets (``gb_clearcoat``, ``gb_sheen``, ``gb_specular``: only when a material
in view has the layer; common/layers.wgsl shades them).
"""

from __future__ import annotations

from ..frame import resources as R
from ..frame.graph import TextureDesc
from ..gpu import bindings as B
from ..gpu.pipelines import RenderProgram
from ..limits import IBL_MAX_SAMPLES
from ..materials import GBUFFER_LAYER_BITS, GBUFFER_LAYERS, layer_flags
from ..vocab import LAYER, LIGHTING_MODEL, OUTPUT_MODE, SHADOW_FILTER
from .base import FRAME_GROUP, Pass, color_attachment
from .shading import OPTIONAL_INPUTS, Variant, lighting_binding, lights_bindings, shading_bindings, shading_constants

HDR = TextureDesc(R.HDR_FORMAT)
# the G-buffer's layer targets (passes/gbuffer.py writes them), by layer
LAYER_INPUTS = {"clearcoat": R.GB_CLEARCOAT, "sheen": R.GB_SHEEN, "specular_color": R.GB_SPECULAR}


def group(v: Variant, layers: int = 0) -> B.BindGroupSpec:
    b = [
        lighting_binding(v.bright),
        B.texture("t_depth", sample="depth", source=R.DEPTH),
        B.texture("t_gb_normal", sample="unfilterable-float", source=R.GB_NORMAL),
        B.texture("t_gb_albedo", sample="unfilterable-float", source=R.GB_ALBEDO),
        B.texture("t_gb_arm", sample="unfilterable-float", source=R.GB_ARM),
    ]
    if v.emissive:
        b.append(B.texture("t_gb_emissive", sample="unfilterable-float", source=R.GB_EMISSIVE))
    for name in GBUFFER_LAYERS:
        if layers & LAYER[name]:
            rid = LAYER_INPUTS[name]
            b.append(B.texture(f"t_{rid.name}", sample="unfilterable-float", source=rid))
    b += lights_bindings(R.LIGHT_TILES) + shading_bindings(v)
    label = "".join(f"+{n}" for n in GBUFFER_LAYERS if layers & LAYER[n])
    return B.BindGroupSpec("lighting" + v.label + label, b)


def program(model: str, v: Variant, output_mode: str = "lit", shadow_filter: str = "poisson", half_ao: bool = True,
            multiscatter: bool = True, cascaded: bool = False, layers: int = 0, ibl_samples: int = 16) -> RenderProgram:
    """``layers``: the G-buffer's layer targets this frame (LAYER bits), each a binding and its shading;
    ``ibl_samples``: ibl.samples (with ``v.fis``)."""
    layers &= GBUFFER_LAYER_BITS
    constants = {"LIGHTING_MODEL": LIGHTING_MODEL[model], "OUTPUT_MODE": OUTPUT_MODE[output_mode],
                 **shading_constants(v, shadow_filter, cascaded, multiscatter, ibl_samples)}
    if v.ssao:
        constants["HALF_RES_AO"] = half_ao
    flags = layer_flags(layers)
    del flags["TRANSMISSION"]
    return RenderProgram.create(
        "passes/lighting.wgsl",
        [FRAME_GROUP, group(v, layers)],
        flags={**v.flags(), **flags},
        constants=constants,
        targets=[HDR.format] + ([HDR.format] if v.bright else []),
        depth_format=R.DEPTH_FORMAT,
        depth_compare="less",  # z = 0 triangle passes only over geometry (depth > 0)
        vs_entry="vs_fullscreen",
    )


class LightingPass(Pass):
    """Shades every G-buffer pixel once; also the bright-pass target of Gaussian bloom and the lighting debug views."""

    name = "lighting"
    sections = ("lighting", "shadows", "ssao", "ibl")

    def setup(self, b, f):
        for r in (R.DEPTH, R.GB_NORMAL, R.GB_ALBEDO, R.GB_ARM, R.SCENE_LIGHTS, R.LIGHT_TILES):
            b.read(r)
        for r in (R.GB_EMISSIVE, R.SSAO, *OPTIONAL_INPUTS, *LAYER_INPUTS.values()):
            b.read(r, optional=True)
        b.create(R.HDR, HDR)
        bright = f.settings.bloom.mode == "gaussian" and f.output_mode == "lit"
        if bright:  # Gaussian bloom's bright pass, written alongside the lit image
            b.create(R.BRIGHT, HDR)
        else:
            b.fold(R.BRIGHT, "folded away: only Gaussian bloom reads a bright target")
        return bright

    @classmethod
    def variants(cls):
        out = [program(m, v, "lit", f) for m in LIGHTING_MODEL for v in Variant.all()
               for f in (SHADOW_FILTER if v.shadows else ["poisson"])]
        out += [program("pbr", Variant(dir_shadows=True), o, cascaded=c) for o in OUTPUT_MODE for c in (False, True)]
        out += [program("pbr", Variant(ssao=True), "lit", half_ao=h) for h in (False, True)]
        out += [program(m, Variant(ibl=True), "lit", multiscatter=ms) for m in LIGHTING_MODEL for ms in (False, True)]
        # ibl.mode = fis: the IBL programs with the sampled specular, at the ends of ibl.samples' range; with the layers
        fis = (Variant(ibl=True, fis=True), Variant(True, True, True, True, True, True, True, True))
        out += [program(m, v, "lit", multiscatter=ms, ibl_samples=n) for m in LIGHTING_MODEL for v in fis for ms in (False, True)
                for n in (1, 16, IBL_MAX_SAMPLES)]
        out += [program(m, Variant(emissive=True, dir_shadows=True, ibl=True, fis=True), "lit", layers=GBUFFER_LAYER_BITS)
                for m in LIGHTING_MODEL]
        # the layers: each alone and all together, with IBL, emission and shadows (their ambient, emission and light
        # terms) and with none of them (the constant ambient), both models
        for layers in [LAYER[n] for n in GBUFFER_LAYERS] + [GBUFFER_LAYER_BITS]:
            out += [program(m, Variant(emissive=True, dir_shadows=True, ibl=True), "lit", layers=layers) for m in LIGHTING_MODEL]
            out += [program(m, Variant(), "lit", layers=layers) for m in LIGHTING_MODEL]
            out += [program("pbr", Variant(ibl=True), "lit", multiscatter=False, layers=layers)]
        return out

    def record(self, ctx):
        frame = ctx.frame
        s = frame.settings
        lit = frame.output_mode == "lit"
        v = Variant.present(ctx, emissive=True, ssao=lit, ibl=lit, bright=ctx.data)
        mode = frame.output_mode if (v.dir_shadows or frame.output_mode not in ("shadow_factor", "cascades")) else "lit"
        layers = sum(LAYER[n] for n, rid in LAYER_INPUTS.items() if ctx.has(rid)) if lit else 0
        prog = program(s.lighting.model, v, mode, s.shadows.filter, s.ssao.resolution == "half", s.ibl.multiscatter,
                       v.dir_shadows and frame.shadows.cascaded, layers, s.ibl.samples)
        targets = [color_attachment(ctx.view(R.HDR), (*frame.background, 1.0))]
        if v.bright:
            targets.append(color_attachment(ctx.view(R.BRIGHT), (0.0, 0.0, 0.0, 1.0)))
        rp = ctx.begin_render_pass(
            color_attachments=targets,
            depth_stencil_attachment={"view": ctx.view(R.DEPTH), "depth_read_only": True},
        )
        rp.set_pipeline(prog.pipeline(ctx.device))
        rp.set_bind_group(0, ctx.frame_group)
        rp.set_bind_group(1, ctx.bind(prog.groups[1]))
        rp.draw(3)
        rp.end()
