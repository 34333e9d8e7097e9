"""The command line under bad input and faults, driven as a subprocess.

Every bad input exits with code 2 and one line on stderr before any planning work or cluster; a test
that would hang (a tree with a parent cycle, a FIFO) hits a generous timeout instead of waiting forever.
Stale and foreign tree files are rebuilt, kept or refused as the flags say; a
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

from tailkit.planning.tree import TREE_FORMAT, Tree
from tailkit.storage import FolderLock

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"
#: A guard against a hang, not a speed test: long enough for a command that plans a small tree on a
#: loaded machine with a cold numba cache. Whether a check comes before the work is told by the exit code
#: and the output (a command that planned first fails differently), never by how long it took.
HANG = 600
SMALL = ["--nodes", "3000", "--particles", "8"]


def tailkit(*argv: str, timeout: float = HANG, env: dict | None = None, cwd: Path | None = None):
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


@pytest.mark.parametrize("text", ["[1, 2]", "{not json"], ids=["list", "garbled"])
def test_experiments_record_that_cannot_be_kept_is_found_before_planning(text, tmp_path):
    """--record keeps the parts of an existing record; one it cannot read stops the command at once."""
    (tmp_path / "r.json").write_text(text)
    out = tailkit("experiments", "--nodes", "250000", "--trials", "1", "--record", "r.json", cwd=tmp_path)
    assert_one_line_error(out, "r.json")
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
    out = tailkit("plan", *SMALL, "--tree", str(folder / "t.npz"), "--out", str(folder / "o"))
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
    first = tailkit(*argv)
    assert first.returncode == 0 and "tree saved" in first.stdout, first.stderr
    saved = tree.read_bytes()
    # Same path, new values: the tree was grown for other models.
    doc = json.loads(models.read_text())
    doc["models"]["U1"]["mean"][0] *= 1.05
    models.write_text(json.dumps(doc))
    second = tailkit(*argv)
    assert second.returncode == 0, second.stderr
    assert "loaded tree" not in second.stdout and "other" in second.stdout
    assert tree.read_bytes() == saved  # kept: not overwritten without --overwrite-tree
    strict = tailkit(*argv, "--strict-tree")
    assert_one_line_error(strict, str(tree))
    third = tailkit(*argv, "--overwrite-tree")
    assert third.returncode == 0 and "tree saved" in third.stdout, third.stderr
    assert tree.read_bytes() != saved
    fourth = tailkit(*argv, "--strict-tree")
    assert fourth.returncode == 0 and "loaded tree" in fourth.stdout, fourth.stderr
    # Both say how big the file is.
    size = f"{tree.stat().st_size / 1e6:.1f} MB)"
    assert size in third.stdout and f"vertices, {size}" in fourth.stdout, (third.stdout, fourth.stdout)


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
    out = tailkit("calibrate", "--runs", "30", env={"TAILKIT_DATA": str(data)}, cwd=elsewhere)
    assert out.returncode == 0, out.stderr
    assert (data / "sim_models.json").exists()
    assert not any(elsewhere.iterdir())
    assert str(data / "sim_models.json") in out.stdout


# --------------------------------------------------------------------------------------------------
# Every input checked before the cluster or the tree starts
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("where", ["folder", "proc"])
def test_sweep_out_is_checked_before_the_cluster_starts(tmp_path, where):
    out = {"folder": tmp_path, "proc": Path("/proc/tailkit/sweep.jsonl")}[where]
    result = tailkit("sweep", "--seeds", "1", "--nodes", "1500", "--out", str(out))
    assert_one_line_error(result, "/proc/tailkit" if where == "proc" else str(out))


def test_sweep_nodes_are_checked_against_memory_before_the_cluster(tmp_path):
    out = tailkit("sweep", "--nodes", "10000000000000", "--out", str(tmp_path / "s.jsonl"))
    assert_one_line_error(out, "GB")


def test_second_sweep_on_one_results_file_is_refused(tmp_path):
    from tailkit.paper.sweep import results_lock

    out = tmp_path / "s.jsonl"
    with results_lock(out):
        result = tailkit("sweep", "--seeds", "1", "--nodes", "1500", "--out", str(out))
    assert_one_line_error(result, "in use", "sweep")
    assert not out.exists()


@pytest.mark.parametrize("line", ["[1, 2]", '{"task": {}}', '"text"'], ids=["list", "no-key", "string"])
def test_sweep_record_that_is_json_but_not_a_record(tmp_path, line):
    out = tmp_path / "s.jsonl"
    out.write_text('{"key": "a", "task": {}}\n' + line + '\n{"key": "b", "task": {}}\n')
    assert_one_line_error(tailkit("sweep", "--seeds", "1", "--out", str(out)), "line 2")


def test_scheduler_that_is_not_an_address(tmp_path):
    out = tailkit("sweep", "--scheduler", "not an address", "--out", str(tmp_path / "s.jsonl"))
    assert_one_line_error(out, "not an address")


def test_plan_output_that_is_a_folder_is_found_before_planning(tmp_path):
    (tmp_path / "plan.json").mkdir()
    out = tailkit("plan", *SMALL, "--out", str(tmp_path))
    assert_one_line_error(out, "plan.json")
    assert "alpha1" not in out.stdout  # no plan was made


def test_tree_that_is_a_folder_is_refused_before_growing(tmp_path):
    folder = tmp_path / "t.npz"
    folder.mkdir()
    out = tailkit("plan", *SMALL, "--tree", str(folder), "--overwrite-tree", "--out", str(tmp_path / "o"))
    assert_one_line_error(out, "not a regular file")
    assert "growing" not in out.stdout


@pytest.mark.parametrize("flag", ["--tree", "--models"])
def test_fifo_as_tree_or_models_does_not_block(tmp_path, flag):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    out = tailkit("plan", *SMALL, flag, str(fifo), "--out", str(tmp_path / "o"))
    assert_one_line_error(out, "not a regular file")


@pytest.mark.parametrize("text", ["[" * 100_000 + "]" * 100_000, "1" * 5000], ids=["deep", "digits"])
def test_models_file_that_would_crash_the_parser(tmp_path, text):
    path = tmp_path / "models.json"
    path.write_text(text)
    assert_one_line_error(tailkit("plan", "--models", str(path), "--out", str(tmp_path)), "models.json")


def test_tree_whose_digest_was_copied_is_checked_by_content(tmp_path, grown_tree):
    """The tree was grown with the paper's models; its metadata claims the digest of other models."""
    from tailkit.planning.tree import inputs_digest
    from tailkit.sim.robot import robot_primitive_set
    from tailkit.world import scenario

    doc = json.loads((DATA / "paper_models.json").read_text())
    doc["models"]["U1"]["mean"][0] *= 1.05
    models = tmp_path / "models.json"
    models.write_text(json.dumps(doc))
    path = _small_tree(tmp_path, grown_tree)
    meta = dict(Tree.read_meta(path), format=TREE_FORMAT)
    meta["inputs"] = inputs_digest(robot_primitive_set("paper", str(models)), scenario("open"))
    _rewrite(path, meta=meta)
    out = tailkit("plan", *SMALL, "--models", str(models), "--tree", str(path), "--out", str(tmp_path / "o"))
    assert_one_line_error(out, "not grown with these motion models")


def test_tree_whose_path_times_sum_to_infinity(tmp_path, grown_tree):
    """Edge times of 1e308 would give a plan.json holding Infinity, which is not JSON."""
    path = _small_tree(tmp_path, grown_tree)
    times = Tree.load(path).edge_time.copy()
    times[1:] = 1e308
    _rewrite(path, edge_time=times)
    out = tailkit("plan", *SMALL, "--tree", str(path), "--out", str(tmp_path / "o"))
    assert_one_line_error(out, "finite")
    assert not (tmp_path / "o" / "plan.json").exists()


# --------------------------------------------------------------------------------------------------
# The command line's edges
# --------------------------------------------------------------------------------------------------


def test_huge_count_is_a_one_line_error(tmp_path):
    out = tailkit("plan", "--particles", "100000000000000000000", "--out", str(tmp_path))
    assert_one_line_error(out, "GB", "100000000000000000000 particles")


def test_ctrl_c_exits_130_with_one_line(tmp_path, monkeypatch, capsys):
    from tailkit import cli

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "grow_tree", interrupted)
    try:
        code = cli.main(["plan", *SMALL, "--out", str(tmp_path)])
    except KeyboardInterrupt:
        pytest.fail("KeyboardInterrupt passed through main (a traceback on the command line)")
    assert code == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines() == ["tailkit: interrupted"]


def test_a_closed_stdout_pipe_still_writes_the_files(tmp_path):
    """``tailkit plan | head -1``: the reader is gone before the first line; the plan is still written."""
    read, write = os.pipe()
    os.close(read)  # every write to the pipe fails with EPIPE
    try:
        run = subprocess.run(
            [sys.executable, "-m", "tailkit", "plan", *SMALL, "--out", str(tmp_path)],
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            timeout=HANG,
            env={**os.environ, "PYTHONPATH": str(ROOT), "PYTHONUNBUFFERED": "1"},
            cwd=ROOT,
        )
    finally:
        os.close(write)
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr and "BrokenPipe" not in run.stderr
    assert json.loads((tmp_path / "plan.json").read_text())["commands"]


def test_tree_settings_are_matched_with_their_json_types(tmp_path, grown_tree):
    """A float 3000.0 where the vertex count 3000 belongs equals it in Python, not in the file's JSON."""
    path = _small_tree(tmp_path, grown_tree)
    meta = dict(Tree.read_meta(path), format=TREE_FORMAT)
    meta["config"] = {**meta["config"], "n_nodes": float(meta["config"]["n_nodes"])}
    _rewrite(path, meta=meta)
    out = tailkit("plan", *SMALL, "--tree", str(path), "--out", str(tmp_path / "o"))
    assert out.returncode == 0, out.stderr
    assert "loaded tree" not in out.stdout and "other settings (config differ)" in out.stdout
