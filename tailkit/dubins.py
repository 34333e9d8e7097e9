"""Exact, vectorized Dubins curves: shortest forward-only paths with a bounded turning radius.

A Dubins car drives forward at unit speed and turns with curvature at most ``1 / radius``. Dubins (1957)
showed that a shortest path between two poses is one of six *words*: three segments, each a left arc (L,
counter-clockwise, curvature ``+1/radius``), a right arc (R, clockwise, curvature ``-1/radius``) or a
straight line (S)::

    WORDS = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")

Units and conventions
---------------------
* A pose is ``(x, y, theta)`` in m, m, rad; ``theta`` is measured counter-clockwise from +x. Headings may
  be given in any range; they are wrapped to [-pi, pi) on input and every returned heading is in [-pi, pi).
* ``radius`` is the minimum turning radius in m; ``DubinsPath.segments`` are ground arc lengths in m (not
  lengths normalized by the radius, not turning angles).
* **Coincident start and goal** (positions within ``1e-10 * radius``, headings within 1e-10 rad): the path
  has length 0, word ``"LSL"`` and segments ``(0, 0, 0)``. More generally, words whose lengths agree to
  1e-12 (relative) are ties, broken in the order of ``WORDS``.
* **Tolerance.** Rounding is resolved in favour of the shorter path whenever that path still ends within
  ``1e-10 * radius`` (position) and 1e-10 rad (heading) of the goal. Lengths agree with an exact-arithmetic
  solution to about that accuracy too (and far better for generic poses: ~1e-15 relative).
* **No spurious loops.** An arc whose turning angle lies within 1e-10 rad of a full turn is a rounding
  artefact (``mod 2*pi`` of a tiny negative angle); it is set to 0. Where an angle is ill-conditioned
  (a word's first and last circles almost concentric, so the direction between their centres is mostly
  rounding noise), the variants with a zero first or last arc are tried as well and kept if they reach the
  goal within the tolerance. So a goal on a turning circle of the start gets the pure arc, not the arc
  plus ``2*pi*radius``, and a goal straight ahead gets the straight line.
* **Tangent cases.** When a word is barely feasible (inner tangent LSR/RSL with touching circles:
  ``D**2 - 4`` within ``4e-10`` of 0; CCC with circles 4 radii apart: ``D - 4`` within 1e-10), the
  square-root / arc-cosine argument is clamped to the tangent value instead of declaring the word
  infeasible (or letting ``sqrt`` amplify rounding into the angles). Infeasible words have infinite length.
* **CCC words** (RLR, LRL) use the long middle arc, ``2*pi - acos(...)`` (between pi and 2*pi): a CCC path
  whose middle arc is shorter than pi is never optimal.

Method
------
Coordinates are divided by ``radius`` (unit turning circles) and taken relative to the start position.
Each pose has a left and a right turning circle with centres ``(x - sin(theta), y + cos(theta))`` and
``(x + sin(theta), y - cos(theta))``. With ``v`` the vector between the centres of the first and last circle
of a word and ``D = |v|``:

* LSL, RSR (outer tangent): straight length ``D``, straight heading ``psi = atan2(v)``.
* LSR, RSL (inner tangent, needs ``D >= 2``): straight length ``p = sqrt(D**2 - 4)``,
  ``psi = atan2(v) +- atan2(2, p)``; ``D**2 - 4`` is expanded so that short hops keep their digits.
* LRL, RLR (needs ``D <= 4``): the middle circle touches both, its centre is at angle ``atan2(v) +- acos(D/4)``
  from the first centre.

The turning angles follow from the headings at the tangent points. One compiled core (:func:`_solve`)
evaluates all six words for N pose pairs at once; :func:`shortest_path`, :func:`all_paths` and
:func:`path_lengths` all use it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from tailkit.angles import TWO_PI, mod_angle, wrap_angle, wrap_to_pi
from tailkit.errors import GeometryError
from tailkit.validation import FloatArray, positive_number

__all__ = ["WORDS", "WORD_TURNS", "DubinsPath", "all_paths", "path_lengths", "shortest_path", "shortest_segments"]

WORDS: tuple[str, ...] = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")
"""The six Dubins words, in the order used by word indices and for breaking ties."""

_TOL = 1e-10
"""Tolerance in normalized units (length / radius) and rad for loops, tangencies and coincident poses."""

_TIE = 1e-12
"""Relative length difference below which two words count as tied (the first in ``WORDS`` is taken)."""

WORD_TURNS = np.array([[{"L": 1.0, "R": -1.0, "S": 0.0}[c] for c in w] for w in WORDS])
"""Segment turns of every word (6, 3), indexed like ``WORDS``: +1 left, -1 right, 0 straight."""

_CHUNK = 1 << 15
"""Pose pairs per block in :func:`path_lengths` (keeps the working set of the core in cache)."""


# --------------------------------------------------------------------------------------------------
# Input validation
# --------------------------------------------------------------------------------------------------


def _check_radius(radius: float) -> float:
    """Return ``radius`` (m) as a float, or raise GeometryError if it is not a finite positive number."""
    return positive_number(radius, "radius")


def _as_float_array(value: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise GeometryError(f"{name} must be numeric, got {value!r}") from exc


def _check_finite(a: NDArray[np.float64], name: str) -> None:
    bad = ~np.isfinite(a)
    if bad.any():
        if a.ndim == 1:
            raise GeometryError(f"{name} contains NaN or inf: {a.tolist()}")
        rows = np.flatnonzero(bad.any(axis=-1))
        raise GeometryError(
            f"{name} contains NaN or inf in {rows.size} row(s); first bad row {rows[0]}: {a[rows[0]].tolist()}"
        )


def _as_pose(q: ArrayLike, name: str) -> NDArray[np.float64]:
    """Validate one pose; returns a (3,) float array with the heading wrapped to [-pi, pi)."""
    a = _as_float_array(q, name)
    if a.shape != (3,):
        raise GeometryError(f"{name} must have shape (3,) = (x, y, theta), got shape {a.shape}")
    _check_finite(a, name)
    return np.array([a[0], a[1], float(wrap_to_pi(a[2]))])


def _as_pose_array(q: ArrayLike, name: str) -> NDArray[np.float64]:
    """Validate poses of shape (N, 3) or (3,); returns a float array of the same shape."""
    a = _as_float_array(q, name)
    if not (a.shape == (3,) or (a.ndim == 2 and a.shape[1] == 3)):
        raise GeometryError(f"{name} must have shape (N, 3) or (3,) = (x, y, theta), got shape {a.shape}")
    _check_finite(a, name)
    return a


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
    s0, c0 = np.sin(theta), np.cos(theta)
    x_end = np.where(arc, x + turn * radius * (np.sin(th_end) - s0), x + u * c0)
    y_end = np.where(arc, y - turn * radius * (np.cos(th_end) - c0), y + u * s0)
    return x_end, y_end, th_end


@numba.njit(cache=True, nogil=True)
def advance_pose(x: float, y: float, theta: float, turn: float, u: float, radius: float) -> tuple[float, float, float]:
    """`advance` for one pose, compiled (compiled loops call it: `tailkit.paths`, `tailkit.planning.kernels`)."""
    th_end = theta + turn * u / radius
    if turn != 0.0:
        return (
            x + turn * radius * (math.sin(th_end) - math.sin(theta)),
            y - turn * radius * (math.cos(th_end) - math.cos(theta)),
            th_end,
        )
    return x + u * math.cos(theta), y + u * math.sin(theta), th_end


# --------------------------------------------------------------------------------------------------
# Vectorized core
# --------------------------------------------------------------------------------------------------


@numba.njit(cache=True, nogil=True)
def _arc(angle: float) -> float:  # pragma: no cover - compiled
    """Turning angle of an arc (rad): ``mod_2pi(angle)``, with values within _TOL of a full turn set to 0
    (a full turn that is only there through rounding of a tiny negative angle is a spurious loop)."""
    a = mod_angle(angle)
    # (a < 0: mod_2pi returns the smallest negative subnormals unchanged, as x / 2*pi underflows to -0.)
    return 0.0 if a > TWO_PI - _TOL or a < 0.0 else a


@numba.njit(cache=True, nogil=True)
def _csc(vx, vy, inner, p2, th0, th1, c0, s0, c1, s1, left, right, first, last):  # pragma: no cover - compiled
    """A CSC word in normalized units; ``v`` joins the centres of its first and last circle.

    ``p2`` is ``|v|**2 - 4`` for LSR/RSL (``inner``); ``first``/``last`` are the turns (+1 L, -1 R) of the
    two arcs; ``(c0, s0) = (cos th0, sin th0)``, ``(c1, s1)`` likewise; ``left`` and ``right`` are the left
    and right turning angles from th0 to th1. Returns (t, p, q, t + p + q), ``inf`` if the word is infeasible.

    With ``u`` the direction ``psi`` of the straight and ``n`` its left normal, ``v = p*u + k*n`` where
    ``k = last - first`` (0 for LSL/RSR, -2 for LSR, +2 for RSL).
    """
    k = last - first
    if not inner:
        p = math.sqrt(vx * vx + vy * vy)
        psi = math.atan2(vy, vx)
    else:
        # Touching circles: p2 ~ 0 up to rounding, possibly slightly negative. Taking p = 0 there moves the
        # end point by |D - 2| <= _TOL (the length changes by O(p**3)) and keeps sqrt from amplifying
        # rounding errors into the angles.
        p2 = 0.0 if abs(p2) <= 4.0 * _TOL else p2
        p = math.sqrt(p2) if p2 >= 0.0 else math.nan  # NaN where infeasible
        # psi = atan2(v) + first * atan2(2, p), as one atan2 of v rotated by that angle.
        psi = math.atan2(vy * p + (2.0 * first) * vx, vx * p - (2.0 * first) * vy)
    t = _arc(first * (psi - th0))
    q = _arc(last * (th1 - psi))

    # psi is ill-conditioned when the circles (nearly) coincide, and psi rounded to just below th0 (or
    # past th1) turns a zero arc into a full loop. So also try a straight that starts at once (psi = th0,
    # t = 0) or ends the path (psi = th1, q = 0), and take it where it still reaches the goal within _TOL
    # (the residual is the offset between the circle it ends on and the true last circle) and saves a loop.
    total = t + p + q
    for at_start in (True, False):
        c, s = (c0, s0) if at_start else (c1, s1)
        normal = vy * c - vx * s - k
        if abs(normal) > _TOL:  # cheap pre-filter; hits are rare
            continue
        along = vx * c + vy * s
        if abs(normal) + max(-along, 0.0) > _TOL:
            continue
        p_c = max(along, 0.0)
        turn = (left if last > 0 else right) if at_start else (left if first > 0 else right)
        if not (turn + p_c >= total - math.pi):  # saves a loop; a NaN (infeasible) nominal loses too
            p = p_c
            t, q = (0.0, turn) if at_start else (turn, 0.0)
            total = turn + p_c
    if inner and math.isnan(total):
        return math.inf, math.inf, math.inf, math.inf
    return t, p, q, total


@numba.njit(cache=True, nogil=True)
def _ccc(vx, vy, th0, th1, c0, s0, c1, s1, turn):  # pragma: no cover - compiled
    """LRL (turn=+1) or RLR (turn=-1) with the long middle arc; ``v`` joins the outer circles' centres.

    ``(c0, s0) = (cos th0, sin th0)``, ``(c1, s1)`` likewise. Returns (t, p, q, t + p + q) in normalized
    units, ``inf`` if infeasible (circles more than 4 apart).
    """
    d = math.sqrt(vx * vx + vy * vy)
    if not d <= 4.0 + _TOL:
        return math.inf, math.inf, math.inf, math.inf
    # Circles 4 apart (middle arc exactly pi): acos would amplify rounding near 1, and d may exceed 4 by
    # rounding. Taking acos(1) moves the end point by |d - 4| <= _TOL.
    delta = turn * math.acos(1.0 if d >= 4.0 - _TOL else 0.25 * d)
    gamma = math.atan2(vy, vx)
    half_pi = turn * (0.5 * math.pi)
    head_a = gamma + delta + half_pi  # heading at the first tangent point
    head_b = gamma + math.pi - delta + half_pi  # heading at the second tangent point
    tt = _arc(turn * (head_a - th0))
    pp = _arc(turn * (head_a - head_b))
    qq = _arc(turn * (th1 - head_b))

    # gamma is ill-conditioned when the outer circles nearly coincide (middle arc ~ 2*pi), and a first or
    # last arc of ~0 can then come out as a full loop. Also try the middle circle that touches the start
    # (t = 0: the start's other turning circle) or the goal (q = 0), as for CSC words.
    for at_start in (True, False):
        if at_start:  # w = (middle centre) - (last centre)
            wx, wy = 2.0 * turn * s0 - vx, -2.0 * turn * c0 - vy
        else:  # w = (middle centre) - (first centre)
            wx, wy = vx + 2.0 * turn * s1, vy - 2.0 * turn * c1
        if abs(math.sqrt(wx * wx + wy * wy) - 2.0) > _TOL:
            continue
        head = math.atan2(wy, wx) + half_pi
        if at_start:
            t_c, p_c, q_c = 0.0, _arc(turn * (th0 - head)), _arc(turn * (th1 - head))
        else:
            t_c, p_c, q_c = _arc(turn * (head - th0)), _arc(turn * (head - th1)), 0.0
        if (t_c + p_c + q_c < tt + pp + qq - math.pi) and (p_c >= math.pi - 1e-6 or p_c == 0.0):
            tt, pp, qq = t_c, p_c, q_c
    return tt, pp, qq, tt + pp + qq


@numba.njit(cache=True, nogil=True)
def _words(x, y, a0, a1):  # pragma: no cover - compiled
    """All six words for one pose pair in normalized units: a tuple, indexed like ``WORDS``, of
    (t, p, q, t + p + q); see :func:`_solve`."""
    s0, c0 = math.sin(a0), math.cos(a0)
    s1, c1 = math.sin(a1), math.cos(a1)
    # Vectors between turning-circle centres (left: (x - sin, y + cos), right: (x + sin, y - cos)), with
    # the heading terms grouped so that short hops do not lose digits to cancellation.
    ds, dc, ss, sc = s1 - s0, c1 - c0, s1 + s0, c1 + c0
    llx, lly = x - ds, y + dc  # left circle at the start -> left circle at the goal
    rrx, rry = x + ds, y - dc
    # |v|**2 - 4 for LSR (+) and RSL (-), expanded likewise: d**2 +- 2 (dx ss - dy sc) - (ds**2 + dc**2).
    base = x * x + y * y - (ds * ds + dc * dc)
    cross = 2.0 * (x * ss - y * sc)
    left, right = _arc(a1 - a0), _arc(a0 - a1)
    lsl = _csc(llx, lly, False, 0.0, a0, a1, c0, s0, c1, s1, left, right, 1.0, 1.0)
    # Coincident poses: length 0, word LSL (wins every tie as WORDS[0]).
    if abs(x) < _TOL and abs(y) < _TOL and abs(wrap_angle(a1 - a0)) < _TOL:
        lsl = (0.0, 0.0, 0.0, 0.0)
    return (
        lsl,
        _csc(rrx, rry, False, 0.0, a0, a1, c0, s0, c1, s1, left, right, -1.0, -1.0),  # RSR
        _csc(x + ss, y - sc, True, base + cross, a0, a1, c0, s0, c1, s1, left, right, 1.0, -1.0),  # LSR
        _csc(x - ss, y + sc, True, base - cross, a0, a1, c0, s0, c1, s1, left, right, -1.0, 1.0),  # RSL
        _ccc(rrx, rry, a0, a1, c0, s0, c1, s1, -1.0),  # RLR
        _ccc(llx, lly, a0, a1, c0, s0, c1, s1, 1.0),  # LRL
    )


@numba.njit(cache=True, nogil=True)
def _solve(dx, dy, th0, th1):  # pragma: no cover - compiled
    """All six words for n pose pairs in normalized units, compiled (one pair at a time, no temporaries).

    Parameters: ``dx, dy`` goal position minus start position divided by the radius, shape (n,);
    ``th0, th1`` start and goal headings in rad, shape (n,).

    Returns ``segs`` of shape (6, 3, n): for each word of ``WORDS`` its three segment lengths divided by
    the radius (turning angles in rad for arcs), and ``totals`` (6, n), their sums. Infeasible words hold
    ``inf``.
    """
    n = dx.shape[0]
    segs = np.empty((6, 3, n))
    totals = np.empty((6, n))
    for i in range(n):
        words = _words(dx[i], dy[i], th0[i], th1[i])
        for w in range(6):
            segs[w, 0, i], segs[w, 1, i], segs[w, 2, i], totals[w, i] = words[w]
    return segs, totals


@numba.njit(cache=True, nogil=True)
def shortest_pair(x0, y0, th0, x1, y1, th1, radius):  # pragma: no cover - compiled
    """The shortest word from pose (x0, y0, th0) to (x1, y1, th1) for compiled callers: (word index, three
    ground segment lengths in m), exactly as :func:`shortest_segments` gives them (same ties, same bits)."""
    inv_r = 1.0 / radius
    words = _words((x1 - x0) * inv_r, (y1 - y0) * inv_r, wrap_angle(th0), wrap_angle(th1))
    k = _best((words[0][3], words[1][3], words[2][3], words[3][3], words[4][3], words[5][3]))
    t, p, q, _ = words[k]
    return k, t * radius, p * radius, q * radius


@numba.njit(cache=True, nogil=True)
def _best(totals):  # pragma: no cover - compiled
    """Index of the shortest of the six words' ``totals`` (6,), ties within 1e-12 relative going to the first
    word of ``WORDS`` (so rounding does not make a straight line come out as "RSL")."""
    best = totals[0]
    for w in range(1, 6):
        best = min(best, totals[w])
    limit = best + _TIE * (1.0 + best)
    k = 5
    for w in range(4, -1, -1):
        if totals[w] <= limit:
            k = w
    return k


@numba.njit(cache=True, nogil=True)
def _pick(totals):  # pragma: no cover - compiled
    """`_best` of every column of ``totals`` (6, n): the shortest word's index per pose pair, (n,)."""
    n = totals.shape[1]
    k = np.empty(n, np.intp)
    for i in range(n):
        k[i] = _best(totals[:, i])
    return k


def _solve_poses(q0: NDArray, q1: NDArray, radius: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validated poses of shape (n, 3) -> normalized segments (6, 3, n) and totals (6, n); see :func:`_solve`."""
    inv_r = 1.0 / radius
    return _solve(
        np.ascontiguousarray((q1[:, 0] - q0[:, 0]) * inv_r),
        np.ascontiguousarray((q1[:, 1] - q0[:, 1]) * inv_r),
        np.ascontiguousarray(wrap_to_pi(q0[:, 2])),
        np.ascontiguousarray(wrap_to_pi(q1[:, 2])),
    )


# --------------------------------------------------------------------------------------------------
# Paths
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class DubinsPath:
    """One Dubins path: three segments of the word ``word`` driven from ``start``.

    Attributes:
        start: start pose (x, y, theta) in m, m, rad, shape (3,); theta in [-pi, pi).
        goal: goal pose in m, m, rad, shape (3,); theta in [-pi, pi).
        radius: turning radius of the arcs, m.
        word: one of ``WORDS``, e.g. ``"LSR"``.
        segments: ground length of each of the three segments, m, shape (3,).

    The arrays are stored as read-only copies. The path is built to end at ``goal``; :meth:`pose_at`
    evaluates the segments in closed form, so ``pose_at(length)`` reproduces ``goal`` up to rounding.
    """

    start: NDArray[np.float64]
    goal: NDArray[np.float64]
    radius: float
    word: str
    segments: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _check_radius(self.radius))
        if self.word not in WORDS:
            raise GeometryError(f"word must be one of {WORDS}, got {self.word!r}")
        object.__setattr__(self, "start", _as_pose(self.start, "start"))
        object.__setattr__(self, "goal", _as_pose(self.goal, "goal"))
        seg = _as_float_array(self.segments, "segments").copy()
        if seg.shape != (3,):
            raise GeometryError(f"segments must have shape (3,), got shape {seg.shape}")
        if not np.all(np.isfinite(seg)) or np.any(seg < 0.0):
            raise GeometryError(f"segments must be finite and >= 0 (m), got {seg.tolist()}")
        for name, arr in (("start", self.start), ("goal", self.goal)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        seg.setflags(write=False)
        object.__setattr__(self, "segments", seg)

    @property
    def length(self) -> float:
        """Total path length, m."""
        return float(self.segments.sum())

    @property
    def word_index(self) -> int:
        """Index of ``word`` in ``WORDS``."""
        return WORDS.index(self.word)

    @property
    def turns(self) -> NDArray[np.float64]:
        """Turn of each segment (3,): +1 left, -1 right, 0 straight."""
        return WORD_TURNS[self.word_index]

    def _segment_starts(self) -> tuple[NDArray, NDArray, NDArray]:
        """Poses at the start of each segment (shape (3, 3)), cumulative start lengths (3,), turns (3,)."""
        turns = self.turns
        starts = np.empty((3, 3))
        pose = tuple(self.start)
        for i in range(3):  # three segments, not one iteration per sample
            starts[i] = pose
            pose = advance(pose[0], pose[1], pose[2], turns[i], self.segments[i], self.radius)
        cum = np.concatenate(([0.0], np.cumsum(self.segments)[:2]))
        return starts, cum, turns

    def pose_at(self, s: ArrayLike) -> NDArray[np.float64]:
        """Poses at arc lengths ``s`` (m, scalar or shape (m,)) from the start; returns shape (m, 3).

        ``s`` must lie in [0, length]; values outside by at most ``1e-9 * max(1, length)`` m are clipped.
        Headings are wrapped to [-pi, pi). Vectorized: no Python loop over the samples.
        """
        sa = np.atleast_1d(_as_float_array(s, "s"))
        if sa.ndim != 1:
            raise GeometryError(f"s must be a scalar or have shape (m,), got shape {sa.shape}")
        length = self.length
        slack = 1e-9 * max(1.0, length)
        if not np.all(np.isfinite(sa)) or np.any(sa < -slack) or np.any(sa > length + slack):
            bad = sa[~(np.isfinite(sa) & (sa >= -slack) & (sa <= length + slack))]
            raise GeometryError(f"s must lie in [0, {length!r}] m (the path length), got {bad[:5].tolist()}")
        sa = np.clip(sa, 0.0, length)
        starts, cum, turns = self._segment_starts()
        idx = np.searchsorted(cum[1:], sa, side="right")
        x, y, th = advance(starts[idx, 0], starts[idx, 1], starts[idx, 2], turns[idx], sa - cum[idx], self.radius)
        return np.stack([x, y, wrap_to_pi(th)], axis=-1)

    def sample(self, step: float) -> NDArray[np.float64]:
        """Poses every ``step`` metres along the path, shape (k, 3) with k >= 2.

        Rows are at arc lengths 0, step, 2*step, ... and a final row at the path length, so every gap is at
        most ``step`` (a final remainder shorter than 1e-9 * step is absorbed into the previous gap rather
        than giving a near-duplicate row). The first row is exactly ``start`` and the last exactly
        ``goal``; headings are in [-pi, pi). A path of length 0 gives two rows.
        """
        h = positive_number(step, "step")
        length = self.length
        s = h * np.arange(int(np.floor(length / h)) + 1)
        s = s[s <= length]
        if s.size > 1 and length - s[-1] <= 1e-9 * h:
            s[-1] = length
        else:
            s = np.append(s, length)
        poses = self.pose_at(s)
        poses[0] = self.start
        poses[-1] = self.goal
        return poses


def _path_from_segments(q0: NDArray, q1: NDArray, radius: float, k: int, seg: NDArray) -> DubinsPath:
    return DubinsPath(start=q0, goal=q1, radius=radius, word=WORDS[k], segments=seg * radius)


def shortest_path(q0: ArrayLike, q1: ArrayLike, radius: float) -> DubinsPath:
    """Shortest Dubins path from pose ``q0`` to pose ``q1``.

    Args:
        q0: start pose (x, y, theta) in m, m, rad, shape (3,).
        q1: goal pose, shape (3,).
        radius: minimum turning radius, m (> 0).

    Returns:
        The shortest of the six words (ties broken in ``WORDS`` order).

    Raises:
        GeometryError: on a non-positive or non-finite radius, a pose of the wrong shape, or NaN/inf.
    """
    r = _check_radius(radius)
    a, b = _as_pose(q0, "q0"), _as_pose(q1, "q1")
    segs, totals = _solve_poses(a[None], b[None], r)
    k = int(_pick(totals)[0])
    segs = segs[:, :, 0]
    return _path_from_segments(a, b, r, k, segs[k])


def all_paths(q0: ArrayLike, q1: ArrayLike, radius: float) -> dict[str, DubinsPath]:
    """Every feasible word's path from ``q0`` to ``q1`` (shapes (3,), m and rad; radius in m).

    Returns a dict keyed by word in ``WORDS`` order; infeasible words (LSR/RSL with intersecting, LRL/RLR
    with distant turning circles) are left out. LSL and RSR are always present.
    """
    r = _check_radius(radius)
    a, b = _as_pose(q0, "q0"), _as_pose(q1, "q1")
    segs = _solve_poses(a[None], b[None], r)[0][:, :, 0]
    return {WORDS[k]: _path_from_segments(a, b, r, k, segs[k]) for k in range(len(WORDS)) if np.isfinite(segs[k, 0])}


def _pose_pairs(Q0: ArrayLike, Q1: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate and broadcast start and goal poses to two (N, 3) arrays."""
    a, b = _as_pose_array(Q0, "Q0"), _as_pose_array(Q1, "Q1")
    if a.ndim == 1:
        a = np.broadcast_to(a, b.shape if b.ndim == 2 else (1, 3))
    if b.ndim == 1:
        b = np.broadcast_to(b, a.shape)
    if a.shape != b.shape:
        raise GeometryError(f"Q0 and Q1 must hold the same number of poses N: got shapes {a.shape} and {b.shape}")
    return a, b


def _shortest_chunks(a: NDArray, b: NDArray, r: float):
    """For blocks of ``_CHUNK`` pose pairs: (slice, segments (6, 3, m), totals (6, m), shortest word (m,))."""
    for lo in range(0, len(a), _CHUNK):
        sl = slice(lo, min(lo + _CHUNK, len(a)))
        segs, totals = _solve_poses(a[sl], b[sl], r)
        yield sl, segs, totals, _pick(totals)


def shortest_segments(Q0: ArrayLike, Q1: ArrayLike, radius: float) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Shortest Dubins word and its segment lengths for N pose pairs, fully vectorized.

    Args:
        Q0: start poses (x, y, theta) in m, m, rad, shape (N, 3), or one pose of shape (3,) used for all.
        Q1: goal poses, shape (N, 3) or (3,).
        radius: minimum turning radius, m (> 0).

    Returns:
        Word indices into ``WORDS``, shape (N,), and segment ground lengths in m, shape (N, 3).

    Raises:
        GeometryError: on a bad radius, bad shapes, mismatched N, or NaN/inf in the poses.
    """
    r = _check_radius(radius)
    a, b = _pose_pairs(Q0, Q1)
    segments = np.empty((len(a), 3))
    words = np.empty(len(a), dtype=np.intp)
    for sl, segs, _, k in _shortest_chunks(a, b, r):
        words[sl] = k
        segments[sl] = segs[k, :, np.arange(len(k))] * r
    return words, segments


def path_lengths(
    Q0: ArrayLike, Q1: ArrayLike, radius: float, return_words: bool = False
) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Shortest Dubins path lengths for N pose pairs, fully vectorized.

    Args:
        Q0: start poses (x, y, theta) in m, m, rad, shape (N, 3), or one pose of shape (3,) used for all.
        Q1: goal poses, shape (N, 3) or (3,).
        radius: minimum turning radius, m (> 0).
        return_words: also return the index into ``WORDS`` of each shortest word.

    Returns:
        Lengths in m, shape (N,) (N = 1 if both inputs have shape (3,)); with ``return_words`` also an int
        array of shape (N,).

    Raises:
        GeometryError: on a bad radius, bad shapes, mismatched N, or NaN/inf in the poses.
    """
    r = _check_radius(radius)
    a, b = _pose_pairs(Q0, Q1)
    lengths = np.empty(len(a))
    words = np.empty(len(a), dtype=np.intp)
    for sl, _, totals, k in _shortest_chunks(a, b, r):
        words[sl] = k
        lengths[sl] = totals[k, np.arange(len(k))] * r
    return (lengths, words) if return_words else lengths
