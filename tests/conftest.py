"""Shared fixtures: a GPU fixture that skips cleanly, and reference-image checks.

Reference images (the regression goldens of tests/gpu/test_golden.py) live in
tests/refs/. A mismatch writes the rendered image, the reference and a diff
image to tests/_failures/. A missing reference fails. Regenerate them with
``pytest tests/gpu/test_golden.py --regen-refs`` (then look at them before
committing).
"""

from __future__ import annotations

import re
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from fixtures.groups import GROUPS, skip

from wgpu_cars.gpu.device import NoAdapterError, get_gpu
from wgpu_cars.renderer import Renderer

REFS = Path(__file__).parent / "refs"
FAILURES = Path(__file__).parent / "_failures"


def pytest_addoption(parser):
    parser.addoption("--regen-refs", action="store_true", help="rewrite reference images instead of comparing")


def pytest_collection_modifyitems(items):
    """Tests that use a GPU fixture carry the ``gpu`` marker (``pytest -m "not gpu"`` runs the rest)."""
    for item in items:
        if "gpu" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.gpu)


def pytest_terminal_summary(terminalreporter):
    """Which groups were skipped, how many tests each, and the one command that enables each."""
    counts: dict = {}
    other: dict = {}
    for rep in terminalreporter.stats.get("skipped", []):
        reason = rep.longrepr[2] if isinstance(rep.longrepr, tuple) else str(rep.longrepr)
        m = re.search(r"\[([a-z-]+)\] (.*)", reason)
        if m and m.group(1) in GROUPS:
            n, why = counts.get(m.group(1), (0, m.group(2)))
            counts[m.group(1)] = (n + 1, why)
        else:
            other[reason] = other.get(reason, 0) + 1
    if not counts and not other:
        return
    tr = terminalreporter
    tr.section("skipped tests, by group")
    for group, (n, why) in sorted(counts.items()):
        need, command = GROUPS[group]
        tr.write_line(f"{group}: {n} test{'s' if n != 1 else ''} skipped, they need {need}")
        tr.write_line(f"    why:    {why}")
        tr.write_line(f"    enable: {command}")
    for reason, n in sorted(other.items()):
        tr.write_line(f"other: {n} skipped: {reason}")


@pytest.fixture(scope="session")
def gpu():
    try:
        return get_gpu()
    except NoAdapterError as exc:
        skip("gpu", str(exc))


@pytest.fixture
def renderer_factory(gpu):
    def make(size=(64, 64), settings=None):
        return Renderer(size=size, settings=settings, gpu=gpu, cache_dir=False)  # no disk cache: tests stay independent of ~/.cache

    return make


@pytest.fixture
def regen(request):
    return request.config.getoption("--regen-refs")


def _save(path: Path, img: np.ndarray):
    path.parent.mkdir(parents=True, exist_ok=True)
    a = img if img.dtype == np.uint8 else np.clip(img * 255 + 0.5, 0, 255).astype(np.uint8)
    iio.imwrite(path, a)


@pytest.fixture
def reference_image(regen):
    """``check(name, img_uint8, ...)`` against tests/refs/name.png (RGB, 8 bits).

    Passes when at most ``max_pixel_fraction`` of the pixels differ by more than ``pixel_tol`` levels in any
    channel and the mean absolute difference is at most ``max_mean`` levels. On failure it writes
    tests/_failures/name.png (what was rendered), name.ref.png and name.diff.png (the difference x 8, pixels
    beyond ``pixel_tol`` in red).
    """
    def check(name: str, img: np.ndarray, max_mean: float = 1.5, max_pixel_fraction: float = 0.01, pixel_tol: int = 24):
        ref_path = REFS / f"{name}.png"
        if regen:
            _save(ref_path, img[:, :, :3])
            return
        if not ref_path.exists():
            pytest.fail(f"missing reference image {ref_path}; make it with `pytest tests/gpu/test_golden.py --regen-refs`, "
                        "look at it, commit it")
        ref = iio.imread(ref_path)[:, :, :3].astype(np.int16)
        got = img[:, :, :3].astype(np.int16)
        assert ref.shape == got.shape, f"{name}: shape {got.shape} != reference {ref.shape}; regenerate with --regen-refs if intended"
        diff = np.abs(ref - got)
        mean = float(diff.mean())
        off = diff.max(axis=2) > pixel_tol
        frac = float(off.mean())
        if mean > max_mean or frac > max_pixel_fraction:
            _save(FAILURES / f"{name}.png", img[:, :, :3])
            _save(FAILURES / f"{name}.ref.png", ref.astype(np.uint8))
            vis = np.clip(diff * 8, 0, 255).astype(np.uint8)
            vis[off] = (255, 0, 0)
            _save(FAILURES / f"{name}.diff.png", vis)
            pytest.fail(f"{name}: mean abs diff {mean:.2f} levels (max {max_mean}), {frac:.3%} pixels off by > {pixel_tol} "
                        f"(max {max_pixel_fraction:.2%}; worst {int(diff.max())}); see {FAILURES}/{name}.png, .ref.png and .diff.png; "
                        f"if the change is intended, rerun with --regen-refs")

    return check
