"""The start-up's one-go parse of wgpu-py's C type strings (gpu/device.py _warm_cffi_types): every string it stored
is the type cffi makes of it on its own (a second FFI from the same header parses each string separately)."""

import cffi
from wgpu.backends.wgpu_native import _ffi

from wgpu_cars.gpu import device


def test_every_warmed_type_is_the_type_cffi_parses_on_its_own():
    assert device.WARMED_CFFI_TYPES > 50  # the backend's struct, array and callback types
    fresh = cffi.FFI()
    fresh.cdef(_ffi.get_wgpu_header())
    warmed = [k for k, v in _ffi.ffi._parsed_types.items() if isinstance(v, tuple)]
    assert len(warmed) >= device.WARMED_CFFI_TYPES
    for cdecl in warmed:
        a, raw_a = _ffi.ffi._parsed_types[cdecl]
        b = fresh._typeof(cdecl, consider_function_as_funcptr=True)
        assert a.cname == b.cname and a.kind == b.kind, cdecl
        if a.kind not in ("function", "void") and not (a.kind == "array" and a.length is None):
            assert _ffi.ffi.sizeof(a) == fresh.sizeof(b), cdecl
        assert raw_a == fresh._parsed_types[cdecl][1], cdecl
