"""Calibration runs in the simulation (Appendix A): recorded run by run, resumable, fitted and planned with.

One module-scoped calibration of 10 runs a primitive (about 10 s) serves every test.
"""

from pathlib import Path

import numpy as np
import pytest

from tailkit import ModelDataError, TailkitError
from tailkit.calibration import MIN_RUNS, model_table, read_runs
from tailkit.motion_models import MotionModels, Primitive, frame_to_world, load_models, save_models
from tailkit.planning.rrt import PlannerConfig, grow_tree
from tailkit.planning.search import GOAL_REGION, Search
from tailkit.sim import calibration_runs as cr
from tailkit.sim.robot import simulated_primitive_set, simulated_system
from tailkit.sim.scene import SimConfig
from tailkit.world import World

N_RUNS = 10
START, GOAL = (-1.0, 1.0, 0.0), (1.0, -1.0, np.pi)


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory) -> dict[Primitive, Path]:
    directory = tmp_path_factory.mktemp("calibration")
    return cr.calibrate(directory, n_runs=N_RUNS, seed=0, progress=False)


@pytest.fixture(scope="module")
def fitted(calibrated) -> MotionModels:
    return cr.fit_models(calibrated)


def _data_rows(path: Path) -> list[str]:
    return [line for line in path.read_text().splitlines() if line and not line.startswith("#")][1:]


def _counting_one_run(monkeypatch, fail_at: int | None = None) -> list[int]:
    """Replace one_run by a wrapper that counts its calls and raises KeyboardInterrupt at call ``fail_at``."""
    calls: list[int] = []
    real = cr.one_run

    def wrapper(setup, primitive, rng):
        calls.append(int(primitive))
        if fail_at is not None and len(calls) == fail_at:
            raise KeyboardInterrupt
        return real(setup, primitive, rng)

    monkeypatch.setattr(cr, "one_run", wrapper)
    return calls


# --------------------------------------------------------------------------------------------------
# Recording
# --------------------------------------------------------------------------------------------------


def test_calibration_writes_one_file_a_primitive(calibrated):
    assert set(calibrated) == set(Primitive)
    for p, path in calibrated.items():
        assert path == cr.runs_file(path.parent, p) and path.name == f"sim_{p.name}.csv"
        text = path.read_text()
        assert text.startswith("# tailkit recorded runs")
        assert f"# primitive: {p.name}\n" in text and "# units: m, m, rad\n" in text
        assert "seed 0" in text and "turning radius 0.3 m" in text
        rows = _data_rows(path)
        columns = 7 if p is Primitive.U0 else 6  # U0 runs also record their drag distance d
        assert len(rows) == N_RUNS and all(len(r.split(",")) == columns for r in rows)
        runs = read_runs(path)
        assert runs.primitive is p and len(runs) == N_RUNS
        assert np.all(np.isfinite(runs.object_delta)) and np.all(np.isfinite(runs.robot_relative))
        # Runs move the object forward along phi (model frame), or leave it where it lay, and differ from
        # each other. A strike can miss altogether, or knock the object back where the car's body touches it
        # too (1 of these 10, the second: notebook 3's contact study); a U0 or U1 wrap can slip off the
        # object (the README: 12 and 17 of the 30 committed runs); where the wrap holds it carries the object
        # 0.1-0.2 m whatever d.
        dx = runs.object_delta[:, 0]
        if p is Primitive.U2:
            assert np.sum(dx < -1e-9) <= 1 and np.median(dx) > 0.5, dx
        else:
            assert np.all(dx > -0.01), dx
        assert np.all(np.std(runs.object_delta[:, :2], axis=0) > 1e-4)


def test_calibrating_again_records_nothing_new(calibrated, monkeypatch):
    before = {p: f.read_text() for p, f in calibrated.items()}
    calls = _counting_one_run(monkeypatch)
    directory = next(iter(calibrated.values())).parent
    again = cr.calibrate(directory, n_runs=N_RUNS, seed=0, progress=False)
    assert again == calibrated
    assert calls == []
    assert {p: f.read_text() for p, f in again.items()} == before


def test_an_interrupted_calibration_loses_nothing_and_resumes_identically(calibrated, tmp_path, monkeypatch):
    calls = _counting_one_run(monkeypatch, fail_at=4)
    with pytest.raises(KeyboardInterrupt):
        cr.calibrate(tmp_path, n_runs=N_RUNS, seed=0, primitives_to_run=("U1",), progress=False)
    path = tmp_path / "sim_U1.csv"
    assert len(read_runs(path)) == 3  # the three finished runs are on disk
    assert len(_data_rows(path)) == 3 and path.read_text().endswith("\n")
    monkeypatch.undo()
    calls = _counting_one_run(monkeypatch)
    files = cr.calibrate(tmp_path, n_runs=N_RUNS, seed=0, primitives_to_run=("U1",), progress=False)
    assert files == {Primitive.U1: path}
    assert calls == [1] * (N_RUNS - 3)  # only the missing runs
    # Row for row what the uninterrupted calibration (same seed) recorded.
    assert path.read_text() == calibrated[Primitive.U1].read_text()


def test_another_seed_records_other_runs(calibrated, tmp_path):
    files = cr.calibrate(tmp_path, n_runs=1, seed=1, primitives_to_run=(Primitive.U2,), progress=False)
    assert _data_rows(files[Primitive.U2])[0] != _data_rows(calibrated[Primitive.U2])[0]


@pytest.mark.parametrize("n_runs", [0, -3, 2.5, True])
def test_bad_run_counts_raise(tmp_path, n_runs):
    with pytest.raises(TailkitError, match="n_runs must be an integer >= 1"):
        cr.calibrate(tmp_path, n_runs=n_runs, progress=False)
    assert list(tmp_path.iterdir()) == []


def test_random_tail_is_smooth_clear_and_attached():
    prims, world = simulated_primitive_set(), World.paper()
    config = SimConfig()
    robot, obj = np.array([0.5, 0.2, 2.0]), np.array([-0.3, -0.1, 0.0])
    tails = [cr.random_tail(robot, obj, prims, config, world, np.random.default_rng(s)) for s in range(5)]
    link = prims.system.L / config.n_links
    rear = robot[:2] - 0.5 * config.robot_size[0] * np.array([np.cos(robot[2]), np.sin(robot[2])])
    for joints in tails:
        np.testing.assert_allclose(joints[0], rear, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(np.diff(joints, axis=0), axis=1), link, rtol=1e-9)
        assert np.all(np.linalg.norm(joints - obj[:2], axis=1) > prims.system.r + 2 * config.link_radius)
    assert not np.allclose(tails[0], tails[1])
    with pytest.raises(TailkitError, match="could not place a random tail"):
        cr.random_tail(robot, np.r_[rear, 0.0], prims, config, world, np.random.default_rng(0))


# --------------------------------------------------------------------------------------------------
# Fitting, saving, planning
# --------------------------------------------------------------------------------------------------


def test_fitted_models_are_the_recorded_means(calibrated, fitted):
    system = simulated_system()
    for p in (Primitive.U1, Primitive.U2):
        runs = read_runs(calibrated[p])
        model = fitted.model(p)
        recorded = runs.object_delta.mean(axis=0)
        np.testing.assert_allclose(model.mean[:2], recorded[:2], rtol=1e-12, atol=1e-15)
        # The heading is fitted as a circular quantity, reported within pi of the arithmetic mean.
        assert abs(model.mean[2] - recorded[2]) < np.pi
        np.testing.assert_allclose(model.robot_mean[:2], runs.robot_relative.mean(axis=0)[:2], atol=1e-12)
        assert np.all(np.linalg.eigvalsh(model.cov) > 0)
    # U0 is offset + gain * d by least squares: over the recorded d its predictions average to the runs'
    # mean, and its residuals are uncorrelated with d.
    runs = read_runs(calibrated[Primitive.U0])
    assert runs.d is not None and np.all((runs.d >= 0.05) & (runs.d <= system.max_drag_distance))
    predicted = fitted.u0.local_means(runs.d)
    np.testing.assert_allclose(predicted.mean(axis=0), runs.object_delta.mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(((runs.object_delta - predicted) * runs.d[:, None]).sum(axis=0), 0.0, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(fitted.u0.noise_cov) > 0)
    assert "simulated" in fitted.source


def test_saved_models_load_back(fitted, tmp_path):
    path = save_models(tmp_path / "sim_models.json", fitted, "test round trip")
    back = load_models(path, simulated_system())
    np.testing.assert_allclose(back.u0.gain, fitted.u0.gain, rtol=1e-15)
    np.testing.assert_allclose(back.u0.offset, fitted.u0.offset, rtol=1e-15)
    np.testing.assert_allclose(back.u0.noise_cov, fitted.u0.noise_cov, rtol=1e-15)
    for p in Primitive:
        a, b = fitted.model(p), back.model(p)
        for name in ("mean", "cov", "robot_mean", "robot_cov"):
            np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-15, atol=1e-300)
    assert back.source == "test round trip"


def test_plans_with_the_fitted_models_follow_their_means(fitted):
    prims = simulated_primitive_set(fitted)
    config = PlannerConfig(n_nodes=3000, n_particles=16, directions=(-1,), mode="simple")
    tree = grow_tree(START, World.paper(), prims, config, np.random.default_rng(0), progress=False)
    plan = Search(tree, GOAL, GOAL_REGION).plan((2e-4, 1 - 2e-4, 0.0))
    assert len(plan) >= 2
    np.testing.assert_allclose(plan.states[0], START)
    assert GOAL_REGION.contains(plan.states[-1], GOAL)
    for i, c in enumerate(plan.commands):
        p, d = c.primitive, c.d
        mean = frame_to_world(fitted.model(p, d).mean, c.phi, c.direction)
        step = plan.states[i + 1] - plan.states[i]
        np.testing.assert_allclose(step[:2], mean[:2], atol=1e-6)
        assert np.cos(step[2] - mean[2]) == pytest.approx(1.0, abs=1e-6)
        robot = fitted.model(p, d).robot_poses(plan.states[i + 1], c.phi, None, c.direction)[0]
        np.testing.assert_allclose(plan.robots[i + 1][:2], robot[:2], atol=1e-6)


def test_fit_needs_all_three_primitives(calibrated):
    partial = {p: f for p, f in calibrated.items() if p is not Primitive.U2}
    with pytest.raises(TailkitError, match=r"missing \['U2'\]"):
        cr.fit_models(partial)
    with pytest.raises(ModelDataError, match="too few"):
        cr.fit_models(calibrated, min_runs=N_RUNS + 1)
    assert MIN_RUNS <= N_RUNS


def test_model_table_has_a_row_per_primitive_and_model_set(fitted):
    paper = MotionModels.paper(simulated_system())
    table = model_table({"paper": paper, "simulated": fitted})
    lines = table.splitlines()
    assert len(lines) == 1 + 3 * 2
    assert lines[0].split()[:4] == ["models", "dx", "dy", "dth"]
    rows = {(ln.split()[0], ln.split()[1]): [float(v) for v in ln.split()[2:]] for ln in lines[1:]}
    assert set(rows) == {(p.name, m) for p in Primitive for m in ("paper", "simulated")}
    for p in Primitive:
        for name, models in (("paper", paper), ("simulated", fitted)):
            g = models.model(p)
            dx, dy, dth, sdx, sdy, sdth, rx, ry = rows[(p.name, name)]
            np.testing.assert_allclose([dx, dy], g.mean[:2], atol=5e-4)
            assert dth == pytest.approx(g.mean[2], abs=5e-3)
            np.testing.assert_allclose([sdx, sdy], np.sqrt(np.diag(g.cov))[:2], atol=5e-4)
            np.testing.assert_allclose([rx, ry], g.robot_mean[:2], atol=5e-4)
