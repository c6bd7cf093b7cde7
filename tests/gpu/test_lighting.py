"""The deferred lighting pass against the numpy mirror (wgpu_cars/qa/reference/brdf.py).

Every geometry pixel is shaded again in float64 from what the G-buffer
stores (normal, albedo as the device decodes its sRGB bytes, ARM, depth),
with the position rebuilt from depth as common/camera.wgsl does, and
compared with the pass's HDR output.

Tolerance, per pixel: ``2e-4 + |ref| * (2^-10 + 3e-4)``. The HDR target is
rgba16float and Vulkan lets an implementation round float -> half toward
zero (lavapipe does: measured outputs sit up to one half-float ulp, 2^-10
relative, below the reference, never above by more than rounding), and fp32
shading adds ~1e-4 relative. Blinn-Phong adds ``shininess * 1.2e-7``
relative: ``pow(n.h, s)`` with s up to 8192 turns the ~2 ulp fp32 error of
n.h into ``s * 1.2e-7``. For values up to 1 the bound is below 1.5e-3, inside
the 2e-3 the brief allows.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wgpu_cars.passes.lighting import LightingPass
from wgpu_cars.qa.reference import brdf as RB
from wgpu_cars.qa.reference import lighting as RL
from wgpu_cars.qa.testing import PassHarness, inv_view_proj, rel_positions
from wgpu_cars.scene import Camera, Material, Model, Scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.lights import Light
from wgpu_cars.scene.scene import transform

SIZE = 96
FP16_ULP = 2.0**-10


@pytest.fixture(scope="module")
def srgb_table(gpu):
    """What a shader reads for each rgba8unorm-srgb code on this device."""
    return PassHarness((16, 16), gpu=gpu).srgb8_decode_table().astype(np.float64)


# -- the mirror of passes/lighting.wgsl fs_main: wgpu_cars/qa/reference/lighting.py (also the stress run's oracle) --------

packed_lights = RL.packed_lights
shade_reference = RL.shade


def tolerance(ref, model, s):
    tol = 2e-4 + np.abs(ref) * (FP16_ULP + 3e-4)
    if model == "blinn_phong":
        tol = tol + np.abs(ref) * (s.shininess * 1.2e-7)[..., None]
    return tol


def compare(name, got, ref, mask, model, s):
    err = np.abs(got[..., :3].astype(np.float64) - ref)
    tol = tolerance(ref, model, s)
    bad = (err > tol) & mask[..., None]
    small = mask[..., None] & (np.abs(ref) <= 1.0)
    big = mask[..., None] & (np.abs(ref) > 1.0)
    abs_small = float(err[small].max()) if small.any() else 0.0
    rel_big = float((err / np.maximum(np.abs(ref), 1e-30))[big].max()) if big.any() else 0.0
    print(f"{name}: max abs err (|ref| <= 1) {abs_small:.3g}, max rel err (|ref| > 1) {rel_big:.3g}")  # shown with -s
    assert not bad.any(), (
        f"{name}: {int(bad.any(axis=-1).sum())} of {int(mask.sum())} pixels off; worst "
        f"err {float(err[bad].max()):.4g} where tol {float(tol[bad][np.argmax(err[bad])]):.4g}; "
        f"max abs (ref<=1) {abs_small:.3g}, max rel (ref>1) {rel_big:.3g}")
    assert abs_small <= 2e-3
    return abs_small, rel_big


# -- the real renderer: a sphere, a plane --------------------------------------------------


def gbuffer_of(r, srgb_table):
    depth = r.read_resource("depth")[..., 0]
    return {
        "depth": depth,
        "normal": r.read_resource("gb_normal")[..., :3].astype(np.float64),
        "albedo": srgb_table[r.read_resource("gb_albedo")[..., :3]],
        "arm": r.read_resource("gb_arm")[..., :3] / 255.0,
    }


def render_and_reference(renderer_factory, srgb_table, scene, model, settings=None):
    s = {"lighting.model": model, "lighting.specular_aa": False}
    s.update(settings or {})
    r = renderer_factory((SIZE, SIZE), s)
    r.keep_resources = True
    hdr = r.render_hdr(scene)
    g = gbuffer_of(r, srgb_table)
    p = rel_positions(inv_view_proj(scene.camera, (SIZE, SIZE)), g["depth"])
    ambient = np.asarray(scene.ambient) * r.resolve_settings(scene).settings.lighting.ambient
    ref, surf = shade_reference(model, p, g["normal"], g["albedo"], g["arm"], packed_lights(scene.lights, scene.camera.eye), ambient)
    return hdr, ref, surf, g, p


def sphere_scene(roughness, metallic, lights, ambient=(0.0, 0.0, 0.0)):
    sc = Scene(ambient=ambient)  # environment None: no IBL, constant ambient
    mat = Material(base_color=(0.9, 0.6, 0.3, 1.0), roughness=roughness, metallic=metallic, ao=0.7)
    sc.add("sphere", Model.single("sphere", P.sphere(1.0, 64, 32), mat))
    sc.lights = lights
    sc.camera = Camera(position=(0.0, 0.5, 3.2), target=(0.0, 0.0, 0.0), fov_y=45.0, near=0.5, far=10.0)
    return sc


SUN = Light("directional", color=(1.0, 0.9, 0.8), intensity=3.0, direction=(-0.4, -0.6, -0.7))


@pytest.mark.parametrize("model", ["pbr", "blinn_phong"])
@pytest.mark.parametrize("metallic", [0.0, 1.0])
@pytest.mark.parametrize("roughness", [0.05, 0.5, 1.0])
def test_sphere_under_a_directional_light_matches_the_mirror(renderer_factory, srgb_table, model, metallic, roughness):
    sc = sphere_scene(roughness, metallic, [SUN])
    hdr, ref, surf, g, _ = render_and_reference(renderer_factory, srgb_table, sc, model)
    geo = g["depth"] > 0.0
    assert geo.mean() > 0.3  # the sphere fills the middle of the view
    compare(f"sphere-{model}-m{metallic}-r{roughness}", hdr, ref, geo, model, surf)
    facing = geo & (RB.dot(g["normal"], -np.asarray(SUN.direction)) > 0.05)
    assert facing.sum() > 0.3 * geo.sum() and ref[facing].max() > 0.1  # the comparison covered lit pixels
    assert np.allclose(hdr[~geo][..., :3], sc.background, rtol=FP16_ULP, atol=0.0)  # sky pixels are not shaded


def test_sphere_with_specular_aa_and_ambient(renderer_factory, srgb_table):
    # specular AA widens the stored roughness at the silhouette; the mirror reads the stored value, so it
    # is accounted for; the constant ambient (no IBL) is scene.ambient * lighting.ambient * albedo * AO
    sc = sphere_scene(0.05, 0.0, [SUN], ambient=(0.05, 0.1, 0.2))
    hdr, ref, surf, g, _ = render_and_reference(renderer_factory, srgb_table, sc, "pbr",
                                                {"lighting.specular_aa": True, "lighting.ambient": 2.0})
    geo = g["depth"] > 0.0
    compare("sphere-specular_aa-ambient", hdr, ref, geo, "pbr", surf)
    assert g["arm"][..., 1][geo].max() > 13.5 / 255.0  # the widening happened somewhere
    dark = geo & (RB.dot(g["normal"], -np.asarray(SUN.direction)) < -0.2)
    ambient_only = 2.0 * np.array([0.05, 0.1, 0.2]) * g["albedo"][dark] * g["arm"][dark][:, :1]
    assert np.allclose(hdr[dark][:, :3], ambient_only, rtol=2e-3, atol=1e-5)


def plane_scene(light):
    sc = Scene(ambient=(0.0, 0.0, 0.0))
    mat = Material(base_color=(0.7, 0.7, 0.7, 1.0), roughness=0.6, metallic=0.0)
    sc.add("floor", Model.single("floor", P.plane((5.0, 5.0)), mat), transform((0.0, 0.0, 0.0)))
    sc.lights = [light]
    sc.camera = Camera(position=(0.0, 4.0, 0.0), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, -1.0), fov_y=55.0, near=0.5, far=20.0)
    return sc


@pytest.mark.parametrize("model", ["pbr", "blinn_phong"])
def test_point_light_falloff_and_range(renderer_factory, srgb_table, model):
    light = Light("point", color=(1.0, 0.8, 0.6), intensity=2.0, position=(0.3, 0.6, -0.2), range=1.6)
    sc = plane_scene(light)
    hdr, ref, surf, g, p = render_and_reference(renderer_factory, srgb_table, sc, model)
    geo = g["depth"] > 0.0
    assert geo.all()  # the plane fills the view
    compare(f"point-{model}", hdr, ref, geo, model, surf)
    d = np.linalg.norm(p - (np.asarray(light.position) - sc.camera.eye), axis=-1)
    outside = d > light.range * (1 + 1e-4)
    inside = d < light.range * 0.95
    assert outside.sum() > 1000 and inside.sum() > 1000
    assert np.all(hdr[outside][:, :3] == 0.0)  # the window reaches exactly 0 at the range
    assert np.all(hdr[inside][:, :3] > 0.0)
    # the row through the light's foot falls off as the formula says: compare the ratio of pixels
    # (BRDF differences aside, a Lambert-dominated floor follows cos / d^2 x window)
    row = SIZE // 2
    foot = np.argmin(d[row])
    ratio_gpu = hdr[row, :, 1] / hdr[row, foot, 1]
    ratio_ref = ref[row, :, 1] / ref[row, foot, 1]
    m = ~outside[row]
    assert np.allclose(ratio_gpu[m], ratio_ref[m], rtol=3e-3, atol=1e-6)


def test_spot_light_cone(renderer_factory, srgb_table):
    light = Light("spot", color=(1.0, 1.0, 1.0), intensity=3.0, position=(0.2, 1.2, 0.1), direction=(0.2, -1.0, 0.1),
                  range=4.0, inner_angle=15.0, outer_angle=25.0)
    sc = plane_scene(light)
    hdr, ref, surf, g, p = render_and_reference(renderer_factory, srgb_table, sc, "pbr")
    geo = g["depth"] > 0.0
    compare("spot-pbr", hdr, ref, geo, "pbr", surf)
    to_p = p - (np.asarray(light.position) - sc.camera.eye)
    cos_a = RB.dot(to_p / np.linalg.norm(to_p, axis=-1, keepdims=True), np.asarray(light.direction))
    c_out, c_in = math.cos(math.radians(25.0)), math.cos(math.radians(15.0))
    outside = cos_a < c_out - 1e-5
    core = cos_a > c_in + 1e-5
    ring = (cos_a > c_out + 1e-3) & (cos_a < c_in - 1e-3)
    assert outside.sum() > 1000 and core.sum() > 50 and ring.sum() > 50
    assert np.all(hdr[outside][:, :3] == 0.0)  # exactly 0 outside the outer cone
    assert np.all(hdr[core][:, :3] > 0.0) and np.all(hdr[ring][:, :3] > 0.0)
    # inside the inner cone the spot factor is 1: the pixel equals a point light's
    point = Light("point", color=light.color, intensity=light.intensity, position=light.position, range=light.range)
    ref_point, _ = shade_reference("pbr", p, g["normal"], g["albedo"], g["arm"], packed_lights([point], sc.camera.eye))
    assert np.allclose(hdr[core][:, :3], ref_point[core], rtol=FP16_ULP + 3e-4, atol=2e-4)


# -- G-buffers filled by hand (wgpu_cars.qa.testing.PassHarness) -----------------------------------


H = 32


def harness_scene(lights):
    sc = Scene(ambient=(0.02, 0.03, 0.04))
    sc.lights = lights
    sc.camera = Camera(position=(0.0, 0.0, 3.0), target=(0.0, 0.0, 0.0), fov_y=50.0, near=0.1, far=50.0)
    return sc


def rgba(a, alpha=1.0):
    return np.concatenate([a, np.full(a.shape[:-1] + (1,), alpha, a.dtype)], axis=-1)


@pytest.mark.parametrize("model", ["pbr", "blinn_phong"])
def test_random_gbuffer_and_highlight_peaks_match_the_mirror(gpu, srgb_table, model):
    """Random G-buffer texels, and normals set to the exact half vector (the GGX/Blinn-Phong peak)."""
    lights = [
        Light("directional", color=(1.0, 1.0, 1.0), intensity=0.5, direction=(0.3, -0.5, -0.8)),
        Light("point", color=(0.9, 1.0, 0.8), intensity=3.0, position=(0.5, 0.4, 1.0), range=6.0),
        Light("spot", color=(1.0, 0.7, 0.5), intensity=5.0, position=(-0.6, 0.8, 1.5), direction=(0.3, -0.4, -1.0),
              range=8.0, inner_angle=20.0, outer_angle=40.0),
    ]
    h = PassHarness((H, H), harness_scene(lights), gpu=gpu)
    rng = np.random.default_rng(4)
    depth = rng.uniform(0.02, 0.05, (H, H)).astype(np.float32)  # about 2-5 m in front of the camera
    p = h.positions(depth)
    n = rng.normal(size=(H, H, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    v = -p / np.linalg.norm(p, axis=-1, keepdims=True)
    n = np.where((RB.dot(n, v) < 0)[..., None], -n, n)  # mostly front-facing, as a G-buffer is
    # left half of the bottom rows: the exact half vector of the directional light
    l0 = -np.asarray(lights[0].direction)
    hv = (v + l0) / np.linalg.norm(v + l0, axis=-1, keepdims=True)
    n[H // 2 :, : H // 2] = hv[H // 2 :, : H // 2]
    albedo8 = rng.integers(0, 256, (H, H, 3), dtype=np.uint8)
    arm8 = rng.integers(0, 256, (H, H, 3), dtype=np.uint8)
    arm8[H // 2 :, : H // 2, 1] = rng.choice([0, 13, 40], (H // 2, H // 2))  # smooth: sharp peaks
    arm8[H // 2 :, : H // 2, 2] = rng.choice([0, 255], (H // 2, H // 2))
    normal16 = n.astype(np.float16)
    out = h.run(LightingPass, {
        "depth": depth,
        "gb_normal": rgba(normal16.astype(np.float32)),
        "gb_albedo": rgba(albedo8, 255).astype(np.uint8),
        "gb_arm": rgba(arm8, 127).astype(np.uint8),  # alpha: the specular level 0.5 (F0 0.04), common/gbuffer.wgsl
    }, settings={"lighting.model": model})["hdr"]
    ref, surf = shade_reference(model, p, normal16.astype(np.float64), srgb_table[albedo8], arm8 / 255.0,
                                packed_lights(lights, h.camera.eye), np.asarray(h.scene.ambient))
    everywhere = np.ones((H, H), bool)
    compare(f"harness-random-{model}", out, ref, everywhere, model, surf)
    # the peaks were hit: GGX at roughness 0.045 peaks at 1 / (pi alpha^2) = 7.8e4, normalised
    # Blinn-Phong at shininess 8192 at (s + 8) / (8 pi) = 326 (times F0 and the light)
    print(f"harness peak {model}: {ref[H // 2 :, : H // 2].max():.4g}")  # shown with -s
    assert ref[H // 2 :, : H // 2].max() > (1e3 if model == "pbr" else 50.0)
    assert np.all(out[..., 3] == 1.0)


def adversarial_gbuffer(h: PassHarness, rng):
    """Every kind of texel the G-buffer formats can hold, and more."""
    depth = rng.uniform(0.0, 1.0, (H, H)).astype(np.float32)
    depth[0, :8] = [1.0, 1e-30, 1e-7, 0.5, 0.99999, 1.0, 0.0, np.float32(1.0 - 2**-24)]  # near plane, far, sky
    depth[1, :] = 0.04
    p = h.positions(depth)
    v = RB.safe_normalize(-p, np.array([0.0, 0.0, 1.0]))
    n = rng.normal(size=(H, H, 3)) * rng.choice([1e-8, 1e-3, 1.0, 1e3, 6e4], (H, H, 1))
    specials = np.array([[0, 0, 0], [np.nan, 0, 1], [np.inf, 0, 0], [-np.inf, np.inf, 0], [np.nan] * 3, [65504, 65504, 65504],
                         [1e-7, 0, 0], [6e-8, 6e-8, 6e-8], [0, 0, -1], [0, 0, 1]], dtype=np.float64)
    idx = rng.integers(0, len(specials), (H, H))
    pick = rng.uniform(size=(H, H)) < 0.3
    n[pick] = specials[idx[pick]]
    # grazing and back-facing: normals perpendicular to v, or just past it
    t = np.cross(v, rng.normal(size=(H, H, 3)))
    t /= np.linalg.norm(t, axis=-1, keepdims=True)
    graze = rng.uniform(size=(H, H)) < 0.2
    tilt = rng.choice([0.0, -1e-4, 1e-4, -0.3], (H, H))
    n[graze] = (t + tilt[..., None] * v)[graze]
    albedo = rng.integers(0, 256, (H, H, 3), dtype=np.uint8)
    albedo[0] = 255
    albedo[1] = 0
    arm = rng.integers(0, 256, (H, H, 3), dtype=np.uint8)
    arm[2, :, 1] = 0  # roughness 0
    arm[3, :, 1] = 255
    arm[4, :, 2] = 255  # metallic with black albedo: F0 = 0
    arm[4, :, 1] = 0
    emissive = rng.normal(size=(H, H, 3)) * rng.choice([0.0, 1.0, 1e4, 1e6], (H, H, 1))
    emissive[5, :4] = [[np.nan, 0, 0], [np.inf, np.inf, np.inf], [-np.inf, 1, 1], [-1e5, 1e5, 0]]
    return depth, n, albedo, arm, emissive


HUGE_LIGHTS = [
    Light("directional", color=(1.0, 1.0, 1.0), intensity=1e7, direction=(0.0, 0.0, -1.0)),
    Light("directional", color=(1e3, 1e3, 1e3), intensity=1e7, direction=(0.3, 0.2, -1.0)),  # 1e10 > half max
    Light("directional", color=(1.0, 1.0, 1.0), intensity=1e30, direction=(0.0, 1.0, 0.0)),  # the largest radiance a Light accepts
    Light("point", color=(1.0, 1.0, 1.0), intensity=1e7, position=(0.0, 0.0, 0.0), range=100.0),
    Light("point", color=(5e4, 5e4, 5e4), intensity=1e3, position=(0.1, -0.1, 0.5), range=1e6),
    Light("spot", color=(1.0, 1.0, 1.0), intensity=1e9, position=(0.0, 0.0, 2.9), direction=(0.0, 0.0, -1.0),
          range=50.0, inner_angle=0.0, outer_angle=0.0),  # zero-width cone
    Light("spot", color=(1.0, 1.0, 1.0), intensity=1e7, position=(0.0, 0.3, 1.0), direction=(0.0, -0.3, -1.0),
          range=1e-3, inner_angle=89.0, outer_angle=89.0),  # tiny range
]


@pytest.mark.parametrize("model", ["pbr", "blinn_phong"])
@pytest.mark.parametrize("emissive", [False, True])
@pytest.mark.parametrize("formats", ["gbuffer", "float"])
def test_lighting_never_outputs_nan_or_inf(gpu, model, emissive, formats):
    h = PassHarness((H, H), harness_scene(HUGE_LIGHTS), gpu=gpu)
    rng = np.random.default_rng(7)
    depth, n, albedo, arm, em = adversarial_gbuffer(h, rng)
    inputs = {"depth": depth, "gb_normal": rgba(n.astype(np.float32))}
    if formats == "gbuffer":
        inputs["gb_albedo"] = rgba(albedo, 255).astype(np.uint8)
        inputs["gb_arm"] = rgba(arm, 255).astype(np.uint8)
    else:
        # the pass must not rely on the G-buffer's unorm formats to keep albedo and ARM in range
        wild = np.array([np.nan, np.inf, -np.inf, -5.0, 1e4, 0.0, 1.0, 0.5])
        a = wild[rng.integers(0, len(wild), (H, H, 3))]
        m = wild[rng.integers(0, len(wild), (H, H, 3))]
        inputs["gb_albedo"] = (rgba(a), "rgba16float")
        inputs["gb_arm"] = (rgba(m), "rgba16float")
    if emissive:
        inputs["gb_emissive"] = rgba(em.astype(np.float32))
    out = h.run(LightingPass, inputs, settings={"lighting.model": model})["hdr"]  # emissive: when gb_emissive is given
    assert np.all(np.isfinite(out)), f"{int((~np.isfinite(out)).sum())} non-finite values"
    assert out.min() >= 0.0 and out.max() <= 65504.0
    geo = depth > 0.0
    assert np.all(out[geo][:, 3] == 1.0)
    assert out[geo][:, :3].max() == 65504.0  # the huge lights did saturate something (they were applied)


def test_a_light_too_bright_for_float32_is_rejected_and_the_brightest_allowed_does_not_black_out_others(gpu):
    # colour x intensity beyond float32 would pack as +Inf, and 0 * Inf = NaN would black out other lights
    with pytest.raises(ValueError, match="colour x intensity must be <= 1e\\+30"):
        Light("directional", intensity=1e39, direction=(0.0, 0.0, 1.0))
    sun = Light("directional", intensity=1.0, direction=(0.0, 0.0, -1.0))
    behind = Light("directional", intensity=1e30, direction=(0.0, 0.0, 1.0))  # lights only the back side
    depth = np.full((H, H), 0.5, np.float32)
    inputs = {"depth": depth, "gb_normal": rgba(np.tile(np.array([0.0, 0.0, 1.0], np.float32), (H, H, 1))),
              "gb_albedo": np.full((H, H, 4), 200, np.uint8), "gb_arm": np.full((H, H, 4), 128, np.uint8)}
    alone = PassHarness((H, H), harness_scene([sun]), gpu=gpu).run(LightingPass, inputs)["hdr"]
    both = PassHarness((H, H), harness_scene([sun, behind]), gpu=gpu).run(LightingPass, inputs)["hdr"]
    assert alone[..., :3].min() > 0.0
    assert np.array_equal(both, alone)
