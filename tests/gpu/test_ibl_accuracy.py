"""IBL maps and shading against independent integrals under an environment of small bright windows.

The split sum is only as good as its prefiltered and irradiance maps under the
light that is hardest for them: a dim room lit by small windows
(scene/interior.py). Each map texel is compared with a brute-force quadrature
over the environment's own texels (numpy), and the shaded spheres with the
Monte Carlo truth per N.V band (wgpu_cars/qa/ibl_accuracy.py).
"""

import numpy as np
import pytest
from test_ibl import cube_faces, cube_texel_dirs  # tests/gpu is on sys.path (pytest prepend import mode)

from wgpu_cars.passes.ibl import QUADRATURE_ROUGHNESS, prefilter_level_roughness
from wgpu_cars.qa import ibl_accuracy as IA
from wgpu_cars.qa.reference import ibl as RI
from wgpu_cars.scene import Environment, Material, Model, Scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.interior import LUMA, interior_room


@pytest.fixture(scope="module")
def room():
    return interior_room(256, seed=7)


def ibl_maps(renderer_factory, env, settings=None):
    r = renderer_factory((8, 8), {"environment.cube_size": 128, "ibl.prefilter_size": 64, "ibl.irradiance_size": 16, **(settings or {})})
    sc = Scene(environment=env)
    sc.add("dot", Model.single("dot", P.sphere(0.1, 8, 4), Material()))
    r.render(sc)
    return r.last_resources


def box_downsample(img, f):
    h, w = img.shape[:2]
    return img.reshape(h // f, f, w // f, f, 3).mean((1, 3))


def test_irradiance_under_small_windows_matches_brute_force(renderer_factory, gpu, room):
    res = ibl_maps(renderer_factory, room)
    irr = cube_faces(gpu.device, res["ibl_irradiance"]).reshape(-1, 3)
    dirs = cube_texel_dirs(int(np.sqrt(irr.shape[0] / 6))).reshape(-1, 3)
    sel = np.arange(0, len(dirs), 4)
    ref = RI.irradiance_brute_force(room, dirs[sel])
    ratio = (irr[sel] @ LUMA) / (ref @ LUMA)
    print(f"irradiance / brute force: {ratio.min():.4f} .. {ratio.max():.4f}")
    # filtered importance sampling with 512 samples was off by -15 % .. +71 % here
    assert np.abs(ratio - 1).max() < 0.03


@pytest.mark.parametrize("mip", [3, 4, 5])
def test_rough_prefilter_levels_under_small_windows_match_brute_force(renderer_factory, gpu, room, mip):
    res = ibl_maps(renderer_factory, room)
    pre = res["ibl_prefilter"]
    faces = cube_faces(gpu.device, pre, mip).reshape(-1, 3)
    dirs = cube_texel_dirs(int(np.sqrt(faces.shape[0] / 6))).reshape(-1, 3)
    rough = prefilter_level_roughness(mip, pre.mip_level_count)
    assert rough >= QUADRATURE_ROUGHNESS
    ref = RI.prefilter_brute_force(Environment("equirect", "room/2", image=box_downsample(room.image, 2).astype(np.float32)), dirs, rough)
    ratio = (faces @ LUMA) / (ref @ LUMA)
    print(f"prefilter mip {mip} (roughness {rough:.1f}) / brute force: {ratio.min():.4f} .. {ratio.max():.4f}")
    # filtered importance sampling with 256 samples was off by -20 % .. +110 % at these levels
    assert np.abs(ratio - 1).max() < 0.04


def band_measure(gpu, env, sphere_px, views, samples):
    """The band table at the default settings (single scattering), no disk caches."""
    return IA.measure("test", {}, sphere_px=sphere_px, views=views, samples=samples, gpu=gpu, cache=False, env=env)


def band_report(res):
    print("\n" + IA.format_table(res))
    return {r["sphere"]: r for r in res["rows"]}


def test_under_a_uniform_environment_every_band_is_exact(gpu):
    # the split sum is exact in a uniform environment: F0 A + B and the (1 - F0)(1 - c(n.v)) diffuse
    # (with kS = Fresnel-with-roughness in both, a rough dielectric was 22 % too bright at grazing angles)
    env = Environment("equirect", "uniform", image=np.ones((32, 64, 3), np.float32))
    rows = band_report(band_measure(gpu, env, sphere_px=24, views=1, samples=128))
    for name, r in rows.items():
        assert abs(r["mean"] - 1) < 0.01, (name, r["mean"])
        assert max(abs(b - 1) for b in r["bands"]) < 0.03, (name, r["bands"])


def test_band_targets_under_small_windows(gpu):
    """Issue 15's targets, at 32-pixel spheres and two views (docs/accuracy.md's table is 48 pixels, four views).

    Met, and asserted: every sphere's mean within 3 %; every band of the rough spheres (r >= 0.8, where
    main lost up to 15 % at the centre and gained 20 % at the rim) within 10 %; every band with N.V >= 0.4
    within 10 %. Not met, and not asserted: the grazing bands (N.V < 0.4) of roughness 0.1-0.5, which miss
    10 % by as much as the split sum itself does with exact maps (``ibl_accuracy.ideal``), and mean FLIP.
    """
    res = band_measure(gpu, interior_room(512, seed=7), sphere_px=32, views=2, samples=256)
    rows = band_report(res)
    for name, r in rows.items():
        assert abs(r["mean"] - 1) <= 0.03, (name, r["mean"])
        assert all(abs(b - 1) <= 0.10 for b in r["bands"][2:]), (name, r["bands"])
        if r["roughness"] >= 0.8:
            assert all(abs(b - 1) <= 0.10 for b in r["bands"]), (name, r["bands"])
    # the truth is converged well below these margins: its noise per band
    assert max(max(r["noise"]) for r in rows.values()) < 0.04
