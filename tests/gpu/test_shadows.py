"""Shadows against a CPU ray test: a box on a plane under directional and point lights."""

import numpy as np
import pytest

from wgpu_cars.scene import Camera, Light, Material, Model, Scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.scene import transform

SIZE = (128, 96)
BOX_LO, BOX_HI = np.array([-0.5, 0.0, -0.5]), np.array([0.5, 1.0, 0.5])


def box_scene(light):
    sc = Scene()
    sc.add("ground", Model.single("ground", P.plane((12, 12)), Material(base_color=(0.7, 0.7, 0.7, 1), roughness=0.8)))
    sc.add("box", Model.single("box", P.box((1, 1, 1)), Material(base_color=(0.7, 0.3, 0.2, 1))), transform((0, 0.5, 0)))
    sc.lights = [light]
    sc.ambient = (0.0, 0.0, 0.0)  # direct light only: HDR ratios are pure visibility
    sc.camera = Camera(position=(3.0, 5.0, 5.0), target=(0.0, 0.0, 0.5), fov_y=55, near=0.1, far=50)
    return sc


def ray_hits_box(origins, dirs, max_t):
    """Slab test of rays against the box; dirs need not be unit."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dirs
        t0 = (BOX_LO - origins) * inv
        t1 = (BOX_HI - origins) * inv
    tmin = np.nanmax(np.minimum(t0, t1), axis=1)
    tmax = np.nanmin(np.maximum(t0, t1), axis=1)
    return (tmax >= np.maximum(tmin, 1e-4)) & (tmin < max_t)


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


def expected_shadow(p, mask, to_light, max_t, band=0.08):
    """(shadowed, certain): certain excludes a band around the shadow edge (penumbra of the filter)."""
    pts = p[mask]
    hits = []
    for dx, dz in ((0, 0), (band, 0), (-band, 0), (0, band), (0, -band)):
        q = pts + np.array([dx, 0.0, dz])
        hits.append(ray_hits_box(q, to_light(q), max_t(q)))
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
    assert wrong.mean() < 0.003, f"{wrong.sum()} of {certain.sum()} pixels disagree"
    assert np.mean(ratio[certain & ~shadowed] > 0.999) >= 0.999  # no acne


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
    from wgpu_cars.scene import Camera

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
