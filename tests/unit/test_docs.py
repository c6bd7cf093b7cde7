"""The README and docs/ say only what the tree has: every relative link and anchor resolves, every repository path
quoted exists, every `wgpu-cars` command quoted takes the options it is quoted with (and every tool, module and
make target quoted takes its flags), and no path of the machine that made a figure is left in them."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from wgpu_cars.app.cli import build_parser

ROOT = Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)\s]+)\)")
CODE = re.compile(r"`([^`\n]+)`")
FENCE = re.compile(r"^```[a-z]*\n(.*?)^```", re.S | re.M)


def _slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    s = re.sub(r"[`*]", "", heading.strip().lower())
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def _anchors(page: Path) -> set:
    text = FENCE.sub("", page.read_text(encoding="utf-8"))
    return {_slug(m) for m in re.findall(r"^#{1,6} (.+)$", text, flags=re.M)}


def _rel(page: Path) -> str:
    return str(page.relative_to(ROOT))


def _code_spans(page: Path) -> list:
    text = page.read_text(encoding="utf-8")
    spans = CODE.findall(FENCE.sub("", text))
    for block in FENCE.findall(text):
        lines: list = []
        for line in block.splitlines():  # an indented line continues the command above it (a synopsis)
            if lines and line[:1].isspace() and lines[-1].startswith("wgpu-cars "):
                lines[-1] += " " + line.strip()
            else:
                lines.append(line)
        spans += lines
    return spans


def test_every_relative_link_and_anchor_resolves():
    bad = []
    for page in PAGES:
        for target in LINK.findall(FENCE.sub("", page.read_text(encoding="utf-8"))):
            if re.match(r"[a-z]+://", target):
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            if not dest.exists():
                bad.append(f"{_rel(page)}: {target}: no such file")
            elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                bad.append(f"{_rel(page)}: {target}: no heading with that anchor in {dest.name}")
    assert not bad, "\n".join(bad)


REPO_PATH = re.compile(r"^(?:wgpu_cars|tests|tools|shaders_wgsl|assets|docs|\.ci)/[\w./-]*$")
GENERATED = {"tests/_failures/"}  # written by a failing golden test, not in the tree


def test_every_quoted_repository_path_exists():
    bad = []
    for page in PAGES:
        for span in _code_spans(page):
            for token in re.split(r"[\s(),;:]+", span):
                token = token.rstrip(".")
                if REPO_PATH.match(token) and "*" not in token and token not in GENERATED and not (ROOT / token).exists():
                    bad.append(f"{_rel(page)}: {token}")
    assert not bad, "no such path in the tree:\n" + "\n".join(bad)


def _quoted_commands(prefix: str) -> list:
    """(page, the words after ``prefix``) for every code span or code-block line that starts with it."""
    out = []
    for page in PAGES:
        for span in _code_spans(page):
            span = span.split("#", 1)[0].strip()
            for part in span.split("&&"):
                part = part.strip()
                if part.startswith(prefix + " ") or part == prefix:
                    out.append((page, part[len(prefix):].split()))
    return out


def _options(words) -> list:
    return [re.split(r"[=\[\]|]", w.lstrip("["))[0] for w in words if w.lstrip("[").startswith("-")]


@pytest.fixture(scope="module")
def subcommands():
    parser = build_parser([], full=True)
    sub = next(a for a in parser._actions if a.dest == "command")
    return {name: {o for a in p._actions for o in a.option_strings} for name, p in sub.choices.items()}


def test_every_quoted_wgpu_cars_command_takes_its_options(subcommands):
    bad = []
    quoted = _quoted_commands("wgpu-cars")
    assert len(quoted) > 20  # the check found the commands (the README and usage, performance, accuracy, testing)
    for page, words in quoted:
        if not words or words[0].startswith("-"):
            continue
        name = words[0].strip("[]")
        names = name.split("|")  # "info | settings" style alternatives
        for n in names:
            if n not in subcommands:
                bad.append(f"{_rel(page)}: wgpu-cars {n}: no such command")
        for opt in _options(words[1:]):
            if not any(opt in subcommands.get(n, ()) for n in names):
                bad.append(f"{_rel(page)}: wgpu-cars {name} {opt}: no such option")
    assert not bad, "\n".join(bad)


def test_every_quoted_script_module_and_make_target_exists_with_its_flags():
    bad = []
    scripts = []
    for page in PAGES:
        for span in _code_spans(page):
            span = span.split("#", 1)[0]
            for m in re.finditer(r"((?:tools|tests/fuzz)/[\w/]+\.py)((?:\s+[^\s`]+)*)", span):
                scripts.append((page, ROOT / m.group(1), m.group(2).split()))
            for m in re.finditer(r"python -m (wgpu_cars[\w.]*)((?:\s+[^\s`]+)*)", span):
                mod = ROOT / (m.group(1).replace(".", "/") + ".py")
                scripts.append((page, mod, m.group(2).split()))
            for m in re.finditer(r"(?:^|\s)make ([a-z]+)", span):
                if not re.search(rf"^{m.group(1)}:", (ROOT / "Makefile").read_text(), flags=re.M):
                    bad.append(f"{_rel(page)}: make {m.group(1)}: no such target")
    assert len(scripts) > 5
    for page, path, words in scripts:
        if not path.is_file():
            bad.append(f"{_rel(page)}: {path.relative_to(ROOT)}: no such file")
            continue
        source = path.read_text(encoding="utf-8")
        for opt in _options(words):
            if f'"{opt}"' not in source:
                bad.append(f"{_rel(page)}: {path.relative_to(ROOT)} {opt}: the script has no such option")
    assert not bad, "\n".join(bad)


MACHINE_PATH = re.compile(r"(?<![\w.$~-])/(?:work|tmp|root|home)/")


def test_no_path_of_the_machine_that_made_a_figure():
    files = [ROOT / "README.md", *(p for p in (ROOT / "docs").rglob("*") if p.is_file() and p.suffix in (".md", ".txt", ".log", ".json"))]
    bad = [f"{_rel(f)}:{i}: {line.strip()[:120]}" for f in files
           for i, line in enumerate(f.read_text(encoding="utf-8", errors="replace").splitlines(), 1) if MACHINE_PATH.search(line)]
    assert not bad, "\n".join(bad)
