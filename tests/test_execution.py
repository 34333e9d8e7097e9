"""Closed-loop execution (Sec. VI-B) on the simulated robot: the Robot interface, the tracker, the three
planners, their errors and what a failure mid-plan leaves behind.

One small U2 plan (a 4000-vertex tree, about 0.3 s) from the paper's start to its goal serves every test.
"""

from dataclasses import replace

import numpy as np
import pytest

from tailkit import TailkitError
from tailkit.angles import wrap_to_pi
from tailkit.command import Command
from tailkit.errors import PlanningError
from tailkit.execution import (
    PLANNERS,
    ClosedLoopSettings,
    ExecutionInterrupted,
    ExecutionResult,
    execute_plan,
    final_error,
)
from tailkit.motion_models import Primitive, aim
from tailkit.paper import GOAL, ROBOT_START, START
from tailkit.planning.rrt import PlannerConfig, grow_tree
from tailkit.planning.search import GOAL_REGION, Search
from tailkit.primitives import PrimitiveSet
from tailkit.robot import TRACKER_ERROR, TRACKER_HEADING_ERROR, Observation, Robot
from tailkit.sim.robot import SimulatedRobot, load_sim_models, simulated_primitive_set
from tailkit.world import Circle, World

PRIMS = simulated_primitive_set(load_sim_models())
WORLD = World.paper()
CONFIG = PlannerConfig(n_nodes=4000, n_particles=16, directions=(-1,), allowed=(Primitive.U2,))
ALPHA = (3e-4, 1 - 3e-4, 0.0)
REPLAN = ClosedLoopSettings(replan_distance=0.01, max_replans=1, replan_nodes=2000, replan_particles=8)


@pytest.fixture(scope="module")
def plan():
    tree = grow_tree(START, WORLD, PRIMS, CONFIG, np.random.default_rng(0), robot_start=ROBOT_START, progress=False)
    return Search(tree, GOAL).plan(ALPHA)


def _robot(seed=1, obj=START, **kw) -> SimulatedRobot:
    return SimulatedRobot(WORLD, obj, ROBOT_START, np.random.default_rng(seed), PRIMS, **kw)


@pytest.fixture(scope="module")
def executed(plan) -> dict[str, tuple[SimulatedRobot, ExecutionResult]]:
    """Each planner run once on its own robot (same tracker seed)."""
    out = {}
    for planner in PLANNERS:
        robot = _robot(seed=1)
        result = execute_plan(
            robot, plan, PRIMS, planner, WORLD, np.random.default_rng(2), REPLAN, replan_config=CONFIG
        )
        out[planner] = (robot, result)
    return out


def _same_angle(a, b, atol=1e-9) -> bool:
    return bool(np.all(np.abs(wrap_to_pi(np.asarray(a) - np.asarray(b))) <= atol))


# --------------------------------------------------------------------------------------------------
# The robot and its tracker
# --------------------------------------------------------------------------------------------------


def test_simulated_robot_is_a_robot():
    assert isinstance(_robot(), Robot)

    class NoStop:
        def observe(self): ...

        def execute(self, primitive, phi, direction=1, d=None): ...

    assert not isinstance(NoStop(), Robot)


def test_tracker_errs_within_its_bounds_and_spreads():
    robot = _robot(seed=3)
    true_obj, true_rob = robot.scene.object_pose, robot.scene.robot_pose
    obs = [robot.observe() for _ in range(4000)]
    assert all(isinstance(o, Observation) and o.time == robot.scene.time for o in obs)
    err = np.array([np.r_[o.object_pose - true_obj, o.robot_pose - true_rob] for o in obs])
    bound = np.array([TRACKER_ERROR, TRACKER_ERROR, TRACKER_HEADING_ERROR] * 2)
    assert np.all(np.abs(err) <= bound)
    # Uniform +-e: standard deviation e / sqrt(3), mean 0; the six errors are independent.
    np.testing.assert_allclose(err.std(axis=0), bound / np.sqrt(3), rtol=0.06)
    assert np.all(np.abs(err.mean(axis=0)) < 0.05 * bound)
    corr = np.corrcoef(err.T) - np.eye(6)
    assert np.max(np.abs(corr)) < 0.1
    assert np.all(np.abs(err).max(axis=0) > 0.95 * bound)  # the whole interval is used


def test_perfect_tracker_sees_the_truth():
    robot = _robot(tracker_error=0.0, heading_error=0.0)
    o = robot.observe()
    np.testing.assert_array_equal(o.object_pose, robot.scene.object_pose)
    np.testing.assert_array_equal(o.robot_pose, robot.scene.robot_pose)


def test_same_seed_same_observations():
    a, b = _robot(seed=7), _robot(seed=7)
    for _ in range(3):
        np.testing.assert_array_equal(a.observe().object_pose, b.observe().object_pose)
    assert not np.array_equal(_robot(seed=8).observe().object_pose, _robot(seed=7).observe().object_pose)


def test_execute_plans_from_the_latest_observation(monkeypatch):
    robot = _robot(seed=4)
    believed = []

    class FakeRun:
        duration = 2.5

    def fake(command, believed_object):
        believed.append(np.array(believed_object))
        return FakeRun()

    monkeypatch.setattr(robot.driver, "execute", fake)
    o = robot.observe()
    assert robot.execute(Command(Primitive.U1, 0.3, -1)) == 2.5
    np.testing.assert_array_equal(believed[0], o.object_pose)
    robot.execute(Command(Primitive.U1, 0.3, -1))  # no observation in between: it observes afresh
    assert not np.array_equal(believed[1], o.object_pose)
    assert np.all(np.abs(believed[1] - robot.scene.object_pose) <= [TRACKER_ERROR, TRACKER_ERROR, 0.05])
    assert len(robot.runs) == 2


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"tracker_error": -0.01}, "tracker_error must be finite and >= 0"),
        ({"heading_error": np.nan}, "heading_error must be finite and >= 0"),
    ],
)
def test_bad_tracker_settings_raise(kwargs, message):
    with pytest.raises(TailkitError, match=message):
        _robot(**kwargs)


def test_robot_needs_a_generator():
    with pytest.raises(TailkitError, match="rng must be a numpy.random.Generator"):
        SimulatedRobot(WORLD, START, ROBOT_START, 0, PRIMS)  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------------
# The three planners
# --------------------------------------------------------------------------------------------------


def test_the_fixture_plan(plan):
    assert 3 <= len(plan) <= 8 and set(plan.kinds) == {Primitive.U2}
    np.testing.assert_allclose(plan.states[0], START)
    assert GOAL_REGION.contains(plan.states[-1], GOAL)


@pytest.mark.parametrize("planner", PLANNERS)
def test_every_planner_executes_the_plan(executed, plan, planner):
    robot, result = executed[planner]
    assert isinstance(result, ExecutionResult) and result.planner == planner
    np.testing.assert_array_equal(result.goal, plan.states[-1])
    assert len(result.steps) >= 1 and len(result.steps) == len(robot.runs)
    for step, run in zip(result.steps, robot.runs, strict=True):
        assert step.command == run.command and step.command.direction == -1
        assert step.duration == run.duration > 0
    assert result.time == pytest.approx(sum(r.duration for r in robot.runs), rel=1e-12)
    assert sum(result.counts.values()) == len(result.steps)
    assert result.plans[0] is plan
    # The final observation is the tracker's view of where the object lies.
    true_final = robot.scene.object_pose
    assert np.all(np.abs(result.final_observed[:2] - true_final[:2]) <= TRACKER_ERROR)
    assert final_error(result, true_final) == pytest.approx(np.hypot(*(true_final[:2] - plan.states[-1, :2])))
    assert final_error(result) == pytest.approx(np.hypot(*(result.final_observed[:2] - plan.states[-1, :2])))


def test_simple_commands_the_plans_own_phis(executed, plan):
    _, result = executed["simple"]
    assert len(result.steps) == len(plan) and result.replans == 0 and result.planning_time == 0.0
    np.testing.assert_array_equal([s.command.phi for s in result.steps], plan.phis)
    np.testing.assert_array_equal([s.predicted for s in result.steps], plan.states[:-1])
    assert [s.command.primitive for s in result.steps] == list(plan.kinds)


def test_adjustable_re_aims_from_each_observation(executed, plan):
    _, result = executed["adjustable"]
    assert len(result.steps) == len(plan) and result.replans == 0 and len(result.plans) == 1
    for i, s in enumerate(result.steps):
        mean = PRIMS.model(s.command.primitive).mean
        assert _same_angle(s.command.phi, aim(mean, s.command.direction, s.observed[:2], plan.states[i + 1, :2]))
    # The observed object is never exactly where the plan predicted it, so the phis differ.
    diff = np.abs(wrap_to_pi(np.array([s.command.phi for s in result.steps]) - plan.phis))
    assert np.all(diff > 1e-6), diff


def test_adjustable_with_a_perfect_tracker_starts_with_the_plans_phi(plan):
    """From exactly the predicted start, aiming at the next predicted state gives back the tree's phi."""
    robot = _robot(tracker_error=0.0, heading_error=0.0)
    result = execute_plan(robot, plan, PRIMS, "adjustable", WORLD, settings=ClosedLoopSettings(max_steps=1))
    assert len(result.steps) == 1
    assert _same_angle(result.steps[0].command.phi, plan.phis[0], atol=1e-9)
    np.testing.assert_array_equal(result.steps[0].observed, START)


def test_replanning_replans_once_from_the_observed_state(executed, plan):
    _, result = executed["replanning"]
    assert result.replans == 1 and len(result.plans) == 2
    new = result.plans[1]
    assert new is not plan and result.planning_time > 0
    # The first observation was off the plan (tracker error > 1 cm), so the new plan starts there.
    np.testing.assert_allclose(new.states[0, :2], result.steps[0].observed[:2], atol=1e-12)
    np.testing.assert_allclose(new.states[-1, :2], plan.states[-1, :2], atol=GOAL_REGION.radius)
    assert GOAL_REGION.contains(new.states[-1], plan.states[-1])
    assert len(result.steps) == len(new)
    for i, s in enumerate(result.steps):
        assert s.command.primitive is new.kinds[i]
        np.testing.assert_array_equal(s.predicted, new.states[i])
        assert _same_angle(
            s.command.phi,
            aim(PRIMS.model(s.command.primitive).mean, s.command.direction, s.observed[:2], new.states[i + 1, :2]),
        )


def test_max_steps_bounds_a_run(plan):
    result = execute_plan(_robot(), plan, PRIMS, "simple", WORLD, settings=ClosedLoopSettings(max_steps=2))
    assert len(result.steps) == 2
    np.testing.assert_array_equal([s.command.phi for s in result.steps], plan.phis[:2])


# --------------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------------


def test_unknown_planner_names_the_allowed_ones(plan):
    robot = _robot()
    with pytest.raises(TailkitError, match=r"planner must be one of \('simple', 'adjustable', 'replanning'\)"):
        execute_plan(robot, plan, PRIMS, "greedy", WORLD)
    assert robot.runs == [] and robot.scene.time == 0.0


def test_a_plan_through_an_obstacle_does_not_fit_the_world(plan):
    # An obstacle on the plan's second predicted state (the first the object is moved to).
    world = WORLD.with_obstacles(Circle(tuple(plan.states[1, :2]), 0.1))
    inside = np.flatnonzero(~world.discs_free(plan.states[:, :2], PRIMS.system.r))
    assert inside.size and inside[0] >= 1
    robot = SimulatedRobot(world, START, ROBOT_START, np.random.default_rng(0), PRIMS)
    with pytest.raises(PlanningError, match=rf"does not fit this world: its state {inside[0]} at"):
        execute_plan(robot, plan, PRIMS, "adjustable", world)
    assert robot.runs == []


def test_a_plan_from_a_bigger_world_does_not_fit(plan):
    small = World(width=1.5, height=1.5)
    robot = SimulatedRobot(small, (0.0, 0.0, 0.0), (-0.5, 0.0, 0.0), np.random.default_rng(0), PRIMS)
    with pytest.raises(PlanningError, match=r"does not fit this world.*outside the arena x in \[-0.75, 0.75\]"):
        execute_plan(robot, plan, PRIMS, "simple", small)


def test_a_plan_whose_transition_crosses_an_obstacle_does_not_fit(plan):
    mid = 0.5 * (plan.states[0, :2] + plan.states[1, :2])
    world = WORLD.with_obstacles(Circle(tuple(mid), 0.05))
    assert world.discs_free(plan.states[:, :2], PRIMS.system.r).all()  # every state is free...
    assert not world.segments_free(plan.states[0, :2], plan.states[1, :2], clearance=PRIMS.system.r)  # ...edge 0 not
    robot = SimulatedRobot(world, START, ROBOT_START, np.random.default_rng(0), PRIMS)
    with pytest.raises(PlanningError, match="does not fit this world"):
        execute_plan(robot, plan, PRIMS, "simple", world, settings=ClosedLoopSettings(max_steps=1))


def test_object_away_from_the_plans_start_raises(plan):
    robot = _robot(obj=(0.5, 0.5, 0.0))
    with pytest.raises(PlanningError, match=r"the plan starts at \[-1.0, 1.0\] m but the object is observed at"):
        execute_plan(robot, plan, PRIMS, "simple", WORLD)
    assert robot.runs == []
    # Within the start tolerance it runs.
    near = execute_plan(
        _robot(obj=(-0.95, 1.0, 0.0)), plan, PRIMS, "simple", WORLD, settings=ClosedLoopSettings(max_steps=1)
    )
    assert len(near.steps) == 1


def test_replanning_needs_a_generator(plan):
    robot = _robot()
    with pytest.raises(TailkitError, match="replanning planner needs rng"):
        execute_plan(robot, plan, PRIMS, "replanning", WORLD)
    assert robot.runs == []


def test_plan_must_be_a_plan():
    with pytest.raises(TailkitError, match="plan must be a tailkit.planning.search.Plan"):
        execute_plan(_robot(), "plan", PRIMS)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "kwargs",
    [
        {"replan_distance": 0.0},
        {"start_tolerance": np.nan},
        {"max_replans": -1},
        {"max_replans": 1.5},
        {"replan_nodes": 1},
        {"replan_particles": 0},
        {"max_steps": True},
    ],
)
def test_bad_execution_settings_raise(kwargs):
    with pytest.raises(TailkitError, match=next(iter(kwargs))):
        ClosedLoopSettings(**kwargs)


# --------------------------------------------------------------------------------------------------
# A failure mid-plan
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_a_failure_mid_plan_stops_the_robot_and_keeps_the_runs(plan, monkeypatch, error):
    robot = _robot(seed=5)
    real, calls, stops = robot.driver.execute, [], []
    real_stop = robot.stop

    def failing(*args, **kwargs):
        calls.append(args)
        if len(calls) == 2:
            robot.scene.robot.velocity = (0.3, 0.1)  # it fails while driving
            robot.scene.robot.angular_velocity = 0.5
            raise error("motor fault")
        return real(*args, **kwargs)

    monkeypatch.setattr(robot.driver, "execute", failing)
    monkeypatch.setattr(robot, "stop", lambda: (stops.append(1), real_stop()))
    # An error comes back as ExecutionInterrupted holding the steps done; an interrupt passes unchanged.
    expected = error if error is KeyboardInterrupt else ExecutionInterrupted
    with pytest.raises(expected, match="motor fault") as info:
        execute_plan(robot, plan, PRIMS, "simple", WORLD)
    if expected is ExecutionInterrupted:
        assert isinstance(info.value.__cause__, RuntimeError)
        assert len(info.value.result.steps) == 1 and info.value.result.steps[0].command.phi == plan.phis[0]
    assert len(calls) == 2 and stops == [1]
    assert tuple(robot.scene.robot.velocity) == (0.0, 0.0) and robot.scene.robot.angular_velocity == 0.0
    assert len(robot.runs) == 1  # the finished first primitive is kept
    assert robot.runs[0].command == plan.commands[0]
    assert len(robot.trajectory) > 0


def test_replaced_plan_states_are_checked_too(plan):
    """A plan edited so that one state leaves the arena is refused before anything moves."""
    states = plan.states.copy()
    states[-1, :2] = (3.0, 0.0)
    robot = _robot()
    with pytest.raises(PlanningError, match=rf"its state {len(plan)} at \[3.0, 0.0\] m"):
        execute_plan(robot, replace(plan, states=states), PRIMS, "simple", WORLD)
    assert robot.runs == []


# --------------------------------------------------------------------------------------------------
# One robot geometry for planner and physics: plans from the paper's models execute on the simulated robot as planned
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kind", "goal_offset"), [(Primitive.U0, (0.45, 0.0, 0.0)), (Primitive.U2, None)], ids=["U0", "U2"]
)
def test_a_plan_from_the_paper_models_executes_on_the_simulated_robot(kind, goal_offset):
    paper = PrimitiveSet.paper()
    goal = GOAL if goal_offset is None else np.asarray(START) + goal_offset
    config = PlannerConfig(n_nodes=3000, n_particles=16, directions=(-1,), allowed=(kind,))
    tree = grow_tree(START, WORLD, paper, config, np.random.default_rng(0), robot_start=ROBOT_START, progress=False)
    plan = Search(tree, goal).plan(ALPHA)
    assert len(plan) >= 1 and set(plan.kinds) == {kind}
    robot = SimulatedRobot(WORLD, START, ROBOT_START, np.random.default_rng(1), paper)
    result = execute_plan(robot, plan, paper, "simple", WORLD)
    # Executed without translation: the commands are the plan's, on the planner's own geometry.
    assert robot.driver.primitive_set is paper
    assert [s.command for s in result.steps] == list(plan.commands)
    for step, run in zip(result.steps, robot.runs, strict=True):
        assert run.duration > 0 and step.command == run.command
    # The robot drove the planned motions from its true pose: the first run's u- starts where it stood.
    assert robot.runs[0].robot_before == pytest.approx(np.asarray(ROBOT_START))
    if kind is Primitive.U2:
        # The strike moves the object towards the goal (the README: 0.65 m a strike along phi).
        start_gap = np.hypot(*(np.asarray(GOAL)[:2] - np.asarray(START)[:2]))
        assert np.hypot(*(robot.scene.object_pose[:2] - np.asarray(GOAL)[:2])) < start_gap - 0.3


def test_replanning_backs_the_robot_off_a_wall(plan):
    """A robot 13 cm from a wall and facing it has no room to turn: no tree grows from where it stands, nor
    from 0.1 or 0.2 m back. Replanning plans from the first pose backed straight up that gives one."""
    from tailkit.execution import _replan

    obj, robot = np.array([0.711, 1.5, -5.11]), np.array([0.3, 2.0, 1.9])
    config = replace(CONFIG, allowed=tuple(Primitive))
    small = replace(config, n_nodes=2000, n_particles=8)
    with pytest.raises(PlanningError, match="stopped growing at 1 vertices"):
        grow_tree(obj, WORLD, PRIMS, small, np.random.default_rng(0), robot_start=robot, progress=False)
    settings = ClosedLoopSettings(replan_nodes=2000, replan_particles=8)
    new = _replan(
        Observation(obj, robot, 0.0),
        np.asarray(GOAL),
        plan,
        WORLD,
        PRIMS,
        np.random.default_rng(0),
        settings,
        GOAL_REGION,
        config,
    )
    assert new is not None
    np.testing.assert_allclose(new.states[0], obj)
    heading = np.array([np.cos(robot[2]), np.sin(robot[2])])
    np.testing.assert_allclose(new.robots[0][:2], robot[:2] - 0.3 * heading, atol=1e-9)  # the first that grows


def test_an_object_touching_a_wall_is_planned_from_just_inside():
    """An object struck against a wall lies closer to it than its radius allows a tree to start; replanning
    moves it inside by what that takes (a few mm), never by more than the tracker's error."""
    from tailkit.execution import inside_walls
    from tailkit.planning.rrt import check_pose_free

    obj, r = np.array([0.711, 2.060, -5.11]), PRIMS.system.r
    with pytest.raises(TailkitError, match="within"):
        check_pose_free(WORLD, obj, r, "object")
    moved = inside_walls(WORLD, obj, r, TRACKER_ERROR)
    check_pose_free(WORLD, moved, r, "object")
    assert 0 < obj[1] - moved[1] < 0.01 and moved[0] == obj[0] and moved[2] == obj[2]
    beyond = obj + [0.0, 0.2, 0.0]  # 0.2 m into the wall: no tracker puts it there
    np.testing.assert_array_equal(inside_walls(WORLD, beyond, r, TRACKER_ERROR), beyond)
