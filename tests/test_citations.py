"""Code and docs cite primary sources, never files outside the repository.

A reader of vibelab has only the repository: a docstring or comment that cites a notes
file that is not in it ("domain-facts 3.2"), a design file that is not in it
("DESIGN.md section 5") or a tracker issue ("issue #9") tells that reader nothing. Cite
the thesis (Cloutier 2014, equation/table/section), the catalogue and page, the paper,
the datasheet or the standard instead, or a section of README.md / docs/*.md.
"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Citations of things outside the repository.
FORBIDDEN = re.compile(r"domain[- ]facts|DESIGN\.md|issue #?[0-9]", re.IGNORECASE)



def scanned_files(root: Path = ROOT) -> list[Path]:
    """Every ``.py`` under ``vibelab/``, ``tests/`` and ``benchmarks/``, the README, the
    notebooks and ``docs/*.md`` (this file excepted: it holds the patterns and examples)."""
    files = [p for pattern in ("vibelab/**/*.py", "tests/**/*.py", "benchmarks/**/*.py",
                               "README.md", "notebooks/*.ipynb", "docs/*.md")
             for p in sorted(root.glob(pattern))]
    return [p for p in files if p.resolve() != Path(__file__).resolve()]


def offending_lines(files, root: Path = ROOT) -> list[str]:
    """``file:line: text`` for each line citing something outside the repository."""
    found = []
    for path in files:
        rel = path.relative_to(root).as_posix()
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if FORBIDDEN.search(line):
                found.append(f"{rel}:{n}: {line.strip()}")
    return found


def test_the_scan_covers_the_package_and_the_docs():
    files = {p.relative_to(ROOT).as_posix() for p in scanned_files()}
    assert "vibelab/__init__.py" in files
    assert "vibelab/mechanics/stepper.py" in files  # subpackages are included
    assert "docs/architecture.md" in files
    assert "tests/test_spectral.py" in files and "benchmarks/bench_io.py" in files
    assert "tests/test_citations.py" not in files
    assert "README.md" in files and "notebooks/01_tour.ipynb" in files


@pytest.mark.parametrize("line", [
    "    ``omega = sqrt(k/J)`` (domain-facts 3.2).",
    "# see Domain Facts section 4",
    "The formats are the contracts of DESIGN.md section 5.",
    "# fixed in issue #9",
    "as asked in issue 12",
])
def test_the_scan_finds_each_pattern(tmp_path, line):
    (tmp_path / "vibelab").mkdir()
    bad = tmp_path / "vibelab" / "x.py"
    bad.write_text(f'"""Module."""\n{line}\n', encoding="utf-8")
    assert offending_lines([bad], root=tmp_path) == [f"vibelab/x.py:2: {line.strip()}"]


def test_primary_citations_pass_the_scan(tmp_path):
    good = tmp_path / "ok.md"
    good.write_text("THK General Catalog, eq. (7); Cloutier 2014, eq. 3.1; AVR446 app. 5.1;\n"
                    "the README's *File contracts*; issue of the journal, 1992.\n",
                    encoding="utf-8")
    assert offending_lines([good], root=tmp_path) == []


def test_no_citation_of_files_outside_the_repository():
    found = offending_lines(scanned_files())
    assert not found, (
        "cite the primary source (thesis equation/table/section, catalogue and page, paper,"
        " datasheet, standard) or a README/docs section instead of:\n" + "\n".join(found))
