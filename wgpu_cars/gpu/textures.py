"""Textures: creation, uploads with GPU mip generation, readback to numpy, PNG.

Readback pads rows to 256 bytes (WebGPU's ``bytes_per_row`` rule for
buffer copies) and strips the padding in numpy.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import wgpu

from .. import output
from . import bindings as B
from .pipelines import RenderProgram

U = wgpu.TextureUsage

# format -> (bytes per texel, numpy dtype, channels)
FORMAT_INFO = {
    "rgba8unorm": (4, np.uint8, 4),
    "rgba8unorm-srgb": (4, np.uint8, 4),
    "bgra8unorm": (4, np.uint8, 4),
    "bgra8unorm-srgb": (4, np.uint8, 4),
    "rg8unorm": (2, np.uint8, 2),
    "r8unorm": (1, np.uint8, 1),
    "rgba16float": (8, np.float16, 4),
    "rg16float": (4, np.float16, 2),
    "r16float": (2, np.float16, 1),
    "rgba32float": (16, np.float32, 4),
    "rg32float": (8, np.float32, 2),
    "r32float": (4, np.float32, 1),
    "depth32float": (4, np.float32, 1),
    "rgba32uint": (16, np.uint32, 4),
    "r32uint": (4, np.uint32, 1),
}

HALF_MAX = 65504.0


def mip_count(width: int, height: int) -> int:
    return int(math.floor(math.log2(max(width, height, 1)))) + 1


def create(device, size, fmt, usage, mips=1, layers=1, label="", dimension="2d"):
    w, h = int(size[0]), int(size[1])
    if w < 1 or h < 1:
        raise ValueError(f"texture {label!r}: size must be at least 1x1, got {w}x{h}")
    return device.create_texture(label=label, size=(w, h, layers), format=fmt, usage=usage, mip_level_count=mips, dimension=dimension)


def _fit_to_limit(arr: np.ndarray, limit: int, name: str) -> np.ndarray:
    h, w = arr.shape[:2]
    if max(h, w) <= limit:
        return arr
    factor = int(math.ceil(max(h, w) / limit))
    warnings.warn(f"{name}: {w}x{h} is larger than the device limit {limit}; downscaled by {factor}", stacklevel=3)
    h2, w2 = h // factor, w // factor
    a = arr[: h2 * factor, : w2 * factor].astype(np.float32)
    a = a.reshape(h2, factor, w2, factor, -1).mean(axis=(1, 3))
    return a.astype(arr.dtype) if arr.dtype != np.uint8 else np.clip(np.rint(a), 0, 255).astype(np.uint8)


def to_rgba(arr: np.ndarray) -> np.ndarray:
    """(H,W), (H,W,1..4) -> (H,W,4); missing alpha becomes opaque."""
    a = np.asarray(arr)
    if a.ndim == 2:
        a = a[:, :, None]
    c = a.shape[2]
    one = 255 if a.dtype == np.uint8 else 1.0
    if c == 1:
        a = np.concatenate([a, a, a, np.full_like(a, one)], axis=2)
    elif c == 2:  # grey + alpha
        a = np.concatenate([a[:, :, :1]] * 3 + [a[:, :, 1:2]], axis=2)
    elif c == 3:
        a = np.concatenate([a, np.full_like(a[:, :, :1], one)], axis=2)
    elif c > 4:
        a = a[:, :, :4]
    return np.ascontiguousarray(a)


def upload(device, arr: np.ndarray, fmt="rgba8unorm", mips=True, label="", limit=None, usage=0):
    """Upload an (H,W,C) image; uint8 for 8-bit formats, float for float formats."""
    arr = to_rgba(arr) if FORMAT_INFO[fmt][2] == 4 else np.ascontiguousarray(arr)
    if limit:
        arr = _fit_to_limit(arr, limit, label or "texture")
    h, w = arr.shape[:2]
    bpp, dtype, _ = FORMAT_INFO[fmt]
    data = np.ascontiguousarray(arr.astype(dtype, copy=False))
    n = mip_count(w, h) if mips else 1
    tex = create(device, (w, h), fmt, U.TEXTURE_BINDING | U.COPY_DST | (U.RENDER_ATTACHMENT if n > 1 else 0) | usage, mips=n, label=label)
    device.queue.write_texture({"texture": tex, "mip_level": 0, "origin": (0, 0, 0)}, data,
                               {"offset": 0, "bytes_per_row": w * bpp, "rows_per_image": h}, (w, h, 1))
    if n > 1:
        generate_mips(device, tex)
    return tex


_MIP_GROUP = B.BindGroupSpec("mipgen", [B.texture("t_src"), B.sampler("smp_linear")])


# the formats generate_mips runs on: material maps (linear and sRGB) and the environment cube
MIP_FORMATS = ("rgba8unorm", "rgba8unorm-srgb", "rgba16float")


def mip_program(fmt: str) -> RenderProgram:
    """The mip generator's program for a texture format (also listed by ``wgpu-cars validate``)."""
    return RenderProgram.create("passes/mipgen.wgsl", [_MIP_GROUP], targets=[fmt], vs_entry="vs_fullscreen")


def generate_mips(device, tex, layer_count: int = 1) -> None:
    """Fill mips 1..N-1 from mip 0 with a 2x2 box filter on the GPU.

    For sRGB formats the views decode on read and encode on write, so the
    average is taken in linear light, as it must be.
    """
    pipe = mip_program(tex.format).pipeline(device)
    smp = linear_sampler(device)
    enc = device.create_command_encoder(label="mipgen")
    dim = "2d"
    for layer in range(layer_count):
        for level in range(1, tex.mip_level_count):
            src = tex.create_view(base_mip_level=level - 1, mip_level_count=1, base_array_layer=layer, array_layer_count=1, dimension=dim)
            dst = tex.create_view(base_mip_level=level, mip_level_count=1, base_array_layer=layer, array_layer_count=1, dimension=dim)
            bg = _MIP_GROUP.create(device, {"t_src": src, "smp_linear": smp})
            rp = enc.begin_render_pass(color_attachments=[{"view": dst, "load_op": "clear", "store_op": "store",
                                                           "clear_value": (0, 0, 0, 0)}])
            rp.set_pipeline(pipe)
            rp.set_bind_group(0, bg)
            rp.draw(3)
            rp.end()
    device.queue.submit([enc.finish()])


_SAMPLERS: dict = {}


def _sampler(device, key, **kw):
    k = (id(device), key)
    s = _SAMPLERS.get(k)
    if s is None:
        s = device.create_sampler(label=key, **kw)
        _SAMPLERS[k] = s
    return s


def linear_sampler(device):
    return _sampler(device, "linear_clamp", mag_filter="linear", min_filter="linear", mipmap_filter="linear")


def repeat_sampler(device, anisotropy: int = 1):
    kw = dict(address_mode_u="repeat", address_mode_v="repeat", address_mode_w="repeat", mag_filter="linear", min_filter="linear",
              mipmap_filter="linear")
    if anisotropy > 1:
        kw["max_anisotropy"] = anisotropy
    return _sampler(device, f"linear_repeat_aniso{anisotropy}", **kw)


def material_sampler(device, smp, anisotropy: int = 1):
    """The wgpu sampler of a material map's :class:`~wgpu_cars.scene.material.Sampler` (glTF wrap and filters),
    one per distinct sampler and anisotropy, cached. The default Sampler is :func:`repeat_sampler`.

    ``mipmaps`` False (glTF minFilter NEAREST or LINEAR) clamps the level of detail to the base level.
    WebGPU allows anisotropy only with linear filters everywhere, so it applies to those samplers only.
    """
    linear = smp.mag_filter == smp.min_filter == smp.mipmap_filter == "linear" and smp.mipmaps
    if smp.wrap_u == smp.wrap_v == "repeat" and linear:
        return repeat_sampler(device, anisotropy)
    kw = dict(address_mode_u=smp.wrap_u, address_mode_v=smp.wrap_v, address_mode_w="repeat", mag_filter=smp.mag_filter,
              min_filter=smp.min_filter, mipmap_filter=smp.mipmap_filter)
    if not smp.mipmaps:
        kw["lod_max_clamp"] = 0.0
    aniso = anisotropy if linear and anisotropy > 1 else 1
    if aniso > 1:
        kw["max_anisotropy"] = aniso
    key = (f"material_{smp.wrap_u}_{smp.wrap_v}_{smp.mag_filter}_{smp.min_filter}_{smp.mipmap_filter}_"
           f"{'mips' if smp.mipmaps else 'base'}_aniso{aniso}")
    return _sampler(device, key, **kw)


def nearest_sampler(device):
    return _sampler(device, "nearest_clamp", mag_filter="nearest", min_filter="nearest", mipmap_filter="nearest")


def comparison_sampler(device, filtered: bool = True):
    # Standard-Z shadow maps: a texel passes when the receiver is nearer. Linear
    # filtering makes each comparison tap a bilinear 2x2 PCF on hardware.
    f = "linear" if filtered else "nearest"
    return _sampler(device, f"shadow_compare_{f}", mag_filter=f, min_filter=f, compare="less-equal")


def read(device, tex, mip: int = 0, layer: int = 0, aspect: str = "all") -> np.ndarray:
    """Copy one mip/layer to a buffer (rows padded to 256 bytes) and return (H,W,C) numpy."""
    fmt = tex.format
    bpp, dtype, ch = FORMAT_INFO[fmt]
    w = max(1, tex.width >> mip)
    h = max(1, tex.height >> mip)
    row = w * bpp
    padded = (row + 255) // 256 * 256
    buf = device.create_buffer(size=padded * h, usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ)
    enc = device.create_command_encoder(label="readback")
    src = {"texture": tex, "mip_level": mip, "origin": (0, 0, layer)}
    if fmt.startswith("depth"):
        src["aspect"] = "depth-only"
    enc.copy_texture_to_buffer(src, {"buffer": buf, "offset": 0, "bytes_per_row": padded, "rows_per_image": h}, (w, h, 1))
    device.queue.submit([enc.finish()])
    buf.map_sync(wgpu.MapMode.READ)
    raw = np.frombuffer(buf.read_mapped(), dtype=np.uint8).reshape(h, padded)[:, :row]
    buf.unmap()
    buf.destroy()
    out = np.ascontiguousarray(raw).view(dtype).reshape(h, w, ch)
    return out.astype(np.float32) if dtype == np.float16 else out


def save_png(path, rgba: np.ndarray) -> Path:
    """An image file, format from the extension, written atomically (:func:`wgpu_cars.output.write_image`)."""
    return output.write_image(path, rgba)
