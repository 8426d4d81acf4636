"""Every cited source is inside the repository or public: no file cites the team's notes or
a machine path, and every ``docs/...md`` page a file cites exists and is in the site's nav."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: What the package, its docs, scripts and tests may not cite: the team's notes (not shipped)
#: and paths of one machine. Spelled in pieces so that this file does not match itself.
FORBIDDEN = re.compile("|".join((
    r"\bREFERENCE" + r"\.md", r"\bDESIGN" + r"\.md", r"\bSTYLE" + r"\.md",
    r"/wo" + r"rk/", r"\.\./sha" + r"red", r"\bsha" + r"red/papers", r"\bpapers/READ" + r"ME",
)))
TREES = ("phri_envs", "docs", "baselines", "policies", "tests")
SUFFIXES = {".py", ".md", ".xml", ".yml", ".toml", ".json", ".txt"}


def _files() -> list[Path]:
    files = [ROOT / "README.md", ROOT / "mkdocs.yml", ROOT / "pyproject.toml"]
    for tree in TREES:
        files += [p for p in (ROOT / tree).rglob("*") if p.suffix in SUFFIXES and p.is_file()
                  and "__pycache__" not in p.parts]
    return sorted(files)


def test_no_file_cites_a_source_outside_the_repository() -> None:
    wrong = []
    for path in _files():
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if FORBIDDEN.search(line):
                wrong.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()[:100]}")
    assert not wrong, "\n".join(wrong)


def test_the_check_finds_a_citation_of_the_notes() -> None:
    assert FORBIDDEN.search("values from " + "REFERENCE" + ".md")
    assert FORBIDDEN.search("see " + "/wo" + "rk/sha" + "red/papers")
    assert not FORBIDDEN.search("values from docs/sources/iso_ts15066.md")


@pytest.mark.parametrize("page", sorted({
    m for path in _files() for m in re.findall(r"docs/\w[\w/.-]*?\.md", path.read_text(
        errors="replace"))}))
def test_every_cited_docs_page_exists_and_is_in_the_nav(page: str) -> None:
    assert (ROOT / page).is_file(), page
    nav = (ROOT / "mkdocs.yml").read_text()
    assert page.removeprefix("docs/") in nav, f"{page} is not in mkdocs.yml's nav"
