"""The only module that requests a wgpu adapter or device.

Everything else asks :func:`get_gpu` for the shared :class:`GPU`. Importing this
module first makes the environment quiet: Mesa's Vulkan loader prints
``error: XDG_RUNTIME_DIR is invalid`` from C code when that variable is unset or
points at a directory it cannot use, so we point it at a private 0700 directory
before wgpu loads its native library.
"""

from __future__ import annotations

import os
import stat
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

from ..errors import NoAdapterError  # noqa: E402,F401  (part of this module's API)

# Features we use when the adapter has them. Each one has a fallback path.
WANTED_FEATURES = (
    "timestamp-query",  # per-pass GPU timing; CPU fallback otherwise
    "timestamp-query-inside-passes",
    "float32-filterable",  # linear filtering of rg32float LUTs; rg16float otherwise
    "rg11b10ufloat-renderable",
)

INSTALL_HINT = (
    "No wgpu adapter (Vulkan, Metal or D3D12) was found.\n"
    "  Debian/Ubuntu: apt-get install -y mesa-vulkan-drivers   (lavapipe, software Vulkan)\n"
    "  Fedora:        dnf install mesa-vulkan-drivers\n"
    "  Arch:          pacman -S vulkan-swrast\n"
    "  macOS/Windows: a GPU driver with Metal or D3D12/Vulkan support\n"
    "Then run `wgpu-cars info` to check."
)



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
        return self.info.get("adapter_type", "").upper() == "CPU" or "llvmpipe" in self.info.get("device", "")


_GPU: GPU | None = None


def _request_adapter():
    try:
        adapter = wgpu.gpu.request_adapter_sync(power_preference="high-performance")
    except Exception as exc:  # wgpu raises a plain RuntimeError when nothing is found
        raise NoAdapterError(f"{INSTALL_HINT}\n(wgpu said: {exc})") from None
    if adapter is None:
        raise NoAdapterError(INSTALL_HINT)
    return adapter


def get_gpu() -> GPU:
    """Return the process-wide GPU, creating adapter and device on first use."""
    global _GPU
    if _GPU is not None:
        return _GPU
    adapter = _request_adapter()
    available = set(adapter.features)
    features = [f for f in WANTED_FEATURES if f in available]
    # Ask for the adapter's real limits for the few we push (large shadow maps,
    # many storage buffers); everything else stays at WebGPU defaults.
    limits = {}
    for key in ("max-texture-dimension-2d", "max-texture-array-layers", "max-storage-buffer-binding-size", "max-buffer-size"):
        if key in adapter.limits:
            limits[key] = adapter.limits[key]
    device = adapter.request_device_sync(label="wgpu-cars", required_features=features, required_limits=limits)
    info = {k: adapter.info[k] for k in ("vendor", "device", "description", "adapter_type", "backend_type") if k in adapter.info}
    _GPU = GPU(adapter=adapter, device=device, features=frozenset(features), limits=dict(device.limits), info=info)
    return _GPU


def has_adapter() -> bool:
    try:
        get_gpu()
        return True
    except NoAdapterError:
        return False


def report() -> dict:
    """Adapter, enabled features and limits, for `wgpu-cars info`."""
    gpu = get_gpu()
    return {
        "adapter": gpu.info,
        "software": gpu.is_software,
        "features_enabled": sorted(gpu.features),
        "features_available": sorted(gpu.adapter.features),
        "limits": {k: gpu.limits[k] for k in sorted(gpu.limits)},
        "wgpu_py": wgpu.__version__,
        "python": sys.version.split()[0],
    }
