"""The environment cubemap: equirect -> cube on the GPU (compute), or 6 faces uploaded.

This runs once per environment and size, at load time, not per frame; the
result is cached by the environment's content hash, in memory and on disk
(:func:`load_or_build`, beside the IBL maps: a warm start then compiles
neither the conversion nor the mip pipelines). The cube has a full mip chain
(box-filtered) so the skybox and later the IBL prefilter can read lower
levels.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import wgpu

from .. import cache as disk
from ..gpu import bindings as B
from ..gpu import textures as T
from ..gpu.pipelines import ComputeProgram
from .ibl import cache_version

CUBE_FORMAT = "rgba16float"

EQUIRECT_GROUP = B.BindGroupSpec(
    "equirect_to_cube",
    [B.texture("t_equirect", visibility=B.CS), B.sampler("smp_equirect", visibility=B.CS),
     B.storage_texture("st_cube", CUBE_FORMAT, "2d-array")],
)
EQUIRECT_PROGRAM = ComputeProgram.create("passes/equirect_to_cube.wgsl", [EQUIRECT_GROUP])


def _pow2_at_most(n: int) -> int:
    p = 1
    while p * 2 <= n:
        p *= 2
    return p


def cube_size_for(env, requested: int) -> int:
    if env.kind == "cubemap":
        return env.faces[0].shape[0]
    # a face spans 90 degrees of the 360-degree equirect width
    return max(16, min(_pow2_at_most(max(16, env.image.shape[1] // 4)), requested))


def build_cube(device, env, requested_size: int = 512, limit: int = 16384):
    """A (size x size x 6) rgba16float cube texture with mips."""
    size = min(cube_size_for(env, requested_size), limit)
    mips = T.mip_count(size, size)
    usage = (wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.STORAGE_BINDING | wgpu.TextureUsage.RENDER_ATTACHMENT
             | wgpu.TextureUsage.COPY_DST | wgpu.TextureUsage.COPY_SRC)
    cube = T.create(device, (size, size), CUBE_FORMAT, usage, mips=mips, layers=6, label=f"env_cube:{env.source[:40]}")
    if env.kind == "cubemap":
        for layer, face in enumerate(env.faces):
            f = face if face.shape[0] == size else face[:size, :size]
            data = np.concatenate([f, np.ones(f.shape[:2] + (1,), np.float32)], axis=2).astype(np.float16)
            device.queue.write_texture({"texture": cube, "mip_level": 0, "origin": (0, 0, layer)}, np.ascontiguousarray(data),
                                       {"offset": 0, "bytes_per_row": size * 8, "rows_per_image": size}, (size, size, 1))
    else:
        img = np.clip(env.image, 0.0, 65504.0)
        src = T.upload(device, np.concatenate([img, np.ones(img.shape[:2] + (1,), np.float32)], axis=2), "rgba16float", mips=False,
                       label="equirect", limit=limit)
        smp = device.create_sampler(address_mode_u="repeat", address_mode_v="clamp-to-edge", mag_filter="linear", min_filter="linear")
        bg = EQUIRECT_GROUP.create(device, {"t_equirect": src.create_view(), "smp_equirect": smp,
                                            "st_cube": cube.create_view(dimension="2d-array", base_mip_level=0, mip_level_count=1)})
        n = (size + 7) // 8  # 8x8 workgroups, one layer per face
        EQUIRECT_PROGRAM.run(device, bg, (n, n, 6), "equirect_to_cube")
    T.generate_mips(device, cube, layer_count=6)
    return cube


_SHADERS = ("passes/equirect_to_cube.wgsl", "passes/mipgen.wgsl")


def cube_key(env, requested_size: int, limit: int) -> str:
    """The disk-cache name of an environment's cube: its content, the size asked for and the shaders that make it."""
    return f"envcube-{cache_version(_SHADERS)}-{env.content_hash[:24]}-{min(cube_size_for(env, requested_size), limit)}"


def load_or_build(device, env, requested_size: int, limit: int, cache_dir: Path | None):
    """The environment cube from the disk cache, or built (and then stored there)."""
    size = min(cube_size_for(env, requested_size), limit)
    mips = T.mip_count(size, size)
    path = Path(cache_dir) / f"{cube_key(env, requested_size, limit)}.npz" if cache_dir else None
    expect = {f"mip{m}": ((6, max(1, size >> m), max(1, size >> m), 4), np.float16) for m in range(mips)}
    entry = disk.load_entry(path, expect, disk.environment_record(env, "environment cube")) if path is not None else None
    if entry is not None:
        usage = wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.STORAGE_BINDING | wgpu.TextureUsage.RENDER_ATTACHMENT | \
            wgpu.TextureUsage.COPY_DST | wgpu.TextureUsage.COPY_SRC
        cube = T.create(device, (size, size), CUBE_FORMAT, usage, mips=mips, layers=6, label=f"env_cube:{env.source[:40]}")
        for m in range(mips):
            faces = entry[f"mip{m}"]
            n = faces.shape[1]
            for f in range(6):
                device.queue.write_texture({"texture": cube, "mip_level": m, "origin": (0, 0, f)}, np.ascontiguousarray(faces[f]),
                                           {"offset": 0, "bytes_per_row": n * 8, "rows_per_image": n}, (n, n, 1))
        return cube
    cube = build_cube(device, env, requested_size, limit)
    if path is not None:
        arrays = {f"mip{m}": np.stack([T.read(device, cube, m, f) for f in range(6)]).astype(np.float16) for m in range(mips)}
        if disk.save_entry(path, arrays, disk.environment_record(env, "environment cube")):
            disk.prune(path.parent, keep=[path])
    return cube
