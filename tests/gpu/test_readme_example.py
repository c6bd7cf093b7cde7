"""The README's Python example runs as written (at a smaller size) and does what its comments say."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import imageio.v3 as iio
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
SMALL_IBL = {"environment.cube_size": 32, "ibl.irradiance_size": 8, "ibl.irradiance_samples": 96, "ibl.prefilter_size": 16,
             "ibl.prefilter_samples": 16, "ibl.lut_size": 16, "ibl.lut_samples": 64}


def _example() -> str:
    blocks = re.findall(r"^```python\n(.*?)^```", (ROOT / "README.md").read_text(encoding="utf-8"), flags=re.S | re.M)
    assert blocks, "README.md has no ```python block"
    return blocks[0]


def test_the_readme_example_runs(gpu, tmp_path, monkeypatch):
    code = _example()
    assert len(code.strip().splitlines()) <= 10
    # the same program at a test's size and with a small IBL precompute (the full one takes 10-20 s here); the
    # README's own size and settings must still be there to be replaced
    assert code.count("(640, 360)") == 1 and code.count("settings={") == 1
    code = code.replace("(640, 360)", "(64, 36)").replace("settings={", f"settings={{**{SMALL_IBL!r}, ", 1)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))  # the example's IBL disk cache, not ~/.cache
    out = io.StringIO()
    namespace: dict = {}
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), namespace)
    img = iio.imread(tmp_path / "out" / "example.png")
    assert img.shape == (36, 64, 4) and img[..., :3].std() > 5  # a picture, not a blank
    hdr = namespace["hdr"]
    assert hdr.shape == (36, 64, 4) and hdr.dtype == np.float32 and np.isfinite(hdr).all()
    lines = dict(line.split(None, 1) for line in out.getvalue().splitlines())
    assert float(lines["gbuffer"]) > 0 and float(lines["lighting"]) > 0  # passes that ran print their milliseconds
    assert lines["fxaa"] == "aa=none"  # passes that did not print why
