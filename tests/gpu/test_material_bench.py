"""bench --materials (wgpu_cars/qa/material_bench.py): its structural check that an extension in the scene but out of
view compiles and allocates exactly what the plain scene does, and that one in view does not (so the check can fail)."""

from __future__ import annotations

from wgpu_cars.qa import material_bench as MB


def test_an_unused_extension_has_the_base_pipelines_and_targets_and_a_used_one_does_not(gpu):
    from wgpu_cars.renderer import Renderer  # noqa: PLC0415

    r = Renderer((32, 18), gpu=gpu, cache_dir=False)  # one renderer: what a frame sets and allocates is per frame

    def programs(sc):
        r.render_texture(sc)
        return MB._used_programs(r, sc)

    base = programs(MB.scene())
    assert base["programs"] and "lighting" in base["ran"]
    # every extension at once on the sphere out of view (the bench times each alone too)
    assert programs(MB.scene(unused=MB.LAYERS["all"])) == base
    used = programs(MB.scene(MB.LAYERS["clearcoat"]))
    assert used["programs"] != base["programs"], "a clear coat in view keeps the base's pipelines"
    assert set(used["resources"]) - set(base["resources"]) == {"gb_clearcoat"}


def test_the_table_formats_a_report():
    row = {"config": "clearcoat", "base_ms": 10.0, "ms": 11.0, "delta_ms": 1.0, "delta_pct": 10.0, "ratio_quartiles": [1.05, 1.15],
           "passes_ms": {"lighting": 6.0}, "base_passes_ms": {"lighting": 5.0}, "same_pipelines_and_targets": False,
           "targets": ["gb_clearcoat"], "passes_run": []}
    noise = dict(row, config="base (against itself)", same_pipelines_and_targets=True, targets=None)
    text = MB.format_table({"size": [32, 18], "frames": 1, "rounds": 1, "rows": [noise, row], "note": "noise"})
    assert "+10.0%" in text and "+ targets gb_clearcoat" in text and "lighting 5.0->6.0" in text
