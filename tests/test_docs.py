"""The algorithm notes live in the repository, and every reference to them names a section
that exists; no source file points outside the repository."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCES = [
    p
    for d in ("src", "tests", "benchmarks")
    for p in (ROOT / d).rglob("*")
    if p.suffix in (".py", ".yaml", ".md", ".html") and p.name != "test_docs.py"
]


def _sections() -> set[str]:
    text = (ROOT / "docs" / "algorithms.md").read_text(encoding="utf-8")
    return set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)\b", text, re.M))


def test_every_reference_names_an_existing_section():
    sections = _sections()
    assert {"1.5", "2.4", "3.2", "4.3", "5", "6.1", "7"} <= sections
    refs = []
    for p in [*SOURCES, ROOT / "README.md"]:
        for m in re.finditer(r"algorithms\.md`{0,2} §(\d+(?:\.\d+)?)", p.read_text("utf-8")):
            refs.append((p.relative_to(ROOT), m.group(1)))
    assert len(refs) > 20
    missing = [(str(p), s) for p, s in refs if s not in sections]
    assert missing == []


def test_no_reference_leaves_the_repository():
    bad = []
    for p in [*SOURCES, ROOT / "README.md"]:
        text = p.read_text("utf-8")
        for pattern in (r"shared/spec", r"\.\./shared", r"/work/", r"(?<![\w/])algorithms\.md"):
            bad += [(str(p.relative_to(ROOT)), pattern) for _ in re.finditer(pattern, text)]
    assert bad == []
