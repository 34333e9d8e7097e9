"""The motion primitives U0, U1, U2 as tuples <u-, u, u+> of robot motions (Kim & Shell, Sec. IV-D).

Geometry, for an object at X_o, drag direction phi (A = (cos phi, sin phi), N = its left normal), rotation
direction s (+1 counterclockwise, -1 clockwise) and the robot's turning radius rho:

* U0 and U1 (Fig. 5). u-: a Dubins path to the start of a straight lead-in of ``lead_in`` m (it lays the
  tail out straight behind the robot whatever it did before: Design Decision 1's normalised tail) along
  the wrap circle's tangent where the drag will begin (for one round: heading phi, 16 cm to the -s side of
  the object), then ``wrap_turns`` rounds (default one) of the steering-lock circle round a centre 5 cm
  ahead of the object along phi and 14 cm to its s side (`tailkit.robot_geometry.U0_WRAP_CENTRE`), turning
  left for s = +1. The chain dragged behind the turning car cuts inside its path and winds round the
  object; the robot leaves the circle heading phi (`tailkit.robot_geometry.u0_grasp`), where it entered it
  for one round. u: the drag, straight on along phi.
  For U0 it is `tailkit.robot_geometry.U0_TAKE_UP` (the travel before the wound chain is taut) plus the 2d
  of Eq. 8; u+ then reverses d over the tail on a steering-lock arc that swings the robot away from the
  object, releasing the tail (`tailkit.robot_geometry.u0_robot_offset`).
  For U1 the robot drives (a Dubins path) to its stopping pose relative to where the object comes to
  rest (X_L of Eq. 9), and u+ is empty.
* U2 (Fig. 6). u-: a Dubins path to the strike entry, a point of the steering-lock circle (radius rho,
  Sec. V) ``strike_reach`` from the object on its -s side, heading phi + s*``strike_bearing``. u:
  ``strike_turns`` rounds of that circle, turning against s (right for s = +1). The car passes the
  object a few cm clear; after about one round the tail, stiffened by its tension, stands out of the
  circle like a spoke turning with the car (Fig. 6(c)'s semi-rigid body), and on the second pass it
  sweeps through the object, pushing it along the circle's tangent and, by its friction as the object
  slides out along it, spinning it in the direction s, as Appendix A's +4.51 rad in the model frame.
  ``strike_bearing`` turns the whole strike about the object, so that the object leaves along phi (the
  paper: "the robot approaches the object from an angle dependent on phi"). Measured choices: docs/guide/simulation.md
  and docs/decisions.md. u+: a Dubins path to the stand-off X_any of Eq. 10.

Execution times are path lengths over the paper's speeds (Sec. VI-A): 0.4 m/s for every motion of U0 and
U1, 1.5 m/s for every motion of U2. Lengths in m, times in s, angles in rad.

One compiled kernel (`_path_segments`) builds these paths for a whole batch; the planner, the simulated
robot and the notebooks all go through it (`PrimitiveSet.path_batch`), and `wall_clearance_bound` reads the
same anchor poses (`_anchors`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import ArrayLike

from tailkit import dubins
from tailkit.angles import wrap_angle
from tailkit.command import Command
from tailkit.dubins import WORD_TURNS, advance_pose
from tailkit.errors import TailkitError
from tailkit.motion_models import GaussianMotionModel, MotionModels, Primitive, check_direction, frame_to_world
from tailkit.paths import PathBatch, RobotPath
from tailkit.robot_geometry import (
    LEAD_IN,
    STRIKE_BEARING,
    STRIKE_REACH,
    STRIKE_TURNS,
    U0_RELEASE_TURN,
    U0_TAKE_UP,
    WRAP_TURNS,
    u0_grasp,
)
from tailkit.system import TailSystem
from tailkit.validation import FloatArray, positive_number
from tailkit.world import wall_clearance

__all__ = ["ROBOT_RADIUS", "Primitive", "PrimitiveMotions", "PrimitiveSet"]

#: Radius (m) of the disc the robot occupies in collision checks, planned and executed.
ROBOT_RADIUS = 0.12


@dataclass(frozen=True, eq=False)
class PrimitiveMotions:
    """One command's robot motions: ``init`` (u-), ``move`` (u), ``term`` (u+, None when empty), at ``speed`` (m/s)."""

    command: Command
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


class PathGeometry(NamedTuple):
    """The compiled path kernels' inputs (`_path_segments`, `_wall_bound`) for n executions of a primitive.

    Attributes:
        objects, after: (n, 3) object poses before and after; phi (n,) drag directions (rad); sign (n,)
            rotation directions, +1 or -1; d (n,) U0's drag distances (m; zeros for U1 and U2).
        robot_mean: (3,) the robot's pose relative to the object's new pose (U0: zeros).
        rho: the turning radius (m).
        strike: U2's strike bearing (rad), reach (m) and strike-circle length (m).
        wrap: the wrap-circle length (m), the lead-in (m), U0's take-up (m) and release turn (rad).
        grasp: (3,) the robot's pose where the drag begins, relative to the object (`u0_grasp`).
    """

    objects: FloatArray
    phi: FloatArray
    sign: FloatArray
    d: FloatArray
    after: FloatArray
    robot_mean: FloatArray
    rho: float
    strike: FloatArray
    wrap: FloatArray
    grasp: FloatArray


@dataclass(frozen=True, eq=False)
class PrimitiveSet:
    """The primitives of a tail system: their motion models and their robot motions.

    Attributes:
        system: physical parameters (turning radius, tail length, object radius).
        models: motion models of U0, U1, U2 (the paper's or fitted ones).
        drag_speed: robot speed for every motion of U0 and U1 (m/s).
        strike_speed: robot speed for every motion of U2 (m/s).
        strike_turns: rounds of the steering-lock circle in U2's u (see the module docstring).
        strike_reach: distance (m) from the strike entry to the object's centre, in (0, L].
        strike_bearing: angle (rad) by which the strike is turned about the object, times the direction.
        wrap_turns: rounds of the wrap circle in U0's and U1's u-.
        lead_in: straight (m) before the wrap circle that lays the tail out behind the robot (docs/decisions.md).

    These fields are the robot geometry a user may tune, defaulting to `tailkit.robot_geometry`'s values;
    its fixed part, the wrap circle's centre, U0's take-up and release, is defined there too, where U0's
    motion model reads it.
    """

    system: TailSystem
    models: MotionModels
    drag_speed: float = 0.4
    strike_speed: float = 1.5
    strike_turns: float = STRIKE_TURNS
    strike_reach: float = STRIKE_REACH
    strike_bearing: float = STRIKE_BEARING
    wrap_turns: float = WRAP_TURNS
    lead_in: float = LEAD_IN

    def __post_init__(self) -> None:
        for name, unit in (
            ("drag_speed", "m/s"),
            ("strike_speed", "m/s"),
            ("strike_turns", "rounds"),
            ("wrap_turns", "rounds"),
            ("lead_in", "m"),
        ):
            object.__setattr__(self, name, positive_number(getattr(self, name), name, unit, TailkitError))
        reach = float(self.strike_reach)
        if not 0.0 < reach <= self.system.L:
            raise TailkitError(f"strike_reach must lie in (0, L = {self.system.L}] m, got {reach!r}")
        object.__setattr__(self, "strike_reach", reach)
        if not np.isfinite(self.strike_bearing):
            raise TailkitError(f"strike_bearing must be a finite angle (rad), got {self.strike_bearing!r}")
        object.__setattr__(self, "strike_bearing", float(self.strike_bearing))

    @classmethod
    def paper(cls) -> PrimitiveSet:
        """The paper's setup and motion models."""
        system = TailSystem.paper()
        return cls(system, MotionModels.paper(system))

    def command(
        self, primitive: Primitive | int | str, phi: float, direction: int = 1, d: float | None = None
    ) -> Command:
        """A `Command` for this system: U0's drag distance d (m) defaults to the largest, (L - L_min) / 2."""
        p = Primitive.parse(primitive)
        if p is Primitive.U0 and d is None:
            d = self.system.max_drag_distance
        return Command(p, phi, direction, d)

    def model(self, primitive: Primitive | int | str, d: float | None = None) -> GaussianMotionModel:
        """The object transition model of a primitive (U0 with drag distance d, default the largest)."""
        return self.models.model(primitive, d)

    def speed(self, primitive: Primitive | int | str) -> float:
        """Robot speed (m/s) of a primitive's motions."""
        return self.strike_speed if Primitive.parse(primitive) is Primitive.U2 else self.drag_speed

    def local_means(self, kinds: ArrayLike, d: ArrayLike | None = None) -> FloatArray:
        """Model-frame mean object pose change (n, 3) (phi = 0, direction +1) of primitives ``kinds`` (n,)
        (indices 0-2); U0's entries take their drag distance from ``d`` (n,) in m (default the largest)."""
        k = np.asarray(kinds).reshape(-1)
        dd = np.broadcast_to(self.system.max_drag_distance if d is None else np.asarray(d, dtype=float), k.shape)
        out = np.empty((len(k), 3))
        for p in Primitive:
            m = k == p
            if m.any():
                out[m] = self.models.u0.local_means(dd[m]) if p is Primitive.U0 else self.model(p).mean
        return out

    def displacement_means(
        self, primitive: Primitive | int | str, phi: ArrayLike, direction: ArrayLike = 1, d: ArrayLike | None = None
    ) -> FloatArray:
        """World-frame mean object pose change (n, 3) for drag directions phi (n,); U0 takes distances d (n,)."""
        kinds = np.full(np.shape(phi), int(Primitive.parse(primitive)))
        return frame_to_world(self.local_means(kinds, d).reshape(*np.shape(phi), 3), phi, direction)

    def _inputs(self, objects: ArrayLike, phi: ArrayLike, direction: ArrayLike) -> tuple[FloatArray, ...]:
        obj = np.atleast_2d(np.asarray(objects, dtype=float))
        if obj.ndim != 2 or obj.shape[1] != 3 or not np.all(np.isfinite(obj)):
            raise TailkitError(f"object poses must be finite, shape (3,) or (n, 3), got shape {obj.shape}")
        n = len(obj)
        ph = np.broadcast_to(np.asarray(phi, dtype=float), (n,)).copy()
        if not np.all(np.isfinite(ph)):
            raise TailkitError(f"phi must be finite angles (rad), got {phi!r}")
        sign = np.broadcast_to(check_direction(direction), (n,)).copy()
        return obj, ph, sign

    def path_batch(
        self,
        primitive: Primitive | int | str,
        objects: ArrayLike,
        robots: ArrayLike,
        phi: ArrayLike,
        direction: ArrayLike = 1,
        d: ArrayLike | None = None,
        objects_after: ArrayLike | None = None,
    ) -> tuple[PathBatch, tuple[slice, slice, slice | None]]:
        """The robot paths u-, u, u+ of n executions of one primitive, as one vectorized `PathBatch`.

        Args:
            primitive: U0, U1 or U2.
            objects: (n, 3) object poses before the primitive; robots: (n, 3) robot poses.
            phi: (n,) drag directions (rad); direction: (n,) +1 or -1; d: U0 drag distances (n,) in m.
            objects_after: (n, 3) where the object ends; default the model's mean prediction.
        Returns:
            The batch (segments along axis 1) and the segment slices of u-, u and u+ (None when empty).
        """
        p = Primitive.parse(primitive)
        args = self._geometry(p, objects, phi, direction, d, objects_after)
        robots = np.ascontiguousarray(np.broadcast_to(np.asarray(robots, dtype=float), args.objects.shape))
        if not np.all(np.isfinite(robots)):
            raise TailkitError(f"robot poses must be finite, shape (3,) or (n, 3), got {robots!r}")
        starts, turns, lengths = _path_segments(int(p), args.objects, robots, *args[1:])
        parts = {
            Primitive.U0: (slice(0, 5), slice(5, 6), slice(6, 7)),
            Primitive.U1: (slice(0, 5), slice(5, 8), None),
            Primitive.U2: (slice(0, 3), slice(3, 4), slice(4, 7)),
        }[p]
        rho = self.system.turning_radius
        return PathBatch.trusted(starts, turns, lengths, np.full(lengths.shape, rho)), parts

    def wall_clearance_bound(
        self,
        primitive: Primitive | int | str,
        objects: ArrayLike,
        phi: ArrayLike,
        direction: ArrayLike = 1,
        d: ArrayLike | None = None,
        objects_after: ArrayLike | None = None,
        half_extents: tuple[float, float] = (np.inf, np.inf),
    ) -> FloatArray:
        """An upper bound (m), (n,), on how far the robot's path of each execution stays from the walls.

        It is the least wall clearance (`tailkit.world.wall_clearance`, arena centred on the origin with
        ``half_extents`` (m)) of points every such path passes through, wherever the robot starts: the wrap
        or strike circle (all round, if driven all round), the lead-in's start, the grasp, U0's drag end and
        U1's and U2's stop. A path whose bound is below a robot's radius cannot be driven; the planner
        skips building those (`tailkit.planning.rrt`). Arguments as `path_batch`.
        """
        p = Primitive.parse(primitive)
        obj, *rest = self._geometry(p, objects, phi, direction, d, objects_after)
        full = (self.strike_turns if p is Primitive.U2 else self.wrap_turns) >= 1.0
        return _wall_bound(int(p), obj, *rest, full, *(float(h) for h in half_extents))

    def _geometry(
        self,
        p: Primitive,
        objects: ArrayLike,
        phi: ArrayLike,
        direction: ArrayLike,
        d: ArrayLike | None,
        objects_after: ArrayLike | None,
    ) -> PathGeometry:
        """The compiled kernels' inputs for n executions of ``p``, validated."""
        obj, ph, sign = self._inputs(objects, phi, direction)
        n = len(obj)
        after = (
            obj + self.displacement_means(p, ph, sign, d)
            if objects_after is None
            else np.asarray(objects_after, dtype=float).reshape(obj.shape)
        )
        if not np.all(np.isfinite(after)):
            raise TailkitError(f"objects_after must be finite poses of shape (n, 3), got {objects_after!r}")
        dd = np.zeros(n)
        if p is Primitive.U0:
            dd = np.broadcast_to(self.system.max_drag_distance if d is None else np.asarray(d, dtype=float), (n,))
        robot_mean = np.zeros(3) if p is Primitive.U0 else self.model(p).robot_mean
        rho = self.system.turning_radius
        return PathGeometry(
            np.ascontiguousarray(obj),
            ph,
            sign,
            np.ascontiguousarray(dd, dtype=float),
            np.ascontiguousarray(after),
            np.asarray(robot_mean, dtype=float),
            rho,
            np.array([self.strike_bearing, self.strike_reach, 2 * np.pi * self.strike_turns * rho]),
            np.array([2 * np.pi * self.wrap_turns * rho, self.lead_in, U0_TAKE_UP, U0_RELEASE_TURN]),
            u0_grasp(self.system),
        )

    def motions(
        self,
        command: Command,
        object_pose: ArrayLike,
        robot_pose: ArrayLike,
        object_after: ArrayLike | None = None,
    ) -> PrimitiveMotions:
        """The robot motions <u-, u, u+> of one command from the current object and robot poses (3,).

        ``object_after`` is where the object ends (3,), default the model's mean prediction; U1's drag and
        U2's termination lead to the robot pose relative to it.
        """
        c = command
        after = None if object_after is None else np.reshape(object_after, (1, 3))
        batch, parts = self.path_batch(c.primitive, object_pose, robot_pose, c.phi, c.direction, c.d, after)
        poses = batch.segment_poses[0]

        def part(sl: slice) -> RobotPath:
            return RobotPath(poses[sl.start], batch.turns[0, sl], batch.lengths[0, sl], batch.radii[0, sl])

        term = None if parts[2] is None else part(parts[2])
        return PrimitiveMotions(c, self.speed(c.primitive), part(parts[0]), part(parts[1]), term)

    def execution_times(
        self,
        primitive: Primitive | int | str,
        object_poses: ArrayLike,
        robot_poses: ArrayLike,
        phi: ArrayLike,
        direction: ArrayLike = 1,
        d: ArrayLike | None = None,
        objects_after: ArrayLike | None = None,
    ) -> FloatArray:
        """Total execution time (s) of u-, u and u+, vectorized: poses (n, 3), phi and direction (n,)."""
        batch, _ = self.path_batch(primitive, object_poses, robot_poses, phi, direction, d, objects_after)
        return batch.total_lengths / self.speed(primitive)


@numba.njit(cache=True, nogil=True)
def _anchors(kind, i, obj, phi, sign, after, robot_mean, rho, strike, wrap, grasp):  # pragma: no cover
    """The poses that fix execution i's path (module docstring): (robot stop, a, b), each (x, y, theta).

    For U2, a is the strike entry and b where the strike circle ends; for U0 and U1, a is the grasp (where
    the wrap circle ends and the drag begins) and b the lead-in's start. The robot's stop (U1 and U2) is its
    pose relative to the object's new pose (GaussianMotionModel.robot_poses); U0's is not needed (zeros).
    """
    s, c, si = math.sin(phi[i]), math.cos(phi[i]), sign[i]
    rx = ry = rth = 0.0
    if kind != 0:
        ry = si * robot_mean[1]
        rx = after[i, 0] + (c * robot_mean[0] - s * ry)
        ry = after[i, 1] + (s * robot_mean[0] + c * ry)
        rth = wrap_angle(phi[i] + si * robot_mean[2])
    if kind == 2:
        # The strike circle turns against the direction: its centre is on the -s side.
        psi = phi[i] + si * strike[0]
        ex = obj[i, 0] - (si * strike[1]) * (-math.sin(psi))
        ey = obj[i, 1] - (si * strike[1]) * math.cos(psi)
        x, y, th = advance_pose(ex, ey, psi, -si, strike[2], rho)
        return (rx, ry, rth), (ex, ey, psi), (x, y, th)
    gy = si * grasp[1]
    gx = obj[i, 0] + (c * grasp[0] - s * gy)
    gy = obj[i, 1] + (s * grasp[0] + c * gy)
    gth = phi[i] + si * grasp[2]
    x, y, th = advance_pose(gx, gy, gth, si, -wrap[0], rho)
    x, y, th = advance_pose(x, y, th, 0.0, -wrap[1], rho)
    return (rx, ry, rth), (gx, gy, gth), (x, y, th)


@numba.njit(cache=True, nogil=True)
def _path_segments(kind, obj, robots, phi, sign, d, after, robot_mean, rho, strike, wrap, grasp):  # pragma: no cover
    """The segments of `PrimitiveSet.path_batch`, compiled, one execution at a time (module docstring).

    ``strike`` = (strike_bearing, strike_reach, strike arc length), ``wrap`` = (wrap arc length, lead_in,
    U0_TAKE_UP, U0_RELEASE_TURN), ``grasp`` = `u0_grasp` (3,). Returns the start poses (n, 3), headings
    wrapped, and turns and lengths (n, S): S = 7 for U0 and U2, 8 for U1.
    """
    n = obj.shape[0]
    size = 8 if kind == 1 else 7
    starts = np.empty((n, 3))
    turns = np.empty((n, size))
    lengths = np.empty((n, size))
    for i in range(n):
        si = sign[i]
        starts[i, 0], starts[i, 1], starts[i, 2] = robots[i, 0], robots[i, 1], wrap_angle(robots[i, 2])
        (rx, ry, rth), (ax, ay, ath), (bx, by, bth) = _anchors(
            kind, i, obj, phi, sign, after, robot_mean, rho, strike, wrap, grasp
        )
        if kind == 2:
            _dubins_into(turns, lengths, i, 0, robots[i, 0], robots[i, 1], robots[i, 2], ax, ay, ath, rho)
            turns[i, 3], lengths[i, 3] = -si, strike[2]
            _dubins_into(turns, lengths, i, 4, bx, by, bth, rx, ry, rth, rho)
            continue
        # the lead-in that lays the tail straight, then the circle that winds it on
        _dubins_into(turns, lengths, i, 0, robots[i, 0], robots[i, 1], robots[i, 2], bx, by, bth, rho)
        turns[i, 3], lengths[i, 3] = 0.0, wrap[1]
        turns[i, 4], lengths[i, 4] = si, wrap[0]
        if kind == 0:
            # The robot takes up the slack and drags 2d (Eq. 8), then reverses d on an arc away from the
            # object (u0_robot_offset).
            turns[i, 5], lengths[i, 5] = 0.0, wrap[2] + 2 * d[i]
            turns[i, 6], lengths[i, 6] = wrap[3] * si, -d[i]
        else:
            _dubins_into(turns, lengths, i, 5, ax, ay, ath, rx, ry, rth, rho)
    return starts, turns, lengths


@numba.njit(cache=True, nogil=True)
def _wall_bound(kind, obj, phi, sign, d, after, robot_mean, rho, strike, wrap, grasp, full, hw, hh):  # pragma: no cover
    """`PrimitiveSet.wall_clearance_bound`, compiled: the least wall clearance of each path's fixed points
    (`_anchors`; U0's drag end; the four extreme points of the wrap or strike circle when ``full``, i.e. it
    is driven all round)."""
    n = obj.shape[0]
    out = np.empty(n)
    for i in range(n):
        si = sign[i]
        (rx, ry, _), (ax, ay, ath), (bx, by, _) = _anchors(
            kind, i, obj, phi, sign, after, robot_mean, rho, strike, wrap, grasp
        )
        low = min(wall_clearance(ax, ay, hw, hh), wall_clearance(bx, by, hw, hh))
        if kind == 0:
            u = wrap[2] + 2 * d[i]
            low = min(low, wall_clearance(ax + u * math.cos(ath), ay + u * math.sin(ath), hw, hh))
        else:
            low = min(low, wall_clearance(rx, ry, hw, hh))
        if full:
            t = -si if kind == 2 else si  # the circle's turn; it passes through a (entry or grasp)
            cx, cy = ax - t * rho * math.sin(ath), ay + t * rho * math.cos(ath)
            for ex, ey in ((rho, 0.0), (-rho, 0.0), (0.0, rho), (0.0, -rho)):
                low = min(low, wall_clearance(cx + ex, cy + ey, hw, hh))
        out[i] = low
    return out


@numba.njit(cache=True, nogil=True)
def _dubins_into(turns, lengths, i, j, x0, y0, th0, x1, y1, th1, rho):  # pragma: no cover - compiled
    """Write the shortest Dubins path from pose (x0, y0, th0) to (x1, y1, th1) as segments j..j+2 of row i."""
    k, a, b, e = dubins.shortest_pair(x0, y0, th0, x1, y1, th1, rho)
    turns[i, j], turns[i, j + 1], turns[i, j + 2] = WORD_TURNS[k, 0], WORD_TURNS[k, 1], WORD_TURNS[k, 2]
    lengths[i, j], lengths[i, j + 1], lengths[i, j + 2] = a, b, e
