"""Wavefront MTL parsing: classic Phong-era materials, the original's Assimp-style keys and the PBR extension.

Three readings, chosen per file (``parse_mtl(..., specular_map=...)``):

* **PBR** -- the file has PBR-extension keys (``Pr Pm Ps Pc Pcr aniso anisor
  map_Pr map_Pm map_Ps``): the tables below, as written for the renderer.
* **Assimp** -- ``specular_map="metallic"`` (the setting
  ``materials.specular_map = metallic``): the same tables for a file with no
  PBR keys; ``map_Ks`` is the metallic map, as the original renderer read
  it through Assimp. For files made for the original.
* **Classic** (the default, ``specular_map="specular"``, for files with no PBR
  keys): the conversion of a Blinn-Phong material to metallic-roughness that
  its author meant, below.

Classic conversion: a Blinn-Phong material (diffuse Kd, specular colour Ks,
exponent Ns) drawn as the metallic-roughness material that reflects the same.
Ks is read as the reflectance F0 of an energy-normalised Blinn-Phong lobe, as
three.js's MTLLoader draws it (MeshPhongMaterial's BRDF_BlinnPhong: F_Schlick(Ks)
x 1/4 x D_BlinnPhong(Ns)) and as Unity's specular set-up and glTF's
specular-glossiness read a specular colour; the GGX lobe below has the same
peak as that D and the same 1/4, so a black Phong surface and its conversion
give the same highlight where F0 allows::

    base colour     map_Kd / Kd, as in the tables (linear, as Blender reads Kd)
    specular level  a grey Ks (dielectric): F0 = luminance(Ks) up to 0.08, the
                    brightest dielectric the renderer holds: Material.specular
                    = min(lum(Ks) / 0.08, 1) (0.04 -> 0.5, the usual dielectric;
                    0.08 and above -> 1). three.js goes on to F0 = Ks (0.5 is a
                    half mirror); Blender's importer stays at F0 = 0.08 mean(Ks).
                    Times map_Ks (its luminance, or -imfchan) in the ``specular``
                    slot. No Ks: 0.5 (F0 0.04); no Ks but map_Ks: 1 x the map
    metallic        a tinted Ks (the Phong recipe for metals: gold, copper, brass
                    have a coloured specular; (max - min) / max >= 0.2 and max >=
                    0.2): metallic 1 and base colour Ks (a metal's F0), times
                    map_Kd when there is one. Grey metals (chrome, silver) cannot
                    be told from a bright plastic and stay dielectrics. map_refl
                    is the metallic map (Blender's convention)
    roughness       from the Blinn-Phong exponent: Walter et al. 2007 relate it to
                    the microfacet width by Ns = 2 / alpha^2 - 2, so
                    alpha = sqrt(2 / (Ns + 2)) and roughness = sqrt(alpha) (our
                    alpha = roughness^2), the GGX lobe with the peak of three.js's
                    D_BlinnPhong(Ns); Ns 0 -> 1, 10 -> 0.64, 100 -> 0.37,
                    1000 -> 0.21. No Ns: 0.5. map_Ns scales Ns per texel (the MTL
                    spec: a map multiplies its scalar; Ns defaults to 1000 then) and
                    is converted texel by texel into a roughness map
    Ka, map_Ka      ignored: an ambient colour (often the diffuse texture again);
                    the environment gives the ambient. three.js and Blender's
                    importer ignore them too (the PBR and Assimp readings keep
                    map_Ka as the AO map, as the original renderer read it)
    illum           0 -> unlit (colour only: Material.unlit); 1 -> no specular
                    (level 0); 2 -> Blinn-Phong highlights (as above); 3-9
                    (reflections, ray tracing, glass) -> as 2, the dielectric's
                    Fresnel reflection and IBL standing in for ray-traced mirrors,
                    transparency from d; 10 (shadow matte) -> as 2, with a warning
    d / Tr          opacity; below 1 -> alpha_mode "blend"

Files exported by Blender (its ``# Blender ... MTL File`` header) come from a
principled BSDF, and Blender's own importer inverts what its exporter wrote:
roughness = 1 - sqrt(Ns / 1000), metallic from Ka with illum 3-8, map_Ns as the
roughness map as it is, Ks as the specular level (Blender writes its
"Specular" there). The classic reading uses those rules for them.

A normal map saved gamma-encoded (its texels the sRGB encoding of n / 2 + 1/2,
as in many older OBJ packs: mean colour near (0.75, 0.75, 0.97)) is decoded
texel by texel with the sRGB curve (IEC 61966-2-1) back to those linear values,
then read as any normal map (n = 2 v - 1); :func:`normal_map_encoding` tells the
two apart by which decoding gives a mean near (0.5, 0.5, 1), and, where both
do, unit vectors. A ``map_Bump`` / ``bump`` image that is neither a height map
(grey) nor a tangent-space normal map in either encoding is a colour picture put
in the wrong slot (a common
Blender export slip, which Assimp-based viewers show as the colour): it
becomes the base colour when the material has no ``map_Kd``, else it is
ignored; a warning either way, in every reading.

Texture slots (first match wins)::

    base_color  map_Kd
    normal      norm or map_Kn, else map_Bump / bump. map_Bump usually holds a
                tangent-space normal map (Blender writes it so, with -bm for the
                strength); a grey image there is a height map and is converted
                to normals, -bm scaling the slope
    emissive    map_Ke
    metallic    map_Pm, else map_refl (Blender without PBR extensions), else
                map_Ks (the original's Assimp specular slot; PBR and Assimp
                readings only: the classic reading makes it the specular map)
    roughness   map_Pr, else map_Ns
    ao          map_ao, else map_Ka
    alpha       map_d: baked into the base-colour alpha, a cut-out (alpha_mode "mask").
                The map_Kd image's own alpha is not opacity: without map_d and with
                d 1 the material is opaque whatever that alpha holds (three.js's
                MTLLoader and Blender's importer read it so)

Scalars::

    base_color  Kd, ignored when map_Kd is given: exporters write Kd next to
                the map (Blender 3.x, 3ds Max), and Blender, Max and the
                original all show the map alone
    emissive    Ke; with map_Ke and no (or a black) Ke, the map is the emission
    roughness   Pr, else from Ns as Blender converts it (1 - sqrt(Ns / 1000));
                with a roughness map, Pr (default 1) multiplies the map
    metallic    Pm, else the mean of Ka when illum is 3..8 (Blender's importer
                rule: its exporter writes metallic into Ka); with a map, Pm
                (default 1) multiplies the map
    clearcoat   Pc (the coat's weight) and Pcr (its roughness): Material.clearcoat,
                as Blender's importer reads them into its coat
    sheen       Ps: a white sheen of that weight, roughness 0.5 (Blender's default)
    opacity     d (or 1 - Tr); below 1 -> alpha_mode "blend" (drawn dithered
                until the renderer's forward transparency pass exists)

Packed maps: when metallic, roughness and AO name one file it is read as ARM
(R = AO, G = roughness, B = metallic, the renderer's packed path); when only
metallic and roughness share an RGB file it is read the glTF way (G =
roughness, B = metallic). ``-imfchan r|g|b|m|l`` picks the channel of a scalar
map. The renderer reads single-channel maps from R, so picked channels are
extracted here into their own images.

Texture lines may carry options (``-bm 1.0``, ``-s 2 2 1``, ``-o 0 0``,
``-clamp on``, ``-imfchan r``, ...), which are parsed, never taken as file
names. ``-s`` and ``-o`` (of the base-colour map, else the first map that has
them) become the material's UV transform. File names may contain spaces and
backslashes. Paths resolve relative to the MTL file; a path that does not exist
there (``C:\\Users\\me\\tex.png`` from another machine) falls back to its file
name next to the MTL or the model, as Blender and Assimp do; names match
case-insensitively when the exact case is not there. A texture that cannot be
found or decoded is an :class:`AssetWarning` naming it, and its slot keeps the
neutral default.

Sources: the MTL spec (Wavefront, "mtl" appendix of the Advanced Visualizer
manual); Blender's io_obj importer/exporter (``obj_import_mtl.cc``,
``obj_export_mtl.cc``) for the Ns, Ka and map_refl conventions.
"""

from __future__ import annotations

import re
from pathlib import Path, PureWindowsPath

import numpy as np

from ..errors import AssetError, warn
from .images import load_ldr
from .material import SRGB_SLOTS, Clearcoat, Material, Sheen, TextureRef, height_to_normal, is_grayscale

# option -> most numeric arguments; "-o/-s/-t" take 1 to 3 numbers
_OPTIONS = {
    "-bm": 1, "-blendu": 1, "-blendv": 1, "-boost": 1, "-cc": 1, "-clamp": 1,
    "-imfchan": 1, "-mm": 2, "-o": 3, "-s": 3, "-t": 3, "-texres": 1, "-type": 1,
}
_ON_OFF = {"-clamp", "-blendu", "-blendv", "-cc"}
_WORD = {"-imfchan", "-type"}
_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")

# key -> (slot, priority): a lower priority number wins when several keys fill one slot
_MAP_KEYS = {
    "map_kd": ("base_color", 0),
    "norm": ("normal", 0), "map_kn": ("normal", 0), "map_bump": ("normal", 1), "bump": ("normal", 1),
    "map_ke": ("emissive", 0),
    "map_pm": ("metallic", 0), "map_refl": ("metallic", 1), "map_ks": ("specular", 0),
    "map_pr": ("roughness", 0), "map_ns": ("roughness", 1),
    "map_ao": ("ao", 0), "map_ka": ("ao", 1),
    "map_d": ("alpha", 0),
}
_COLOR_KEYS = ("kd", "ke", "ka", "ks", "tf")
_SCALAR_KEYS = ("pr", "pm", "d", "tr", "ns", "ni", "illum", "pc", "pcr", "ps", "aniso", "anisor", "sharpness")
_CHANNELS = {"r": 0, "g": 1, "b": 2, "m": 3, "l": -1}
_REFLECTIVE_ILLUM = {3, 4, 5, 6, 7, 8}  # Blender's importer: these illum models read Ka as metallic
SHEEN_ROUGHNESS = 0.5  # an MTL sheen (Ps) has no roughness of its own: Blender's default for its principled sheen
PBR_KEYS = frozenset({"pr", "pm", "ps", "pc", "pcr", "aniso", "anisor", "map_pr", "map_pm", "map_ps"})
SPECULAR_MAPS = ("specular", "metallic")  # materials.specular_map: what map_Ks means in a file without PBR keys
_BLENDER_HEADER = re.compile(r"^\s*#\s*Blender\b.*\bMTL\b", re.IGNORECASE | re.MULTILINE)


def parse_map_line(args: str, where: str = ""):
    """Split a ``map_*`` line's arguments into (options, file name)."""
    tokens = args.split()
    opts: dict = {}
    i = 0
    while i < len(tokens) and tokens[i].startswith("-") and not _NUMBER.match(tokens[i]):
        key = tokens[i].lower()
        i += 1
        if key not in _OPTIONS:
            if i == len(tokens):  # the last token: a file name that starts with '-'
                i -= 1
                break
            # an option we do not know: skip it and its numbers rather than read it as a file name
            warn(f"{where}: unknown texture option {key!r} ignored")
            while i < len(tokens) - 1 and _NUMBER.match(tokens[i]):
                i += 1
            continue
        vals: list = []
        while i < len(tokens) and len(vals) < _OPTIONS[key]:
            t = tokens[i]
            if key in _ON_OFF:
                if t.lower() in ("on", "off"):
                    vals.append(t.lower())
                    i += 1
                break
            if key in _WORD:
                vals.append(t.lower())
                i += 1
                break
            if not _NUMBER.match(t) or i == len(tokens) - 1 and vals:
                break  # never eat the last token once the option has a value: it is the file name
            vals.append(float(t))
            i += 1
        opts[key[1:]] = vals
    name = " ".join(tokens[i:]).strip().strip('"')
    return opts, name


def _case_insensitive(folder: Path, parts: list[str]) -> Path | None:
    """``folder/parts...`` matching each component without regard to case."""
    cur = folder
    for part in parts:
        if not cur.is_dir():
            return None
        exact = cur / part
        if exact.exists():
            cur = exact
            continue
        low = part.lower()
        match = next((c for c in cur.iterdir() if c.name.lower() == low), None)
        if match is None:
            return None
        cur = match
    return cur if cur.is_file() else None


def resolve_texture_path(name: str, mtl_dir: Path, model_dir: Path) -> Path | None:
    """Find a texture the way Blender and Assimp do; ``None`` when it is nowhere (a name too long, or holding a NUL
    byte, names no file: also None, so the caller's "not found" warning and neutral default apply)."""
    try:
        return _resolve_texture_path(name, mtl_dir, model_dir)
    except (OSError, ValueError):
        return None


def _resolve_texture_path(name: str, mtl_dir: Path, model_dir: Path) -> Path | None:
    if not name:
        return None
    foreign = "\\" in name or re.match(r"^[A-Za-z]:", name) is not None  # written on Windows
    unix = name.replace("\\", "/")
    p = Path(unix)
    is_abs = p.is_absolute() or re.match(r"^[A-Za-z]:/", unix) is not None
    base = PureWindowsPath(name).name if foreign else p.name
    rel_parts = [] if is_abs else [x for x in p.parts if x not in ("", ".")]
    candidates = []
    if p.is_absolute():
        candidates.append(p)
    for d in dict.fromkeys((mtl_dir, model_dir)):
        if rel_parts:
            candidates.append(d.joinpath(*rel_parts))
    for d in dict.fromkeys((mtl_dir, model_dir, mtl_dir / "textures", model_dir / "textures")):
        candidates.append(d / base)
    for c in candidates:
        if c.is_file():
            return c
    # case-insensitive match (exports made on Windows or macOS)
    for d in dict.fromkeys((mtl_dir, model_dir)):
        for parts in ([rel_parts] if rel_parts else []) + [[base], ["textures", base]]:
            found = _case_insensitive(d, parts)
            if found is not None:
                return found
    return None


def _floats(args: str, n: int, where: str) -> list[float]:
    parts = args.split()
    try:
        vals = [float(x) for x in parts[:n]]
    except ValueError:
        raise AssetError(f"{where}: expected {n} number(s), got {args!r}") from None
    if not vals:
        raise AssetError(f"{where}: expected {n} number(s), got nothing")
    if not all(np.isfinite(vals)):
        raise AssetError(f"{where}: non-finite value in {args!r}")
    while len(vals) < n:  # "Kd 0.5" means grey
        vals.append(vals[-1])
    return vals


def decode_text(data: bytes) -> str:
    """OBJ/MTL text: UTF-8 (a BOM is dropped), else Latin-1, which older exporters write (``t\xe9x.png``).

    Latin-1 decodes any bytes, so a name is never mangled into U+FFFD and then "not found".
    """
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


class _Pending:
    def __init__(self, name, where):
        self.name = name
        self.where = where
        self.scalars: dict = {}
        self.maps: dict = {}  # slot -> (priority, options, name, where)


def parse_mtl(path, model_dir: Path | None = None, image_cache: dict | None = None, specular_map: str = "specular",
              files: list | None = None) -> dict:
    """``{material name: Material}`` from an MTL file, textures loaded; ``files`` collects the texture files found.

    ``specular_map`` is ``"specular"`` (default: files without PBR keys get the
    classic conversion) or ``"metallic"`` (their map_Ks is the metallic map, the
    original's Assimp mapping). See the module docstring.
    """
    if specular_map not in SPECULAR_MAPS:
        raise ValueError(f"specular_map must be one of {SPECULAR_MAPS}, got {specular_map!r}")
    path = Path(path)
    model_dir = Path(model_dir) if model_dir else path.parent
    try:
        text = decode_text(path.read_bytes())
    except OSError as exc:
        raise AssetError(f"{path}: cannot read material library ({exc.strerror})") from None
    pending: list[_Pending] = []
    cur = None
    seen: set = set()  # every key of the file, to tell PBR files from classic ones
    for lineno, raw in enumerate(text.splitlines(), 1):
        parts = raw.strip().split(None, 1)
        if not parts or parts[0].startswith("#"):
            continue
        key = parts[0]
        key_l = key.lower()
        seen.add(key_l)
        args = parts[1].strip() if len(parts) > 1 else ""
        if key_l not in _MAP_KEYS and "#" in args:  # file names may hold '#'; other lines may end in comments
            args = args.split("#", 1)[0].strip()
        where = f"{path}:{lineno}"
        if key_l == "newmtl":
            cur = _Pending(args or f"material_{len(pending)}", where)
            pending.append(cur)
            continue
        if cur is None:
            continue  # keys before the first newmtl are ignored, as other readers do
        if key_l in _COLOR_KEYS:
            first = args.split(None, 1)[0].lower() if args else ""
            if first == "spectral":
                warn(f"{where}: spectral {key} (a .rfl curve) is not supported; ignored")
                continue
            if first == "xyz":  # CIE XYZ, read as RGB: close for greys, the usual case
                warn(f"{where}: {key} xyz is read as RGB")
                args = args.split(None, 1)[1] if len(args.split(None, 1)) > 1 else ""
            cur.scalars[key_l] = _floats(args, 3, where)
        elif key_l in _SCALAR_KEYS:
            if key_l == "d" and args.lower().startswith("-halo"):  # "d -halo f": view-dependent; read as plain d
                args = args[5:].strip()
            cur.scalars[key_l] = _floats(args, 1, where)[0]
        elif key_l in _MAP_KEYS:
            slot, prio = _MAP_KEYS[key_l]
            opts, name = parse_map_line(args, where)
            if not name:
                warn(f"{where}: {key} has no file name; ignored")
                continue
            if slot not in cur.maps or prio < cur.maps[slot][0]:
                cur.maps[slot] = (prio, opts, name, where)
        # other keys (sharpness, disp, decal, refl, vendor extensions) have no meaning here
    cache = image_cache if image_cache is not None else {}
    reading = "pbr" if seen & PBR_KEYS else ("assimp" if specular_map == "metallic" else "classic")
    blender = _BLENDER_HEADER.search(text[:2000]) is not None
    return {p.name: _build(p, path.parent, model_dir, cache, reading, blender, files) for p in pending}


def _load(name, where, mtl_dir, model_dir, cache, slot, material, read_files=None):
    found = resolve_texture_path(name, mtl_dir, model_dir)
    if found is None and " #" in name:  # a trailing comment on the map line
        found = resolve_texture_path(name.split(" #", 1)[0].strip(), mtl_dir, model_dir)
    if found is None:
        warn(f"{where}: {slot} texture {name!r} of material {material!r} not found; using a neutral default")
        return None, None
    if read_files is not None:
        read_files.append(found)
    srgb = slot in SRGB_SLOTS  # only OpenEXR's linear values depend on it
    key = str(found.resolve()) + (f"#srgb={srgb}" if found.suffix.lower() == ".exr" else "")
    if key not in cache:
        try:
            cache[key] = load_ldr(found, srgb=srgb)
        except AssetError as exc:
            warn(f"{where}: {slot} texture of material {material!r}: {exc}; using a neutral default")
            cache[key] = None
    return cache[key], found


def _channel(img: np.ndarray, ch: int) -> np.ndarray:
    """One channel as an (H,W,1) image; -1 = luminance (Rec. 709 weights)."""
    if ch < 0:
        if img.shape[2] < 3:
            return np.ascontiguousarray(img[:, :, :1])
        lum = img[:, :, :3].astype(np.float32) @ np.array([0.2126, 0.7152, 0.0722], np.float32)
        return np.clip(np.rint(lum), 0, 255).astype(np.uint8)[:, :, None]
    return np.ascontiguousarray(img[:, :, ch : ch + 1])


def _imfchan(opts: dict, img: np.ndarray, where: str):
    """The channel ``-imfchan`` asks for (-1 = luminance), or None when it is not given."""
    v = opts.get("imfchan")
    if not v:
        return None
    ch = _CHANNELS.get(str(v[0]))
    if ch is None:
        warn(f"{where}: -imfchan {v[0]!r} is not supported (use r, g, b, m or l); using r")
        return 0
    c = img.shape[2]
    if ch == -1 or ch < c and c != 2:
        return ch
    if c <= 2:
        return 1 if (c == 2 and ch == 3) else 0  # grey (+ alpha): r, g and b are the grey channel
    warn(f"{where}: -imfchan {v[0]} asks for a channel the image does not have; using r")
    return 0


def _uv_transform(opts: dict):
    """(scale, offset) in the renderer's flipped-v space from MTL ``-s`` and ``-o`` (OBJ space, v up)."""
    s = list(opts.get("s") or [])
    o = list(opts.get("o") or [])
    su, sv = (s + [1.0, 1.0])[:2] if s else (1.0, 1.0)  # spec: a missing v scale is 1, a missing offset 0
    ou, ov = (o + [0.0, 0.0])[:2] if o else (0.0, 0.0)
    # v' = 1 - v in the shader: 1 - (v*sv + ov) = v'*sv + (1 - sv - ov)
    return (su, sv), (ou, 1.0 - sv - ov)


def _build(p: _Pending, mtl_dir: Path, model_dir: Path, cache: dict, reading: str = "assimp", blender: bool = False,
           read_files: list | None = None) -> Material:
    s = p.scalars
    maps = {slot: (opts, name, where) for slot, (_, opts, name, where) in p.maps.items()}
    classic = reading == "classic"
    if not classic and "specular" in maps:  # PBR and Assimp readings: map_Ks is the last metallic fallback
        spec = maps.pop("specular")
        maps.setdefault("metallic", spec)

    kw: dict = {"name": p.name, "source": p.where}
    kd = s.get("kd", [0.8, 0.8, 0.8])
    opacity = s.get("d", 1.0 - s["tr"] if "tr" in s else 1.0)
    kw["opacity"] = float(np.clip(opacity, 0.0, 1.0))
    ke = s.get("ke")
    if ke is not None:
        kw["emissive"] = tuple(max(0.0, v) for v in ke)
    blender_rules = not classic or blender
    if "pr" in s:
        kw["roughness"] = s["pr"]
    elif "ns" in s:
        if blender_rules:
            # Blender's exporter writes Ns = (1 - roughness)^2 * 1000; its importer inverts that
            kw["roughness"] = 1.0 - float(np.sqrt(np.clip(s["ns"], 0.0, 1000.0) / 1000.0))
        else:
            kw["roughness"] = phong_roughness(s["ns"])
    if "pm" in s:
        kw["metallic"] = s["pm"]
    elif "ka" in s and int(s.get("illum", -1)) in _REFLECTIVE_ILLUM and blender_rules:
        kw["metallic"] = float(np.clip(np.mean(s["ka"]), 0.0, 1.0))
    # the PBR extension's coat and sheen (Pc, Pcr, Ps: as Blender's importer maps them to its coat and sheen weights)
    if s.get("pc", 0.0) > 0.0:
        kw["clearcoat"] = Clearcoat(float(np.clip(s["pc"], 0.0, 1.0)), float(np.clip(s.get("pcr", 0.0), 0.0, 1.0)))
    if s.get("ps", 0.0) > 0.0:
        w = float(np.clip(s["ps"], 0.0, 1.0))
        kw["sheen"] = Sheen((w, w, w), SHEEN_ROUGHNESS)
    illum = int(s["illum"]) if "illum" in s else None
    metal_tint = None  # a classic material whose tinted Ks makes it a metal: its base colour
    if blender:  # Blender wrote its principled "Specular" level into Ks
        if "ks" in s:
            kw["specular"] = float(np.clip(np.mean(s["ks"]), 0.0, 1.0))
        elif "specular" in maps:
            kw["specular"] = 1.0
    elif classic:
        if "ks" in s:
            ks = np.clip(np.asarray(s["ks"], dtype=np.float64), 0.0, 1.0)
            if phong_is_metal(ks) and "metallic" not in maps:
                metal_tint = tuple(float(x) for x in ks)
                kw["metallic"] = 1.0
            else:
                kw["specular"] = phong_specular_level(ks)
        elif "specular" in maps:
            kw["specular"] = 1.0  # the map alone is the level
    if classic and "ao" in p.maps and p.maps["ao"][0] == 1:
        maps.pop("ao")  # map_Ka: an ambient colour map, not occlusion (module docstring)
    if classic:
        if illum == 0:
            kw["unlit"] = True
        elif illum == 1:
            kw["specular"] = 0.0
        elif illum == 10:
            warn(f"{p.where}: illum 10 (shadow matte) of material {p.name!r} is not supported; drawn as illum 2")

    images: dict = {}
    files: dict = {}
    for slot in ("base_color", "normal", "emissive", "metallic", "roughness", "ao", "specular"):
        if slot in maps:
            opts, name, where = maps[slot]
            img, found = _load(name, where, mtl_dir, model_dir, cache, slot, p.name, read_files)
            if img is not None:
                images[slot], files[slot] = img, found

    textures: dict = {}
    channels: dict = {}
    for slot in ("metallic", "roughness", "ao"):
        if slot in images:
            channels[slot] = _imfchan(maps[slot][0], images[slot], maps[slot][2])
    scalar_files = {k: str(files[k]) for k in ("ao", "roughness", "metallic") if k in files}
    packed = None
    if len(scalar_files) == 3 and len(set(scalar_files.values())) == 1 and images["ao"].shape[2] >= 3 \
            and all(channels[k] is None for k in scalar_files):
        packed = {"ao": 0, "roughness": 1, "metallic": 2}  # ARM: the renderer samples one texture
        for slot, ch in packed.items():
            textures[slot] = TextureRef(scalar_files[slot], images[slot], ch, dict(maps[slot][0]))
    elif "metallic" in files and "roughness" in files and scalar_files["metallic"] == scalar_files["roughness"] \
            and images["metallic"].shape[2] >= 3 and not is_grayscale(images["metallic"]):
        # glTF metallicRoughness packing (G = roughness, B = metallic), unless -imfchan says otherwise
        if channels["metallic"] is None:
            channels["metallic"] = 2
        if channels["roughness"] is None:
            channels["roughness"] = 1
    for slot in ("metallic", "roughness", "ao"):
        if slot in images and slot not in textures:
            img, ch, name = images[slot], channels.get(slot), str(files[slot])
            if ch not in (None, 0):
                img, name = _channel(img, ch), f"{name}#channel{ch}"  # the renderer reads R
            textures[slot] = TextureRef(name, img, 0, dict(maps[slot][0]))
    rough = textures.get("roughness")
    if classic and not blender and rough is not None and rough.channel == 0:
        # map_Ns scales the Blinn-Phong exponent texel by texel; each texel becomes its roughness
        ns = float(s.get("ns", 1000.0))
        r = phong_roughness(ns * rough.image[:, :, 0].astype(np.float64) / 255.0)
        textures["roughness"] = TextureRef(f"{rough.name}#ns-to-roughness(Ns={ns:g})",
                                           np.clip(np.rint(r * 255.0), 0, 255).astype(np.uint8)[:, :, None], 0, dict(rough.options))
    if "specular" in images:
        opts, _, where = maps["specular"]
        img = images["specular"]
        ch = _imfchan(opts, img, where)
        if ch is None:
            ch = -1 if img.shape[2] >= 3 else 0  # a colour specular map: its luminance is the level
        textures["specular"] = TextureRef(f"{files['specular']}#specular(ch={ch})", _channel(img, ch), 0, dict(opts))

    if "base_color" in images:
        textures["base_color"] = TextureRef(str(files["base_color"]), images["base_color"], 0, dict(maps["base_color"][0]))
    if "emissive" in images:
        textures["emissive"] = TextureRef(str(files["emissive"]), images["emissive"], 0, dict(maps["emissive"][0]))
    if "normal" in images and p.maps["normal"][0] == 1 and not is_grayscale(images["normal"]) \
            and not looks_like_normal_map(images["normal"]):
        # a colour picture in map_Bump: neither heights nor tangent-space normals
        opts, name, where = maps.pop("normal")
        if "base_color" not in textures:
            warn(f"{where}: bump map {name!r} of material {p.name!r} is a colour image, neither a height map nor a "
                 f"normal map; used as the base colour (the material has no map_Kd)")
            textures["base_color"] = TextureRef(str(files["normal"]), images.pop("normal"), 0, dict(opts))
            maps["base_color"] = (opts, name, where)
        else:
            warn(f"{where}: bump map {name!r} of material {p.name!r} is a colour image, neither a height map nor a "
                 f"normal map; ignored")
            images.pop("normal")
    if "normal" in images:
        opts, _, where = maps["normal"]
        img, name = images["normal"], str(files["normal"])
        strength = float(opts["bm"][0]) if opts.get("bm") else 1.0
        ref_opts = dict(opts)
        if is_grayscale(img):
            ch = _imfchan(opts, img, where)
            height = img if ch is None else _channel(img, ch)
            img = height_to_normal(height, strength)
            name = f"{name}#height-to-normal(bm={strength:g},ch={ch})"  # not the file's own pixels: its own cache key
            ref_opts["converted_from_height"] = True
        else:
            kw["normal_scale"] = strength
            if normal_map_encoding(img) == "srgb":
                # saved gamma-encoded: each channel back through the sRGB curve to the v = n / 2 + 1/2 it held
                img = np.ascontiguousarray(np.concatenate([SRGB_DECODE_8BIT[img[:, :, :3]], img[:, :, 3:]], axis=2))
                name = f"{name}#srgb-decoded"  # not the file's own pixels: its own cache key
                ref_opts["decoded_from_srgb"] = True
        textures["normal"] = TextureRef(name, img, 0, ref_opts)

    kw["base_color"] = (1.0, 1.0, 1.0, 1.0) if "base_color" in textures else (*(float(np.clip(c, 0.0, 1.0)) for c in kd), 1.0)
    if metal_tint is not None:
        kw["base_color"] = (*metal_tint, 1.0)  # a metal's F0, times map_Kd when there is one
    if "emissive" in textures and (ke is None or max(ke) <= 0.0):
        kw["emissive"] = (1.0, 1.0, 1.0)  # a map alone (or with Blender's black Ke) means "the map is the emission"
    if "metallic" in textures and "pm" not in s:
        kw["metallic"] = 1.0
    if "roughness" in textures and "pr" not in s:
        kw["roughness"] = 1.0

    for slot in ("base_color", "normal", "emissive", "metallic", "roughness", "ao"):
        if slot in textures and (maps[slot][0].get("s") or maps[slot][0].get("o")):
            kw["uv_scale"], kw["uv_offset"] = _uv_transform(maps[slot][0])
            break

    alpha_mode = "opaque"
    if "alpha" in maps:
        opts, name, where = maps["alpha"]
        img, found = _load(name, where, mtl_dir, model_dir, cache, "alpha (map_d)", p.name, read_files)
        if img is not None:
            ch = _imfchan(opts, img, where)
            if ch is None:
                ch = 3 if img.shape[2] == 4 else (1 if img.shape[2] == 2 else 0)
            a = _channel(img, ch)[:, :, 0]
            base = textures.get("base_color")
            base_img = base.image if base is not None else np.full(img.shape[:2] + (4,), 255, np.uint8)
            base_name = base.name if base is not None else "white"
            textures["base_color"] = TextureRef(f"{base_name}+alpha({found}#{ch})", _with_alpha(base_img, a), 0,
                                                dict(base.options) if base is not None else {})
            alpha_mode = "mask"
    # A map_Kd's own alpha is not opacity: only map_d (above) or d / Tr below 1 (here) say that a surface lets light
    # through, as in three.js's MTLLoader (transparent only for map_d or d < 1) and Blender's importer (the alpha
    # socket linked only for map_d). Old packs store junk (or a specular mask) in the colour map's alpha.
    if alpha_mode == "opaque" and kw["opacity"] < 0.999:
        alpha_mode = "blend"
    kw["alpha_mode"] = alpha_mode
    kw["textures"] = textures
    return Material(**kw)


DIELECTRIC_F0_MAX = 0.08  # F0 at specular level 1 (F0 = 0.08 x level)
REC709 = np.array([0.2126, 0.7152, 0.0722])


def phong_specular_level(ks) -> float:
    """Material.specular of a grey Phong Ks read as the lobe's F0: min(lum(Ks) / 0.08, 1) (module docstring)."""
    f0 = float(np.dot(np.clip(np.asarray(ks, dtype=np.float64).reshape(3), 0.0, 1.0), REC709))
    return float(min(f0 / DIELECTRIC_F0_MAX, 1.0))


def phong_is_metal(ks) -> bool:
    """A tinted specular colour, the Phong recipe for metals: (max - min) / max >= 0.2 and max >= 0.2."""
    k = np.clip(np.asarray(ks, dtype=np.float64).reshape(3), 0.0, 1.0)
    hi = float(k.max())
    return hi >= 0.2 and (hi - float(k.min())) / hi >= 0.2


def phong_roughness(ns):
    """Perceptual roughness for a Blinn-Phong exponent: alpha = sqrt(2 / (Ns + 2)) (Walter et al. 2007), roughness = sqrt(alpha)."""
    n = np.maximum(np.asarray(ns, dtype=np.float64), 0.0)
    r = np.power(2.0 / (n + 2.0), 0.25)
    return float(r) if r.ndim == 0 else r


def _srgb_to_linear(v: np.ndarray) -> np.ndarray:
    """The sRGB transfer function's inverse (IEC 61966-2-1), on values in [0, 1]."""
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


SRGB_DECODE_8BIT = np.clip(np.rint(_srgb_to_linear(np.arange(256) / 255.0) * 255.0), 0, 255).astype(np.uint8)


def _normal_like(v: np.ndarray) -> bool:
    """Mean texel (values in [0, 1]) of a tangent-space normal map: near (0.5, 0.5, 1), R and G within 0.2 of 0.5, B >= 0.7."""
    m = v.mean(axis=0)
    return bool(abs(m[0] - 0.5) <= 0.2 and abs(m[1] - 0.5) <= 0.2 and m[2] >= 0.7)


def normal_map_encoding(img: np.ndarray) -> str | None:
    """How an RGB image holds tangent-space normals: ``"linear"`` (v = n / 2 + 1/2, the usual), ``"srgb"`` (those
    values saved gamma-encoded, as older OBJ packs have them: mean colour near (0.75, 0.75, 0.97)), or None (a
    colour picture, not a normal map).

    Each reading is tried on the decoded texels: the mean must be near (0.5, 0.5, 1) (R and G within 0.2 of 0.5,
    B at least 0.7). Where both readings pass, the one whose texels decode to unit vectors (the median of
    ||2 v - 1| - 1|) wins.
    """
    if img.ndim != 3 or img.shape[2] < 3:
        return None
    raw = img[:, :, :3].reshape(-1, 3)
    step = max(1, len(raw) // 65536)  # a sample of at most 64 k texels decides
    raw = raw[::step]
    readings = {"linear": raw.astype(np.float64) / 255.0, "srgb": SRGB_DECODE_8BIT[raw].astype(np.float64) / 255.0}
    ok = {k: v for k, v in readings.items() if _normal_like(v)}
    if len(ok) < 2:
        return next(iter(ok), None)
    unit = {k: float(np.median(np.abs(np.linalg.norm(2.0 * v - 1.0, axis=1) - 1.0))) for k, v in ok.items()}
    return min(unit, key=unit.get)


def looks_like_normal_map(img: np.ndarray) -> bool:
    """Whether an image holds tangent-space normals, plainly or gamma-encoded (:func:`normal_map_encoding`)."""
    return normal_map_encoding(img) is not None


def _with_alpha(base: np.ndarray, a: np.ndarray) -> np.ndarray:
    """RGBA: the base colour's RGB with ``a`` (H',W') as alpha, resized nearest-neighbour to the base's size."""
    rgb = base[:, :, :3] if base.shape[2] >= 3 else np.repeat(base[:, :, :1], 3, axis=2)
    if a.shape != rgb.shape[:2]:
        ys = (np.arange(rgb.shape[0]) * a.shape[0]) // rgb.shape[0]
        xs = (np.arange(rgb.shape[1]) * a.shape[1]) // rgb.shape[1]
        a = a[ys][:, xs]
    return np.ascontiguousarray(np.concatenate([rgb, a[:, :, None]], axis=2))
