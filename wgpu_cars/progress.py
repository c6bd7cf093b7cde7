"""Progress bars for the long commands (batch, bench, stress, the IBL precompute), on tqdm.

The library itself stays quiet: only the command line makes bars. A bar
writes to stderr, and only when stderr is a terminal (tqdm's ``disable=None``),
so logs, pipes and CI see the commands' own lines and no carriage returns.
``WGPU_CARS_PROGRESS=0`` turns the bars off on a terminal too.
"""

from __future__ import annotations

import os
import sys

from tqdm import tqdm


def enabled() -> bool | None:
    """tqdm's ``disable`` argument: None (on when stderr is a terminal) or True (off by WGPU_CARS_PROGRESS=0)."""
    return True if os.environ.get("WGPU_CARS_PROGRESS", "").strip().lower() in ("0", "false", "no", "off") else None


def bar(total: int | None, desc: str, unit: str = "it", initial: int = 0, delay: float = 0.0) -> tqdm:
    """A bar on stderr with the count, the rate (``unit``/s) and the time left; off where stderr is no terminal."""
    return tqdm(total=total, desc=desc, unit=unit, initial=initial, delay=delay, file=sys.stderr, disable=enabled(),
                dynamic_ncols=True, smoothing=0.1, leave=True,  # the rate always as units per second, even below 1
                bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}, {rate_noinv_fmt}]")


def printer(b: tqdm):
    """A ``print`` for lines on stdout while ``b`` is drawn on stderr (tqdm clears and redraws the bar)."""

    def log(text: str) -> None:
        if b.disable:
            print(text, flush=True)
        else:
            b.write(text, file=sys.stdout)
            sys.stdout.flush()

    return log


class FractionBar:
    """``callable(fraction, label)`` for work that reports a fraction done (the IBL precompute): a bar that
    appears only after ``delay`` seconds, so quick work shows nothing."""

    STEPS = 1000

    def __init__(self, desc: str, delay: float = 1.0):
        self.desc = desc
        self.delay = delay
        self.bar: tqdm | None = None

    def __call__(self, fraction: float, label: str) -> None:
        if self.bar is None:
            self.bar = tqdm(total=self.STEPS, desc=self.desc, delay=self.delay, file=sys.stderr, disable=enabled(),
                            bar_format="{desc}: {percentage:5.1f}%|{bar}| {elapsed}<{remaining} {postfix}", leave=True)
        n = round(min(max(fraction, 0.0), 1.0) * self.STEPS)
        self.bar.set_postfix_str(label, refresh=False)
        self.bar.update(n - self.bar.n)
        if n >= self.STEPS:
            self.bar.close()
            self.bar = None
