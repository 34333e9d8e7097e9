"""The motion primitives U0, U1, U2 as tuples <u-, u, u+> of robot motions (Kim & Shell, Sec. IV-D).

Geometry, for an object at X_o, drag direction phi (A = (cos phi, sin phi), N = its left normal), rotation
direction s (+1 counterclockwise, -1 clockwise) and the robot's turning radius rho:

* U0 and U1 (Fig. 5). u-: a Dubins path to the hairpin entry X_o + s*rho*N (heading phi + pi), then a
  half circle of radius rho around the object, turning left for s = +1, that lays the tail around the
  object's rear and leaves the robot at X_o - s*rho*N heading phi. u: the drag along phi. For U0 it is the
  straight 2d of Eq. 8; u+ then reverses d over the tail to release it, so the robot stops beside the
  object's new position. For U1 the robot drives (a Dubins path) to its stopping pose relative to where
  the object comes to rest (X_L of Eq. 9), and u+ is empty.
* U2 (Fig. 6). u-: a Dubins path to X_o + s*reach*N heading phi, a point on a circle of radius rho at
  steering lock whose centre lies rho + reach from the object, so the stiffened tail sweeping that circle
  hits the object tangentially, towards phi. u: ``strike_turns`` rounds of that circle (default 1.125: one
  round to stiffen the tail, then the 45 degrees by which the tail lags the robot, our reading of Fig. 6). u+: a Dubins path to the stand-off X_any of Eq. 10.

Execution times are path lengths over the paper's speeds (Sec. VI-A): 0.4 m/s for every motion of U0 and
U1, 1.5 m/s for every motion of U2. Lengths in m, times in s, angles in rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tailkit import dubins
from tailkit.angles import wrap_to_pi
from tailkit.errors import TailkitError
from tailkit.motion_models import GaussianMotionModel, MotionModels, Primitive, check_direction
from tailkit.paths import RobotPath, advance
from tailkit.system import TailSystem

FloatArray = NDArray[np.float64]

__all__ = ["Primitive", "PrimitiveMotions", "Primitives"]


@dataclass(frozen=True, eq=False)
class PrimitiveMotions:
    """One primitive's robot motions: ``init`` (u-), ``move`` (u), ``term`` (u+, None when empty)."""

    primitive: Primitive
    phi: float
    direction: int
    speed: float
    init: RobotPath
    move: RobotPath
    term: RobotPath | None

    @property
    def parts(self) -> tuple[RobotPath, ...]:
        """The non-empty motions in execution order."""
        return tuple(p for p in (self.init, self.move, self.term) if p is not None)

    @property
    def length(self) -> float:
        """Total distance driven (m)."""
        return sum(p.length for p in self.parts)

    @property
    def times(self) -> tuple[float, float, float]:
        """Execution time of u-, u and u+ (s); u+ is 0 when empty."""
        term = 0.0 if self.term is None else self.term.length / self.speed
        return self.init.length / self.speed, self.move.length / self.speed, term

    @property
    def time(self) -> float:
        """Total execution time (s)."""
        return sum(self.times)

    @property
    def robot_end(self) -> FloatArray:
        """The robot's pose (3,) once the primitive is complete."""
        return self.parts[-1].end

    def sample(self, step: float = 0.05) -> FloatArray:
        """Robot poses (k, 3) along u-, u and u+ in order, about ``step`` m apart."""
        return np.concatenate([p.sample(step) for p in self.parts])


@dataclass(frozen=True, eq=False)
class Primitives:
    """The primitives of a tail system: their motion models and their robot motions.

    Attributes:
        system: physical parameters (turning radius, tail length, object radius).
        models: motion models of U0, U1, U2 (the paper's or fitted ones).
        drag_speed: robot speed for every motion of U0 and U1 (m/s).
        strike_speed: robot speed for every motion of U2 (m/s).
        strike_turns: rounds of the steering-lock circle in U2's u.
        strike_reach: distance (m) from the robot's strike circle out to the object's centre; default
            half the tail, where the stiffened chain sweeps.
    """

    system: TailSystem
    models: MotionModels
    drag_speed: float = 0.4
    strike_speed: float = 1.5
    strike_turns: float = 1.125
    strike_reach: float | None = None

    def __post_init__(self) -> None:
        for name in ("drag_speed", "strike_speed", "strike_turns"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise TailkitError(f"{name} must be > 0, got {v!r}")
        reach = 0.5 * self.system.L if self.strike_reach is None else float(self.strike_reach)
        if not 0.0 < reach <= self.system.L:
            raise TailkitError(f"strike_reach must lie in (0, L = {self.system.L}] m, got {reach!r}")
        object.__setattr__(self, "strike_reach", reach)

    @classmethod
    def paper(cls) -> Primitives:
        """The paper's setup and motion models."""
        system = TailSystem.paper()
        return cls(system, MotionModels.paper(system))

    def model(self, primitive: Primitive | int | str, d: float | None = None) -> GaussianMotionModel:
        """The object transition model of a primitive (U0 with drag distance d, default the largest)."""
        return self.models.model(primitive, d)

    def speed(self, primitive: Primitive | int | str) -> float:
        """Robot speed (m/s) of a primitive's motions."""
        return self.strike_speed if Primitive.parse(primitive) is Primitive.U2 else self.drag_speed

    def _waypoints(
        self, primitive: Primitive, objects: FloatArray, phi: FloatArray, sign: FloatArray, d: float | None,
        after: FloatArray | None,
    ) -> dict[str, FloatArray]:
        """Poses (n, 3) where the fixed manoeuvres start and end; shared by `motions` and `execution_times`.

        Keys: ``entry`` (end of u-'s Dubins part), ``move_start``, ``move_end`` (end of u for U0 and U2),
        ``after`` (the robot once the primitive is complete). ``after`` given: the object's pose after the
        primitive (n, 3); default: the model's mean prediction.
        """
        rho = self.system.turning_radius
        model = self.model(primitive, d)
        if after is None:
            after = objects + model.displacement_mean(phi, sign)
        A = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
        N = np.stack([-np.sin(phi), np.cos(phi)], axis=-1)
        xy = objects[:, :2]

        def pose(p: FloatArray, heading: FloatArray) -> FloatArray:
            return np.column_stack([p, wrap_to_pi(heading)])

        w: dict[str, FloatArray] = {}
        if primitive is Primitive.U2:
            w["entry"] = w["move_start"] = pose(xy + (sign * self.strike_reach)[:, None] * N, phi)
            s = w["entry"]
            x, y, th = advance(s[:, 0], s[:, 1], s[:, 2], sign, 2 * np.pi * self.strike_turns * rho, rho)
            w["move_end"] = pose(np.column_stack([x, y]), th)
        else:
            w["entry"] = pose(xy + (sign * rho)[:, None] * N, phi + np.pi)
            w["move_start"] = pose(xy - (sign * rho)[:, None] * N, phi)
            if primitive is Primitive.U0:
                w["move_end"] = pose(w["move_start"][:, :2] + 2 * model.mean[0] * A, phi)
        w["after"] = model.robot_poses(after, phi, None, sign)
        return w

    def _inputs(
        self, objects: ArrayLike, phi: ArrayLike, direction: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        obj = np.atleast_2d(np.asarray(objects, dtype=float))
        if obj.ndim != 2 or obj.shape[1] != 3 or not np.all(np.isfinite(obj)):
            raise TailkitError(f"object poses must be finite, shape (3,) or (n, 3), got shape {obj.shape}")
        n = len(obj)
        ph = np.broadcast_to(np.asarray(phi, dtype=float), (n,)).copy()
        if not np.all(np.isfinite(ph)):
            raise TailkitError(f"phi must be finite angles (rad), got {phi!r}")
        sign = np.broadcast_to(check_direction(direction), (n,)).copy()
        return obj, ph, sign

    def motions(
        self, primitive: Primitive | int | str, object_pose: ArrayLike, robot_pose: ArrayLike, phi: float,
        direction: int = 1, d: float | None = None, object_after: ArrayLike | None = None,
    ) -> PrimitiveMotions:
        """The robot motions <u-, u, u+> of one primitive from the current object and robot poses (3,).

        ``object_after`` is where the object ends (3,), default the model's mean prediction; U1's drag and
        U2's termination lead to the robot pose relative to it.
        """
        p = Primitive.parse(primitive)
        obj, ph, sign = self._inputs(object_pose, phi, direction)
        after = None if object_after is None else np.atleast_2d(np.asarray(object_after, dtype=float))
        w = {k: v[0] for k, v in self._waypoints(p, obj, ph, sign, d, after).items()}
        rho = self.system.turning_radius
        robot = np.asarray(robot_pose, dtype=float)
        init = RobotPath.from_dubins(dubins.shortest_path(robot, w["entry"], rho))
        term = None
        if p is Primitive.U2:
            move = RobotPath.arc(w["move_start"], int(sign[0]), 2 * np.pi * self.strike_turns, rho)
            term = RobotPath.from_dubins(dubins.shortest_path(move.end, w["after"], rho))
        else:
            init = init.then(RobotPath.arc(w["entry"], int(sign[0]), np.pi, rho))
            if p is Primitive.U0:
                move = RobotPath.straight(w["move_start"], float(np.linalg.norm(w["move_end"][:2] - w["move_start"][:2])))
                term = RobotPath.straight(move.end, -0.5 * move.length)
            else:
                move = RobotPath.from_dubins(dubins.shortest_path(w["move_start"], w["after"], rho))
        return PrimitiveMotions(p, float(ph[0]), int(sign[0]), self.speed(p), init, move, term)

    def execution_times(
        self, primitive: Primitive | int | str, object_poses: ArrayLike, robot_poses: ArrayLike, phi: ArrayLike,
        direction: ArrayLike = 1, d: float | None = None, objects_after: ArrayLike | None = None,
    ) -> FloatArray:
        """Total execution time (s) of u-, u and u+, vectorized: poses (n, 3), phi and direction (n,)."""
        p = Primitive.parse(primitive)
        obj, ph, sign = self._inputs(object_poses, phi, direction)
        robots = np.broadcast_to(np.asarray(robot_poses, dtype=float), obj.shape)
        after = None if objects_after is None else np.asarray(objects_after, dtype=float).reshape(obj.shape)
        w = self._waypoints(p, obj, ph, sign, d, after)
        rho = self.system.turning_radius
        length = dubins.path_lengths(robots, w["entry"], rho)
        if p is Primitive.U2:
            length = length + 2 * np.pi * self.strike_turns * rho + dubins.path_lengths(w["move_end"], w["after"], rho)
        elif p is Primitive.U0:
            # hairpin, drag of 2d, reverse of d
            length = length + np.pi * rho + 1.5 * np.linalg.norm(w["move_end"][:, :2] - w["move_start"][:, :2], axis=1)
        else:
            length = length + np.pi * rho + dubins.path_lengths(w["move_start"], w["after"], rho)
        return length / self.speed(p)
