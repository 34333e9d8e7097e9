"""What a run of the robot, its tail and the object looked like: recorded samples, without the physics.

A simulation records a `Trajectory` as it steps; a real car's tracker log can fill one the same way. Plots
and the meshcat replay read it, so replaying a run needs neither pymunk nor the simulator.
Units: m, s, rad.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from tailkit.errors import TailkitError
from tailkit.validation import FloatArray


class SceneState(Protocol):
    """The state of a scene at one instant (what `tailkit.sim.scene.Scene` offers)."""

    @property
    def time(self) -> float:
        """Time (s)."""
        ...

    @property
    def robot_pose(self) -> FloatArray:
        """Robot pose (3,)."""
        ...

    @property
    def link_poses(self) -> FloatArray:
        """Tail link poses (n_links, 3)."""
        ...

    @property
    def object_pose(self) -> FloatArray:
        """Object pose (3,)."""
        ...


@dataclass
class Trajectory:
    """Recorded samples of a scene: times (k,), robot (k, 3), links (k, n_links, 3), object (k, 3)."""

    times: list[float] = field(default_factory=list)
    robot: list[FloatArray] = field(default_factory=list)
    links: list[FloatArray] = field(default_factory=list)
    obj: list[FloatArray] = field(default_factory=list)

    def add(self, scene: SceneState) -> None:
        """Append the scene's current state."""
        self.times.append(scene.time)
        self.robot.append(scene.robot_pose)
        self.links.append(scene.link_poses)
        self.obj.append(scene.object_pose)

    def __len__(self) -> int:
        return len(self.times)

    def arrays(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(times, robot, links, obj) as arrays."""
        if not self.times:
            raise TailkitError("the trajectory holds no samples")
        return np.array(self.times), np.array(self.robot), np.array(self.links), np.array(self.obj)
