"""tailkit: manipulating objects with a compliant, unactuated robot tail.

An implementation of Kim & Shell, "Using a compliant, unactuated tail to manipulate objects".
SI units throughout (m, s, kg, rad); poses are (x, y, theta).

The names a notebook needs, in one place::

    import tailkit as tk
    primitive_set = tk.PrimitiveSet.paper()
    tree = tk.grow_tree(tk.paper.START, tk.World.paper(), primitive_set, tk.PlannerConfig(n_nodes=20_000), rng)
    plan = tk.Search(tree, tk.paper.GOAL).plan([2e-4, 1 - 2e-4, 0.0])

Each name is loaded on first use, so ``import tailkit`` itself takes milliseconds, and `tailkit.sim` (the pymunk
robot) is never loaded unless asked for: planning needs neither pymunk nor meshcat.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tailkit import paper, sim
    from tailkit.command import Command
    from tailkit.errors import GeometryError, ModelDataError, ParameterError, PlanningError, TailkitError
    from tailkit.execution import ExecutionInterrupted, execute_plan
    from tailkit.motion_models import MotionModels, Primitive
    from tailkit.planning.rrt import PlannerConfig, grow_tree
    from tailkit.planning.search import Plan, Search
    from tailkit.primitives import PrimitiveSet
    from tailkit.system import TailSystem
    from tailkit.world import World, scenario

__all__ = [
    "Command",
    "ExecutionInterrupted",
    "GeometryError",
    "ModelDataError",
    "MotionModels",
    "ParameterError",
    "Plan",
    "PlannerConfig",
    "PlanningError",
    "Primitive",
    "PrimitiveSet",
    "Search",
    "TailSystem",
    "TailkitError",
    "World",
    "execute_plan",
    "grow_tree",
    "paper",
    "scenario",
    "sim",
]
__version__ = "0.1.0"

# Every name is imported on first use: the planner's modules load numba and scipy (a second or more), which
# ``python -m tailkit`` would otherwise pay before the command line can say anything, and `tailkit.sim` and
# `tailkit.viz` pull in pymunk, matplotlib and meshcat.
_HOME = {
    "Command": "command",
    "ExecutionInterrupted": "execution",
    "GeometryError": "errors",
    "ModelDataError": "errors",
    "MotionModels": "motion_models",
    "ParameterError": "errors",
    "Plan": "planning.search",
    "PlannerConfig": "planning.rrt",
    "PlanningError": "errors",
    "Primitive": "motion_models",
    "PrimitiveSet": "primitives",
    "Search": "planning.search",
    "TailSystem": "system",
    "TailkitError": "errors",
    "World": "world",
    "execute_plan": "execution",
    "grow_tree": "planning.rrt",
    "scenario": "world",
}
_MODULES = ("paper", "sim", "viz")


def __getattr__(name: str) -> Any:
    if name in _MODULES:
        return importlib.import_module(f"tailkit.{name}")
    if name in _HOME:
        value = getattr(importlib.import_module(f"tailkit.{_HOME[name]}"), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    raise AttributeError(f"module 'tailkit' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
