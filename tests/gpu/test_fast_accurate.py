"""Issue 7's correctness checks: culling never drops a visible object, precision far from the origin,
determinism, the stress suite, and the savings of skipping what a scene does not need."""

import numpy as np
import pytest

from wgpu_cars.qa.stress import KINDS, check, make_case, run
from wgpu_cars.scene.builtin import cars_scene
from wgpu_cars.scene.camera import Camera

SIZE = (320, 180)


@pytest.fixture(scope="module")
def scene():
    return cars_scene()


def test_culling_off_gives_the_same_image(renderer_factory, scene):
    on = renderer_factory(SIZE, {"culling.frustum": True})
    off = renderer_factory(SIZE, {"culling.frustum": False})
    a, b = on.render(scene), off.render(scene)
    assert on.last_stats["culling"]["instances_culled"] > 100  # culling did work
    assert off.last_stats["culling"]["instances_culled"] == 0
    assert on.last_stats["lights"]["lights_culled"] > 0
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 1


def translated(scene, offset):
    off = np.asarray(offset, dtype=np.float64)
    for o in scene.objects:
        t = o.transforms.copy()
        t[:, :3, 3] += off
        o.set_transforms(t)
    for l in scene.lights:
        l.position = tuple(np.asarray(l.position) + off)
    c = scene.camera
    scene.camera = Camera(position=tuple(np.asarray(c.position) + off), target=tuple(np.asarray(c.target) + off), up=c.up,
                          fov_y=c.fov_y, near=c.near, far=c.far)
    return scene


def test_scene_translated_by_1e4_renders_the_same(renderer_factory):
    import flip_evaluator as fe  # noqa: PLC0415  optional: flip_evaluator (the dev and bench extras)

    a = renderer_factory(SIZE).render(cars_scene())
    b = renderer_factory(SIZE).render(translated(cars_scene(), (1e4, 0.0, -1e4)))
    _, mean, _ = fe.evaluate(a[..., :3].astype(np.float32) / 255, b[..., :3].astype(np.float32) / 255, "LDR", applyMagma=False)
    assert mean <= 0.01, mean


def test_rendering_twice_gives_identical_bytes(renderer_factory, scene):
    a = renderer_factory(SIZE).render(scene)
    b = renderer_factory(SIZE).render(scene)
    assert np.array_equal(a, b)


def test_second_frame_creates_nothing(renderer_factory, scene):
    r = renderer_factory(SIZE)
    r.render(scene)
    r.render(scene)
    assert r.last_stats["created_this_frame"] == {"pipelines": 0, "bind_groups": 0, "textures": 0}


def test_skipped_passes_cost_nothing(renderer_factory, scene):
    r = renderer_factory(SIZE, {"shadows.enabled": False, "ssao.enabled": False, "bloom.mode": "off", "ibl.enabled": False,
                                "post.filter": "none", "aa": "none"})
    r.render(scene)
    p = r.last_stats["passes"]
    for name, why in (("shadow_dir", "shadows.enabled=false"), ("ssao", "ssao.enabled=false"), ("bloom", "bloom.mode=off"),
                      ("post_filter", "post.filter=none"), ("fxaa", "aa=none")):
        assert p[name] == {"ran": False, "reason": why}
    slots = r.last_graph.slots
    assert not any(n.startswith(("ssao", "bloom", "bright")) for n in slots)  # no targets for skipped passes
    assert not any(n.startswith(("shadow", "ibl", "brdf")) for n in r.last_graph.available)
    lighting = next(n for n in r.last_graph.order if n.name == "lighting")
    # no shadow/SSAO/IBL variant; the emission and the cars' lacquer (their clear coat) are in view
    assert [o for o in lighting.optional if o in r.last_graph.available] == ["gb_emissive", "gb_clearcoat"]


def test_stress_suite_small_fixed_seed(gpu):
    report = run(seed=7, cases=len(KINDS) * 2)
    assert report["failures"] == 0, report["failed"]
    assert set(report["by_kind"]) == set(KINDS)


def test_stress_checker_flags_bad_buffers():
    good = np.zeros((4, 4, 4), np.float32)
    assert check(good, 1.0)[0] == []
    bad = good.copy()
    bad[0, 0, 0] = np.nan
    bad[1, 1, 1] = -0.5
    bad[2, 2, 2] = 10.0
    problems, _ = check(bad, 1.0)
    assert len(problems) == 3 and "non-finite" in problems[0] and "negative" in problems[1] and "bound" in problems[2]


def test_stress_cases_are_reproducible_from_the_seed():
    a, b = make_case(3, 17), make_case(3, 17)
    assert a.kind == b.kind and a.settings == b.settings and a.size == b.size
    for oa, ob in zip(a.scene.objects, b.scene.objects):
        assert np.array_equal(oa.transforms, ob.transforms)
