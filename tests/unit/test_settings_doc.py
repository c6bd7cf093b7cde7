"""docs/settings.md is generated from the code (tools/gen_settings_doc.py): the committed page must be what the
script writes from today's settings, and hold every key `wgpu-cars settings` prints."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

from wgpu_cars.app.cli import main

ROOT = Path(__file__).resolve().parents[2]


def _generator():
    spec = importlib.util.spec_from_file_location("gen_settings_doc", ROOT / "tools" / "gen_settings_doc.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_docs_settings_md_is_what_the_code_generates():
    committed = (ROOT / "docs" / "settings.md").read_text(encoding="utf-8")
    generated = _generator().render()
    assert committed == generated, (
        "docs/settings.md does not match the settings in wgpu_cars/settings.py: run "
        ".venv/bin/python tools/gen_settings_doc.py and commit docs/settings.md")


def test_every_key_the_settings_command_prints_has_its_row(capsys):
    assert main(["settings"]) == 0  # `wgpu-cars settings`, in this process
    out = capsys.readouterr().out
    printed = [line.split(" = ", 1)[0].strip() for line in out.splitlines() if " = " in line]
    page = (ROOT / "docs" / "settings.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `([a-z_.]+)` \| (?:bool|int|float|str) \|", page, flags=re.M)
    assert printed and rows == printed


def test_a_changed_default_makes_the_page_stale(monkeypatch):
    gen = _generator()
    spec = gen.RenderSettings.spec()
    typ, default, meta = spec["ssao.samples"]
    changed = {**spec, "ssao.samples": (typ, default + 1, meta)}
    monkeypatch.setattr(gen.RenderSettings, "spec", classmethod(lambda cls: changed))
    assert gen.render() != (ROOT / "docs" / "settings.md").read_text(encoding="utf-8")
