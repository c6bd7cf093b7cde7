"""PBR materials: scalars plus up to six texture maps (the original's slots).

Slots and their colour spaces:

===========  ======  =====================================================
slot         space   default when the map is missing
===========  ======  =====================================================
base_color   sRGB    white (the scalar ``base_color`` is used alone)
normal       linear  flat (0.5, 0.5, 1)
emissive     sRGB    white x ``emissive`` (black unless ``Ke`` is set)
metallic     linear  1 x ``metallic``
roughness    linear  1 x ``roughness``
ao           linear  1
===========  ======  =====================================================

Each scalar multiplies its map, as in glTF, so a material with a map and no
scalar uses the map as it is. When metallic, roughness and AO name the same
file, it is read as a packed ARM texture (R = AO, G = roughness, B = metallic),
like the original's ARM target.

Alpha: ``alpha_mode`` is ``opaque``, ``mask`` (cut-outs, tested against
``alpha_cutoff`` in the G-buffer and shadow passes), ``blend`` (a transparent
surface: glTF ``BLEND``, MTL ``d`` < 1 or ``Tr`` > 0) or ``dither`` (always
screen-door transparency, the cheap option). The coverage of a fragment is
``base_color.a x base-colour texture alpha x vertex colour alpha x opacity``
(:attr:`Material.alpha_factor` is its constant part). ``blend`` is drawn by
the transparent forward pass (``passes/transparent.py``), sorted and blended
over the lit image; with the setting ``transparency.mode = dither`` it is drawn
as ``dither``. Shadow maps always take blended casters as dither (a partial
shadow by coverage).

Per material and per map, read by the G-buffer, transparent and shadow passes:

=====================  ==========================================================
``double_sided``       glTF ``doubleSided``: no back-face culling for this material,
                       the normal flipped on back faces
``occlusion_strength`` glTF ``occlusionTexture.strength``: ao = 1 + s (tex - 1)
``specular``           specular level of a dielectric, F0 = 0.08 x specular (0.5 is
                       F0 = 0.04); times the ``specular`` texture (R) when there is one
``unlit``              KHR_materials_unlit / MTL ``illum 0``: the base colour is the
                       radiance, no lighting
``TextureRef.texcoord`` which UV set the map samples (0 = ``MeshData.uvs``,
                       1 = ``MeshData.uvs1``)
``TextureRef.transform`` a 2x3 UV matrix (KHR_texture_transform); see
                       :meth:`Material.uv_matrix` for the whole mapping
``TextureRef.sampler`` wrap u/v and filters (:class:`Sampler`, WebGPU names)
=====================  ==========================================================

``DATA_SLOTS`` adds the ``specular`` slot (linear, one channel in R) to the six
colour and PBR slots; all seven are bound on the GPU.

The glTF material extensions (each ``None``, off, unless the material uses it; each costs a frame nothing
unless a material in view has it, see ``docs/formats-gltf.md``):

==================  ========================  =======================================================
field               glTF extension            what it adds
==================  ========================  =======================================================
``clearcoat``       KHR_materials_clearcoat   :class:`Clearcoat`: a second GGX lobe on top, with its own
                                              roughness and normal; the layers below are weighted by
                                              1 - factor x F_coat(n_c.v), F_coat Schlick with F0 = 0.04
``sheen``           KHR_materials_sheen       :class:`Sheen`: the Charlie lobe (Conty and Kulla 2017), the
                                              base scaled by 1 - max(colour) x E_sheen(n.v, roughness)
``specular_color``  KHR_materials_specular    :class:`SpecularColor`: F0 of the dielectric part =
                                              min(0.08 x specular x colour, 1) x factor, F90 = factor
``transmission``    KHR_materials_transmission :class:`Transmission`: the opaque frame behind, refracted
                    (+ _volume, _ior)         and blurred by roughness (a mip-mapped copy), tinted by the
                                              base colour and Beer's law over the thickness; drawn by the
                                              transparent pass
==================  ========================  =======================================================

Their maps (``EXT_SLOTS``; single-channel ones read R, as the loaders extract them): ``clearcoat`` and
``clearcoat_roughness`` multiply the coat's factor and roughness, ``clearcoat_normal`` is its tangent-space
normal map (without it the coat is not normal-mapped, even where the base is), ``sheen_color`` (sRGB) and
``sheen_roughness``, ``specular_color`` (sRGB) and ``specular_weight`` (multiplies ``SpecularColor.factor``),
``transmission`` and ``thickness``. They are bound on the GPU only when the material has them (group 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..checks import Checked, number
from ..errors import AssetError
from ..limits import MAX_RADIANCE
from ..vocab import LAYER

SLOTS = ("base_color", "normal", "emissive", "metallic", "roughness", "ao")  # the original's six slots
DATA_SLOTS = SLOTS + ("specular",)  # the base slots, all bound on the GPU (group 2)
# the glTF extensions' maps, each bound only when a material has it (group 3); the layer that reads each
EXT_SLOTS = ("clearcoat", "clearcoat_roughness", "clearcoat_normal", "sheen_color", "sheen_roughness", "specular_color",
             "specular_weight", "transmission", "thickness")
EXT_SLOT_LAYER = {"clearcoat": "clearcoat", "clearcoat_roughness": "clearcoat", "clearcoat_normal": "clearcoat",
                  "sheen_color": "sheen", "sheen_roughness": "sheen", "specular_color": "specular_color",
                  "specular_weight": "specular_color", "transmission": "transmission", "thickness": "transmission"}
ALL_SLOTS = DATA_SLOTS + EXT_SLOTS
SRGB_SLOTS = frozenset({"base_color", "emissive", "sheen_color", "specular_color"})
ALPHA_MODES = ("opaque", "mask", "dither", "blend")
WRAP_MODES = ("repeat", "mirror-repeat", "clamp-to-edge")  # WebGPU address modes
FILTERS = ("nearest", "linear")


@dataclass(frozen=True)
class Sampler:
    """How a texture is sampled, in WebGPU's terms. The default is the renderer's one sampler today.

    ``mipmaps`` False means the minification filter reads the base level only
    (glTF ``minFilter`` NEAREST or LINEAR); ``mipmap_filter`` applies otherwise.
    """

    wrap_u: str = "repeat"
    wrap_v: str = "repeat"
    mag_filter: str = "linear"
    min_filter: str = "linear"
    mipmap_filter: str = "linear"
    mipmaps: bool = True

    def __post_init__(self):
        for key in ("wrap_u", "wrap_v"):
            if getattr(self, key) not in WRAP_MODES:
                raise ValueError(f"sampler {key} must be one of {WRAP_MODES}, got {getattr(self, key)!r}")
        for key in ("mag_filter", "min_filter", "mipmap_filter"):
            if getattr(self, key) not in FILTERS:
                raise ValueError(f"sampler {key} must be one of {FILTERS}, got {getattr(self, key)!r}")


IDENTITY_UV = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))


def uv_transform_matrix(offset=(0.0, 0.0), rotation: float = 0.0, scale=(1.0, 1.0)) -> tuple:
    """KHR_texture_transform's T(offset) . R(rotation) . S(scale) as a 2x3 matrix (rows), uv' = M @ (u, v, 1).

    R turns the UVs counter-clockwise *in glTF's UV space* (u right, v down), which is what the
    extension's prose says ("equivalent to a similar rotation of the image clockwise") and what the
    sample models, the Khronos sample viewer (``material.js``: ``c, -s, 0, s, c, 0, 0, 0, 1`` column by
    column), three.js (``Matrix3.setUvTransform``: ``sx c, sx s, ...; -sy s, sy c, ...``) and Babylon use:
    u' = cos su u + sin sv v + ou, v' = -sin su u + cos sv v + ov. The GLSL listing of the extension
    (``mat3(cos, sin, 0, -sin, cos, 0, 0, 0, 1)``) is that of a v-up space and turns the other way
    (KhronosGroup/glTF issue 1563).
    """
    c, s = float(np.cos(rotation)), float(np.sin(rotation))
    sx, sy = float(scale[0]), float(scale[1])
    return ((c * sx, s * sy, float(offset[0])), (-s * sx, c * sy, float(offset[1])))


@dataclass
class TextureRef:
    """A texture for one slot: an image already decoded to (H,W,C) uint8."""

    name: str  # file path or a procedural name, for messages and caching
    image: np.ndarray
    channel: int = 0  # for single-channel slots: which channel holds the value
    options: dict = field(default_factory=dict)
    texcoord: int = 0  # the UV set: 0 = MeshData.uvs, 1 = MeshData.uvs1
    transform: tuple | None = None  # 2x3 rows, uv' = M @ (u, v, 1) in sampling space (v down); None = identity
    sampler: Sampler = field(default_factory=Sampler)

    @property
    def key(self) -> str:
        return f"{self.name}#{self.image.shape}"


def _unit(v, what: str) -> float:
    """A number clipped to [0, 1]; a non-number or a non-finite one is one AssetError line."""
    return float(np.clip(number(v, what, AssetError), 0.0, 1.0))


def _rgb(v, what: str, hi: float | None = 1.0) -> tuple:
    """Three finite numbers >= 0 (and <= ``hi``); else one AssetError line."""
    try:
        a = np.asarray(v, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise AssetError(f"{what} must be 3 numbers, got {v!r}") from None
    if a.size != 3 or not np.all(np.isfinite(a)) or a.min() < 0.0 or (hi is not None and a.max() > hi):
        rng = f"in [0, {hi:g}]" if hi is not None else ">= 0"
        raise AssetError(f"{what} must be 3 finite numbers {rng}, got {v!r}")
    return tuple(float(x) for x in a)


@dataclass
class Clearcoat(Checked):
    """KHR_materials_clearcoat: a clear coat over the material (``clearcoatFactor``, ``clearcoatRoughnessFactor``,
    ``clearcoatNormalTexture.scale``); its maps are the material's ``clearcoat``, ``clearcoat_roughness`` and
    ``clearcoat_normal`` slots."""

    factor: float = 1.0
    roughness: float = 0.0
    normal_scale: float = 1.0

    def __post_init__(self):
        self.factor = _unit(self.factor, "clearcoat factor")
        self.roughness = _unit(self.roughness, "clearcoat roughness")
        self.normal_scale = number(self.normal_scale, "clearcoat normal_scale", AssetError)
        self._checked_ready()


@dataclass
class Sheen(Checked):
    """KHR_materials_sheen: ``sheenColorFactor`` (linear RGB) and ``sheenRoughnessFactor``; maps ``sheen_color``
    (sRGB) and ``sheen_roughness``."""

    color: tuple = (1.0, 1.0, 1.0)
    roughness: float = 0.0

    def __post_init__(self):
        self.color = _rgb(self.color, "sheen color")
        self.roughness = _unit(self.roughness, "sheen roughness")
        self._checked_ready()


# the most a specular colour may scale F0 by: F0 = min(0.08 x specular x colour, 1) needs no more than 1 / 0.0008
MAX_SPECULAR_COLOR = 1250.0


@dataclass
class SpecularColor(Checked):
    """KHR_materials_specular's colour and strength: the dielectric F0 = min(0.08 x ``Material.specular`` x
    ``color``, 1) x ``factor`` and F90 = ``factor`` (``specularColorFactor``, which may exceed 1, and
    ``specularFactor``); maps ``specular_color`` (sRGB) and ``specular_weight`` (the file's specularTexture A)."""

    color: tuple = (1.0, 1.0, 1.0)
    factor: float = 1.0

    def __post_init__(self):
        self.color = _rgb(self.color, "specular color", MAX_SPECULAR_COLOR)
        self.factor = _unit(self.factor, "specular factor")
        self._checked_ready()


MAX_IOR = 10.0  # a refractive index above this is no material (diamond: 2.42)


@dataclass
class Transmission(Checked):
    """KHR_materials_transmission with KHR_materials_volume and KHR_materials_ior: ``factor`` of the light that
    enters the surface is transmitted, refracted by ``ior`` through ``thickness`` (model units; 0: a thin wall,
    no refraction and no absorption) and attenuated by Beer's law, ``attenuation_color`` ^ (distance /
    ``attenuation_distance``) (infinity: none); maps ``transmission`` and ``thickness``. The reflected F0 stays
    ``Material.specular``'s (the glTF reader derives both from the file's ior)."""

    factor: float = 1.0
    ior: float = 1.5
    thickness: float = 0.0
    attenuation_color: tuple = (1.0, 1.0, 1.0)
    attenuation_distance: float = math.inf

    def __post_init__(self):
        self.factor = _unit(self.factor, "transmission factor")
        self.ior = number(self.ior, "transmission ior", AssetError)
        if not 1.0 <= self.ior <= MAX_IOR:
            raise AssetError(f"transmission ior must be in [1, {MAX_IOR:g}], got {self.ior:g}")
        self.thickness = number(self.thickness, "transmission thickness", AssetError)
        if self.thickness < 0.0:
            raise AssetError(f"transmission thickness must be >= 0, got {self.thickness:g}")
        self.attenuation_color = _rgb(self.attenuation_color, "transmission attenuation_color")
        self.attenuation_distance = number(self.attenuation_distance, "transmission attenuation_distance", AssetError, finite=False)
        if not self.attenuation_distance > 0.0 or math.isnan(self.attenuation_distance):
            raise AssetError(f"transmission attenuation_distance must be > 0 (inf: no attenuation), got {self.attenuation_distance:g}")
        self._checked_ready()


LAYER_TYPES = {"clearcoat": Clearcoat, "sheen": Sheen, "specular_color": SpecularColor, "transmission": Transmission}


@dataclass
class Material(Checked):
    """A PBR material; an attribute set after construction is checked as the constructor checks it
    (:mod:`wgpu_cars.checks`). A renderer that drew the material already keeps its uploaded copy until the model
    says it changed (``model.touch()``)."""

    name: str = "default"
    base_color: tuple = (0.8, 0.8, 0.8, 1.0)  # linear RGBA
    emissive: tuple = (0.0, 0.0, 0.0)  # linear RGB
    emissive_strength: float = 1.0
    roughness: float = 0.5
    metallic: float = 0.0
    ao: float = 1.0
    opacity: float = 1.0
    alpha_mode: str = "opaque"
    alpha_cutoff: float = 0.5
    normal_scale: float = 1.0
    uv_scale: tuple = (1.0, 1.0)
    uv_offset: tuple = (0.0, 0.0)
    textures: dict = field(default_factory=dict)  # slot -> TextureRef
    source: str = ""  # "file.mtl:line" where it was defined, for messages
    # -- the glTF material model (module docstring) --
    double_sided: bool = False
    occlusion_strength: float = 1.0
    specular: float = 0.5  # F0 = 0.08 x specular for the dielectric part; 0.5 -> 0.04
    unlit: bool = False
    # -- the glTF material extensions (module docstring): None is off
    clearcoat: Clearcoat | None = None
    sheen: Sheen | None = None
    specular_color: SpecularColor | None = None
    transmission: Transmission | None = None
    # batch fingerprints (app/jobs.py) leave these out while None (not a field: no annotation), so the fingerprint of a
    # material without them is what it was before they existed
    DIGEST_OPTIONAL = ("clearcoat", "sheen", "specular_color", "transmission")

    def __post_init__(self):
        where = f"{self.source}: material {self.name!r}" if self.source else f"material {self.name!r}"
        if not isinstance(self.name, str) or not isinstance(self.source, str):
            raise AssetError(f"material name and source must be strings, got {self.name!r}, {self.source!r}")
        for key in ("roughness", "metallic", "ao", "opacity", "alpha_cutoff", "occlusion_strength", "specular", "emissive_strength"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.number)):
                raise AssetError(f"{where}: {key} must be a number, got {v!r}")
            v = float(v)
            if not np.isfinite(v):
                raise AssetError(f"{where}: {key} is not finite ({v})")
            if key != "emissive_strength":
                setattr(self, key, float(np.clip(v, 0.0, 1.0)))
        # colours: finite; base colour and opacity in [0, 1]; emission >= 0 and, times its strength, a radiance a light may have
        try:
            base = np.asarray(self.base_color, dtype=np.float64).reshape(-1)
            em = np.asarray(self.emissive, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise AssetError(f"{where}: base_color and emissive must be numbers, got {self.base_color!r}, {self.emissive!r}") from None
        if base.size not in (3, 4) or not np.all(np.isfinite(base)):
            raise AssetError(f"{where}: base_color must be 3 or 4 finite numbers, got {self.base_color!r}")
        self.base_color = tuple(float(x) for x in np.clip(np.append(base, 1.0)[:4] if base.size == 3 else base, 0.0, 1.0))
        if em.size != 3 or not np.all(np.isfinite(em)) or em.min() < 0:
            raise AssetError(f"{where}: emissive must be 3 finite numbers >= 0, got {self.emissive!r}")
        self.emissive = tuple(float(x) for x in em)
        peak = float(em.max()) * max(float(self.emissive_strength), 0.0)  # Python floats: inf, never a numpy overflow warning
        if peak > MAX_RADIANCE:
            raise AssetError(f"{where}: emissive x emissive_strength must be <= {MAX_RADIANCE:g} (as for lights), got {peak:g}")
        if self.alpha_mode not in ALPHA_MODES:
            raise AssetError(f"{where}: alpha_mode must be one of {ALPHA_MODES}, got {self.alpha_mode!r}")
        if not isinstance(self.textures, dict):
            raise AssetError(f"{where}: textures must be a dict of slot -> TextureRef, got {type(self.textures).__name__}")
        bad = set(self.textures) - set(ALL_SLOTS)
        if bad:
            raise AssetError(f"{where}: unknown texture slots {sorted(bad)}; slots are {ALL_SLOTS}")
        for slot, ref in self.textures.items():
            if not isinstance(ref, TextureRef):
                raise AssetError(f"{where}: textures[{slot!r}] must be a TextureRef, got {type(ref).__name__}")
        for key in ("double_sided", "unlit"):
            if not isinstance(getattr(self, key), (bool, np.bool_)):
                raise AssetError(f"{where}: {key} must be true or false, got {getattr(self, key)!r}")
        self.normal_scale = number(self.normal_scale, f"{where}: normal_scale", AssetError)
        for key in ("uv_scale", "uv_offset"):
            v = getattr(self, key)
            if not (isinstance(v, (tuple, list)) and len(v) == 2):
                raise AssetError(f"{where}: {key} must be 2 numbers, got {v!r}")
            setattr(self, key, tuple(number(x, f"{where}: {key}", AssetError) for x in v))
        self.emissive_strength = float(max(0.0, self.emissive_strength))
        for key, cls in LAYER_TYPES.items():
            v = getattr(self, key)
            if v is not None and not isinstance(v, cls):
                raise AssetError(f"{where}: {key} must be a {cls.__name__} (wgpu_cars.scene.material) or None, got {type(v).__name__}")
        self._checked_ready()

    @property
    def layers(self) -> int:
        """The LAYER bits (wgpu_cars.vocab) of the extensions this material uses. A clear coat of factor 0 and a sheen
        of colour 0 are off, as the extensions say; so is an unlit material's every layer."""
        if self.unlit:
            return 0
        bits = 0
        if self.clearcoat is not None and self.clearcoat.factor > 0.0:
            bits |= LAYER["clearcoat"]
        if self.sheen is not None and max(self.sheen.color) > 0.0:
            bits |= LAYER["sheen"]
        if self.specular_color is not None:
            bits |= LAYER["specular_color"]
        if self.transmission is not None and self.transmission.factor > 0.0:
            bits |= LAYER["transmission"]
        return bits

    @property
    def fallback_opacity(self) -> float:
        """The coverage of a transmissive material where it cannot transmit (the G-buffer's screen-door dither under
        ``transparency.mode=dither``, the shadow maps, an MTL export's ``d``): 1 - factor x (1 - metallic) x mean(base
        colour), the share of the light behind it that it lets through, times its opacity (KHR_materials_transmission
        suggests plain alpha blending as the fallback). Its opacity for every other material."""
        t = self.transmission
        if t is None or not self.layers & LAYER["transmission"]:
            return self.opacity
        return self.opacity * (1.0 - t.factor * (1.0 - self.metallic) * float(np.mean(self.base_color[:3])))

    def layer_slots(self) -> list:
        """The extension slots (EXT_SLOTS order) with a map whose layer is on: the maps bound in group 3."""
        on = self.layers
        return [s for s in EXT_SLOTS if s in self.textures and on & LAYER[EXT_SLOT_LAYER[s]]]

    @property
    def emits(self) -> bool:
        """True when this material can add any emission."""
        if self.emissive_strength <= 0.0:
            return False
        return max(self.emissive) > 0.0

    def texture(self, slot: str):
        return self.textures.get(slot)

    @property
    def alpha_factor(self) -> float:
        """The constant part of the coverage: base_color alpha x opacity (textures and vertex colours multiply it)."""
        return float(self.base_color[3]) * self.opacity

    def uv_matrix(self, slot: str) -> np.ndarray:
        """(2,3) float64: the slot's texture coordinate from its UV set, ``M @ (u, v, 1)``, in sampling space.

        First the material-wide ``uv_scale``/``uv_offset`` (MTL ``-s``/``-o``;
        what the G-buffer shader applies today), then the texture's own
        ``transform`` (glTF KHR_texture_transform).
        """
        m = np.array([[self.uv_scale[0], 0.0, self.uv_offset[0]], [0.0, self.uv_scale[1], self.uv_offset[1]], [0.0, 0.0, 1.0]])
        ref = self.textures.get(slot)
        if ref is not None and ref.transform is not None:
            m = np.vstack([np.asarray(ref.transform, dtype=np.float64), [0.0, 0.0, 1.0]]) @ m
        return m[:2]


def is_grayscale(img: np.ndarray) -> bool:
    if img.ndim == 2 or img.shape[2] == 1:
        return True
    rgb = img[:, :, :3].astype(np.int16)
    return bool(np.abs(rgb[:, :, 0] - rgb[:, :, 1]).max() <= 2 and np.abs(rgb[:, :, 1] - rgb[:, :, 2]).max() <= 2)


def height_to_normal(img: np.ndarray, strength: float = 1.0) -> np.ndarray:
    """A tangent-space normal map (uint8 RGB) from a height map (bump map).

    Central differences with wrap-around, scaled by ``strength`` (the MTL
    ``-bm`` value): n = normalize(-dh/du * s, -dh/dv * s, 1). V runs down
    the image, as texture space does after the upload flip.
    """
    h = img[:, :, 0] if img.ndim == 3 else img
    h = h.astype(np.float32) / 255.0
    scale = 4.0 * float(strength)
    dx = (np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1)) * 0.5 * h.shape[1] / 256.0
    dy = (np.roll(h, -1, axis=0) - np.roll(h, 1, axis=0)) * 0.5 * h.shape[0] / 256.0
    n = np.stack([-dx * scale, dy * scale, np.ones_like(h)], axis=2)
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    return np.clip(np.rint((n * 0.5 + 0.5) * 255.0), 0, 255).astype(np.uint8)

