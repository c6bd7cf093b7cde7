"""The package installed non-editable (a wheel-style install) finds its shaders and renders."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_non_editable_install_renders(tmp_path, gpu):
    try:
        import setuptools
    except ImportError:
        pytest.skip("setuptools is not installed")
    if int(setuptools.__version__.split(".")[0]) < 64:
        pytest.skip(f"setuptools {setuptools.__version__} is too old to build from pyproject.toml (make test installs >= 68)")
    target = tmp_path / "site"
    build = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", "--target", str(target), str(ROOT)],
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stderr[-3000:]
    shaders = target / "wgpu_cars" / "_shaders"
    assert (shaders / "passes" / "lighting.wgsl").is_file() and (shaders / "common" / "brdf.wgsl").is_file()
    code = (
        "import wgpu_cars, sys\n"
        "from wgpu_cars.gpu.shaders import shader_root\n"
        "assert 'site' in str(shader_root()), shader_root()\n"
        "from wgpu_cars import Renderer\n"
        "from wgpu_cars.scene.builtin import cars_scene\n"
        "img = Renderer((64, 36), cache_dir=False).render(cars_scene())\n"
        "assert img.shape == (36, 64, 4) and img[..., :3].std() > 5\n"
        "print(wgpu_cars.__file__)\n"
    )
    env = dict(os.environ, PYTHONPATH=str(target))
    env.pop("WGPU_CARS_SHADERS", None)
    run = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    assert str(target) in run.stdout  # the installed copy ran, not the repository
