"""The IBL disk cache never breaks a render: a bad entry is a warning, the same image, and a rewritten file."""

import json
import warnings
import zipfile

import numpy as np
import pytest

from wgpu_cars import cache as disk
from wgpu_cars.errors import AssetWarning
from wgpu_cars.renderer import Renderer
from wgpu_cars.scene import Material, Model, Scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.environment import procedural_sky
from wgpu_cars.settings import RenderSettings

SMALL = {"ibl.irradiance_size": 8, "ibl.irradiance_samples": 32, "ibl.prefilter_size": 16, "ibl.prefilter_samples": 16,
         "ibl.lut_size": 16, "ibl.lut_samples": 32, "environment.cube_size": 32, "ssao.enabled": False,
         "shadows.enabled": False, "bloom.mode": "off"}


def scene():
    sc = Scene(environment=procedural_sky(64), lights=[])
    sc.add("metal", Model.single("metal", P.sphere(0.5, 24, 12), Material(metallic=1.0, roughness=0.35)))  # reads the prefilter and LUT
    sc.add("plaster", Model.single("plaster", P.sphere(0.5, 24, 12), Material(roughness=1.0)),
           np.array([[1, 0, 0, 1.1], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]))  # reads the irradiance
    return sc


def render(gpu, cache_dir):
    r = Renderer((32, 32), settings=SMALL, gpu=gpu, cache_dir=cache_dir)
    return r.render_hdr(scene()), r


@pytest.fixture(scope="module")
def reference(gpu):
    img, _ = render(gpu, False)
    assert np.isfinite(img).all() and img[..., :3].max() > 0.05  # a lit image, not black
    return img


def _flip(b: bytes) -> bytes:
    mid = len(b) // 2
    return b[:mid] + bytes(x ^ 0xFF for x in b[mid:mid + 64]) + b[mid + 64:]


def _entry_arrays(path):
    with np.load(path) as z:
        return {k: z[k] for k in z.files if k != "__meta__"}


def _nan(path):
    a = _entry_arrays(path)
    k = sorted(a)[-1]
    a[k] = a[k].copy()
    a[k].reshape(-1)[::7] = np.nan
    disk.save_entry(path, a)  # a well-formed entry with a valid checksum, holding NaN


def _wrong_shape(path):
    a = _entry_arrays(path)
    k = sorted(a)[0]
    a[k] = np.ones((2,) + a[k].shape[1:], a[k].dtype)
    disk.save_entry(path, a)


def _tampered(path):
    # other values under the old checksums: what bytes changed inside an intact zip look like
    with np.load(path) as z:
        meta = z["__meta__"]
        a = {k: z[k] for k in z.files if k != "__meta__"}
    k = sorted(a)[0]
    a[k] = (a[k] * 0.5).astype(a[k].dtype)
    np.savez(path, **a, __meta__=meta)


def _old_format(path):
    np.savez(path, **_entry_arrays(path))  # format 1: arrays and no format record


CORRUPT = {
    "truncated": lambda p: p.write_bytes(p.read_bytes()[: p.stat().st_size // 2]),
    "empty": lambda p: p.write_bytes(b""),
    "flipped_bytes": lambda p: p.write_bytes(_flip(p.read_bytes())),
    "not_a_zip": lambda p: p.write_bytes(b"GIF89a" + bytes(range(256)) * 4),
    "nan": _nan,
    "wrong_shape": _wrong_shape,
    "checksum": _tampered,
    "old_format": _old_format,
}


@pytest.mark.parametrize("how", sorted(CORRUPT))
def test_a_bad_cache_entry_is_a_warning_then_recomputed_and_rewritten(gpu, tmp_path, reference, how):
    img, r = render(gpu, tmp_path)  # fills the cache: the environment cube, its IBL maps, the LUT
    assert r.ibl.precompute_runs == 1 and np.array_equal(img, reference)
    files = sorted(tmp_path.glob("*.npz"))
    s = RenderSettings().with_overrides(SMALL)
    assert len(files) == 3 and tmp_path / f"{r.ibl.env_key(scene().environment, s)}.npz" in files, files
    assert sum(f.name.startswith("envcube-") for f in files) == 1 and sum(f.name.startswith("lut-") for f in files) == 1, files
    for f in files:
        CORRUPT[how](f)
    with pytest.warns(AssetWarning) as caught:
        img2, r2 = render(gpu, tmp_path)
    messages = [str(w.message) for w in caught if issubclass(w.category, AssetWarning)]
    for f in files:  # one line per entry, naming the file and saying what is wrong
        assert any(m.startswith(f"IBL cache entry {f}: ") and m.endswith("; recomputing it") for m in messages), messages
    assert r2.ibl.precompute_runs == 1 and r2.ibl.lut_runs == 1  # both recomputed
    assert np.array_equal(img2, reference)  # the right image, not a silently wrong one
    # rewritten: a third renderer loads both entries from disk without a word
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        img3, r3 = render(gpu, tmp_path)
    assert r3.ibl.precompute_runs == 0 and r3.ibl.lut_runs == 0 and r3.last_stats["ibl"]["source"] == "disk"
    assert np.array_equal(img3, reference)
    for f in files:
        assert zipfile.is_zipfile(f)
    assert not list(tmp_path.glob("*.tmp"))  # atomic writes leave no temporary files behind


def test_entries_carry_version_shapes_and_checksums(gpu, tmp_path):
    _, r = render(gpu, tmp_path)
    s = RenderSettings().with_overrides(SMALL)
    env_file = tmp_path / f"{r.ibl.env_key(scene().environment, s)}.npz"
    entry = disk.load_entry(env_file, r.ibl.expected_arrays(s))
    assert entry is not None and set(entry) == {"irradiance", *(f"prefilter{m}" for m in range(len(entry) - 1))}
    assert entry["irradiance"].shape == (6, 8, 8, 4) and entry["irradiance"].dtype == np.float16
    with np.load(env_file) as z:
        meta = json.loads(bytes(z["__meta__"]).decode())
    assert meta["format"] == disk.FORMAT_VERSION
    assert len(meta["arrays"]["irradiance"]["sha256"]) == 64
