"""The material contract: what a scene :class:`~wgpu_cars.scene.material.Material` is on the GPU.

One declaration each, used by the upload (gpu/uploads.py), the passes that draw materials (G-buffer,
shadow, transparent) and, through the generated header, ``shaders_wgsl/common/material.wgsl``:

* :data:`MATERIAL`: the uniform struct of one material (factors, modes, one :data:`MAP_UV` per map);
* :data:`MATERIAL_GROUP`: its bind group (group 2): the uniform, one texture and one sampler per map slot;
* :func:`ext_group`: the glTF extensions' maps a material has (group 3; none, and no group, for most materials);
* :func:`map_flags`: the ``MAP`` bits (wgpu_cars.vocab) of the maps a material has, which are also the
  G-buffer's ``MAPS`` pipeline constant, so a material without a map compiles no tap for it;
* :class:`MaterialFeatures`: what picks a material's pipeline (maps, alpha mode, culling, blending, the extension
  layers and their maps).

A new material feature touches: scene/material.py (the field), this module (its struct field, its
packing, a MAP bit or a feature flag when it changes the pipeline), common/material.wgsl (its use),
and the loaders that read it (docs/architecture.md has the recipe).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .errors import warn
from .gpu import bindings as B
from .gpu.uniforms import Struct
from .scene.material import DATA_SLOTS, EXT_SLOTS
from .vocab import ALPHA_MODE, EXT_MAP, LAYER, MAP

# Where one map samples: uv' = (dot(row0, (u, v, 1)), dot(row1, (u, v, 1))) of its UV set (texcoord 0 or 1);
# Material.uv_matrix(slot): the material-wide uv_scale / uv_offset, then the texture's KHR_texture_transform.
MAP_UV = Struct("MapUV", [("row0", "vec3f"), ("texcoord", "u32"), ("row1", "vec3f")])
MATERIAL = Struct(
    "Material",
    [
        ("base_color", "vec4f"),  # linear RGBA factor
        ("emissive", "vec3f"),  # emissive * emissive_strength
        ("roughness", "f32"),
        ("metallic", "f32"),
        ("ao", "f32"),
        ("normal_scale", "f32"),  # glTF normalTexture.scale
        ("alpha_mode", "u32"),  # ALPHA_MODE (the shadow passes' alpha test)
        ("alpha_cutoff", "f32"),
        ("opacity", "f32"),  # coverage = base colour alpha (factor x map x vertex colour) x opacity
        ("specular", "f32"),  # specular level: F0 of the dielectric part = 0.08 x this (x the specular map's R)
        ("occlusion_strength", "f32"),  # glTF occlusionTexture.strength: ao = 1 + s (map - 1)
        ("unlit", "u32"),  # 1: the base colour is the radiance (KHR_materials_unlit, MTL illum 0)
        ("map_flags", "u32"),  # MAP bits of the maps present
        # -- the glTF material extensions (scene/material.py); their defaults leave each layer off
        ("layers", "u32"),  # LAYER bits
        ("ext_maps", "u32"),  # EXT_MAP bits of the extension maps bound in group 3
        ("clearcoat", "f32"),  # KHR_materials_clearcoat: factor (x the clearcoat map's R)
        ("clearcoat_roughness", "f32"),  # x the clearcoat_roughness map
        ("clearcoat_normal_scale", "f32"),
        ("sheen_roughness", "f32"),  # KHR_materials_sheen (x the sheen_roughness map)
        ("sheen_color", "vec3f"),  # linear (x the sheen_color map)
        ("specular_weight", "f32"),  # KHR_materials_specular: specularFactor, F90 (x the specular_weight map)
        ("specular_color", "vec3f"),  # F0 tint (x the specular_color map): F0 = min(0.08 x specular x tint, 1) x weight
        ("transmission", "f32"),  # KHR_materials_transmission factor (x the transmission map)
        ("attenuation_color", "vec3f"),  # KHR_materials_volume
        ("thickness", "f32"),  # model units (x the thickness map); 0: thin-walled
        ("attenuation_distance", "f32"),  # 0: infinite (no absorption)
        ("ior", "f32"),  # KHR_materials_ior, for the refracted ray and the blur
        ("transmission_opacity", "f32"),  # the coverage the transparent pass blends a transmissive surface with
    ]
    + [(f"uv_{slot}", MAP_UV) for slot in DATA_SLOTS + EXT_SLOTS],
    structs={"MapUV": MAP_UV},
)

# bound per sub-mesh from the GPU model (gpu/uploads.py ModelGPU.material_groups): no per-frame source
MATERIAL_GROUP = B.BindGroupSpec(
    "material",
    [B.uniform("u_material", MATERIAL, B.FS)]
    + [B.texture(f"t_{slot}") for slot in DATA_SLOTS]
    + [B.sampler(f"smp_{slot}") for slot in DATA_SLOTS],  # each map its own sampler (glTF wrap and filters)
)


# the layers the G-buffer carries in targets of their own (transmissive surfaces are the transparent pass's)
GBUFFER_LAYERS = ("clearcoat", "sheen", "specular_color")
GBUFFER_LAYER_BITS = sum(LAYER[n] for n in GBUFFER_LAYERS)


def layer_flags(layers: int) -> dict:
    """The preprocessor flags of the LAYER bits ``layers``: CLEARCOAT, SHEEN, SPECULAR_COLOR, TRANSMISSION, and LAYERED
    when any of the first three is on (common/shading.wgsl then shades through common/layers.wgsl)."""
    out = {n.upper(): bool(layers & LAYER[n]) for n in LAYER}
    out["LAYERED"] = bool(layers & GBUFFER_LAYER_BITS)
    return out


def ext_group(ext_maps: int) -> B.BindGroupSpec | None:
    """Group 3 of a material with the extension maps ``ext_maps`` (EXT_MAP bits): a texture and a sampler for each,
    in EXT_SLOTS order; None without any (the pipeline's group 3 stays empty, as before the extensions existed)."""
    if not ext_maps:
        return None
    slots = [s for s in EXT_SLOTS if ext_maps & EXT_MAP[s]]
    return B.BindGroupSpec("material_ext:" + ",".join(slots),
                           [B.texture(f"t_{s}") for s in slots] + [B.sampler(f"smp_{s}") for s in slots])


EXT_GROUP_INDEX = 3  # the extension maps' bind group; 4 after a skinned or morphed part's deform group (gpu/deform.py)


def ext_index(deformed: bool, ext_maps: int, max_bind_groups: int) -> int | None:
    """The bind group of a draw's extension maps: 3, or 4 when the draw is deformed (group 3 is then the deform
    group); None without maps, or when the device has no group 4 (WebGPU's default max-bind-groups is 4): that draw
    then samples no extension maps, their factors still apply (docs/limitations.md)."""
    if not ext_maps:
        return None
    index = EXT_GROUP_INDEX + 1 if deformed else EXT_GROUP_INDEX
    if index < max_bind_groups:
        return index
    if max_bind_groups not in _WARNED_GROUPS:  # once per device limit, not per frame
        _WARNED_GROUPS.add(max_bind_groups)
        warn(f"the device has {max_bind_groups} bind groups: skinned and morphed parts are drawn without their glTF "
             "extension maps (clear coat, sheen, specular, transmission maps), which need group 4; their factors apply")
    return None


_WARNED_GROUPS: set = set()


def with_ext_group(groups: list, ext_maps: int) -> list:
    """A program's bind groups (deform.groups(...): 3 or 4 of them) with the extension maps' group after them."""
    ext = ext_group(ext_maps)
    if ext is None:
        return list(groups)
    groups = list(groups) + [None] * max(0, EXT_GROUP_INDEX - len(groups))
    return groups + [ext]


def ext_flags(ext_maps: int) -> dict:
    """The preprocessor flags of the extension maps (``TEX_CLEARCOAT`` ...): a tap is compiled only with its binding."""
    return {f"TEX_{s.upper()}": bool(ext_maps & EXT_MAP[s]) for s in EXT_SLOTS}


def ext_map_bits(mat) -> int:
    """The EXT_MAP bits of the extension maps ``mat`` binds (its maps whose layer is on)."""
    bits = 0
    for s in mat.layer_slots():
        bits |= EXT_MAP[s]
    return bits


class MaterialFeatures(NamedTuple):
    """What picks a material's pipeline: the G-buffer's MAPS and ALPHA_MODE constants, its culling,
    whether it is drawn by the transparent pass when ``transparency.mode=blend`` (blended or transmissive), and
    the extension layers (LAYER bits) with their maps (EXT_MAP bits, group 3)."""

    maps: int
    alpha: int  # ALPHA_MODE as drawn in the G-buffer and shadow maps (blend: dither)
    double_sided: bool = False
    blend: bool = False
    layers: int = 0
    ext_maps: int = 0

    @classmethod
    def of(cls, mat, maps: int) -> MaterialFeatures:
        return cls(maps, ALPHA_MODE[drawn_alpha_mode(mat)], bool(mat.double_sided), forward(mat), mat.layers, ext_map_bits(mat))


def forward(mat) -> bool:
    """Whether the transparent pass draws ``mat`` under ``transparency.mode=blend``: blended surfaces, and transmissive
    ones (KHR_materials_transmission: the opaque frame behind them is what they transmit)."""
    return mat.alpha_mode == "blend" or bool(mat.layers & LAYER["transmission"])


def drawn_alpha_mode(mat) -> str:
    """How the G-buffer (``transparency.mode=dither``) and the shadow maps draw a material: "blend" as "dither"
    with the full coverage, a transmissive one as "dither" with its fallback coverage (:func:`fallback_opacity`);
    with ``transparency.mode=blend`` the transparent pass draws both instead."""
    return "dither" if forward(mat) else mat.alpha_mode


def fallback_opacity(mat) -> float:
    """The coverage a transmissive material has where it cannot transmit (:attr:`Material.fallback_opacity`)."""
    return mat.fallback_opacity


def map_flags(mat) -> int:
    """The MAP bits of ``mat``: its maps, ``shared_uv`` when every map samples through one mapping, ``packed_arm``
    when AO, roughness and metallic are the R, G, B of one texture."""
    flags = 0
    for slot in DATA_SLOTS:
        if mat.textures.get(slot) is not None:
            flags |= MAP[slot]
    # The common case, one mapping for every map, computes one texture coordinate (one set of implicit
    # derivatives for all taps): per-map coordinates cost lavapipe's G-buffer pass about 10% (measured).
    present = [slot for slot in DATA_SLOTS if slot in mat.textures]
    if len({(mat.textures[slot].texcoord, mat.textures[slot].transform) for slot in present}) <= 1:
        flags |= MAP["shared_uv"]
    arm = [mat.textures.get(s) for s in ("ao", "roughness", "metallic")]
    if (all(arm) and [r.channel for r in arm] == [0, 1, 2] and len({r.key for r in arm}) == 1
            and len({(r.texcoord, r.sampler, r.transform) for r in arm}) == 1):
        flags |= MAP["packed_arm"]
    return flags


def _map_uv(m: np.ndarray, texcoord: int) -> np.ndarray:
    """One MapUV record from a (2,3) uv matrix and a UV set index."""
    rec = MAP_UV.zeros()
    MAP_UV.set(rec, 0, row0=m[0], row1=m[1], texcoord=int(texcoord))
    return rec[0]


def pack(mat, flags: int) -> bytes:
    """The MATERIAL uniform of ``mat`` with its map bits ``flags`` (:func:`map_flags`)."""
    uv = {}
    for slot in DATA_SLOTS + EXT_SLOTS:
        ref = mat.textures.get(slot)
        uv[f"uv_{slot}"] = _map_uv(mat.uv_matrix(slot), ref.texcoord if ref is not None else 0)
    present = [slot for slot in DATA_SLOTS if slot in mat.textures]
    if flags & MAP["shared_uv"] and present:
        uv["uv_base_color"] = uv[f"uv_{present[0]}"]
    return MATERIAL.pack(
        base_color=mat.base_color, emissive=np.asarray(mat.emissive) * mat.emissive_strength,
        roughness=mat.roughness, metallic=mat.metallic, ao=mat.ao, normal_scale=mat.normal_scale,
        alpha_mode=ALPHA_MODE[drawn_alpha_mode(mat)], alpha_cutoff=mat.alpha_cutoff, opacity=fallback_opacity(mat),
        specular=mat.specular, occlusion_strength=mat.occlusion_strength, unlit=int(mat.unlit), map_flags=flags,
        **layer_fields(mat), **uv,
    )


def layer_fields(mat) -> dict:
    """The MATERIAL fields of the extension layers: each layer's values where it is on, the neutral ones elsewhere."""
    on = mat.layers
    out = {"layers": on, "ext_maps": ext_map_bits(mat), "clearcoat": 0.0, "clearcoat_roughness": 0.0, "clearcoat_normal_scale": 1.0,
           "sheen_roughness": 0.0, "sheen_color": (0.0, 0.0, 0.0), "specular_weight": 1.0, "specular_color": (1.0, 1.0, 1.0),
           "transmission": 0.0, "attenuation_color": (1.0, 1.0, 1.0), "thickness": 0.0, "attenuation_distance": 0.0, "ior": 1.5,
           "transmission_opacity": mat.opacity}
    if on & LAYER["clearcoat"]:
        c = mat.clearcoat
        out.update(clearcoat=c.factor, clearcoat_roughness=c.roughness, clearcoat_normal_scale=c.normal_scale)
    if on & LAYER["sheen"]:
        out.update(sheen_color=mat.sheen.color, sheen_roughness=mat.sheen.roughness)
    if on & LAYER["specular_color"]:
        out.update(specular_color=mat.specular_color.color, specular_weight=mat.specular_color.factor)
    if on & LAYER["transmission"]:
        t = mat.transmission
        out.update(transmission=t.factor, attenuation_color=t.attenuation_color, thickness=t.thickness, ior=t.ior,
                   attenuation_distance=0.0 if math.isinf(t.attenuation_distance) else t.attenuation_distance)
    return out
