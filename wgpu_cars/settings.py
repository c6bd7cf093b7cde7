"""Render settings: frozen dataclasses, dotted keys, validation with clear messages, and layers.

Every setting has a dotted key (``ssao.samples``) used by ``--set``, scene
files and the Python API::

    s = RenderSettings().with_overrides({"lighting.model": "blinn_phong"})
    s = RenderSettings.from_strings(["tonemap.operator=agx"])

Unknown keys and bad values raise :class:`SettingsError`, listing what is valid.

Layers
------
A frame's settings come from five layers, lowest first::

    default  <  preset  <  scene  <  user  <  live
                 |           |         |        the viewer's toggles
                 |           |         the CLI's --set, the API's Renderer(settings=...)
                 |           the scene file's [settings]
                 the preset named by the highest layer that names one

Each layer is the set of keys it sets explicitly, validated once with the
layer's own name in the message; :func:`resolve` merges them into one frozen
:class:`RenderSettings` and records which layer set each key
(:class:`ResolvedSettings`). A user value equal to the default still beats
the scene: layers hold what was set, not differences from the defaults.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field, fields, replace

from . import vocab as V
from .errors import SettingsError  # part of this module's API
from .limits import IBL_MAX_SAMPLES, MAX_CASCADES, SSAO_MAX_SAMPLES, TILE_SIZES
from .presets import PRESETS  # chosen by wgpu-cars bench --sweep (presets.py)
from .toml_input import flatten


def opt(default, doc, choices=None, lo=None, hi=None):
    return field(default=default, metadata={"doc": doc, "choices": choices, "lo": lo, "hi": hi})


@dataclass(frozen=True)
class CullingSettings:
    face: str = opt("back", "triangle culling: back (default), front (see the inside), none", V.CULL_FACE.names())
    frustum: bool = opt(True, "skip objects and instances outside the view frustum")
    lod: bool = opt(True, "draw a model's coarser levels of detail (Model.lods: the built-in scene's cars and cones) where an instance is "
                          "small on screen; false: always the full model")


@dataclass(frozen=True)
class TextureSettings:
    anisotropy: int = opt(1, "anisotropic filtering of material maps (1 = off; each step costs fill rate on software rasterisers)",
                          lo=1, hi=16)


@dataclass(frozen=True)
class LightingSettings:
    model: str = opt("pbr", "lighting model: Cook-Torrance PBR or the original's first Blinn-Phong", V.LIGHTING_MODEL.names())
    ambient: float = opt(1.0, "multiplier on the scene's constant ambient (used when there is no IBL)", lo=0.0, hi=100.0)
    tile_size: int = opt(16, "screen tile size in pixels for GPU light culling (one workgroup per tile)", TILE_SIZES)
    specular_aa: bool = opt(True, "widen roughness from normal variance (Tokuyoshi and Kaplanyan) against specular aliasing")


@dataclass(frozen=True)
class TonemapSettings:
    operator: str = opt("aces", "tone-mapping operator", V.TONEMAP.names())
    exposure: float = opt(1.0, "linear exposure multiplier applied before the operator", lo=1e-6, hi=1e6)


@dataclass(frozen=True)
class OutputSettings:
    encoding: str = opt("srgb", "display encoding: srgb (IEC 61966-2-1 curve) or gamma22 (the original's pow(1/2.2))",
                        V.ENCODING.names())


@dataclass(frozen=True)
class PostSettings:
    filter: str = opt("none", "screen-quad filter on the tone-mapped image (the original's)", V.POST_FILTER.names("none"))


@dataclass(frozen=True)
class ShadowSettings:
    enabled: bool = opt(True, "render shadow maps for lights with cast_shadows (false: no shadow pass, no shadow sampling)")
    filter: str = opt("poisson", "hard, 3x3 PCF (four bilinear comparison taps), or the original's 16-tap Poisson disk rotated per pixel",
                      V.SHADOW_FILTER.names())
    map_size: int = opt(2048, "directional shadow map size in texels (per cascade)", lo=128, hi=8192)
    cascades: int = opt(1, "directional cascades: 1 = one camera-independent map (cached while static), 2-4 = CSM following the camera",
                        lo=1, hi=MAX_CASCADES)
    split_lambda: float = opt(0.75, "cascade splits: 0 uniform .. 1 logarithmic (practical split scheme)", lo=0.0, hi=1.0)
    max_distance: float = opt(80.0, "view distance covered by cascades", lo=0.1, hi=1e6)
    cascade_blend: float = opt(0.1, "fraction of each cascade blended into the next", lo=0.0, hi=0.5)
    bias: float = opt(1.0, "constant depth bias, in shadow-map texels", lo=0.0, hi=100.0)
    normal_bias: float = opt(1.0, "receiver offset along the normal in texels, scaled by sin(angle to the light)", lo=0.0, hi=100.0)
    poisson_radius: float = opt(2.0, "Poisson disk radius in texels (the original's diskRadius)", lo=0.0, hi=64.0)
    cube_size: int = opt(1024, "cube shadow map face size for point lights", lo=32, hi=4096)
    spot_size: int = opt(1024, "shadow map size for spot lights", lo=32, hi=8192)


@dataclass(frozen=True)
class SSAOSettings:
    enabled: bool = opt(True, "screen-space ambient occlusion (multiplies the ambient/indirect term only)")
    samples: int = opt(16, "hemisphere kernel samples (the original: 64)", lo=4, hi=SSAO_MAX_SAMPLES)
    radius: float = opt(1.0, "kernel radius in world units (1 m: contact shadows under car bodies)", lo=1e-3, hi=100.0)
    bias: float = opt(0.025, "depth bias against self-occlusion, world units", lo=0.0, hi=10.0)
    resolution: str = opt("half", "full, or half (a quarter of the cost; bilateral upsampling keeps edges)", V.RESOLUTION.names())
    blur: str = opt("bilateral", "box (the original's 4x4) or bilateral (depth and normal aware)", V.SSAO_BLUR.names())


@dataclass(frozen=True)
class IBLSettings:
    enabled: bool = opt(True, "image-based lighting from the environment (false: constant ambient, no IBL maps)")
    irradiance_size: int = opt(32, "face size of the irradiance cube", lo=4, hi=512)
    irradiance_samples: int = opt(6144,
                                  "environment texels integrated per irradiance texel (6 S^2, S the smallest power of two that reaches it)",
                                  lo=16, hi=98304)
    prefilter_size: int = opt(128, "face size of the prefiltered specular cube (mip 0)", lo=8, hi=2048)
    prefilter_samples: int = opt(256, "GGX importance samples per prefiltered texel", lo=8, hi=16384)
    lut_size: int = opt(128, "BRDF LUT size (n.v by roughness)", lo=8, hi=1024)
    lut_samples: int = opt(1024, "Hammersley samples per LUT texel (the original: 1024)", lo=16, hi=65536)
    multiscatter: bool = opt(True, "multiple-scattering energy compensation (Fdez-Aguera 2019)")
    mode: str = opt("split_sum", "specular IBL: split_sum (one prefiltered lookup x the BRDF LUT) or fis (per-pixel filtered "
                    "importance sampling of the prefiltered cube, ibl.samples lookups: no grazing-angle error, docs/accuracy.md)",
                    V.IBL_MODE.names())
    samples: int = opt(16, "fis: GGX visible-normal samples per pixel, each one prefiltered-cube lookup", lo=1, hi=IBL_MAX_SAMPLES)


@dataclass(frozen=True)
class BloomSettings:
    mode: str = opt("mips", "off, gaussian (the original: bright-pass + ping-pong blur) or mips (Jimenez 2014 mip chain)",
                    V.BLOOM_MODE.names())
    threshold: float = opt(1.0, "gaussian: luminance above which a pixel blooms (the original: 1.0); mips: soft threshold, 0 = none",
                           lo=0.0, hi=1e6)
    knee: float = opt(0.5, "mips: soft-threshold knee as a fraction of the threshold", lo=0.0, hi=1.0)
    intensity: float = opt(0.6, "bloom added to the HDR image (gaussian: times this; mips: times this over the level count)",
                           lo=0.0, hi=100.0)
    iterations: int = opt(10, "gaussian: blur passes, alternating horizontal and vertical (the original: 10)", lo=1, hi=64)
    resolution: str = opt("full", "gaussian: blur resolution (the original: full)", V.RESOLUTION.names())
    levels: int = opt(6, "mips: downsample levels", lo=1, hi=10)
    radius: float = opt(1.0, "mips: tent upsample radius in texels", lo=0.1, hi=8.0)


@dataclass(frozen=True)
class TransparencySettings:
    mode: str = opt("blend", "blended materials (glTF BLEND, MTL d < 1 / Tr > 0): blend (a forward pass after lighting, sorted back to "
                    "front per object, premultiplied alpha) or dither (screen-door in the G-buffer: cheaper, noisy)",
                    V.TRANSPARENCY.names())


@dataclass(frozen=True)
class EnvironmentSettings:
    intensity: float = opt(1.0, "radiance multiplier on the environment, for the sky and its lighting alike", lo=0.0, hi=1e6)
    rotation: float = opt(0.0, "rotation of the environment about +Y, in degrees (sky and lighting alike)", lo=-3600.0, hi=3600.0)
    cube_size: int = opt(512, "face size of the environment cubemap made from an equirectangular image", lo=16, hi=4096)
    visible: bool = opt(True, "draw the environment behind the geometry (false: the scene's background colour there; the "
                              "lighting from the environment is the same)")


GROUPS = {
    "culling": CullingSettings,
    "textures": TextureSettings,
    "lighting": LightingSettings,
    "tonemap": TonemapSettings,
    "output": OutputSettings,
    "post": PostSettings,
    "environment": EnvironmentSettings,
    "shadows": ShadowSettings,
    "ssao": SSAOSettings,
    "ibl": IBLSettings,
    "bloom": BloomSettings,
    "transparency": TransparencySettings,
}




@dataclass(frozen=True)
class RenderSettings:
    preset: str = opt("none", "quality preset applied before the other settings: low, medium, high, ultra (the original's choices)",
                      ("none",) + tuple(PRESETS))
    render_scale: float = opt(1.0, "internal resolution scale (2 = supersampling, <1 = upscaled)", lo=0.25, hi=4.0)
    aa: str = opt("none", "post-process anti-aliasing", V.AA.names("none"))
    culling: CullingSettings = field(default_factory=CullingSettings)
    textures: TextureSettings = field(default_factory=TextureSettings)
    lighting: LightingSettings = field(default_factory=LightingSettings)
    tonemap: TonemapSettings = field(default_factory=TonemapSettings)
    output: OutputSettings = field(default_factory=OutputSettings)
    post: PostSettings = field(default_factory=PostSettings)
    environment: EnvironmentSettings = field(default_factory=EnvironmentSettings)
    shadows: ShadowSettings = field(default_factory=ShadowSettings)
    ssao: SSAOSettings = field(default_factory=SSAOSettings)
    ibl: IBLSettings = field(default_factory=IBLSettings)
    bloom: BloomSettings = field(default_factory=BloomSettings)
    transparency: TransparencySettings = field(default_factory=TransparencySettings)
    # the keys set through with_overrides / from_strings, as (key, value) pairs: what this object means as a
    # layer (see user_layer); not a setting, not compared
    explicit: tuple = field(default=(), compare=False, repr=False, metadata={"internal": True})

    # -- introspection -----------------------------------------------------
    @classmethod
    def spec(cls) -> dict:
        """``{dotted key: (type, default, metadata)}`` for every setting."""
        out = {}
        for f in fields(cls):
            if f.metadata.get("internal"):
                continue
            if f.name in GROUPS:
                for g in fields(GROUPS[f.name]):
                    out[f"{f.name}.{g.name}"] = (g.type, g.default, g.metadata)
            else:
                out[f.name] = (f.type, f.default, f.metadata)
        return out

    def get(self, key: str):
        if "." in key:
            group, name = key.split(".", 1)
            return getattr(getattr(self, group), name)
        return getattr(self, key)

    def to_dict(self) -> dict:
        return {k: self.get(k) for k in self.spec()}

    def section(self, name: str) -> dict:
        """``{dotted key: value}`` of one settings group (``ssao``), for --stats."""
        return {k: v for k, v in self.to_dict().items() if k.startswith(name + ".")}

    # -- overrides ---------------------------------------------------------
    def with_overrides(self, overrides: dict, source: str = "") -> RenderSettings:
        """These settings with ``overrides`` applied; a ``preset`` among them is expanded first, and the
        keys given alongside it win. Validated: a bad key or value raises SettingsError naming ``source``."""
        flat = normalize(overrides, source)
        preset = flat.get("preset")
        expanded = {**PRESETS[preset], **flat} if preset not in (None, "none") else flat
        return self._apply(expanded, explicit=tuple({**dict(self.explicit), **flat}.items()))

    def _apply(self, values: dict, explicit: tuple | None = None) -> RenderSettings:
        """A copy with validated ``{dotted key: value}`` set (no preset expansion)."""
        groups: dict = {}
        top: dict = {}
        for key, v in values.items():
            if "." in key:
                g, n = key.split(".", 1)
                groups.setdefault(g, {})[n] = v
            else:
                top[key] = v
        for g, vals in groups.items():
            top[g] = replace(getattr(self, g), **vals)
        if explicit is not None:
            top["explicit"] = explicit
        return replace(self, **top)

    @classmethod
    def from_strings(cls, items, base: RenderSettings | None = None) -> RenderSettings:
        return (base or cls()).with_overrides(parse_strings(items), source="--set")


def parse_strings(items) -> dict:
    """``["ssao.samples=16", ...]`` -> ``{"ssao.samples": "16"}`` (values still strings; see normalize)."""
    out = {}
    for item in items or ():
        if not isinstance(item, str) or "=" not in item:
            raise SettingsError(f"--set expects key=value, got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def normalize(overrides: dict, source: str = "") -> dict:
    """A flat ``{dotted key: value}`` with every key known and every value coerced and in range."""
    if not isinstance(overrides, dict):
        raise SettingsError(f"{source + ': ' if source else ''}settings must be a table of key = value, got {type(overrides).__name__}")
    spec = RenderSettings.spec()
    where = f"{source}: " if source else ""
    out = {}
    for key, raw in flatten(overrides, source=source).items():
        if key not in spec:  # one line: the closest key, then all of them
            near = difflib.get_close_matches(str(key), list(spec), n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise SettingsError(f"{where}unknown setting {key!r}{hint}; valid settings: {', '.join(spec)} "
                                "(`wgpu-cars settings` describes each)")
        typ, _, meta = spec[key]
        out[key] = _coerce(key, raw, typ, meta, where)
    return out


# -- layers -------------------------------------------------------------------

LAYERS = ("default", "preset", "scene", "user", "live")


@dataclass(frozen=True)
class ResolvedSettings:
    """One frame's settings and, per key, the layer that set it (``default``, ``preset:high``, ``scene``,
    ``user``, ``live``)."""

    settings: RenderSettings
    origin: dict

    def sources(self) -> dict:
        """``{key: layer}`` for the keys not at their default (what --stats shows)."""
        return {k: v for k, v in self.origin.items() if v != "default"}


def user_layer(settings, source: str = "settings") -> dict:
    """The user layer from what the API or CLI was given: ``None``, a ``{key: value}`` dict, a list of
    ``"key=value"`` strings, or a :class:`RenderSettings`. A RenderSettings made with with_overrides or
    from_strings means the keys it was given; one made with the constructor means its non-default keys."""
    if settings is None:
        return {}
    if isinstance(settings, RenderSettings):
        if settings.explicit:
            return dict(settings.explicit)
        default = RenderSettings().to_dict()
        return {k: v for k, v in settings.to_dict().items() if default[k] != v}
    if isinstance(settings, dict):
        return normalize(settings, source)
    if isinstance(settings, (list, tuple)):
        return normalize(parse_strings(settings), "--set")
    raise SettingsError(f"settings must be a RenderSettings, a dict or a list of 'key=value', got {type(settings).__name__}")


def resolve(scene: dict | None = None, user: dict | None = None, live: dict | None = None, scene_source: str = "scene") -> ResolvedSettings:
    """Merge the layers (each a dict of the keys it sets) into one :class:`ResolvedSettings`.

    ``scene`` is validated here with ``scene_source`` in the message; ``user`` and ``live`` are expected
    normalized already (:func:`user_layer`), and are validated again cheaply.
    """
    layers = [("scene", normalize(scene or {}, scene_source)), ("user", normalize(user or {}, "settings")),
              ("live", normalize(live or {}, "viewer"))]
    origin = dict.fromkeys(RenderSettings.spec(), "default")
    preset = "none"
    for _, vals in layers:
        preset = vals.get("preset", preset)
    values: dict = {}
    if preset != "none":
        for k, v in PRESETS[preset].items():
            values[k] = v
            origin[k] = f"preset:{preset}"
    for name, vals in layers:
        for k, v in vals.items():
            values[k] = v
            origin[k] = name
    values["preset"] = preset
    return ResolvedSettings(RenderSettings()._apply(values), origin)


_TRUE = {"true", "1", "yes", "on"}
_FALSE = {"false", "0", "no", "off"}


def _coerce(key, raw, typ, meta, where):
    typ = {"bool": bool, "int": int, "float": float, "str": str}.get(typ, typ) if isinstance(typ, str) else typ
    try:
        if typ is bool:
            if isinstance(raw, bool):
                v = raw
            elif isinstance(raw, str) and raw.lower() in _TRUE | _FALSE:
                v = raw.lower() in _TRUE
            else:
                raise ValueError
        elif typ is int:
            if isinstance(raw, bool):
                raise ValueError
            v = int(raw) if not isinstance(raw, float) or raw.is_integer() else None
            if v is None:
                raise ValueError
        elif typ is float:
            if isinstance(raw, bool):
                raise ValueError
            v = float(raw)
            if v != v or v in (float("inf"), float("-inf")):
                raise ValueError
        else:
            v = str(raw)
    except (TypeError, ValueError):
        raise SettingsError(f"{where}{key}: expected {typ.__name__}, got {raw!r}") from None
    choices = meta.get("choices")
    if choices and v not in choices:
        raise SettingsError(f"{where}{key}: {v!r} is not one of {', '.join(map(str, choices))}")
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and v < lo or hi is not None and v > hi:
        raise SettingsError(f"{where}{key}: {v!r} is outside [{lo}, {hi}]")
    return v


def describe() -> str:
    lines = []
    for key, (typ, default, meta) in RenderSettings.spec().items():
        t = typ if isinstance(typ, str) else typ.__name__
        extra = f" one of {'|'.join(map(str, meta['choices']))}" if meta.get("choices") else ""
        if meta.get("lo") is not None:
            extra += f" in [{meta['lo']}, {meta['hi']}]"
        lines.append(f"  {key} = {default!r}  ({t}{extra}) {meta.get('doc', '')}")
    return "\n".join(lines)

