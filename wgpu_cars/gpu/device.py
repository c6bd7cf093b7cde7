"""The only module that requests a wgpu adapter or device.

Everything else asks :func:`get_gpu` for the shared :class:`GPU`. Importing this
module first makes the environment quiet: Mesa's Vulkan loader prints
``error: XDG_RUNTIME_DIR is invalid`` from C code when that variable is unset or
points at a directory it cannot use, so we point it at a private 0700 directory
before wgpu loads its native library.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field


def _quiet_runtime_dir() -> None:
    path = os.environ.get("XDG_RUNTIME_DIR")
    if path:
        try:
            st = os.stat(path)
            if stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid() and (st.st_mode & 0o077) == 0:
                return
        except OSError:
            pass
    private = tempfile.mkdtemp(prefix="wgpu-cars-xdg-")
    os.chmod(private, 0o700)
    os.environ["XDG_RUNTIME_DIR"] = private


_quiet_runtime_dir()

import wgpu  # noqa: E402  (must come after the environment fix above)
from wgpu.backends.wgpu_native.extras import set_instance_extras  # noqa: E402

from ..errors import NoAdapterError  # noqa: E402  (part of this module's API)


def _primary_backends_only() -> None:
    """Open only the full backends (Vulkan, Metal, D3D12): opening OpenGL as well costs 0.3 s of every start
    here, for an adapter wgpu-cars cannot use. Other backends are listed, when needed, by
    :func:`other_adapters`. A forced backend (``WGPU_BACKEND_TYPE``) keeps all, so it is found and named."""
    if os.environ.get("WGPU_BACKEND_TYPE", "").strip():
        return
    with contextlib.suppress(Exception):  # an instance exists already (something created it before us): it keeps its backends
        set_instance_extras(backends=["Primary"])


_primary_backends_only()


def _warm_cffi_types() -> int:
    """Parse, in one go, every C type string wgpu-py's backend passes to ``ffi.new``; returns how many.

    wgpu-py makes each C struct with ``ffi.new("WGPUXxx *")``, and cffi parses every new type string with pycparser,
    prefixed by a typedef line for each of wgpu.h's 432 type names: 40-90 ms per string on this project's 2-core
    host, and a frame of the built-in scene meets 54 of them, so a new process's first frame paid 2-4 s (which had
    been put down to lavapipe's first use of each pipeline). One parse of all of them costs about one string's.
    The strings are the literals of the backend's own source, spelled exactly as it spells them (cffi caches by the
    string); each is parsed as cffi parses one (a parameter of a dummy function) and stored where cffi keeps its
    parses (``ffi._parsed_types``). Only a speed-up: on any difference in wgpu-py's or cffi's internals it does nothing.
    """
    try:
        import re  # noqa: PLC0415
        from pathlib import Path  # noqa: PLC0415

        from wgpu.backends.wgpu_native import _api, _ffi, _helpers  # noqa: PLC0415

        ffi, parser = _ffi.ffi, _ffi.ffi._parser
        src = Path(_api.__file__).read_text() + Path(_helpers.__file__).read_text()
        declared = {k.split(" ", 1)[1] for k in parser._declarations if k.startswith("typedef ")}
        base = {"char", "float", "double", "int8_t", "uint8_t", "int16_t", "uint16_t", "int32_t", "uint32_t", "int64_t", "uint64_t",
                "intptr_t", "uintptr_t"}
        found = set()
        for lit in re.findall(r'"([A-Za-z_]\w*(?: ?\*| ?\[\])? ?)"', src):
            name = re.match(r"\w+", lit).group(0)
            if name not in declared and name not in base:
                continue
            found.add(lit if lit != name or name in base else f"{name} *")  # new_struct("WGPUXxx") makes "WGPUXxx *"
            if name in base:
                found.add(name)
        found.update(f for f in re.findall(r'"(void\([^"()]*\))"', src) if all(
            re.match(r"\w+", a.strip()).group(0) in declared | base | {"void"} for a in f[5:-1].split(",")))
        cdecls = sorted(c for c in found if c not in ffi._parsed_types)
        if not cdecls:
            return 0
        ast = parser._parse("void __dummy(\n" + ",\n".join(cdecls) + "\n);")[0]  # as cffi parses one: void __dummy(\n%s\n);
        params = ast.ext[-1].type.args.params
        if len(params) != len(cdecls):
            return 0
        with ffi._lock:
            for cdecl, node in zip(cdecls, params):
                tp = parser._get_type_and_quals(node.type)[0]
                raw = tp.is_raw_function
                if raw:
                    tp = tp.as_function_pointer()
                ffi._parsed_types.setdefault(cdecl, (ffi._get_cached_btype(tp), raw))
        return len(cdecls)
    except Exception:
        return 0


WARMED_CFFI_TYPES = _warm_cffi_types() if os.environ.get("WGPU_CARS_WARM_CFFI", "1") != "0" else 0

# Features we use when the adapter has them. Each one has a fallback path.
WANTED_FEATURES = (
    "timestamp-query",  # per-pass GPU timing; CPU fallback otherwise
    "timestamp-query-inside-passes",
    "float32-filterable",  # linear filtering of rg32float LUTs; rg16float otherwise
    "rg11b10ufloat-renderable",
)

# Backends with the full WebGPU feature set. wgpu-native also offers OpenGL (and GLES/WebGL), but as a
# "downlevel" backend: no storage textures of rg32float/rgba16float (the IBL and LUT compute passes), no
# textureLoad from depth textures; so an OpenGL adapter counts as no usable adapter, with one clear line.
FULL_BACKENDS = ("Vulkan", "Metal", "D3D12")
# high-performance preference: a real GPU before a software one
_TYPE_RANK = {"DiscreteGPU": 0, "IntegratedGPU": 1, "VirtualGPU": 2, "Unknown": 3, "CPU": 4}

# WGPU_CARS_ADAPTER=N: use the N-th hardware GPU (hardware_adapters(), modulo their count) instead of the best one;
# ignored where there is none (software Vulkan). Batch workers set it, one GPU each.
ADAPTER_ENV = "WGPU_CARS_ADAPTER"

INSTALL_FIX = ("install a Vulkan driver (Debian/Ubuntu: apt-get install mesa-vulkan-drivers, which is lavapipe, "
               "software Vulkan; Fedora: dnf install mesa-vulkan-drivers; Arch: pacman -S vulkan-swrast), "
               "or on macOS/Windows a GPU driver with Metal or D3D12; then run `wgpu-cars info`")


@dataclass
class GPU:
    adapter: object
    device: object
    features: frozenset
    limits: dict
    info: dict = field(default_factory=dict)

    @property
    def queue(self):
        return self.device.queue

    def has(self, feature: str) -> bool:
        return feature in self.features

    @property
    def is_software(self) -> bool:
        return is_software(self.info)


_GPU: GPU | None = None


def is_software(info: dict) -> bool:
    return str(info.get("adapter_type", "")).upper() == "CPU" or "llvmpipe" in str(info.get("device", ""))


def describe_adapter(info: dict) -> str:
    """``llvmpipe (LLVM 15.0.6, 256 bits) (CPU, OpenGL)``"""
    return (f"{info.get('device') or info.get('vendor') or 'unknown adapter'} "
            f"({info.get('adapter_type', '?')}, {info.get('backend_type', '?')})")


def usable(info: dict) -> tuple[bool, str]:
    """Whether wgpu-cars can run on an adapter, and why not."""
    backend = str(info.get("backend_type", ""))
    if backend not in FULL_BACKENDS:
        return False, (f"{backend or 'an unknown'} backend is a downlevel backend "
                       f"(wgpu-cars needs {', '.join(FULL_BACKENDS[:-1])} or {FULL_BACKENDS[-1]})")
    return True, ""


def adapters() -> list:
    """Every adapter wgpu finds, as ``(adapter, info dict)``; an empty list when there are none.

    ``WGPU_BACKEND_TYPE`` (wgpu-py's switch, e.g. ``OpenGL`` to simulate a machine without Vulkan) keeps
    only that backend's adapters, as wgpu's own ``request_adapter`` does.
    """
    try:
        found = [(a, dict(a.info)) for a in wgpu.gpu.enumerate_adapters_sync()]
    except Exception:  # wgpu-native raises a plain RuntimeError when no backend loads at all
        return []
    forced = os.environ.get("WGPU_BACKEND_TYPE", "").strip()
    if forced:
        found = [(a, i) for a, i in found if str(i.get("backend_type", "")).lower() == forced.lower()]
    return found


def _fix() -> str:
    forced = os.environ.get("WGPU_BACKEND_TYPE")
    if forced and forced not in FULL_BACKENDS:
        return f"unset WGPU_BACKEND_TYPE={forced}: it restricts wgpu to a backend wgpu-cars cannot use"
    return INSTALL_FIX


def hardware_adapters(found=None) -> list:
    """The usable hardware GPUs, as ``(adapter, info)`` in the order the driver lists them, each counted once.

    A GPU can appear once per backend (Vulkan and D3D12 on Windows): the backend that lists the most is kept.
    CPU (software) adapters are not counted.
    """
    by_backend: dict = {}
    for a, i in adapters() if found is None else found:
        if usable(i)[0] and str(i.get("adapter_type", "")) in ("DiscreteGPU", "IntegratedGPU", "VirtualGPU"):
            by_backend.setdefault(str(i.get("backend_type")), []).append((a, i))
    return max(by_backend.values(), key=len) if by_backend else []


def gpu_count() -> int:
    """How many hardware GPUs wgpu-cars can use here (0 on a software-only machine): one batch worker each."""
    return len(hardware_adapters())


_PROBE = """
import json, wgpu
print(json.dumps([{k: a.info.get(k) for k in ("device", "vendor", "description", "adapter_type", "backend_type")}
                  for a in wgpu.gpu.enumerate_adapters_sync()]))
"""


def other_adapters() -> list:
    """The adapters of the backends this process does not open (OpenGL), as info dicts: listed by a short
    subprocess with every backend, so that an OpenGL-only machine is told what it has. [] when forced or none."""
    if os.environ.get("WGPU_BACKEND_TYPE", "").strip():
        return []
    env = dict(os.environ)
    try:
        p = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=60, env=env)
        infos = json.loads(p.stdout.strip().splitlines()[-1]) if p.returncode == 0 and p.stdout.strip() else []
    except (OSError, subprocess.SubprocessError, ValueError, IndexError):
        return []
    return [i for i in infos if str(i.get("backend_type")) not in FULL_BACKENDS]


def _request_adapter():
    found = adapters()
    good = [(a, i) for a, i in found if usable(i)[0]]
    index = os.environ.get(ADAPTER_ENV, "").strip()
    if index:  # a batch worker's own GPU (wgpu_cars/app/engines.py sets this per worker)
        hw = hardware_adapters(found)
        if not index.isdigit():
            raise NoAdapterError(f"{ADAPTER_ENV}={index!r}: expected a GPU index (0, 1, ...)")
        if hw:
            return hw[int(index) % len(hw)][0]
    if good:
        return min(good, key=lambda ai: _TYPE_RANK.get(str(ai[1].get("adapter_type")), 3))[0]
    infos = [i for _, i in found] + other_adapters()
    if not infos:
        raise NoAdapterError(f"no GPU adapter found: wgpu sees no Vulkan, Metal or D3D12 device; {_fix()}")
    names = "; ".join(f"{describe_adapter(i)}: {usable(i)[1]}" for i in infos)
    raise NoAdapterError(f"no usable GPU adapter: found {names}; {_fix()}")


def get_gpu() -> GPU:
    """Return the process-wide GPU, creating adapter and device on first use."""
    global _GPU
    if _GPU is not None:
        return _GPU
    adapter = _request_adapter()
    available = set(adapter.features)
    features = [f for f in WANTED_FEATURES if f in available]
    # Ask for the adapter's real limits for the few we push (large shadow maps,
    # many storage buffers; the G-buffer's extension layers and the transparent pass's extension maps: colour bytes
    # per sample and textures per stage); everything else stays at WebGPU defaults.
    limits = {}
    # (the data pass packs its targets into render passes of at most max-color-attachment-bytes-per-sample)
    for key in ("max-texture-dimension-2d", "max-texture-array-layers", "max-storage-buffer-binding-size", "max-buffer-size",
                "max-color-attachment-bytes-per-sample", "max-sampled-textures-per-shader-stage", "max-samplers-per-shader-stage",
                "max-bind-groups"):  # (group 4: the extension maps of a skinned or morphed part, materials.ext_index)
        if key in adapter.limits:
            limits[key] = adapter.limits[key]
    try:
        device = adapter.request_device_sync(label="wgpu-cars", required_features=features, required_limits=limits)
    except Exception as exc:  # a driver that lists an adapter but cannot open it
        raise NoAdapterError(f"{describe_adapter(dict(adapter.info))}: the device could not be opened ({exc}); {_fix()}") from None
    info = {k: adapter.info[k] for k in ("vendor", "device", "description", "adapter_type", "backend_type") if k in adapter.info}
    _GPU = GPU(adapter=adapter, device=device, features=frozenset(features), limits=dict(device.limits), info=info)
    return _GPU


def report() -> dict:
    """Every adapter wgpu finds with its backend and whether wgpu-cars can use it; the chosen one's features
    and limits (for `wgpu-cars info`). ``usable`` is False (and ``error`` says why) when none can be used."""
    out = {"wgpu_py": wgpu.__version__, "python": sys.version.split()[0], "forced_backend": os.environ.get("WGPU_BACKEND_TYPE"),
           "adapters": [{**{k: i.get(k) for k in ("device", "vendor", "description", "adapter_type", "backend_type")},
                         "usable": usable(i)[0], "why_not": usable(i)[1]} for i in [i for _, i in adapters()] + other_adapters()]}
    try:
        gpu = get_gpu()
    except NoAdapterError as exc:
        return {**out, "usable": False, "error": str(exc)}
    return {
        **out,
        "usable": True,
        "adapter": gpu.info,
        "software": gpu.is_software,
        "features_enabled": sorted(gpu.features),
        "features_available": sorted(gpu.adapter.features),
        "limits": {k: gpu.limits[k] for k in sorted(gpu.limits)},
    }
