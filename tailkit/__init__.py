"""tailkit: manipulating objects with a compliant, unactuated robot tail.

An implementation of Kim & Shell, "Using a compliant, unactuated tail to manipulate objects".
SI units throughout (m, s, kg, rad); poses are (x, y, theta).

The names a notebook needs, in one place::

    import tailkit as tk
    primitive_set = tk.PrimitiveSet.paper()
    tree = tk.grow_tree(tk.paper.START, tk.World.paper(), primitive_set, tk.PlannerConfig(n_nodes=20_000), rng)
    plan = tk.Search(tree, tk.paper.GOAL).plan([2e-4, 1 - 2e-4, 0.0])

`tailkit.sim` (the pymunk robot) is loaded on first use, so ``import tailkit`` needs neither pymunk nor
meshcat.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from tailkit import paper
from tailkit.command import Command
from tailkit.errors import GeometryError, ModelDataError, ParameterError, PlanningError, TailkitError
from tailkit.execution import ExecutionInterrupted, execute_plan
from tailkit.motion_models import MotionModels, Primitive
from tailkit.planning.rrt import PlannerConfig, grow_tree
from tailkit.planning.search import Plan, Search
from tailkit.primitives import PrimitiveSet
from tailkit.system import TailSystem
from tailkit.world import World, scenario

if TYPE_CHECKING:
    from tailkit import sim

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

_LAZY = ("sim", "viz")


def __getattr__(name: str) -> Any:
    # The simulation and the viewers pull in pymunk, matplotlib and meshcat: load them only when asked for.
    if name in _LAZY:
        return importlib.import_module(f"tailkit.{name}")
    raise AttributeError(f"module 'tailkit' has no attribute {name!r}")
