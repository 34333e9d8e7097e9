"""The project speaks of itself: no numbered issues, work periods or before/after history in what users read.

The README, the documentation, every module (docstrings and comments), the tests, the benchmarks, the
notebooks' cells and the instructor and data guides name the decision instead ("the one-robot wrap
geometry", "fault handling"); history belongs to CHANGELOG.md, which is not searched.
"""

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PATTERNS = {
    "a numbered issue": re.compile(r"\bissues?\s*#?\d+", re.I),
    "a work period": re.compile(
        r"\b(this|last|previous|earlier|next|first|second|third|that|same)\s+session\b|\bsession\s+\d+", re.I
    ),
    "a before/after comparison": re.compile(
        r"\b(an|the)\s+earlier\s+(version|circle|wrap|code|record|run|tree|model|geometry|measurement)s?\b"
        r"|\bbefore\s+(this|these|that)\s+(change|session|speed-?up)s?\b|\bgrown\s+before\s+it\b|\bbefore\s+issue\b",
        re.I,
    ),
}
FOLDERS = {"docs": "*.md", "tailkit": "*.py", "tests": "*.py", "benchmarks": "*.py", "notebooks": "*.ipynb"}
SKIP = {Path(__file__).resolve()}


def _files() -> list[Path]:
    files = [ROOT / "README.md", ROOT / "data" / "README.md", ROOT / "notebooks" / "exercises" / "README.md"]
    for folder, pattern in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob(pattern)):
            built = {"_build", "_generated", "api", ".ipynb_checkpoints"} & set(path.relative_to(ROOT).parts)
            # docs/notebooks holds the build's copies of notebooks/.
            if not built and path.resolve() not in SKIP and path.parent != ROOT / "docs" / "notebooks":
                files.append(path)
    return [f for f in files if f.exists()]


def _text(path: Path) -> str:
    if path.suffix == ".ipynb":
        cells = json.loads(path.read_text())["cells"]
        return "\n".join("".join(c["source"]) for c in cells)
    return path.read_text()


def test_the_search_covers_every_kind_of_file():
    kinds = {f.suffix for f in _files()}
    assert {".md", ".py", ".ipynb"} <= kinds
    assert any(f.parent.name == "exercises" or "exercises" in f.parts for f in _files())


@pytest.mark.parametrize("path", _files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_history_in(path):
    # Lines are joined (comment markers dropped), so a phrase broken over two lines is found too.
    lines = [re.sub(r"^\s*#:?\s?", "", line) for line in _text(path).splitlines()]
    starts = [0]
    for line in lines:
        starts.append(starts[-1] + len(line) + 1)
    flat = " ".join(lines)
    hits = []
    for what, pattern in PATTERNS.items():
        for m in pattern.finditer(flat):
            n = next(i for i, start in enumerate(starts) if start > m.start())
            hits.append(f"line {n}: {what}: {m.group(0)!r} in {lines[n - 1].strip()[:100]!r}")
    assert not hits, "\n".join(hits)


@pytest.mark.parametrize(
    "text", ["issue 9", "(issue 11)", "Issue 10's targets", "this session's changes", "last session", "session 17"]
)
def test_the_patterns_catch_what_they_name(text):
    assert any(p.search(text) for p in PATTERNS.values())


@pytest.mark.parametrize("text", ["a lab session is one assignment", 'scope="session"', "sessionContext", "tissue 9"])
def test_the_patterns_leave_ordinary_words(text):
    assert not any(p.search(text) for p in PATTERNS.values())
