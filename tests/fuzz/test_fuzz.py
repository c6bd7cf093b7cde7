"""The fuzz suite in CI: a fixed seed and a bounded number of cases (fuzzcases.py says what each kind tries).

``WGPU_CARS_FUZZ_SEED``, ``WGPU_CARS_FUZZ_CASES`` and ``WGPU_CARS_FUZZ_CASE`` pick other runs; every failure
prints the command that reproduces it (``python tests/fuzz/run.py --seed S --case K``). Without a GPU adapter
the load-only kinds (scene files, model text, images) still run, with nothing rendered.
"""

import os

import fuzzcases

from wgpu_cars.errors import NoAdapterError
from wgpu_cars.gpu.device import get_gpu

SEED = int(os.environ.get("WGPU_CARS_FUZZ_SEED", "0"))
CASES = int(os.environ.get("WGPU_CARS_FUZZ_CASES", "300"))
ONLY = os.environ.get("WGPU_CARS_FUZZ_CASE")


def test_fuzz(tmp_path, capsys, monkeypatch):
    try:
        get_gpu()
    except NoAdapterError:
        monkeypatch.setattr(fuzzcases, "RENDER", False)
    rep = fuzzcases.run(SEED, CASES, int(ONLY) if ONLY else None, root=tmp_path)
    text = fuzzcases.report_text(rep)
    with capsys.disabled():
        print("\n" + text)
    assert rep["cases"] == (1 if ONLY else CASES)
    assert rep["failures"] == 0, text + f"\nreproduce one: python tests/fuzz/run.py --seed {SEED} --case {rep['failed'][0]['case']}"
