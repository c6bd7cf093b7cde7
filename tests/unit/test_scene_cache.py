"""The built-in scene's disk cache (wgpu_cars/scene/memo.py): what it gives back is what the code builds, bit for
bit; the second process reads instead of building; a corrupt entry is one warning and rebuilt; another version of the
code is another key; the switch turns it off."""

import os
import subprocess
import sys

import numpy as np
import pytest

from wgpu_cars import cache
from wgpu_cars.scene import builtin, memo, proctex


@pytest.fixture
def cache_home(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv(memo.ENV, raising=False)
    return tmp_path / "wgpu-cars" / "scene"


def _same(a: dict, b: dict):
    assert list(a) == list(b)
    for k in a:
        for f in memo.MESH_ARRAYS:
            x, y = getattr(a[k], f), getattr(b[k], f)
            assert (x is None and y is None) or (x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y)), (k, f)


def test_a_cached_car_is_the_built_car_bit_for_bit_and_is_read_not_rebuilt(cache_home, monkeypatch):
    spec = builtin.CARS[1]
    parts, tyre = builtin._car_parts(spec, 0.2)
    built = {k: builtin.merge(m) for k, m in parts.items() if m}
    first = builtin._car_geometry(spec, (0.2,))[0]
    assert len(list(cache_home.glob("*.npz"))) == 1
    monkeypatch.setattr(builtin, "_car_parts", lambda *a: pytest.fail("built again: the entry was not read"))
    again = builtin._car_geometry(spec, (0.2,))[0]
    _same(built, first[0])
    _same(built, again[0])
    assert first[1] == again[1] == builtin._tread_band(tyre)


def test_procedural_maps_come_back_equal_and_read_only(cache_home):
    fresh = proctex.cone_bands.__wrapped__.__wrapped__(((0.2, 0.3),), rows=32)  # the generator itself, no cache
    a = proctex.cone_bands.__wrapped__(((0.2, 0.3),), rows=32)  # through the disk: built and written
    b = proctex.cone_bands.__wrapped__(((0.2, 0.3),), rows=32)  # read
    for k in fresh:
        assert np.array_equal(fresh[k], a[k]) and np.array_equal(fresh[k], b[k]) and not b[k].flags.writeable


def test_a_corrupt_entry_is_one_warning_then_rebuilt(cache_home):
    spec = builtin.CARS[2]
    builtin._car_geometry(spec, (0.2,))
    (path,) = cache_home.glob("*.npz")
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.warns(UserWarning) as rec:
        builtin._car_geometry(spec, (0.2,))
    msgs = [str(w.message) for w in rec]
    assert len(msgs) == 1 and msgs[0].startswith(f"scene cache entry {path}: ") and msgs[0].endswith("recomputing it")
    builtin._car_geometry(spec, (0.2,))  # rewritten: no warning now


def test_another_version_of_the_code_is_another_key_and_the_switch_turns_it_off(cache_home, monkeypatch):
    assert memo._store is cache.scene_entry  # the disk store is plugged in by wgpu_cars.cache
    key = memo.entry_name("x")
    monkeypatch.setattr(memo, "code_digest", lambda: "another version")
    assert memo.entry_name("x") != key
    monkeypatch.setenv(memo.ENV, "0")
    assert memo.cached("y", lambda: {"a": np.ones(3)})["a"].sum() == 3 and not cache_home.exists()


def test_the_command_lines_scene_uses_the_cache(cache_home, tmp_path):
    # the store plugs in through wgpu_cars.cache: the command line builds the built-in scene (app/common.py load) before
    # it imports the renderer (its imports are lazy), so app/common.py must plug it in itself
    code = ("from wgpu_cars.app import common  # noqa\nfrom wgpu_cars.scene import builtin, memo\n"
            "builtin._car_geometry(builtin.CARS[1], (0.2,))\n"
            "print(memo._store is not None)\n")
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env).stdout
    assert out.split() == ["True"]
    assert len(list(cache_home.glob("*.npz"))) == 1
