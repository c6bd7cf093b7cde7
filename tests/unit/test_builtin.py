"""The built-in Cars scene, its procedural textures, shapes and the exported OBJ asset (no GPU)."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from wgpu_cars.frame import lights as L
from wgpu_cars.scene import builtin as B
from wgpu_cars.scene import load_model, proctex
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.camera import Frustum
from wgpu_cars.scene.environment import equirect_directions
from wgpu_cars.scene.material import height_to_normal
from wgpu_cars.scene.obj_export import export_obj

ASSET = Path(__file__).resolve().parents[2] / "assets" / "models" / "racer"


@pytest.fixture(scope="module")
def scene():
    return B.cars_scene()


def _obj(sc, name):
    return next(o for o in sc.objects if o.name == name)


def _cars(sc):
    names = {s.name for s in B.CARS}
    return [o for o in sc.objects if o.name in names]


def _material(model, sub):
    return model.materials[sub.material]


# ---------------------------------------------------------------- vehicles


def test_at_least_four_vehicles_with_wheels_paint_glass_and_lights(scene):
    cars = _cars(scene)
    assert len(cars) >= 4
    for o in cars:
        subs = {s.name: s for s in o.model.submeshes}
        for part in ("paint", "glass", "rubber", "chrome", "headlight", "taillight", "neon"):
            assert part in subs, f"{o.name} lacks {part}"
        # four tyres: the rubber sub-mesh is four copies of one tyre lathe
        tyre_tris = subs["rubber"].mesh.triangle_count
        assert tyre_tris % 4 == 0 and tyre_tris >= 4 * 200
        paint = _material(o.model, subs["paint"])
        assert paint.roughness <= 0.4 or "roughness" in paint.textures  # glossy car paint
        assert paint.clearcoat is not None and paint.clearcoat.factor == 1.0 and paint.clearcoat.roughness < 0.1  # lacquered
        glass = _material(o.model, subs["glass"])
        # glossy tinted glass that transmits the cabin (KHR_materials_transmission), with a thin green volume
        assert glass.roughness < 0.15 and glass.transmission is not None and glass.transmission.factor == 1.0
        assert max(glass.base_color[:3]) < 0.5 and glass.transmission.thickness > 0.0
        assert 0.4 < glass.fallback_opacity < 0.8  # where it cannot transmit: the cabin shows about as before
        chrome = _material(o.model, subs["chrome"])
        assert chrome.metallic == 1.0 and chrome.roughness < 0.15


def test_wheels_touch_the_ground_and_bodies_clear_it(scene):
    for o in _cars(scene):
        lo, hi = o.world_aabbs()
        assert abs(lo[0, 1]) < 0.01, f"{o.name} does not stand on the ground (min y {lo[0, 1]:.3f})"
        body = next(s for s in o.model.submeshes if s.name == "paint").mesh
        assert body.positions[:, 1].min() > 0.1  # the body floats above the road on its wheels


def test_loft_normals_point_outwards_and_are_finite():
    z = np.linspace(-1.0, 1.0, 20)
    f = np.sqrt(np.clip(1 - z**2, 0, None))
    m = P.superellipse_loft(z, 0.8 * f, 0.5 - 0.4 * f, 0.5 + 0.4 * f, 3.0, 0.1, 24)
    assert np.all(np.isfinite(m.normals)) and np.all(np.isfinite(m.tangents))
    centre = m.positions.mean(axis=0)
    out = np.sum((m.positions - centre) * m.normals, axis=1)
    assert np.mean(out > 0) > 0.98
    # triangles wind counter-clockwise seen from outside (front faces survive back-face culling)
    p = m.positions[m.indices.astype(np.int64)]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert np.mean(np.sum(fn * (p.mean(axis=1) - centre), axis=1) > 0) > 0.98


def test_face_subset_keeps_faces_and_reindexes():
    m = P.sphere(1.0, 12, 6)
    mask = np.arange(m.triangle_count) % 2 == 0
    a, b = P.face_subset(m, mask), P.face_subset(m, ~mask)
    assert a.triangle_count + b.triangle_count == m.triangle_count
    assert int(a.indices.max()) < a.vertex_count
    np.testing.assert_allclose(a.positions[a.indices[0]], m.positions[m.indices[0]])


def test_greenhouse_glass_boundaries_follow_grid_cells():
    shape = B._CarShape(B.CARS[0])
    gh = shape.greenhouse()
    glass = B._glass_mask(gh, shape)
    assert 0.3 < glass.mean() < 0.95  # both glass and painted roof/pillars
    # the two triangles of each grid cell agree, so glass edges are straight (no saw-tooth)
    cell = np.round(gh.uvs[gh.indices.astype(np.int64)].min(axis=1) * 1e4).astype(np.int64)
    key = cell[:, 0] * 100_000 + cell[:, 1]
    order = np.argsort(key, kind="stable")
    k, g = key[order], glass[order]
    same = k[1:] == k[:-1]
    assert same.sum() > 0.4 * len(k)  # most cells hold two triangles
    assert np.all(g[1:][same] == g[:-1][same])


# ---------------------------------------------------------------- cones


def test_cones_are_one_instanced_object(scene):
    cones = [o for o in scene.objects if o.model.name == "cone"]
    assert len(cones) == 1
    obj = cones[0]
    assert len(obj.transforms) >= 300
    names = [s.name for s in obj.model.submeshes]
    assert names == ["shell", "base"]  # one draw per sub-mesh for every instance


def test_cone_shape_has_a_base_and_white_bands():
    m = B.cone_model()
    lo, hi = m.aabb
    assert lo[1] == pytest.approx(0.0, abs=1e-6) and 0.6 < hi[1] < 0.8
    base = next(s for s in m.submeshes if s.name == "base").mesh
    assert base.positions[:, 1].max() < 0.05 and np.ptp(base.positions[:, 0]) > np.ptp(m.submeshes[0].mesh.positions[:, 0]) * 0.99
    shell = m.materials[0]
    albedo = shell.textures["base_color"].image.astype(np.float32)
    orange = (albedo[..., 0] > 200) & (albedo[..., 2] < 80)
    white = np.all(albedo > 200, axis=-1)
    assert orange.mean() > 0.5 and 0.1 < white.mean() < 0.4
    assert m.triangle_count <= 100  # 10,000 instances must stay affordable


def test_cones_do_not_overlap_each_other_or_the_cars(scene):
    cones = _obj(scene, "cones")
    p = cones.transforms[:, [0, 2], 3]
    d = np.linalg.norm(p[:, None] - p[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 0.38 * math.sqrt(2)  # square bases 0.38 m wide never touch, whatever their yaw
    for o in _cars(scene):
        lo, hi = o.world_aabbs()
        inside = np.all((p > lo[0, [0, 2]] - 0.3) & (p < hi[0, [0, 2]] + 0.3), axis=1)
        assert not inside.any(), f"a cone stands in {o.name}"


def test_many_cones_are_outside_the_default_view(scene):
    cam = scene.camera
    fr = Frustum.from_matrix(cam.projection(16 / 9) @ cam.view())
    cones = _obj(scene, "cones")
    visible = fr.visible(*cones.model.aabb, cones.transforms)  # the renderer's own culling test
    assert 0.1 * len(visible) < visible.sum() < 0.8 * len(visible)


def test_cone_layout_scales_to_many_without_overlap():
    m = B.cone_transforms(1500)
    assert m.shape == (1500, 4, 4)
    p = m[:, [0, 2], 3]
    d = np.linalg.norm(p[:, None] - p[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 0.5


# ---------------------------------------------------------------- ground and textures


@pytest.mark.parametrize("name", ["road", "lot"])
def test_ground_materials_have_packed_pbr_maps(scene, name):
    mat = _obj(scene, name).model.materials[0]
    t = mat.textures
    for slot in ("base_color", "normal", "ao", "roughness", "metallic"):
        assert slot in t, f"{name} lacks a {slot} map"
    assert t["base_color"].image.shape[:2] == (512, 512) and t["base_color"].image.dtype == np.uint8
    # one packed ARM image in three slots (sampled once on the GPU)
    assert len({t[s].key for s in ("ao", "roughness", "metallic")}) == 1
    assert [t[s].channel for s in ("ao", "roughness", "metallic")] == [0, 1, 2]
    arm = t["ao"].image
    assert arm[..., 2].max() == 0  # asphalt is not metal
    assert 150 < arm[..., 1].mean() < 250  # rough
    nrm = t["normal"].image.astype(np.float32) / 255 * 2 - 1
    assert np.all(nrm[..., 2] > 0.3) and nrm[..., :2].std() > 0.005  # bumpy, never inverted


def test_road_has_painted_markings(scene):
    img = _obj(scene, "road").model.materials[0].textures["base_color"].image.astype(np.float32)
    rows = img.mean(axis=(1, 2))
    edge = rows[int(0.035 * len(rows))]  # the white edge line 35 cm in from the road's side
    assert edge > 2.5 * np.median(rows)
    yellow = (img[..., 0] > 150) & (img[..., 2] < 90)
    assert yellow.any() and yellow[:, : img.shape[1] // 4].any()  # the dashed centre line


def test_textures_tile_seamlessly():
    a = proctex.asphalt()["albedo"].astype(np.float32)
    step_inside = np.abs(np.diff(a, axis=1)).mean()
    step_seam = np.abs(a[:, 0] - a[:, -1]).mean()
    assert step_seam < 2.0 * step_inside


def test_normal_maps_use_the_opengl_convention():
    # a height that rises towards the top of the image (+v): the normal leans to -v, green below 0.5
    h = np.tile(np.linspace(1.0, 0.0, 64)[:, None], (1, 64)) * 0.3
    n = proctex.normal_from_height(h, 0.01)
    assert n[10:-10, 10:-10, 1].mean() < 120
    ref = height_to_normal(np.rint(h / h.max() * 255).astype(np.uint8)[..., None])
    assert ref[10:-10, 10:-10, 1].mean() < 128  # the MTL loader's conversion agrees in sign
    assert abs(n[10:-10, 10:-10, 0].mean() - 128) < 2  # no slope along u


def test_textures_are_read_only_and_memoised():
    a = proctex.road()
    assert a is proctex.road()
    with pytest.raises(ValueError):
        a["albedo"][0, 0, 0] = 1


# ---------------------------------------------------------------- emission, lights, sky


def test_emissive_parts_are_bright_enough_to_bloom(scene):
    emitters = [m for o in scene.objects for m in o.model.materials if m.emits]
    assert len(emitters) >= 5
    peaks = [max(m.emissive) * m.emissive_strength for m in emitters]
    assert all(4.0 <= p <= 20.0 for p in peaks), peaks
    names = {m.name for m in emitters}
    assert {"headlight", "taillight", "lamp_lens"} <= names and any(n.endswith("_neon") for n in names)


def test_lights_sun_plus_tight_local_lights(scene):
    sun = [l for l in scene.lights if l.kind == "directional"]
    assert len(sun) == 1 and sun[0].cast_shadows
    local = [l for l in scene.lights if l.kind in ("point", "spot")]
    assert len(local) >= 8
    assert {l.kind for l in local} == {"point", "spot"}
    assert all(l.range <= 6.0 for l in local)
    lamps = [l for l in local if l.name == "street_lamp"]
    lamp_h = B.LAMP_HEIGHT - 0.3
    for l in lamps:  # each lamp lights a pool 4-6 m wide on the ground
        pool = 2 * math.sqrt(l.range**2 - lamp_h**2)
        assert 4.0 <= pool <= 6.5


def test_sun_direction_matches_sky_and_light():
    s = B.sun_direction()
    assert np.allclose(B.default_lights()[0].direction, -s)
    env = B.default_environment(1024)  # 0.35 degrees per texel: the sun disc covers texels
    img = env.image
    lum = img @ np.array([0.2126, 0.7152, 0.0722], np.float32)
    y, x = np.unravel_index(np.argmax(lum), lum.shape)
    d = equirect_directions(*img.shape[:2])[y, x]
    assert math.degrees(math.acos(float(np.clip(d @ s, -1, 1)))) < 1.0
    assert lum.max() > 100  # an HDR sun
    assert np.all(np.isfinite(img))


def test_default_camera_frames_the_cars(scene):
    cam = scene.camera
    vp = cam.projection(16 / 9) @ cam.view()
    for o in _cars(scene):
        c = o.transforms[0, :3, 3] + [0, 0.6, 0]
        clip = vp @ np.append(c, 1.0)
        ndc = clip[:2] / clip[3]
        assert clip[3] > 0 and np.all(np.abs(ndc) < 0.9), f"{o.name} is out of the frame"


def test_lights_in_view_stay_few_at_720p(scene):
    # the tile-level count is measured on the GPU (tests/gpu/test_light_tiles.py); here: frustum culling keeps
    # the point/spot lights that can reach the default view, a fraction of the scene's
    cam = scene.camera
    size = (1280, 720)
    packed = L.pack(scene.lights, cam.eye, Frustum.from_matrix(cam.projection(size[0] / size[1]) @ cam.rotation()), size, 16)
    assert packed.num_binned <= 24 and packed.culled >= 1


# ---------------------------------------------------------------- budget, determinism, timing


def test_triangle_budget(scene):
    assert B.scene_triangles(scene) < 150_000


def test_two_calls_give_identical_scenes():
    a, b = B.cars_scene(), B.cars_scene()
    assert [o.name for o in a.objects] == [o.name for o in b.objects]
    for oa, ob in zip(a.objects, b.objects):
        np.testing.assert_array_equal(oa.transforms, ob.transforms)
        for sa, sb in zip(oa.model.submeshes, ob.model.submeshes):
            np.testing.assert_array_equal(sa.mesh.positions, sb.mesh.positions)
            np.testing.assert_array_equal(sa.mesh.indices, sb.mesh.indices)
    assert [(l.kind, l.position, l.intensity) for l in a.lights] == [(l.kind, l.position, l.intensity) for l in b.lights]


def test_textures_regenerate_identically():
    before = {k: v.copy() for k, v in proctex.asphalt().items()}
    proctex.asphalt.cache_clear()
    after = proctex.asphalt()
    for k in before:
        np.testing.assert_array_equal(before[k], after[k])


def test_repeated_generation_reuses_the_textures():
    # the procedural textures are most of the scene's build time: a second scene must not make them again
    B.cars_scene()
    makers = [proctex.asphalt, proctex.road, proctex.livery, proctex.tread, proctex.lens, proctex.cone_bands, proctex.strata]
    misses = [m.cache_info().misses for m in makers]
    B.cars_scene()
    assert [m.cache_info().misses for m in makers] == misses
    assert sum(m.cache_info().hits for m in makers) > 0


def test_bare_model_scene_uses_the_defaults():
    sc = B.scene_for_model(B.cone_model())
    assert sc.environment is B.default_environment()
    assert sc.lights[0].kind == "directional" and sc.camera is not None
    assert all(0 < a < 2 for a in sc.ambient)


# ---------------------------------------------------------------- OBJ export


def test_exported_asset_reloads_with_the_same_parts():
    obj = ASSET / "racer.obj"
    assert obj.is_file(), "run wgpu_cars.scene.builtin.export_hero('assets/models/racer')"
    total = sum(f.stat().st_size for f in ASSET.iterdir())
    assert total < 600 * 1024
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # every texture must resolve
        m = load_model(obj)
    ref = B.car_model(B.CARS[0], detail=0.5)
    assert len(m.submeshes) == len(ref.submeshes)
    assert sorted(x.name for x in m.materials) == sorted(x.name for x in ref.materials)
    assert m.triangle_count == ref.triangle_count
    mats = {x.name: x for x in m.materials}
    paint = mats["racer_paint"]
    assert {"base_color", "normal", "ao", "roughness", "metallic"} <= set(paint.textures)
    assert [paint.textures[s].channel for s in ("ao", "roughness", "metallic")] == [0, 1, 2]  # packed ARM
    assert "converted_from_height" not in paint.textures["normal"].options  # a real normal map
    head = mats["headlight"]
    assert "emissive" in head.textures and max(head.emissive) * head.emissive_strength >= 4.0
    assert mats["chrome"].metallic == pytest.approx(1.0) and mats["chrome"].roughness == pytest.approx(0.08)
    for png in ASSET.glob("*.png"):
        assert iio.imread(png).shape[:2] == (256, 256)


def test_export_round_trip(tmp_path):
    model = B.car_model(B.CARS[0], detail=0.3)
    path = export_obj(model, tmp_path / "coupe", name="coupe")
    text = path.read_text()
    for key in ("mtllib coupe.mtl", "\no ", "\nv ", "\nvt ", "\nvn ", "\nusemtl ", "\nf "):
        assert key in text
    mtl = (tmp_path / "coupe" / "coupe.mtl").read_text()
    for key in ("\nKd ", "\nKs ", "\nNs ", "\nKe ", "\nPr ", "\nPm ", "\nd ", "map_Kd", "map_Bump -bm", "map_Pr", "map_Pm", "map_Ke",
                "map_Ka"):
        assert key in mtl, key
    back = load_model(path)
    assert len(back.submeshes) == len(model.submeshes)
    assert back.triangle_count == model.triangle_count
    by_name = {m.name: m for m in back.materials}
    for m in model.materials:
        b = by_name[m.name]
        assert b.roughness == pytest.approx(m.roughness, abs=1e-5)
        assert b.metallic == pytest.approx(m.metallic, abs=1e-5)
        np.testing.assert_allclose(np.asarray(b.emissive) * b.emissive_strength, np.asarray(m.emissive) * m.emissive_strength, atol=1e-5)
    lo, hi = back.aabb
    np.testing.assert_allclose(lo, model.aabb[0], atol=1e-3)
    np.testing.assert_allclose(hi, model.aabb[1], atol=1e-3)
