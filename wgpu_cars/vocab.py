"""The project's vocabulary: every named choice, declared once, for settings, Python and WGSL alike.

An :class:`Enum` names the values of a choice (``LIGHTING_MODEL``: ``pbr`` 0, ``blinn_phong`` 1).
:mod:`wgpu_cars.settings` takes each choice setting's valid values from here; Python indexes an enum by
name for a pipeline constant or a uniform field; a shader module whose text names a member
(``LIGHTING_MODEL_BLINN_PHONG``) gets ``const LIGHTING_MODEL_BLINN_PHONG: u32 = 1u;`` in its generated
header (gpu/uniforms.py), so no number is written on both sides.

This module imports nothing (no numpy, no wgpu), so the settings, the command line and every other
module can use it.
"""

from __future__ import annotations


class Enum:
    """Named u32 values shared by Python and WGSL. ``E["pbr"]`` is the value; iterating gives the names."""

    registry: dict = {}

    def __init__(self, name: str, members: dict, doc: str = ""):
        if name in Enum.registry and Enum.registry[name].members != dict(members):
            raise ValueError(f"enum {name} declared twice with different members")
        self.name = name
        self.members = dict(members)
        self.doc = doc
        Enum.registry[name] = self

    @classmethod
    def of(cls, name: str, names, doc: str = "") -> Enum:
        """An enum whose values are the positions of ``names``."""
        return cls(name, {n: i for i, n in enumerate(names)}, doc)

    def __getitem__(self, member: str) -> int:
        return self.members[member]

    def __iter__(self):
        return iter(self.members)

    def __contains__(self, member) -> bool:
        return member in self.members

    def __len__(self) -> int:
        return len(self.members)

    def items(self):
        return self.members.items()

    def names(self, *first) -> tuple:
        """The member names, after ``first`` (a setting's extra choices such as ``none``)."""
        return tuple(first) + tuple(self.members)

    def const(self, member: str) -> str:
        """The WGSL name of one member: ``LIGHTING_MODEL_BLINN_PHONG``."""
        return f"{self.name}_{member.upper()}"

    def wgsl(self) -> str:
        head = f"// enum {self.name}{': ' + self.doc if self.doc else ''} (mirrored by wgpu_cars.vocab.Enum)\n"
        return head + "".join(f"const {self.const(m)}: u32 = {v}u;\n" for m, v in self.members.items())


# -- shading ------------------------------------------------------------------------------------------
LIGHTING_MODEL = Enum("LIGHTING_MODEL", {"pbr": 0, "blinn_phong": 1}, doc="Cook-Torrance PBR or the original's Blinn-Phong")
OUTPUT_MODE = Enum("OUTPUT_MODE", {"lit": 0, "direct": 1, "light_count": 2, "shadow_factor": 3, "cascades": 4},
                   doc="the lit image, or a lighting debug view")
LIGHT_KIND = Enum("LIGHT_KIND", {"directional": 0, "point": 1, "spot": 2})
SHADOW_FILTER = Enum("SHADOW_FILTER", {"hard": 0, "pcf": 1, "poisson": 2}, doc="hard, 3x3 PCF, the original's rotated Poisson disk")
IBL_MODE = Enum.of("IBL_MODE", ("split_sum", "fis"),
                   doc="the specular IBL: the split sum (one prefiltered lookup x the BRDF LUT) or per-pixel filtered importance sampling")

# -- materials ----------------------------------------------------------------------------------------
ALPHA_MODE = Enum("ALPHA_MODE", {"opaque": 0, "mask": 1, "dither": 2})
# bits of Material.map_flags and of the G-buffer's MAPS pipeline constant: which maps the material has
MAP = Enum("MAP", {"base_color": 1, "normal": 2, "emissive": 4, "metallic": 8, "roughness": 16, "ao": 32,
                   "packed_arm": 64,  # one texture: R = AO, G = roughness, B = metallic
                   "specular": 128,  # the specular level in R
                   "shared_uv": 256},  # every map samples the same UV set through the same matrix (uv_base_color)
           doc="material map bits")
# bits of Material.layers / MaterialFeatures.layers: the glTF material extensions a material uses. Each changes the
# pipelines only where it is present: a G-buffer target and a lighting-pass variant (clearcoat, sheen, specular
# colour), or the transparent pass's forward path (transmission); a frame without them compiles none of it.
LAYER = Enum("LAYER", {"clearcoat": 1,  # KHR_materials_clearcoat: a second GGX lobe with its own roughness and normal
                       "sheen": 2,  # KHR_materials_sheen: the Charlie lobe, the base scaled by its albedo
                       "specular_color": 4,  # KHR_materials_specular: a tinted F0 and F90 = specularFactor
                       "transmission": 8},  # KHR_materials_transmission (+ volume, ior): drawn by the transparent pass
             doc="material layer bits")
# bits of Material.ext_maps: the extension maps a material has (bound in group 3, each tap a preprocessor flag)
EXT_MAP = Enum("EXT_MAP", {"clearcoat": 1, "clearcoat_roughness": 2, "clearcoat_normal": 4, "sheen_color": 8,
                           "sheen_roughness": 16, "specular_color": 32, "specular_weight": 64, "transmission": 128,
                           "thickness": 256}, doc="extension map bits")
# skins and morph targets (gpu/deform.py, common/deform.wgsl): a DeformParams slot or offset that is not there
DEFORM = Enum("DEFORM", {"none": 0xFFFFFFFF}, doc="an absent morph attribute or block")
CULL_FACE = Enum.of("CULL_FACE", ("back", "front", "none"), doc="triangle culling (the pipelines' cull_mode names)")
TRANSPARENCY = Enum.of("TRANSPARENCY", ("blend", "dither"), doc="how blended materials are drawn")

# -- image --------------------------------------------------------------------------------------------
TONEMAP = Enum("TONEMAP", {"exposure": 0, "reinhard": 1, "aces": 2, "agx": 3, "neutral": 4}, doc="tone-mapping operators")
ENCODING = Enum("ENCODING", {"srgb": 0, "gamma22": 1}, doc="display encodings")
POST_FILTER = Enum("POST_FILTER", {"grayscale": 1, "inverse": 2, "sharpen": 3}, doc="the original's screen-quad filters")
RESOLVE = Enum("RESOLVE", {"tent": 0, "catmull_rom": 1, "half": 2}, doc="downsample, upsample, exact 2x")
AA = Enum.of("AA", ("fxaa",), doc="post-process anti-aliasing")
BLOOM_MODE = Enum.of("BLOOM_MODE", ("off", "gaussian", "mips"), doc="no bloom, the original's Gaussian ping-pong, a mip chain")
RESOLUTION = Enum.of("RESOLUTION", ("full", "half"), doc="a pass's resolution against the render size")
SSAO_BLUR = Enum.of("SSAO_BLUR", ("box", "bilateral"), doc="the original's 4x4 box, or depth and normal aware")
