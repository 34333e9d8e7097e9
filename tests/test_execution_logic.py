"""Closed-loop execution logic on the physics-free `ScriptedRobot` (fast: no pymunk)."""

import numpy as np
import pytest

import tailkit as tk
import tailkit.execution as ex
from tailkit.angles import wrap_to_pi
from tailkit.planning.search import GOAL_REGION
from tailkit.testing import ScriptedRobot, fast_mode

PS = tk.PrimitiveSet.paper()
WORLD = tk.World.paper()


@pytest.fixture(scope="module")
def plan():
    config = tk.PlannerConfig(n_nodes=3000, n_particles=16, directions=(-1,))
    tree = tk.grow_tree(tk.paper.START, WORLD, PS, config, np.random.default_rng(3), progress=False)
    return tk.Search(tree, tk.paper.GOAL).plan([2e-4, 1 - 2e-4, 0.0])


@pytest.mark.parametrize("planner", ["simple", "adjustable"])
def test_a_robot_that_moves_by_the_mean_ends_where_the_plan_predicts(plan, planner):
    robot = ScriptedRobot(PS, plan.states[0], plan.robots[0])
    result = tk.execute_plan(robot, plan, PS, planner, WORLD)
    assert [s.command.primitive for s in result.steps] == list(plan.kinds)
    np.testing.assert_allclose(robot.object_pose[:2], plan.states[-1][:2], atol=1e-9)
    np.testing.assert_allclose(wrap_to_pi(robot.object_pose[2] - plan.states[-1][2]), 0.0, atol=1e-9)
    # On the predicted states the adjustable planner's re-aimed phi is the tree's own phi.
    np.testing.assert_allclose(wrap_to_pi([s.command.phi for s in result.steps] - plan.phis), 0.0, atol=1e-9)
    assert result.time == pytest.approx(plan.time, rel=1e-9) and robot.stops == 0


def test_every_motion_replanning_grows_no_tree_after_arriving(plan, monkeypatch):
    grown = []

    def counting(*args, **kw):
        grown.append(1)
        return tk.grow_tree(*args, **kw)

    monkeypatch.setattr(ex, "grow_tree", counting)
    robot = ScriptedRobot(PS, plan.states[0], plan.robots[0])
    settings = ex.ClosedLoopSettings(replan_nodes=1500, replan_particles=8, goal_term="final")
    result = tk.execute_plan(robot, plan, PS, "replanning", WORLD, np.random.default_rng(0), settings)
    assert GOAL_REGION.contains(robot.object_pose[None], plan.states[-1])[0]
    # One tree after every motion but the last, which landed in the goal region.
    assert len(grown) == len(result.steps) - 1 and result.replans <= len(grown)


def test_the_commands_carry_u0s_distance(plan):
    robot = ScriptedRobot(PS, plan.states[0], plan.robots[0])
    tk.execute_plan(robot, plan, PS, "simple", WORLD)
    assert robot.commands == list(plan.commands)
    assert all((c.d is not None) == (c.primitive is tk.Primitive.U0) for c in robot.commands)


def test_a_fault_stops_the_robot_and_keeps_the_steps_done(plan):
    robot = ScriptedRobot(PS, plan.states[0], plan.robots[0])
    real = robot.execute

    def flaky(command):
        if len(robot.commands) == 1:
            raise RuntimeError("wheel slipped")
        return real(command)

    robot.execute = flaky
    with pytest.raises(tk.ExecutionInterrupted, match="wheel slipped") as info:
        tk.execute_plan(robot, plan, PS, "simple", WORLD)
    assert len(info.value.result.steps) == 1 and robot.stops == 1


def test_fast_mode_follows_the_environment(monkeypatch):
    monkeypatch.setenv("TAILKIT_FAST", "1")
    assert fast_mode()
    monkeypatch.setenv("TAILKIT_FAST", "0")
    assert not fast_mode()
