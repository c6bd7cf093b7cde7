"""G-buffer targets of a unit quad facing the camera, against analytic values."""

import numpy as np
import pytest

from wgpu_cars.qa.bench import Bench
from wgpu_cars.scene import Camera, Material, Model, Scene, TextureRef
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.color import linear_to_srgb
from wgpu_cars.scene.scene import transform

SIZE = 64
NEAR, FAR = 0.1, 100.0


def quad_scene(material):
    sc = Scene()
    sc.add("quad", Model.single("quad", P.plane((1, 1)), material), transform((0, 0, 0), (90, 0, 0)))
    sc.camera = Camera(position=(0, 0, 3), target=(0, 0, 0), fov_y=40, near=NEAR, far=FAR)
    return sc


def render_targets(renderer_factory, material, settings=None):
    r = renderer_factory((SIZE, SIZE), settings)
    r.keep_resources = True
    r.render(quad_scene(material))
    return r, {name: r.read_resource(name) for name in r.last_resources if name.startswith(("gb_", "depth"))}


def inside(a):
    c = SIZE // 2
    return a[c - 10 : c + 10, c - 10 : c + 10]


def test_gbuffer_targets_of_a_facing_quad(renderer_factory):
    mat = Material(base_color=(0.25, 0.5, 0.75, 1.0), roughness=0.3, metallic=0.6, ao=0.8, emissive=(1.0, 2.0, 3.0), emissive_strength=2.0)
    _, t = render_targets(renderer_factory, mat)
    n = inside(t["gb_normal"])[..., :3]
    assert np.allclose(n, [0, 0, 1], atol=2e-3)
    albedo = inside(t["gb_albedo"])[..., :3].astype(int)
    expected = np.rint(linear_to_srgb(np.array([0.25, 0.5, 0.75])) * 255).astype(int)
    assert np.abs(albedo - expected).max() <= 1
    arm = inside(t["gb_arm"])[..., :3].astype(int)
    assert np.abs(arm - np.rint(np.array([0.8, 0.3, 0.6]) * 255)).max() <= 1  # flat: specular AA leaves roughness alone
    em = inside(t["gb_emissive"])[..., :3]
    assert np.allclose(em, [2.0, 4.0, 6.0], rtol=2e-3)
    # reversed Z: depth = (A z + B) / -z with A = n/(f-n), B = n f/(f-n), z = -3
    a, b = NEAR / (FAR - NEAR), NEAR * FAR / (FAR - NEAR)
    depth = inside(t["depth"])[..., 0]
    assert np.allclose(depth, (a * -3.0 + b) / 3.0, rtol=1e-5)
    # outside the quad nothing was drawn: depth stays at the far value 0
    assert np.all(t["depth"][:4, :, 0] == 0.0) and np.all(t["depth"][:, :4, 0] == 0.0)


def test_no_emissive_target_when_nothing_emits(renderer_factory):
    r, t = render_targets(renderer_factory, Material(base_color=(0.5, 0.5, 0.5, 1.0)))
    assert "gb_emissive" not in t
    assert "gb_emissive" in r.last_stats["notes"]


def test_normal_map_rotates_normal_towards_tangent(renderer_factory):
    tn = np.array([np.sin(np.radians(30)), 0.0, np.cos(np.radians(30))])
    px = np.rint((tn * 0.5 + 0.5) * 255).astype(np.uint8)
    img = np.broadcast_to(np.concatenate([px, [255]]).astype(np.uint8), (4, 4, 4)).copy()
    mat = Material(base_color=(0.5, 0.5, 0.5, 1.0), textures={"normal": TextureRef("tilted", img)})
    _, t = render_targets(renderer_factory, mat, {"lighting.specular_aa": False})
    n = inside(t["gb_normal"])[..., :3]
    # the quad's tangent (+u) is world +X, its normal world +Z
    assert np.allclose(n, [0.5, 0.0, 0.866], atol=6e-3)


def mirrored_normals(renderer_factory, double_sided):
    """Mean G-buffer normal of the quad and of its mirror image (scale x by -1), under a normal map tilted towards
    both the tangent and the bitangent; and whether the mirrored quad was drawn."""
    tn = np.array([0.5 * np.sqrt(0.5), 0.5 * np.sqrt(0.5), np.sqrt(0.75)])
    px = np.rint((tn * 0.5 + 0.5) * 255).astype(np.uint8)
    img = np.broadcast_to(np.concatenate([px, [255]]).astype(np.uint8), (4, 4, 4)).copy()
    mat = Material(base_color=(0.5, 0.5, 0.5, 1.0), double_sided=double_sided, textures={"normal": TextureRef("tilted", img)})
    r = renderer_factory((SIZE, SIZE), {"lighting.specular_aa": False})
    r.keep_resources = True
    normals, drawn = [], []
    for scale in ((1.0, 1.0, 1.0), (-1.0, 1.0, 1.0)):
        sc = Scene()
        sc.add("quad", Model.single("quad", P.plane((1, 1)), mat), transform((0, 0, 0), (90, 0, 0), scale))
        sc.camera = Camera(position=(0, 0, 3), target=(0, 0, 0), fov_y=40, near=NEAR, far=FAR)
        r.render(sc)
        drawn.append(bool(np.all(inside(r.read_resource("depth"))[..., 0] > 0)))
        normals.append(inside(r.read_resource("gb_normal"))[..., :3].reshape(-1, 3).mean(axis=0))
    assert drawn[0] and abs(normals[0][0]) > 0.3 and abs(normals[0][1]) > 0.3  # tilted in both directions
    return normals[0], normals[1], drawn[1]


@pytest.mark.parametrize("double_sided", [False, True], ids=["single_sided", "double_sided"])
def test_a_mirrored_instance_shades_as_the_mirror_image(renderer_factory, double_sided):
    # the mirror image of the quad must shade as the mirror image: normal (-nx, ny, nz). The tangent follows the
    # transform by itself; the bitangent only through the handedness, which must include the sign of the
    # transform's determinant (else the normal map's y is inverted on every mirrored copy); and the mirrored copy
    # is a front face (not culled when single-sided, not given the back face's flipped normal when double-sided)
    plain, mirrored, drawn = mirrored_normals(renderer_factory, double_sided)
    assert drawn, "the mirrored quad was culled as a back face"
    assert np.allclose(mirrored, plain * [-1, 1, 1], atol=6e-3), (plain, mirrored)


def test_alpha_mask_cuts_out_and_dither_thins_out(renderer_factory):
    img = np.full((8, 8, 4), 255, np.uint8)
    img[:, :4, 3] = 0  # left half transparent
    mask = Material(base_color=(1, 1, 1, 1), alpha_mode="mask", textures={"base_color": TextureRef("half", img)})
    _, t = render_targets(renderer_factory, mask)
    d = inside(t["depth"])[..., 0]
    assert np.all(d[:, :8] == 0.0) and np.all(d[:, -8:] > 0.0)
    glass = Material(base_color=(1, 1, 1, 1), opacity=0.5, alpha_mode="dither")
    _, t = render_targets(renderer_factory, glass)
    covered = float((inside(t["depth"])[..., 0] > 0).mean())
    assert covered == pytest.approx(0.5, abs=0.02)


def test_position_from_depth_keeps_precision_far_from_the_origin(gpu):
    res = Bench(None, (64, 36), 1, True, gpu=gpu).precision(offsets=(0.0, 1e4, 1e5))
    for r in res:
        assert r["depth_reconstruction_max_error_m"] < 1e-4, r  # a wall 10 m away: sub-0.1 mm at any offset
    assert res[1]["fp16_position_max_error_m"] > 1.0  # the original's fp16 target is metres off at 10 km
    assert res[2]["fp16_position_max_error_m"] == float("inf")  # and overflows at 100 km
