"""Wavefront MTL parsing: Assimp-style keys (the original's) and the PBR extension.

Texture slots::

    base_color  map_Kd
    normal      norm, map_Kn, map_Bump / bump  (map_Bump usually holds a
                tangent-space normal map, as Blender exports it; a grey image
                there is a height map and is converted to normals)
    emissive    map_Ke
    metallic    map_Pm, or map_Ks when no map_Pm is given (the original's)
    roughness   map_Pr, or map_Ns
    ao          map_Ka or map_ao
    alpha       map_d (baked into the base-colour alpha: a cut-out)
    scalars     Kd, Ke, Pr, Pm, d (Tr = 1 - d), Ns (roughness when no Pr)

Texture lines may carry options (``-bm 1.0``, ``-s 2 2``, ``-o 0 0``, ...),
which are parsed, never taken as file names. File names may contain spaces
and backslashes. Paths resolve relative to the MTL file; a path that does not
exist there (``C:\\Users\\me\\tex.png`` from another machine) falls back to
its file name next to the MTL or the model, as Blender and Assimp do.
"""

from __future__ import annotations

import re
from pathlib import Path, PureWindowsPath

import numpy as np

from .images import AssetError, load_ldr, warn
from .material import Material, TextureRef, height_to_normal, is_grayscale

# option -> number of numeric arguments (max); "-o/-s/-t" take 1 to 3 numbers
_OPTIONS = {
    "-bm": 1, "-blendu": 1, "-blendv": 1, "-boost": 1, "-cc": 1, "-clamp": 1,
    "-imfchan": 1, "-mm": 2, "-o": 3, "-s": 3, "-t": 3, "-texres": 1, "-type": 1,
}
_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")

_MAP_KEYS = {
    "map_kd": "base_color",
    "norm": "normal", "map_kn": "normal", "map_bump": "normal", "bump": "normal",
    "map_ke": "emissive",
    "map_pm": "metallic", "map_ks": "metallic_ks",
    "map_pr": "roughness", "map_ns": "roughness_ns",
    "map_ka": "ao", "map_ao": "ao",
    "map_d": "alpha",
}


def parse_map_line(args: str):
    """Split a ``map_*`` line's arguments into (options, file name)."""
    tokens = args.split()
    opts: dict = {}
    i = 0
    while i < len(tokens) and tokens[i].startswith("-") and tokens[i].lower() in _OPTIONS:
        key = tokens[i].lower()
        i += 1
        vals = []
        limit = _OPTIONS[key]
        while i < len(tokens) and len(vals) < limit:
            t = tokens[i]
            if key in ("-clamp", "-blendu", "-blendv") and t.lower() in ("on", "off"):
                vals.append(t.lower())
                i += 1
                break
            if key in ("-imfchan", "-type") and not _NUMBER.match(t):
                vals.append(t)
                i += 1
                break
            if not _NUMBER.match(t):
                break
            vals.append(float(t))
            i += 1
        opts[key[1:]] = vals
    name = " ".join(tokens[i:]).strip().strip('"')
    return opts, name


def resolve_texture_path(name: str, mtl_dir: Path, model_dir: Path) -> Path | None:
    """Find a texture the way Blender and Assimp do; ``None`` when it is nowhere."""
    if not name:
        return None
    unix = name.replace("\\", "/")
    candidates = []
    p = Path(unix)
    candidates.append(p if p.is_absolute() else mtl_dir / p)
    if not p.is_absolute():
        candidates.append(model_dir / p)
    base = PureWindowsPath(name).name if "\\" in name else p.name
    for d in (mtl_dir, model_dir, mtl_dir / "textures", model_dir / "textures"):
        candidates.append(d / base)
    for c in candidates:
        if c.is_file():
            return c
    # case-insensitive match (exports made on Windows or macOS)
    low = base.lower()
    for d in (mtl_dir, model_dir):
        if d.is_dir():
            for f in d.iterdir():
                if f.name.lower() == low and f.is_file():
                    return f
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


class _Pending:
    def __init__(self, name, where):
        self.name = name
        self.where = where
        self.scalars: dict = {}
        self.maps: dict = {}  # slot -> (options, name, where)


def parse_mtl(path, model_dir: Path | None = None, image_cache: dict | None = None) -> dict:
    """``{material name: Material}`` from an MTL file, textures loaded."""
    path = Path(path)
    model_dir = Path(model_dir) if model_dir else path.parent
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise AssetError(f"{path}: cannot read material library ({exc.strerror})") from None
    pending: list[_Pending] = []
    cur = None
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip() if not raw.lstrip().lower().startswith(("map_", "norm", "bump")) else raw.strip()
        if not line or line.startswith("#"):
            continue
        key, _, args = line.partition(" ")
        key_l = key.lower()
        args = args.strip()
        where = f"{path}:{lineno}"
        if key_l == "newmtl":
            cur = _Pending(args or f"material_{len(pending)}", where)
            pending.append(cur)
            continue
        if cur is None:
            continue  # keys before the first newmtl are ignored, as other readers do
        if key_l in ("kd", "ke", "ka", "ks"):
            cur.scalars[key_l] = _floats(args, 3, where)
        elif key_l in ("pr", "pm", "d", "tr", "ns", "ni", "illum", "pc", "pcr", "aniso", "anisor", "ps"):
            cur.scalars[key_l] = _floats(args, 1, where)[0]
        elif key_l in _MAP_KEYS:
            opts, name = parse_map_line(args)
            if not name:
                raise AssetError(f"{where}: {key} has no file name")
            cur.maps[_MAP_KEYS[key_l]] = (opts, name, where)
        # other keys (Tf, sharpness, refl, ...) have no meaning here
    cache = image_cache if image_cache is not None else {}
    return {p.name: _build(p, path.parent, model_dir, cache) for p in pending}


def _load(name, where, mtl_dir, model_dir, cache, slot, material):
    found = resolve_texture_path(name, mtl_dir, model_dir)
    if found is None:
        warn(f"{where}: {slot} texture {name!r} of material {material!r} not found; using a neutral default")
        return None, None
    key = str(found.resolve())
    if key not in cache:
        try:
            cache[key] = load_ldr(found)
        except AssetError as exc:
            warn(f"{where}: {slot} texture of material {material!r}: {exc}; using a neutral default")
            cache[key] = None
    return cache[key], found


def _build(p: _Pending, mtl_dir: Path, model_dir: Path, cache: dict) -> Material:
    s = p.scalars
    maps = dict(p.maps)
    if "metallic" not in maps and "metallic_ks" in maps:
        maps["metallic"] = maps["metallic_ks"]
    if "roughness" not in maps and "roughness_ns" in maps:
        maps["roughness"] = maps["roughness_ns"]
    maps.pop("metallic_ks", None)
    maps.pop("roughness_ns", None)

    kw: dict = {"name": p.name, "source": p.where}
    kd = s.get("kd", [0.8, 0.8, 0.8])
    opacity = s.get("d", 1.0 - s["tr"] if "tr" in s else 1.0)
    kw["base_color"] = (kd[0], kd[1], kd[2], 1.0)
    kw["opacity"] = float(np.clip(opacity, 0.0, 1.0))
    ke = s.get("ke")
    if ke is not None:
        kw["emissive"] = tuple(max(0.0, v) for v in ke)
    if "pr" in s:
        kw["roughness"] = s["pr"]
    elif "ns" in s:
        # Blender writes Ns = (1 - roughness)^2 * 1000
        kw["roughness"] = 1.0 - float(np.sqrt(np.clip(s["ns"], 0.0, 1000.0) / 1000.0))
    if "pm" in s:
        kw["metallic"] = s["pm"]

    textures: dict = {}
    files: dict = {}
    for slot in ("base_color", "normal", "emissive", "metallic", "roughness", "ao"):
        if slot not in maps:
            continue
        opts, name, where = maps[slot]
        img, found = _load(name, where, mtl_dir, model_dir, cache, slot, p.name)
        if img is None:
            continue
        files[slot] = found
        ref_opts = dict(opts)
        if slot == "normal":
            strength = float(opts.get("bm", [1.0])[0]) if opts.get("bm") else 1.0
            if is_grayscale(img):
                img = height_to_normal(img, strength)
                ref_opts["converted_from_height"] = True
            else:
                kw["normal_scale"] = strength
        textures[slot] = TextureRef(str(found), img, 0, ref_opts)
        if slot in ("base_color",) and (opts.get("s") or opts.get("o")):
            sc = opts.get("s") or [1.0]
            of = opts.get("o") or [0.0]
            kw["uv_scale"] = (sc[0], sc[1] if len(sc) > 1 else sc[0])
            kw["uv_offset"] = (of[0], of[1] if len(of) > 1 else 0.0)
    # packed ARM: the same file in metallic, roughness and AO slots
    arm = [files.get(k) for k in ("ao", "roughness", "metallic")]
    if all(arm) and len({str(f) for f in arm}) == 1 and textures["ao"].image.shape[2] >= 3:
        for ch, slot in enumerate(("ao", "roughness", "metallic")):
            textures[slot].channel = ch
    if "emissive" in textures and ke is None:
        kw["emissive"] = (1.0, 1.0, 1.0)  # a map alone means "the map is the emission"
    if "metallic" in textures and "pm" not in s:
        kw["metallic"] = 1.0
    if "roughness" in textures and "pr" not in s:
        kw["roughness"] = 1.0
    alpha_mode = "opaque"
    if "alpha" in maps:
        opts, name, where = maps["alpha"]
        img, _ = _load(name, where, mtl_dir, model_dir, cache, "alpha (map_d)", p.name)
        if img is not None:
            base = textures.get("base_color")
            base_img = base.image if base is not None else np.full(img.shape[:2] + (4,), 255, np.uint8)
            textures["base_color"] = TextureRef(base.name if base else name, _with_alpha(base_img, img), 0, base.options if base else {})
            alpha_mode = "mask"
    base = textures.get("base_color")
    if alpha_mode == "opaque" and base is not None and base.image.shape[2] in (2, 4) and int(base.image[:, :, -1].min()) < 250:
        alpha_mode = "mask"
    if alpha_mode == "opaque" and kw["opacity"] < 0.999:
        alpha_mode = "dither"
    kw["alpha_mode"] = alpha_mode
    kw["textures"] = textures
    return Material(**kw)


def _with_alpha(base: np.ndarray, alpha_img: np.ndarray) -> np.ndarray:
    rgba = base if base.shape[2] == 4 else np.concatenate([base[:, :, :3] if base.shape[2] >= 3 else np.repeat(base[:, :, :1], 3, 2), np.full(base.shape[:2] + (1,), 255, np.uint8)], axis=2)
    a = alpha_img[:, :, 0] if alpha_img.shape[2] < 4 else alpha_img[:, :, 3]
    if a.shape != rgba.shape[:2]:  # nearest-neighbour resize to the base colour's size
        ys = (np.arange(rgba.shape[0]) * a.shape[0]) // rgba.shape[0]
        xs = (np.arange(rgba.shape[1]) * a.shape[1]) // rgba.shape[1]
        a = a[ys][:, xs]
    out = rgba.copy()
    out[:, :, 3] = a
    return out
