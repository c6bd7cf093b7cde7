"""Write a :class:`Model` as a Wavefront OBJ + MTL with PNG textures, laid out as Blender exports them.

The OBJ has ``mtllib``, one ``o`` per sub-mesh with its ``v``/``vt``/``vn``
and ``usemtl``, and ``f a/b/c`` faces with absolute 1-based indices. The MTL
uses the keys :mod:`wgpu_cars.scene.mtl` reads (Blender's, plus the PBR
extension): ``Kd Ks Ns Ke Ni d illum Pr Pm`` and ``map_Kd``,
``map_Bump -bm s`` (a tangent-space normal map), ``map_Ke``, and for a
packed ARM texture the same PNG in ``map_Ka``, ``map_Pr`` and ``map_Pm``
(the loader then samples it once, R = AO, G = roughness, B = metallic).

Loading the files back with :func:`wgpu_cars.scene.load_model` gives the same
sub-meshes and materials (names, scalars and maps), up to 8-bit rounding of
the textures and the printed precision of the vertices.
"""

from __future__ import annotations

import re
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from .material import Material
from .model import Model

_SAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def _safe(name: str) -> str:
    return _SAFE.sub("_", name).strip("_") or "unnamed"


def _resize(img: np.ndarray, size: int) -> np.ndarray:
    """Box-filter an (H,W,C) uint8 image down to at most ``size`` on its long side (power-of-two factors)."""
    a = img
    while max(a.shape[:2]) > size and a.shape[0] % 2 == 0 and a.shape[1] % 2 == 0:
        h, w = a.shape[:2]
        a = np.rint(a.reshape(h // 2, 2, w // 2, 2, -1).astype(np.float32).mean(axis=(1, 3))).astype(np.uint8)
    return a


def _rows(prefix: str, a: np.ndarray, fmt: str) -> str:
    """Vectorised ``prefix x y z`` lines (numpy formats the whole block at once)."""
    if not len(a):
        return ""
    cols = a.shape[1]
    pattern = prefix + " " + " ".join([fmt] * cols)
    return "\n".join(pattern % tuple(r) for r in a.tolist()) + "\n"


class _TextureWriter:
    """Writes each distinct image once, named after the material and slot that first uses it."""

    def __init__(self, folder: Path, size: int):
        self.folder = folder
        self.size = size
        self.files: dict = {}  # (image id, channel or None) -> file name

    def write(self, image: np.ndarray, stem: str, channel: int | None = None) -> str:
        key = (id(image), channel)
        if key in self.files:
            return self.files[key]

        img = image if channel is None else image[:, :, channel : channel + 1]
        img = _resize(np.ascontiguousarray(img), self.size)
        if img.ndim == 3 and img.shape[2] == 1:
            img = img[:, :, 0]
        name = f"{_safe(stem)}.png"
        iio.imwrite(self.folder / name, img)
        self.files[key] = name
        return name


def _mtl_block(mat: Material, name: str, tex: _TextureWriter) -> list[str]:
    r, g, b = (float(x) for x in mat.base_color[:3])
    ke = np.asarray(mat.emissive, dtype=np.float64) * mat.emissive_strength
    lines = [
        f"newmtl {name}",
        f"Ns {(1.0 - mat.roughness) ** 2 * 1000.0:.6f}",  # Blender's roughness -> specular exponent
        "Ka 1.000000 1.000000 1.000000",
        f"Kd {r:.6f} {g:.6f} {b:.6f}",
        "Ks 0.500000 0.500000 0.500000",
        f"Ke {ke[0]:.6f} {ke[1]:.6f} {ke[2]:.6f}",
        "Ni 1.450000",
        f"d {mat.fallback_opacity:.6f}",  # a transmissive material as the coverage it falls back to (MTL has no transmission)
        "illum 2",
        f"Pr {mat.roughness:.6f}",
        f"Pm {mat.metallic:.6f}",
    ]
    if mat.clearcoat is not None:  # the PBR extension's coat (Blender's importer reads it as its coat weight and roughness)
        lines += [f"Pc {mat.clearcoat.factor:.6f}", f"Pcr {mat.clearcoat.roughness:.6f}"]
    if mat.sheen is not None:
        lines.append(f"Ps {max(mat.sheen.color):.6f}")
    t = mat.textures
    stem = _safe(name)
    if "base_color" in t:
        opts = ""
        if tuple(mat.uv_scale) != (1.0, 1.0) or tuple(mat.uv_offset) != (0.0, 0.0):
            opts = f"-s {mat.uv_scale[0]:g} {mat.uv_scale[1]:g} -o {mat.uv_offset[0]:g} {mat.uv_offset[1]:g} "
        lines.append(f"map_Kd {opts}{tex.write(t['base_color'].image, stem + '_albedo')}")
    if "normal" in t:
        lines.append(f"map_Bump -bm {mat.normal_scale:.6f} {tex.write(t['normal'].image, stem + '_normal')}")
    if "emissive" in t:
        lines.append(f"map_Ke {tex.write(t['emissive'].image, stem + '_emissive')}")
    arm = [t.get(k) for k in ("ao", "roughness", "metallic")]
    if all(arm) and [a.channel for a in arm] == [0, 1, 2] and len({id(a.image) for a in arm}) == 1 and arm[0].image.shape[2] >= 3:
        f = tex.write(arm[0].image, stem + "_arm")
        lines += [f"map_Ka {f}", f"map_Pr {f}", f"map_Pm {f}"]
    else:  # separate grey maps, one channel each
        for slot, key in (("ao", "map_Ka"), ("roughness", "map_Pr"), ("metallic", "map_Pm")):
            ref = t.get(slot)
            if ref is not None:
                ch = ref.channel if ref.image.ndim == 3 and ref.image.shape[2] > 1 else None
                lines.append(f"{key} {tex.write(ref.image, f'{stem}_{slot}', ch)}")
    return lines


def export_obj(model: Model, folder, name: str | None = None, texture_size: int = 256) -> Path:
    """Write ``<folder>/<name>.obj``, ``<name>.mtl`` and the PNG textures; returns the OBJ path.

    Textures larger than ``texture_size`` are box-filtered down. Positions are
    written with 4 decimals (0.1 mm), UVs with 4 and normals with 3.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    name = _safe(name or model.name)
    tex = _TextureWriter(folder, texture_size)

    # unique material names, in first-use order
    mat_names: dict[int, str] = {}
    taken: set[str] = set()
    for sm in model.submeshes:
        if sm.material in mat_names:
            continue
        base = _safe(model.materials[sm.material].name)
        n, k = base, 1
        while n in taken:
            k += 1
            n = f"{base}.{k:03d}"  # Blender's duplicate suffix
        taken.add(n)
        mat_names[sm.material] = n

    mtl = [f"# wgpu-cars procedural asset: {name}", f"# Material Count: {len(mat_names)}", ""]
    for idx, n in mat_names.items():
        mtl += _mtl_block(model.materials[idx], n, tex) + [""]
    (folder / f"{name}.mtl").write_text("\n".join(mtl), encoding="utf-8")

    out = [f"# wgpu-cars procedural asset: {name}", f"mtllib {name}.mtl"]
    base = 0
    used: set[str] = set()
    for sm in model.submeshes:
        m = sm.mesh
        oname = _safe(sm.name)
        while oname in used:
            oname += "_"
        used.add(oname)
        uv = m.uvs.astype(np.float64).copy()
        uv[:, 1] = 1.0 - uv[:, 1]  # back to OBJ's v-up convention
        out.append(f"o {oname}")
        block = (_rows("v", m.positions.astype(np.float64), "%.4f") + _rows("vt", uv, "%.4f")
                 + _rows("vn", m.normals.astype(np.float64), "%.3f"))
        out.append(block.rstrip("\n"))
        out.append(f"usemtl {mat_names[sm.material]}")
        out.append("s 1")
        f = m.indices.astype(np.int64) + base + 1
        out.append("\n".join(f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}" for a, b, c in f.tolist()))
        base += m.vertex_count
    path = folder / f"{name}.obj"
    path.write_text("\n".join(out) + "\n", encoding="utf-8")
    return path
