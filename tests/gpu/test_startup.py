"""bench --startup runs real processes and reports every phase of a start (its figures are the benchmark's)."""

import pytest
from wgpu.backends.wgpu_native import _ffi

from wgpu_cars.errors import WgpuCarsError
from wgpu_cars.qa import startup
from wgpu_cars.renderer import Renderer
from wgpu_cars.scene import Camera, Material, Model, Scene
from wgpu_cars.scene import primitives as P


def test_startup_reports_each_phase_of_a_real_start(gpu, tmp_path):
    assert gpu is not None
    lines = []
    r = startup.run("assets/scenes/peer.toml", (64, 36), runs=1, log=lines.append)
    assert r["runs"] == 1 and len(r["warm_starts_s"]) == 1 and r["median_s"] > 0
    assert list(r["phases_ms"]) == ["import", "adapter_and_device", "scene_build", "renderer", "first_frame", "png_write"]
    assert all(v >= 0 for v in r["phases_ms"].values())
    assert r["first_frame_gpu_ms"] > 0 and "target <= 3 s" in startup.format_report(r)
    assert set(r["help_s"]) == {"wgpu-cars --help", "wgpu-cars render --help"} and "target <= 0.5 s" in startup.format_report(r)


def test_a_start_that_fails_is_one_line_naming_the_cause(tmp_path):
    with pytest.raises(WgpuCarsError, match=r"^bench --startup: the start failed: .*nosuch\.toml: file not found$"):
        startup.run(str(tmp_path / "nosuch.toml"), (32, 18), runs=1, log=lambda s: None)


def test_a_frame_parses_no_c_type_string_at_run_time(gpu):
    """Every C type wgpu-py makes is parsed at start-up, in one go (gpu/device.py): before, each new struct type cost
    cffi a pycparser run of wgpu.h's 432 type names, 54 of them in a first frame (2-4 s of every start)."""
    sc = Scene(name="box")
    sc.add("box", Model.single("box", P.box(), Material()))
    sc.camera = Camera(position=(2.0, 2.0, 3.0))
    before = set(_ffi.ffi._parsed_types)
    r = Renderer((32, 18), settings={"ibl.enabled": False}, gpu=gpu, cache_dir=False)
    r.render(sc)
    r.render_hdr(sc)
    assert set(_ffi.ffi._parsed_types) - before == set()
