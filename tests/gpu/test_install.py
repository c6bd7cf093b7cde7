"""The package installed non-editable (a wheel-style install) finds its shaders and renders, and the build
prints no warning caused by our pyproject.toml (licence format, shader folders left out of the packages)."""

import os
import re
import subprocess
import sys
from pathlib import Path

from fixtures.groups import skip

ROOT = Path(__file__).resolve().parents[2]


def test_non_editable_install_renders(tmp_path, gpu):
    try:
        import setuptools  # noqa: PLC0415  optional: setuptools (the test skips without it)
    except ImportError:
        skip("build", "setuptools is not installed")
    if int(setuptools.__version__.split(".")[0]) < 77:
        skip("build", f"setuptools {setuptools.__version__} is too old to build from pyproject.toml")
    target = tmp_path / "site"
    build = subprocess.run([sys.executable, "-m", "pip", "install", "-v", "--no-deps", "--no-build-isolation",
                            "--target", str(target), str(ROOT)],
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stderr[-3000:]
    # setuptools' warnings about a project's configuration (not pip's notes about this machine)
    ours = [ln.strip() for ln in (build.stdout + build.stderr).splitlines()
            if re.search(r"BuildBackendWarning|SetuptoolsDeprecationWarning|would be ignored|is absent from the .packages.", ln)]
    assert not ours, "\n".join(ours)
    shaders = target / "wgpu_cars" / "_shaders"
    assert (shaders / "passes" / "lighting.wgsl").is_file() and (shaders / "common" / "brdf.wgsl").is_file()
    assert (shaders / "es300" / "deferred_lit.frag").is_file()  # the GLSL ES reference set ships too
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
