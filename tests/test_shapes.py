"""Other object shapes (Sec. VI-D): calibrated, planned and executed per shape, never mixed."""

import json
import shutil

import numpy as np
import pytest

from tailkit import ModelDataError, TailkitError, datafiles, paper
from tailkit.calibration import append_run, read_runs
from tailkit.cli import main
from tailkit.datafiles import data_dir
from tailkit.execution import execute_plan
from tailkit.motion_models import MotionModels, Primitive, load_models, save_models
from tailkit.paper import experiments as ex
from tailkit.planning.rrt import PlannerConfig
from tailkit.primitives import PrimitiveSet
from tailkit.shapes import OBJECT_SHAPES
from tailkit.sim import calibration_runs as cr
from tailkit.sim.free_body import laid_tail, pulley_experiment
from tailkit.sim.robot import (
    SimulatedRobot,
    load_sim_models,
    models_file,
    robot_primitive_set,
    simulated_primitive_set,
    simulated_system,
)
from tailkit.sim.scene import SimConfig
from tailkit.world import World

DATA = data_dir()
OTHERS = ("square", "triangle", "star")


# --------------------------------------------------------------------------------------------------
# Files: names, headers, the committed runs
# --------------------------------------------------------------------------------------------------


def test_each_shape_has_its_own_files():
    assert cr.runs_file(DATA, "U0").name == "sim_U0.csv"  # the cylinder keeps its names
    assert models_file(DATA).name == "sim_models.json"
    assert cr.runs_file(DATA, "U1", "star").name == "sim_star_U1.csv"
    assert models_file(DATA, "square").name == "sim_square_models.json"


@pytest.mark.parametrize("shape", OTHERS)
def test_committed_runs_say_their_shape_and_fit_to_the_committed_models(shape):
    files = {p: cr.runs_file(DATA, p, shape) for p in Primitive}
    for p, f in files.items():
        assert f"# primitive: {p.name}\n# shape: {shape}\n" in f.read_text()
        assert read_runs(f).shape == shape and len(read_runs(f)) == 30
    assert json.loads(models_file(DATA, shape).read_text())["shape"] == shape
    fitted, committed = cr.fit_models(files), load_sim_models(shape=shape)
    assert fitted.shape == committed.shape == shape
    for p in Primitive:
        np.testing.assert_allclose(fitted.model(p).mean, committed.model(p).mean, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(fitted.model(p).cov, committed.model(p).cov, rtol=1e-12, atol=1e-15)


def test_files_without_a_shape_line_are_the_cylinders(tmp_path):
    path = tmp_path / "old.csv"
    append_run(path, "U1", [0.1, 0.0, 0.2], [0.3, 0.4, 0.0], source="old")
    text = path.read_text()
    assert "# shape: cylinder\n" in text  # written now: it says its shape
    path.write_text(text.replace("# shape: cylinder\n", ""))  # as written before shapes were calibrated
    assert read_runs(path).shape == "cylinder"
    append_run(path, "U1", [0.1, 0.0, 0.2], [0.3, 0.4, 0.0], source="old")  # and it resumes as the cylinder's
    doc = json.loads((DATA / "paper_models.json").read_text())
    assert "shape" not in doc and MotionModels.paper().shape == "cylinder"


def test_calibrating_a_shape_writes_headers_with_it(tmp_path):
    files = cr.calibrate(tmp_path, n_runs=1, primitives_to_run=("U2",), progress=False, shape="triangle")
    assert files == {Primitive.U2: tmp_path / "sim_triangle_U2.csv"}
    assert "# primitive: U2\n# shape: triangle\n" in files[Primitive.U2].read_text()
    # Fitting (here: resuming the committed runs, complete already) saves the shape's models file.
    for p in Primitive:
        shutil.copy(cr.runs_file(DATA, p, "triangle"), tmp_path)
    models, path = cr.calibrate_and_fit(tmp_path, n_runs=30, progress=False, shape="triangle")
    assert path == tmp_path / "sim_triangle_models.json" and models.shape == "triangle"
    assert json.loads(path.read_text())["shape"] == "triangle" and load_models(path).shape == "triangle"
    assert path.read_text() == models_file(DATA, "triangle").read_text()  # the committed file, byte for byte
    assert not (tmp_path / "sim_U0.csv").exists()


# --------------------------------------------------------------------------------------------------
# Refused: unknown shapes and mixed shapes
# --------------------------------------------------------------------------------------------------


def test_unknown_shape_is_refused_everywhere(tmp_path):
    for call in (
        lambda: SimConfig(object_shape="hexagon"),
        lambda: load_sim_models(shape="hexagon"),
        lambda: robot_primitive_set("simulated", shape="hexagon"),
        lambda: cr.runs_file(tmp_path, "U0", "hexagon"),
        lambda: MotionModels(*(lambda m: (m.u0, m.u1, m.u2))(MotionModels.paper()), shape="hexagon"),
    ):
        with pytest.raises(TailkitError, match="unknown object shape 'hexagon'; allowed: cylinder, square"):
            call()
    doc = json.loads(models_file(DATA, "square").read_text())
    (tmp_path / "m.json").write_text(json.dumps({**doc, "shape": "hexagon"}))
    with pytest.raises(ModelDataError, match="m.json: unknown object shape 'hexagon'"):
        load_models(tmp_path / "m.json")


def test_models_of_one_shape_are_refused_for_another():
    square = simulated_primitive_set(load_sim_models(shape="square"))
    with pytest.raises(ModelDataError, match="calibrated with the square, not the star"):
        SimulatedRobot(World.paper(), paper.START, paper.ROBOT_START, np.random.default_rng(0), square,
                       sim_config=SimConfig(object_shape="star"))  # fmt: skip
    with pytest.raises(ModelDataError, match="calibrated with the cylinder, not the square"):
        SimulatedRobot(World.paper(), paper.START, paper.ROBOT_START, np.random.default_rng(0),
                       sim_config=SimConfig(object_shape="square"))  # fmt: skip
    robot = SimulatedRobot(World.paper(), paper.START, paper.ROBOT_START, np.random.default_rng(0), square)
    assert robot.scene.config.object_shape == "square"  # the models' shape by default
    with pytest.raises(ModelDataError, match="calibrated with the square, not the star"):
        load_sim_models(models_file(DATA, "square"), shape="star")
    with pytest.raises(ModelDataError, match="the paper holds models calibrated with the cylinder"):
        robot_primitive_set("paper", shape="square")


def test_runs_of_different_shapes_are_never_mixed(tmp_path):
    for shape in ("square", "star"):
        src = cr.runs_file(DATA, "U1", shape)
        shutil.copy(src, tmp_path / src.name)
    with pytest.raises(ModelDataError, match="records runs of the square; cannot append a run of the star"):
        append_run(tmp_path / "sim_square_U1.csv", "U1", [0.1, 0, 0.1], [0.2, 0.3, 0], shape="star")
    files = {p: cr.runs_file(DATA, p, "square") for p in Primitive} | {Primitive.U1: tmp_path / "sim_star_U1.csv"}
    with pytest.raises(ModelDataError, match="different objects"):
        cr.fit_models(files)
    # A calibration refuses to resume a file of another shape (here: the star's runs under the square's name).
    shutil.copy(tmp_path / "sim_star_U1.csv", tmp_path / "sim_square_U1.csv")
    with pytest.raises(ModelDataError, match="holds runs of the star; this calibration moves the square"):
        cr.calibrate(tmp_path, 31, primitives_to_run=("U1",), progress=False, shape="square")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["plan", "--robot", "paper", "--shape", "star"], "the paper holds models calibrated with the cylinder"),
        (["plan", "--robot", "simulated", "--shape", "star", "--models", "SQUARE"], "with the square, not the star"),
    ],
)
def test_cli_refuses_mismatched_models_before_planning(argv, message, capsys, tmp_path):
    argv = [str(models_file(DATA, "square")) if a == "SQUARE" else a for a in argv]
    assert main([*argv, "--nodes", "10", "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("command", ["calibrate", "plan", "demo", "experiments"])
def test_cli_refuses_an_unknown_shape(command, capsys):
    with pytest.raises(SystemExit) as exc:
        main([command, "--shape", "hexagon"])
    assert exc.value.code == 2
    assert "invalid choice: 'hexagon'" in capsys.readouterr().err


def test_cli_exits_2_when_a_shapes_models_are_missing(tmp_path, monkeypatch, capsys):
    # Neither $TAILKIT_DATA nor the shipped reference data hold the cylinder's fitted models.
    monkeypatch.setenv("TAILKIT_DATA", str(tmp_path))
    monkeypatch.setattr(datafiles, "shipped_dir", lambda: tmp_path)
    shutil.copy(DATA / "paper_models.json", tmp_path)
    assert main(["experiments", "--figures", "shapes", "--nodes", "10", "--out", str(tmp_path / "o")]) == 2
    assert "no fitted models of the cylinder" in capsys.readouterr().err
    assert not (tmp_path / "o" / "experiments.json").exists()


# --------------------------------------------------------------------------------------------------
# Planning and execution with each shape
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("shape", OBJECT_SHAPES)
def test_a_short_plan_executes_with_each_shape(shape):
    prims, world = robot_primitive_set("simulated", shape=shape), World.paper()
    assert prims.models.shape == shape
    config = PlannerConfig(n_nodes=600, n_particles=8, allowed=(Primitive.U2,), directions=paper.DIRECTIONS)
    near = (0.2, 0.3, 0.0)  # 1.4 m from the start, about a strike's forward travel: a plan of a few strikes
    plan = ex.make_plan(prims, (3e-4, 1 - 3e-4, 0.0), world, config, seed=0, goal=near, progress=False)
    assert 1 <= len(plan) <= 6, plan.counts
    robot = SimulatedRobot(world, paper.START, paper.ROBOT_START, np.random.default_rng(1), prims)
    assert robot.scene.config.object_shape == shape
    result = execute_plan(robot, plan, prims, "adjustable", world, np.random.default_rng(2), goal=near)
    assert len(result.steps) == len(plan) and result.time > 0
    assert np.hypot(*(robot.scene.object_pose[:2] - paper.START[:2])) > 0.1  # the strikes moved it


def test_shape_trials_carry_each_shape_through_to_the_summaries():
    sets = [robot_primitive_set("simulated", shape=s) for s in ("cylinder", "star")]
    trials = ex.shape_trials(sets, n_nodes=2000, trials=2, progress=False, columns=("U1+U2",))
    assert [t.shape for t in trials] == ["cylinder", "cylinder", "star", "star"]
    assert {t.preference for t in trials} == {"U1+U2"} and {t.planner for t in trials} == {ex.SHAPE_PLANNER}
    with pytest.raises(TailkitError, match="distinct shapes"):
        ex.shape_trials(sets + sets[:1])
    # Results as a trial reports them (the physics of each shape is run in the test above).
    numbers = {"time": 1.0, "steps": 1, "counts": {}, "replans": 0, "planning_time": 0.0, "collided": False}
    results = [
        ex.TrialResult.of(t, final=paper.GOAL, error=0.0, wall_time=0.0, **numbers | {"time": float(i)})
        for i, t in enumerate(trials)
    ]
    assert [r.shape for r in results] == [t.shape for t in trials]
    summaries = ex.summarize(trials, results)
    assert [(s.shape, s.n, s.time_mean) for s in summaries] == [("cylinder", 2, 0.5), ("star", 2, 2.5)]
    assert "star" in ex.summary_table(summaries)


# --------------------------------------------------------------------------------------------------
# The free-body question for the square
# --------------------------------------------------------------------------------------------------


def test_the_laid_tail_wraps_the_squares_rear():
    config = SimConfig(object_shape="square")
    robot, joints = laid_tail(simulated_system(), config)
    half = np.pi * simulated_system().r / 4  # the square's half side (perimeter 2 pi r)
    gap = np.hypot(*np.maximum(np.abs(joints) - half, 0.0).T)  # each joint's distance from the square
    assert np.all(gap >= config.link_radius + 0.001 - 1e-6)  # never on or in it
    assert np.sum(gap < config.link_radius + 0.002) >= 4  # but laid round it
    assert robot[1] == pytest.approx(-(half + config.link_radius + 0.001))
    assert joints[-1, 1] > 0 and joints[-1, 0] > 0


def test_the_square_is_a_pulley_that_slips_early_and_turns_less_than_eq8():
    cylinder = pulley_experiment(simulated_system())
    square = pulley_experiment(simulated_system(), SimConfig(object_shape="square"))
    assert square.l_min == cylinder.l_min  # the analysis sees only the wrap angle (pi for both)
    assert square.ratio() == pytest.approx(0.5, abs=0.05)  # measured 0.540 (cylinder 0.507)
    assert square.slip_onset() < 0.75 * square.l_min  # measured 0.131 m against 0.201 m (cylinder 0.158)
    # Eq. 8 turns the object 2d/r (26.7 rad/m): the square turns 10.6 rad/m and the cylinder 11.7 rad/m,
    # since a sliding object's floor friction barely resists turning (the limit surface, tailkit.sim.scene).
    assert 0.2 < square.turn_rate() * simulated_system().r / 2 < 0.6
    assert 0.2 < cylinder.turn_rate() * simulated_system().r / 2 < 0.6


def test_the_record_and_table_of_the_shape_experiment():
    record = json.loads((DATA / "shape_experiments.json").read_text())["shapes"]
    cases = [(s["shape"], s["preference"]) for s in record["summaries"]]
    columns = list(dict.fromkeys(c for _, c in cases))  # the committed record: `--columns U1+U2`
    assert "U1+U2" in columns and set(columns) <= set(ex.SHAPE_COLUMNS)
    assert cases == [(shape, column) for shape in OBJECT_SHAPES for column in columns]
    assert all(s["n"] + s["failures"] >= paper.TRIALS for s in record["summaries"])
    assert set(record["models"]) == set(record["u0"]) == set(record["free_body"]) == set(OBJECT_SHAPES)
    text = ex.shape_table(record)
    assert all(shape in text for shape in OBJECT_SHAPES) and "Eq. 8" in text


def test_models_save_and_load_their_shape(tmp_path):
    star = load_sim_models(shape="star")
    path = save_models(tmp_path / "s.json", star, "copy")
    assert load_models(path).shape == "star"
    assert PrimitiveSet(simulated_system(), load_models(path)).models.shape == "star"


def test_cli_shape_experiment_columns_are_fig9_columns(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["experiments", "--figures", "shapes", "--columns", "U3-only"])
    assert exc.value.code == 2
    assert "invalid choice: 'U3-only'" in capsys.readouterr().err
