"""Execution under faults (fault handling): a fault-injecting wrapper round any Robot feeds execution NaN or
out-of-arena observations, bad durations and a failing stop(); impossible simulated states; and the
minor input checks (directions, numpy scalars, start at the goal).

Most tests wrap `tailkit.testing.ScriptedRobot`, which moves the object by the models' means (no physics,
so a test takes milliseconds); one wraps the simulated robot.
"""

import math

import numpy as np
import pytest

from tailkit.errors import TailkitError
from tailkit.execution import PLANNERS, ClosedLoopSettings, ExecutionInterrupted, execute_plan
from tailkit.motion_models import Primitive
from tailkit.paper import GOAL, ROBOT_START, START
from tailkit.planning.rrt import PlannerConfig, grow_tree
from tailkit.planning.search import Search
from tailkit.primitives import PrimitiveSet
from tailkit.robot import Observation
from tailkit.sim.robot import SimulatedRobot, simulated_primitive_set
from tailkit.sim.scene import SimConfig
from tailkit.system import TailSystem
from tailkit.testing import ScriptedRobot
from tailkit.world import Circle, World

PRIMS = PrimitiveSet.paper()
WORLD = World.paper()
CONFIG = PlannerConfig(n_nodes=4000, n_particles=16, directions=(-1,), allowed=(Primitive.U2,))
ALPHA = (3e-4, 1 - 3e-4, 0.0)
SETTINGS = ClosedLoopSettings(replan_distance=0.5, max_replans=1, replan_nodes=500, replan_particles=4)


@pytest.fixture(scope="module")
def plan():
    tree = grow_tree(START, WORLD, PRIMS, CONFIG, np.random.default_rng(0), robot_start=ROBOT_START, progress=False)
    p = Search(tree, GOAL).plan(ALPHA)
    assert len(p) >= 3
    return p


class Faulty:
    """Wraps any Robot and injects faults: a changed k-th observation, k-th duration or a failing stop()."""

    def __init__(self, robot, observation=None, duration=None, stop_error=None):
        self.robot, self.observation, self.duration, self.stop_error = robot, observation, duration, stop_error
        self.observed = self.executed = self.stops = 0

    def observe(self) -> Observation:
        obs = self.robot.observe()
        k, self.observed = self.observed, self.observed + 1
        return self.observation(k, obs) if self.observation else obs

    def execute(self, *args, **kwargs):
        d = self.robot.execute(*args, **kwargs)
        k, self.executed = self.executed, self.executed + 1
        return self.duration(k, d) if self.duration else d

    def stop(self) -> None:
        self.stops += 1
        self.robot.stop()
        if self.stop_error is not None:
            raise self.stop_error


def _scripted() -> ScriptedRobot:
    return ScriptedRobot(PRIMS, START, ROBOT_START)


def at(k, object_pose=None, robot_pose=None):
    """An observation fault: from the k-th observation on, replace the object's and/or the robot's pose."""

    def change(i, obs):
        if i < k:
            return obs
        obj = obs.object_pose if object_pose is None else np.asarray(object_pose, dtype=float)
        rob = obs.robot_pose if robot_pose is None else np.asarray(robot_pose, dtype=float)
        return Observation(obj, rob, obs.time)

    return change


def _run(robot, plan, planner="adjustable"):
    return execute_plan(robot, plan, PRIMS, planner, WORLD, np.random.default_rng(1), SETTINGS)


def test_scripted_robot_runs_the_whole_plan(plan):
    """Without faults the wrapper changes nothing: the open-loop planners run the plan step by step."""
    for planner in ("simple", "adjustable"):
        result = _run(Faulty(_scripted()), plan, planner)
        assert len(result.steps) == len(plan)
        assert result.time == pytest.approx(plan.time)


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize(
    ("fault", "message"),
    [
        (at(0, object_pose=(np.nan, 1.0, 0.0)), r"finite"),
        (at(1, object_pose=(np.nan, np.nan, np.nan)), r"finite"),
        (at(1, robot_pose=(0.0, np.inf, 0.0)), r"finite"),
        (at(1, object_pose=(4.0, 3.5, 0.0)), r"outside the arena"),
        (at(2, robot_pose=(-3.0, 0.0, 0.0)), r"outside the arena"),
        (at(1, object_pose=(0.0, 0.0)), r"pose"),
    ],
    ids=["nan-start", "nan-object", "inf-robot", "object-left", "robot-left", "short-pose"],
)
def test_bad_observation_stops_the_robot_and_keeps_the_partial_result(plan, planner, fault, message):
    robot = Faulty(_scripted(), observation=fault)
    with pytest.raises(ExecutionInterrupted, match=message) as info:
        _run(robot, plan, planner)
    k = robot.observed - 1  # the faulty observation was the last one
    assert robot.stops == 1 and robot.executed == k  # stopped at once: no primitive after it
    result = info.value.result
    assert len(result.steps) == k
    # The last good observation, or NaN when there was none.
    assert np.all(np.isfinite(result.final_observed)) == (k > 0)


@pytest.mark.parametrize("bad", [-90.0, math.nan, math.inf, "2.5", None, True], ids=repr)
def test_bad_duration_is_rejected_at_once(plan, bad):
    robot = Faulty(_scripted(), duration=lambda k, d: bad if k == 1 else d)
    with pytest.raises(ExecutionInterrupted, match=r"duration") as info:
        _run(robot, plan)
    assert robot.executed == 2 and robot.stops == 1
    result = info.value.result
    assert len(result.steps) == 1 and math.isfinite(result.time) and result.time > 0


def test_numpy_durations_are_numbers(plan):
    robot = Faulty(_scripted(), duration=lambda k, d: np.float32(d))
    result = _run(robot, plan)
    assert result.time == pytest.approx(plan.time, rel=1e-6)


def test_failing_stop_keeps_the_original_fault_and_the_partial_result(plan):
    robot = Faulty(_scripted(), observation=at(2, object_pose=(np.nan, 0, 0)), stop_error=RuntimeError("e-stop relay"))
    with pytest.raises(ExecutionInterrupted, match=r"finite") as info:
        _run(robot, plan)
    exc = info.value
    assert len(exc.result.steps) == 2
    assert isinstance(exc.stop_error, RuntimeError) and "e-stop relay" in str(exc.stop_error)
    assert "stop" in str(exc) and "e-stop relay" in str(exc)


def test_failing_stop_after_a_robot_error_keeps_that_error(plan):
    class Broken(ScriptedRobot):
        def execute(self, command):
            if self.commands:
                raise ConnectionError("radio link lost")
            return super().execute(command)

    robot = Faulty(Broken(PRIMS, START, ROBOT_START), stop_error=OSError("stop failed too"))
    with pytest.raises(ExecutionInterrupted, match="radio link lost") as info:
        _run(robot, plan)
    assert isinstance(info.value.__cause__, ConnectionError)
    assert isinstance(info.value.stop_error, OSError)
    assert len(info.value.result.steps) == 1


def test_simulated_robot_with_an_injected_nan_stops_at_once():
    prims = simulated_primitive_set()
    tree = grow_tree(START, WORLD, prims, CONFIG, np.random.default_rng(0), robot_start=ROBOT_START, progress=False)
    p = Search(tree, GOAL).plan(ALPHA)
    sim = SimulatedRobot(WORLD, START, ROBOT_START, np.random.default_rng(0), prims)
    robot = Faulty(sim, observation=at(1, object_pose=(np.nan, 0.0, 0.0)))
    with pytest.raises(ExecutionInterrupted, match="finite") as info:
        execute_plan(robot, p, prims, "simple", WORLD)
    assert len(sim.runs) == 1 and len(info.value.result.steps) == 1


# --------------------------------------------------------------------------------------------------
# Impossible simulated states
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("world", "obj", "robot", "message"),
    [
        (WORLD, (4.0, 0.0, 0.0), (-1.6, 1.0, 0.0), r"object.*arena"),
        (WORLD, (2.57, 0.0, 0.0), (-1.6, 1.0, 0.0), r"object.*arena"),  # its disc crosses the wall
        (WORLD.with_obstacles(Circle((0.0, 0.0), 0.3)), (0.1, 0.0, 0.0), (-1.6, 1.0, 0.0), r"object.*obstacle"),
        (WORLD, (-1.0, 1.0, 0.0), (-1.05, 1.0, 0.0), r"overlap"),
        (WORLD, (-1.0, 1.0, 0.0), (-1.0, 1.18, -1.57), r"overlap"),
        (WORLD, (-1.0, 1.0, 0.0), (3.0, 1.0, 0.0), r"robot.*arena"),
    ],
    ids=["object-out", "object-crosses-wall", "object-in-obstacle", "robot-on-object", "robot-touches", "robot-out"],
)
def test_impossible_simulated_states_are_refused(world, obj, robot, message):
    with pytest.raises(TailkitError, match=message):
        SimulatedRobot(world, obj, robot, np.random.default_rng(0))


def test_robot_clear_of_the_object_is_fine():
    SimulatedRobot(WORLD, START, ROBOT_START, np.random.default_rng(0))
    SimulatedRobot(WORLD, (-1.0, 1.0, 0.0), (-1.0, 1.24, -1.57), np.random.default_rng(0))


@pytest.mark.parametrize(
    "kw",
    [
        {"robot_size": (-0.25, 0.15)},
        {"robot_size": (0.25, 0.0)},
        {"robot_size": (0.25, float("nan"))},
        {"robot_size": (0.25,)},
        {"robot_size": "big"},
        {"link_radius": -0.006},
        {"link_radius": 0.0},
    ],
    ids=repr,
)
def test_sim_config_refuses_impossible_bodies(kw):
    with pytest.raises(TailkitError, match=next(iter(kw))):
        SimConfig(**kw)


def test_grow_tree_refuses_a_robot_start_on_the_object():
    cfg = PlannerConfig(n_nodes=100, n_particles=4)
    with pytest.raises(TailkitError, match=r"robot start.*object"):
        grow_tree(START, WORLD, PRIMS, cfg, np.random.default_rng(0), robot_start=START, progress=False)
    with pytest.raises(TailkitError, match=r"robot start.*object"):
        grow_tree(START, WORLD, PRIMS, cfg, np.random.default_rng(0), robot_start=(-1.1, 1.0, 0.0), progress=False)


# --------------------------------------------------------------------------------------------------
# Minor input checks
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("directions", [(1.9,), (-1, 0.5), (True,), ("1",)], ids=repr)
def test_directions_are_not_coerced(directions):
    with pytest.raises(TailkitError, match="directions"):
        PlannerConfig(directions=directions)


def test_integer_valued_directions_are_accepted():
    assert PlannerConfig(directions=(np.int64(-1), 1.0)).directions == (-1, 1)


def test_numpy_scalars_are_real_numbers_for_the_system():
    p = TailSystem.paper()
    s = TailSystem(**{k: np.float32(v) for k, v in vars(p).items()})
    assert type(s.M_o) is float and s.M_o == pytest.approx(0.030)
    assert TailSystem.paper().replace(M_o=np.int64(1)).M_o == 1.0
    with pytest.raises(TailkitError):
        TailSystem.paper().replace(M_o=np.bool_(True))
    with pytest.raises(TailkitError):
        TailSystem.paper().replace(M_o=np.float32("nan"))


def test_start_at_the_goal_is_an_empty_plan(plan):
    tree = grow_tree(START, WORLD, PRIMS, CONFIG, np.random.default_rng(0), robot_start=ROBOT_START, progress=False)
    empty = Search(tree, START).plan(ALPHA)
    assert len(empty) == 0 and empty.time == 0.0 and empty.states.shape == (1, 3)
    robot = Faulty(_scripted())
    result = _run(robot, empty)
    assert robot.executed == 0 and len(result.steps) == 0
