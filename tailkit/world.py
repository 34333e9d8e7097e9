"""The arena and its static obstacles, with vectorized collision queries.

Units are SI (m, rad); poses are ``(x, y, theta)``.

Coordinate frame
----------------
The arena is an axis-aligned rectangle **centred on the origin**: ``x`` in ``[-width/2, width/2]`` and
``y`` in ``[-height/2, height/2]``. With the paper's 5.18 m x 4.27 m arena (Sec. VI-A) this means
``x`` in ``[-2.59, 2.59]`` and ``y`` in ``[-2.135, 2.135]``, so the paper's start ``(-1, 1)`` and goal
``(1, -1)`` (`tailkit.paper.START`, `tailkit.paper.GOAL`) lie well inside.

Obstacles
---------
:class:`Rectangle` (oriented box), :class:`Circle` and :class:`Polygon` (simple, convex or not, either
orientation) are frozen, hashable and compare by value. Their ``signed_distance`` is the exact
Euclidean signed distance to the boundary (negative inside). A rectangle is stored as given and
answers every query through its equivalent :class:`Polygon`, so there is a single polygon code path.

Conventions for "free"
----------------------
A point is free with clearance ``c`` when its distance to every wall and every obstacle is ``>= c``
(a point exactly on a boundary is free for ``c == 0``). Obstacles may extend past the walls; they are
not clipped. Every query accepts ``N`` points as an ``(N, 2)`` array, or a single ``(2,)`` point, in
which case it returns a numpy scalar. Wrong shapes, NaN/inf and bad parameters raise
:class:`~tailkit.errors.GeometryError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from tailkit.angles import rotation_matrices
from tailkit.errors import GeometryError
from tailkit.validation import generator, polygon_area

__all__ = [
    "ARENA_HEIGHT",
    "ARENA_WIDTH",
    "FIG12_OBSTACLE_SIZE",
    "SCENARIOS",
    "Circle",
    "Obstacle",
    "Polygon",
    "Rectangle",
    "World",
    "scenario",
]

ARENA_WIDTH = 5.18
"""Arena extent along x (m), Sec. VI-A."""
ARENA_HEIGHT = 4.27
"""Arena extent along y (m), Sec. VI-A."""
FIG12_OBSTACLE_SIZE = (0.6, 0.6)
"""Side lengths (m) of our Fig. 12 obstacle. The paper gives no dimensions; this is our reading."""
SCENARIOS = ("open", "obstacle")
"""Names accepted by :func:`scenario`."""

# Penetration (m) below which a segment touching a polygon boundary is not counted as entering it.
_SEGMENT_TOL = 1e-12
# Relative tolerance (fraction of the polygon's size) used when validating polygons.
_POLY_REL_TOL = 1e-12
# Upper bound on the elements of each (points x edges) temporary array.
_CHUNK_ELEMENTS = 1 << 18
# Rejection sampling: number of batches and largest batch before giving up.
_SAMPLE_MAX_BATCHES = 20
_SAMPLE_MAX_BATCH = 1 << 17

FloatResult = NDArray[np.float64] | np.float64
BoolResult = NDArray[np.bool_] | np.bool_


# --------------------------------------------------------------------------------------------------
# Input validation
# --------------------------------------------------------------------------------------------------


def _scalar(value: Any, name: str, *, minimum: float = -np.inf, strict: bool = False) -> float:
    """A finite float ``> minimum`` (``strict``) or ``>= minimum``, else GeometryError naming ``name``."""
    rng_txt = "finite number" if minimum == -np.inf else f"finite number {'>' if strict else '>='} {minimum}"
    if isinstance(value, bool | str) or np.ndim(value) != 0:
        raise GeometryError(f"{name} must be a {rng_txt}, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise GeometryError(f"{name} must be a {rng_txt}, got {value!r}") from None
    if not np.isfinite(out) or (out <= minimum if strict else out < minimum):
        raise GeometryError(f"{name} must be a {rng_txt}, got {out!r}")
    return out


def _float_array(value: Any, name: str, expected: str) -> NDArray[np.float64]:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise GeometryError(f"{name} must be a numeric array of shape {expected}: {exc}") from None
    return arr


def _check_finite(arr: NDArray[np.float64], name: str) -> None:
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise GeometryError(f"{name} must be finite (no NaN or inf); first bad entry at index {bad}")


def _readonly(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    arr = np.array(arr, dtype=float)  # private copy, so callers cannot mutate it through their array
    arr.flags.writeable = False
    return arr


def _vector2(value: Any, name: str) -> NDArray[np.float64]:
    arr = _float_array(value, name, "(2,)")
    if arr.shape != (2,):
        raise GeometryError(f"{name} must have shape (2,), got shape {arr.shape}")
    _check_finite(arr, name)
    return arr


def _points(points: ArrayLike, name: str = "points") -> tuple[NDArray[np.float64], bool]:
    """``(N, 2)`` float array and whether the input was a single ``(2,)`` point."""
    arr = _float_array(points, name, "(N, 2) or (2,)")
    single = arr.shape == (2,)
    if single:
        arr = arr.reshape(1, 2)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise GeometryError(f"{name} must have shape (N, 2) or (2,), got shape {arr.shape}")
    _check_finite(arr, name)
    return arr, single


def _poses(poses: ArrayLike, name: str, ndim: int) -> NDArray[np.float64]:
    expected = "(k, 3)" if ndim == 2 else "(M, k, 3)"
    arr = _float_array(poses, name, expected)
    if arr.ndim != ndim or arr.shape[-1] != 3:
        raise GeometryError(f"{name} must have shape {expected} (x, y, theta), got shape {arr.shape}")
    if arr.shape[-2] == 0:
        raise GeometryError(f"{name} must hold at least one pose sample (k >= 1), got shape {arr.shape}")
    _check_finite(arr, name)
    return arr


def _clearance_arg(clearance: Any, name: str = "clearance") -> float:
    return _scalar(clearance, f"{name} (m)", minimum=0.0)


def _finish(out: NDArray[Any], single: bool) -> Any:
    return out[0] if single else out


# --------------------------------------------------------------------------------------------------
# Vectorized geometry kernels (components passed separately to avoid (..., 2) temporaries)
# --------------------------------------------------------------------------------------------------


def _point_segment_distance(
    px: NDArray[np.float64],
    py: NDArray[np.float64],
    ax: NDArray[np.float64],
    ay: NDArray[np.float64],
    bx: NDArray[np.float64],
    by: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Distance (m) from points ``p`` to segments ``a -> b``; all arguments broadcast together."""
    ux, uy = bx - ax, by - ay
    wx, wy = px - ax, py - ay
    den = ux * ux + uy * uy
    t = np.clip((wx * ux + wy * uy) / np.where(den > 0.0, den, 1.0), 0.0, 1.0)
    return np.hypot(wx - t * ux, wy - t * uy)


def _segment_segment_distance(
    p0: NDArray[np.float64], p1: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Distance (m) between segments ``p0[n] -> p1[n]`` (N, 2) and ``a[e] -> b[e]`` (E, 2): (N, E)."""
    px0, py0 = p0[:, 0:1], p0[:, 1:2]
    px1, py1 = p1[:, 0:1], p1[:, 1:2]
    ax, ay, bx, by = a[None, :, 0], a[None, :, 1], b[None, :, 0], b[None, :, 1]
    dist = np.minimum(
        np.minimum(
            _point_segment_distance(px0, py0, ax, ay, bx, by),
            _point_segment_distance(px1, py1, ax, ay, bx, by),
        ),
        np.minimum(
            _point_segment_distance(ax, ay, px0, py0, px1, py1),
            _point_segment_distance(bx, by, px0, py0, px1, py1),
        ),
    )
    dx, dy = px1 - px0, py1 - py0
    fx, fy = bx - ax, by - ay
    o1 = dx * (ay - py0) - dy * (ax - px0)
    o2 = dx * (by - py0) - dy * (bx - px0)
    o3 = fx * (py0 - ay) - fy * (px0 - ax)
    o4 = fx * (py1 - ay) - fy * (px1 - ax)
    proper = (o1 * o2 < 0.0) & (o3 * o4 < 0.0)  # touching cases already give a zero endpoint distance
    return np.where(proper, 0.0, dist)


@numba.njit(cache=True, nogil=True)
def wall_clearance(x: float, y: float, half_width: float, half_height: float) -> float:  # pragma: no cover
    """Signed distance (m) from (x, y) to the walls of an arena centred on the origin: positive inside,
    exact Euclidean outside. Compiled, so compiled loops (`tailkit.planning.kernels`) call it too."""
    qx, qy = abs(x) - half_width, abs(y) - half_height
    ox, oy = max(qx, 0.0), max(qy, 0.0)
    return -(math.sqrt(ox * ox + oy * oy) + min(max(qx, qy), 0.0))


@numba.njit(cache=True, nogil=True)
def _wall_clearances(pts, half_width, half_height):  # pragma: no cover - compiled
    out = np.empty(pts.shape[0])
    for i in range(pts.shape[0]):
        out[i] = wall_clearance(pts[i, 0], pts[i, 1], half_width, half_height)
    return out


# --------------------------------------------------------------------------------------------------
# Obstacles
# --------------------------------------------------------------------------------------------------


class Obstacle:
    """Base class of the static obstacles. Subclasses are frozen dataclasses compared by value."""

    def _key(self) -> tuple[Any, ...]:  # pragma: no cover - every subclass overrides it
        raise NotImplementedError

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash((type(self).__name__, self._key()))

    @property
    def bounds(self) -> tuple[float, float, float, float]:  # pragma: no cover - overridden
        """Axis-aligned bounding box ``(xmin, ymin, xmax, ymax)`` (m)."""
        raise NotImplementedError

    def _signed_distance(self, pts: NDArray[np.float64]) -> NDArray[np.float64]:  # pragma: no cover
        raise NotImplementedError

    def _segments_free(
        self, p0: NDArray[np.float64], p1: NDArray[np.float64], clearance: float
    ) -> NDArray[np.bool_]:  # pragma: no cover
        raise NotImplementedError

    def signed_distance(self, points: ArrayLike) -> FloatResult:
        """Exact signed distance (m) from ``points`` (N, 2) to the boundary: (N,), negative inside.

        A single ``(2,)`` point gives a numpy scalar.
        """
        pts, single = _points(points)
        return _finish(self._signed_distance(pts), single)

    def segments_free(self, p0: ArrayLike, p1: ArrayLike, clearance: float = 0.0) -> BoolResult:
        """Whether each straight segment ``p0[n] -> p1[n]`` (N, 2) keeps ``clearance`` (m) from this obstacle.

        Exact (not sampled): True iff every point of the segment has ``signed_distance >= clearance``,
        up to a 1e-12 m tolerance for segments that only graze the boundary. Returns (N,) bool, or a
        numpy bool for ``(2,)`` endpoints.
        """
        a, b, single = _segment_args(p0, p1)
        return _finish(self._segments_free(a, b, _clearance_arg(clearance)), single)


@dataclass(frozen=True, eq=False)
class Polygon(Obstacle):
    """A simple polygon (convex or not, either orientation) given by its vertices.

    ``vertices``: (k, 2) array (m), ``k >= 3``, without repeating the first vertex at the end. The
    polygon must be simple (no self-intersection) with non-zero area.
    """

    vertices: NDArray[np.float64]
    _a: NDArray[np.float64] = field(init=False, repr=False)
    _b: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        name = "Polygon.vertices"
        v = _float_array(self.vertices, name, "(k, 2) with k >= 3")
        if v.ndim != 2 or v.shape[1] != 2:
            raise GeometryError(f"{name} must have shape (k, 2) with k >= 3, got shape {v.shape}")
        if v.shape[0] < 3:
            raise GeometryError(f"{name} must have at least 3 vertices (shape (k, 2), k >= 3), got {len(v)}")
        _check_finite(v, name)
        w = np.roll(v, -1, axis=0)
        scale = float(np.max(np.ptp(v, axis=0)))
        tol = _POLY_REL_TOL * max(scale, np.finfo(float).tiny)
        edge_len = np.hypot(*(w - v).T)
        if np.any(edge_len <= tol):
            i = int(np.argmax(edge_len <= tol))
            raise GeometryError(
                f"{name} must not repeat consecutive vertices (vertices {i} and {(i + 1) % len(v)} "
                "coincide; do not repeat the first vertex at the end)"
            )
        area = 0.5 * float(np.sum(v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]))
        if abs(area) <= tol * scale:
            raise GeometryError(f"{name} must enclose a non-zero area (> 0 m^2), got area {abs(area):g} m^2")
        _check_simple(v, w, tol, name)
        object.__setattr__(self, "vertices", _readonly(v))
        object.__setattr__(self, "_a", _readonly(v))
        object.__setattr__(self, "_b", _readonly(w))

    def _key(self) -> tuple[Any, ...]:
        return tuple(self.vertices.ravel().tolist())

    @property
    def area(self) -> float:
        """Enclosed area (m^2, positive for either orientation)."""
        return abs(polygon_area(self.vertices))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounding box ``(xmin, ymin, xmax, ymax)`` (m)."""
        lo, hi = self.vertices.min(axis=0), self.vertices.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def _signed_distance(self, pts: NDArray[np.float64]) -> NDArray[np.float64]:
        a, b = self._a, self._b
        ax, ay, bx, by = a[:, 0], a[:, 1], b[:, 0], b[:, 1]
        dy = by - ay
        safe_dy = np.where(dy != 0.0, dy, 1.0)
        out = np.empty(len(pts))
        step = max(1, _CHUNK_ELEMENTS // len(a))
        for s in range(0, len(pts), step):
            px, py = pts[s : s + step, 0:1], pts[s : s + step, 1:2]
            dist = _point_segment_distance(px, py, ax, ay, bx, by).min(axis=1)
            # Even-odd rule: count edges crossed by a ray from p towards +x.
            straddle = (ay > py) != (by > py)
            x_cross = ax + (py - ay) * (bx - ax) / safe_dy
            inside = np.count_nonzero(straddle & (px < x_cross), axis=1) % 2 == 1
            out[s : s + step] = np.where(inside, -dist, dist)
        return out

    def _segments_free(self, p0: NDArray[np.float64], p1: NDArray[np.float64], clearance: float) -> NDArray[np.bool_]:
        n = len(p0)
        dist = np.empty(n)
        step = max(1, _CHUNK_ELEMENTS // (4 * len(self._a)))
        for s in range(0, n, step):
            dist[s : s + step] = _segment_segment_distance(p0[s : s + step], p1[s : s + step], self._a, self._b).min(
                axis=1
            )
        free = dist >= clearance
        # A segment that does not meet the boundary lies entirely inside or entirely outside.
        apart = free & (dist > _SEGMENT_TOL)
        free[apart] = self._signed_distance(p0[apart]) >= 0.0
        touching = np.flatnonzero(free & ~apart)
        if touching.size:
            free[touching] = ~self._segments_enter(p0[touching], p1[touching])
        return free

    def _segments_enter(self, p0: NDArray[np.float64], p1: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether segments that touch the boundary enter the interior by more than the tolerance.

        Breakpoints along each segment (its ends, its line's intersections with every edge line, the
        projections of every vertex) contain every boundary contact, so each open interval between
        consecutive breakpoints is entirely inside, entirely outside or on the boundary: its midpoint
        classifies it. Extra breakpoints only refine the partition, so they are harmless.
        """
        a, b = self._a, self._b
        out = np.empty(len(p0), dtype=bool)
        step = max(1, _CHUNK_ELEMENTS // (2 * len(a) + 2))
        for s in range(0, len(p0), step):
            q0, q1 = p0[s : s + step], p1[s : s + step]
            d = q1 - q0
            dx, dy = d[:, 0:1], d[:, 1:2]
            fx, fy = (b - a)[None, :, 0], (b - a)[None, :, 1]
            wx, wy = a[None, :, 0] - q0[:, 0:1], a[None, :, 1] - q0[:, 1:2]
            cross = dx * fy - dy * fx
            with np.errstate(divide="ignore", invalid="ignore"):
                t_line = np.where(cross != 0.0, (wx * fy - wy * fx) / cross, np.nan)
                d2 = dx * dx + dy * dy
                t_vert = np.where(d2 > 0.0, (wx * dx + wy * dy) / d2, 0.0)
            ends = np.broadcast_to(np.array([0.0, 1.0]), (len(q0), 2))
            t = np.sort(np.clip(np.concatenate([ends, t_line, t_vert], axis=1), 0.0, 1.0), axis=1)
            mid = 0.5 * (t[:, :-1] + t[:, 1:])  # NaN (sorted last) propagates into unused slots
            valid = ~np.isnan(mid)
            rows = np.nonzero(valid)[0]
            m = mid[valid][:, None]
            pts = q0[rows] + m * d[rows]
            inside = self._signed_distance(pts) < -_SEGMENT_TOL
            out[s : s + step] = np.bincount(rows[inside], minlength=len(q0)) > 0
        return out


def _check_simple(v: NDArray[np.float64], w: NDArray[np.float64], tol: float, name: str) -> None:
    """Reject self-intersecting vertex lists (edges ``v[i] -> w[i]``)."""
    k = len(v)
    # Consecutive edges may only share their common vertex (no spike folding back on itself).
    prev = np.roll(v, 1, axis=0)
    spike = np.minimum(
        _point_segment_distance(w[:, 0], w[:, 1], prev[:, 0], prev[:, 1], v[:, 0], v[:, 1]),
        _point_segment_distance(prev[:, 0], prev[:, 1], v[:, 0], v[:, 1], w[:, 0], w[:, 1]),
    )
    if np.any(spike <= tol):
        i = int(np.argmax(spike <= tol))
        raise GeometryError(f"{name} must describe a simple polygon (edges fold back at vertex {i})")
    if k > 3:
        dist = _segment_segment_distance(v, w, v, w)
        rows, cols = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
        gap = (cols - rows) % k
        hit = (dist <= tol) & (gap >= 2) & (gap <= k - 2)
        if np.any(hit):
            ii, jj = np.argwhere(hit)[0]
            raise GeometryError(f"{name} must describe a simple polygon (edges {ii} and {jj} intersect)")


@dataclass(frozen=True, eq=False)
class Rectangle(Obstacle):
    """An oriented box: ``center`` (x, y) (m), ``size`` (width, height) (m, both > 0), ``angle`` (rad).

    ``width`` runs along the box's own x-axis, which is rotated by ``angle`` counter-clockwise from the
    world x-axis. All queries go through the equivalent :class:`Polygon` (:attr:`polygon`).
    """

    center: NDArray[np.float64]
    size: NDArray[np.float64]
    angle: float = 0.0
    _polygon: Polygon = field(init=False, repr=False)

    def __post_init__(self) -> None:
        c = _vector2(self.center, "Rectangle.center")
        sz = _vector2(self.size, "Rectangle.size")
        if np.any(sz <= 0.0):
            raise GeometryError(f"Rectangle.size (width, height) must both be > 0 m, got {tuple(sz)}")
        ang = _scalar(self.angle, "Rectangle.angle (rad)")
        half = 0.5 * sz
        local = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]) * half
        corners = c + local @ rotation_matrices(ang).T
        object.__setattr__(self, "center", _readonly(c))
        object.__setattr__(self, "size", _readonly(sz))
        object.__setattr__(self, "angle", ang)
        object.__setattr__(self, "_polygon", Polygon(corners))

    def _key(self) -> tuple[Any, ...]:
        return (*self.center.tolist(), *self.size.tolist(), self.angle)

    @property
    def polygon(self) -> Polygon:
        """The equivalent polygon (corners counter-clockwise)."""
        return self._polygon

    @property
    def corners(self) -> NDArray[np.float64]:
        """The four corners (4, 2) (m), counter-clockwise, read-only."""
        return self._polygon.vertices

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounding box ``(xmin, ymin, xmax, ymax)`` (m)."""
        return self._polygon.bounds

    def _signed_distance(self, pts: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._polygon._signed_distance(pts)

    def _segments_free(self, p0: NDArray[np.float64], p1: NDArray[np.float64], clearance: float) -> NDArray[np.bool_]:
        return self._polygon._segments_free(p0, p1, clearance)


@dataclass(frozen=True, eq=False)
class Circle(Obstacle):
    """A disc: ``center`` (x, y) (m) and ``radius`` (m, > 0)."""

    center: NDArray[np.float64]
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _readonly(_vector2(self.center, "Circle.center")))
        radius = _scalar(self.radius, "Circle.radius (m)", minimum=0.0, strict=True)
        object.__setattr__(self, "radius", radius)

    def _key(self) -> tuple[Any, ...]:
        return (*self.center.tolist(), self.radius)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounding box ``(xmin, ymin, xmax, ymax)`` (m)."""
        (cx, cy), r = self.center.tolist(), self.radius
        return cx - r, cy - r, cx + r, cy + r

    def _signed_distance(self, pts: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.hypot(pts[:, 0] - self.center[0], pts[:, 1] - self.center[1]) - self.radius

    def _segments_free(self, p0: NDArray[np.float64], p1: NDArray[np.float64], clearance: float) -> NDArray[np.bool_]:
        cx, cy = self.center
        d = _point_segment_distance(cx, cy, p0[:, 0], p0[:, 1], p1[:, 0], p1[:, 1])
        return d - self.radius >= clearance


def _segment_args(p0: ArrayLike, p1: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], bool]:
    a, single_a = _points(p0, "p0")
    b, single_b = _points(p1, "p1")
    if a.shape != b.shape or single_a != single_b:
        shape_a = (2,) if single_a else a.shape
        shape_b = (2,) if single_b else b.shape
        raise GeometryError(f"p0 and p1 must have the same shape (N, 2) or (2,), got {shape_a} and {shape_b}")
    return a, b, single_a


# --------------------------------------------------------------------------------------------------
# World
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class World:
    """The arena (origin-centred rectangle, ``width`` x ``height`` m) and its static obstacles.

    The free space is ``x`` in ``[-width/2, width/2]``, ``y`` in ``[-height/2, height/2]`` minus the
    obstacles. Defaults are the paper's 5.18 m x 4.27 m arena, where start ``(-1, 1)`` and goal
    ``(1, -1)`` lie inside.
    """

    width: float = ARENA_WIDTH
    height: float = ARENA_HEIGHT
    obstacles: tuple[Obstacle, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", _scalar(self.width, "World.width (m)", minimum=0.0, strict=True))
        object.__setattr__(self, "height", _scalar(self.height, "World.height (m)", minimum=0.0, strict=True))
        if isinstance(self.obstacles, Obstacle):
            raise GeometryError("World.obstacles must be a sequence of obstacles, got a single obstacle")
        try:
            obstacles = tuple(self.obstacles)
        except TypeError:
            raise GeometryError(
                f"World.obstacles must be a sequence of Rectangle/Circle/Polygon, got {self.obstacles!r}"
            ) from None
        for i, obs in enumerate(obstacles):
            if not isinstance(obs, Obstacle):
                raise GeometryError(
                    f"World.obstacles[{i}] must be a Rectangle, Circle or Polygon, got {type(obs).__name__}"
                )
        object.__setattr__(self, "obstacles", obstacles)

    # ----- construction -------------------------------------------------------------------------

    @classmethod
    def paper(cls) -> World:
        """The open 5.18 m x 4.27 m arena of Sec. VI-A (no obstacles)."""
        return cls()

    @classmethod
    def fig12(cls) -> World:
        """The obstacle scenario of Fig. 12: one static box between start (-1, 1) and goal (1, -1).

        The paper gives no dimensions; our reading is an axis-aligned 0.6 m x 0.6 m square centred at
        the origin (:data:`FIG12_OBSTACLE_SIZE`), which blocks the straight start-goal line while
        leaving ample room to drive around it.
        """
        return cls().with_obstacles(Rectangle(np.zeros(2), np.asarray(FIG12_OBSTACLE_SIZE, dtype=float)))

    def with_obstacles(self, *obstacles: Obstacle) -> World:
        """A new World with ``obstacles`` appended to this one's."""
        return replace(self, obstacles=self.obstacles + tuple(obstacles))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Arena box ``(xmin, ymin, xmax, ymax)`` (m)."""
        hw, hh = 0.5 * self.width, 0.5 * self.height
        return -hw, -hh, hw, hh

    # ----- point queries ------------------------------------------------------------------------

    def _wall_clearance(self, pts: NDArray[np.float64]) -> NDArray[np.float64]:
        """Signed distance (m) to the walls, positive inside the arena (exact Euclidean outside)."""
        return _wall_clearances(np.ascontiguousarray(pts), 0.5 * self.width, 0.5 * self.height)

    def _clearance(self, pts: NDArray[np.float64]) -> NDArray[np.float64]:
        out = self._wall_clearance(pts)
        for obs in self.obstacles:
            out = np.minimum(out, obs._signed_distance(pts))
        return out

    def clearance(self, points: ArrayLike) -> FloatResult:
        """Distance (m) from ``points`` (N, 2) to the nearest wall or obstacle: (N,).

        Negative when a point is inside an obstacle or outside the arena. A ``(2,)`` point gives a
        numpy scalar.
        """
        pts, single = _points(points)
        return _finish(self._clearance(pts), single)

    def points_free(self, points: ArrayLike, clearance: float = 0.0) -> BoolResult:
        """Whether ``points`` (N, 2) are at least ``clearance`` (m, >= 0) from every wall and obstacle.

        Returns (N,) bool (a numpy bool for a ``(2,)`` point). Boundary points are free when
        ``clearance == 0``.
        """
        pts, single = _points(points)
        return _finish(self._clearance(pts) >= _clearance_arg(clearance), single)

    def discs_free(self, centers: ArrayLike, radius: float) -> BoolResult:
        """Whether discs of ``radius`` (m, >= 0) at ``centers`` (N, 2) are free: (N,) bool.

        The manipulated object is such a disc; this is :meth:`points_free` with ``clearance=radius``.
        """
        return self.points_free(centers, clearance=_clearance_arg(radius, "radius"))

    # ----- path queries -------------------------------------------------------------------------

    def _samples_free(self, poses: NDArray[np.float64], clearance: float) -> NDArray[np.bool_]:
        """(..., k, 3) sampled poses -> (...,) whether every sample's position is free."""
        free = self._clearance(poses[..., :2].reshape(-1, 2)) >= clearance
        return np.asarray(free.reshape(poses.shape[:-1]).all(axis=-1))

    def path_free(self, poses: ArrayLike, clearance: float = 0.0) -> bool:
        """Whether every sample of one robot path, poses (k, 3) ``(x, y, theta)``, is free.

        Only positions are tested (the robot is treated as a point with ``clearance`` in m).
        """
        arr = _poses(poses, "poses", 2)
        return bool(self._samples_free(arr, _clearance_arg(clearance)))

    def paths_free(self, paths: ArrayLike, clearance: float = 0.0) -> NDArray[np.bool_]:
        """:meth:`path_free` for a stack of ``M`` paths (M, k, 3): (M,) bool."""
        arr = _poses(paths, "paths", 3)
        return self._samples_free(arr, _clearance_arg(clearance))

    def segments_free(self, p0: ArrayLike, p1: ArrayLike, clearance: float = 0.0) -> BoolResult:
        """Whether straight segments ``p0[n] -> p1[n]`` (N, 2) are free with ``clearance`` (m): (N,) bool.

        Exact, not sampled: True iff every point of the segment satisfies :meth:`points_free` (up to a
        1e-12 m tolerance for segments grazing a polygon). Since the arena is convex, the walls only
        need the endpoints. ``(2,)`` endpoints give a numpy bool.
        """
        a, b, single = _segment_args(p0, p1)
        c = _clearance_arg(clearance)
        free = (self._wall_clearance(a) >= c) & (self._wall_clearance(b) >= c)
        for obs in self.obstacles:
            idx = np.flatnonzero(free)
            if idx.size == 0:
                break
            free[idx] = obs._segments_free(a[idx], b[idx], c)
        return _finish(free, single)

    # ----- sampling -----------------------------------------------------------------------------

    def sample_free(self, n: int, rng: np.random.Generator, clearance: float = 0.0) -> NDArray[np.float64]:
        """``n`` positions (n, 2) (m) drawn uniformly from the free space with ``clearance`` (m).

        Rejection sampling in vectorized batches from ``rng`` (a :class:`numpy.random.Generator`; the
        same seed gives the same points). Raises GeometryError when the free space is essentially empty
        (too few acceptances after a bounded number of batches).
        """
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
            raise GeometryError(f"n must be an integer >= 0, got {n!r}")
        generator(rng, error=GeometryError)
        c = _clearance_arg(clearance)
        n = int(n)
        hw, hh = 0.5 * self.width - c, 0.5 * self.height - c
        if hw < 0.0 or hh < 0.0:
            raise GeometryError(
                f"clearance {c} m leaves no free space in a {self.width} m x {self.height} m arena "
                f"(must be <= {0.5 * min(self.width, self.height)} m)"
            )
        chunks: list[NDArray[np.float64]] = []
        have, tried = 0, 0
        for _ in range(_SAMPLE_MAX_BATCHES):
            if have >= n:
                break
            need = n - have
            rate = (have + 1.0) / (tried + 1.0)  # smoothed acceptance estimate
            batch = int(min(_SAMPLE_MAX_BATCH, max(256, 1.2 * need / rate)))
            cand = rng.uniform((-hw, -hh), (hw, hh), size=(batch, 2))
            ok = cand[self._clearance(cand) >= c]
            chunks.append(ok[:need])
            have += len(chunks[-1])
            tried += batch
        if have < n:
            raise GeometryError(
                f"free space is essentially empty with clearance {c} m: accepted {have} of {tried} "
                f"uniform samples, needed {n}"
            )
        return np.concatenate(chunks, axis=0) if chunks else np.empty((0, 2))


def scenario(name: str) -> World:
    """A named scenario: ``"open"`` (:meth:`World.paper`) or ``"obstacle"`` (:meth:`World.fig12`)."""
    builders = {"open": World.paper, "obstacle": World.fig12}
    if not isinstance(name, str) or name not in builders:
        raise GeometryError(f"unknown scenario {name!r}; allowed names: {', '.join(SCENARIOS)}")
    return builders[name]()
