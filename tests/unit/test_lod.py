"""Levels of detail: which instances get which level (the projected size of the bounding sphere, computed by hand here),
the batches the draw list makes of them, the built-in models' levels, and the one-line errors of a bad Model.lods."""

import math

import numpy as np
import pytest

from wgpu_cars.errors import AssetError
from wgpu_cars.frame import drawlist
from wgpu_cars.scene import Material, Model
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.builtin import CARS, car_model, cone_model
from wgpu_cars.scene.scene import SceneObject, transform


def _levels():
    full = Model.single("full", P.box((1.0, 1.0, 1.0)), Material())
    mid = Model.single("mid", P.box((1.0, 1.0, 1.0)), Material())
    far = Model.single("far", P.box((1.0, 1.0, 1.0)), Material())
    full.lods = [(100.0, mid), (20.0, far)]
    return full, mid, far


def test_each_instance_gets_the_level_its_size_on_screen_picks():
    full, mid, far = _levels()
    scale = 1000.0  # pixels per metre at one metre
    diameter = math.sqrt(3.0)  # the unit box's bounding sphere
    # distances where the sphere spans 200, 100 (the boundary: the coarser level), 50, 20 and 10 pixels
    dist = [diameter * scale / px for px in (200.0, 100.0, 50.0, 20.0, 10.0)]
    rel = np.array([transform((0.0, 0.0, -d)) for d in dist])
    assert drawlist.lod_levels(full, rel, scale).tolist() == [0, 1, 1, 2, 2]
    # scaled instances span more pixels: twice the size at the same distance is the level of half the distance
    big = np.array([transform((0.0, 0.0, -dist[2]), scale=2.0)])
    assert drawlist.lod_levels(full, big, scale).tolist() == [1] and drawlist.lod_levels(full, big, scale * 2.1).tolist() == [0]
    # the camera inside the sphere: the full model
    assert drawlist.lod_levels(full, np.array([transform((0.0, 0.0, -0.1))]), scale).tolist() == [0]


def test_the_draw_list_batches_each_level_and_counts_its_triangles():
    full, mid, far = _levels()
    d = [math.sqrt(3.0) * 1000.0 / px for px in (200.0, 50.0, 60.0, 10.0)]
    obj = SceneObject("boxes", full, np.array([transform((0.0, 0.0, -z)) for z in d]))
    dl = drawlist.build([obj], np.zeros(3), None, lod_scale=1000.0)
    assert [(b.model.name, b.instance_count) for b in dl.batches] == [("full", 1), ("mid", 2), ("far", 1)]
    assert dl.instances_drawn == 4 and dl.triangles == 4 * 12
    assert [b.model.name for b in drawlist.build([obj], np.zeros(3), None).batches] == ["full"]  # no scale: the full model


def test_the_built_in_levels_share_materials_and_have_fewer_triangles():
    car = car_model(CARS[0], lods=((360.0, 0.5), (150.0, 0.3)))  # the built-in scene's cars have none (builtin.CAR_LODS)
    counts = [car.triangle_count] + [m.triangle_count for _, m in car.lods]
    assert counts == sorted(counts, reverse=True) and counts[1] < counts[0] / 2
    for _, m in car.lods:
        assert m.materials is car.materials and [s.name for s in m.submeshes] == [s.name for s in car.submeshes]
    cone = cone_model()
    assert [m.triangle_count for _, m in cone.lods] < [cone.triangle_count] * 2 and cone.lods[0][1].materials is cone.materials


@pytest.mark.parametrize("lods, what", [([(0.0, None)], "lods\\[0\\]"), ([(50.0, "x")], "lods\\[0\\]"),
                                         ("no", "lods=.no.\\): expected a list"), ([(10.0, 1), (20.0, 1)], "lods\\[1\\]")])
def test_a_bad_lods_list_is_one_line(lods, what):
    m = Model.single("m", P.box(), Material())
    lods = [(px, m if other == 1 else other) for px, other in lods] if isinstance(lods, list) else lods
    with pytest.raises(AssetError, match=what):
        Model("bad", [], [Material()], lods=lods)
