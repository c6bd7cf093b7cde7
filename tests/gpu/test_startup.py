"""bench --startup runs real processes and reports every phase of a start (its figures are the benchmark's)."""

import pytest

from wgpu_cars.errors import WgpuCarsError
from wgpu_cars.qa import startup


def test_startup_reports_each_phase_of_a_real_start(gpu, tmp_path):
    assert gpu is not None
    lines = []
    r = startup.run("assets/scenes/peer.toml", (64, 36), runs=1, log=lines.append)
    assert r["runs"] == 1 and len(r["warm_starts_s"]) == 1 and r["median_s"] > 0
    assert list(r["phases_ms"]) == ["import", "adapter_and_device", "scene_build", "renderer", "first_frame", "png_write"]
    assert all(v >= 0 for v in r["phases_ms"].values())
    assert r["first_frame_gpu_ms"] > 0 and "target <= 3 s" in startup.format_report(r)


def test_a_start_that_fails_is_one_line_naming_the_cause(tmp_path):
    with pytest.raises(WgpuCarsError, match=r"^bench --startup: the start failed: .*nosuch\.toml: file not found$"):
        startup.run(str(tmp_path / "nosuch.toml"), (32, 18), runs=1, log=lambda s: None)
