"""The cost model (wgpu_cars/qa/floor.py): the probe's counts against what the frame must hold, the model's parts against
the probe, and bench --floor end to end at a tiny size (its figures are the benchmark's, not asserted here)."""

import math

import pytest

from wgpu_cars.app.cli import main
from wgpu_cars.qa import floor
from wgpu_cars.renderer import Renderer
from wgpu_cars.scene.builtin import cars_scene

SIZE = (64, 36)
SMALL_IBL = {"environment.cube_size": 32, "ibl.irradiance_size": 8, "ibl.irradiance_samples": 64, "ibl.prefilter_size": 16,
             "ibl.prefilter_samples": 16, "ibl.lut_size": 16, "ibl.lut_samples": 64, "shadows.map_size": 256}


@pytest.fixture(scope="module")
def probed(gpu):
    sc = cars_scene(cone_count=40)
    r = Renderer(SIZE, settings=SMALL_IBL, gpu=gpu, cache_dir=False)
    r.render(sc)
    probe, runtime = floor.probe_frame(r, sc)
    return r, probe, runtime


def _draws(probe, name):
    return [d for wp in probe.passes if wp.graph_pass == name for d in wp.draws]


def test_every_pixel_is_lit_or_sky_and_the_gbuffer_draws_what_the_draw_list_holds(probed):
    r, probe, _ = probed
    lit = sum(d.fragments for d in _draws(probe, "lighting"))
    sky = sum(d.fragments for d in _draws(probe, "skybox"))
    assert lit + sky == SIZE[0] * SIZE[1]  # the two depth tests split the screen exactly
    gb = _draws(probe, "gbuffer")
    assert sum(d.triangles for d in gb) == sum(
        sm.index_count // 3 * b.instance_count for b in r.last_frame.main_draws.batches
        for sm, f in zip(r.models[b.model].submeshes, [None] * 99)
        if not r.models[b.model].material_features[sm.material].blend)
    assert sum(d.fragments for d in gb) >= lit  # depth-tested fragments: every visible pixel at least once
    assert all(d.program is not None for wp in probe.passes for d in wp.draws)


def test_the_floor_is_the_sum_of_unit_costs_of_what_was_probed(probed, gpu):
    _, probe, runtime = probed
    units = floor.measure_units(gpu, SIZE, rounds=1)
    floors = floor.floor_of(probe, units, runtime)
    lt = floors["lighting"]
    frags = sum(d.fragments for d in _draws(probe, "lighting"))
    assert lt.fragments == frags and lt.taps["load depth"] == frags  # one depth load per shaded pixel
    assert math.isclose(lt.floor_ms, sum(lt.parts.values())) and lt.floor_ms > 0
    bloom = floors["bloom"]
    assert bloom.wgpu_passes == 2 * 6 - 1 - (6 - floor_levels(probe))  # downsamples and upsamples of the chain
    assert all(v >= 0 and math.isfinite(v) for v in units.per_pixel_ns().values())


def floor_levels(probe) -> int:
    return sum(1 for wp in probe.passes if wp.graph_pass == "bloom" and not wp.colors[0][2])


def test_bench_floor_prints_each_pass_with_its_floor_and_ratio(gpu, capsys, tmp_path):
    out = tmp_path / "floor.json"
    assert main(["bench", "--floor", "--size", "64x36", "--frames", "1", "--rounds", "1", "--set", "ssao.samples=4",
                 "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "lighting" in text and "floor made of" in text and "unit costs at 64x36" in text and out.is_file()
