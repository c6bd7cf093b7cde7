"""Seeded fuzz cases: malformed scene files, OBJ/MTL/OFF/PLY/STL text and glTF, images, CLI argument lists and API calls.

A case is made from ``(seed, index)`` alone, so ``--seed S --case K`` (or ``WGPU_CARS_FUZZ_SEED`` and
``WGPU_CARS_FUZZ_CASE``) rebuilds it exactly. Each case writes its input files into a folder of its own, runs
one action (load a file, call the API, or run ``wgpu-cars`` through ``cli.main(argv)``, a few as real
subprocesses) and checks the outcome:

* a clear error: a ``WgpuCarsError`` whose message is one line and names one of the case's files (API
  calls: one line); for the command line, exit status 2 and exactly one ``error:`` line on stderr;
* or a correct result: a scene whose transforms and meshes are finite, an image of the right shape and
  dtype with finite values, output files that decode to what was asked;
* never: another exception, a ``Traceback`` on stderr, a numpy ``RuntimeWarning`` (overflow, invalid
  value), a ``ResourceWarning`` (a file left open), a case running past its timeout, or a change to any file
  of the case folder other than the outputs it declared (the folder is hashed before and after).

Kinds (the bug classes each one hunts) are listed in ``KINDS``. Rendering is kept cheap: 16x16 to 40x30
pixels with small IBL, shadow and environment sizes; scenes beyond 2,000 instances or 200,000 triangles are
loaded and checked but not rendered, so a run stays bounded. The IBL disk cache is a temporary folder.
"""

from __future__ import annotations

import base64
import contextlib
import hashlib
import io
import json
import math
import os
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import traceback
import warnings
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import OpenEXR
from PIL import Image

from wgpu_cars.app import cli
from wgpu_cars.errors import WgpuCarsError
from wgpu_cars.renderer import Renderer, debug_view_names
from wgpu_cars.scene import Camera, Light, Material, Scene, load_model, load_scene
from wgpu_cars.scene import hdr as hdr_format
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.builtin import default_environment, default_lights, scene_for_model
from wgpu_cars.scene.environment import Environment
from wgpu_cars.scene.hdr import read_hdr
from wgpu_cars.scene.images import load_hdr_image, load_ldr
from wgpu_cars.scene.mesh import MeshData
from wgpu_cars.scene.model import Model
from wgpu_cars.settings import RenderSettings

NAN, INF = float("nan"), float("inf")
CHEAP = {"ibl.prefilter_size": 8, "ibl.irradiance_size": 4, "ibl.lut_size": 8, "ibl.prefilter_samples": 8, "ibl.irradiance_samples": 16,
         "ibl.lut_samples": 16, "environment.cube_size": 16, "shadows.map_size": 128, "shadows.cube_size": 32, "shadows.spot_size": 32}
CHEAP_SET = [a for k, v in CHEAP.items() for a in ("--set", f"{k}={v}")]
# settings whose large values cost seconds: fuzzed with small valid values (and any invalid ones)
EXPENSIVE = {"ibl.prefilter_size": (8, 16), "ibl.irradiance_size": (4, 8), "ibl.lut_size": (8, 16), "ibl.prefilter_samples": (8, 16),
             "ibl.irradiance_samples": (16, 32), "ibl.lut_samples": (16, 32), "environment.cube_size": (16, 32),
             "shadows.map_size": (128, 256), "shadows.cube_size": (32, 64), "shadows.spot_size": (32, 64),
             "render_scale": (0.25, 0.5, 1.0, 2.0),
             "ssao.samples": (4, 8), "bloom.iterations": (1, 2), "textures.anisotropy": (1, 2), "preset": ("none", "low")}
RENDER_MAX_INSTANCES = 2000
RENDER_MAX_TRIANGLES = 200_000

HOSTILE_FLOATS = [0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e-300, 1e-40, 1e-9, 1e300, 1e308, 1.7976931348623157e308, 1e15, 1e16, -1e16, 1e30,
                  1e40, NAN, INF, -INF, 3.5, -7.25, 89.0, 90.0, 179.0, 180.0, 360.0]
HOSTILE_INTS = [0, -1, 1, 2, 3, 7, 8, 16, 255, 256, 65535, 2**31 - 1, 2**31, 2**32, 2**53 + 1, 2**63 - 1, 10**22]
HOSTILE_STRINGS = ["", " ", "a", "none", "true", "NaN", "1e400", "../../etc/passwd", "\u00e9t\u00e9", "x" * 300, "\u0000", "pbr", "mips",
                   "procedural", "back", "C:\\Users\\me\\t.png", "sphere", "cube"]
OBJ_TOKENS = ["nan", "inf", "-inf", "1e308", "1e400", "-1e308", "-0", "0", "-1", "-99", "10000000000000000000000", "1.5", "", "1/2/3/4",
              "//", "1//", "/1", "a", "\u00e9", "1e-400", "+1", "0x10", "1_000", "1//1", "2/2", "3/3/3", "-2147483649", "4294967296",
              "9" * 40, ".", "-.", "1e", "e5"]
LDR_EXT = [".png", ".jpg", ".bmp", ".tga", ".gif", ".tif", ".webp"]
MODES = ["L", "LA", "P", "PA", "RGB", "RGBA", "CMYK", "I;16", "1", "I", "F", "YCbCr"]


class CaseTimeout(Exception):
    pass


@dataclass
class Case:
    seed: int
    index: int
    kind: str
    files: dict = field(default_factory=dict)  # relative name -> bytes
    action: object = None  # callable(folder) -> list of problems
    outputs: list = field(default_factory=list)  # relative names the action may create or replace
    inputs: list = field(default_factory=list)  # relative names the action reads: never replaced, even when named as outputs
    summary: str = ""
    subprocess: bool = False


@dataclass
class Result:
    case: Case
    problems: list
    seconds: float
    outcome: str  # "error" | "ok" | "rendered" | "fail"
    detail: str = ""  # the error message, for a look at what users would read


# -- small writers -------------------------------------------------------------------------------------

def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return json.dumps(str(v))


def _toml_key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() and k.isascii() and k else json.dumps(k)


def to_toml(doc: dict) -> str:
    """A TOML document: scalars first, then [tables] and [[arrays of tables]] (one level of nesting each)."""
    lines, tables = [], []
    for k, v in doc.items():
        if isinstance(v, dict):
            tables.append((k, v, False))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            tables.append((k, v, True))
        else:
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    for k, v, many in tables:
        for t in (v if many else [v]):
            lines.append(f"\n[[{_toml_key(k)}]]" if many else f"\n[{_toml_key(k)}]")
            subs = []
            for kk, vv in t.items():
                if isinstance(vv, dict) and many:
                    subs.append((kk, vv))
                else:
                    lines.append(f"{_toml_key(kk)} = {_toml_value(vv)}")
            for kk, vv in subs:
                lines.append(f"[{_toml_key(k)}.{_toml_key(kk)}]")
                lines.extend(f"{_toml_key(a)} = {_toml_value(b)}" for a, b in vv.items())
    return "\n".join(lines) + "\n"


def png_bytes(img: np.ndarray, ext: str = ".png", mode: str | None = None) -> bytes:
    buf = io.BytesIO()
    im = Image.fromarray(img) if mode is None else Image.fromarray(img).convert(mode)
    fmt = {".png": "PNG", ".jpg": "JPEG", ".bmp": "BMP", ".tga": "TGA", ".gif": "GIF", ".tif": "TIFF", ".webp": "WEBP"}[ext]
    im.save(buf, format=fmt)
    return buf.getvalue()


def png16_bytes(a: np.ndarray) -> bytes:
    a = np.asarray(a, dtype=">u2")
    h, w = a.shape[:2]
    c = 1 if a.ndim == 2 else a.shape[2]
    raw = b"".join(b"\x00" + a[y].tobytes() for y in range(h))

    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", w, h, 16, {1: 0, 2: 4, 3: 2, 4: 6}[c], 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def exr_bytes(rng) -> bytes:
    """A small OpenEXR file (float or half; RGB, RGBA or Y; sometimes NaN/Inf/huge values), through the bindings."""
    h, w = int(rng.integers(1, 12)), int(rng.integers(1, 24))
    a = np.abs(rng.normal(1, 3, (h, w, 4))).astype(pick(rng, [np.float32, np.float16]))
    if rng.random() < 0.3:
        a.reshape(-1)[int(rng.integers(0, a.size))] = pick(rng, [np.nan, np.inf, -np.inf, 6e4, -1.0])
    layout = pick(rng, ["RGB", "RGBA", "Y"])
    chans = {"RGB": a[..., :3]} if layout == "RGB" else ({"R": a[..., 0], "G": a[..., 1], "B": a[..., 2], "A": a[..., 3]}
                                                         if layout == "RGBA" else {"Y": a[..., 0]})
    chans = {k: np.ascontiguousarray(v) for k, v in chans.items()}
    with tempfile.TemporaryDirectory() as d:
        with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}, chans) as f:
            f.write(str(Path(d) / "x.exr"))
        return (Path(d) / "x.exr").read_bytes()


def hdr_bytes(img: np.ndarray) -> bytes:
    if hasattr(hdr_format, "encode_hdr"):
        return hdr_format.encode_hdr(img)
    with tempfile.TemporaryDirectory() as d:  # older wgpu-cars (to run these cases against it): only write_hdr
        return hdr_format.write_hdr(Path(d) / "x.hdr", img).read_bytes()


def corrupt(rng, data: bytes) -> bytes:
    """Truncate, flip, zero, insert or replace bytes."""
    if not data:
        return bytes(rng.integers(0, 256, int(rng.integers(1, 64)), dtype=np.uint8))
    how = rng.integers(0, 6)
    n = len(data)
    if how == 0:
        return data[: int(rng.integers(0, n))]
    if how == 1:
        b = bytearray(data)
        for _ in range(int(rng.integers(1, 8))):
            b[int(rng.integers(0, n))] ^= 1 << int(rng.integers(0, 8))
        return bytes(b)
    if how == 2:
        return b""
    if how == 3:
        i = int(rng.integers(0, n))
        return data[:i] + bytes(rng.integers(0, 256, int(rng.integers(1, 40)), dtype=np.uint8)) + data[i:]
    if how == 4:
        return bytes(rng.integers(0, 256, n, dtype=np.uint8))
    i = int(rng.integers(0, n))
    return data[:i] + b"\x00" * int(rng.integers(1, 30)) + data[i + 30:]


# -- random values -------------------------------------------------------------------------------------

def pick(rng, seq):
    return seq[int(rng.integers(0, len(seq)))]


def hostile_scalar(rng):
    r = rng.random()
    if r < 0.45:
        return pick(rng, HOSTILE_FLOATS)
    if r < 0.75:
        return pick(rng, HOSTILE_INTS)
    if r < 0.85:
        return bool(rng.integers(0, 2))
    return pick(rng, HOSTILE_STRINGS)


def hostile_value(rng):
    r = rng.random()
    if r < 0.55:
        return hostile_scalar(rng)
    if r < 0.85:
        return [hostile_scalar(rng) if rng.random() < 0.4 else float(rng.normal()) for _ in range(int(rng.integers(0, 6)))]
    if r < 0.95:
        return {pick(rng, ["x", "count", "type", "path", "a b"]): hostile_scalar(rng)}
    return [[1, 2, 3], {"a": 1}] if rng.random() < 0.5 else []


def vec(rng, n=3, scale=3.0):
    return [round(float(x), 3) for x in rng.normal(0, scale, n)]


# -- scene files -----------------------------------------------------------------------------------------

BUILTINS = ["cube", "sphere", "plane", "cone", "cylinder", "torus", "capsule", "traffic_cone", "lamp_post"]


def _light(rng):
    kind = pick(rng, ["directional", "point", "spot"])
    t = {"type": kind, "color": [round(float(x), 2) for x in rng.random(3)], "intensity": round(float(rng.uniform(0, 20)), 2)}
    if kind != "directional":
        t["position"] = vec(rng)
        t["range"] = round(float(rng.uniform(0.5, 20)), 2)
    if kind != "point":
        t["direction"] = vec(rng)
    if kind == "spot":
        t["inner_angle"], t["outer_angle"] = 10, 25
    if rng.random() < 0.3:
        t["cast_shadows"] = True
    return t


def _model(rng, files: dict, i: int):
    t: dict = {}
    if rng.random() < 0.7:
        name = pick(rng, BUILTINS)
        t["builtin"] = name
        if name in ("sphere", "cone", "cylinder", "torus", "capsule", "traffic_cone") and rng.random() < 0.3:
            t["segments"] = int(rng.integers(3, 40))
        if name not in ("traffic_cone", "lamp_post") and rng.random() < 0.4:
            t["material"] = {"base_color": [round(float(x), 2) for x in rng.random(3)], "roughness": round(float(rng.random()), 2),
                             "emissive": [0, 0, round(float(rng.random() * 3), 2)]}
    else:
        obj = f"m{i}.obj"
        text, extra = obj_text(rng, valid=rng.random() < 0.7, mtl=f"m{i}.mtl")
        files[obj] = text.encode("utf-8")
        files.update(extra)
        t["path"] = obj if rng.random() < 0.95 else "missing.obj"
    if rng.random() < 0.5:
        t["position"] = vec(rng)
    if rng.random() < 0.3:
        t["rotation"] = [float(x) for x in rng.integers(0, 360, 3)]
    if rng.random() < 0.3:
        t["scale"] = round(float(rng.uniform(0.2, 2)), 2)
    form = rng.random()
    if form < 0.15:
        t["instances"] = [vec(rng) for _ in range(int(rng.integers(1, 6)))]
    elif form < 0.3:
        t["scatter"] = {"count": int(rng.integers(1, 200)), "size": [20, 0, 20], "seed": int(rng.integers(0, 9))}
    elif form < 0.4:
        t["grid"] = {"count": [int(rng.integers(1, 12)), int(rng.integers(1, 12))], "spacing": round(float(rng.uniform(0.5, 3)), 2)}
    return t


def scene_doc(rng, files: dict) -> dict:
    doc: dict = {}
    if rng.random() < 0.3:
        doc["name"] = pick(rng, ["fuzz", "showroom", "\u00e9"])
    if rng.random() < 0.3:
        doc["ambient"] = [0.05, 0.05, 0.05]
    r = rng.random()
    if r < 0.25:
        doc["environment"] = False
    elif r < 0.45:
        doc["environment"] = {"sky": "procedural", "width": int(pick(rng, [16, 32, 64]))}
    elif r < 0.6:
        files["sky.hdr"] = hdr_bytes(np.abs(rng.normal(0.5, 0.3, (8, 16, 3))).astype(np.float32))
        doc["environment"] = {"hdr": "sky.hdr"}
    elif r < 0.7:
        size = int(pick(rng, [4, 8]))
        for k in range(6):
            files[f"f{k}.png"] = png_bytes(rng.integers(0, 255, (size, size, 3), dtype=np.uint8))
        doc["environment"] = {"cubemap": [f"f{k}.png" for k in range(6)]}
    if rng.random() < 0.5:
        doc["camera"] = {"position": vec(rng, scale=6), "target": [0, 0, 0]}
        if rng.random() < 0.3:
            doc["camera"]["fov"] = float(pick(rng, [30, 45, 60]))
    if rng.random() < 0.6:
        doc["lights"] = [_light(rng) for _ in range(int(rng.integers(0, 4)))]
    doc["models"] = [_model(rng, files, i) for i in range(int(rng.integers(1, 4)))]
    if rng.random() < 0.3:
        doc["settings"] = {"tonemap": {"operator": pick(rng, ["aces", "agx", "reinhard"])}}
    return doc


def _leaves(doc, path=()):
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(doc, list) and doc and all(isinstance(x, dict) for x in doc):
        for i, v in enumerate(doc):
            yield from _leaves(v, path + (i,))
    else:
        yield path


def _set(doc, path, value):
    cur = doc
    for p in path[:-1]:
        cur = cur[p]
    if value is _DELETE:
        del cur[path[-1]]
    else:
        cur[path[-1]] = value


_DELETE = object()


def mutate_doc(rng, doc: dict) -> list:
    """Replace, delete or add keys; returns what was done (for the summary)."""
    done = []
    for _ in range(int(rng.integers(1, 4))):
        leaves = [p for p in _leaves(doc) if p]
        r = rng.random()
        if leaves and r < 0.6:
            p = leaves[int(rng.integers(0, len(leaves)))]
            v = hostile_value(rng)
            _set(doc, p, v)
            done.append(f"{'.'.join(map(str, p))}={v!r}"[:80])
        elif leaves and r < 0.75:
            p = leaves[int(rng.integers(0, len(leaves)))]
            _set(doc, p, _DELETE)
            done.append(f"del {'.'.join(map(str, p))}")
        elif r < 0.85:
            target = doc if rng.random() < 0.5 or not doc.get("models") else doc["models"][0]
            k = pick(rng, ["colour", "scle", "instances", "grid", "scatter", "environment", "camera", "lights", "models", "extra"])
            target[k] = hostile_value(rng)
            done.append(f"+{k}")
        else:
            m = {"builtin": "cube", "grid": {"count": [pick(rng, [10, 100, 1000]), pick(rng, [10, 100, 1000])],
                                             "spacing": pick(rng, [0.0, 1e-300, 1e-9, 1e-3])}}
            doc.setdefault("models", []).append(m) if isinstance(doc.get("models"), list) else None
            done.append("+degenerate grid")
    return done


def mutate_text(rng, text: str) -> tuple[str, str]:
    lines = text.splitlines()
    r = rng.random()
    if r < 0.25 and lines:
        cut = int(rng.integers(0, len(text)))
        return text[:cut], f"truncated at {cut}"
    if r < 0.45 and lines:
        i = int(rng.integers(0, len(lines)))
        lines.insert(i, lines[i])
        return "\n".join(lines), f"line {i + 1} twice"
    if r < 0.6:
        i = int(rng.integers(0, len(text) + 1))
        junk = pick(rng, ["[", "]", "=", "\"", "[[models]]", "\x00", "\ufeff", "\\", "key = ", "{", "[settings]\n", "\u00ff"])
        return text[:i] + junk + text[i:], f"{junk!r} at {i}"
    if r < 0.7:
        return "\ufeff" + text.replace("\n", "\r\n"), "BOM + CRLF"
    return text, ""


# -- OBJ / MTL / OFF / PLY -------------------------------------------------------------------------------

def obj_text(rng, valid: bool, mtl: str | None = None) -> tuple[str, dict]:
    """An OBJ (and maybe its MTL and texture), then, unless ``valid``, mutated tokens and lines."""
    files: dict = {}
    nv = int(rng.integers(3, 12))
    out = []
    if mtl and rng.random() < 0.6:
        out.append(f"mtllib {mtl}")
        files[mtl] = mtl_text(rng, valid or rng.random() < 0.5, files).encode(pick(rng, ["utf-8", "latin-1"]))
    for _ in range(nv):
        out.append("v " + " ".join(f"{x:.4f}" for x in rng.normal(0, 1, 3)))
    has_t = rng.random() < 0.5
    has_n = rng.random() < 0.4
    if has_t:
        out.extend("vt " + " ".join(f"{x:.3f}" for x in rng.random(2)) for _ in range(nv))
    if has_n:
        out.extend("vn " + " ".join(f"{x:.3f}" for x in rng.normal(0, 1, 3)) for _ in range(nv))
    if mtl:
        out.append(f"usemtl {pick(rng, ['paint', 'glass', 'caf' + chr(233), 'missing'])}")
    if rng.random() < 0.3:
        out.append(pick(rng, ["s 1", "s off", "g body", "o car", "l 1 2"]))
    for _ in range(int(rng.integers(1, 8))):
        k = int(rng.integers(3, 6))
        idx = rng.integers(1, nv + 1, k)
        if rng.random() < 0.2:
            idx = idx - nv - 1  # relative indices
        corner = [str(int(i)) + (f"/{int(i)}" if has_t else ("/" if has_n else "")) + (f"/{int(i)}" if has_n else "") for i in idx]
        out.append("f " + " ".join(corner))
    text = "\n".join(out) + "\n"
    if not valid:
        text = mutate_tokens(rng, text)
    return text, files


def mutate_tokens(rng, text: str) -> str:
    lines = text.splitlines()
    for _ in range(int(rng.integers(1, 5))):
        if not lines:
            break
        i = int(rng.integers(0, len(lines)))
        toks = lines[i].split(" ")
        r = rng.random()
        if r < 0.6 and len(toks) > 1:
            j = int(rng.integers(1, len(toks)))
            toks[j] = pick(rng, OBJ_TOKENS)
            lines[i] = " ".join(toks)
        elif r < 0.7:
            del lines[i]
        elif r < 0.8:
            lines.insert(i, pick(rng, ["vx 1 2 3", "f", "v 1", "vt", "vn 0 0", "mtllib", "usemtl", "f 1/1 2 3", "\x00\x01", "f 1 2 3 \\",
                                       "#" + "x" * 100, "s maybe", "v 1 2 3 4 5 6 7"]))
        elif r < 0.9:
            lines[i] = lines[i].replace(" ", "\t")
        else:
            lines[i] = lines[i] + " " + pick(rng, OBJ_TOKENS)
    return "\n".join(lines) + ("\n" if rng.random() < 0.8 else "")


def mtl_text(rng, valid: bool, files: dict) -> str:
    out = []
    for name in ("paint", "glass", "caf\u00e9"):
        out.append(f"newmtl {name}")
        out.append("Kd " + " ".join(f"{x:.2f}" for x in rng.random(3)))
        if rng.random() < 0.4:
            out.append(f"Ke {rng.random():.2f} 0 0")
        if rng.random() < 0.4:
            out.append(f"Ns {rng.uniform(0, 1000):.1f}")
        if rng.random() < 0.3:
            out.append(f"d {rng.random():.2f}")
        if rng.random() < 0.5:
            tex = f"t{len(files)}{pick(rng, ['.png', '.jpg', '.tga'])}"
            files[tex] = image_bytes(rng, tex[-4:], valid=valid or rng.random() < 0.5)
            slot = pick(rng, ["map_Kd", "map_Ke", "map_Bump", "bump", "map_Pr", "map_Pm", "map_d", "map_Ka", "norm"])
            opts = pick(rng, ["", "-bm 0.5 ", "-s 2 2 1 ", "-o 0.5 0 ", "-clamp on ", "-imfchan g ", "-zz 3 "])
            out.append(f"{slot} {opts}{tex if rng.random() < 0.85 else 'nowhere.png'}")
    text = "\n".join(out) + "\n"
    if not valid:
        text = mutate_tokens(rng, text)
    return text


def off_text(rng, valid: bool) -> str:
    nv = int(rng.integers(3, 9))
    nf = int(rng.integers(1, 5))
    lines = ["OFF", f"{nv} {nf} 0"]
    lines += [" ".join(f"{x:.3f}" for x in rng.normal(0, 1, 3)) for _ in range(nv)]
    lines += ["3 " + " ".join(str(int(i)) for i in rng.integers(0, nv, 3)) for _ in range(nf)]
    text = "\n".join(lines) + "\n"
    return text if valid else mutate_tokens(rng, text)


def ply_text(rng, valid: bool) -> str:
    nv = int(rng.integers(3, 9))
    nf = int(rng.integers(1, 5))
    head = ["ply", "format ascii 1.0", f"element vertex {nv}", "property float x", "property float y", "property float z",
            f"element face {nf}", "property list uchar int vertex_indices", "end_header"]
    body = [" ".join(f"{x:.3f}" for x in rng.normal(0, 1, 3)) for _ in range(nv)]
    body += ["3 " + " ".join(str(int(i)) for i in rng.integers(0, nv, 3)) for _ in range(nf)]
    text = "\n".join(head + body) + "\n"
    return text if valid else mutate_tokens(rng, text)


def gltf_doc(rng) -> dict:
    """A small valid glTF 2.0: one triangle (positions, normals, UVs, indices) in a data-URI buffer, a material."""
    pos = rng.normal(0, 1, (3, 3)).astype(np.float32)
    nrm = np.tile(np.array([0, 0, 1], np.float32), (3, 1))
    uv = rng.random((3, 2)).astype(np.float32)
    idx = np.array([0, 1, 2], np.uint16)
    blob = pos.tobytes() + nrm.tobytes() + uv.tobytes() + idx.tobytes() + b"\0\0"
    views = [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 36},
             {"buffer": 0, "byteOffset": 72, "byteLength": 24}, {"buffer": 0, "byteOffset": 96, "byteLength": 6}]
    acc = [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
            "min": [float(x) for x in pos.min(0)], "max": [float(x) for x in pos.max(0)]},
           {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
           {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC2"},
           {"bufferView": 3, "componentType": 5123, "count": 3, "type": "SCALAR"}]
    return {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0, "translation": vec(rng), "scale": [1.0, 1.0, 1.0]}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3, "material": 0}]}],
            "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.2, 0.2, 1.0], "metallicFactor": 0.0,
                                                    "roughnessFactor": 0.5}, "emissiveFactor": [0.0, 0.0, 0.0]}],
            "accessors": acc, "bufferViews": views,
            "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}]}


def mutate_json(rng, doc: dict) -> dict:
    """Replace a few leaves (numbers, indices, strings) with hostile values; sometimes delete one."""
    def leaves(o, path=()):
        if isinstance(o, dict):
            for k, v in o.items():
                yield from leaves(v, path + (k,))
        elif isinstance(o, list) and o and not all(isinstance(x, (int, float)) for x in o):
            for i, v in enumerate(o):
                yield from leaves(v, path + (i,))
        else:
            yield path
    for _ in range(int(rng.integers(1, 4))):
        ps = [p for p in leaves(doc) if p and p[-1] != "uri"]
        p = ps[int(rng.integers(0, len(ps)))]
        cur = doc
        for k in p[:-1]:
            cur = cur[k]
        if rng.random() < 0.15:
            del cur[p[-1]]
        else:
            v = hostile_value(rng)
            cur[p[-1]] = v if not (isinstance(v, float) and not math.isfinite(v)) else 1e308  # JSON has no NaN
    return doc


# -- images -------------------------------------------------------------------------------------------

def image_bytes(rng, ext: str, valid: bool = True) -> bytes:
    h, w = int(rng.integers(1, 24)), int(rng.integers(1, 24))
    r = rng.random()
    if r < 0.1:
        data = png16_bytes(rng.integers(0, 65535, (h, w, int(pick(rng, [1, 2, 3, 4]))), dtype=np.uint16))
    else:
        mode = pick(rng, MODES)
        if ext == ".jpg" and mode not in ("L", "RGB", "CMYK", "YCbCr"):
            mode = "RGB"
        if ext in (".bmp", ".tga", ".gif", ".webp") and mode not in ("L", "RGB", "RGBA", "P", "1", "LA"):
            mode = "RGB"
        if ext == ".gif" and mode in ("RGBA", "LA"):
            mode = "P"
        if ext == ".webp" and mode in ("P", "1", "L", "LA"):
            mode = "RGBA"
        img = rng.integers(0, 255, (h, w, 4), dtype=np.uint8)
        try:
            data = png_bytes(img, ext, mode)
        except (OSError, ValueError, KeyError):
            data = png_bytes(img[:, :, :3], ext)
    return data if valid else corrupt(rng, data)


# -- checks -------------------------------------------------------------------------------------------

def _one_line_naming(exc, names) -> list:
    msg = str(exc)
    out = []
    if not msg or "\n" in msg.strip():
        out.append(f"error is not one line: {msg[:300]!r}")
    if names and not any(n in msg for n in names):
        out.append(f"error names none of the case's files {sorted(names)[:4]}: {msg[:200]!r}")
    return out


def check_scene(scene) -> list:
    out = []
    for o in scene.objects:
        if not np.isfinite(o.transforms).all():
            out.append(f"object {o.name}: non-finite transforms")
        for sm in o.model.submeshes:
            m = sm.mesh
            if not (np.isfinite(m.positions).all() and np.isfinite(m.normals).all() and np.isfinite(m.uvs).all()):
                out.append(f"object {o.name}: non-finite mesh data")
            if len(m.indices) and int(m.indices.max()) >= len(m.positions):
                out.append(f"object {o.name}: index out of range")
    lo, hi = scene.bounds()
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        out.append("non-finite scene bounds")
    return out


def renderable(scene) -> bool:
    inst = sum(len(o.transforms) for o in scene.objects)
    tris = sum(len(o.transforms) * o.model.triangle_count for o in scene.objects)
    return inst <= RENDER_MAX_INSTANCES and tris <= RENDER_MAX_TRIANGLES


def render_check(scene, size=(16, 16), settings=None) -> list:
    if not RENDER:
        return []
    r = Renderer(size=size, settings={**CHEAP, "ssao.samples": 4, **(settings or {})}, cache_dir=False)
    img = r.render(scene)
    hdr = r.render_hdr(scene)
    out = []
    if img.shape != (size[1], size[0], 4) or img.dtype != np.uint8:
        out.append(f"LDR image is {img.dtype}{img.shape}, expected uint8 {(size[1], size[0], 4)}")
    if hdr.shape != (size[1], size[0], 4) or not np.isfinite(hdr).all():
        out.append(f"HDR image has shape {hdr.shape} or non-finite values ({int((~np.isfinite(hdr)).sum())})")
    return out


# -- the kinds ---------------------------------------------------------------------------------------------

def _load_scene_action(main: str, rng_render: bool):
    def act(folder: Path):
        try:
            scene = load_scene(folder / main)
        except WgpuCarsError as exc:
            return "error", _one_line_naming(exc, [p.name for p in folder.iterdir()] + ["missing.obj"]), str(exc)
        problems = check_scene(scene)
        if not problems and rng_render and RENDER and renderable(scene):
            return "rendered", render_check(scene)
        return "ok", problems
    return act


def make_scene_case(rng, case: Case):
    doc = scene_doc(rng, case.files)
    done = mutate_doc(rng, doc) if rng.random() < 0.65 else []
    text, how = mutate_text(rng, to_toml(doc)) if rng.random() < 0.25 else (to_toml(doc), "")
    case.files["s.toml"] = text.encode("utf-8", errors="surrogatepass")
    case.summary = "; ".join(done + ([how] if how else [])) or "valid scene"
    case.action = _load_scene_action("s.toml", rng.random() < 0.35)


def make_model_case(rng, case: Case):
    fmt = pick(rng, [".obj", ".obj", ".obj", ".off", ".ply", ".stl", ".gltf", ".gltf"])
    valid = rng.random() < 0.3
    if fmt == ".obj":
        text, extra = obj_text(rng, valid, mtl="m.mtl")
        case.files.update(extra)
        data = text.encode("utf-8")
    elif fmt == ".off":
        data = off_text(rng, valid).encode()
    elif fmt == ".ply":
        data = ply_text(rng, valid).encode()
    elif fmt == ".gltf":
        doc = gltf_doc(rng)
        data = json.dumps(doc if valid else mutate_json(rng, doc)).encode()
    else:
        data = (b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid x\n")
        if not valid:
            data = mutate_tokens(rng, data.decode()).encode()
    if rng.random() < 0.1:
        data = corrupt(rng, data)
    case.files["model" + fmt] = data
    case.summary = f"{fmt} {'valid' if valid else 'mutated'}"
    render = rng.random() < 0.2

    def act(folder: Path):
        try:
            model = load_model(folder / ("model" + fmt))
        except WgpuCarsError as exc:
            return "error", _one_line_naming(exc, [p.name for p in folder.iterdir()]), str(exc)
        scene = scene_for_model(model)
        problems = check_scene(scene)
        if not problems and render and RENDER and renderable(scene):
            return "rendered", render_check(scene)
        return "ok", problems

    case.action = act


def make_image_case(rng, case: Case):
    ext = pick(rng, LDR_EXT + [".hdr", ".exr"])
    valid = rng.random() < 0.5
    if ext == ".exr":
        data = exr_bytes(rng)
        data = data if valid else corrupt(rng, data)
    elif ext == ".hdr":
        data = hdr_bytes(np.abs(rng.normal(1, 2, (int(rng.integers(1, 12)), int(rng.integers(8, 40)), 3))).astype(np.float32))
        data = data if valid else corrupt(rng, data)
    else:
        data = image_bytes(rng, ext, valid)
    if rng.random() < 0.1:  # a PNG named .jpg and the like
        ext = pick(rng, LDR_EXT)
    name = "img" + ext
    case.files[name] = data
    as_texture = ext not in (".hdr", ".exr") and rng.random() < 0.3 or ext == ".exr" and rng.random() < 0.5
    case.summary = f"{ext} {'valid' if valid else 'corrupt'}{' as a texture' if as_texture else ''}"
    if as_texture:
        slot = pick(rng, ["map_Kd", "map_Bump", "map_d", "map_Pr", "map_Ke"])
        case.files["m.mtl"] = f"newmtl a\n{slot} {name}\n".encode()
        case.files["m.obj"] = b"mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl a\nf 1/1 2/2 3/3\n"

    def act(folder: Path):
        names = [name]
        try:
            if as_texture:
                scene = scene_for_model(load_model(folder / "m.obj"))
                return ("rendered" if RENDER else "ok"), render_check(scene)
            if ext in (".hdr", ".exr"):
                img = load_hdr_image(folder / name)  # an EXR may hold NaN and Inf: what uses it must not see them
                env = Environment("equirect", name, image=img).image
                ok = img.dtype == np.float32 and img.ndim == 3 and img.shape[2] == 3 and np.isfinite(env).all()
                if ok and img.shape[1] == 2 * img.shape[0]:
                    Environment.from_file(folder / name)
                return "ok", [] if ok else [f"HDR read as {img.dtype}{img.shape}, environment finite={np.isfinite(env).all()}"]
            img = load_ldr(folder / name)
        except WgpuCarsError as exc:
            return "error", _one_line_naming(exc, names), str(exc)
        ok = img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] in (1, 2, 3, 4)
        return "ok", [] if ok else [f"image read as {img.dtype}{img.shape}"]

    case.action = act


SIZES = ["16x16", "24x16", "1x1", "0x0", "-4x4", "16x", "x", "2.5x3", "16X12", "99999x2", "16x16x16", "", "abc", "32x1", "40x30"]
OUT_NAMES = ["o.png", "o.jpg", "o.jpeg", "o.hdr", "o.npy", "o.exr", "o.txt", "o", "sub/deep/o.png", "o.PNG", ".png", "s.toml",
             "model.obj", "tex.png", "sky.hdr", "dir", "file.txt/o.png", "o.json", "s.json", "stats.json"]


def make_cli_case(rng, case: Case):
    files = case.files
    files["tex.png"] = png_bytes(rng.integers(0, 255, (4, 4, 3), dtype=np.uint8))
    files["mat.mtl"] = b"newmtl a\nmap_Kd tex.png\n"
    files["model.obj"] = (b"mtllib mat.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n"
                          b"usemtl a\nf 1/1 2/2 4/4 3/3\n")
    files["sky.hdr"] = hdr_bytes(np.full((4, 8, 3), 0.7, np.float32))
    files["file.txt"] = b"a file in the way\n"
    files["dir/keep.txt"] = b"keep\n"
    env = pick(rng, ['[environment]\nhdr = "sky.hdr"\n', "environment = false\n", '[environment]\nsky = "procedural"\nwidth = 32\n'])
    uses = {"s.toml": ["s.toml", "model.obj", "mat.mtl", "tex.png"] + (["sky.hdr"] if "sky.hdr" in env else []),
            "model.obj": ["model.obj", "mat.mtl", "tex.png"]}
    files["s.toml"] = (env + '[[models]]\npath = "model.obj"\n[[models]]\nbuiltin = "sphere"\nposition = [1.5, 0, 0]\n').encode()
    command = pick(rng, ["render"] * 10 + ["cache", "settings", "info"])
    argv = [command]
    outputs = []
    if command == "render" and rng.random() < 0.4:  # a well-formed render, to see the outputs it writes
        argv += [pick(rng, ["s.toml", "model.obj"]), *CHEAP_SET, "--size", pick(rng, ["16x16", "24x16", "32x24"]), "--no-cache"]
        o = pick(rng, ["o.png", "o.jpg", "o.hdr", "o.npy", "sub/deep/o.jpeg"])
        argv += ["-o", o]
        outputs.append(o)
        if rng.random() < 0.5:
            argv += ["--stats", "stats.json"]
            outputs.append("stats.json")
        if rng.random() < 0.4:
            h = pick(rng, ["lin.hdr", "lin.npy"])
            argv += ["--hdr", h]
            outputs.append(h)
        if rng.random() < 0.3:
            argv += ["--set", pick(rng, ["ssao.enabled=false", "bloom.mode=gaussian", "aa=fxaa", "render_scale=0.5", "post.filter=sharpen",
                                         "lighting.model=blinn_phong", "tonemap.operator=agx", "shadows.cascades=3"])]
        case.inputs = uses[argv[1]]
    elif command == "render":
        argv.append(pick(rng, ["s.toml"] * 6 + ["model.obj", "missing.toml", "dir", "tex.png", "sky.hdr", "file.txt", "s.toml"]))
        case.inputs = uses.get(argv[-1], [argv[-1]])
        argv += CHEAP_SET
        argv += ["--size", pick(rng, SIZES) if rng.random() < 0.4 else pick(rng, ["16x16", "24x16", "32x24"])]
        if rng.random() < 0.9:
            argv += ["--no-cache"]
        o = pick(rng, OUT_NAMES) if rng.random() < 0.5 else "o.png"
        argv += ["-o", o]
        outputs.append(o)
        for opt, names in (("--stats", ["stats.json", "o.json", "s.toml", "o.png", "stats.txt", "sub/s.json", "dir"]),
                           ("--hdr", ["o.hdr", "o.npy", "lin.hdr", "o.png", "sky.hdr", "model.obj", "x.hdr"])):
            if rng.random() < 0.35:
                name = pick(rng, names)
                argv += [opt, name]
                outputs.append(name)
        for _ in range(int(rng.integers(0, 4))):
            argv += ["--set", setting_item(rng)]
        if rng.random() < 0.15:
            view = pick(rng, ["normal", "albedo", "depth", "shadow_map", "ssao", "irradiance", "prefilter_mip9", "bloom_mip_3",
                              "colour", "", "brdf_lut", "light_count", "cascades"])
            need = None if DEBUG_VIEWS_OF_OFF_FEATURES else _feature_of(view)
            if need == "env" and "environment = false" in env:
                view = "normal"  # see DEBUG_VIEWS_OF_OFF_FEATURES
            elif need and need != "env":
                argv += ["--set", f"{need}={'mips' if need == 'bloom.mode' else 'true'}"]
            elif need == "env":
                argv += ["--set", "ibl.enabled=true"]
            argv += ["--debug-view", view]
        if rng.random() < 0.05:
            argv.insert(rng.integers(1, len(argv)), pick(rng, ["--bogus", "-x", "--size", "--set", "-o"]))
    elif command == "cache":
        argv += pick(rng, [[], ["--info"], ["--clear"], ["--info", "--clear"], ["--bad"]])
    case.summary = " ".join(argv)
    case.outputs = outputs
    case.subprocess = rng.random() < 0.04
    case.action = cli_action(argv, outputs, case.subprocess)


def setting_item(rng) -> str:
    spec = RenderSettings.spec()
    keys = list(spec)
    r = rng.random()
    if r < 0.1:
        return pick(rng, ["noequals", "=1", "ssao.smaples=8", "a.b.c=1", "preset=ultra", "bloom=off", " ssao.enabled = false "])
    key = pick(rng, keys)
    typ, default, meta = spec[key]
    if key in EXPENSIVE and rng.random() < 0.7:
        return f"{key}={pick(rng, EXPENSIVE[key])}"
    if key in EXPENSIVE:  # only invalid values of an expensive key
        return f"{key}={pick(rng, ['-1', 'nan', 'inf', 'big', '1e400', '0', ''])}"
    if meta.get("choices") and rng.random() < 0.6:
        return f"{key}={pick(rng, list(meta['choices']))}"
    if meta.get("lo") is not None and rng.random() < 0.5:
        return f"{key}={pick(rng, [meta['lo'], meta['hi'], (meta['lo'] + meta['hi']) / 2])}"
    return f"{key}={pick(rng, ['nan', 'inf', '-1', '1e308', 'true', 'maybe', '', '0', '1', '2.5', str(default)])}"


def cli_action(argv, outputs, as_subprocess):
    def act(folder: Path):
        old_cwd = os.getcwd()
        os.chdir(folder)  # relative paths, and the default -o, land in the case folder
        try:
            if as_subprocess:
                p = subprocess.run([sys.executable, "-m", "wgpu_cars", *argv], capture_output=True, text=True, timeout=120)
                rc, out, err = p.returncode, p.stdout, p.stderr
            else:
                out_buf, err_buf = io.StringIO(), io.StringIO()
                shown = warnings.showwarning
                try:
                    with contextlib.redirect_stdout(out_buf), contextlib.redirect_stderr(err_buf):
                        try:
                            rc = cli.main(list(argv))
                        except SystemExit as exc:  # argparse
                            rc = exc.code if isinstance(exc.code, int) else 2
                finally:
                    warnings.showwarning = shown
                out, err = out_buf.getvalue(), err_buf.getvalue()
        finally:
            os.chdir(old_cwd)
        problems = []
        if "Traceback" in err or "Traceback" in out:
            problems.append("a traceback: " + err[-600:])
        if rc == 2:
            errs = [line for line in err.splitlines() if "error:" in line]
            if len(errs) != 1:
                problems.append(f"exit 2 with {len(errs)} 'error:' lines: {err[-400:]!r}")
            return "error", problems, errs[0] if errs else err
        if rc != 0:
            return "fail", problems + [f"exit status {rc}: {err[-400:]!r}"]
        if argv[0] == "render":
            problems += check_render_outputs(folder, argv)
        return ("rendered" if argv[0] == "render" else "ok"), problems
    return act


def check_render_outputs(folder: Path, argv) -> list:
    def opt(name, default=None):
        return argv[len(argv) - 1 - argv[::-1].index(name) + 1] if name in argv else default

    size = opt("--size")
    w, h = (int(x) for x in size.lower().split("x"))
    out = []
    o = folder / opt("-o", "out/render.png")
    for path in [o] + [folder / opt(k) for k in ("--hdr",) if k in argv]:
        if not path.is_file():
            out.append(f"{path.name}: not written")
            continue
        ext = path.suffix.lower()
        if ext in (".png", ".jpg", ".jpeg"):
            with Image.open(path) as im:
                if im.size != (w, h):
                    out.append(f"{path.name}: {im.size}, expected {(w, h)}")
        elif ext == ".hdr":
            img = read_hdr(path)
            if img.shape != (h, w, 3) or not np.isfinite(img).all():
                out.append(f"{path.name}: {img.shape} finite={np.isfinite(img).all()}")
        elif ext == ".npy":
            img = np.load(path)
            if img.shape != (h, w, 4) or img.dtype != np.float32 or not np.isfinite(img).all():
                out.append(f"{path.name}: {img.dtype}{img.shape}")
        else:
            out.append(f"{path.name}: written with an unsupported extension")
    if "--stats" in argv:
        p = folder / opt("--stats")
        try:
            s = json.loads(p.read_text())
            if "passes" not in s or s["size"] != [w, h]:
                out.append(f"{p.name}: stats without passes or of another size")
        except (OSError, ValueError) as exc:
            out.append(f"{p.name}: {exc}")
    return out


def make_api_case(rng, case: Case):
    def num():
        return pick(rng, HOSTILE_FLOATS) if rng.random() < 0.6 else float(rng.normal(0, 3))

    def v3():
        n = 3 if rng.random() < 0.85 else int(pick(rng, [0, 2, 4]))
        return tuple(num() for _ in range(n))

    what = pick(rng, ["camera", "light", "material", "mesh", "transforms", "renderer_size", "settings", "debug_view", "render"])
    case.summary = what

    def act(folder: Path):
        try:
            if what == "camera":
                kw = {k: (v3() if k in ("position", "target", "up") else num())
                      for k in ("position", "target", "up", "fov_y", "near", "far") if rng.random() < 0.5}
                case.summary = f"Camera({kw})"[:160]
                cam = Camera(**kw)
                sc = Scene()
                sc.add("c", Model.single("c", P.box((1, 1, 1)), Material()))
                return "rendered", render_check_camera(sc, cam)
            if what == "light":
                kw = {"kind": pick(rng, ["point", "spot", "directional", "area"]), "color": v3(), "intensity": num(), "position": v3(),
                      "direction": v3(), "range": num(), "inner_angle": num(), "outer_angle": num()}
                case.summary = f"Light({kw})"[:160]
                Light(**kw)
                return "ok", []
            if what == "material":
                kw = {"base_color": v3() + ((num(),) if rng.random() < 0.5 else ()), "emissive": v3(), "emissive_strength": num(),
                      "roughness": num(), "metallic": num(), "opacity": num()}
                case.summary = f"Material({kw})"[:160]
                m = Material(**kw)
                sc = Scene()
                sc.add("c", Model.single("c", P.sphere(0.5, 8, 4), m))
                return "rendered", render_check(sc)
            if what == "mesh":
                n = int(rng.integers(3, 7))
                pos = rng.normal(0, 1, (n, 3))
                pos[int(rng.integers(0, n)), int(rng.integers(0, 3))] = num()
                idx = rng.integers(-1 if rng.random() < 0.2 else 0, n + (1 if rng.random() < 0.2 else 0), (2, 3))
                case.summary = f"MeshData.build(positions with {pos.max():g}, indices {idx.tolist()})"
                mesh = MeshData.build(pos, idx)
                sc = Scene()
                sc.add("m", Model.single("m", mesh, Material()))
                return "rendered", render_check(sc) if renderable(sc) else []
            if what == "transforms":
                t = np.tile(np.eye(4), (int(rng.integers(1, 4)), 1, 1))
                t[0, int(rng.integers(0, 3)), int(rng.integers(0, 4))] = num()
                case.summary = f"Scene.add(transforms with {t[0].tolist()})"[:160]
                sc = Scene()
                sc.add("c", Model.single("c", P.box((1, 1, 1)), Material()), t)
                return "rendered", render_check(sc)
            if what == "renderer_size":
                size = pick(rng, [(16, 16), (2.7, 3.9), (0, 4), (-1, 5), (16,), (16, 16, 16), (np.int64(8), 8), (True, 8), (8.0, 8.0),
                                  (NAN, 4), (INF, 4), (1e20, 2), ("16", "16"), (20000, 4), None, "16x16"])
                case.summary = f"Renderer(size={size!r})"
                r = Renderer(size=size, cache_dir=False)
                return "ok", [] if all(isinstance(x, int) and x >= 1 for x in r.size) else [f"size became {r.size}"]
            if what == "settings":
                s = {setting_item(rng).split("=", 1)[0]: hostile_scalar(rng) for _ in range(int(rng.integers(1, 4)))}
                s = {k: v for k, v in s.items() if k not in EXPENSIVE}
                case.summary = f"Renderer(settings={s})"[:160]
                Renderer(size=(16, 16), settings=s, cache_dir=False)
                return "ok", []
            if what in ("debug_view", "render"):
                view = pick(rng, debug_view_names() + ["nope", "", "prefilter_mip99", "bloom_mip_0"])
                s = {pick(rng, ["shadows.enabled", "ssao.enabled", "ibl.enabled"]): bool(rng.integers(0, 2)),
                     "bloom.mode": pick(rng, ["off", "mips", "gaussian"])}
                env = rng.random() < 0.5
                if not DEBUG_VIEWS_OF_OFF_FEATURES:  # turn on what the view shows (see the flag)
                    need = _feature_of(view)
                    if need == "env":
                        env, s["ibl.enabled"] = True, True
                    elif need:
                        s[need] = "mips" if need == "bloom.mode" else True
                case.summary = f"render(debug_view={view!r}, settings={s}, environment={env})"
                sc = Scene(lights=default_lights(), environment=default_environment() if env else None)
                sc.add("c", Model.single("c", P.box((1, 1, 1)), Material()))
                r = Renderer(size=(16, 16), settings={**CHEAP, **s}, cache_dir=False)
                img = r.render(sc, debug_view=view)
                return "rendered", [] if img.shape == (16, 16, 4) and img.dtype == np.uint8 else [f"image {img.dtype}{img.shape}"]
        except WgpuCarsError as exc:
            return "error", _one_line_naming(exc, []), str(exc)
        return "ok", []

    case.action = act


# Debug views of a feature that is off (shadow_map without shadows, ssao without SSAO, irradiance without an
# environment, bloom with bloom.mode=off) ended in a GraphError traceback before the renderer refactor (issue 13,
# part a); now they are one line. False: the cases turn on what a view shows (to fuzz code without that fix).
DEBUG_VIEWS_OF_OFF_FEATURES = True


def _feature_of(view: str):
    if view in ("shadow_map", "shadow_factor", "cascades"):
        return "shadows.enabled"
    if view.startswith("ssao"):
        return "ssao.enabled"
    if view in ("irradiance", "brdf_lut") or view.startswith("prefilter_mip"):
        return "env"
    if view.startswith("bloom"):
        return "bloom.mode"
    return None


def render_check_camera(scene, cam) -> list:
    r = Renderer(size=(16, 16), settings=CHEAP, cache_dir=False)
    hdr = r.render_hdr(scene, cam)
    return [] if np.isfinite(hdr).all() else ["non-finite HDR pixels"]


# -- issue 22's classes -------------------------------------------------------------------------------------------
# Each case is one input of one class; its problems start with the class of failure, for the before/after table
# (hostile_table): "traceback:" (an exception that is not the project's one line), "hang:" (past its deadline),
# "silent:" (accepted and used although it must be refused or repaired with a word). run_case's own "raised ..."
# and "hang: ..." problems count as a traceback and a hang.

HOSTILE_CLASSES = ("long_names", "nuls", "deep_nesting", "interrupts", "wrong_types", "non_finite_environments",
                   "out_of_spec_accessors", "huge_counts")
LONG = "n" * 300  # longer than NAME_MAX: ENAMETOOLONG
SQUARE_OBJ = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


class _Deadline(Exception):
    pass


@contextlib.contextmanager
def _deadline(seconds: float):
    def alarm(signum, frame):
        raise _Deadline()
    outer = signal.getitimer(signal.ITIMER_REAL)[0]  # run_case's own timer: given back what is left of it
    t0 = time.perf_counter()
    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
        if outer:
            signal.setitimer(signal.ITIMER_REAL, max(outer - (time.perf_counter() - t0), 0.001))


def _expect_error(fn, names=(), accepted_is="silent"):
    """Run ``fn``: a WgpuCarsError of one line is right; any other exception a traceback; a return ``accepted_is``."""
    try:
        with _deadline(20.0):
            fn()
    except WgpuCarsError as exc:
        return "error", [f"traceback: {p}" for p in _one_line_naming(exc, list(names))], str(exc)
    except _Deadline:
        return "fail", ["hang: still running after 20 s"]
    except Exception as exc:
        return "fail", [f"traceback: {type(exc).__name__}: {str(exc)[:200]}"]
    return "fail", [f"{accepted_is}: accepted"]


def _cli(argv, folder: Path):
    """(exit status, stderr) of ``wgpu-cars argv`` in this process (argparse's exit included)."""
    old = os.getcwd()
    os.chdir(folder)
    err = io.StringIO()
    shown = warnings.showwarning
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            try:
                rc = cli.main(list(argv))
            except SystemExit as exc:
                rc = exc.code if isinstance(exc.code, int) else 2
    finally:
        warnings.showwarning = shown
        os.chdir(old)
    return rc, err.getvalue()


def _cli_expect_refused(argv, folder: Path, accepted_is="silent"):
    try:
        with _deadline(20.0):
            rc, err = _cli(argv, folder)
    except _Deadline:
        return "fail", ["hang: still running after 20 s"]
    except Exception as exc:
        return "fail", [f"traceback: {type(exc).__name__}: {str(exc)[:200]}"]
    if "Traceback" in err:
        return "fail", ["traceback: " + err[-300:]]
    if rc == 2:
        errs = [line for line in err.splitlines() if "error:" in line]
        return "error", [] if len(errs) == 1 else [f"traceback: {len(errs)} error lines: {err[-300:]!r}"], errs[0] if errs else ""
    return "fail", [f"{accepted_is}: exit status {rc}"]


def make_hostile_case(rng, case: Case):
    cls = pick(rng, list(HOSTILE_CLASSES))
    case.kind = "hostile"
    files = case.files
    if cls == "long_names":
        where = pick(rng, ["scene", "model", "output", "mtl_texture", "toml_path", "gltf_buffer"])
        case.summary = f"long_names: a 300-character name as the {where}"
        if where in ("scene", "model"):
            name = LONG + pick(rng, [".toml"] if where == "scene" else [".obj", ".gltf", ".off", ".ply"])
            case.action = lambda folder: _expect_error(lambda: load_scene(folder / name), [name[:40]])
        elif where == "output":
            files["m.obj"] = SQUARE_OBJ
            case.inputs = ["m.obj"]
            argv = ["render", "m.obj", "--size", "8x8", "--no-cache", "-o", LONG + ".png"]
            case.action = lambda folder: _cli_expect_refused(argv, folder)
        elif where == "mtl_texture":
            files["m.mtl"] = f"newmtl a\nmap_Kd {LONG}.png\n".encode()
            files["m.obj"] = b"mtllib m.mtl\n" + SQUARE_OBJ.replace(b"f 1", b"usemtl a\nf 1")

            def act(folder: Path):
                try:
                    with warnings.catch_warnings(record=True) as caught:
                        warnings.simplefilter("always")
                        model = load_model(folder / "m.obj")
                except WgpuCarsError as exc:
                    return "error", _one_line_naming(exc, ["m.mtl", "m.obj"]), str(exc)
                except Exception as exc:
                    return "fail", [f"traceback: {type(exc).__name__}: {str(exc)[:200]}"]
                said = any("not found" in str(w.message) for w in caught)
                return ("ok", []) if said and model.triangle_count == 1 else ("fail", ["silent: no word of the missing texture"])
            case.action = act
        elif where == "toml_path":
            files["s.toml"] = f'[environment]\nhdr = "{LONG}.hdr"\n[[models]]\nbuiltin = "cube"\n'.encode()
            case.action = lambda folder: _expect_error(lambda: load_scene(folder / "s.toml"), ["s.toml"])
        else:
            doc = gltf_doc(rng)
            doc["buffers"][0]["uri"] = LONG + ".bin"
            files["m.gltf"] = json.dumps(doc).encode()
            case.action = lambda folder: _expect_error(lambda: load_model(folder / "m.gltf"), ["m.gltf"])
    elif cls == "nuls":
        where = pick(rng, ["gltf_buffer", "gltf_image", "toml_path", "output"])
        case.summary = f"nuls: a NUL byte in the {where}"
        if where.startswith("gltf"):
            doc = gltf_doc(rng)
            if where == "gltf_buffer":
                doc["buffers"][0]["uri"] = pick(rng, ["a\u0000.bin", "a%00.bin"])
            else:
                doc["images"] = [{"uri": "t\u0000.png"}]
                doc["textures"] = [{"source": 0}]
                doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
            files["m.gltf"] = json.dumps(doc).encode()
            case.action = lambda folder: _expect_error(lambda: load_model(folder / "m.gltf"), ["m.gltf"])
        elif where == "toml_path":
            files["s.toml"] = b'[[models]]\npath = "m\\u0000.obj"\n'
            case.action = lambda folder: _expect_error(lambda: load_scene(folder / "s.toml"), ["s.toml"])
        else:
            files["m.obj"] = SQUARE_OBJ
            case.inputs = ["m.obj"]
            case.action = lambda folder: _cli_expect_refused(["render", "m.obj", "--size", "8x8", "--no-cache", "-o", "o\0.png"], folder)
    elif cls == "deep_nesting":
        where = pick(rng, ["toml_arrays", "toml_inline_tables", "toml_dotted_settings", "gltf_json", "gltf_node_chain"])
        depth = int(pick(rng, [5000, 20000])) if where != "gltf_node_chain" else 100_000
        case.summary = f"deep_nesting: {where}, {depth:,} levels"
        if where == "toml_arrays":
            files["s.toml"] = ("a = " + "[" * depth + "]" * depth + "\n").encode()
        elif where == "toml_inline_tables":
            files["s.toml"] = ("a = " + "{b = " * depth + "1" + "}" * depth + "\n").encode()
        elif where == "toml_dotted_settings":
            files["s.toml"] = ("[settings]\n" + "a" + ".a" * depth + " = 1\n").encode()
        if where.startswith("toml"):
            case.action = lambda folder: _expect_error(lambda: load_scene(folder / "s.toml"), ["s.toml"])
        elif where == "gltf_json":
            doc = gltf_doc(rng)
            text = json.dumps(doc)[:-1] + ', "extras": ' + "[" * depth + "]" * depth + "}"
            files["m.gltf"] = text.encode()
            case.action = lambda folder: _expect_error(lambda: load_model(folder / "m.gltf"), ["m.gltf"])
        else:
            doc = gltf_doc(rng)
            doc["nodes"] = [{"children": [i + 1]} for i in range(depth - 1)] + [{"mesh": 0}]
            files["m.gltf"] = json.dumps(doc).encode()
            case.action = lambda folder: _expect_error(lambda: load_model(folder / "m.gltf"), ["m.gltf"], accepted_is="ok")
    elif cls == "interrupts":
        command = pick(rng, ["render", "batch"])
        delay = float(rng.uniform(0.3, 6.0))
        case.summary = f"interrupts: Ctrl-C (SIGINT to the group) in {command} after {delay:.1f} s"
        case.subprocess = True
        files["s.toml"] = b'environment = false\n[[models]]\nbuiltin = "cube"\n[settings]\n"shadows.map_size" = 128\n'
        case.inputs = ["s.toml"]
        argv = (["render", "s.toml", "--size", "64x36", "--no-cache", "-o", "o.png"] if command == "render" else
                ["batch", "s.toml", "--turntable", "4", "--size", "16x16", "--no-cache", "--workers", "2", "-o", "out"])
        case.outputs = ["o.png", "out/"]

        def act(folder: Path):
            if not RENDER:
                return "ok", []
            p = subprocess.Popen([sys.executable, "-m", "wgpu_cars", *argv], cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True, start_new_session=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
            time.sleep(delay)
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
            try:
                out, err = p.communicate(timeout=90)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                return "fail", ["hang: still running 90 s after Ctrl-C"]
            if "Traceback" in err or "Traceback" in out:
                return "fail", ["traceback: " + err[-300:]]
            leftovers = [q.name for q in folder.rglob("*.tmp")]
            if leftovers:
                return "fail", [f"silent: temporary files left: {leftovers}"]
            if p.returncode == 0:
                return "ok", []  # it finished first
            lines = [line for line in err.splitlines() if line.strip()]
            if p.returncode != 130 or len(lines) != 1:
                return "fail", [f"traceback: exit status {p.returncode}, stderr {err[-300:]!r}"]
            return "error", [], lines[0]
        case.action = act
    elif cls == "wrong_types":
        what = pick(rng, ["render_none", "render_str", "render_camera", "render_debug_view", "renderer_cache_dir", "scene_objects",
                          "fov_zero", "load_scene_int", "light_intensity", "material_roughness", "mesh_build", "scene_add_str"])
        case.summary = f"wrong_types: {what}"

        def act(folder: Path):
            def call():
                sc = Scene()
                sc.add("c", Model.single("c", P.box((1, 1, 1)), Material()))
                if what == "render_none":
                    Renderer(size=(8, 8), settings=CHEAP, cache_dir=False).render(None)
                elif what == "render_str":
                    Renderer(size=(8, 8), settings=CHEAP, cache_dir=False).render("s.toml")
                elif what == "render_camera":
                    Renderer(size=(8, 8), settings=CHEAP, cache_dir=False).render(sc, camera="x")
                elif what == "render_debug_view":
                    Renderer(size=(8, 8), settings=CHEAP, cache_dir=False).render(sc, debug_view=3)
                elif what == "renderer_cache_dir":
                    Renderer(size=(8, 8), cache_dir=123)
                elif what == "scene_objects":
                    Renderer(size=(8, 8), settings=CHEAP, cache_dir=False).render(Scene(objects="abc"))
                elif what == "fov_zero":
                    cam = Camera()
                    cam.fov_y = 0
                    Renderer(size=(8, 8), settings=CHEAP, cache_dir=False).render(sc, cam)
                elif what == "load_scene_int":
                    load_scene(123)
                elif what == "light_intensity":
                    Light("point", intensity="bright")
                elif what == "material_roughness":
                    Material(roughness="shiny")
                elif what == "mesh_build":
                    MeshData.build("abc", [[0, 1, 2]])
                else:
                    sc.add("d", "cube.obj")
            if what.startswith(("render", "scene_objects", "fov", "renderer")) and not RENDER:
                return "ok", []
            return _expect_error(call)
        case.action = act
    elif cls == "non_finite_environments":
        fmt = pick(rng, [".exr", ".hdr_api"])
        h = int(pick(rng, [8, 16]))
        img = np.abs(rng.normal(0.5, 0.2, (h, 2 * h, 3))).astype(np.float32)
        many = rng.random() < 0.4
        n = max(1, (h * 2 * h) // 3) if many else 1
        flat = img.reshape(-1, 3)
        flat[rng.choice(len(flat), n, replace=False), int(rng.integers(0, 3))] = pick(rng, [np.nan, np.inf, -np.inf])
        case.summary = f"non_finite_environments: {n} non-finite texels of {h * 2 * h} ({fmt})"
        if fmt == ".exr":
            with tempfile.TemporaryDirectory() as d:
                with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}, {"RGB": img}) as f:
                    f.write(str(Path(d) / "x.exr"))
                files["sky.exr"] = (Path(d) / "x.exr").read_bytes()

        def act(folder: Path):
            try:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    env = Environment.from_file(folder / "sky.exr") if fmt == ".exr" else Environment("equirect", "sky", image=img)
            except WgpuCarsError as exc:
                return "error", _one_line_naming(exc, []), str(exc)
            except Exception as exc:
                return "fail", [f"traceback: {type(exc).__name__}: {exc}"]
            said = [str(w.message) for w in caught if "NaN or Inf" in str(w.message)]
            if not np.isfinite(env.image).all():
                return "fail", ["silent: non-finite texels reach the GPU"]
            if len(said) != 1 or f"{n:,} of" not in said[0]:
                return "fail", [f"silent: {n} non-finite texels repaired without one warning that counts them ({said})"]
            if float(env.image.max()) > float(np.nanmax(np.where(np.isfinite(img), img, 0))) + 1e-3:
                return "fail", ["silent: a repaired texel is brighter than every finite one"]
            return "ok", []
        case.action = act
    elif cls == "out_of_spec_accessors":
        attr, ctype, normalized = pick(rng, [("POSITION", 5121, False), ("POSITION", 5122, True), ("NORMAL", 5121, True),
                                             ("TEXCOORD_0", 5125, False), ("TEXCOORD_0", 5121, False), ("COLOR_0", 5126, True)])
        case.summary = f"out_of_spec_accessors: {attr} as componentType {ctype}{' normalized' if normalized else ''}"
        doc = gltf_doc(rng)
        n = {"POSITION": 3, "NORMAL": 3, "TEXCOORD_0": 2, "COLOR_0": 4}[attr]
        size = {5121: 1, 5122: 2, 5125: 4, 5126: 4}[ctype]
        elem = -(-n * size // 4) * 4
        raw = bytes(rng.integers(0, 3, 3 * elem, dtype=np.uint8)) if ctype != 5126 else np.full((3, n), 0.5, np.float32).tobytes()
        blob = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1]) + raw
        doc["buffers"] = [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}]
        doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob) - len(raw), "byteLength": len(raw), "byteStride": elem})
        acc = {"bufferView": len(doc["bufferViews"]) - 1, "componentType": ctype, "count": 3,
               "type": {2: "VEC2", 3: "VEC3", 4: "VEC4"}[n]}
        if normalized:
            acc["normalized"] = True
        doc["accessors"].append(acc)
        doc["meshes"][0]["primitives"][0]["attributes"][attr] = len(doc["accessors"]) - 1
        files["m.gltf"] = json.dumps(doc).encode()
        case.action = lambda folder: _expect_error(lambda: load_model(folder / "m.gltf"), ["m.gltf"])
    else:
        what = pick(rng, ["turntable", "bench_frames_negative", "bench_frames_zero", "stress_cases_negative", "view_frames_zero",
                          "job_frames", "scatter_count", "off_faces", "stl_count", "gltf_accessor_count"])
        case.summary = f"huge_counts: {what}"
        files["s.toml"] = b'environment = false\n[[models]]\nbuiltin = "cube"\n'
        if what == "turntable":
            case.outputs = ["out/"]
            case.action = lambda folder: _cli_expect_refused(["batch", "s.toml", "--turntable", "1000000000", "--size", "8x8", "-o", "out"],
                                                             folder, accepted_is="hang")
        elif what.startswith(("bench", "stress", "view")):
            argv = {"bench_frames_negative": ["bench", "--frames", "-1"], "bench_frames_zero": ["bench", "--frames", "0"],
                    "stress_cases_negative": ["stress", "--cases", "-1"], "view_frames_zero": ["view", "--frames", "0"]}[what]

            def act(folder: Path, argv=argv):
                err = io.StringIO()
                try:
                    with contextlib.redirect_stderr(err):
                        cli.build_parser(argv).parse_args(argv)
                except SystemExit as exc:
                    errs = [line for line in err.getvalue().splitlines() if "error:" in line]
                    return ("error", [], errs[0]) if exc.code == 2 and len(errs) == 1 else ("fail", [f"traceback: {err.getvalue()!r}"])
                return "fail", ["silent: the parser accepts it (it runs with a count it cannot mean)"]
            case.action = act
        elif what == "job_frames":
            files["job.toml"] = b'[[scenes]]\npath = "s.toml"\n[[cameras]]\ntype = "turntable"\nframes = 1000000000\n'
            case.outputs = ["out/"]
            case.action = lambda folder: _cli_expect_refused(["batch", "job.toml", "-o", "out"], folder, accepted_is="hang")
        elif what == "scatter_count":
            files["s.toml"] = b'[[models]]\nbuiltin = "cube"\n[models.scatter]\ncount = 5000000\n'
            case.action = lambda folder: _expect_error(lambda: load_scene(folder / "s.toml"), ["s.toml"])
        elif what == "off_faces":
            files["m.off"] = b"OFF\n4 9 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n"
            case.action = lambda folder: _expect_error(lambda: load_model(folder / "m.off"), ["m.off"])
        elif what == "stl_count":
            tri = struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0)
            files["m.stl"] = b"\0" * 80 + struct.pack("<I", 1000) + tri
            case.action = lambda folder: _expect_error(lambda: load_model(folder / "m.stl"), ["m.stl"])
        else:
            doc = gltf_doc(rng)
            doc["accessors"].append({"componentType": 5126, "count": 10**12, "type": "VEC3"})
            doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = len(doc["accessors"]) - 1
            files["m.gltf"] = json.dumps(doc).encode()
            case.action = lambda folder: _expect_error(lambda: load_model(folder / "m.gltf"), ["m.gltf"])
    case.summary = case.summary or cls
    case.hostile_class = cls


def hostile_table(rep: dict) -> dict:
    """{class: {cases, clear, tracebacks, hangs, silently_wrong}} from a run of the hostile kind (see HOSTILE_CLASSES)."""
    table = {c: {"cases": 0, "clear": 0, "tracebacks": 0, "hangs": 0, "silently_wrong": 0} for c in HOSTILE_CLASSES}
    for r in rep.get("results", []):
        if r["kind"] != "hostile":
            continue
        row = table[r["class"]]
        row["cases"] += 1
        first = r["problems"][0] if r["problems"] else ""
        if not first:
            row["clear"] += 1
        elif first.startswith("hang"):
            row["hangs"] += 1
        elif first.startswith(("silent", "input files", "files written")):
            row["silently_wrong"] += 1
        else:
            row["tracebacks"] += 1  # "traceback: ..." and run_case's "raised ...", a RuntimeWarning
    return table


# kind -> (builder, weight, the bug classes it hunts)
KINDS = {
    "scene_toml": (make_scene_case, 30, "TOML scene files: wrong types, hostile numbers (1e308, NaN, Inf, 2^63), unknown or missing keys, "
                                        "syntax errors, truncation, BOM/CRLF, degenerate grids, missing or broken referenced files"),
    "model_text": (make_model_case, 25, "OBJ/MTL/OFF/PLY/STL text and glTF JSON: bad numbers and indices (0, relative, 10^22, "
                                        "non-integer, lists where numbers belong), mixed face formats, unknown statements, NUL bytes, "
                                        "truncation, Latin-1 MTL, bad texture options"),
    "image": (make_image_case, 20, "images: every Pillow mode (CMYK, P, PA, LA, I;16, 1, I, F, YCbCr), 16-bit PNG, every LDR format, "
                                   "truncated/flipped/empty/garbage bytes, wrong extensions, .hdr and .exr (NaN, Inf, half, Y/RGB/RGBA) "
                                   "corruption, images used as textures"),
    "cli": (make_cli_case, 20, "command lines: sizes, --set keys and values, outputs (formats, directories, files in the way, inputs, "
                               "duplicates), debug views, bad options, scene paths that are not scenes"),
    "api": (make_api_case, 12, "API calls: Camera, Light, Material, MeshData, transforms, Renderer sizes and settings, debug views "
                               "with hostile numbers and wrong lengths"),
    "hostile": (make_hostile_case, 8, "issue 22's classes: long names, NULs, deep nesting, interrupts (SIGINT to the process group), "
                                      "wrong types, non-finite environments, out-of-spec accessors, huge flag and file counts"),
}


GPU_KINDS = ("cli", "api")  # every case of these renders or makes a Renderer
RENDER = True  # False without a GPU adapter: the load-only kinds run, and nothing is rendered


def make_case(seed: int, index: int, kinds=None) -> Case:
    """Case ``index`` of ``seed``; ``kinds`` (names) restricts the draw to those kinds (``run.py --kind hostile``)."""
    rng = np.random.default_rng([seed, index])
    names = [k for k in KINDS if (RENDER or k not in GPU_KINDS) and (kinds is None or k in kinds)]
    w = np.array([KINDS[k][1] for k in names], dtype=float)
    kind = names[int(rng.choice(len(names), p=w / w.sum()))]
    case = Case(seed, index, kind)
    KINDS[kind][0](rng, case)
    return case


# -- running ------------------------------------------------------------------------------------------------

def _digest(folder: Path) -> dict:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.rglob("*")) if p.is_file()}


def _alarm(signum, frame):
    raise CaseTimeout()


def run_case(case: Case, root: Path, timeout: float = 60.0) -> Result:
    folder = root / f"case-{case.seed}-{case.index}"
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in case.files.items():
        p = folder / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)
    before = _digest(folder)
    t0 = time.perf_counter()
    problems: list = []
    outcome, detail = "fail", ""
    use_alarm = hasattr(signal, "setitimer") and not case.subprocess
    if use_alarm:
        old = signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            outcome, problems, *rest = case.action(folder)
            detail = rest[0] if rest else ""
        for w in caught:
            if issubclass(w.category, (RuntimeWarning, ResourceWarning, SyntaxWarning)):
                problems.append(f"{w.category.__name__}: {str(w.message)[:200]} ({Path(w.filename).name}:{w.lineno})")
    except CaseTimeout:
        problems.append(f"hang: still running after {timeout:g} s")
    except Exception as exc:
        tb = traceback.extract_tb(exc.__traceback__)
        where = next((f"{Path(f.filename).name}:{f.lineno}" for f in reversed(tb) if "wgpu_cars" in f.filename), "?")
        problems.append(f"raised {type(exc).__name__} at {where}: {str(exc)[:300]}")
        outcome = "fail"
    finally:
        if use_alarm:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)
    after = _digest(folder)
    declared = {o for o in case.outputs if o not in case.inputs}
    changed = sorted(k for k in before if after.get(k) != before[k] and k not in declared)
    new = sorted(k for k in after if k not in before and k not in declared and not any(k.startswith(d.rstrip("/") + "/") for d in declared))
    if changed:
        problems.append(f"input files changed or deleted: {changed}")
    if new:
        problems.append(f"files written that were not declared outputs: {new}")
    if problems and outcome != "fail":
        outcome = "fail"
    return Result(case, problems, time.perf_counter() - t0, outcome, str(detail).replace(str(folder) + os.sep, ""))


def run(seed: int, cases: int, only: int | None = None, root: Path | None = None, log=None, timeout: float = 60.0,
        verbose=None, kinds=None) -> dict:
    own = root is None
    root = Path(tempfile.mkdtemp(prefix="wgpu-cars-fuzz-")) if own else Path(root)
    old_cache = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(root / "xdg-cache")  # never the user's IBL cache
    t0 = time.perf_counter()
    results = []
    try:
        for i in ([only] if only is not None else range(cases)):
            case = make_case(seed, i, kinds)
            res = run_case(case, root, timeout)
            results.append(res)
            if verbose:
                verbose(f"{i:5d} {case.kind:<10} {res.outcome:<8} {res.seconds:5.2f}s  {case.summary[:70]!s:<70}  {res.detail[:160]}")
            if log and res.problems:
                log(f"FAIL case {i} ({case.kind}): {case.summary}\n    " + "\n    ".join(res.problems)
                    + f"\n    reproduce: python tests/fuzz/run.py --seed {seed} --case {i}")
    finally:
        if old_cache is None:
            os.environ.pop("XDG_CACHE_HOME", None)
        else:
            os.environ["XDG_CACHE_HOME"] = old_cache
        if own:
            shutil.rmtree(root, ignore_errors=True)
    by_kind: dict = {}
    for r in results:
        k = by_kind.setdefault(r.case.kind, {"cases": 0, "failures": 0, "errors": 0, "ok": 0, "rendered": 0, "seconds": 0.0})
        k["cases"] += 1
        k["failures"] += bool(r.problems)
        k[{"error": "errors", "ok": "ok", "rendered": "rendered", "fail": "failures"}[r.outcome]] += 0 if r.outcome == "fail" else 1
        k["seconds"] = round(k["seconds"] + r.seconds, 2)
    failed = [r for r in results if r.problems]
    rows = [{"case": r.case.index, "kind": r.case.kind, "class": getattr(r.case, "hostile_class", ""), "problems": r.problems}
            for r in results]
    return {"seed": seed, "cases": len(results), "failures": len(failed), "seconds": round(time.perf_counter() - t0, 1), "results": rows,
            "subprocess_cases": sum(r.case.subprocess for r in results), "by_kind": by_kind,
            "failed": [{"case": r.case.index, "kind": r.case.kind, "summary": r.case.summary, "problems": r.problems} for r in failed]}


def report_text(rep: dict) -> str:
    lines = [f"fuzz: {rep['cases']} cases, {rep['failures']} failures, {rep['seconds']} s (seed {rep['seed']}, "
             f"{rep['subprocess_cases']} as subprocesses)"]
    for k, v in sorted(rep["by_kind"].items()):
        lines.append(f"  {k:<11} {v['cases']:4d} cases: {v['errors']:4d} clear errors, {v['ok']:4d} loaded, {v['rendered']:4d} rendered, "
                     f"{v['failures']:3d} failures  ({v['seconds']:.1f} s)")
    for f in rep["failed"][:20]:
        lines.append(f"  case {f['case']} ({f['kind']}): {f['summary'][:160]}\n      " + "\n      ".join(f["problems"]))
    return "\n".join(lines)
