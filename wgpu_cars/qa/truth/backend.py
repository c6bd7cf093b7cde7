"""Mitsuba 3 and its variant: ``llvm_ad_rgb`` where a usable system libLLVM is present, else ``scalar_rgb``.

Dr.Jit's LLVM backend loads ``libLLVM`` at run time (``DRJIT_LIBLLVM_PATH`` names it). LLVM 15 crashes
Dr.Jit 1.5 (measured here: a segmentation fault at the first kernel), so this module looks for a
version it can use (16 to 21) itself and points Dr.Jit at it, before Mitsuba is imported; without
one the scalar variant runs the same code a sample at a time (correct, about 100 times slower).
``WGPU_CARS_TRUTH_VARIANT=scalar`` forces the scalar variant; ``=llvm`` insists on LLVM.
On Debian ``tools/ensure-system.sh PY llvm`` (run by ``make test``) offers ``libllvm19``.
"""

from __future__ import annotations

import glob
import os
import re

from ...errors import SettingsError

VERSIONS = range(21, 15, -1)  # usable LLVM major versions, newest first (15 crashes Dr.Jit 1.5)
_DIRS = ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib64", "/usr/lib", "/usr/local/lib",
         "/opt/homebrew/opt/llvm/lib", "/usr/local/opt/llvm/lib")
_state: dict = {}


def find_llvm() -> str | None:
    """The path of a usable libLLVM shared library, or None."""
    given = os.environ.get("DRJIT_LIBLLVM_PATH")
    if given:
        return given if os.path.exists(given) else None
    for v in VERSIONS:
        for d in _DIRS:
            for pat in (f"libLLVM-{v}.so", f"libLLVM.so.{v}*", f"libLLVM-{v}.so.*", f"llvm-{v}/lib/libLLVM*.so*"):
                hits = sorted(glob.glob(os.path.join(d, pat)))
                if hits:
                    return hits[0]
        hits = sorted(glob.glob(f"/usr/lib/llvm-{v}/lib/libLLVM*.so*"))
        if hits:
            return hits[0]
    return None


def llvm_version(path: str | None) -> int | None:
    m = re.search(r"LLVM[-.]?(?:so\.)?(\d+)", os.path.basename(path or "")) or re.search(r"llvm-(\d+)", path or "")
    return int(m.group(1)) if m else None


def load(want: str | None = None):
    """``(mitsuba, drjit, variant)``, the variant set; chosen once per process."""
    if "mi" in _state:
        return _state["mi"], _state["dr"], _state["variant"]
    want = (want or os.environ.get("WGPU_CARS_TRUTH_VARIANT", "")).strip().lower() or "auto"
    if want not in ("auto", "llvm", "scalar"):
        raise SettingsError(f"WGPU_CARS_TRUTH_VARIANT={want!r}: expected llvm, scalar or nothing (auto)")
    lib = find_llvm() if want != "scalar" else None
    if lib is not None and (llvm_version(lib) or 99) < 16:
        lib = None  # an explicitly named LLVM 15 or older would crash
    if want == "llvm" and lib is None:
        raise SettingsError("WGPU_CARS_TRUTH_VARIANT=llvm: no usable libLLVM (16 or newer) found; on Debian: apt-get install libllvm19")
    if lib is not None:
        os.environ["DRJIT_LIBLLVM_PATH"] = lib
    try:
        import drjit as dr  # noqa: PLC0415  optional: the truth extra
        import mitsuba as mi  # noqa: PLC0415  optional: the truth extra
    except ImportError:
        raise SettingsError("wgpu-cars truth needs Mitsuba 3: pip install 'wgpu-cars[truth]'") from None
    variant = "scalar_rgb"
    if lib is not None:
        try:
            mi.set_variant("llvm_ad_rgb")
            dr.eval(mi.Float(1.0) + 1.0)  # the LLVM backend starts here; an unusable library fails now, not mid-render
            variant = "llvm_ad_rgb"
        except Exception:  # drjit raises RuntimeError or ImportError subclasses depending on what is missing
            if want == "llvm":
                raise
    if variant == "scalar_rgb":
        mi.set_variant("scalar_rgb")
    mi.set_log_level(mi.LogLevel.Error)  # the scalar variant warns once per render that Python integrators are slow
    _state.update(mi=mi, dr=dr, variant=variant, llvm=lib if variant != "scalar_rgb" else None)
    return mi, dr, variant


def describe() -> str:
    mi, _, variant = load()
    lib = _state.get("llvm")
    return f"Mitsuba {mi.__version__} {variant}" + (f" ({os.path.basename(lib)})" if lib else " (no usable libLLVM: one sample at a time)")
