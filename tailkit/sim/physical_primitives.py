"""The primitives U0, U1, U2 executed physically in the pymunk scene (Kim & Shell, Sec. IV-D, Figs. 5-6).

The robot drives the same motions <u-, u, u+> that the planner costs (`tailkit.primitives`), computed
from the object pose the robot *believes* (an observation), with these physical rules:

* U0: u- (Dubins path, the straight lead-in that lays the tail out and ``wrap_turns`` rounds of the circle
  round the object that wind it round it), the straight drag along phi of the take-up plus 2d, a stop,
  then u+: reverse d over the tail on an arc away from the object to release it.
* U1: u- as for U0, then the drag continues along phi until the object has come to rest (speed below
  ``DriveRules.rest_speed`` for ``rest_time``); the robot stops there. u+ is empty.
* U2: u- (Dubins path to the circle at steering lock) and the strike circle at the strike speed (the
  simulated car's 1.63 m/s, `tailkit.sim.robot.STRIKE_SPEED`); the robot then
  waits for the object to come to rest and drives u+ to the stand-off X_any relative to where the object
  actually lies.

What the object did is what the physics gives; `PrimitiveRun` records it (with the robot's pose relative
to the object, as the calibration of Appendix A needs) and a trajectory for plots and the 3-D view.
Units: m, s, rad.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from tailkit import dubins
from tailkit.angles import wrap_to_pi
from tailkit.command import Command
from tailkit.errors import TailkitError
from tailkit.motion_models import Primitive, to_model_frame
from tailkit.paths import RobotPath
from tailkit.primitives import ROBOT_RADIUS, PrimitiveMotions, PrimitiveSet
from tailkit.pulley import check_drag_distance
from tailkit.robot import BACK_UP
from tailkit.sim.scene import Scene
from tailkit.trajectory import Trajectory
from tailkit.validation import FloatArray, integer_at_least, positive_number


@dataclass(frozen=True)
class DriveRules:
    """Rules of physical execution.

    Attributes:
        rest_speed: the object counts as at rest below this speed (m/s).
        rest_time: for this long (s).
        max_drag: longest U1 drag before the robot gives up waiting for the object to stop (m).
        max_wait: longest wait for the object to come to rest after a strike (s).
        robot_radius: disc the robot occupies for collision counting (m), as the planner's.
        record_every: control steps between recorded trajectory samples.
    """

    rest_speed: float = 0.01
    rest_time: float = 0.3
    max_drag: float = 2.0
    max_wait: float = 4.0
    robot_radius: float = ROBOT_RADIUS
    record_every: int = 6

    def __post_init__(self) -> None:
        for name, unit in (
            ("rest_speed", "m/s"),
            ("rest_time", "s"),
            ("max_drag", "m"),
            ("max_wait", "s"),
            ("robot_radius", "m"),
        ):
            positive_number(getattr(self, name), name, unit, TailkitError)
        integer_at_least(self.record_every, "record_every", 1)


@dataclass(frozen=True, eq=False)
class PrimitiveRun:
    """One physical execution of a primitive.

    Attributes:
        command: what was commanded (primitive, phi, direction, U0's d).
        object_before, object_after, robot_before, robot_after: true poses (3,) before and after; object
            headings are total rotations (not wrapped).
        duration: simulated time the primitive took (s).
        travel: distance the robot drove (m).
        object_hit: whether the object touched a wall or obstacle; robot_hit: whether the robot's disc did, or
            its body ran into one and stopped the primitive there (`Scene.drive`).
    """

    command: Command
    object_before: FloatArray
    object_after: FloatArray
    robot_before: FloatArray
    robot_after: FloatArray
    duration: float
    travel: float
    object_hit: bool
    robot_hit: bool

    @property
    def object_delta(self) -> FloatArray:
        """Object pose change (3,) in the model frame (phi = 0, direction +1), as Appendix A tabulates it."""
        delta = self.object_after - self.object_before
        return to_model_frame(delta, self.command.phi, self.command.direction)

    @property
    def robot_relative(self) -> FloatArray:
        """Robot pose (3,) relative to the object's new position, in the model frame."""
        c = self.command
        rel = np.r_[self.robot_after[:2] - self.object_after[:2], wrap_to_pi(self.robot_after[2] - c.phi)]
        return to_model_frame(rel, c.phi, c.direction)

    @property
    def collided(self) -> bool:
        """Whether the object or the robot hit a wall or obstacle."""
        return self.object_hit or self.robot_hit


class PrimitiveDriver:
    """Executes primitives on a `Scene`.

    Args:
        scene: the scene to act on (its state carries over from one primitive to the next).
        primitive_set: the robot motions and speeds (the planner's).
        config: execution rules.
    """

    def __init__(self, scene: Scene, primitive_set: PrimitiveSet, config: DriveRules | None = None) -> None:
        self.scene, self.primitive_set, self.config = scene, primitive_set, config or DriveRules()
        self.trajectory = Trajectory()
        self._step = 0
        self._hits = [False, False]
        self._listeners: list[Callable[[Scene], None]] = []

    def subscribe(self, listener: Callable[[Scene], None]) -> None:
        """Call ``listener(scene)`` at every recorded sample (a live view, a progress display)."""
        self._listeners.append(listener)

    def _on_step(self, scene: Scene) -> None:
        cfg = self.config
        # The object's and the robot's discs, in one clearance query (this runs every control step).
        clear = scene.world.clearance(np.array([scene.object.position, scene.robot.position]))
        self._hits[0] |= not clear[0] >= self.primitive_set.system.r * 0.999  # type: ignore[index]
        self._hits[1] |= not clear[1] >= cfg.robot_radius  # type: ignore[index]
        self._step += 1
        if self._step % cfg.record_every == 0:
            self.trajectory.add(scene)
            for listener in self._listeners:
                listener(scene)

    def _at_rest(self) -> Callable[[Scene], bool]:
        """A stop condition: the object has been slower than rest_speed for rest_time."""
        need = int(np.ceil(self.config.rest_time / self.scene.config.dt))
        count = [0]

        def check(scene: Scene) -> bool:
            count[0] = count[0] + 1 if scene.object_speed < self.config.rest_speed else 0
            return count[0] >= need

        return check

    def _drive(self, path: RobotPath | None, speed: float, until: Callable[[Scene], bool] | None = None) -> float:
        if path is None or path.length == 0.0:
            return 0.0
        start = self.scene.robot_pose
        stopped = self.scene.drive(path, speed, self._on_step, until)
        if not stopped:
            return path.length
        return float(np.hypot(*(self.scene.robot_pose[:2] - start[:2])))  # early stop only on straight drags

    def motions(self, command: Command, believed_object: ArrayLike) -> PrimitiveMotions:
        """The robot motions planned from the believed object pose and the true robot pose.

        The planner costs u- with the shortest Dubins approach; the robot drives the shortest of the six
        Dubins words that keeps its disc (``robot_radius``) off the believed object and off walls and
        obstacles, so that it does not run the object over on its way (the same path when the shortest is
        clear; the shortest when none is). U2's stand-off motion u+ is chosen the same way.
        """
        m = self.primitive_set.motions(command, believed_object, self.scene.robot_pose)
        init = m.init
        approach_end = init.pose_at(np.abs(init.lengths[:3]).sum())[0]
        rest = RobotPath(approach_end, init.turns[3:], init.lengths[3:], init.radii[3:])
        approach = self._clear_dubins(init.start, approach_end, believed_object)
        return replace(m, init=approach.then(rest, atol=1e-6))

    def _clear_dubins(self, start: ArrayLike, goal: ArrayLike, obj: ArrayLike) -> RobotPath:
        """The shortest Dubins path from start to goal (3,) whose robot disc stays off the object at ``obj``
        and off walls and obstacles. When none does, as from a robot against a wall, the robot first backs
        straight away (by up to `BACK_UP` m, its body kept free) and takes the first clear path from there;
        failing that, the shortest path of all."""
        keep = self.primitive_set.system.r + self.config.robot_radius
        xy_obj = np.asarray(obj, dtype=float)[:2]
        rho = self.primitive_set.system.turning_radius
        world = self.scene.world

        def words(origin: FloatArray) -> list[RobotPath]:
            paths = dubins.all_paths(origin, goal, rho).values()
            return [RobotPath.from_dubins(w) for w in sorted(paths, key=lambda w: w.length)]

        def clear(path: RobotPath) -> bool:
            q = path.sample(0.01)
            # Off the object, the planner's disc off walls and obstacles, and the body, whose corners reach
            # further than the disc.
            return bool(
                np.min(np.hypot(*(q[:, :2] - xy_obj).T)) >= keep
                and np.all(world.points_free(q[:, :2], self.config.robot_radius))
                and np.all(self.scene.bodies_free(q))
            )

        direct = words(np.asarray(start, dtype=float))
        path = next(filter(clear, direct), None)
        if path is not None:
            return path
        for back in BACK_UP:
            reverse = RobotPath.straight(start, -back)
            if np.all(self.scene.bodies_free(reverse.sample(0.01))):
                path = next(filter(clear, words(reverse.end)), None)
                if path is not None:
                    return reverse.then(path)
        return direct[0]

    def execute(self, command: Command, believed_object: ArrayLike | None = None) -> PrimitiveRun:
        """Execute one command; ``believed_object`` is the object pose the robot plans its motions from
        (default: the true pose, as a perfect tracker would give)."""
        if not isinstance(command, Command):
            raise TailkitError(f"command must be a tailkit.command.Command, got {type(command).__name__}")
        p = command.primitive
        if p is Primitive.U0:
            check_drag_distance(self.primitive_set.system, command.d)
        scene = self.scene
        obj0, rob0, t0 = scene.object_pose, scene.robot_pose, scene.time
        believed = obj0 if believed_object is None else np.asarray(believed_object, dtype=float)
        self._hits = [False, False]
        scene.bumped = False  # a new primitive is planned from where the robot is
        m = self.motions(command, believed)
        speed = m.speed
        travel = self._drive(m.init, speed)
        if p is Primitive.U0:
            travel += self._drive(m.move, speed)  # the take-up and the drag of 2d (Eq. 8)
            scene.settle(self.config.max_wait, self._on_step, self._at_rest())
            # u+ from where the robot is (the planned path's own start is the same pose, to rounding).
            travel += self._drive(RobotPath(scene.robot_pose, m.term.turns, m.term.lengths, m.term.radii), speed)  # type: ignore[union-attr]
        elif p is Primitive.U1:
            drag = RobotPath.straight(scene.robot_pose, self.config.max_drag)
            travel += self._drive(drag, speed, self._drag_done(scene.object_pose))
        else:
            travel += self._drive(m.move, speed)
            scene.settle(self.config.max_wait, self._on_step, self._at_rest())
            after = scene.object_pose
            goal = self.primitive_set.model(p).robot_poses(after, command.phi, None, command.direction)[0]
            travel += self._drive(self._clear_dubins(scene.robot_pose, goal, after), speed)
        return PrimitiveRun(
            command,
            obj0,
            scene.object_pose,
            rob0,
            scene.robot_pose,
            scene.time - t0,
            travel,
            self._hits[0],
            self._hits[1] or scene.bumped,
        )

    def _drag_done(self, obj0: FloatArray) -> Callable[[Scene], bool]:
        """U1's stop rule: the object has moved 2 cm from ``obj0`` (its pose when the drag began) and then
        come to rest."""
        rest = self._at_rest()

        def check(scene: Scene) -> bool:
            moved = np.hypot(*(scene.object_pose[:2] - obj0[:2])) > 0.02
            return rest(scene) and moved

        return check
