"""docs/paper.md is the project's own account of the paper: every equation, table and figure the project
cites is in it, every "docs/<file>.md, <Section>" citation names a section that exists, and nothing points at
notes outside the project."""

from __future__ import annotations

import os
import re
from pathlib import Path

from tests.support.paths import ROOT

PAPER = ROOT / "docs" / "paper.md"
CODE = ("firmware_sim", "uvsitl", "gcs_tools")
NOT_PROJECT = {".git", ".venv", "__pycache__", ".pytest_cache", ".hypothesis", "build", "out",
               ".baseline"}  # bench/.baseline: git-ignored checkouts of older commits (bench.baseline)
# spelled in pieces so that this file does not mention them itself
OUTSIDE = ("REFERENCE" ".md", "shared" "/seed", "/work" "/shared")  # the notes the project's own account replaces
SHARED_BINARY = ".." "/shared/ardupilot/ardusub"  # the real ArduSub SITL, the one outside file the Makefile names
CITED = {kind: re.compile(rf"\b{kind}s?\.?\s+(\d+(?:\s*(?:-|,|/|and)\s*\d+)*)")
         for kind in ("Eq", "Table", "Fig")}
SECTION_CITE = re.compile(r"\b(docs/\w+\.md),\s+([A-Z][A-Za-z0-9 ]*[A-Za-z0-9])")


def project_files(suffixes: tuple[str, ...] = ()) -> list[Path]:
    """The project's files (suffixes: only those), without git's, the venv's and generated ones."""
    out = []
    for folder, dirs, files in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d not in NOT_PROJECT and not d.endswith(".egg-info")]
        out += [Path(folder, f) for f in files if not suffixes or Path(f).suffix in suffixes]
    return out


def numbers(group: str) -> set[int]:
    """1, 2 and 5 of "1, 2 and 5"; 38 to 47 of "38-47"."""
    tokens = re.findall(r"\d+|-", group)
    found: set[int] = set()
    for i, token in enumerate(tokens):
        if token == "-":
            found.update(range(int(tokens[i - 1]), int(tokens[i + 1]) + 1))
        else:
            found.add(int(token))
    return found


def cited(kind: str, text: str) -> set[int]:
    return {n for group in CITED[kind].findall(text) for n in numbers(group)}


def test_the_numbering_of_citations_is_read_as_written():
    text = "Eq. 7 / 37, Eqs. 38-40, Eqs. 44 and 46, Eqs. 48, 50; Tables 1-2; Fig. 4-5; a Figure 9"
    assert cited("Eq", text) == {7, 37, 38, 39, 40, 44, 46, 48, 50}
    assert cited("Table", text) == {1, 2}
    assert cited("Fig", text) == {4, 5}


def written_out() -> set[int]:
    """The equations docs/paper.md writes out: indented lines ending in their number, "    A z'' ... = U   (7)"."""
    return {int(n) for n in re.findall(r"^ {4}.*\((\d+)\)$", PAPER.read_text(encoding="utf-8"), re.M)}


def test_every_equation_the_code_cites_is_written_out_in_docs_paper_md():
    code = "\n".join(p.read_text(encoding="utf-8") for d in CODE for p in (ROOT / d).rglob("*.py"))
    assert {7, 37, 44, 46, 51} <= cited("Eq", code)  # the parser does find the code's citations
    assert cited("Eq", code) <= written_out(), sorted(cited("Eq", code) - written_out())


def test_every_equation_table_and_figure_cited_anywhere_is_in_docs_paper_md():
    text = PAPER.read_text(encoding="utf-8")
    for path in project_files((".py", ".md")):
        if path != PAPER:
            other = path.read_text(encoding="utf-8")
            assert cited("Eq", other) <= written_out(), (path, sorted(cited("Eq", other) - written_out()))
            for kind in ("Table", "Fig"):
                assert cited(kind, other) <= cited(kind, text), (path, kind)


def test_every_section_cited_as_docs_file_comma_section_exists():
    citations = [(path, m) for path in project_files((".py", ".md"))
                 for m in SECTION_CITE.finditer(path.read_text(encoding="utf-8"))]
    assert {m.group(1) for _, m in citations} >= {"docs/paper.md", "docs/sitl.md"}
    for path, m in citations:
        headings = re.findall(r"^#+ (.+)$", (ROOT / m.group(1)).read_text(encoding="utf-8"), re.M)
        assert m.group(2) in headings, f"{path.relative_to(ROOT)} cites {m.group(1)}, {m.group(2)!r}: {headings}"


def test_no_file_points_at_notes_outside_the_project():
    for path in project_files():
        data = path.read_bytes()
        for outside in OUTSIDE:
            assert outside.encode() not in data, f"{path.relative_to(ROOT)} mentions {outside}"
        assert data.count(b".." b"/shared") == data.count(SHARED_BINARY.encode()), \
            f"{path.relative_to(ROOT)} names another outside file than the ArduSub binary"
