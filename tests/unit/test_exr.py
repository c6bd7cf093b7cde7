"""OpenEXR through the OpenEXR bindings: known pixels round-trip, as environments and as texture maps (no GPU)."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import OpenEXR
import pytest
from fixtures import write_text

from wgpu_cars.errors import AssetError
from wgpu_cars.scene import Environment
from wgpu_cars.scene.color import linear_to_srgb
from wgpu_cars.scene.exr import read_exr
from wgpu_cars.scene.images import load_hdr_image, load_ldr
from wgpu_cars.scene.mtl import parse_mtl

HEADER = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}


def write_exr(path, channels: dict):
    # the bindings fill dataWindow into the header dict they get, and read arrays as contiguous memory
    channels = {k: np.ascontiguousarray(v) for k, v in channels.items()}
    with OpenEXR.File(dict(HEADER), channels) as f:
        f.write(str(path))
    return path


def test_known_pixels_round_trip_in_float_and_half(tmp_path):
    img = np.zeros((4, 8, 3), np.float32)
    img[1, 2] = (1.5, 0.25, 1234.0)  # above 1: HDR values survive
    img[3, 7] = (0.0, 65000.0, 1e-3)
    p = write_exr(tmp_path / "f.exr", {"RGB": img})
    assert np.array_equal(read_exr(p), img)
    half = img.astype(np.float16)
    q = write_exr(tmp_path / "h.exr", {"R": half[..., 0], "G": half[..., 1], "B": half[..., 2], "A": np.full((4, 8), 0.5, np.float16)})
    got = read_exr(q)
    assert got.shape == (4, 8, 4) and np.array_equal(got[..., :3], half.astype(np.float32)) and np.all(got[..., 3] == 0.5)


def test_environment_from_exr(tmp_path):
    img = np.random.default_rng(0).uniform(0.0, 50.0, (16, 32, 3)).astype(np.float32)
    env = Environment.from_file(write_exr(tmp_path / "sky.exr", {"RGB": img}))
    assert env.kind == "equirect" and np.array_equal(env.image, img)
    assert np.array_equal(load_hdr_image(tmp_path / "sky.exr"), img)


def test_luminance_and_layered_files(tmp_path):
    y = np.arange(8, dtype=np.float32).reshape(2, 4)
    got = read_exr(write_exr(tmp_path / "y.exr", {"Y": y}))
    assert got.shape == (2, 4, 3) and np.array_equal(got[..., 1], y) and np.array_equal(got[..., 0], y)
    layered = {"diffuse.R": y, "diffuse.G": 2 * y, "diffuse.B": 3 * y, "zz.R": y, "zz.G": y, "zz.B": y}
    with pytest.warns(UserWarning, match=r"reading layer 'diffuse'"):
        got = read_exr(write_exr(tmp_path / "l.exr", layered))
    assert np.array_equal(got[..., 2], 3 * y)
    with pytest.raises(AssetError, match=r"d\.exr: no R, G, B or Y channels to read \(channels: Z\)"):
        read_exr(write_exr(tmp_path / "d.exr", {"Z": y}))


def test_exr_texture_is_srgb_encoded_for_colour_and_linear_for_data(tmp_path):
    img = np.zeros((2, 2, 3), np.float32)
    img[0, 0] = (0.5, 0.2, 2.0)
    write_exr(tmp_path / "t.exr", {"RGB": img})
    colour, data = load_ldr(tmp_path / "t.exr"), load_ldr(tmp_path / "t.exr", srgb=False)
    assert colour.dtype == np.uint8 and tuple(colour[0, 0]) == tuple(np.rint(linear_to_srgb([0.5, 0.2, 1.0]) * 255).astype(int))
    assert tuple(data[0, 0]) == (128, 51, 255)
    write_text(tmp_path / "m.mtl", "newmtl m\nmap_Kd t.exr\nmap_Pr t.exr\n")
    m = parse_mtl(tmp_path / "m.mtl")["m"]
    assert tuple(m.textures["base_color"].image[0, 0]) == tuple(colour[0, 0])
    assert m.textures["roughness"].image[0, 0, 0] == 128  # a data slot reads the linear value


def test_exr_never_goes_through_imageio(tmp_path, monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("an .exr reached imageio")

    monkeypatch.setattr(iio, "imread", refuse)
    p = write_exr(tmp_path / "x.exr", {"RGB": np.ones((2, 2, 3), np.float32)})
    assert load_ldr(p).shape == (2, 2, 3) and load_hdr_image(p).shape == (2, 2, 3)
