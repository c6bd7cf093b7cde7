"""Per-pass GPU timing with timestamp queries, and a CPU fallback.

Each graph pass asks for ``timestamp_writes`` for every wgpu pass it begins;
its time is the sum of those (begin, end) intervals. On lavapipe the
timestamps match wall clock within 1-2 ms. Without the ``timestamp-query``
feature the renderer submits each graph pass on its own and times it on the
CPU, waiting for completion with a tiny readback
(``queue.on_submitted_work_done_sync`` raises in wgpu-py 0.32).
"""

from __future__ import annotations

import time

import numpy as np
import wgpu


class PassTimer:
    def __init__(self, device, gpu_timestamps: bool, capacity: int = 256):
        self.device = device
        self.gpu = gpu_timestamps
        self.capacity = capacity
        self._spans: dict[str, list[tuple[int, int]]] = {}
        self._next = 0
        self.cpu_ms: dict[str, float] = {}
        if self.gpu:
            self.query_set = device.create_query_set(type="timestamp", count=capacity)
            self.resolve_buf = device.create_buffer(size=capacity * 8, usage=wgpu.BufferUsage.QUERY_RESOLVE | wgpu.BufferUsage.COPY_SRC)
        self._sync_buf = device.create_buffer(size=4, usage=wgpu.BufferUsage.COPY_SRC | wgpu.BufferUsage.COPY_DST)

    def begin_frame(self):
        self._spans = {}
        self._next = 0
        self.cpu_ms = {}

    def writes(self, pass_name: str):
        if not self.gpu or self._next + 2 > self.capacity:
            return None
        b, e = self._next, self._next + 1
        self._next += 2
        self._spans.setdefault(pass_name, []).append((b, e))
        return {"query_set": self.query_set, "beginning_of_pass_write_index": b, "end_of_pass_write_index": e}

    def resolve(self, encoder):
        if self.gpu and self._next:
            encoder.resolve_query_set(self.query_set, 0, self._next, self.resolve_buf, 0)

    def wait_idle(self):
        """Block until the queue is idle (reading a 4-byte buffer waits for all prior work)."""
        self.device.queue.read_buffer(self._sync_buf)

    def collect(self) -> dict[str, float]:
        """Milliseconds per graph pass for the frame just submitted."""
        if not self.gpu:
            return dict(self.cpu_ms)
        if not self._next:
            return {}
        raw = np.frombuffer(self.device.queue.read_buffer(self.resolve_buf, 0, self._next * 8), dtype=np.uint64)
        out = {}
        for name, spans in self._spans.items():
            total = 0
            for b, e in spans:
                if raw[e] >= raw[b]:
                    total += int(raw[e] - raw[b])
            out[name] = total / 1e6
        return out

    def time_cpu(self, name: str, submit):
        """CPU fallback: run ``submit()`` (which submits this pass) and wait for it."""
        t0 = time.perf_counter()
        submit()
        self.wait_idle()
        self.cpu_ms[name] = (time.perf_counter() - t0) * 1e3
