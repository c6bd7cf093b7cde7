"""Where batch work runs: worker processes on this machine (``local``), or actors on a Ray cluster (``ray``).

Both engines run the same code in the same way::

    driver (this process)                          a worker (a process, or a Ray actor)
      tasks, shared data (scenes, references)        Host(worker class, kwargs): builds the worker once
      Engine.run(spec, tasks, shared) ------------>  Host.run(task, new shared data) -> worker.run(task, shared)
      <----------------------------- (index, ok, value), in the order the tasks finish

* A worker is made once per process or actor and lives for the whole run, so
  whatever it holds (a Renderer with its pipelines and IBL maps) is built once.
* Shared data (a scene, a reference image) is sent to a worker once, with
  the first task that needs it (``needs(task)`` names the keys): pickled down
  the pipe for a local worker, through Ray's object store for an actor (put
  once, fetched once per actor). Workers therefore need no access to the
  driver's files, only wgpu-cars itself.
* Each worker has at most one task at a time, so the driver always knows
  which task a dead worker held: that task is reported as failed (it may be
  the task that killed it, so it is not retried in this run), a new worker
  takes the dead one's place, and the run goes on. When workers keep dying
  (more deaths in a row than workers, at least 3), the rest of the tasks are
  reported failed with the reason.
* A worker that cannot start (no GPU adapter, say) is a :class:`WgpuCarsError`
  for the whole run, with the worker's one-line reason.

``local``: ``multiprocessing`` with the *spawn* start method (wgpu's native
state does not survive ``fork``). ``--workers K`` defaults to the number of
GPUs when wgpu sees hardware GPUs (each worker gets its own, through
``WGPU_CARS_ADAPTER``), else the number of CPU cores.

``inline`` (API only): the same Host and worker in the calling process, for debugging and for jobs too small
to pay for starting processes.

``ray``: ``pip install 'wgpu-cars[cluster]'``. With an ``address`` it
connects to that cluster; without one, and when Ray is not initialised
already, it starts Ray on this machine for the run (listening and talking on
127.0.0.1 only) and stops it afterwards. An actor asks for ``num_gpus=1`` when
the cluster has GPUs (a fraction when more workers than GPUs are asked for)
and selects the GPU Ray gave it; else ``num_cpus=1``. The default worker count is the
cluster's GPU count, else its CPU count.
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import multiprocessing
import os
import pickle
import signal
import socket
import sys
import threading
import traceback
import warnings
from dataclasses import dataclass, field
from multiprocessing.connection import wait

from .. import limits
from ..errors import WgpuCarsError
from ..gpu import device

ENGINES = ("local", "ray")
CLUSTER_EXTRA = "pip install 'wgpu-cars[cluster]'"


@dataclass(frozen=True)
class WorkerSpec:
    """The worker each process or actor holds: ``cls`` is ``"module:Class"``, made once with ``kwargs``."""

    cls: str
    kwargs: dict = field(default_factory=dict)


def cpu_count() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class Host:
    """Inside a worker process or Ray actor: makes the worker once, keeps the shared data, runs tasks.

    It never raises: a worker that cannot be made answers every task with ``("fatal", reason)``; an
    exception a task lets out is ``("error", "Type: message")``.
    """

    def __init__(self, spec: WorkerSpec, gpu_index: int | None = None, payload: str = "pickle", quiet: bool = True):
        if gpu_index is not None:
            os.environ[device.ADAPTER_ENV] = str(gpu_index)
        if quiet:
            warnings.simplefilter("ignore")  # the driver loaded the same data and showed its warnings once
        self.payload = payload
        self.shared: dict = {}
        self.fatal = None
        self.where = f"{socket.gethostname()}:{os.getpid()}"
        try:
            module, name = spec.cls.split(":")
            self.worker = getattr(importlib.import_module(module), name)(**spec.kwargs)
        except WgpuCarsError as exc:
            self.fatal = f"a worker could not start: {exc}"
        except Exception as exc:
            self.fatal = f"a worker could not start: {type(exc).__name__}: {exc}"

    def _resolve(self, value):
        if self.payload == "ray":
            import ray  # noqa: PLC0415  optional: ray (the cluster extra)

            # Ray hands numpy arrays out of its object store read-only (zero-copy); a copy, once per worker, makes
            # them what a local worker gets (flip-evaluator, for one, refuses read-only arrays). Protocol 4: a
            # protocol-5 round trip keeps an array read-only.
            return pickle.loads(pickle.dumps(ray.get(value[0]), protocol=4))
        return pickle.loads(value)

    def run(self, task, new_shared: dict):
        if self.fatal:
            return ("fatal", self.fatal)
        try:
            for key, value in new_shared.items():
                self.shared[key] = self._resolve(value)
            return ("ok", self.worker.run(task, self.shared))
        except WgpuCarsError as exc:
            return ("error", str(exc))
        except Exception as exc:
            last = traceback.extract_tb(exc.__traceback__)[-1:]
            at = f" (at {os.path.basename(last[0].filename)}:{last[0].lineno})" if last else ""
            return ("error", f"{type(exc).__name__}: {exc}{at}")


def _died(what: str, detail: str) -> str:
    return f"{what} died while running this task ({detail}); it is not retried in this run: rerun to try again"


class _DeathWatch:
    """Counts worker deaths in a row; too many means the remaining tasks are not sent."""

    def __init__(self, workers: int):
        self.limit = max(3, workers)
        self.in_row = 0
        self.last = ""

    def died(self, why: str) -> bool:
        self.in_row += 1
        self.last = why
        return self.in_row > self.limit

    def ok(self) -> None:
        self.in_row = 0

    def reason(self) -> str:
        return f"not run: the workers kept dying ({self.in_row} in a row; the last: {self.last})"


# -- local: worker processes ------------------------------------------------------------------------------------------

def _serve(conn, spec: WorkerSpec, gpu_index) -> None:
    """A local worker process: build the worker, then answer tasks until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the driver's to handle; it stops the workers
    host = Host(spec, gpu_index, "pickle")
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        task, new_shared = msg
        conn.send(host.run(task, new_shared))


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored while a worker process starts: an ignored signal stays ignored across exec, and Python keeps
    it so, so a Ctrl-C while the worker imports wgpu-cars prints no traceback of its own (the driver handles it)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


LP_THREADS_ENV = "LP_NUM_THREADS"  # lavapipe's (llvmpipe's) rasteriser threads, read when the driver loads


@contextlib.contextmanager
def _environment(name: str, value):
    """``name=value`` in this process's environment while a worker is spawned (it inherits it); None: unchanged."""
    if value is None:
        yield
        return
    old = os.environ.get(name)
    os.environ[name] = str(value)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = old


class _Proc:
    def __init__(self, ctx, spec, slot, gpus, lp_threads=None):
        parent, child = ctx.Pipe()
        self.slot = slot
        self.conn = parent
        self.process = ctx.Process(target=_serve, args=(child, spec, slot % gpus if gpus else None), daemon=True,
                                   name=f"wgpu-cars-worker-{slot}")
        # the child ignores Ctrl-C from its first instruction (inherited), not only once _serve runs; it starts with
        # the split's LP_NUM_THREADS in its environment (spawn copies it)
        with _sigint_ignored(), _environment(LP_THREADS_ENV, lp_threads):
            self.process.start()
        child.close()
        self.keys: set = set()
        self.task: int | None = None

    def stop(self, timeout: float = 5.0) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.conn.send(None)
        self.process.join(timeout)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(1.0)
        self.conn.close()


class LocalEngine:
    """``workers`` processes on this machine (default: one per GPU, else one per CPU core); ``lp_threads``: the
    ``LP_NUM_THREADS`` of each (lavapipe's rasteriser threads; None: the driver's default, one per core)."""

    name = "local"

    def __init__(self, workers: int | None = None, lp_threads: int | None = None, gpus: int | None = None):
        self.gpus = device.gpu_count() if gpus is None else gpus
        self.workers = _check_workers(workers) or self.gpus or cpu_count()
        self.lp_threads = lp_threads
        self.pids: list = []  # the live worker processes (tests kill one)

    def describe(self) -> str:
        on = f"{self.gpus} GPU{'s' if self.gpus != 1 else ''}" if self.gpus else "the CPU (software Vulkan)"
        threads = f" x {LP_THREADS_ENV}={self.lp_threads}" if self.lp_threads is not None else ""
        return f"{self.workers} local worker process{'es' if self.workers != 1 else ''}{threads} on {on}"

    def close(self) -> None:
        pass

    def run(self, spec: WorkerSpec, tasks: list, shared: dict | None = None, needs=lambda task: ()):
        """Yield ``(index, ok, value)`` per task as each finishes; ``value`` is the result or the error line."""
        shared = shared or {}
        blobs = {k: pickle.dumps(v, protocol=pickle.HIGHEST_PROTOCOL) for k, v in shared.items()}
        ctx = multiprocessing.get_context("spawn")
        todo = list(range(len(tasks)))[::-1]
        deaths = _DeathWatch(self.workers)
        procs = [_Proc(ctx, spec, slot, self.gpus, self.lp_threads) for slot in range(min(self.workers, len(tasks)))]
        next_slot = len(procs)
        try:
            while True:
                for k, p in enumerate(procs):
                    if p.task is None and todo and not p.process.is_alive():  # it died between tasks: holding none
                        p.conn.close()
                        procs[k] = p = _Proc(ctx, spec, next_slot, self.gpus, self.lp_threads)
                        next_slot += 1
                    if p.task is None and todo:
                        i = todo.pop()
                        new = {k: blobs[k] for k in needs(tasks[i]) if k not in p.keys}
                        with contextlib.suppress(OSError, ValueError):  # it died: the wait below sees it
                            p.conn.send((tasks[i], new))
                        p.keys.update(new)
                        p.task = i
                self.pids = [p.process.pid for p in procs]
                busy = [p for p in procs if p.task is not None]
                if not busy:
                    return
                ready = wait([p.conn for p in busy] + [p.process.sentinel for p in busy])
                for p in busy:
                    if p.conn in ready or p.process.sentinel in ready:
                        msg = None
                        try:
                            if p.conn.poll():
                                msg = p.conn.recv()
                        except Exception:  # EOF, or half a message from a process that died writing it
                            msg = None
                        i, p.task = p.task, None
                        if msg is not None:
                            status, value = msg
                            if status == "fatal":
                                raise WgpuCarsError(value)
                            deaths.ok()
                            yield i, status == "ok", value
                            continue
                        p.process.join(5.0)
                        code = p.process.exitcode
                        detail = f"killed by signal {-code}" if code is not None and code < 0 else f"exit status {code}"
                        yield i, False, _died(f"worker process {p.process.pid}", detail)
                        p.conn.close()
                        procs.remove(p)
                        if deaths.died(detail):
                            while todo:
                                yield todo.pop(), False, deaths.reason()
                        elif todo:
                            procs.append(_Proc(ctx, spec, next_slot, self.gpus, self.lp_threads))
                            next_slot += 1
        finally:
            for p in procs:
                p.stop(0.0 if sys.exc_info()[0] else 5.0)
            self.pids = []


# -- inline: this process ------------------------------------------------------------------------------------------------

class InlineEngine:
    """The same Host and worker in this process, one task at a time (``engine="inline"``).

    For debugging (breakpoints and tracebacks in the worker's code) and for jobs too small to pay for
    starting processes. Tasks and shared data still go through pickle, as they do to a worker process.
    """

    name = "inline"
    workers = 1

    def describe(self) -> str:
        return "this process (inline)"

    def close(self) -> None:
        pass

    def run(self, spec: WorkerSpec, tasks: list, shared: dict | None = None, needs=lambda task: ()):
        shared = shared or {}
        host = Host(spec, None, "pickle", quiet=False)
        keys: set = set()
        for i, task in enumerate(tasks):
            new = {k: pickle.dumps(shared[k], protocol=pickle.HIGHEST_PROTOCOL) for k in needs(task) if k not in keys}
            keys.update(new)
            status, value = host.run(pickle.loads(pickle.dumps(task)), new)
            if status == "fatal":
                raise WgpuCarsError(value)
            yield i, status == "ok", value


# -- ray: actors --------------------------------------------------------------------------------------------------------

def require_ray():
    try:
        import ray  # noqa: PLC0415  optional: ray (the cluster extra)
    except ImportError:
        raise WgpuCarsError(f"--engine ray needs Ray, which is not installed: {CLUSTER_EXTRA}") from None
    return ray


def local_ray_on_loopback() -> None:
    """A Ray started here for one run talks over 127.0.0.1 only. Ray replaces 127.0.0.1 by the machine's
    network address unless it runs in its single-machine mode, which this variable selects (read when ray is
    first imported; ignored by ``ray.init(address=...)``, which joins a real cluster)."""
    os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")


class RayEngine:
    """Ray actors, one worker each; ``address``: a running cluster (default: start Ray here for the run)."""

    name = "ray"

    def __init__(self, workers: int | None = None, address: str | None = None):
        if not address:
            local_ray_on_loopback()
        ray = require_ray()
        self.ray = ray
        self.started = False
        workers = _check_workers(workers)
        if not ray.is_initialized():
            kw = {"logging_level": logging.WARNING, "include_dashboard": False}
            try:
                if address:
                    ray.init(address=address, **kw)
                else:
                    ray.init(num_cpus=workers or cpu_count(), **kw)
            except Exception as exc:  # a wrong address, a cluster of another Ray version
                where = f"the Ray cluster at {address}" if address else "a local Ray instance"
                raise WgpuCarsError(f"--engine ray: could not connect to {where}: {type(exc).__name__}: "
                                    f"{str(exc).strip().splitlines()[0] if str(exc).strip() else ''}") from None
            self.started = True
        res = ray.cluster_resources()
        self.gpus = int(res.get("GPU", 0))
        self.cpus = max(1, int(res.get("CPU", 1)))
        self.workers = workers or self.gpus or self.cpus
        self._remote = None

    def describe(self) -> str:
        on = f"{self.gpus} GPU{'s' if self.gpus != 1 else ''}" if self.gpus else f"{self.cpus} CPUs"
        where = "a Ray instance started here" if self.started else "the Ray cluster"
        return f"{self.workers} Ray actor{'s' if self.workers != 1 else ''} on {where} ({on})"

    def _actor(self, spec):
        if self._remote is None:
            if self.gpus:  # one GPU each, or an equal share when more workers than GPUs were asked for
                opts = {"num_gpus": min(1.0, self.gpus / self.workers), "num_cpus": 0}
            else:
                opts = {"num_cpus": min(1.0, self.cpus / self.workers)}
            self._remote = self.ray.remote(max_restarts=0, **opts)(_RayHost)
        return self._remote.remote(spec)

    def run(self, spec: WorkerSpec, tasks: list, shared: dict | None = None, needs=lambda task: ()):
        ray = self.ray
        from ray.exceptions import RayActorError, RayTaskError  # noqa: PLC0415  optional: ray (the cluster extra)

        refs = {k: ray.put(v) for k, v in (shared or {}).items()}
        todo = list(range(len(tasks)))[::-1]
        deaths = _DeathWatch(self.workers)
        actors = [[self._actor(spec), set()] for _ in range(min(self.workers, len(tasks)))]
        inflight: dict = {}  # ObjectRef -> (actor slot, task index)
        try:
            while True:
                for a in actors:
                    if todo and not any(s is a for s, _ in inflight.values()):
                        i = todo.pop()
                        new = {k: [refs[k]] for k in needs(tasks[i]) if k not in a[1]}  # in a list: not resolved by Ray
                        a[1].update(new)
                        inflight[a[0].run.remote(tasks[i], new)] = (a, i)
                if not inflight:
                    return
                done, _ = ray.wait(list(inflight), num_returns=1)
                a, i = inflight.pop(done[0])
                try:
                    status, value = ray.get(done[0])
                except RayActorError as exc:
                    detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                    yield i, False, _died("a Ray actor", detail[:300])
                    actors.remove(a)
                    if deaths.died(detail[:300]):
                        while todo:
                            yield todo.pop(), False, deaths.reason()
                    elif todo:
                        actors.append([self._actor(spec), set()])
                    continue
                except RayTaskError as exc:
                    yield i, False, f"{type(exc.cause).__name__}: {exc.cause}" if exc.cause is not None else str(exc)
                    continue
                if status == "fatal":
                    raise WgpuCarsError(value)
                deaths.ok()
                yield i, status == "ok", value
        finally:
            for a in actors:
                with contextlib.suppress(Exception):
                    ray.kill(a[0])

    def close(self) -> None:
        if self.started and self.ray.is_initialized():
            self.ray.shutdown()
            self.started = False


class _RayHost(Host):
    """The Ray actor: a :class:`Host` on the GPU Ray assigned (its physical index on the node)."""

    def __init__(self, spec: WorkerSpec):
        import ray  # noqa: PLC0415  optional: ray (the cluster extra)

        ids = ray.get_gpu_ids()
        super().__init__(spec, int(ids[0]) if ids else None, "ray")


def _check_workers(workers):
    if workers is None:
        return None
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise WgpuCarsError(f"--workers must be a whole number >= 1, got {workers!r}")
    return limits.MAX_WORKERS.count(workers, "--workers")


def make_engine(engine="local", workers: int | None = None, address: str | None = None):
    """An engine by name (``local`` or ``ray``), or ``engine`` itself when it is one already."""
    if not isinstance(engine, str):
        return engine
    if engine == "local":
        if address:
            raise WgpuCarsError("--address is for --engine ray; the local engine runs on this machine")
        return LocalEngine(workers)
    if engine == "ray":
        return RayEngine(workers, address)
    if engine == "inline":
        return InlineEngine()
    raise WgpuCarsError(f"--engine {engine!r}: expected one of {', '.join(ENGINES)}")
