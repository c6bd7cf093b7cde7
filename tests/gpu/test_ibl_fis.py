"""``ibl.mode = fis``: filtered importance sampling of the prefiltered cube, per pixel (common/ibl.wgsl).

* the GPU computes what the numpy mirror (qa/reference/fis.py, itself checked against the Monte Carlo truth in
  tests/unit/test_fis_reference.py) computes from the same G-buffer and the same maps, pixel by pixel;
* under a uniform environment it keeps the split sum's energy (white furnace, with and without multiple
  scattering);
* under the room lit by small windows it removes the split sum's grazing-angle error: every band of every
  sphere within 5 % of the truth, where the split sum misses by up to 18 % (the same frames, the same truth);
* the default stays the split sum, compiled as before (no FIS code in its program); the transparent pass
  shades with the same mode.
"""

import math

import numpy as np
import pytest

from wgpu_cars.gpu import textures as T
from wgpu_cars.passes import lighting, transparent
from wgpu_cars.passes.ibl import IBLCache
from wgpu_cars.passes.shading import Variant
from wgpu_cars.qa import ibl_accuracy as IA
from wgpu_cars.qa.reference import brdf as R
from wgpu_cars.qa.reference import fis as F
from wgpu_cars.renderer import Renderer
from wgpu_cars.scene import Camera, Environment, Material, Model, Scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.environment import equirect_directions
from wgpu_cars.scene.interior import LUMA, interior_room

SMALL_MAPS = {"environment.cube_size": 64, "ibl.prefilter_size": 32, "ibl.irradiance_size": 32, "ibl.lut_size": 64}


def smooth_environment(w=128):
    """A sky-like gradient with a broad warm glow: smooth at the scale of the cube's texels, so a sample that
    moves by a rounding error reads the same value (a test of the estimator, not of edges)."""
    d = equirect_directions(w // 2, w)
    glow = np.clip(d @ np.array([0.48, 0.6, 0.64]), 0.0, None) ** 4
    img = 0.15 + 0.1 * (d[..., 1:2] + 1.0) + glow[..., None] * np.array([4.0, 2.5, 1.2])
    return Environment("equirect", "smooth glow", image=img.astype(np.float32))


def cube_mips(device, tex):
    return [np.stack([T.read(device, tex, m, f)[..., :3] for f in range(6)]).astype(np.float64) for m in range(tex.mip_level_count)]


def test_the_gpu_computes_what_the_numpy_mirror_computes(gpu):
    env = smooth_environment()
    sp = IA.sphere_scene(env, 16)
    samples = 8
    # the prefiltered cube at its default size: its coarsest level 4 x 4 texels a face, where the mirror's
    # clamp-to-edge and the GPU's filtering across faces differ least
    maps = {**SMALL_MAPS, "environment.cube_size": 128, "ibl.prefilter_size": 128}
    settings = {**IA.BASE, **maps, "ibl.mode": "fis", "ibl.samples": samples}
    r = Renderer(size=sp.size, settings=settings, gpu=gpu, cache_dir=False)
    f = IA.render(sp, settings, 30.0, renderer=r)
    res = r.last_resources
    pre, irr = cube_mips(gpu.device, res["ibl_prefilter"]), cube_mips(gpu.device, res["ibl_irradiance"])
    c, s = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))

    def rot(d):  # common/envmap.wgsl env_rotate
        return np.stack([c * d[:, 0] + s * d[:, 2], d[:, 1], -s * d[:, 0] + c * d[:, 2]], 1)

    ys, xs = np.nonzero(f.mask)
    px = np.stack([xs + 0.5, ys + 0.5], 1)
    sums = F.fis_sums(f.n, f.v, f.roughness, lambda d, lod: F.cube_sample(pre, rot(d), lod), samples, len(pre) - 1, px)
    # the LUT as the renderer made it (computed in float32, stored rg16float; its texture cannot be copied out)
    lut = IBLCache(gpu.device, cache_dir=False).generate_brdf_lut(maps["ibl.lut_size"], 1024).astype(np.float16).astype(np.float64)
    ab = F.lut_sample(lut, np.clip(np.sum(f.n * f.v, 1), 1e-4, 1.0), f.roughness)
    spec = F.fis_specular(sums, R.f0_from(f.albedo, f.metallic), ab)
    mirror = F.ambient_fis(f.n, f.v, f.albedo, f.roughness, f.metallic, F.cube_sample(irr, rot(f.n), np.zeros(len(f.n))), spec, ab)
    ours = f.hdr[f.mask]
    rel = np.abs(ours @ LUMA - mirror @ LUMA) / np.maximum(mirror @ LUMA, 1e-3)
    print(f"GPU / mirror: median {np.median(rel):.5f}, p95 {np.percentile(rel, 95):.5f}, max {rel.max():.4f} over {len(rel)} pixels")
    # fp16 maps and targets; the cube's face edges (the GPU filters across them, the mirror does not)
    assert np.median(rel) < 2e-3 and np.percentile(rel, 95) < 5e-3 and rel.max() < 0.03


def uniform_env(value=1.0, w=64):
    return Environment("equirect", "uniform", image=np.full((w // 2, w, 3), value, np.float32))


def furnace(renderer, roughness, metallic):
    sc = Scene(environment=uniform_env())
    sc.add("ball", Model.single("ball", P.sphere(1.0, 48, 24), Material(base_color=(1, 1, 1, 1), roughness=roughness, metallic=metallic)))
    sc.camera = Camera(position=(0, 0, 3.2), target=(0, 0, 0), fov_y=45, near=0.5, far=10)
    hdr = renderer.render_hdr(sc)[..., :3]
    return hdr[renderer.read_resource("depth")[..., 0] > 0]


@pytest.mark.parametrize("multiscatter", [True, False])
def test_white_furnace_keeps_the_split_sums_energy(renderer_factory, multiscatter):
    base = {"ssao.enabled": False, "bloom.mode": "off", "lighting.specular_aa": False, "ibl.multiscatter": multiscatter, **SMALL_MAPS,
            "ibl.irradiance_size": 8}
    fis = renderer_factory((40, 40), {**base, "ibl.mode": "fis"})
    ss = renderer_factory((40, 40), base)
    for rd in (fis, ss):
        rd.keep_resources = True
    for r in (0.05, 0.5, 1.0):
        a, b = furnace(fis, r, 1.0), furnace(ss, r, 1.0)
        ratio = a.mean() / b.mean()
        print(f"multiscatter={multiscatter} r={r}: fis {a.mean():.4f} split sum {b.mean():.4f} min/max fis {a.min():.3f} {a.max():.3f}")
        assert abs(ratio - 1) < 0.01, (r, ratio)
        if multiscatter:
            assert a.min() >= 0.93 and a.max() <= 1.03, (r, a.min(), a.max())


def test_fis_removes_the_grazing_error_of_the_split_sum(gpu):
    """Both modes on the same frames against the same truth: the room of small windows, 24-pixel spheres, 2 views.

    Fails on the split sum (its grazing bands miss by 10-18 %: docs/accuracy.md), passes with fis."""
    env = interior_room(512, seed=7)
    sp = IA.sphere_scene(env, 24)
    out = {}
    frames, truths, _, _ = IA._frames_and_truth(env, sp, {"ibl.mode": "split_sum"}, 2, 256, 1, gpu, False, False)
    out["split_sum"] = IA.band_stats(sp, frames, [f.hdr[f.mask] for f in frames], truths)
    # the G-buffer is the same in both modes: the same truth
    fis = [IA.render(sp, {"ibl.mode": "fis", "ibl.samples": 64}, 360.0 * k / 2, gpu=gpu) for k in range(2)]
    assert all(np.array_equal(a.mask, b.mask) and np.array_equal(a.n, b.n) for a, b in zip(frames, fis))
    out["fis"] = IA.band_stats(sp, fis, [f.hdr[f.mask] for f in fis], truths)
    worst = {m: max(abs(b - 1) for r in res["rows"] for b in r["bands"] if not math.isnan(b)) for m, res in out.items()}
    print({m: (round(w, 4), out[m]["flip_mean"]) for m, w in worst.items()})
    assert worst["split_sum"] > 0.08  # the error this mode removes is there, in these frames
    assert worst["fis"] <= 0.05
    assert out["fis"]["flip_mean"] < out["split_sum"]["flip_mean"]


def test_the_default_program_is_the_split_sum_and_fis_is_a_variant():
    ss = lighting.program("pbr", Variant(ibl=True))
    fis = lighting.program("pbr", Variant(ibl=True, fis=True), ibl_samples=32)
    assert "fn fis_specular" not in ss.source().text and "IBL_SAMPLES" not in dict(ss.constants)
    assert "fn fis_specular" in fis.source().text and dict(fis.constants)["IBL_SAMPLES"] == 32
    tp = transparent.program(Variant(ibl=True, fis=True), ibl_samples=8)
    assert "fn fis_specular" in tp.source().text and dict(tp.constants)["IBL_SAMPLES"] == 8


def test_blended_surfaces_shade_with_the_same_mode(renderer_factory):
    env = smooth_environment()
    sc = Scene(environment=env)
    glass = Material(base_color=(0.9, 0.9, 0.9, 0.4), roughness=0.3, metallic=0.0, alpha_mode="blend")
    sc.add("glass", Model.single("glass", P.sphere(1.0, 32, 16), glass))
    sc.camera = Camera(position=(0, 0, 3.2), target=(0, 0, 0), fov_y=45, near=0.5, far=10)
    base = {"ssao.enabled": False, "bloom.mode": "off", **SMALL_MAPS, "environment.visible": False}
    imgs = {}
    for mode in ("split_sum", "fis"):
        rd = renderer_factory((32, 32), {**base, "ibl.mode": mode, "ibl.samples": 32})
        imgs[mode] = rd.render_hdr(sc)[..., :3]
        assert rd.last_stats["passes"]["transparent"]["ran"]
    a, b = imgs["fis"], imgs["split_sum"]
    assert np.isfinite(a).all()
    covered = b.sum(-1) > 0
    ratio = a[covered].mean() / b[covered].mean()
    print(f"blended sphere, fis / split sum: {ratio:.4f}; max pixel difference {np.abs(a - b).max():.4f}")
    assert abs(ratio - 1) < 0.1 and np.abs(a - b).max() > 1e-4  # the same light, shaded by the other estimator
