"""Robot paths: sequences of circular arcs and straight segments, driven forward or in reverse.

Every robot motion of tailkit is such a path (Sec. IV-A of the paper): Dubins paths, the hairpin that
wraps the tail around the object, the straight drag, the reverse that releases the tail, and the circle at
steering lock of the strike. A segment has a turn (+1 left arc, -1 right arc, 0 straight), a signed length
in metres (negative: driven in reverse, heading unchanged in sense) and an arc radius in metres.

Poses are (x, y, theta) in m, m, rad; returned headings are wrapped to [-pi, pi).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np
from numpy.typing import ArrayLike

from tailkit.angles import wrap_to_pi
from tailkit.dubins import DubinsPath, advance, advance_pose
from tailkit.errors import GeometryError
from tailkit.validation import FloatArray, pose, positive_number


def check_step(step: float) -> float:
    """Validate a sampling step (m): a finite number > 0."""
    return positive_number(step, "step")


@numba.njit(cache=True, nogil=True)
def _segment_table(starts, turns, lengths, radii):  # pragma: no cover - compiled
    """Start pose of every segment and its cumulative distance: shapes (N, S+1, 3) and (N, S+1)."""
    n, k = turns.shape
    poses = np.empty((n, k + 1, 3))
    cum = np.empty((n, k + 1))
    for j in range(n):
        x, y, th = starts[j, 0], starts[j, 1], starts[j, 2]
        poses[j, 0, 0], poses[j, 0, 1], poses[j, 0, 2] = x, y, th
        cum[j, 0] = 0.0
        for i in range(k):
            x, y, th = advance_pose(x, y, th, turns[j, i], lengths[j, i], radii[j, i])
            poses[j, i + 1, 0], poses[j, i + 1, 1], poses[j, i + 1, 2] = x, y, th
            cum[j, i + 1] = cum[j, i] + abs(lengths[j, i])
    return poses, cum


@dataclass(frozen=True, eq=False)
class PathBatch:
    """N robot paths of S segments each, for vectorized sampling and collision checks.

    Attributes:
        starts: (N, 3) start poses.
        turns: (N, S) segment turns, -1, 0 or +1.
        lengths: (N, S) signed segment lengths (m); zero-length segments pad shorter paths.
        radii: (N, S) arc radii (m), > 0.
        segment_poses: (N, S+1, 3) the pose where each segment starts, then the end pose (headings unwrapped).
        cumulative_lengths: (N, S+1) distance driven (m) up to each of those poses; reverse counts positive.
    """

    starts: FloatArray
    turns: FloatArray
    lengths: FloatArray
    radii: FloatArray
    segment_poses: FloatArray = field(init=False, repr=False)
    cumulative_lengths: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        starts = np.array(self.starts, dtype=float)
        if starts.ndim != 2 or starts.shape[1] != 3 or not np.all(np.isfinite(starts)):
            raise GeometryError(f"starts must be finite poses of shape (N, 3), got shape {starts.shape}")
        arrays = [np.array(a, dtype=float) for a in (self.turns, self.lengths, self.radii)]
        try:
            turns, lengths, radii = (np.broadcast_to(a, arrays[1].shape).copy() for a in arrays)
        except ValueError:
            turns = lengths = radii = None
        if lengths is None or lengths.ndim != 2 or lengths.shape[0] != len(starts):
            raise GeometryError(
                f"turns, lengths and radii must have shape (N, S) with N = {len(starts)}, got "
                f"{[a.shape for a in arrays]}"
            )
        if not np.all(np.isin(turns, (-1.0, 0.0, 1.0))):
            raise GeometryError(f"turns must be -1 (right), 0 (straight) or +1 (left), got {np.unique(turns)}")
        if not (np.all(np.isfinite(lengths)) and np.all(np.isfinite(radii)) and np.all(radii > 0.0)):
            raise GeometryError("segment lengths must be finite and radii finite and > 0 (m)")
        starts[:, 2] = wrap_to_pi(starts[:, 2])
        self._store(starts, turns, lengths, radii)

    @classmethod
    def trusted(cls, starts: FloatArray, turns: FloatArray, lengths: FloatArray, radii: FloatArray) -> PathBatch:
        """A batch from arrays a compiled producer made valid (shapes as the attributes, finite, turns in
        {-1, 0, +1}, radii > 0, start headings in [-pi, pi)): no checks and no copies; the arrays are frozen."""
        batch = object.__new__(cls)
        batch._store(starts, turns, lengths, radii)
        return batch

    def _store(self, starts: FloatArray, turns: FloatArray, lengths: FloatArray, radii: FloatArray) -> None:
        for name, arr in (("starts", starts), ("turns", turns), ("lengths", lengths), ("radii", radii)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        poses, cum = _segment_table(starts, turns, lengths, radii)
        object.__setattr__(self, "segment_poses", poses)
        object.__setattr__(self, "cumulative_lengths", cum)

    def __len__(self) -> int:
        return len(self.starts)

    @property
    def total_lengths(self) -> FloatArray:
        """Distance driven along each path (m), shape (N,); reverse segments count positive."""
        return self.cumulative_lengths[:, -1].copy()

    @property
    def ends(self) -> FloatArray:
        """End poses (N, 3), headings in [-pi, pi)."""
        e = self.segment_poses[:, -1].copy()
        e[:, 2] = wrap_to_pi(e[:, 2])
        return e

    def poses_at(self, s: ArrayLike) -> FloatArray:
        """Poses (N, k, 3) at distances s (N, k) driven along each path (clipped to [0, length])."""
        sa = np.asarray(s, dtype=float)
        if sa.ndim != 2 or sa.shape[0] != len(self):
            raise GeometryError(f"s must have shape (N, k) with N = {len(self)}, got shape {sa.shape}")
        sa = np.clip(sa, 0.0, self.cumulative_lengths[:, -1:])
        k = self.turns.shape[1]
        rows = np.arange(len(self))[:, None]
        if k == 0:
            return np.repeat(self.ends[:, None], sa.shape[1], axis=1)
        i = np.minimum((sa[:, :, None] >= self.cumulative_lengths[:, None, 1:]).sum(axis=2), k - 1)
        # Zero-length padding segments share a cumulative distance; the count above skips past them.
        u = (sa - self.cumulative_lengths[rows, i]) * np.sign(self.lengths[rows, i])
        p = self.segment_poses[rows, i]
        x, y, th = advance(p[..., 0], p[..., 1], p[..., 2], self.turns[rows, i], u, self.radii[rows, i])
        return np.stack([x, y, wrap_to_pi(th)], axis=-1)

    def sample(self, k: int) -> FloatArray:
        """k >= 2 poses along each path, evenly spaced in distance from start to end: shape (N, k, 3)."""
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 2:
            raise GeometryError(f"k (poses a path) must be an integer >= 2, got {k!r}")
        return self.poses_at(self.cumulative_lengths[:, -1:] * np.linspace(0.0, 1.0, int(k))[None, :])

    def path(self, i: int) -> RobotPath:
        """Path i as a `RobotPath`, without its zero-length padding."""
        keep = self.lengths[i] != 0.0
        return RobotPath(self.starts[i], self.turns[i][keep], self.lengths[i][keep], self.radii[i][keep])


@dataclass(frozen=True, eq=False)
class RobotPath:
    """One robot path from ``start`` (3,): segments of ``turns``, signed ``lengths`` (m) and ``radii`` (m)."""

    start: FloatArray
    turns: FloatArray
    lengths: FloatArray
    radii: FloatArray
    _batch: PathBatch = field(init=False, repr=False)

    def __post_init__(self) -> None:
        start = pose(self.start, "start", wrap=True)
        arrays = [np.atleast_1d(np.array(a, dtype=float)) for a in (self.turns, self.lengths, self.radii)]
        if any(a.ndim != 1 for a in arrays) or len({a.shape for a in arrays}) != 1:
            raise GeometryError(
                f"turns, lengths and radii must be 1-D of equal length, got {[a.shape for a in arrays]}"
            )
        batch = PathBatch(start[None], *(a[None] for a in arrays))
        object.__setattr__(self, "_batch", batch)
        for name, arr in (
            ("start", batch.starts[0]),
            ("turns", batch.turns[0]),
            ("lengths", batch.lengths[0]),
            ("radii", batch.radii[0]),
        ):
            object.__setattr__(self, name, arr)

    @classmethod
    def straight(cls, start: ArrayLike, length: float) -> RobotPath:
        """A straight segment of signed length (m) from ``start``; negative drives in reverse."""
        return cls(np.asarray(start, dtype=float), np.zeros(1), np.array([length], dtype=float), np.ones(1))

    @classmethod
    def arc(cls, start: ArrayLike, turn: int, angle: float, radius: float) -> RobotPath:
        """A forward arc turning ``angle`` rad (>= 0) to the left (turn=+1) or right (turn=-1)."""
        if not np.isfinite(angle) or angle < 0:
            raise GeometryError(f"angle must be a finite turn >= 0 rad (reverse with a negative length), got {angle!r}")
        return cls(
            np.asarray(start, dtype=float),
            np.array([turn], dtype=float),
            np.array([angle * radius]),
            np.array([radius]),
        )

    @classmethod
    def from_dubins(cls, path: DubinsPath) -> RobotPath:
        """The robot path of a `tailkit.dubins.DubinsPath` (three forward segments)."""
        return cls(path.start, np.asarray(path.turns, dtype=float), path.segments, np.full(3, path.radius))

    @property
    def length(self) -> float:
        """Distance driven (m), reverse segments counted positive."""
        return float(self._batch.total_lengths[0])

    @property
    def end(self) -> FloatArray:
        """End pose (3,), heading in [-pi, pi)."""
        return self._batch.ends[0]

    def then(self, other: RobotPath, atol: float = 1e-6) -> RobotPath:
        """This path followed by ``other``, which must start where this one ends (within atol m / rad)."""
        gap = np.abs(np.r_[other.start[:2] - self.end[:2], wrap_to_pi(other.start[2] - self.end[2])])
        if np.any(gap > atol):
            raise GeometryError(
                f"paths do not join: this ends at {self.end.tolist()}, next starts at {other.start.tolist()}"
            )
        return RobotPath(
            self.start,
            np.r_[self.turns, other.turns],
            np.r_[self.lengths, other.lengths],
            np.r_[self.radii, other.radii],
        )

    def pose_at(self, s: ArrayLike) -> FloatArray:
        """Poses (m, 3) at distances ``s`` (m, scalar or (m,)) driven from the start, s in [0, length]."""
        sa = np.atleast_1d(np.asarray(s, dtype=float))
        slack = 1e-9 * max(1.0, self.length)
        if sa.ndim != 1 or not np.all(np.isfinite(sa)) or np.any(sa < -slack) or np.any(sa > self.length + slack):
            raise GeometryError(f"s must be distances in [0, {self.length:.6g}] m along the path, got {s!r}")
        return self._batch.poses_at(sa[None])[0]

    def sample(self, step: float) -> FloatArray:
        """Poses (k, 3), k >= 2, every ``step`` m along the path, the first at start and the last at the end."""
        h = check_step(step)
        n = max(int(np.ceil(self.length / h - 1e-9)), 1)
        return self.pose_at(np.linspace(0.0, self.length, n + 1))
