"""Image-based lighting precomputed on the GPU, cached in memory and on disk.

From the environment cube (:mod:`wgpu_cars.passes.environment`):

* ``generate_irradiance``: a small cube of cosine-convolved radiance (E / pi),
  a quadrature over every texel of a small mip of the environment;
* ``generate_prefilter``: a cube whose mip m holds GGX-filtered radiance for
  roughness (m / (mips - 1))^1.5: importance-sampled with filtered importance
  sampling for narrow lobes, a quadrature over a small environment mip for
  wide ones (roughness >= 0.4);
* ``generate_brdf_lut``: the split-sum (A, B) table, rg16float.

The original made these offline with cmft Studio. Here they are made at load
time and stored under the user cache directory (``$XDG_CACHE_HOME`` or
``~/.cache``, ``wgpu-cars/ibl``), keyed by a hash of the environment's pixels
and the settings, so a second run with the same environment skips the
compute entirely. The LUT depends only on its own settings and is cached
separately. Entries are checked on load (format version, shapes, dtypes,
checksums, finite values) and a bad one is a warning, then recomputed and
rewritten; the folder is kept under a size cap (:mod:`wgpu_cars.cache`).
"""

from __future__ import annotations

import functools
import hashlib
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import wgpu

from .. import cache as disk
from ..cache import default_cache_dir
from ..gpu import bindings as B
from ..gpu import shaders
from ..gpu import textures as T
from ..gpu.pipelines import ComputeProgram
from ..gpu.uniforms import Struct
from .shading import LEVEL_EXPONENT  # the prefiltered cube's level layout, which the shading passes read

# part of every key; 2: entries carry a format record and checksums (wgpu_cars.cache); 3: the keys also hash the IBL
# shaders and the quadrature plan (cache_version)
CACHE_VERSION = 3
# the shaders whose output the disk cache stores: a change to any of them (or to what they include) changes the key
MAP_SHADERS = ("passes/equirect_to_cube.wgsl", "passes/mipgen.wgsl", "passes/ibl_irradiance.wgsl", "passes/ibl_prefilter.wgsl")
LUT_SHADERS = ("passes/ibl_brdf_lut.wgsl",)
CUBE_FORMAT = "rgba16float"
LUT_FORMAT = "rg16float"

# env_size: face size of mip 0
IBL = Struct("IBLParams", [("env_size", "f32"), ("env_max_mip", "f32"), ("first_face", "u32"), ("roughness", "f32")])

CUBE_GROUP = B.BindGroupSpec("ibl_cube", [B.uniform("u_ibl", IBL, B.CS), B.texture("t_env", dim="cube", visibility=B.CS),
                                          B.sampler("smp_linear", visibility=B.CS), B.storage_texture("st_out", CUBE_FORMAT, "2d-array")])
LUT_GROUP = B.BindGroupSpec("ibl_lut", [B.storage_texture("st_lut", "rg32float")])


def irradiance_program(samples: int, quadrature: int = 0) -> ComputeProgram:
    return ComputeProgram.create("passes/ibl_irradiance.wgsl", [CUBE_GROUP], constants={"SAMPLES": samples, "QUADRATURE": quadrature})


def irradiance_quadrature(samples: int, env_size: int) -> int:
    """The environment face size S the irradiance integrates over texel by texel: the smallest power of two
    with 6 S^2 >= samples (at most the environment's own size)."""
    s = 4
    while 6 * s * s < samples and s < env_size:
        s *= 2
    return min(s, env_size)


def prefilter_program(samples: int, quadrature: int = 0) -> ComputeProgram:
    return ComputeProgram.create("passes/ibl_prefilter.wgsl", [CUBE_GROUP], constants={"SAMPLES": samples, "QUADRATURE": quadrature})


# prefilter levels of at least this roughness are integrated texel by texel over the environment's
# QUADRATURE_SIZE^2 mip (ibl_prefilter.wgsl): wide lobes, for which a few hundred importance samples
# hit a small bright window a handful of times. The lobe at roughness 0.4 spans about 8 texels of it.
QUADRATURE_ROUGHNESS = 0.4
QUADRATURE_SIZE = 32


def prefilter_quadrature(roughness: float, env_size: int) -> int:
    """The environment face size a prefilter level of this roughness integrates over; 0: importance sampling."""
    return min(QUADRATURE_SIZE, env_size) if roughness >= QUADRATURE_ROUGHNESS - 1e-6 else 0


def lut_program(samples: int) -> ComputeProgram:
    return ComputeProgram.create("passes/ibl_brdf_lut.wgsl", [LUT_GROUP], constants={"SAMPLES": samples})




def prefilter_level_roughness(m: int, mips: int) -> float:
    return (m / (mips - 1)) ** LEVEL_EXPONENT if mips > 1 else 0.0


def prefilter_mip_count(size: int) -> int:
    """Mips of the prefiltered cube: 6 levels (128 -> 4 texels), fewer for tiny cubes."""
    return max(1, min(T.mip_count(size, size), 6))


@functools.cache
def cache_version(names: tuple) -> str:
    """CACHE_VERSION and a hash of the named shaders (includes resolved) and of the Python choices that shape their
    output (the quadrature plan): the disk cache key changes whenever the computation does."""
    plan = f"{QUADRATURE_ROUGHNESS}:{QUADRATURE_SIZE}:{LEVEL_EXPONENT}:{irradiance_quadrature(6144, 1 << 20)}"
    h = hashlib.sha256(f"{CACHE_VERSION}:{plan}".encode())
    for name in names:
        h.update(shaders.load(name).text.encode())
    return f"{CACHE_VERSION}.{h.hexdigest()[:12]}"


@dataclass
class IBLMaps:
    irradiance: object  # cube texture
    prefilter: object  # cube texture with mips
    lut: object  # 2D rg16float
    prefilter_mips: int
    source: str  # "computed" | "memory" | "disk"
    ms: float


def _sync(device):
    """Wait for the queue: reading back a tiny buffer waits for all prior work."""
    buf = device.create_buffer(size=4, usage=wgpu.BufferUsage.COPY_SRC)
    device.queue.read_buffer(buf)


class IBLCache:
    """Makes, caches and reloads IBL maps. ``precompute_runs`` counts GPU precomputes (tests)."""

    def __init__(self, device, cache_dir: Path | None | bool = None):
        self.device = device
        if cache_dir is False:
            self.cache_dir = None
        else:
            self.cache_dir = Path(cache_dir) if cache_dir else default_cache_dir()
        self._memory: dict = {}
        self._luts: dict = {}
        self.precompute_runs = 0
        self.lut_runs = 0
        self.progress = None  # callable(fraction, label) for long precomputes (the CLI sets one)
        self._done, self._work = 0, 1

    # -- keys ----------------------------------------------------------------
    @staticmethod
    def env_key(env, s) -> str:
        i = s.ibl
        h = hashlib.sha256(f"v{cache_version(MAP_SHADERS)}:{env.content_hash}:{s.environment.cube_size}:"
                           f"{i.irradiance_size}:{i.irradiance_samples}:{i.prefilter_size}:{i.prefilter_samples}".encode())
        return h.hexdigest()[:32]

    @staticmethod
    def lut_key(s) -> str:
        return f"lut-v{cache_version(LUT_SHADERS)}-{s.ibl.lut_size}-{s.ibl.lut_samples}"

    # -- entry point -------------------------------------------------------------
    def get(self, env, env_cube, s) -> IBLMaps:
        t0 = time.perf_counter()
        key = self.env_key(env, s)
        lut = self._lut(s)
        hit = self._memory.get(key)
        if hit is not None:
            irr, pre, mips = hit
            return IBLMaps(irr, pre, lut, mips, "memory", (time.perf_counter() - t0) * 1e3)
        loaded = self._load(key, s, env)
        if loaded is not None:
            irr, pre, mips = loaded
            source = "disk"
        else:
            i = s.ibl
            # progress in units of samples taken, over both maps
            work = 6 * i.irradiance_size ** 2 * i.irradiance_samples + sum(
                6 * max(1, i.prefilter_size >> m) ** 2 * i.prefilter_samples for m in range(prefilter_mip_count(i.prefilter_size)))
            self._done, self._work = 0, work
            irr = self.generate_irradiance(env_cube, i.irradiance_size, i.irradiance_samples)
            pre = self.generate_prefilter(env_cube, i.prefilter_size, i.prefilter_samples)
            mips = pre.mip_level_count
            self.precompute_runs += 1
            source = "computed"
            self._store(key, irr, pre, made_from=disk.environment_record(env, "IBL irradiance and prefiltered maps"))
        self._memory[key] = (irr, pre, mips)
        return IBLMaps(irr, pre, lut, mips, source, (time.perf_counter() - t0) * 1e3)

    def _report(self, fraction, label):
        if self.progress is not None:
            self.progress(fraction, label)

    # -- GPU generation ------------------------------------------------------------
    def _cube(self, size, mips, label):
        usage = (wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.STORAGE_BINDING
                 | wgpu.TextureUsage.COPY_SRC | wgpu.TextureUsage.COPY_DST)
        return T.create(self.device, (size, size), CUBE_FORMAT, usage, mips=mips, layers=6, label=label)

    def _dispatch_cube(self, prog, env_cube, out, mip, roughness, label, samples):
        dev = self.device
        env_size = env_cube.width
        size = max(1, out.width >> mip)
        smp = T.linear_sampler(dev)
        env_view = env_cube.create_view(dimension="cube")
        for face in range(6):  # one face per submit: keeps each submission short and lets progress advance
            ubuf = dev.create_buffer_with_data(
                data=IBL.pack(env_size=env_size, env_max_mip=env_cube.mip_level_count - 1, first_face=face, roughness=roughness),
                usage=wgpu.BufferUsage.UNIFORM)
            bg = CUBE_GROUP.create(dev, {"u_ibl": ubuf, "t_env": env_view, "smp_linear": smp,
                                         "st_out": out.create_view(dimension="2d-array", base_mip_level=mip, mip_level_count=1,
                                                                   base_array_layer=face, array_layer_count=1)})
            n = (size + 7) // 8  # 8x8 workgroups
            prog.run(dev, bg, (n, n, 1), label)
            if self.progress is not None:
                _sync(dev)
                self._done += size * size * samples
                self._report(self._done / max(self._work, 1), label)

    def generate_irradiance(self, env_cube, size: int, samples: int):
        out = self._cube(size, 1, "ibl_irradiance")
        prog = irradiance_program(samples, irradiance_quadrature(samples, env_cube.width))
        self._dispatch_cube(prog, env_cube, out, 0, 0.0, "irradiance", samples)
        return out

    def generate_prefilter(self, env_cube, size: int, samples: int):
        mips = prefilter_mip_count(size)
        out = self._cube(size, mips, "ibl_prefilter")
        for m in range(mips):
            roughness = prefilter_level_roughness(m, mips)
            prog = prefilter_program(samples, prefilter_quadrature(roughness, env_cube.width))
            self._dispatch_cube(prog, env_cube, out, m, roughness, f"prefilter mip {m}", samples)
        return out

    def generate_brdf_lut(self, size: int, samples: int):
        dev = self.device
        # computed in rg32float (storage), stored rg16float for filtering everywhere
        tmp = T.create(dev, (size, size), "rg32float", wgpu.TextureUsage.STORAGE_BINDING | wgpu.TextureUsage.COPY_SRC, label="brdf_lut_f32")
        bg = LUT_GROUP.create(dev, {"st_lut": tmp.create_view()})
        n = (size + 7) // 8  # 8x8 workgroups
        lut_program(samples).run(dev, bg, (n, n, 1), "brdf_lut")
        data = T.read(dev, tmp)
        tmp.destroy()
        self.lut_runs += 1
        return data  # (size, size, 2) float32

    def _lut(self, s):
        key = self.lut_key(s)
        tex = self._luts.get(key)
        if tex is not None:
            return tex
        data = None
        path = self.cache_dir / f"{key}.npz" if self.cache_dir else None
        if path is not None:
            entry = disk.load_entry(path, {"lut": ((s.ibl.lut_size, s.ibl.lut_size, 2), np.float32)})
            data = None if entry is None else entry["lut"]
        if data is None:
            data = self.generate_brdf_lut(s.ibl.lut_size, s.ibl.lut_samples)
            if path is not None:
                self._save(path, {"lut": np.ascontiguousarray(data, dtype=np.float32)}, {"what": "BRDF LUT (no environment)"})
        tex = T.upload(self.device, data.astype(np.float32), LUT_FORMAT, mips=False, label="brdf_lut")
        self._luts[key] = tex
        return tex

    # -- disk cache ------------------------------------------------------------------
    def _store(self, key, irr, pre, made_from=None):
        if self.cache_dir is None:
            return
        arrays = {"irradiance": np.stack([T.read(self.device, irr, 0, f) for f in range(6)]).astype(np.float16)}
        for m in range(pre.mip_level_count):
            arrays[f"prefilter{m}"] = np.stack([T.read(self.device, pre, m, f) for f in range(6)]).astype(np.float16)
        self._save(self.cache_dir / f"{key}.npz", arrays, made_from)

    def _save(self, path: Path, arrays: dict, made_from=None) -> None:
        """Write an entry (atomically), then keep the folder under its size cap."""
        if disk.save_entry(path, arrays, made_from):
            disk.prune(self.cache_dir, keep=[path])

    @staticmethod
    def expected_arrays(s) -> dict:
        """``{name: (shape, dtype)}`` of an environment entry for settings ``s``: what a valid file holds."""
        i = s.ibl
        out = {"irradiance": ((6, i.irradiance_size, i.irradiance_size, 4), np.float16)}
        for m in range(prefilter_mip_count(i.prefilter_size)):
            size = max(1, i.prefilter_size >> m)
            out[f"prefilter{m}"] = ((6, size, size, 4), np.float16)
        return out

    def _load(self, key, s, env=None):
        if self.cache_dir is None:
            return None
        made_from = disk.environment_record(env, "IBL irradiance and prefiltered maps") if env is not None else None
        entry = disk.load_entry(self.cache_dir / f"{key}.npz", self.expected_arrays(s), made_from)
        if entry is None:
            return None  # absent, or broken (a warning said so): recomputed and rewritten
        irr_data = entry["irradiance"]
        mips = prefilter_mip_count(s.ibl.prefilter_size)
        pre_data = [entry[f"prefilter{m}"] for m in range(mips)]
        irr = self._cube(irr_data.shape[1], 1, "ibl_irradiance")
        self._upload_cube(irr, [irr_data])
        pre = self._cube(pre_data[0].shape[1], mips, "ibl_prefilter")
        self._upload_cube(pre, pre_data)
        return irr, pre, mips

    def _upload_cube(self, tex, mip_arrays):
        for m, faces in enumerate(mip_arrays):
            size = faces.shape[1]
            for f in range(6):
                self.device.queue.write_texture({"texture": tex, "mip_level": m, "origin": (0, 0, f)},
                                                np.ascontiguousarray(faces[f].astype(np.float16)),
                                                {"offset": 0, "bytes_per_row": size * 8, "rows_per_image": size}, (size, size, 1))

