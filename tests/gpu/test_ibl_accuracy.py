"""IBL maps and shading against independent integrals under an environment of small bright windows.

The split sum is only as good as its prefiltered and irradiance maps under the
light that is hardest for them: a dim room lit by small windows
(scene/interior.py). Each map texel is compared with a brute-force quadrature
over the environment's own texels (numpy), and the shaded spheres with the
Monte Carlo truth per N.V band (wgpu_cars/ibl_accuracy.py).
"""

import numpy as np
import pytest

from wgpu_cars.gpu import textures as T
from wgpu_cars.reference import ibl as RI
from wgpu_cars.scene import Environment, Material, Model, Scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.interior import LUMA, interior_room

from test_ibl import cube_faces, cube_texel_dirs  # tests/gpu is on sys.path (pytest prepend import mode)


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


@pytest.mark.parametrize("mip", [2, 3, 4, 5])
def test_rough_prefilter_levels_under_small_windows_match_brute_force(renderer_factory, gpu, room, mip):
    res = ibl_maps(renderer_factory, room)
    pre = res["ibl_prefilter"]
    faces = cube_faces(gpu.device, pre, mip).reshape(-1, 3)
    dirs = cube_texel_dirs(int(np.sqrt(faces.shape[0] / 6))).reshape(-1, 3)
    rough = mip / (pre.mip_level_count - 1)
    ref = RI.prefilter_brute_force(Environment("equirect", "room/2", image=box_downsample(room.image, 2).astype(np.float32)), dirs, rough)
    ratio = (faces @ LUMA) / (ref @ LUMA)
    print(f"prefilter mip {mip} (roughness {rough:.1f}) / brute force: {ratio.min():.4f} .. {ratio.max():.4f}")
    # filtered importance sampling with 256 samples was off by -20 % .. +110 % at these levels
    assert np.abs(ratio - 1).max() < 0.04
