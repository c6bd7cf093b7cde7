"""tools/mutate.py's mutant list stays true to the code: every original text occurs exactly once in its file.

A refactor that moves or rewrites a mutated line fails here (cheaply, in ``make test``), so the list is updated
with the code instead of rotting silently until someone runs ``make mutate``.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def load_tool():
    spec = importlib.util.spec_from_file_location("wgpu_cars_mutate_tool", ROOT / "tools" / "mutate.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look the module up by name
    spec.loader.exec_module(mod)
    return mod


def test_every_original_occurs_exactly_once_and_every_selection_exists():
    tool = load_tool()
    assert len(tool.MUTANTS) >= 24
    tool.check(tool.MUTANTS)  # raises ListError naming the mutant otherwise
    for m in tool.MUTANTS:
        assert (ROOT / m.file).read_text().count(m.original) == 1, m.name
        assert m.bug and m.tests and m.files(), m.name

