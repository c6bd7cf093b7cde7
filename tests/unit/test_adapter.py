"""Adapter choice: only full-featured backends (Vulkan, Metal, D3D12) count; anything else is one clear line.

The selection logic is tested on adapter descriptions (no GPU needed); the commands are run as a user
would, in subprocesses with ``WGPU_BACKEND_TYPE=OpenGL``, which restricts wgpu to its OpenGL backend and
so simulates a machine with Mesa's OpenGL driver and no Vulkan.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from wgpu_cars.errors import NoAdapterError
from wgpu_cars.gpu import device

ROOT = Path(__file__).resolve().parents[2]
GL = {"device": "llvmpipe (LLVM 15.0.6, 256 bits)", "adapter_type": "CPU", "backend_type": "OpenGL"}
LVP = {"device": "llvmpipe (LLVM 15.0.6, 256 bits)", "adapter_type": "CPU", "backend_type": "Vulkan"}
DGPU = {"device": "NVIDIA H100", "adapter_type": "DiscreteGPU", "backend_type": "Vulkan"}


def test_only_full_backends_are_usable():
    assert device.usable(LVP) == (True, "")
    ok, why = device.usable(GL)
    assert not ok and "OpenGL" in why and "Vulkan" in why
    assert not device.usable({**GL, "backend_type": "D3D11"})[0]
    assert all(device.usable({**LVP, "backend_type": b})[0] for b in ("Vulkan", "Metal", "D3D12"))


def test_an_opengl_only_machine_is_refused_with_the_adapter_and_the_fix(monkeypatch):
    # this process opens only the full backends; the OpenGL adapter is what the probe of the others finds
    monkeypatch.setattr(device, "adapters", lambda: [])
    monkeypatch.setattr(device, "other_adapters", lambda: [GL])
    monkeypatch.delenv("WGPU_BACKEND_TYPE", raising=False)
    with pytest.raises(NoAdapterError) as exc:
        device._request_adapter()
    msg = str(exc.value)
    assert "\n" not in msg
    assert "llvmpipe (LLVM 15.0.6, 256 bits) (CPU, OpenGL)" in msg and "mesa-vulkan-drivers" in msg


def test_no_adapter_at_all_names_the_fix(monkeypatch):
    monkeypatch.setattr(device, "adapters", lambda: [])
    monkeypatch.setattr(device, "other_adapters", lambda: [])
    monkeypatch.delenv("WGPU_BACKEND_TYPE", raising=False)
    with pytest.raises(NoAdapterError, match="no GPU adapter found.*mesa-vulkan-drivers"):
        device._request_adapter()


def test_a_forced_downlevel_backend_says_to_unset_it(monkeypatch):
    monkeypatch.setattr(device, "adapters", lambda: [("gl", GL)])
    monkeypatch.setenv("WGPU_BACKEND_TYPE", "OpenGL")
    with pytest.raises(NoAdapterError, match="unset WGPU_BACKEND_TYPE=OpenGL"):
        device._request_adapter()


def test_a_real_gpu_is_preferred_to_lavapipe_and_opengl_is_never_chosen(monkeypatch):
    monkeypatch.setattr(device, "adapters", lambda: [("gl", GL), ("lvp", LVP), ("nv", DGPU)])
    assert device._request_adapter() == "nv"
    monkeypatch.setattr(device, "adapters", lambda: [("gl", GL), ("lvp", LVP)])
    assert device._request_adapter() == "lvp"


def _run(args, **env_extra):
    env = dict(os.environ, **env_extra)
    return subprocess.run([sys.executable, "-m", "wgpu_cars", *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("args", [["render", "-o", "{tmp}/x.png"], ["view", "--frames", "1"], ["bench", "--quick"],
                                  ["stress", "--cases", "1"], ["validate"]], ids=lambda a: a[0])
def test_every_command_gives_one_line_on_opengl(args, tmp_path):
    p = _run([a.format(tmp=tmp_path) for a in args], WGPU_BACKEND_TYPE="OpenGL")
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: no "), p.stderr
    assert "WGPU_BACKEND_TYPE" in lines[0] and "Traceback" not in p.stderr + p.stdout
    assert not list(tmp_path.iterdir())  # nothing written


def test_info_shows_the_backend_and_that_it_cannot_be_used():
    p = _run(["info"], WGPU_BACKEND_TYPE="OpenGL")
    assert p.returncode == 1, (p.stdout, p.stderr)
    assert "Traceback" not in p.stderr
    if "found:" in p.stdout:  # the machine has an OpenGL driver (Mesa here)
        assert "OpenGL" in p.stdout and "not usable" in p.stdout
    assert p.stderr.startswith("error: no ")


def test_the_python_api_raises_the_one_line_error():
    code = ("from wgpu_cars import Renderer\nfrom wgpu_cars.errors import NoAdapterError\n"
            "try:\n    Renderer((8, 8))\nexcept NoAdapterError as e:\n    print('refused', '\\n' in str(e))\n")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=dict(os.environ, WGPU_BACKEND_TYPE="OpenGL"),
                       capture_output=True, text=True, timeout=120)
    assert p.stdout.strip() == "refused False", (p.stdout, p.stderr)


def test_the_probe_lists_the_backends_this_process_does_not_open():
    # without a forced backend only Vulkan/Metal/D3D12 are opened here (0.3 s less at every start); the
    # OpenGL adapter, where the machine has one, is still named: by a subprocess that opens every backend
    others = device.other_adapters()
    assert all(i["backend_type"] not in device.FULL_BACKENDS for i in others)
    assert all(i["backend_type"] in device.FULL_BACKENDS for _, i in device.adapters())


def test_a_machine_with_only_opengl_is_told_what_it_has(tmp_path):
    # no Vulkan driver (the loader finds no ICD): the one line names the OpenGL adapter the probe found
    p = _run(["render", "-o", str(tmp_path / "x.png")], VK_ICD_FILENAMES=str(tmp_path / "none.json"))
    assert p.returncode == 2 and "Traceback" not in p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: no "), p.stderr
    probe = subprocess.run([sys.executable, "-c", device._PROBE], capture_output=True, text=True, timeout=60)
    if "OpenGL" in probe.stdout:  # Mesa's OpenGL, as here
        assert "OpenGL" in lines[0] and "mesa-vulkan-drivers" in lines[0]
