"""Shadows against a CPU ray test: boxes on a plane under a directional light (one map or 2-4 cascades), a point
light (cube map) and a spot light; and the cascade choice against the split distances."""

import numpy as np
import pytest
import wgpu

from wgpu_cars.gpu import textures as Tx
from wgpu_cars.passes import debug
from wgpu_cars.passes.lighting import LightingPass
from wgpu_cars.qa.testing import PassHarness
from wgpu_cars.scene import Camera, Light, Material, Model, Scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.scene import transform

SIZE = (128, 96)
BOX_LO, BOX_HI = np.array([-0.5, 0.0, -0.5]), np.array([0.5, 1.0, 0.5])
# boxes spread in depth for the cascades (axis-aligned, unit size): near the camera, at the origin, far away
SPREAD = [(1.6, 1.8), (0.0, 0.0), (-2.5, -4.0), (1.5, -9.0)]


def box_scene(light):
    sc = Scene()
    sc.add("ground", Model.single("ground", P.plane((12, 12)), Material(base_color=(0.7, 0.7, 0.7, 1), roughness=0.8)))
    sc.add("box", Model.single("box", P.box((1, 1, 1)), Material(base_color=(0.7, 0.3, 0.2, 1))), transform((0, 0.5, 0)))
    sc.lights = [light]
    sc.ambient = (0.0, 0.0, 0.0)  # direct light only: HDR ratios are pure visibility
    sc.camera = Camera(position=(3.0, 5.0, 5.0), target=(0.0, 0.0, 0.5), fov_y=55, near=0.1, far=50)
    return sc


def ray_hits_box(origins, dirs, max_t, boxes=((BOX_LO, BOX_HI),)):
    """Slab test of rays against the boxes; dirs need not be unit."""
    hit = np.zeros(len(origins), bool)
    for lo, hi in boxes:
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / dirs
            t0 = (lo - origins) * inv
            t1 = (hi - origins) * inv
        tmin = np.nanmax(np.minimum(t0, t1), axis=1)
        tmax = np.nanmin(np.maximum(t0, t1), axis=1)
        hit |= (tmax >= np.maximum(tmin, 1e-4)) & (tmin < max_t)
    return hit


def ground_positions(r, sc):
    """World positions of the ground pixels, from the depth buffer (reversed Z)."""
    depth = r.read_resource("depth")[:, :, 0]
    cam = sc.camera
    w, h = SIZE
    vp = cam.projection(w / h) @ cam.view()
    inv = np.linalg.inv(vp)
    ys, xs = np.mgrid[0:h, 0:w]
    ndc = np.stack([(xs + 0.5) / w * 2 - 1, 1 - (ys + 0.5) / h * 2, depth, np.ones_like(depth)], axis=-1)
    p = ndc @ inv.T
    p = p[..., :3] / p[..., 3:4]
    on_ground = (depth > 0) & (np.abs(p[..., 1]) < 1e-3) & (np.abs(p[..., 0]) < 5.5) & (np.abs(p[..., 2]) < 5.5)
    return p, on_ground


def expected_shadow(p, mask, to_light, max_t, band=0.08, boxes=((BOX_LO, BOX_HI),)):
    """(shadowed, certain): certain excludes a band around the shadow edge (penumbra of the filter)."""
    pts = p[mask]
    hits = []
    band = np.broadcast_to(band, (len(pts),))[:, None]  # a number, or one per pixel
    for dx, dz in ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)):
        q = pts + band * np.array([dx, 0.0, dz])
        hits.append(ray_hits_box(q, to_light(q), max_t(q), boxes))
    hits = np.array(hits)
    return hits[0], np.all(hits == hits[0], axis=0)


@pytest.mark.parametrize("filt", ["hard", "pcf", "poisson"])
def test_directional_shadow_matches_ray_test(renderer_factory, filt):
    direction = np.array([0.6, -1.0, 0.35])  # the shadow falls towards the camera
    direction /= np.linalg.norm(direction)
    sc = box_scene(Light("directional", intensity=3.0, direction=tuple(direction), cast_shadows=True))
    r = renderer_factory(SIZE, {"shadows.filter": filt, "shadows.map_size": 1024, "ssao.enabled": False})
    r.keep_resources = True
    vis = r.render(sc, debug_view="shadow_factor")[:, :, 0].astype(float) / 255.0
    p, ground = ground_positions(r, sc)
    shadowed, certain = expected_shadow(p, ground, lambda q: np.tile(-direction, (len(q), 1)), lambda q: np.full(len(q), 1e9))
    v = vis[ground]
    assert shadowed.sum() > 100 and (~shadowed).sum() > 1000  # the scene has both
    wrong = (v[certain] < 0.5) != shadowed[certain]
    print(f"directional {filt}: {wrong.mean():.3%} on the wrong side, {np.mean(v[certain & ~shadowed] < 1.0):.3%} acne")  # shown with -s
    assert wrong.mean() < 0.002, f"{wrong.sum()} of {certain.sum()} pixels disagree with the ray test"
    # no acne: on the certainly-lit plane the shadow factor is exactly 0 (visibility 1) for >= 99.9% of pixels
    lit = certain & ~shadowed
    assert np.mean(v[lit] == 1.0) >= 0.999


def test_point_light_cube_shadow_matches_ray_test(renderer_factory):
    lp = np.array([-1.3, 1.6, -0.9])  # behind the box, seen from the camera
    sc = box_scene(Light("point", intensity=40.0, position=tuple(lp), range=20.0, cast_shadows=True))
    r = renderer_factory(SIZE, {"ssao.enabled": False})
    r.keep_resources = True
    lit_img = r.render_hdr(sc)[:, :, :3].sum(axis=2)
    ref = renderer_factory(SIZE, {"ssao.enabled": False, "shadows.enabled": False}).render_hdr(sc)[:, :, :3].sum(axis=2)
    p, ground = ground_positions(r, sc)
    shadowed, certain = expected_shadow(p, ground, lambda q: lp - q, lambda q: np.ones(len(q)), band=0.06)
    ratio = lit_img[ground] / np.maximum(ref[ground], 1e-6)  # 1 lit, 0 shadowed
    assert shadowed.sum() > 100
    wrong = (ratio[certain] < 0.5) != shadowed[certain]
    print(f"point: {wrong.mean():.3%} on the wrong side, {np.mean(ratio[certain & ~shadowed] <= 0.999):.3%} acne")  # shown with -s
    assert wrong.mean() < 0.003, f"{wrong.sum()} of {certain.sum()} pixels disagree"
    assert np.mean(ratio[certain & ~shadowed] > 0.999) >= 0.999  # no acne


def spread_scene(light):
    sc = box_scene(light)
    sc.objects[1].set_transforms(np.stack([transform((x, 0.5, z)) for x, z in SPREAD]))
    sc.camera = Camera(position=(3.0, 3.5, 5.5), target=(0.0, 0.0, -2.0), fov_y=55, near=0.1, far=30)
    return sc


SPREAD_BOXES = [(BOX_LO + np.array([x, 0.0, z]), BOX_HI + np.array([x, 0.0, z])) for x, z in SPREAD]


@pytest.mark.parametrize("cascades", [2, 4])
@pytest.mark.parametrize("filt", ["hard", "pcf"])
def test_cascaded_directional_shadow_matches_ray_test(renderer_factory, filt, cascades):
    direction = np.array([0.6, -1.0, 0.35])
    direction /= np.linalg.norm(direction)
    sc = spread_scene(Light("directional", intensity=3.0, direction=tuple(direction), cast_shadows=True))
    r = renderer_factory(SIZE, {"shadows.filter": filt, "shadows.map_size": 1024, "shadows.cascades": cascades, "ssao.enabled": False})
    r.keep_resources = True
    vis = r.render(sc, debug_view="shadow_factor")[:, :, 0].astype(float) / 255.0
    layer = r.render(sc, debug_view="cascades")[:, :, 0]  # the cascade index, as the view encodes it (red)
    p, ground = ground_positions(r, sc)
    sh = r.last_frame.shadows
    assert len(sh.cascades) == cascades
    # the penumbra grows with the cascade's texel: the band is 3 texels of the coarsest cascade a pixel may use
    d = np.linalg.norm(p - np.asarray(sc.camera.eye), axis=-1)[ground]
    ends = np.array([c.far for c in sh.cascades])
    ci = np.minimum(np.searchsorted(ends, d), cascades - 1)
    texel = np.array([c.texel for c in sh.cascades])[np.minimum(ci + 1, cascades - 1)]
    shadowed, certain = expected_shadow(p, ground, lambda q: np.tile(-direction, (len(q), 1)), lambda q: np.full(len(q), 1e9),
                                        band=np.maximum(0.08, 3.0 * texel), boxes=SPREAD_BOXES)
    v = vis[ground]
    assert shadowed.sum() > 200 and (~shadowed).sum() > 1000
    assert len(np.unique(layer[ground][shadowed])) >= 2  # shadows fall in more than one cascade
    wrong = (v[certain] < 0.5) != shadowed[certain]
    lit = certain & ~shadowed
    print(f"{cascades} cascades {filt}: {wrong.mean():.3%} of {certain.mean():.0%} of the ground on the wrong side, "
          f"{np.mean(v[lit] < 1.0):.3%} acne")  # shown with -s
    assert wrong.mean() < 0.002, f"{wrong.sum()} of {certain.sum()} pixels disagree with the ray test"
    assert np.mean(v[lit] == 1.0) >= 0.999  # no acne in any cascade


def test_spot_light_shadow_matches_ray_test(renderer_factory):
    lp = np.array([-1.4, 2.6, -1.2])
    aim = np.array([0.0, 0.0, 0.3]) - lp
    light = Light("spot", intensity=60.0, position=tuple(lp), direction=tuple(aim / np.linalg.norm(aim)), range=20.0,
                  inner_angle=35.0, outer_angle=45.0, cast_shadows=True)
    sc = box_scene(light)
    r = renderer_factory(SIZE, {"ssao.enabled": False, "shadows.spot_size": 512})
    r.keep_resources = True
    lit_img = r.render_hdr(sc)[:, :, :3].sum(axis=2)
    ref = renderer_factory(SIZE, {"ssao.enabled": False, "shadows.enabled": False}).render_hdr(sc)[:, :, :3].sum(axis=2)
    p, ground = ground_positions(r, sc)
    in_cone = ground & (ref > 1e-3 * ref.max())  # outside the cone both are 0: no ratio to take
    shadowed, certain = expected_shadow(p, in_cone, lambda q: lp - q, lambda q: np.ones(len(q)), band=0.06)
    ratio = lit_img[in_cone] / np.maximum(ref[in_cone], 1e-9)
    assert shadowed.sum() > 100 and (~shadowed).sum() > 1000
    wrong = (ratio[certain] < 0.5) != shadowed[certain]
    print(f"spot: {wrong.mean():.3%} on the wrong side, {np.mean(ratio[certain & ~shadowed] <= 0.999):.3%} acne")  # shown with -s
    assert wrong.mean() < 0.003, f"{wrong.sum()} of {certain.sum()} pixels disagree"
    assert np.mean(ratio[certain & ~shadowed] > 0.999) >= 0.999  # no acne


def test_cascade_choice_follows_the_split_distances(gpu):
    """Cascade layers of constant depth (0: all in shadow, 1: all lit) make the sun's visibility show which cascade a
    pixel samples: it must be the first whose split end is beyond the pixel's view distance, blended into the next
    over the last ``shadows.cascade_blend`` of each slice (common/shadow.wgsl dir_shadow)."""
    sc = spread_scene(Light("directional", intensity=3.0, direction=(0.6, -1.0, 0.35), cast_shadows=True))
    settings = {"shadows.cascades": 4, "shadows.filter": "hard", "shadows.cascade_blend": 0.2}
    h = PassHarness(SIZE, sc, settings=settings, gpu=gpu)
    sh = h.frame.shadows
    ends = np.array([c.far for c in sh.cascades])
    w, hh = SIZE
    # the ground plane y = 0 seen through the harness camera: its depth, ray by ray
    cam = h.camera
    inv = np.linalg.inv(cam.projection(w / hh) @ cam.rotation())
    ys, xs = np.mgrid[0:hh, 0:w]
    ndc = np.stack([(xs + 0.5) / w * 2 - 1, 1 - (ys + 0.5) / hh * 2], -1)
    near_pt = np.concatenate([ndc, np.ones((hh, w, 1)), np.ones((hh, w, 1))], -1) @ inv.T
    far_pt = np.concatenate([ndc, np.full((hh, w, 1), 1e-6), np.ones((hh, w, 1))], -1) @ inv.T
    a, b = near_pt[..., :3] / near_pt[..., 3:], far_pt[..., :3] / far_pt[..., 3:]
    eye_y = cam.eye[1]
    t = (0.0 - eye_y - a[..., 1]) / (b[..., 1] - a[..., 1])  # camera-relative: the plane y = 0 is at y = -eye_y
    hit = (t > 0) & (t < 1)
    q = a + t[..., None] * (b - a)
    clip = np.concatenate([q, np.ones((hh, w, 1))], -1) @ (cam.projection(w / hh) @ cam.rotation()).T
    depth = np.where(hit, clip[..., 2] / clip[..., 3], 0.0).astype(np.float32)
    n = np.tile(np.array([0.0, 1.0, 0.0, 1.0], np.float32), (hh, w, 1))
    layers = [0.0, 1.0, 0.0, 1.0]  # cleared depth per cascade: 0 shadows everything, 1 nothing
    size = h.settings.shadows.map_size
    tex = Tx.create(h.device, (size, size), "depth32float", wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.RENDER_ATTACHMENT,
                    layers=4)
    enc = h.device.create_command_encoder()
    for i, value in enumerate(layers):
        rp = enc.begin_render_pass(color_attachments=[], depth_stencil_attachment={
            "view": tex.create_view(dimension="2d", base_array_layer=i, array_layer_count=1), "depth_clear_value": value,
            "depth_load_op": "clear", "depth_store_op": "store"})
        rp.end()
    h.device.queue.submit([enc.finish()])
    out = h.run(LightingPass, {"depth": depth, "gb_normal": n, "gb_albedo": np.full((hh, w, 4), 200, np.uint8),
                               "gb_arm": np.full((hh, w, 4), 200, np.uint8), "shadow_dir_map": tex},
                debug_view=debug.resolve("shadow_factor"))["hdr"][..., 0]
    pos = h.positions(depth)
    vd = -(pos @ h.frame.view_rot[:3, :3].T)[..., 2]
    ci = np.minimum(np.searchsorted(ends, vd), len(ends) - 1)  # first slice whose end is >= the distance
    lv = np.array(layers)
    expect = lv[ci]
    start = np.where(ci > 0, ends[np.maximum(ci - 1, 0)], 0.0)
    band = np.maximum((ends[ci] - start) * 0.2, 1e-4)
    tb = np.clip((vd - (ends[ci] - band)) / band, 0.0, 1.0)
    blend = (ci + 1 < len(ends)) & (tb > 0)
    expect = np.where(blend, lv[ci] * (1 - tb) + lv[np.minimum(ci + 1, len(ends) - 1)] * tb, expect)
    m = hit & (np.abs(vd[..., None] - ends[None, None, :]).min(axis=-1) > 1e-3 * vd)
    assert len(np.unique(ci[m])) >= 3  # the view crosses at least three slices
    print(f"cascade choice: slices {np.unique(ci[m])}, max error {np.abs(out[m] - expect[m]).max():.2g}")  # shown with -s
    assert np.abs(out[m] - expect[m]).max() < 2e-3, f"cascade choice off at {int((np.abs(out[m] - expect[m]) > 2e-3).sum())} pixels"


def test_an_unshadowed_directional_light_listed_first_adds_its_light_and_keeps_the_suns_shadow(renderer_factory):
    # light is additive: with no ambient, the HDR image of (fill, sun) is the image of the fill plus the image of the
    # sun, pixel by pixel, whatever order the scene lists them in; and the sun's shadow is where the ray test puts it
    direction = np.array([0.6, -1.0, 0.35])
    direction /= np.linalg.norm(direction)
    sun = Light("directional", intensity=3.0, direction=tuple(direction), cast_shadows=True)
    fill = Light("directional", intensity=0.5, direction=(-0.3, -1.0, -0.6), cast_shadows=False)
    r = renderer_factory(SIZE, {"shadows.filter": "hard", "shadows.map_size": 1024, "ssao.enabled": False, "bloom.mode": "off"})
    r.keep_resources = True
    images = {}
    for name, lights in (("both", [fill, sun]), ("sun", [sun]), ("fill", [fill])):
        sc = box_scene(sun)
        sc.lights = lights
        images[name] = r.render_hdr(sc)[..., :3].astype(np.float64)
    p, ground = ground_positions(r, sc)
    shadowed, certain = expected_shadow(p, ground, lambda q: np.tile(-direction, (len(q), 1)), lambda q: np.full(len(q), 1e9))
    assert shadowed[certain].sum() > 50
    geo = r.read_resource("depth")[..., 0] > 0  # the background is not light: it is in every image once
    sum_ = (images["sun"] + images["fill"])[geo]
    err = np.abs(images["both"][geo] - sum_) / np.maximum(sum_, 0.05)
    assert err.max() < 0.01, f"(fill, sun) differs from fill + sun by up to {err.max():.3f} at {int((err > 0.01).sum())} pixel channels"
    # in the sun's certain shadow only the fill lights the ground
    sel = np.zeros(ground.shape, bool)
    sel[ground] = certain & shadowed
    assert np.allclose(images["both"][sel], images["fill"][sel], rtol=0.01, atol=1e-4)


def test_static_shadow_is_cached_and_camera_motion_does_not_invalidate(renderer_factory):
    sc = box_scene(Light("directional", intensity=3.0, direction=(-0.5, -1, -0.3), cast_shadows=True))
    r = renderer_factory(SIZE, {"ssao.enabled": False})
    r.render(sc)
    assert r.last_stats["passes"]["shadow_dir"]["ran"]
    r.render(sc)
    assert r.last_stats["passes"]["shadow_dir"]["reason"].startswith("up to date")
    sc.camera = Camera(position=(-3.0, 4.0, 6.0), target=(0, 0, 0))
    r.render(sc)
    assert not r.last_stats["passes"]["shadow_dir"]["ran"]
    sc.objects[1].set_transforms(transform((0.5, 0.5, 0)))  # a caster moved
    r.render(sc)
    assert r.last_stats["passes"]["shadow_dir"]["ran"]
    r2 = renderer_factory(SIZE, {"ssao.enabled": False, "shadows.cascades": 3})
    r2.render(sc)
    r2.render(sc)
    assert not r2.last_stats["passes"]["shadow_dir"]["ran"]  # same camera: cascades unchanged
    sc.camera = Camera(position=(-3.0, 4.5, 6.0), target=(0, 0, 0))
    r2.render(sc)
    assert r2.last_stats["passes"]["shadow_dir"]["ran"]  # cascades follow the camera


def test_no_shadow_pass_and_no_shadow_sampling_when_disabled(renderer_factory):
    sc = box_scene(Light("directional", intensity=3.0, direction=(-0.5, -1, -0.3), cast_shadows=True))
    r = renderer_factory(SIZE, {"shadows.enabled": False})
    r.render(sc)
    st = r.last_stats["passes"]
    assert st["shadow_dir"] == {"ran": False, "reason": "shadows.enabled=false"}
    sc.lights[0].cast_shadows = False
    r = renderer_factory(SIZE)
    r.render(sc)
    assert r.last_stats["passes"]["shadow_dir"]["reason"] == "no light casts shadows"
    lighting = r.last_graph.order[[p.name for p in r.last_graph.order].index("lighting")]
    assert not any(k.startswith("shadow") for k in lighting.optional if k in r.last_graph.available)


def test_a_frame_that_culls_the_shadow_pass_does_not_mark_the_map_fresh(renderer_factory):
    sc = box_scene(Light("directional", intensity=3.0, direction=(0.6, -1, 0.35), cast_shadows=True))
    r = renderer_factory(SIZE, {"ssao.enabled": False})
    r.render(sc, debug_view="normal")  # the graph culls lighting, so the shadow pass too
    assert not r.last_stats["passes"]["shadow_dir"]["ran"]
    assert r.last_stats["passes"]["shadow_dir"]["reason"].startswith("outputs not read")
    r.render(sc)
    assert r.last_stats["passes"]["shadow_dir"]["ran"]


def test_a_cached_map_gives_the_image_a_fresh_render_gives(renderer_factory):
    # the static map is drawn relative to its own origin, so reusing it from a frame with another camera
    # position changes nothing: the frame equals a fresh renderer's (issue 17 found 4-level differences)
    sc = box_scene(Light("directional", intensity=3.0, direction=(-0.5, -1, -0.3), cast_shadows=True))
    # the first camera far away: a map drawn relative to it would hold depths rounded at 4 km (0.5 mm steps)
    cams = [Camera(position=(2400.0, 1800.0, 3000.0), target=(0.0, 0.3, 0.0), fov_y=0.2, far=1e4),
            Camera(position=(-3.7, 2.2, 4.1), target=(0.2, 0.0, -0.1))]
    r = renderer_factory(SIZE, {"ssao.enabled": False})
    r.render(sc, cams[0])
    reused = r.render(sc, cams[1])
    assert r.last_stats["passes"]["shadow_dir"]["reason"].startswith("up to date")
    fresh = renderer_factory(SIZE, {"ssao.enabled": False}).render(sc, cams[1])
    assert np.array_equal(reused, fresh)
