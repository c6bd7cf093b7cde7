"""The material contract: what a scene :class:`~wgpu_cars.scene.material.Material` is on the GPU.

One declaration each, used by the upload (gpu/uploads.py), the passes that draw materials (G-buffer,
shadow, transparent) and, through the generated header, ``shaders_wgsl/common/material.wgsl``:

* :data:`MATERIAL`: the uniform struct of one material (factors, modes, one :data:`MAP_UV` per map);
* :data:`MATERIAL_GROUP`: its bind group (group 2): the uniform, one texture and one sampler per map slot;
* :func:`map_flags`: the ``MAP`` bits (wgpu_cars.vocab) of the maps a material has, which are also the
  G-buffer's ``MAPS`` pipeline constant, so a material without a map compiles no tap for it;
* :class:`MaterialFeatures`: what picks a material's pipeline (maps, alpha mode, culling, blending).

A new material feature touches: scene/material.py (the field), this module (its struct field, its
packing, a MAP bit or a feature flag when it changes the pipeline), common/material.wgsl (its use),
and the loaders that read it (docs/architecture.md has the recipe).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .gpu import bindings as B
from .gpu.uniforms import Struct
from .scene.material import DATA_SLOTS
from .vocab import ALPHA_MODE, MAP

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
    ]
    + [(f"uv_{slot}", MAP_UV) for slot in DATA_SLOTS],
    structs={"MapUV": MAP_UV},
)

# bound per sub-mesh from the GPU model (gpu/uploads.py ModelGPU.material_groups): no per-frame source
MATERIAL_GROUP = B.BindGroupSpec(
    "material",
    [B.uniform("u_material", MATERIAL, B.FS)]
    + [B.texture(f"t_{slot}") for slot in DATA_SLOTS]
    + [B.sampler(f"smp_{slot}") for slot in DATA_SLOTS],  # each map its own sampler (glTF wrap and filters)
)


class MaterialFeatures(NamedTuple):
    """What picks a material's pipeline: the G-buffer's MAPS and ALPHA_MODE constants, its culling, and
    whether it is a blended surface (drawn by the transparent pass when ``transparency.mode=blend``)."""

    maps: int
    alpha: int  # ALPHA_MODE as drawn in the G-buffer and shadow maps (blend: dither)
    double_sided: bool = False
    blend: bool = False

    @classmethod
    def of(cls, mat, maps: int) -> MaterialFeatures:
        return cls(maps, ALPHA_MODE[drawn_alpha_mode(mat)], bool(mat.double_sided), mat.alpha_mode == "blend")


def drawn_alpha_mode(mat) -> str:
    """How the G-buffer (``transparency.mode=dither``) and the shadow maps draw a material: "blend" as "dither"
    with the full coverage; with ``transparency.mode=blend`` the transparent pass draws it instead."""
    return "dither" if mat.alpha_mode == "blend" else mat.alpha_mode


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
    for slot in DATA_SLOTS:
        ref = mat.textures.get(slot)
        uv[f"uv_{slot}"] = _map_uv(mat.uv_matrix(slot), ref.texcoord if ref is not None else 0)
    present = [slot for slot in DATA_SLOTS if slot in mat.textures]
    if flags & MAP["shared_uv"] and present:
        uv["uv_base_color"] = uv[f"uv_{present[0]}"]
    return MATERIAL.pack(
        base_color=mat.base_color, emissive=np.asarray(mat.emissive) * mat.emissive_strength,
        roughness=mat.roughness, metallic=mat.metallic, ao=mat.ao, normal_scale=mat.normal_scale,
        alpha_mode=ALPHA_MODE[drawn_alpha_mode(mat)], alpha_cutoff=mat.alpha_cutoff, opacity=mat.opacity,
        specular=mat.specular, occlusion_strength=mat.occlusion_strength, unlit=int(mat.unlit), map_flags=flags, **uv,
    )
