"""Batch on software Vulkan: how many worker processes, and how many lavapipe threads each, chosen per machine by measuring.

On a machine without a GPU every worker is lavapipe on the same cores, and lavapipe runs its own rasteriser threads
(``LP_NUM_THREADS``, one per core by default): two workers of two threads each on two cores compete for them. Which
split is fastest depends on the machine, the frame size and the scene (how much of a frame is single-threaded: the
vertex stage, Python, the read-back and the PNG encoding), so it is measured, not guessed:

* the candidates (:func:`candidates`) on C cores: 1 worker with C threads, C workers with 1 thread, C workers with C
  threads (the driver's default for each), 1 worker with 1 thread, and C/2 workers with 2 threads where C >= 4;
* each renders a few of the job's own frames (:data:`FRAMES_PER_WORKER` per worker: kept, written like every frame),
  in as many workers as it has; its rate is workers / the median time of a frame after each worker's first (the first
  pays the pipelines) while all of them run at once;
* the fastest renders the rest. The rates are kept per machine and frame size (``~/.cache/wgpu-cars/batch-split.json``)
  and reused by the next batch of that size (``--split measure`` measures again; ``--split K,T`` gives one).

The choice and every rate are printed, so a slow split is visible. With ``--workers`` or on GPUs nothing changes.
"""

from __future__ import annotations

import json
import os
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import cache, output
from ..errors import SettingsError

FRAMES_PER_WORKER = 2  # the first of each worker is its warm-up (pipelines, IBL maps); the second is timed
CACHE_FILE = "batch-split.json"


def candidates(cores: int) -> list[tuple[int, int]]:
    """(workers, LP_NUM_THREADS) splits to measure on ``cores`` cores."""
    c = max(1, int(cores))
    out = [(1, c), (c, 1), (c, c), (1, 1)]
    if c >= 4:
        out.append((c // 2, 2))
    return list(dict.fromkeys(out))


def parse(text: str) -> tuple[int, int] | str:
    """``auto``, ``measure`` or ``K,T`` (workers, LP_NUM_THREADS)."""
    t = str(text).strip().lower()
    if t in ("auto", "measure"):
        return t
    try:
        k, n = (int(x) for x in t.split(","))
    except ValueError:
        raise SettingsError(f"--split {text!r}: expected auto, measure or WORKERS,THREADS (e.g. 2,1)") from None
    if k < 1 or n < 1 or k > 256 or n > 256:
        raise SettingsError(f"--split {text!r}: workers and threads must be between 1 and 256")
    return (k, n)


@dataclass
class Split:
    workers: int
    lp_threads: int
    rates: dict = field(default_factory=dict)  # "KxT" -> frames/s
    source: str = "measured"  # measured | cached (and when) | given

    def describe(self) -> str:
        rates = ", ".join(f"{k} {v:.2f}" for k, v in self.rates.items())
        spread = ""
        if len(self.rates) > 1 and min(self.rates.values()) > 0:
            spread = f"; best / worst {max(self.rates.values()) / min(self.rates.values()):.2f}"
        return (f"split: {self.workers} worker{'s' if self.workers != 1 else ''} x LP_NUM_THREADS={self.lp_threads} ({self.source}"
                + (f"; frames/s per workers x threads: {rates}{spread}" if rates else "") + ")")


def machine_key(size) -> str:
    from ..gpu.device import get_gpu  # noqa: PLC0415  (the driver's adapter: the workers get the same)

    info = get_gpu().adapter.info
    return f"{os.cpu_count()} cpus, {len(os.sched_getaffinity(0))} usable; {info.get('device', '?')}; {size[0]}x{size[1]}"


def _cache_path() -> Path:
    return cache.default_cache_dir().parent / CACHE_FILE


def cached(size) -> Split | None:
    try:
        data = json.loads(_cache_path().read_text())
        rec = data[machine_key(size)]
        return Split(int(rec["workers"]), int(rec["lp_threads"]), dict(rec["rates"]), f"measured here {rec['when']}")
    except (OSError, ValueError, KeyError, TypeError):
        return None


def remember(size, split: Split) -> None:
    path = _cache_path()
    try:
        data = json.loads(path.read_text()) if path.is_file() else {}
        if not isinstance(data, dict):
            data = {}
    except (OSError, ValueError):
        data = {}
    data[machine_key(size)] = {"workers": split.workers, "lp_threads": split.lp_threads, "rates": split.rates,
                               "when": time.strftime("%Y-%m-%d %H:%M")}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        output.write_bytes(path, json.dumps(data, indent=1).encode(), record=False)
    except (OSError, output.OutputError):
        pass  # the choice is only not remembered


def rate(records: list, workers: int) -> float:
    """Frames/s of a split from its frames' records: workers / the median ms of the frames after each worker's first."""
    later = [r["ms"] for r in records if "error" not in r and r.get("worker_frame", 0) >= 1 and r.get("ms")]
    times = later or [r["ms"] for r in records if "error" not in r and r.get("ms")]
    return workers * 1000.0 / statistics.median(times) if times else 0.0


def needed(splits: list) -> int:
    """Frames a measurement of ``splits`` renders."""
    return sum(k * FRAMES_PER_WORKER for k, _ in splits)
