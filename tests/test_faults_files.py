"""Files under faults (fault handling): corrupt and hostile tree files, stale trees, saves cut short by a full
disk, torn run rows, concurrent calibrations, implausible units and NaN runs.

A full disk is simulated with RLIMIT_FSIZE: a write past the limit fails with EFBIG, as a full disk fails
with ENOSPC, after the bytes below the limit have been written.
"""

import json
import resource
import shutil
import signal
import threading
import warnings
import zipfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from tailkit.calibration import TornRowWarning, append_run, read_runs, write_runs
from tailkit.errors import ModelDataError, TailkitError
from tailkit.motion_models import MotionModels, Primitive, load_models, save_models
from tailkit.planning.rrt import PlannerConfig, grow_tree
from tailkit.planning.tree import TREE_FORMAT, Tree, inputs_digest
from tailkit.primitives import PrimitiveSet
from tailkit.sim import calibration_runs
from tailkit.sim.calibration_runs import calibrate, fit_models, runs_file
from tailkit.sim.robot import simulated_system
from tailkit.storage import FolderInUseError, FolderLock
from tailkit.world import Circle, World

DATA = Path(__file__).resolve().parents[1] / "data"
PRIMS = PrimitiveSet.paper()
WORLD = World.paper()


@pytest.fixture(scope="module")
def tree() -> Tree:
    cfg = PlannerConfig(n_nodes=300, n_particles=4, directions=(-1,))
    return grow_tree((-1.0, 1.0, 0.0), WORLD, PRIMS, cfg, np.random.default_rng(0), progress=False)


def _arrays(tree: Tree) -> dict:
    return {k: np.array(getattr(tree, k)) for k in Tree.array_names()}


def _write_npz(path: Path, arrays: dict, meta: object) -> Path:
    with open(path, "wb") as fh:
        np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)
    return path


def _corrupt(tree: Tree, path: Path, **changes) -> Path:
    arrays = _arrays(tree)
    for k, v in changes.items():
        arrays[k] = v(arrays[k]) if callable(v) else v
    return _write_npz(path, arrays, {"format": TREE_FORMAT, **tree.meta})


def _set(i, value):
    def change(a):
        a = a.copy()
        a[i] = value
        return a

    return change


# --------------------------------------------------------------------------------------------------
# Tree files
# --------------------------------------------------------------------------------------------------


def test_valid_tree_round_trips(tree, tmp_path):
    loaded = Tree.load(tree.save(tmp_path / "t.npz"))
    for k in Tree.array_names():
        np.testing.assert_array_equal(getattr(loaded, k), getattr(tree, k))
    assert loaded.meta == tree.meta


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"parents": _set(5, 7)}, r"parent"),  # a forward edge: 5 -> 7 -> ... may close a cycle
        ({"parents": _set(5, 5)}, r"parent"),  # a self loop
        ({"parents": _set(9, 10_000)}, r"parent"),  # out of range
        ({"parents": _set(0, 3)}, r"root"),
        ({"kinds": _set(4, 7)}, r"kinds"),
        ({"directions": _set(4, 3)}, r"direction"),
        ({"edge_time": _set(6, np.nan)}, r"finite"),
        ({"states": _set((2, 0), np.inf)}, r"finite"),
        ({"particles": _set((3, 1, 2), np.nan)}, r"finite"),
        ({"edge_time": _set(6, -1.0)}, r"edge_time"),
        ({"edge_collision": _set(6, 1.5)}, r"edge_collision"),
        ({"weights": _set((3, 0), -1.0)}, r"weights"),
        ({"weights": lambda a: a[:-1]}, r"shape"),
        ({"particles": lambda a: a[:, :, :2]}, r"shape"),
        ({"states": lambda a: a.astype(np.int64)}, r"dtype|type"),
    ],
    ids=lambda v: next(iter(v)) if isinstance(v, dict) else None,
)
def test_corrupt_tree_is_refused_with_a_clear_error(tree, tmp_path, changes, message):
    path = _corrupt(tree, tmp_path / "bad.npz", **changes)
    with pytest.raises(TailkitError, match=message):
        Tree.load(path)


def test_parent_cycle_is_refused_not_followed(tree, tmp_path):
    """A cycle would make `accumulate` (and with it every search) loop forever: parents[i] < i rules it out."""
    parents = tree.parents.copy()
    a, b = 20, 30
    parents[a], parents[b] = b, a
    path = _corrupt(tree, tmp_path / "cycle.npz", parents=parents)
    with pytest.raises(TailkitError, match=r"parent.*smaller"):
        Tree.load(path)


def test_header_claiming_a_huge_array_is_refused_before_allocating(tree, tmp_path):
    """A header that claims 3e13 floats is checked against the file's size, not allocated (MemoryError)."""
    good = tree.save(tmp_path / "good.npz")
    bad = tmp_path / "huge.npz"
    with zipfile.ZipFile(good) as zin, zipfile.ZipFile(bad, "w", zipfile.ZIP_STORED) as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "particles.npy":
                header = {"descr": "<f4", "fortran_order": False, "shape": (10**12, 10, 3)}
                import io

                buf = io.BytesIO()
                np.lib.format.write_array_header_1_0(buf, header)
                data = buf.getvalue() + b"\0" * 64
            zout.writestr(item, data)
    with pytest.raises(TailkitError, match=r"particles.*(bytes|size)"):
        Tree.load(bad)


def test_tree_metadata_must_be_an_object(tree, tmp_path):
    path = _write_npz(tmp_path / "list.npz", _arrays(tree), [TREE_FORMAT])
    with pytest.raises(TailkitError, match=r"metadata"):
        Tree.load(path)
    with pytest.raises(TailkitError, match=r"metadata"):
        Tree.read_meta(path)


def test_truncated_tree_file_is_a_clear_error(tree, tmp_path):
    path = tree.save(tmp_path / "t.npz")
    path.write_bytes(path.read_bytes()[:5000])
    with pytest.raises(TailkitError, match=r"cannot read tree"):
        Tree.load(path)


def test_inputs_digest_follows_content_not_paths(tmp_path):
    """The tree's metadata carries a hash of the models, the system and the world it was grown for."""
    base = inputs_digest(PRIMS, WORLD)
    copy = tmp_path / "copy.json"
    shutil.copy(DATA / "paper_models.json", copy)
    same = PrimitiveSet(PRIMS.system, load_models(copy, PRIMS.system))
    assert inputs_digest(same, WORLD) == base
    doc = json.loads(copy.read_text())
    doc["models"]["U1"]["mean"][0] *= 1.01
    copy.write_text(json.dumps(doc))
    changed = PrimitiveSet(PRIMS.system, load_models(copy, PRIMS.system))
    assert inputs_digest(changed, WORLD) != base
    assert inputs_digest(PrimitiveSet(PRIMS.system.replace(mu_o=0.6), PRIMS.models), WORLD) != base
    assert inputs_digest(PRIMS, WORLD.with_obstacles(Circle((0.0, 0.0), 0.2))) != base
    assert inputs_digest(PrimitiveSet(PRIMS.system, PRIMS.models, strike_turns=1.0), WORLD) != base


def test_grown_tree_records_its_inputs(tree):
    assert tree.meta["inputs"] == inputs_digest(PRIMS, WORLD)


# --------------------------------------------------------------------------------------------------
# Atomic saves
# --------------------------------------------------------------------------------------------------


@contextmanager
def disk_full_after(nbytes: int):
    """Writes past ``nbytes`` of any one file fail (EFBIG), as on a full disk."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    old = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, old)


def test_save_models_cut_short_keeps_the_previous_file(tmp_path):
    path = save_models(tmp_path / "m.json", MotionModels.paper(), "first")
    before = path.read_bytes()
    assert len(before) > 2000
    with disk_full_after(1000), pytest.raises(OSError):
        save_models(path, MotionModels.paper(), "second, cut short by a full disk")
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]  # no temporary file left


def test_tree_save_cut_short_keeps_the_previous_file(tree, tmp_path):
    path = tree.save(tmp_path / "t.npz")
    before = path.read_bytes()
    with disk_full_after(len(before) // 2), pytest.raises(OSError):
        tree.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.npz"]
    Tree.load(path)


# --------------------------------------------------------------------------------------------------
# Run files: torn rows, NaN, scale
# --------------------------------------------------------------------------------------------------


def _data_lines(primitive: str) -> list[str]:
    """The run rows of a committed run file (after its comment lines and column header)."""
    lines = (DATA / f"sim_{primitive}.csv").read_text().splitlines()
    return [ln for ln in lines if not ln.startswith("#")][1:]


def _copy_runs(primitive: str, n: int, dest: Path, tail: str = "") -> Path:
    lines = (DATA / f"sim_{primitive}.csv").read_text().splitlines(keepends=True)
    k = sum(ln.startswith("#") for ln in lines)  # the comment lines, then the column header
    header = lines[: k + 1]
    rows = lines[k + 1 : k + 1 + n]
    path = dest / f"sim_{primitive}.csv"
    path.write_text("".join(header + rows) + tail)
    return path


def test_torn_final_row_is_reported_and_dropped(tmp_path):
    full = _data_lines("U1")[5]
    path = _copy_runs("U1", 5, tmp_path, tail=full[:25])
    with pytest.warns(TornRowWarning, match=r"torn"):
        runs = read_runs(path)
    assert len(runs) == 5
    np.testing.assert_array_equal(runs.object_delta, read_runs(DATA / "sim_U1.csv").object_delta[:5])


def test_torn_number_with_all_its_fields_is_not_read_as_a_value(tmp_path):
    """A row cut inside its last number still has every field; without its newline it is a torn row."""
    full = _data_lines("U1")[5]
    torn = full[:-6]
    assert torn.count(",") == full.count(",")
    path = _copy_runs("U1", 5, tmp_path, tail=torn)
    with pytest.warns(TornRowWarning):
        runs = read_runs(path)
    assert len(runs) == 5


def test_append_after_a_torn_row_drops_it_and_keeps_every_other_run(tmp_path):
    full = _data_lines("U1")[5]
    path = _copy_runs("U1", 5, tmp_path, tail=full[:30])
    before = read_runs(DATA / "sim_U1.csv").object_delta[:5]
    src = read_runs(DATA / "sim_U1.csv").source
    with pytest.warns(TornRowWarning):
        append_run(path, "U1", [0.1, 0.2, 0.3], [0.4, 0.5, 0.6], source=src)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        runs = read_runs(path)
    assert len(runs) == 6
    np.testing.assert_array_equal(runs.object_delta[:5], before)
    np.testing.assert_array_equal(runs.object_delta[5], [0.1, 0.2, 0.3])


def test_calibrate_resumes_after_a_torn_row_as_if_never_interrupted(tmp_path):
    whole, torn = tmp_path / "whole", tmp_path / "torn"
    calibrate(whole, 4, seed=3, primitives_to_run=("U2",), progress=False)
    lines = runs_file(whole, "U2").read_text().splitlines(keepends=True)
    torn.mkdir()
    runs_file(torn, "U2").write_text("".join(lines[:-1]) + lines[-1][:20])
    with pytest.warns(TornRowWarning):
        calibrate(torn, 4, seed=3, primitives_to_run=("U2",), progress=False)
    assert runs_file(torn, "U2").read_text() == runs_file(whole, "U2").read_text()


@pytest.mark.parametrize(
    ("obj", "rob", "d"),
    [([np.nan, 0.0, 0.0], [0.1, 0.0, 0.0], None), ([0.1, 0.0, 0.0], [0.1, np.inf, 0.0], None)],
)
def test_nan_run_is_rejected_when_recorded(tmp_path, obj, rob, d):
    path = tmp_path / "r.csv"
    append_run(path, "U1", [0.1, 0.0, 0.0], [0.1, 0.0, 0.0])
    before = path.read_bytes()
    with pytest.raises(ModelDataError, match=r"NaN|finite"):
        append_run(path, "U1", obj, rob, d=d)
    assert path.read_bytes() == before


def test_nan_drag_distance_is_rejected_when_recorded(tmp_path):
    with pytest.raises(ModelDataError, match=r"d"):
        append_run(tmp_path / "r.csv", "U0", [0.1, 0.0, 0.0], [0.1, 0.0, 0.0], d=float("nan"))
    assert not (tmp_path / "r.csv").exists()


def test_model_file_in_cm_labelled_m_names_the_unit_error(tmp_path):
    doc = json.loads((DATA / "paper_models.json").read_text())
    assert doc["length_unit"] == "cm"
    doc["length_unit"] = "m"
    path = tmp_path / "m.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelDataError, match=r"cm"):
        load_models(path)


def test_model_values_100x_too_large_are_refused(tmp_path):
    models = load_models(DATA / "sim_models.json", simulated_system())
    path = save_models(tmp_path / "m.json", models, "x100")
    doc = json.loads(path.read_text())
    doc["models"]["U2"]["mean"] = [100 * v for v in doc["models"]["U2"]["mean"][:2]] + [doc["models"]["U2"]["mean"][2]]
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelDataError, match=r"U2.*(cm|100)"):
        load_models(path, simulated_system())


def test_run_values_100x_too_large_are_refused_when_fitted(tmp_path):
    files = {p: _copy_runs(p.name, 30, tmp_path) for p in Primitive}
    runs = read_runs(files[Primitive.U1])
    scaled = type(runs)(runs.primitive, 100 * runs.object_delta, runs.robot_relative, runs.source)
    write_runs(files[Primitive.U1], scaled)
    with pytest.raises(ModelDataError, match=r"sim_U1.csv.*(cm|100)"):
        fit_models(files)


def test_plausible_files_still_load():
    load_models(DATA / "paper_models.json")
    load_models(DATA / "sim_models.json", simulated_system())
    fit_models({p: DATA / f"sim_{p.name}.csv" for p in Primitive})


@pytest.mark.parametrize(
    "doc",
    [
        [1, 2, 3],
        {"format": "tailkit.motion_models/1", "length_unit": "m", "angle_unit": "rad", "models": None},
        {"format": "tailkit.motion_models/1", "length_unit": "m", "angle_unit": "rad", "models": [1]},
        {"format": "tailkit.motion_models/1", "length_unit": "m", "angle_unit": "rad", "models": {"U0": 1}},
    ],
    ids=["list", "null-models", "list-models", "number-entry"],
)
def test_model_file_of_the_wrong_shape_is_a_clear_error(tmp_path, doc):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelDataError, match=str(path.name)):
        load_models(path)


# --------------------------------------------------------------------------------------------------
# Concurrent calibrations
# --------------------------------------------------------------------------------------------------


def test_second_calibration_of_a_folder_in_use_is_refused(tmp_path):
    with FolderLock(tmp_path):
        with pytest.raises(FolderInUseError, match=r"in use"):
            calibrate(tmp_path, 1, primitives_to_run=("U2",), progress=False)
    assert not runs_file(tmp_path, "U2").exists()
    calibrate(tmp_path, 1, primitives_to_run=("U2",), progress=False)  # released
    assert len(read_runs(runs_file(tmp_path, "U2"))) == 1


def test_two_concurrent_calibrations_leave_no_duplicate_runs(tmp_path, monkeypatch):
    """The first calibration holds the folder while it runs; a second one started meanwhile is refused."""
    started, release = threading.Event(), threading.Event()
    real = calibration_runs.one_run

    def slow_run(*args, **kw):
        started.set()
        assert release.wait(10)
        return real(*args, **kw)

    monkeypatch.setattr(calibration_runs, "one_run", slow_run)
    errors = []
    first = threading.Thread(
        target=lambda: calibrate(tmp_path, 2, primitives_to_run=("U2",), progress=False), daemon=True
    )
    first.start()
    assert started.wait(10)
    try:
        calibrate(tmp_path, 2, primitives_to_run=("U2",), progress=False)
    except FolderInUseError as exc:
        errors.append(exc)
    finally:
        release.set()
        first.join(20)
    assert len(errors) == 1 and not first.is_alive()
    assert len(read_runs(runs_file(tmp_path, "U2"))) == 2
