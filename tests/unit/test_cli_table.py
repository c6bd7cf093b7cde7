"""The command table (wgpu_cars/app/cli.py): every command is one row and a module, imported only when it runs.

``wgpu-cars version`` is the recipe's example (docs/architecture.md, "Add a command"): a row, a function that adds
its arguments, a function that runs it, and this test.
"""

from __future__ import annotations

import importlib
import json
import subprocess
import sys

import pytest

from wgpu_cars.app import cli
from wgpu_cars.frame import views
from wgpu_cars.renderer import debug_view_names


def test_version_is_a_row_of_the_table_and_prints_what_a_bug_report_needs(capsys):
    assert [c.name for c in cli.COMMANDS].count("version") == 1
    assert cli.main(["version"]) == 0
    out = capsys.readouterr().out
    import wgpu  # noqa: PLC0415  (the test compares with what is installed)

    import wgpu_cars  # noqa: PLC0415

    assert f"wgpu-cars {wgpu_cars.__version__}" in out and f"wgpu-py {wgpu.__version__}" in out
    assert f"python {sys.version.split()[0]}" in out
    assert cli.main(["version", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["wgpu_cars"] == wgpu_cars.__version__ and info["wgpu_py"] == wgpu.__version__


@pytest.mark.parametrize("command", [c.name for c in cli.COMMANDS])
def test_every_row_names_a_function_that_adds_its_arguments(command):
    row = next(c for c in cli.COMMANDS if c.name == command)
    module, func = row.arguments.split(":")
    assert callable(getattr(importlib.import_module(module), func))
    p = cli.build_parser([command])
    args = p.parse_args([command] + (["-o", "x"] if command == "batch" else []))
    assert callable(args.func) and args.needs_gpu == row.needs_gpu


def test_the_command_line_module_imports_no_quality_tool_and_help_loads_neither_numpy_nor_wgpu():
    code = ("import sys, wgpu_cars.app.cli as c; c.build_parser(['--help'])\n"
            "print(sorted(m for m in sys.modules if m.startswith('wgpu_cars.qa') or m in ('numpy', 'wgpu')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    # a command's own module and what it needs, not the quality tools
    code = ("import sys, wgpu_cars.app.cli as c; c.build_parser(['render'])\n"
            "print(sorted(m for m in sys.modules if m.startswith('wgpu_cars.qa')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_render_help_lists_the_default_settings_debug_views_without_the_renderer():
    # `render --help` names the debug views from frame/views.py's defaults: they must be the renderer's for the defaults
    assert views.names() == debug_view_names()


def test_render_help_imports_no_gpu_code():
    code = ("import sys; from wgpu_cars.app import cli\n"
            "try:\n    cli.main(['render', '--help'])\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in sys.modules if m.startswith('wgpu') and not m.startswith('wgpu_cars')"
            " or m in ('wgpu_cars.renderer', 'wgpu_cars.gpu.device')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]", out
