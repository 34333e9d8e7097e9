"""The command line under bad input and faults (fault handling), driven as a subprocess.

Every bad input exits with code 2 and one line on stderr before any planning work; a test that would
hang (a tree with a parent cycle) or start long work (planning before checking --out) hits its timeout
instead of waiting. Stale and foreign tree files are rebuilt, kept or refused as the flags say; a
calibration folder in use is refused; calibrate writes where the package reads (TAILKIT_DATA).
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tailkit.planning.tree import Tree
from tailkit.storage import FolderLock

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"
#: Long enough to start Python and import tailkit on a busy machine, far shorter than any planning.
QUICK = 20
SMALL = ["--nodes", "3000", "--particles", "8"]


def tailkit(*argv: str, timeout: float = QUICK, env: dict | None = None, cwd: Path | None = None):
    """Run ``python -m tailkit argv``; a run past ``timeout`` seconds is killed and fails the test."""
    environ = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    try:
        return subprocess.run(
            [sys.executable, "-m", "tailkit", *argv],
            capture_output=True,
            text=True,
            timeout=timeout,
            env=environ,
            cwd=cwd or ROOT,
        )
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"tailkit {' '.join(argv)} still running after {timeout} s (hang or long work): {exc.stdout!r}")


def assert_one_line_error(out, *words: str) -> None:
    assert out.returncode == 2, (out.returncode, out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "error" in lines[0], out.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


# --------------------------------------------------------------------------------------------------
# Bad arguments and inputs: exit 2, one line, no planning
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("command", ["plan", "calibrate"])  # one argument type serves every command
def test_negative_seed(command, tmp_path):
    out = tailkit(command, "--seed", "-1", "--out", str(tmp_path))
    assert_one_line_error(out, "seed")


@pytest.mark.parametrize(
    "argv",
    [
        ["plan", "--nodes", "250000", "--out", "/proc/tailkit/out"],
        ["demo", "--nodes", "250000", "--out", "/proc/tailkit/out"],
        ["experiments", "--nodes", "250000", "--trials", "1", "--record", "/proc/tailkit/r.json"],
        ["plan", "--nodes", "250000", "--tree", "/proc/tailkit/t.npz"],
        ["calibrate", "--runs", "10", "--out", "/proc/tailkit/out"],
    ],
    ids=["plan", "demo", "experiments-record", "tree", "calibrate"],
)
def test_unwritable_output_is_found_before_planning(argv, tmp_path):
    out = tailkit(*argv, cwd=tmp_path)
    assert_one_line_error(out, "/proc/tailkit")
    assert "growing" not in out.stderr + out.stdout


@pytest.mark.parametrize(
    "doc",
    [
        {"format": "tailkit.motion_models/1", "length_unit": "m", "angle_unit": "rad", "models": None},
        [{"format": "tailkit.motion_models/1"}],
    ],
    ids=["null-models", "list"],
)
def test_models_file_of_the_wrong_shape(doc, tmp_path):
    path = tmp_path / "models.json"
    path.write_text(json.dumps(doc))
    assert_one_line_error(tailkit("plan", "--models", str(path), "--out", str(tmp_path)), "models.json")


def test_model_file_in_cm_labelled_m(tmp_path):
    doc = json.loads((DATA / "paper_models.json").read_text())
    doc["length_unit"] = "m"
    path = tmp_path / "models.json"
    path.write_text(json.dumps(doc))
    assert_one_line_error(tailkit("plan", "--models", str(path), "--out", str(tmp_path)), "cm")


def test_too_many_nodes_is_checked_against_memory(tmp_path):
    out = tailkit("plan", "--nodes", "10000000000000", "--out", str(tmp_path))
    assert_one_line_error(out, "GB", "10000000000000")


def test_demo_execute_alpha_is_checked_first(tmp_path):
    out = tailkit("demo", "--execute-alpha", "0.5", "0.6", "--out", str(tmp_path))
    assert_one_line_error(out, "sum to 1")
    assert not any(tmp_path.iterdir())  # no figure, no tree, no plan before the check


@pytest.fixture(scope="module")
def grown_tree(tmp_path_factory) -> bytes:
    """The bytes of a small tree file that ``plan`` grew and saved."""
    folder = tmp_path_factory.mktemp("tree")
    out = tailkit("plan", *SMALL, "--tree", str(folder / "t.npz"), "--out", str(folder / "o"), timeout=60)
    assert out.returncode == 0 and "tree saved" in out.stdout, out.stderr
    return (folder / "t.npz").read_bytes()


def _small_tree(tmp_path: Path, grown: bytes) -> Path:
    path = tmp_path / "t.npz"
    path.write_bytes(grown)
    return path


def _rewrite(path: Path, meta=None, **arrays) -> None:
    with np.load(path) as data:
        parts = {k: data[k] for k in data.files}
    parts.update(arrays)
    if meta is not None:
        parts["meta"] = np.array(json.dumps(meta))
    with open(path, "wb") as fh:
        np.savez(fh, **parts)


def test_tree_files_that_would_hang_or_crash(tmp_path, grown_tree):
    path = _small_tree(tmp_path, grown_tree)
    good = path.read_bytes()
    tree = Tree.load(path)
    # A parent cycle: the search's accumulation would loop forever on it.
    parents = tree.parents.copy()
    parents[100], parents[200] = 200, 100
    _rewrite(path, parents=parents)
    assert_one_line_error(tailkit("plan", *SMALL, "--tree", str(path), "--out", str(tmp_path / "o")), "parent")
    # A NaN edge time would give a plan whose time is NaN.
    path.write_bytes(good)
    times = tree.edge_time.copy()
    times[50:] = np.nan
    _rewrite(path, edge_time=times)
    assert_one_line_error(tailkit("plan", *SMALL, "--tree", str(path), "--out", str(tmp_path / "o")), "finite")
    # Metadata that is a JSON list.
    path.write_bytes(good)
    _rewrite(path, meta=["tailkit.tree/1"])
    assert_one_line_error(tailkit("plan", *SMALL, "--tree", str(path), "--out", str(tmp_path / "o")), "metadata")


# --------------------------------------------------------------------------------------------------
# Stale and foreign trees
# --------------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_stale_tree_is_rebuilt_and_kept_unless_asked(tmp_path):
    models = tmp_path / "models.json"
    shutil.copy(DATA / "paper_models.json", models)
    tree, o = tmp_path / "t.npz", str(tmp_path / "o")
    argv = ["plan", *SMALL, "--models", str(models), "--tree", str(tree), "--out", o]
    first = tailkit(*argv, timeout=60)
    assert first.returncode == 0 and "tree saved" in first.stdout, first.stderr
    saved = tree.read_bytes()
    # Same path, new values: the tree was grown for other models.
    doc = json.loads(models.read_text())
    doc["models"]["U1"]["mean"][0] *= 1.05
    models.write_text(json.dumps(doc))
    second = tailkit(*argv, timeout=60)
    assert second.returncode == 0, second.stderr
    assert "loaded tree" not in second.stdout and "other" in second.stdout
    assert tree.read_bytes() == saved  # kept: not overwritten without --overwrite-tree
    strict = tailkit(*argv, "--strict-tree")
    assert_one_line_error(strict, str(tree))
    third = tailkit(*argv, "--overwrite-tree", timeout=60)
    assert third.returncode == 0 and "tree saved" in third.stdout, third.stderr
    assert tree.read_bytes() != saved
    fourth = tailkit(*argv, "--strict-tree", timeout=60)
    assert fourth.returncode == 0 and "loaded tree" in fourth.stdout, fourth.stderr


def test_tree_grown_with_other_settings_is_not_overwritten(tmp_path, grown_tree):
    path = _small_tree(tmp_path, grown_tree)
    saved = path.read_bytes()
    out = tailkit("plan", "--nodes", "2500", "--particles", "8", "--tree", str(path), "--out", str(tmp_path / "o"))
    assert out.returncode == 0, out.stderr
    assert "other settings" in out.stdout and "--overwrite-tree" in out.stdout
    assert path.read_bytes() == saved


# --------------------------------------------------------------------------------------------------
# Calibration folders
# --------------------------------------------------------------------------------------------------


def test_calibration_folder_in_use(tmp_path):
    with FolderLock(tmp_path):
        out = tailkit("calibrate", "--runs", "10", "--out", str(tmp_path))
    assert_one_line_error(out, "in use")
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith(".")) == []


def test_calibrate_writes_to_the_data_folder_the_package_reads(tmp_path):
    data, elsewhere = tmp_path / "data", tmp_path / "cwd"
    data.mkdir()
    elsewhere.mkdir()
    for name in ("paper_models.json", "sim_U0.csv", "sim_U1.csv", "sim_U2.csv"):
        shutil.copy(DATA / name, data / name)
    # All 30 runs are recorded already: calibrate resumes with none to run and fits.
    out = tailkit("calibrate", "--runs", "30", env={"TAILKIT_DATA": str(data)}, cwd=elsewhere, timeout=60)
    assert out.returncode == 0, out.stderr
    assert (data / "sim_models.json").exists()
    assert not any(elsewhere.iterdir())
    assert str(data / "sim_models.json") in out.stdout
