"""Robot paths: sequences of circular arcs and straight segments, driven forward or in reverse.

Every robot motion of tailkit is such a path (Sec. IV-A of the paper): Dubins paths, the hairpin that
wraps the tail around the object, the straight drag, the reverse that releases the tail, and the circle at
steering lock of the strike. A segment has a turn (+1 left arc, -1 right arc, 0 straight), a signed length
in metres (negative: driven in reverse, heading unchanged in sense) and an arc radius in metres.

Poses are (x, y, theta) in m, m, rad; returned headings are wrapped to [-pi, pi).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tailkit.angles import wrap_to_pi
from tailkit.errors import GeometryError

if TYPE_CHECKING:
    from tailkit.dubins import DubinsPath

FloatArray = NDArray[np.float64]


def advance(
    x: ArrayLike, y: ArrayLike, theta: ArrayLike, turn: ArrayLike, u: ArrayLike, radius: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Drive ``u`` metres (negative: reverse) from pose (x, y, theta) on a segment of turn -1, 0 or +1.

    Closed form, all arguments broadcast; ``radius`` (m) is the arc radius (unused for straight
    segments). Returns (x, y, theta) with theta not wrapped.
    """
    turn = np.asarray(turn, dtype=float)
    radius = np.asarray(radius, dtype=float)
    u = np.asarray(u, dtype=float)
    th_end = theta + turn * u / radius
    arc = turn != 0.0
    x_end = np.where(arc, x + turn * radius * (np.sin(th_end) - np.sin(theta)), x + u * np.cos(theta))
    y_end = np.where(arc, y - turn * radius * (np.cos(th_end) - np.cos(theta)), y + u * np.sin(theta))
    return x_end, y_end, th_end


def _pose(q: ArrayLike, name: str) -> FloatArray:
    a = np.array(q, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise GeometryError(f"{name} must be a finite pose (x, y, theta) of shape (3,), got {q!r}")
    a[2] = wrap_to_pi(a[2])
    return a


def check_step(step: float) -> float:
    """Validate a sampling step (m): a finite number > 0."""
    try:
        h = float(step)
    except (TypeError, ValueError) as exc:
        raise GeometryError(f"step must be a finite number > 0 (m), got {step!r}") from exc
    if not np.isfinite(h) or h <= 0.0:
        raise GeometryError(f"step must be a finite number > 0 (m), got {step!r}")
    return h


@dataclass(frozen=True, eq=False)
class RobotPath:
    """A robot path from ``start``: segments of ``turns`` (k,), signed ``lengths`` (k,, m), ``radii`` (k,, m)."""

    start: FloatArray
    turns: FloatArray
    lengths: FloatArray
    radii: FloatArray

    def __post_init__(self) -> None:
        start = _pose(self.start, "start")
        arrays = [np.atleast_1d(np.array(a, dtype=float)) for a in (self.turns, self.lengths, self.radii)]
        turns, lengths, radii = np.broadcast_arrays(*arrays) if arrays[0].size else arrays
        if turns.ndim != 1 or not (turns.shape == lengths.shape == radii.shape):
            raise GeometryError(
                f"turns, lengths and radii must be 1-D of equal length, got {turns.shape}, {lengths.shape}, "
                f"{radii.shape}"
            )
        if not np.all(np.isin(turns, (-1.0, 0.0, 1.0))):
            raise GeometryError(f"turns must be -1 (right), 0 (straight) or +1 (left), got {turns.tolist()}")
        if not (np.all(np.isfinite(lengths)) and np.all(np.isfinite(radii)) and np.all(radii > 0.0)):
            raise GeometryError("segment lengths must be finite and radii finite and > 0 (m)")
        for name, arr in (("start", start), ("turns", turns), ("lengths", lengths), ("radii", radii)):
            arr = np.array(arr)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        # Segment start poses and cumulative distance, computed once (k is small).
        poses = np.empty((len(turns) + 1, 3))
        poses[0] = start
        for i in range(len(turns)):
            poses[i + 1] = advance(*poses[i], turns[i], lengths[i], radii[i])
        object.__setattr__(self, "_poses", poses)
        object.__setattr__(self, "_cum", np.concatenate(([0.0], np.cumsum(np.abs(lengths)))))

    @classmethod
    def straight(cls, start: ArrayLike, length: float) -> RobotPath:
        """A straight segment of signed length (m) from ``start``; negative drives in reverse."""
        return cls(start, [0.0], [length], [1.0])

    @classmethod
    def arc(cls, start: ArrayLike, turn: int, angle: float, radius: float) -> RobotPath:
        """A forward arc turning ``angle`` rad (>= 0) to the left (turn=+1) or right (turn=-1)."""
        return cls(start, [turn], [angle * radius], [radius])

    @classmethod
    def from_dubins(cls, path: DubinsPath) -> RobotPath:
        """The robot path of a `tailkit.dubins.DubinsPath` (three forward segments)."""
        turns = [{"L": 1.0, "S": 0.0, "R": -1.0}[c] for c in path.word]
        return cls(path.start, turns, path.segments, [path.radius] * 3)

    @property
    def length(self) -> float:
        """Distance driven (m), reverse segments counted positive."""
        return float(self._cum[-1])

    @property
    def end(self) -> FloatArray:
        """End pose (3,), heading in [-pi, pi)."""
        e = self._poses[-1].copy()
        e[2] = wrap_to_pi(e[2])
        return e

    def then(self, other: RobotPath, atol: float = 1e-6) -> RobotPath:
        """This path followed by ``other``, which must start where this one ends (within atol m / rad)."""
        gap = np.abs(np.r_[other.start[:2] - self.end[:2], wrap_to_pi(other.start[2] - self.end[2])])
        if np.any(gap > atol):
            raise GeometryError(f"paths do not join: this ends at {self.end.tolist()}, next starts at {other.start.tolist()}")
        return RobotPath(
            self.start, np.r_[self.turns, other.turns], np.r_[self.lengths, other.lengths], np.r_[self.radii, other.radii]
        )

    def pose_at(self, s: ArrayLike) -> FloatArray:
        """Poses (m, 3) at distances ``s`` (m, scalar or (m,)) driven from the start, s in [0, length]."""
        sa = np.atleast_1d(np.asarray(s, dtype=float))
        slack = 1e-9 * max(1.0, self.length)
        if sa.ndim != 1 or not np.all(np.isfinite(sa)) or np.any(sa < -slack) or np.any(sa > self.length + slack):
            raise GeometryError(f"s must be distances in [0, {self.length:.6g}] m along the path, got {s!r}")
        if len(self.turns) == 0:
            return np.repeat(self.end[None], len(sa), axis=0)
        sa = np.clip(sa, 0.0, self.length)
        i = np.clip(np.searchsorted(self._cum, sa, side="right") - 1, 0, len(self.turns) - 1)
        u = (sa - self._cum[i]) * np.sign(self.lengths[i])
        p = self._poses[i]
        x, y, th = advance(p[:, 0], p[:, 1], p[:, 2], self.turns[i], u, self.radii[i])
        return np.stack([x, y, wrap_to_pi(th)], axis=-1)

    def sample(self, step: float) -> FloatArray:
        """Poses (k, 3), k >= 2, every ``step`` m along the path, the first at start and the last at the end."""
        h = check_step(step)
        n = max(int(np.ceil(self.length / h - 1e-9)), 1)
        return self.pose_at(np.linspace(0.0, self.length, n + 1))
