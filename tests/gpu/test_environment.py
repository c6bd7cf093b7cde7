"""The environment cube (passes/equirect_to_cube.wgsl, a compute shader: no GLSL ES 3.00 reference can exist) against
an independent oracle: the GPU's own cube-map sampling.

The equirectangular image encodes its own direction, ``0.5 + 0.5 d`` per texel, with d from the documented
convention (scene/environment.py, ``equirect_directions``). The renderer converts it to a cube; the skybox pass
samples that cube by view direction with the hardware's face selection (Vulkan / WebGPU cube conventions). So
every sky pixel must show ``0.5 + 0.5 R(d)`` for its own view direction d, rotated by ``environment.rotation``.
A wrong cube face, a mirrored or shifted u, a flipped v or a wrong rotation sign is wrong by O(1) somewhere;
interpolation of the smooth image costs 2e-3 (measured), the test allows 1e-2.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wgpu_cars.qa.testing import inv_view_proj
from wgpu_cars.scene import Camera, Environment, Scene
from wgpu_cars.scene.environment import equirect_directions

SIZE = (64, 48)
# six views: the four horizontal directions, up and down (fov 100: the views overlap, every cube face is seen)
VIEWS = [((1, 0, 0), (0, 1, 0)), ((-1, 0, 0), (0, 1, 0)), ((0, 0, 1), (0, 1, 0)), ((0, 0, -1), (0, 1, 0)),
         ((0, 1, 0), (0, 0, -1)), ((0, -1, 0), (0, 0, 1))]


def direction_scene() -> Scene:
    d = equirect_directions(128, 256)
    env = Environment("equirect", "direction-coded", image=(0.5 + 0.5 * d).astype(np.float32))
    return Scene(name="sky", environment=env)


def view_dirs(cam: Camera) -> np.ndarray:
    """Unit world directions through every pixel centre (reversed Z: depth 0 is the far plane)."""
    w, h = SIZE
    inv = inv_view_proj(cam, SIZE).astype(np.float64)
    ys, xs = np.mgrid[0:h, 0:w]
    ndc = np.stack([(xs + 0.5) / w * 2 - 1, 1 - (ys + 0.5) / h * 2, np.full(xs.shape, 0.5), np.ones(xs.shape)], -1)
    p = ndc @ inv.T
    d = p[..., :3] / p[..., 3:4]
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


@pytest.mark.parametrize("rotation", [0.0, 70.0])
def test_sky_shows_the_equirect_direction_in_every_view(renderer_factory, rotation):
    sc = direction_scene()
    r = renderer_factory(SIZE, {"environment.cube_size": 64, "environment.rotation": rotation, "environment.intensity": 1.0,
                                "ibl.enabled": False, "bloom.mode": "off"})
    c, s = math.cos(math.radians(rotation)), math.sin(math.radians(rotation))
    worst = 0.0
    for fwd, up in VIEWS:
        cam = Camera(position=(0.0, 0.0, 0.0), target=fwd, up=up, fov_y=100.0, near=0.1, far=10.0)
        hdr = r.render_hdr(sc, cam)[..., :3].astype(np.float64)
        d = view_dirs(cam)
        # common/envmap.wgsl env_rotate: the lookup direction for rotation theta about +Y
        rd = np.stack([c * d[..., 0] + s * d[..., 2], d[..., 1], -s * d[..., 0] + c * d[..., 2]], -1)
        err = np.abs(hdr - (0.5 + 0.5 * rd))
        worst = max(worst, float(err.max()))
        assert err.max() < 0.01, f"view {fwd}: sky off by {err.max():.3f} (mean {err.mean():.4f})"
    print(f"sky vs direction, rotation {rotation}: max error {worst:.4f}")  # shown with -s


def test_an_invisible_environment_shows_the_background_and_lights_the_same(renderer_factory):
    """``environment.visible=false`` (the setting recipe's example, docs/architecture.md): no sky pass, the scene's
    background colour where nothing is drawn, and every lit pixel exactly as with the sky shown."""
    from wgpu_cars.scene import Material, Model  # noqa: PLC0415  (kept beside the one test that needs them)
    from wgpu_cars.scene import primitives as P  # noqa: PLC0415

    sc = direction_scene()
    sc.background = (0.25, 0.5, 0.75)
    sc.add("ball", Model.single("ball", P.sphere(0.5, 24, 12), Material(base_color=(0.8, 0.3, 0.1, 1.0), roughness=0.4)))
    sc.camera = Camera(position=(0.0, 0.0, 2.0), target=(0.0, 0.0, 0.0), fov_y=60.0, near=0.1, far=10.0)
    quick = {"environment.cube_size": 32, "ibl.irradiance_size": 8, "ibl.prefilter_size": 16, "bloom.mode": "off", "ssao.enabled": False}
    shown = renderer_factory(SIZE, quick)
    hidden = renderer_factory(SIZE, {**quick, "environment.visible": False})
    a, b = shown.render_hdr(sc), hidden.render_hdr(sc)
    assert hidden.last_stats["passes"]["skybox"] == {"ran": False, "reason": "environment.visible=false"}
    assert shown.last_stats["passes"]["skybox"]["ran"]
    depth = hidden.read_resource("depth")[..., 0]
    sky, ball = depth == 0.0, depth > 0.0
    assert sky.any() and ball.any()
    assert np.allclose(b[sky][:, :3], sc.background, atol=1e-3)  # the background colour, not the environment
    assert not np.allclose(a[sky][:, :3], sc.background, atol=0.05)
    assert np.array_equal(a[ball], b[ball])  # lit by the same environment (IBL on in both)
