"""The graded lab exercises (notebooks/exercises, nbgrader format).

nbval runs the instructor versions (notebooks/exercises/source) with the other notebooks. Here nbgrader
itself, offline in a temporary course folder, generates the student versions and autogrades both the
instructor versions (full points) and the unmodified student versions (zero points, the grader intact); the
points are read from nbgrader's gradebook database. The notebooks run in the fast test mode (conftest.py).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import nbformat
import pytest

if not os.environ.get("CI"):  # CI installs the test extra: there a missing nbgrader fails instead of skipping
    pytest.importorskip("nbgrader", reason="nbgrader is in tailkit's test extra")
from nbgrader import api as nbgrader_api  # noqa: E402
from nbgrader.nbgraderformat import MetadataValidator  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
COURSE = ROOT / "notebooks" / "exercises"
SOURCE = COURSE / "source"
INSTRUCTOR, STUDENT, MISTAKE = "instructor", "student", "one_mistake"
# One student's single mistake: the function every notebook's later tasks call raises. The graded cells of the
# functions that call it substitute tailkit's reference (tailkit.testing.references), so only the cells listed
# here lose points: the function's own, and ex3's U1 model, which its solution computes with fit_primitive
# outside any graded cell (there is no function to grade on its own).
MISTAKES = {
    "lab1/ex1_free_body": ("capstan_split", {"ex1-test_capstan_split"}),
    "lab1/ex2_u0_and_frames": ("u0_change", {"ex2-test_u0_change"}),
    "lab2/ex3_fit_gaussian": ("circular_mean", {"ex3-test_circular_mean", "ex3-test_u1_model"}),
    "lab2/ex4_dubins_word": ("outer_word_segments", {"ex4-test_outer_word_segments"}),
    "lab3/ex5_search_phase": ("path_sum", {"ex5-test_path_sum"}),
    "lab3/ex6_adjustable_closed_loop": ("aim_phi", {"ex6-test_aim_phi"}),
}
# nbgrader stores a grade cell's checksum before it removes the hidden tests, so autograding any student copy
# reports one changed checksum a grade cell with hidden tests, and puts the hidden tests back
# (jupyter/nbgrader#1961, open). Those are the only warnings expected.
CHECKSUM_WARNING = re.compile(r"^\[AutogradeApp \| WARNING\] Attribute 'checksum' for cell (\S+) has changed", re.M)

SOLUTION = re.compile(r"### BEGIN SOLUTION\n(.*?)### END SOLUTION", re.S)
HIDDEN = re.compile(r"### BEGIN HIDDEN TESTS\n(.*?)### END HIDDEN TESTS", re.S)
STUB = "raise NotImplementedError()"


def _notebooks(folder: Path) -> dict[str, nbformat.NotebookNode]:
    """Notebooks under folder/<lab>/, keyed 'lab/name'."""
    return {f"{p.parent.name}/{p.stem}": nbformat.read(p, as_version=4) for p in sorted(folder.glob("*/*.ipynb"))}


def _nbgrader(cell: nbformat.NotebookNode) -> dict:
    return cell.metadata.get("nbgrader", {})


def _blocks(pattern: re.Pattern, nb: nbformat.NotebookNode) -> list[str]:
    return [m for cell in nb.cells for m in pattern.findall(cell.source + "\n")]


def _secret_blocks(nb: nbformat.NotebookNode) -> list[set[str]]:
    """For each solution and hidden-test block, its lines that the student's version must not hold.

    Those are the block's lines that appear nowhere else in the instructor's version, less short lines
    ("else:", "return x") and imports, which any notebook may hold.
    """
    shown = set()
    for cell in nb.cells:
        shown |= {line.strip() for line in HIDDEN.sub("", SOLUTION.sub("", cell.source + "\n")).splitlines()}
    return [
        {line for line in (x.strip() for x in block.splitlines()) if len(line) >= 25 and line not in shown}
        - {line for line in (x.strip() for x in block.splitlines()) if line.startswith(("import ", "from ", "#"))}
        for block in _blocks(SOLUTION, nb) + _blocks(HIDDEN, nb)
    ]


def _marked_lines(nb: nbformat.NotebookNode) -> set[str]:
    return set().union(*_secret_blocks(nb))


INSTRUCTOR_NBS = _notebooks(SOURCE)
LABS = sorted({key.split("/")[0] for key in INSTRUCTOR_NBS})


@dataclass(frozen=True)
class Course:
    """A graded copy of the course: the generated student versions and the gradebook's scores."""

    release: dict[str, nbformat.NotebookNode]
    autograded: dict[str, dict[str, nbformat.NotebookNode]]  # student -> 'lab/name' -> notebook
    scores: dict[str, dict[str, tuple[float, float]]]  # student -> 'lab/name' -> (score, max_score)
    cell_scores: dict[str, dict[str, float]]  # student -> grade_id -> score
    warnings: str  # autograde's log


def _with_mistake(nb: nbformat.NotebookNode, function: str) -> nbformat.NotebookNode:
    """The notebook with ``function``'s solution replaced by a raise (a wrong answer that no check passes)."""
    nb = nbformat.from_dict(nb)
    cell = next(c for c in nb.cells if _nbgrader(c).get("solution") and f"def {function}(" in c.source)
    cell.source = cell.source.replace(
        "    ### BEGIN SOLUTION\n", '    ### BEGIN SOLUTION\n    raise ArithmeticError("a mistake")\n', 1
    )
    assert "a mistake" in cell.source, function
    return nb


def _run_nbgrader(course: Path, *args: str) -> str:
    env = dict(os.environ)
    # nbgrader's database migration runs the `alembic` script of this environment.
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env["JUPYTER_RUNTIME_DIR"] = str(course / ".runtime")  # kernel connection files stay in the course copy
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH", "")) if p)
    proc = subprocess.run(
        [sys.executable, "-m", "nbgrader", *args, "--force"],
        cwd=course,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    # nbgrader's own log lines, "[AutogradeApp | ERROR] ...". Not any "ERROR": a kernel that nbgrader shuts
    # down can print ipykernel's harmless shutdown race (a tornado "Uncaught exception in ZMQStream
    # callback", ZMQError ENOTSOCK, cf. ipython/ipykernel#1518) to the same stream.
    errors = re.findall(r"^\[\w+ \| (?:ERROR|CRITICAL)\].*$", proc.stderr, re.MULTILINE)
    assert proc.returncode == 0 and not errors, f"nbgrader {' '.join(args)} failed:\n{proc.stderr}"
    return proc.stderr


@pytest.fixture(scope="module")
def course() -> Iterator[Course]:
    with tempfile.TemporaryDirectory(prefix="tailkit-exercises-") as tmp:
        root = Path(tmp)
        shutil.copy(COURSE / "nbgrader_config.py", root)
        shutil.copytree(SOURCE, root / "source")
        _run_nbgrader(root, "generate_assignment", "*")
        for lab in LABS:
            shutil.copytree(root / "source" / lab, root / "submitted" / INSTRUCTOR / lab)
            shutil.copytree(root / "release" / lab, root / "submitted" / STUDENT / lab)
        for key, (function, _) in MISTAKES.items():
            path = root / "submitted" / MISTAKE / f"{key}.ipynb"
            path.parent.mkdir(parents=True, exist_ok=True)
            nbformat.write(_with_mistake(INSTRUCTOR_NBS[key], function), path)
        log = _run_nbgrader(root, "autograde", "*")
        scores: dict[str, dict[str, tuple[float, float]]] = {}
        cell_scores: dict[str, dict[str, float]] = {}
        students = (INSTRUCTOR, STUDENT, MISTAKE)
        with nbgrader_api.Gradebook(f"sqlite:///{root / 'gradebook.db'}") as gb:
            for student in students:
                notebooks = [nb for lab in LABS for nb in gb.find_submission(lab, student).notebooks]
                scores[student] = {f"{nb.assignment.name}/{nb.name}": (nb.score, nb.max_score) for nb in notebooks}
                cell_scores[student] = {g.name: g.score for nb in notebooks for g in nb.grades}
        yield Course(
            release=_notebooks(root / "release"),
            autograded={s: _notebooks(root / "autograded" / s) for s in students},
            scores=scores,
            cell_scores=cell_scores,
            warnings=log,
        )


@pytest.mark.slow
def test_exercise_set() -> None:
    assert 5 <= len(INSTRUCTOR_NBS) <= 6 and len(LABS) >= 3
    # Committed as nbstripout leaves them, like the series (tests/test_repo.py).
    tool = Path(sys.executable).with_name("nbstripout")
    paths = [str(SOURCE / f"{key}.ipynb") for key in INSTRUCTOR_NBS]
    out = subprocess.run([str(tool) if tool.exists() else "nbstripout", "--verify", *paths], capture_output=True)
    assert out.returncode == 0, out.stdout.decode() + out.stderr.decode()


@pytest.mark.parametrize("key", sorted(INSTRUCTOR_NBS))
def test_instructor_version_format(key: str) -> None:
    nb = INSTRUCTOR_NBS[key]
    MetadataValidator().validate_nb(nb)  # nbgrader's own schema check (raises on bad metadata)
    assert nb.metadata.kernelspec.name == "python3"
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(not c.outputs and c.execution_count is None for c in code), "commit the notebooks without outputs"
    assert max(len(c.source.splitlines()) for c in code) <= 40, "a cell is at most a screenful"
    tasks = [c for c in nb.cells if _nbgrader(c).get("solution")]
    tests = [c for c in nb.cells if _nbgrader(c).get("grade")]
    assert tasks and tests
    for c in nb.cells:
        meta = _nbgrader(c)
        assert meta.get("schema_version") == 3, c.source[:60]
        assert meta["locked"] != meta["solution"], "every cell is either the student's or locked"
    for c in tasks:
        assert len(SOLUTION.findall(c.source + "\n")) == 1, c.source[:60]
    for c in tests:
        assert c.metadata.nbgrader["points"] > 0 and c.metadata.nbgrader["locked"]
        # Visible checks first, then hidden ones that compare with tailkit on random inputs and edge cases.
        visible, _, _ = c.source.partition("### BEGIN HIDDEN TESTS")
        hidden = HIDDEN.findall(c.source + "\n")
        assert "assert" in visible and len(hidden) == 1 and "assert" in hidden[0], c.metadata.nbgrader["grade_id"]


def test_grade_ids_unique() -> None:
    ids = [_nbgrader(c)["grade_id"] for nb in INSTRUCTOR_NBS.values() for c in nb.cells]
    assert len(ids) == len(set(ids))


def test_student_versions(course: Course) -> None:
    assert sorted(course.release) == sorted(INSTRUCTOR_NBS)
    for key, nb in course.release.items():
        text = "\n".join(c.source for c in nb.cells)
        assert "### BEGIN" not in text and "### END" not in text, key
        assert not (_marked_lines(INSTRUCTOR_NBS[key]) & {line.strip() for line in text.splitlines()}), key
        tasks = [c for c in nb.cells if _nbgrader(c).get("solution")]
        assert tasks and all(STUB in c.source for c in tasks), key


def test_instructor_versions_get_full_points(course: Course) -> None:
    scores = course.scores[INSTRUCTOR]
    assert sorted(scores) == sorted(INSTRUCTOR_NBS)
    expected = {
        key: sum(_nbgrader(c).get("points", 0) for c in nb.cells if _nbgrader(c).get("grade"))
        for key, nb in INSTRUCTOR_NBS.items()
    }
    assert {k: v[1] for k, v in scores.items()} == expected
    assert all(score == top for score, top in scores.values()), scores
    # And the instructor versions ran clean under the grader: no cell raised.
    for key, nb in course.autograded[INSTRUCTOR].items():
        errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
        assert not errors, f"{key}: {errors[0].ename}: {errors[0].evalue}"


def test_unmodified_student_versions_get_zero_points(course: Course) -> None:
    scores = course.scores[STUDENT]
    assert sorted(scores) == sorted(INSTRUCTOR_NBS)
    assert all(score == 0 and top > 0 for score, top in scores.values()), scores
    for key, nb in course.autograded[STUDENT].items():
        # The hidden tests were put back for grading, and every task failed on the stub.
        assert any("### BEGIN HIDDEN TESTS" in c.source for c in nb.cells), key
        errors = {o.ename for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"}
        assert "NotImplementedError" in errors, key


def _committed_notebooks() -> list[Path]:
    """Tracked notebooks of the repository (all notebooks outside hidden folders if it is not a git checkout)."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z", "*.ipynb"], cwd=ROOT, capture_output=True, check=True, timeout=60
        )
        return [ROOT / p for p in out.stdout.decode().split("\0") if p]
    except (OSError, subprocess.CalledProcessError):
        return [p for p in ROOT.rglob("*.ipynb") if not any(part.startswith(".") for part in p.relative_to(ROOT).parts)]


def test_no_committed_notebook_holds_solutions() -> None:
    """Only the instructor versions hold solutions and hidden tests: e.g. no student version with them.

    A notebook leaks a block when it holds at least half (and two) of the block's distinctive lines; a
    single common line such as a loop header may well appear in the series' notebooks too.
    """
    blocks = [b for nb in INSTRUCTOR_NBS.values() for b in _secret_blocks(nb) if len(b) >= 2]
    assert len(blocks) >= 2 * len(INSTRUCTOR_NBS)
    instructor = {SOURCE / f"{key}.ipynb" for key in INSTRUCTOR_NBS}
    others = [p for p in _committed_notebooks() if p not in instructor]
    assert others, "the seven notebooks of the series are committed"
    for path in others:
        text = "\n".join(c.source for c in nbformat.read(path, as_version=4).cells)
        assert "### BEGIN SOLUTION" not in text and "### BEGIN HIDDEN TESTS" not in text, path
        lines = {line.strip() for line in text.splitlines()}
        for block in blocks:
            assert len(block & lines) < max(2, len(block) / 2), f"{path} holds the lines {sorted(block & lines)[:3]}"


def test_one_mistake_costs_the_points_of_one_cell(course: Course) -> None:
    """A function that every later task calls is wrong; the later tasks, right, keep their points."""
    got = course.cell_scores[MISTAKE]
    full = {
        _nbgrader(c)["grade_id"]: _nbgrader(c)["points"]
        for nb in INSTRUCTOR_NBS.values()
        for c in nb.cells
        if _nbgrader(c).get("grade")
    }
    lost = {gid for gid in full if got[gid] < full[gid]}
    assert lost == set().union(*(cells for _, cells in MISTAKES.values())), sorted(lost)
    assert all(got[gid] == 0 for gid in lost)


def test_autograde_warns_only_of_the_hidden_tests_it_restores(course: Course) -> None:
    hidden = {
        _nbgrader(c)["grade_id"]
        for nb in INSTRUCTOR_NBS.values()
        for c in nb.cells
        if _nbgrader(c).get("grade") and "### BEGIN HIDDEN TESTS" in c.source
    }
    warned = CHECKSUM_WARNING.findall(course.warnings)
    # The unmodified student copies: one warning a grade cell with hidden tests, nothing else.
    assert sorted(warned) == sorted(hidden), sorted(set(warned) ^ hidden)
    others = [line for line in course.warnings.splitlines() if "| WARNING]" in line and "checksum" not in line]
    assert not [line for line in others if "has changed" in line], others
