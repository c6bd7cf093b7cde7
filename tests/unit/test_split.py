"""Batch's split of worker processes and lavapipe threads (app/split.py): the candidates, the option, the rate from
frame records, the environment each worker starts with, and the choice remembered per machine and size."""

import os

import pytest

from wgpu_cars.app import split as S
from wgpu_cars.app.engines import LocalEngine, WorkerSpec
from wgpu_cars.errors import SettingsError

ECHO = WorkerSpec("fixtures.engine_workers:Echo", {"tag": "t"})


def test_candidates_cover_one_and_all_workers_with_one_and_all_threads():
    assert S.candidates(2) == [(1, 2), (2, 1), (2, 2), (1, 1)]
    assert S.candidates(8) == [(1, 8), (8, 1), (8, 8), (1, 1), (4, 2)]
    assert S.candidates(1) == [(1, 1)]
    assert S.needed(S.candidates(2)) == 2 * (1 + 2 + 2 + 1)


@pytest.mark.parametrize("text, want", [("auto", "auto"), ("Measure", "measure"), ("2,1", (2, 1)), (" 1 , 4 ", (1, 4))])
def test_the_option(text, want):
    assert S.parse(text) == want


@pytest.mark.parametrize("text", ["2", "x,1", "0,1", "1,-2", "1,2,3"])
def test_a_bad_option_is_one_line(text):
    with pytest.raises(SettingsError, match="--split"):
        S.parse(text)


def test_the_rate_is_workers_over_the_median_frame_after_each_workers_first():
    recs = [{"ms": 900.0, "worker_frame": 0}, {"ms": 950.0, "worker_frame": 0}, {"ms": 400.0, "worker_frame": 1},
            {"ms": 600.0, "worker_frame": 1}, {"error": "x", "ms": 1.0, "worker_frame": 1}]
    assert S.rate(recs, 2) == pytest.approx(2 * 1000.0 / 500.0)
    assert S.rate(recs[:2], 2) == pytest.approx(2 * 1000.0 / 925.0)  # only first frames: those
    assert S.rate([], 1) == 0.0


def test_each_worker_starts_with_the_splits_lavapipe_threads_and_the_driver_keeps_its_own(monkeypatch):
    monkeypatch.delenv("LP_NUM_THREADS", raising=False)
    out = [v for _, ok, v in LocalEngine(2, lp_threads=3, gpus=0).run(ECHO, [{"x": i} for i in range(4)], {"factor": 1},
                                                                          needs=lambda t: ("factor",))]
    assert {v["lp_threads"] for v in out} == {"3"} and len({v["pid"] for v in out}) == 2
    assert "LP_NUM_THREADS" not in os.environ
    assert LocalEngine(2, lp_threads=3, gpus=0).describe() == "2 local worker processes x LP_NUM_THREADS=3 on the CPU (software Vulkan)"


def test_the_choice_is_remembered_per_machine_and_size(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(S, "machine_key", lambda size: f"test machine {size[0]}x{size[1]}")
    assert S.cached((64, 36)) is None
    S.remember((64, 36), S.Split(2, 1, {"1x2": 1.0, "2x1": 1.6}))
    got = S.cached((64, 36))
    assert (got.workers, got.lp_threads, got.rates) == (2, 1, {"1x2": 1.0, "2x1": 1.6}) and got.source.startswith("measured here")
    assert S.cached((32, 18)) is None
    assert "best / worst 1.60" in got.describe()
