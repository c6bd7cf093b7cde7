"""The batch engines without a GPU: results, shared data sent once, a worker killed mid-task, workers that keep
dying, a worker that cannot start; and which GPU a worker takes."""

import pytest

from wgpu_cars.app import engines
from wgpu_cars.app.engines import InlineEngine, LocalEngine, WorkerSpec, make_engine
from wgpu_cars.errors import NoAdapterError, WgpuCarsError
from wgpu_cars.gpu import device

ECHO = WorkerSpec("fixtures.engine_workers:Echo", {"tag": "t"})


def run(engine, tasks, shared=None):
    return {i: (ok, v) for i, ok, v in engine.run(ECHO, tasks, shared or {"factor": 3}, needs=lambda t: ("factor",))}


@pytest.mark.parametrize("make", [lambda: LocalEngine(2), InlineEngine], ids=["local", "inline"])
def test_every_task_once_with_the_shared_data(make):
    out = run(make(), [{"x": i} for i in range(7)])
    assert sorted(out) == list(range(7))
    assert all(ok and v["y"] == 3 * i and v["tag"] == "t" and v["keys"] == ["factor"] for i, (ok, v) in out.items())
    pids = {v["pid"] for _, v in out.values()}
    assert len(pids) == (2 if isinstance(make(), LocalEngine) else 1)
    for pid in pids:  # each worker kept its state from task to task: it counted its own tasks 1, 2, 3, ...
        counts = sorted(v["done"] for _, v in out.values() if v["pid"] == pid)
        assert counts == list(range(1, len(counts) + 1))


def test_a_worker_killed_in_a_task_fails_that_task_and_the_rest_go_on():
    tasks = [{"x": 1}, {"x": 2, "die": True}, {"x": 3}, {"x": 4}, {"x": 5}]
    out = run(LocalEngine(2), tasks)
    assert sorted(out) == list(range(5))
    ok, err = out[1]
    assert not ok and "died while running this task (killed by signal 9)" in err and "rerun" in err
    assert all(out[i][0] and out[i][1]["y"] == 3 * tasks[i]["x"] for i in (0, 2, 3, 4))


def test_workers_that_keep_dying_stop_the_run_with_the_reason():
    out = run(LocalEngine(1), [{"x": i, "die": True} for i in range(6)])
    assert sorted(out) == list(range(6)) and not any(ok for ok, _ in out.values())
    assert sum("died while running this task" in v for _, v in out.values()) == 4  # 3 in a row are allowed (max(3, workers))
    assert "not run: the workers kept dying (4 in a row" in out[5][1]


def test_an_exception_in_a_task_is_that_tasks_error():
    out = run(InlineEngine(), [{"x": 1, "raise": True}, {"x": 2}])
    assert out[0] == (False, out[0][1]) and out[0][1].startswith("ValueError: no such thing (at engine_workers.py:")
    assert out[1][0] and out[1][1]["y"] == 6


@pytest.mark.parametrize("make", [lambda: LocalEngine(1), InlineEngine], ids=["local", "inline"])
def test_a_worker_that_cannot_start_is_one_error_for_the_run(make):
    with pytest.raises(WgpuCarsError, match="a worker could not start: RuntimeError: cannot start here"):
        list(make().run(WorkerSpec("fixtures.engine_workers:Broken"), [{"x": 1}]))


def test_engine_arguments():
    with pytest.raises(WgpuCarsError, match="--engine 'spark': expected one of local, ray"):
        make_engine("spark")
    with pytest.raises(WgpuCarsError, match="--workers must be a whole number >= 1, got 0"):
        make_engine("local", workers=0)
    with pytest.raises(WgpuCarsError, match="--address is for --engine ray"):
        make_engine("local", address="10.0.0.1:6379")


class FakeAdapter:
    def __init__(self, name):
        self.name = name


def fake(name, kind, backend):
    return FakeAdapter(name), {"device": name, "adapter_type": kind, "backend_type": backend}


def test_each_worker_takes_its_own_gpu(monkeypatch):
    found = [fake("lavapipe", "CPU", "Vulkan"), fake("gpu0", "DiscreteGPU", "Vulkan"), fake("gpu1", "DiscreteGPU", "Vulkan"),
             fake("gpu0", "DiscreteGPU", "D3D12"), fake("llvmpipe", "CPU", "OpenGL"), fake("gpu0-gl", "DiscreteGPU", "OpenGL")]
    monkeypatch.setattr(device, "adapters", lambda: found)
    assert [i["device"] for _, i in device.hardware_adapters()] == ["gpu0", "gpu1"]  # Vulkan lists both; no CPU, no GL
    assert device.gpu_count() == 2
    for index, name in (("0", "gpu0"), ("1", "gpu1"), ("2", "gpu0")):  # modulo the count
        monkeypatch.setenv(device.ADAPTER_ENV, index)
        assert device._request_adapter().name == name
    monkeypatch.setenv(device.ADAPTER_ENV, "first")
    with pytest.raises(NoAdapterError, match="WGPU_CARS_ADAPTER='first': expected a GPU index"):
        device._request_adapter()
    monkeypatch.setattr(device, "adapters", lambda: found[:1])  # software only: the index is ignored
    monkeypatch.setenv(device.ADAPTER_ENV, "1")
    assert device._request_adapter().name == "lavapipe" and device.gpu_count() == 0


def test_local_workers_default_to_gpus_else_cores(monkeypatch):
    monkeypatch.setattr(device, "gpu_count", lambda: 3)
    assert LocalEngine().workers == 3
    monkeypatch.setattr(device, "gpu_count", lambda: 0)
    assert LocalEngine().workers == engines.cpu_count()
    assert LocalEngine(5).workers == 5
