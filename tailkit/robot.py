"""The robot interface: what executing a plan needs from a robot, simulated or real (Kim & Shell, Sec. VI-A).

The paper's robot is an RC car with a chain tail, watched by an overhead tracker. Execution
(`tailkit.execution`) talks to any robot through three calls, so a real car drops in beside the
simulated one (`tailkit.sim.robot.SimulatedRobot`):

* ``observe()``: the object's and the robot's poses as the tracker sees them, in the arena frame
  (m, m, rad), with the tracker's error (the paper's is about +-5 cm);
* ``execute(command)``: run one whole primitive <u-, u, u+> as a `tailkit.command.Command` says (the
  primitive, drag direction phi in rad, rotation direction +1 counterclockwise or -1 clockwise and, for U0,
  drag distance d in m), planning its own u- from its latest observation; block until the robot has
  stopped and return the time it took (s);
* ``stop()``: stop at once (an emergency stop; also called when execution fails).

A real implementation: ``observe`` reads the tracker; ``execute`` computes the motions with
`tailkit.primitives.PrimitiveSet.motions` from the observed poses, sends them to the car at the
primitive's speed and, for U1 and U2, watches the tracker until the object has come to rest. When no
clear approach leaves from where the car stands (beside a wall, facing it), it backs straight up by the
first of `BACK_UP` that clears one, as the simulated car does and as replanning assumes.

Execution waits for each call at most ``observe_timeout``, ``execute_timeout`` or ``stop_timeout``
(`tailkit.execution.ClosedLoopSettings`), then calls ``stop()`` and gives up. Each call runs in a thread of
its own, and Python cannot kill a thread: a call that never returns is abandoned, not ended. So a real
driver must:

* give every blocking read and write its own timeout (socket timeouts, a tracker frame older than a
  limit), raising an exception rather than waiting; a stalled tracker is an error, not a wait;
* make ``stop()`` safe to call from another thread while ``execute()`` is still running, and quick: it is
  the emergency stop, so it should need no answer from a link that may be the thing that stalled;
* have the car stop by itself when commands stop arriving (a watchdog on the car), because a stalled
  ``execute()`` may be the one left holding the link;
* return a finite duration in seconds from ``execute()`` and finite poses inside the arena from
  ``observe()``; anything else stops the run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from tailkit.command import Command
from tailkit.validation import FloatArray

#: The paper's tracker error: +-5 cm in x and y (uniform, tailkit's reading).
TRACKER_ERROR = 0.05
#: Heading error of the tracker (rad, uniform +-); the paper gives none, this is tailkit's choice.
TRACKER_HEADING_ERROR = 0.05
#: How far (m) a robot with no clear approach from where it stands (against a wall, say) backs straight up,
#: trying each in turn, before it drives a primitive's approach; replanning plans from those poses too.
BACK_UP = (0.1, 0.2, 0.3, 0.4)


@dataclass(frozen=True, eq=False)
class Observation:
    """What the tracker reports: object and robot poses (3,) (m, m, rad) at ``time`` (s)."""

    object_pose: FloatArray
    robot_pose: FloatArray
    time: float


@runtime_checkable
class Robot(Protocol):
    """A robot with a passive tail that can execute the primitives (see the module docstring)."""

    def observe(self) -> Observation:
        """The tracker's view of the object and the robot now."""
        ...

    def execute(self, command: Command) -> float:
        """Run one command to its end; return its execution time (s)."""
        ...

    def stop(self) -> None:
        """Stop the robot."""
        ...
