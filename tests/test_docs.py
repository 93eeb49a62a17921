"""The repository's references to its design: inside the repository, to sections that exist."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Where the project's text lives: sources, scenarios, tests, docs, benchmarks, the build.
TEXT_FILES = [
    p
    for pattern in ("src/**/*.py", "src/**/*.toml", "src/**/*.dbc", "tests/**/*.py",
                    "docs/*.md", "benchmarks/*.py", "build_backend/*.py", "*.md", "*.py",
                    "pyproject.toml")
    for p in ROOT.glob(pattern)
    if ".venv" not in p.parts
]
_CITE = re.compile(r"docs/design\.md (?:§|section )(\d+(?:\.\d+)?)")


def _sections() -> set[str]:
    text = (ROOT / "docs" / "design.md").read_text(encoding="utf-8")
    return set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)\.? ", text, flags=re.MULTILINE))


def test_design_sections_are_numbered() -> None:
    found = _sections()
    assert {"2", "3", "5", "6.2", "7.1", "7.5", "11", "12"} <= found


def test_every_cited_section_exists() -> None:
    sections = _sections()
    missing = []
    for p in TEXT_FILES:
        for m in _CITE.finditer(p.read_text(encoding="utf-8", errors="replace")):
            if m.group(1) not in sections:
                missing.append(f"{p.relative_to(ROOT)}: §{m.group(1)}")
    assert not missing, missing


def test_nothing_cites_a_path_outside_the_repository() -> None:
    bad = re.compile(r"DESIGN\.md|\.\./shared|STYLE\.md")
    this = Path(__file__).resolve()
    hits = [
        f"{p.relative_to(ROOT)}:{i}"
        for p in TEXT_FILES if p.resolve() != this
        for i, line in enumerate(p.read_text(encoding="utf-8", errors="replace").splitlines(), 1)
        if bad.search(line)
    ]
    assert not hits, hits
