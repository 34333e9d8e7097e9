"""Helpers for tests and notebooks: the fast test mode, and a scripted robot that needs no physics.

* `fast_mode()`: whether ``TAILKIT_FAST=1`` asks for smaller workloads (the test suite sets it, so the
  notebooks under nbval run in seconds; a student's JupyterLab runs them in full).
* `ScriptedRobot`: a `tailkit.robot.Robot` that moves the object by the model's mean for each command
  (the deterministic prediction of Eqs. 8-10), so execution logic can be tested without pymunk.
* `references`: binds names of a namespace to tailkit's reference functions for the length of a block,
  so that a graded check of one function does not also grade the functions it calls.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, MutableMapping
from contextlib import contextmanager
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from tailkit.command import Command
from tailkit.primitives import PrimitiveSet
from tailkit.robot import Observation
from tailkit.validation import pose

#: The environment variable of the fast test mode.
FAST_ENV = "TAILKIT_FAST"


def fast_mode() -> bool:
    """True when ``TAILKIT_FAST=1``: notebooks and demos use their small test workloads."""
    return os.environ.get(FAST_ENV) == "1"


@contextmanager
def references(namespace: MutableMapping[str, Any], **functions: Callable[..., Any]) -> Iterator[None]:
    """Within the block, ``namespace[name]`` is ``functions[name]``; afterwards every name is as before.

    An exercise's graded cell checks, say, ``minimum_length`` with ``with references(globals(),
    capstan_split=reference):``: the student's ``minimum_length`` then calls tailkit's capstan split, not
    the student's own, so one mistake costs the points of one cell. The student's functions are put back
    even when a check fails.
    """
    missing = object()
    saved = {name: namespace.get(name, missing) for name in functions}
    namespace.update(functions)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is missing:
                namespace.pop(name, None)
            else:
                namespace[name] = value


class ScriptedRobot:
    """A robot whose object moves exactly by the model mean of each command; a perfect tracker.

    Args:
        primitive_set: the models whose means move the object, and whose robot poses the robot takes.
        object_pose, robot_pose: start poses (3,) (m, m, rad).
    Attributes:
        commands: every command executed, in order; stops: how often `stop` was called.
    """

    def __init__(self, primitive_set: PrimitiveSet, object_pose: ArrayLike, robot_pose: ArrayLike) -> None:
        self.primitive_set = primitive_set
        self.object_pose = pose(object_pose, "object_pose")
        self.robot_pose = pose(robot_pose, "robot_pose")
        self.time = 0.0
        self.commands: list[Command] = []
        self.stops = 0

    def observe(self) -> Observation:
        """The true poses (no tracker error)."""
        return Observation(self.object_pose.copy(), self.robot_pose.copy(), self.time)

    def execute(self, command: Command) -> float:
        """Move the object by the command's mean displacement; return the planned execution time (s)."""
        ps, c = self.primitive_set, command
        motions = ps.motions(c, self.object_pose, self.robot_pose)
        mean = ps.displacement_means(c.primitive, np.array([c.phi]), c.direction, None if c.d is None else [c.d])[0]
        self.object_pose = self.object_pose + mean
        self.robot_pose = np.asarray(motions.robot_end, dtype=float)
        self.time += motions.time
        self.commands.append(c)
        return motions.time

    def stop(self) -> None:
        """Count the stop (nothing moves between commands)."""
        self.stops += 1
