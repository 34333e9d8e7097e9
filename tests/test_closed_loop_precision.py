"""Sec. VI-B on the varying simulated robot: adjusting phi before every primitive (the adjustable planner)
ends more precisely than executing the same plan open loop (the simple planner's fixed phi), as Fig. 9.

The start and goal are used by no other test. The robot's floor, speed and path tracking vary from trial
to trial (`tailkit.sim.variability`), so an open-loop plan drifts and adjustment has something to correct.
Measured with 10 trials each (README), simple against adjustable mean final error: 0.127 against 0.091 m to
the goal (0, 0), 0.174 against 0.107 m to (-0.3, -0.6), 0.091 against 0.075 m to (0.3, 0.4).
"""

import numpy as np
import pytest

from tailkit.execution import execute_plan, final_error
from tailkit.motion_models import Primitive
from tailkit.planning.rrt import PlannerConfig, grow_tree
from tailkit.planning.search import Search
from tailkit.sim.robot import SimulatedRobot, load_sim_models, simulated_primitive_set
from tailkit.world import World

PRIMS = simulated_primitive_set(load_sim_models())
WORLD = World.paper()
START, ROBOT_START, GOAL = (0.6, -0.5, 0.0), (0.6, 0.6, -np.pi / 2), np.array([-0.3, -0.6, 0.0])
CONFIG = PlannerConfig(n_nodes=3000, n_particles=16, directions=(-1,), allowed=(Primitive.U1,))
TRIALS = 6


@pytest.mark.slow
def test_adjustable_is_more_precise_than_the_same_plan_open_loop():
    tree = grow_tree(START, WORLD, PRIMS, CONFIG, np.random.default_rng(0), robot_start=ROBOT_START, progress=False)
    plan = Search(tree, GOAL).plan((3e-4, 1 - 3e-4, 0.0))
    errors, finals = {}, {}
    for planner in ("simple", "adjustable"):
        errors[planner], finals[planner] = [], []
        for k in range(TRIALS):
            robot = SimulatedRobot(WORLD, START, ROBOT_START, np.random.default_rng(100 + k), PRIMS)
            result = execute_plan(robot, plan, PRIMS, planner, WORLD, goal=GOAL)
            errors[planner].append(final_error(result, robot.scene.object_pose))
            finals[planner].append(robot.scene.object_pose[:2])
    spread = {p: float(np.sqrt(np.mean(np.sum((f - np.mean(f, axis=0)) ** 2, axis=1)))) for p, f in finals.items()}
    assert np.mean(errors["adjustable"]) < np.mean(errors["simple"]), errors
    assert spread["adjustable"] < spread["simple"], spread
