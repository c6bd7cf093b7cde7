"""The inspection commands: ``info`` (adapters, features, limits), ``settings`` (every setting), ``cache`` (the disk
cache) and ``version`` (what a bug report needs)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .. import cache
from ..gpu.device import describe_adapter, report
from ..settings import describe


def cmd_info(args) -> int:
    """Every adapter wgpu finds, its backend and whether wgpu-cars can use it; exit 1 when none is usable."""
    info = report()
    if args.json:
        print(json.dumps(info, indent=2))
        return 0 if info["usable"] else 1
    print(f"wgpu-py:  {info['wgpu_py']}   python {info['python']}"
          + (f"   WGPU_BACKEND_TYPE={info['forced_backend']}" if info["forced_backend"] else ""))
    for a in info["adapters"]:
        print(f"found:    {describe_adapter(a)}  {'usable' if a['usable'] else 'not usable: ' + a['why_not']}")
    if not info["usable"]:
        print(f"error: {info['error']}", file=sys.stderr)
        return 1
    a = info["adapter"]
    print(f"adapter:  {describe_adapter(a)}{'  [software]' if info['software'] else ''}")
    print(f"driver:   {a.get('description')}")
    print("features enabled: " + ", ".join(info["features_enabled"]))
    print("limits:")
    for k in ("max-texture-dimension-2d", "max-texture-array-layers", "max-color-attachments", "max-bind-groups",
              "max-storage-buffer-binding-size", "max-compute-invocations-per-workgroup"):
        if k in info["limits"]:
            print(f"  {k}: {info['limits'][k]}")
    return 0


def add_info_arguments(p) -> None:
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_info)


def cmd_settings(args) -> int:
    print(describe())
    return 0


def add_settings_arguments(p) -> None:
    p.set_defaults(func=cmd_settings)


def cmd_cache(args) -> int:
    folders = (("IBL cache", cache.default_cache_dir()), ("scene cache", cache.scene_cache_dir()))
    if args.clear:
        for _, folder in folders:
            n, size = cache.clear(folder)
            print(f"removed {n} files ({size / 1e6:.1f} MB) from {folder}")
        return 0
    for label, folder in folders:
        i = cache.info(folder)
        print(f"{label}: {i['folder']}{'' if Path(folder).is_dir() else ' (not created yet)'}")
        print(f"  {i['entries']} entries, {i['bytes'] / 1e6:.1f} MB; cap {i['cap_bytes'] / 2**20:.0f} MB "
              f"(set {cache.CAP_ENV} to change it; the least recently used entries go first)")
        for p, size, _ in cache.entries(folder):
            if p.suffix == ".npz":
                made = cache.entry_record(p).get("made_from") or {}
                what = made.get("what", "made by an older wgpu-cars (no record)")
                env = f" from {made['environment']}" if made.get("environment") else ""
                print(f"  {p.name}  {size / 1e6:.1f} MB  {what}{env}")
    return 0


def add_cache_arguments(p) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--info", action="store_true", help="folder, entries, size and cap (the default)")
    g.add_argument("--clear", action="store_true", help="delete every cache entry")
    p.set_defaults(func=cmd_cache)


def versions() -> dict:
    """wgpu-cars, wgpu-py, wgpu-native, numpy and Python versions (no adapter is opened)."""
    import platform  # noqa: PLC0415  only this command needs it

    import numpy  # noqa: PLC0415  (as above)
    import wgpu  # noqa: PLC0415  (as above)

    from .. import __version__  # noqa: PLC0415  (as above)

    native = getattr(getattr(wgpu, "backends", None), "wgpu_native", None)
    return {"wgpu_cars": __version__, "wgpu_py": wgpu.__version__, "wgpu_native": getattr(native, "__version__", "unknown"),
            "numpy": numpy.__version__, "python": platform.python_version(), "platform": platform.platform()}


def cmd_version(args) -> int:
    v = versions()
    if args.json:
        print(json.dumps(v, indent=2))
        return 0
    print(f"wgpu-cars {v['wgpu_cars']}  wgpu-py {v['wgpu_py']} (wgpu-native {v['wgpu_native']})  numpy {v['numpy']}  "
          f"python {v['python']}  {v['platform']}")
    return 0


def add_version_arguments(p) -> None:
    p.add_argument("--json", action="store_true", help="print the versions as JSON")
    p.set_defaults(func=cmd_version)
