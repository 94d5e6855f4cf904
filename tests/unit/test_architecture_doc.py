"""docs/ARCHITECTURE.md is the design the code cites: every "ARCHITECTURE §n" in the tree names
a section that exists, and nothing cites a design document the repository does not hold."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "ARCHITECTURE.md"
SKIP = {".venv", "build", "runs", "data", ".git", "__pycache__", ".pytest_cache", ".hypothesis"}
TEXT = {".py", ".md", ".toml", ".usda", ".txt", ".json"}
CITATION = re.compile(r"ARCHITECTURE §(\d+)")


def _tree_texts() -> dict[Path, str]:
    texts = {}
    for path in ROOT.rglob("*"):
        parts = path.relative_to(ROOT).parts
        if path.is_file() and path.suffix in TEXT and not SKIP.intersection(parts) and "egg-info" not in parts[0]:
            texts[path] = path.read_text(encoding="utf-8", errors="replace")
    return texts


def sections(doc: str) -> set[int]:
    return {int(n) for n in re.findall(r"^## (\d+)\. ", doc, flags=re.MULTILINE)}


def citations(texts: dict[str, str]) -> set[tuple[str, int]]:
    return {(name, int(n)) for name, text in texts.items() for n in CITATION.findall(text)}


def unresolved(texts: dict[str, str], known: set[int]) -> list[tuple[str, int]]:
    return sorted((name, n) for name, n in citations(texts) if n not in known)


def test_every_citation_names_a_section_that_exists():
    known = sections(DOC.read_text(encoding="utf-8"))
    assert known == set(range(1, len(known) + 1))
    texts = {path.relative_to(ROOT).as_posix(): text for path, text in _tree_texts().items()}
    assert len({name for name, _ in citations(texts)}) >= 10  # the scan sees the code that cites it
    missing = unresolved(texts, known)
    assert not missing, f"citations of sections ARCHITECTURE.md does not have: {missing}"


def test_nothing_cites_a_design_document_outside_the_repository():
    stale = sorted(
        path.relative_to(ROOT).as_posix()
        for path, text in _tree_texts().items()
        if path.name != Path(__file__).name and re.search(r"DESIGN(\.md| §|'s)", text)
    )
    assert not stale, f"cite docs/ARCHITECTURE.md instead: {stale}"


def test_a_citation_of_a_missing_section_is_caught():
    known = sections("# title\n## 1. The house\n### 1.5 not a section\n## 2. Data model\n")
    assert known == {1, 2}
    texts = {"a.py": "see ARCHITECTURE §2 and ARCHITECTURE §3", "b.md": "ARCHITECTURE §1"}
    assert unresolved(texts, known) == [("a.py", 3)]
