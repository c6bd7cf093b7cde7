"""The benchmark's bookkeeping: the Pareto front, target scores and how presets are chosen."""

from __future__ import annotations

import pytest

from wgpu_cars.qa import bench
from wgpu_cars.settings import PRESETS, RenderSettings


def row(name, knob, ms, flip, overrides=None):
    return {"name": name, "knob": knob, "value": name, "frame_ms": ms, "flip": flip, "overrides": overrides or {"n": name}}


def test_pareto_keeps_exactly_the_undominated_points():
    pts = [(10, 0.5), (20, 0.3), (15, 0.6), (30, 0.3), (40, 0.1), (5, 0.9), (40, 0.2)]
    front = bench.pareto(pts)
    assert sorted(front) == [0, 1, 4, 5]
    for i, (t, e) in enumerate(pts):
        dominated = any(t2 <= t and e2 <= e and (t2, e2) != (t, e) for t2, e2 in pts)
        assert (i in front) == (not dominated)


def test_target_score_is_the_worse_of_time_and_error():
    assert bench.target_score(35.0, 0.08, "low") == pytest.approx(1.0)
    assert bench.target_score(70.0, 0.04, "low") == pytest.approx(2.0)
    assert bench.target_score(10.0, 0.16, "low") == pytest.approx(2.0)
    assert bench.target_score(50.0, 0.02, "high") == pytest.approx(0.667, abs=1e-3)


def test_presets_are_chosen_from_the_front_by_tier():
    rows = [
        row("fast", "candidate", 30.0, 0.09),   # low: max(0.86, 1.13) = 1.13
        row("mid", "candidate", 60.0, 0.06),    # medium: max(1.0, 1.2) = 1.2
        row("slow", "candidate", 100.0, 0.04),  # high: max(1.0, 1.33) = 1.33
        row("dominated", "candidate", 120.0, 0.07),
        row("knob", "ssao", 25.0, 0.01),        # on the front, but not a complete preset
    ]
    chosen = bench.choose_presets(rows)
    assert chosen["low"]["name"] == "fast" and chosen["low"]["score"] == pytest.approx(1.125)
    assert chosen["medium"]["name"] == "mid"
    assert chosen["high"]["name"] == "slow"
    assert not any(c["meets_targets"] for c in chosen.values())
    assert all(c["name"] != "dominated" for c in chosen.values())
    met = bench.choose_presets([row("great", "candidate", 20.0, 0.02)])
    assert all(c["meets_targets"] for c in met.values())


def test_candidates_are_complete_valid_presets():
    keys = None
    for label, ov in bench.candidates(quick=False):
        RenderSettings().with_overrides(ov, source=label)  # every key and value is valid
        k = set(ov)
        assert keys is None or k == keys, label  # every candidate sets the same knobs
        keys = k
    assert len(bench.candidates(quick=False)) == len(bench.BUNDLES) * len(bench.CANDIDATE_SCALES)
    assert len(bench.candidates(quick=True)) < len(bench.candidates(quick=False))


def test_tier_presets_are_complete_and_the_original_is_ultra():
    # low/medium/high come from the candidates: each sets every knob a candidate sets,
    # so no preset silently inherits a default that the benchmark did not measure
    cand_keys = set(bench.candidates(quick=True)[0][1])
    for tier in bench.TARGETS:
        assert set(PRESETS[tier]) == cand_keys, tier
    u = RenderSettings().with_overrides({"preset": "ultra"})
    assert (u.ssao.samples, u.ssao.resolution, u.ssao.blur) == (64, "full", "box")
    assert (u.shadows.filter, u.bloom.mode, u.bloom.iterations, u.bloom.resolution) == ("poisson", "gaussian", 10, "full")


def test_the_sweep_measures_the_fis_ibl_mode_and_keeps_the_split_sum_default():
    for quick in (False, True):
        rows = [(knob, value, ov) for knob, value, ov in bench.sweep(quick) if knob == "ibl.mode"]
        assert rows, quick  # --sweep and --quick both time ibl.mode = fis
        for _, value, ov in rows:
            s = RenderSettings().with_overrides(ov, source=str(value))  # every key and value is valid
            assert s.ibl.mode == "fis" and value == f"fis/{s.ibl.samples}"
    assert {ov["ibl.samples"] for k, _, ov in bench.sweep(False) if k == "ibl.mode"} == {8, 16, 32, 64}
    assert RenderSettings().ibl.mode == "split_sum"
    for tier in bench.TARGETS:  # no preset switches the mode: the split sum stays the default where it wins
        assert RenderSettings().with_overrides({"preset": tier}).ibl.mode == "split_sum"
