"""The disk cache without a GPU: entry checks, the size cap (least recently used first), `wgpu-cars cache`."""

import os
import time

import numpy as np
import pytest

from wgpu_cars import cache as disk
from wgpu_cars.app.cli import main
from wgpu_cars.errors import AssetWarning, SettingsError

EXPECT = {"a": ((4, 4), np.float16), "b": ((2,), np.float32)}


def good(path):
    assert disk.save_entry(path, {"a": np.ones((4, 4), np.float16), "b": np.arange(2, dtype=np.float32)})
    return path


def test_a_valid_entry_loads_silently(tmp_path, recwarn):
    e = disk.load_entry(good(tmp_path / "x.npz"), EXPECT)
    assert e is not None and np.array_equal(e["b"], [0, 1]) and not recwarn.list
    assert disk.load_entry(tmp_path / "missing.npz", EXPECT) is None and not recwarn.list  # absent: no warning


@pytest.mark.parametrize("damage,fragment", [
    (lambda p: p.write_bytes(b""), "the file is empty"),
    (lambda p: p.write_bytes(p.read_bytes()[:40]), "unreadable (BadZipFile"),
    (lambda p: p.write_bytes(b"\x93NUMPY" + b"\0" * 50), "not an .npz archive"),
    (lambda p: disk.save_entry(p, {"a": np.full((4, 4), np.nan, np.float16), "b": np.zeros(2, np.float32)}), "array 'a' holds NaN or Inf"),
    (lambda p: disk.save_entry(p, {"a": np.ones((4, 4), np.float32), "b": np.zeros(2, np.float32)}),
     "array 'a' is float32[4, 4], expected float16[4, 4]"),
    (lambda p: disk.save_entry(p, {"a": np.ones((4, 4), np.float16)}), "array 'b' is missing"),
])
def test_a_bad_entry_is_one_warning_naming_file_and_problem(tmp_path, damage, fragment):
    p = good(tmp_path / "x.npz")
    damage(p)
    with pytest.warns(AssetWarning) as w:
        assert disk.load_entry(p, EXPECT) is None
    assert len(w) == 1
    msg = str(w[0].message)
    assert msg.startswith(f"IBL cache entry {p}: ") and fragment in msg and "\n" not in msg


def test_size_cap_removes_least_recently_used_first(tmp_path):
    paths = []
    for i in range(5):
        p = tmp_path / f"e{i}.npz"
        disk.save_entry(p, {"a": np.zeros(100_000, np.uint8)})
        os.utime(p, (1000 + i, 1000 + i))
        paths.append(p)
    size = paths[0].stat().st_size
    disk.load_entry(paths[0], {"a": ((100_000,), np.uint8)})  # a hit: now the most recently used
    stale_tmp = tmp_path / ".e9.npz.abc.tmp"
    stale_tmp.write_bytes(b"x")
    os.utime(stale_tmp, (time.time() - 7200,) * 2)
    disk.prune(tmp_path, cap=3 * size + 10)
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == ["e0.npz", "e3.npz", "e4.npz"]  # e1, e2 were the oldest; the dead writer's temp file went too


def test_cap_from_environment(monkeypatch):
    monkeypatch.delenv(disk.CAP_ENV, raising=False)
    assert disk.cap_bytes() == disk.DEFAULT_CAP_MB * 2**20
    monkeypatch.setenv(disk.CAP_ENV, "2.5")
    assert disk.cap_bytes() == int(2.5 * 2**20)
    monkeypatch.setenv(disk.CAP_ENV, "lots")
    with pytest.raises(SettingsError, match="WGPU_CARS_CACHE_MB='lots'"):
        disk.cap_bytes()


def test_cache_command_info_and_clear(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    folder = tmp_path / "wgpu-cars" / "ibl"
    assert disk.default_cache_dir() == folder
    assert main(["cache", "--info"]) == 0
    assert "0 entries" in capsys.readouterr().out
    good(folder / "a.npz")
    good(folder / "b.npz")
    (folder / "lut-v1-128-1024.npy").write_bytes(b"old format")
    (folder / "notes.txt").write_text("not ours")
    assert main(["cache"]) == 0
    out = capsys.readouterr().out
    assert str(folder) in out and "3 entries" in out and "cap 512 MB" in out
    assert main(["cache", "--clear"]) == 0
    assert "removed 3 files" in capsys.readouterr().out
    assert sorted(p.name for p in folder.iterdir()) == ["notes.txt"]  # only the cache's own files are deleted
