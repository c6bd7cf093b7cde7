"""Radiance RGBE (.hdr) codec, image refusals and the environment's aspect check (no GPU)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fixtures import solid, write_png

from wgpu_cars.scene import AssetError, Environment, procedural_sky
from wgpu_cars.scene.environment import SUN_RADIUS_DEG
from wgpu_cars.scene.hdr import float_to_rgbe, read_hdr, write_hdr
from wgpu_cars.scene.images import load_hdr_image, load_ldr

HEADER = b"#?RADIANCE\n# a comment\nFORMAT=32-bit_rle_rgbe\n\n"


def decode_rule(rgbe) -> np.ndarray:
    """The spec's rule, written out: (m + 0.5) / 256 * 2^(e - 128), and 0 when e = 0."""
    rgbe = np.asarray(rgbe, dtype=np.float64)
    e = rgbe[..., 3:4]
    return np.where(e > 0, (rgbe[..., :3] + 0.5) / 256.0 * np.exp2(e - 128.0), 0.0)


def sample_image(h=6, w=20, seed=3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = rng.random((h, w, 3)).astype(np.float32) * np.float32(50.0)
    img[0] = 0.0  # black: exponent 0
    img[1, :10] = (1.0, 2.0, 3.0)  # a run: exercises the run-length runs
    img[2, 3] = (1e-20, 1e-20, 1e-20)  # tiny
    img[3, 5] = (6.0e4, 1.0, 0.0)  # bright sun pixel, very saturated
    return img


@pytest.mark.parametrize("rle", [True, False], ids=["rle", "flat"])
def test_round_trip_within_rgbe_precision(tmp_path, rle):
    img = sample_image()
    p = write_hdr(tmp_path / "a.hdr", img, rle=rle)
    back = read_hdr(p)
    assert back.shape == img.shape and back.dtype == np.float32
    # RGBE keeps 8 bits of mantissa relative to the largest channel of each pixel
    tol = img.max(axis=2, keepdims=True) / 128.0 + 1e-30
    assert np.all(np.abs(back - img) <= tol)
    assert np.all(back[0] == 0.0)
    # and the decoder follows the rule exactly on what the encoder wrote
    assert np.allclose(back, decode_rule(float_to_rgbe(img)), rtol=1e-6, atol=0)


def test_rle_is_smaller_on_flat_content_and_flat_is_exact_size(tmp_path):
    img = np.ones((16, 64, 3), np.float32)
    rle = write_hdr(tmp_path / "r.hdr", img, rle=True).stat().st_size
    flat = write_hdr(tmp_path / "f.hdr", img, rle=False).stat().st_size
    header = len(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 16 +X 64\n")
    assert flat == header + 16 * 64 * 4
    assert rle < flat / 4


def test_known_bytes_decode_to_the_rule(tmp_path):
    px = [(128, 64, 0, 129), (255, 255, 255, 128), (1, 2, 3, 0), (200, 100, 50, 136)]
    raw = HEADER + b"-Y 1 +X 4\n" + bytes(np.array(px, np.uint8).ravel())
    (tmp_path / "k.hdr").write_bytes(raw)
    got = read_hdr(tmp_path / "k.hdr")[0]
    expect = [
        [128.5 / 256 * 2, 64.5 / 256 * 2, 0.5 / 256 * 2],
        [255.5 / 256, 255.5 / 256, 255.5 / 256],
        [0.0, 0.0, 0.0],  # exponent 0 is black, whatever the mantissas
        [200.5, 100.5, 50.5],  # 2^8 / 256 = 1
    ]
    assert np.allclose(got, expect, rtol=0, atol=1e-7)


def test_hand_written_run_length_scanline(tmp_path):
    # width 8: R = a run of 8 x 128, G = a literal dump of 8 values, B = run 4 x 0 + dump 4, E = run of 8 x 129
    g = list(range(10, 18))
    line = bytes([2, 2, 0, 8]) + bytes([128 + 8, 128]) + bytes([8] + g) + bytes([128 + 4, 0, 4, 1, 2, 3, 4]) + bytes([128 + 8, 129])
    (tmp_path / "r.hdr").write_bytes(HEADER + b"-Y 1 +X 8\n" + line)
    got = read_hdr(tmp_path / "r.hdr")[0]
    b = [0, 0, 0, 0, 1, 2, 3, 4]
    expect = decode_rule(np.stack([np.full(8, 128), g, b, np.full(8, 129)], axis=1))
    assert np.allclose(got, expect, atol=1e-7)


def test_orientation_plus_y_is_flipped_and_exposure_divides(tmp_path):
    top, bottom = (128, 0, 0, 129), (0, 128, 0, 129)
    raw = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\nEXPOSURE=2.0\n\n+Y 2 +X 1\n" + bytes(bottom) + bytes(top)
    (tmp_path / "o.hdr").write_bytes(raw)
    got = read_hdr(tmp_path / "o.hdr")
    assert got[0, 0, 0] > 0 and got[1, 0, 1] > 0  # +Y stores the bottom row first
    assert got[0, 0, 0] == pytest.approx(128.5 / 256 * 2 / 2.0)


def test_extreme_values_encode_to_finite_pixels(tmp_path):
    img = np.array([[[np.inf, 1.0, 0.0], [np.nan, -5.0, 1.0], [3e38, 3e38, 3e38], [1e-45, 0.0, 0.0]]], np.float32)
    back = read_hdr(write_hdr(tmp_path / "x.hdr", img))
    assert np.all(np.isfinite(back)) and np.all(back >= 0)
    assert back[0, 0, 0] > 1e37 and back[0, 2, 0] > 1e37  # +Inf and overflow: the largest RGBE value, not 0
    assert np.all(back[0, 1, :2] <= 1.0 / 128)  # NaN and negatives: 0, to RGBE's precision beside the 1.0


@pytest.mark.parametrize("mutate, match", [
    (lambda b: b[: len(b) // 2], r"truncated"),
    (lambda b: b[:60], r"truncated"),
    (lambda b: b"P6\n4 4\n255\n" + b[40:], r"not a Radiance \.hdr file"),
    (lambda b: b.replace(b"-Y 6 +X 20", b"-Y 6 -Y 20"), r"bad resolution line"),
    (lambda b: b.replace(b"-Y 6 +X 20", b"banana"), r"bad resolution line"),
    (lambda b: b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n", r"no resolution line"),
    (lambda b: b.replace(b"FORMAT=32-bit_rle_rgbe", b"FORMAT=32-bit_rle_xyze"), r"unsupported pixel format"),
    (lambda b: b.replace(b"-Y 6 +X 20", b"-Y 60000 +X 20000"), r"truncated: a 20000x60000 image"),
])
def test_bad_files_name_the_file(tmp_path, mutate, match):
    good = write_hdr(tmp_path / "good.hdr", sample_image()).read_bytes()
    p = tmp_path / "bad.hdr"
    p.write_bytes(mutate(good))
    with pytest.raises(AssetError, match=match) as e:
        read_hdr(p)
    assert "bad.hdr" in str(e.value)


def test_garbage_run_length_data_is_an_error(tmp_path):
    # a scanline that claims run-length encoding with the wrong width, then one whose runs overflow it
    wrong_width = HEADER + b"-Y 1 +X 8\n" + bytes([2, 2, 0, 9]) + bytes(40)
    (tmp_path / "w.hdr").write_bytes(wrong_width)
    with pytest.raises(AssetError, match=r"w\.hdr: scanline 0 is 9 pixels long, the image 8"):
        read_hdr(tmp_path / "w.hdr")
    overflow = HEADER + b"-Y 1 +X 8\n" + bytes([2, 2, 0, 8, 128 + 9, 1]) + bytes(40)
    (tmp_path / "o.hdr").write_bytes(overflow)
    with pytest.raises(AssetError, match=r"o\.hdr: bad run-length data"):
        read_hdr(tmp_path / "o.hdr")


def test_missing_hdr_file(tmp_path):
    with pytest.raises(AssetError, match=r"absent\.hdr"):
        read_hdr(tmp_path / "absent.hdr")
    with pytest.raises(AssetError, match=r"absent\.hdr: file not found"):
        load_hdr_image(tmp_path / "absent.hdr")


def test_broken_exr_is_refused_clearly(tmp_path):
    p = tmp_path / "sky.exr"
    p.write_bytes(b"\x76\x2f\x31\x01" + bytes(64))  # the OpenEXR magic number, then nothing valid
    for fn in (load_ldr, load_hdr_image):
        with pytest.raises(AssetError, match=r"sky\.exr: cannot read as OpenEXR"):
            fn(p)
    with pytest.raises(AssetError, match=r"sky\.exr: cannot read as OpenEXR"):
        Environment.from_file(p)


def test_hdr_is_not_an_ldr_texture(tmp_path):
    p = write_hdr(tmp_path / "t.hdr", np.ones((2, 2, 3), np.float32))
    with pytest.raises(AssetError, match=r"t\.hdr: an HDR image cannot be used as an 8-bit texture"):
        load_ldr(p)


def test_environment_from_file_checks_aspect_ratio(tmp_path):
    ok = Environment.from_file(write_hdr(tmp_path / "ok.hdr", np.full((8, 16, 3), 2.0, np.float32)))
    assert ok.kind == "equirect" and ok.image.shape == (8, 16, 3) and np.allclose(ok.image, 2.0, rtol=1 / 128)
    with pytest.raises(AssetError, match=r"square\.hdr: an equirectangular environment must be twice as wide as high, got 16x16"):
        Environment.from_file(write_hdr(tmp_path / "square.hdr", np.ones((16, 16, 3), np.float32)))
    # an sRGB LDR equirect is decoded to linear
    ldr = Environment.from_file(write_png(tmp_path / "sky.png", solid(4, 8, (255, 128, 0))))
    assert np.allclose(ldr.image[0, 0], [1.0, 0.2158605, 0.0], atol=1e-4)


def test_cubemap_faces_must_be_six_and_square(tmp_path):
    faces = [write_png(tmp_path / f"f{i}.png", solid(4, 4, (i * 40, 0, 0))) for i in range(6)]
    env = Environment.from_faces(faces)
    assert env.kind == "cubemap" and len(env.faces) == 6
    with pytest.raises(AssetError, match="needs 6 face images"):
        Environment.from_faces(faces[:5])
    faces[3] = write_png(tmp_path / "wide.png", solid(4, 8, (0, 0, 0)))
    with pytest.raises(AssetError, match="cubemap face 'bottom' is 8x4"):
        Environment.from_faces(faces)


@pytest.mark.parametrize("width", [16, 64, 512])
def test_procedural_sun_keeps_its_power_at_every_width(width):
    sky = procedural_sky(width, sun_direction=(0.55, 0.45, 0.70), sun_radiance=600.0)
    h = width // 2
    theta = (np.arange(h) + 0.5) / h * math.pi
    texel_sr = (math.pi / h) * (2 * math.pi / width) * np.sin(theta)[:, None]
    plain = procedural_sky(width, sun_direction=(0.55, 0.45, 0.70), sun_radiance=0.0).image
    sun = (sky.image[..., 0] - plain[..., 0]) * texel_sr  # the disc's texels alone
    disc_sr = 2 * math.pi * (1 - math.cos(math.radians(SUN_RADIUS_DEG)))
    assert sun.sum() == pytest.approx(600.0 * disc_sr, rel=0.02)  # never lost between texel centres
    assert np.all(np.isfinite(sky.image))
    with pytest.raises(AssetError, match="width must be even"):
        procedural_sky(width + 1)
