"""Tests of tailkit.world: obstacles, signed distances and the arena's collision queries."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tailkit import paper
from tailkit.errors import GeometryError
from tailkit.world import (
    SCENARIOS,
    Circle,
    Polygon,
    Rectangle,
    World,
    scenario,
)

OBJECT_RADIUS = 0.075  # the paper's cylinder (m)
L_SHAPE = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]])
coord = st.floats(-3.0, 3.0, allow_nan=False)
points_st = st.lists(st.tuples(coord, coord), min_size=1, max_size=30).map(np.array)

PAPER_START_XY, PAPER_GOAL_XY = paper.START[:2], paper.GOAL[:2]


def reference_signed_distance(vertices: np.ndarray, p: tuple[float, float]) -> float:
    """Independent scalar oracle: winding number for the sign, edge loop for the distance."""
    px, py = p
    best, winding = math.inf, 0
    k = len(vertices)
    for i in range(k):
        (ax, ay), (bx, by) = vertices[i], vertices[(i + 1) % k]
        ux, uy = bx - ax, by - ay
        t = max(0.0, min(1.0, ((px - ax) * ux + (py - ay) * uy) / (ux * ux + uy * uy)))
        best = min(best, math.hypot(px - ax - t * ux, py - ay - t * uy))
        side = ux * (py - ay) - uy * (px - ax)
        if ay <= py < by and side > 0:
            winding += 1
        elif by <= py < ay and side < 0:
            winding -= 1
    return -best if winding else best


# ------------------------------------------------------------------------------------------------
# Signed distance of each shape
# ------------------------------------------------------------------------------------------------


def test_circle_signed_distance_known_points():
    c = Circle((1.0, -1.0), 0.5)
    pts = [(1.0, -1.0), (1.5, -1.0), (1.0, -0.75), (4.0, 3.0)]
    np.testing.assert_allclose(c.signed_distance(pts), [-0.5, 0.0, -0.25, 4.5], atol=1e-15)


def test_rectangle_signed_distance_known_points():
    r = Rectangle((0.0, 0.0), (2.0, 1.0))
    pts = [(0.0, 0.0), (0.9, 0.0), (1.0, 0.2), (2.0, 0.0), (2.0, 1.5), (0.0, -3.0), (-1.0, 0.5)]
    expected = [-0.5, -0.1, 0.0, 1.0, math.sqrt(2.0), 2.5, 0.0]
    np.testing.assert_allclose(r.signed_distance(pts), expected, atol=1e-15)


def test_triangle_signed_distance_known_points():
    tri = Polygon([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]])
    # Hypotenuse 3x + 4y = 12 is 12/5 from the origin; (1, 1) is (12 - 7)/5 = 1 from it and 1 from the legs.
    pts = [(1.0, 1.0), (0.5, 0.25), (2.0, 1.5), (-1.0, -1.0), (4.0, 3.0), (2.0, -2.0)]
    expected = [-1.0, -0.25, 0.0, math.sqrt(2.0), (3 * 4 + 4 * 3 - 12) / 5.0, 2.0]
    np.testing.assert_allclose(tri.signed_distance(pts), expected, atol=1e-14)


def test_rotated_rectangle_known_points():
    # A 2 m square turned 45 deg has corners at distance sqrt(2) along the axes.
    r = Rectangle((0.0, 0.0), (2.0, 2.0), angle=math.pi / 4)
    np.testing.assert_allclose(r.corners, [[0, -(2**0.5)], [2**0.5, 0], [0, 2**0.5], [-(2**0.5), 0]], atol=1e-15)
    pts = [(2.0, 0.0), (0.0, 0.0), (0.5, 0.5), (2.0, 2.0)]
    expected = [2.0 - math.sqrt(2.0), -1.0, 1.0 / math.sqrt(2.0) - 1.0, math.hypot(2, 2) - 1.0]
    np.testing.assert_allclose(r.signed_distance(pts), expected, atol=1e-14)


@settings(max_examples=50, deadline=None)
@given(
    cx=coord,
    cy=coord,
    w=st.floats(0.01, 3.0),
    h=st.floats(0.01, 3.0),
    angle=st.floats(-10.0, 10.0),
    pts=points_st,
)
def test_rotated_rectangle_equals_polygon(cx, cy, w, h, angle, pts):
    rect = Rectangle((cx, cy), (w, h), angle=angle)
    c, s = math.cos(angle), math.sin(angle)
    corners = [(cx + c * x - s * y, cy + s * x + c * y) for x, y in [(-w / 2, -h / 2), (w / 2, -h / 2)]]
    corners += [(cx + c * x - s * y, cy + s * x + c * y) for x, y in [(w / 2, h / 2), (-w / 2, h / 2)]]
    poly = Polygon(corners[::-1])  # clockwise on purpose
    np.testing.assert_allclose(rect.signed_distance(pts), poly.signed_distance(pts), atol=1e-12)
    ref = [reference_signed_distance(np.array(corners), tuple(p)) for p in pts]
    np.testing.assert_allclose(rect.signed_distance(pts), ref, atol=1e-12)


@pytest.mark.parametrize("orientation", [1, -1])
def test_l_shape_inside_outside(orientation):
    poly = Polygon(L_SHAPE[::orientation])
    pts = [(0.5, 0.5), (1.5, 0.5), (0.5, 1.5), (1.5, 1.5), (1.0, 1.5), (3.0, 0.5), (0.9, 1.9), (1.2, 1.1)]
    pts += [(3.0, 3.0), (0.9, 0.95)]
    expected = [-0.5, -0.5, -0.5, 0.5, 0.0, 1.0, -0.1, 0.1, math.sqrt(5.0), -math.hypot(0.1, 0.05)]
    np.testing.assert_allclose(poly.signed_distance(pts), expected, atol=1e-14)
    assert poly.area == pytest.approx(3.0)


@settings(max_examples=40, deadline=None)
@given(pts=points_st)
def test_l_shape_matches_reference(pts):
    poly = Polygon(L_SHAPE)
    ref = [reference_signed_distance(L_SHAPE, tuple(p)) for p in pts]
    np.testing.assert_allclose(poly.signed_distance(pts), ref, atol=1e-12)


@pytest.mark.parametrize(
    "obstacle",
    [Circle((0.2, 0.1), 0.4), Rectangle((0.1, 0.0), (0.5, 1.2), 0.3), Polygon(L_SHAPE - 1.0)],
    ids=["circle", "rectangle", "l-shape"],
)
def test_vectorized_equals_per_point(obstacle):
    pts = np.random.default_rng(1).uniform(-2.0, 2.0, size=(200, 2))
    batch = obstacle.signed_distance(pts)
    assert batch.shape == (200,)
    single = [obstacle.signed_distance(p) for p in pts]
    assert all(np.ndim(s) == 0 for s in single)
    np.testing.assert_array_equal(batch, single)


def test_large_batch_is_chunked_consistently():
    # 64 edges x 10 000 points exceeds the temporary-array budget, so the query runs in chunks.
    phi = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
    star = np.c_[np.cos(phi), np.sin(phi)] * np.where(np.arange(64) % 2 == 0, 1.0, 0.5)[:, None]
    poly = Polygon(star)
    pts = np.random.default_rng(2).uniform(-1.2, 1.2, size=(10_000, 2))
    got = poly.signed_distance(pts)
    idx = np.arange(0, 10_000, 97)
    np.testing.assert_allclose(got[idx], [reference_signed_distance(star, tuple(pts[i])) for i in idx], atol=1e-12)


def test_empty_batch():
    assert Circle((0, 0), 1).signed_distance(np.empty((0, 2))).shape == (0,)
    assert World.fig12().points_free(np.empty((0, 2))).shape == (0,)


# ------------------------------------------------------------------------------------------------
# Obstacles as values
# ------------------------------------------------------------------------------------------------


def test_obstacles_are_frozen_readonly_and_compare_by_value():
    verts = L_SHAPE.copy()
    poly = Polygon(verts)
    verts[0, 0] = 99.0  # the polygon keeps its own copy
    assert poly.vertices[0, 0] == 0.0
    with pytest.raises(ValueError, match="read-only"):
        poly.vertices[0, 0] = 1.0
    rect = Rectangle([0.0, 0.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="read-only"):
        rect.center[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        rect.angle = 1.0  # type: ignore[misc]
    assert Polygon(L_SHAPE) == poly and hash(Polygon(L_SHAPE)) == hash(poly)
    assert Rectangle((0, 0), (1, 2)) == rect and Rectangle((0, 0), (1, 2), 0.1) != rect
    assert Circle((0, 0), 1) == Circle([0.0, 0.0], 1.0) and Circle((0, 0), 1) != rect
    assert len({World.fig12(), World.fig12(), World.paper()}) == 2


def test_bounds():
    assert Circle((1, 2), 0.5).bounds == (0.5, 1.5, 1.5, 2.5)
    assert Polygon(L_SHAPE).bounds == (0.0, 0.0, 2.0, 2.0)
    np.testing.assert_allclose(Rectangle((0, 0), (2, 2), math.pi / 4).bounds, [-(2**0.5), -(2**0.5), 2**0.5, 2**0.5])
    assert World().bounds == (-2.59, -2.135, 2.59, 2.135)


# ------------------------------------------------------------------------------------------------
# World: arena, clearance, discs
# ------------------------------------------------------------------------------------------------


def test_paper_arena_is_origin_centred_and_contains_start_and_goal():
    w = World.paper()
    assert (w.width, w.height, w.obstacles) == (5.18, 4.27, ())
    assert w.points_free(paper.START[:2]) and w.points_free(paper.GOAL[:2])
    assert w.discs_free([PAPER_START_XY, PAPER_GOAL_XY], OBJECT_RADIUS).all()


def test_arena_walls():
    w = World()
    pts = [(0.0, 0.0), (2.5, 0.0), (0.0, -2.0), (2.59, 0.0), (3.0, 0.0), (3.0, 3.0), (-2.0, 2.2)]
    expected = [2.135, 0.09, 0.135, 0.0, -0.41, -math.hypot(0.41, 0.865), -0.065]
    np.testing.assert_allclose(w.clearance(pts), expected, atol=1e-12)
    np.testing.assert_array_equal(w.points_free(pts), [True, True, True, True, False, False, False])
    np.testing.assert_array_equal(w.points_free(pts, clearance=0.1), [True, False, True, False, False, False, False])


def test_clearance_combines_walls_and_obstacles():
    w = World.fig12().with_obstacles(Circle((-2.0, 0.0), 0.2))
    pts = [(0.0, 0.0), (0.5, 0.0), (-2.0, 0.0), (-2.5, 0.0), (0.0, 2.0)]
    np.testing.assert_allclose(w.clearance(pts), [-0.3, 0.2, -0.2, 0.09, 0.135], atol=1e-12)
    assert np.ndim(w.clearance((0.5, 0.0))) == 0


def test_disc_clearance():
    w = World.fig12()  # 0.6 m square at the origin
    r = OBJECT_RADIUS
    centers = [(0.3 + r, 0.0), (0.3 + r - 1e-3, 0.0), (2.59 - r, 0.0), (2.59 - r + 1e-3, 0.0)]
    centers += [(0.36, 0.36), (0.35, 0.35)]  # off the corner (0.3, 0.3) by 0.085 m and 0.071 m
    expected = [True, False, True, False, True, False]
    np.testing.assert_array_equal(w.discs_free(centers, r), expected)
    np.testing.assert_array_equal(w.discs_free(centers, r), w.points_free(centers, clearance=r))
    assert w.discs_free((1.0, 1.0), r) and np.ndim(w.discs_free((1.0, 1.0), r)) == 0


def test_with_obstacles_returns_new_world():
    base = World.paper()
    circ = Circle((1.0, 1.0), 0.1)
    more = base.with_obstacles(circ, Rectangle((0, 0), (0.1, 0.1)))
    assert base.obstacles == () and more.obstacles[0] is circ and len(more.obstacles) == 2
    assert World(obstacles=[circ]).obstacles == (circ,)


def test_scenarios():
    assert SCENARIOS == ("open", "obstacle")
    assert scenario("open") == World.paper()
    obs = scenario("obstacle")
    assert obs == World.fig12() and len(obs.obstacles) == 1
    assert obs.discs_free([PAPER_START_XY, PAPER_GOAL_XY], OBJECT_RADIUS).all()
    assert not obs.segments_free(PAPER_START_XY, PAPER_GOAL_XY, clearance=OBJECT_RADIUS)
    assert not obs.points_free((0.0, 0.0))


# ------------------------------------------------------------------------------------------------
# Paths and segments
# ------------------------------------------------------------------------------------------------


def _polyline(waypoints, per_leg=50):
    pts = [np.linspace(a, b, per_leg, endpoint=False) for a, b in zip(waypoints[:-1], waypoints[1:], strict=True)]
    xy = np.vstack([*pts, np.array(waypoints[-1:], dtype=float)])
    theta = np.zeros((len(xy), 1))
    return np.hstack([xy, theta])


def test_path_queries():
    w = World.fig12()
    through = _polyline([PAPER_START_XY, PAPER_GOAL_XY], per_leg=100)
    around = _polyline([PAPER_START_XY, (1.0, 1.0), PAPER_GOAL_XY])
    assert not w.path_free(through)
    assert w.path_free(around) and isinstance(w.path_free(around), bool)
    np.testing.assert_array_equal(w.paths_free(np.stack([through, around])), [False, True])
    assert w.path_free(around, clearance=0.5) and not w.path_free(around, clearance=1.5)
    outside = _polyline([PAPER_START_XY, (3.0, 1.0)])
    assert not w.path_free(outside)
    assert w.paths_free(np.empty((0, 5, 3))).shape == (0,)


def test_segments_match_path_samples_and_handle_walls():
    w = World.fig12()
    p0 = np.array([PAPER_START_XY, PAPER_START_XY, (0.0, 0.0), (2.0, 0.0)])
    p1 = np.array([PAPER_GOAL_XY, (1.0, 1.0), (1.0, 1.0), (3.0, 0.0)])
    np.testing.assert_array_equal(w.segments_free(p0, p1), [False, True, False, False])
    np.testing.assert_array_equal(w.segments_free(p0, p1, clearance=0.8), [False, False, False, False])
    assert w.segments_free((-1.0, 1.0), (1.0, 1.0), clearance=0.7)
    assert np.ndim(w.segments_free((-1.0, 1.0), (1.0, 1.0))) == 0


def test_segment_query_catches_thin_corner_that_sampling_misses():
    # A 1 cm square turned 45 deg: its top corner reaches y = 7.07 mm; the segment at y = 6 mm clips it.
    w = World().with_obstacles(Rectangle((0.0, 0.0), (0.01, 0.01), angle=math.pi / 4))
    a, b = (-1.05, 0.006), (0.95, 0.006)
    samples = _polyline([a, b], per_leg=20)
    assert w.path_free(samples)  # 0.1 m sample spacing steps over the corner
    assert not w.segments_free(a, b)
    assert w.segments_free((-1.05, 0.0075), (0.95, 0.0075))
    gap = 0.0075 - 0.005 * math.sqrt(2.0)
    assert w.segments_free((-1.05, 0.0075), (0.95, 0.0075), clearance=gap - 1e-9)
    assert not w.segments_free((-1.05, 0.0075), (0.95, 0.0075), clearance=gap + 1e-9)


def test_segments_grazing_polygons():
    sq = Polygon([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    l_shape = Polygon(L_SHAPE)
    cases = [
        (sq, (-1.0, 0.0), (2.0, 0.0), True),  # along an edge
        (sq, (0.0, 0.0), (1.0, 0.0), True),  # exactly an edge
        (sq, (-1.0, -1.0), (2.0, 2.0), False),  # diagonal through two corners
        (sq, (-1.0, 2.0), (2.0, -1.0), False),  # anti-diagonal through two corners
        (sq, (1.0, 2.0), (2.0, 1.0), True),  # near but not touching
        (sq, (0.0, 2.0), (2.0, 0.0), True),  # touches a single corner
        (sq, (0.2, 0.2), (0.8, 0.8), False),  # entirely inside
        (l_shape, (0.5, 2.5), (2.5, 0.5), True),  # touches vertices (1, 2) and (2, 1), crosses the notch
        (l_shape, (1.0, 3.0), (1.0, 1.0), True),  # runs down the re-entrant edge
        (l_shape, (1.0, 3.0), (1.0, 0.5), False),  # ... and on into the interior
        (l_shape, (2.0, 2.0), (0.0, 0.0), False),  # enters at the re-entrant corner
        (l_shape, (1.5, 1.5), (3.0, 1.5), True),  # inside the notch
    ]
    for poly, a, b, expected in cases:
        assert poly.segments_free(a, b) == expected, (a, b)
    p0 = np.array([c[1] for c in cases])
    p1 = np.array([c[2] for c in cases])
    np.testing.assert_array_equal(sq.segments_free(p0[:7], p1[:7]), [c[3] for c in cases[:7]])
    np.testing.assert_array_equal(l_shape.segments_free(p0[7:], p1[7:]), [c[3] for c in cases[7:]])
    assert Circle((0.0, 0.0), 1.0).segments_free((-2.0, 1.0), (2.0, 1.0))  # tangent
    assert not Circle((0.0, 0.0), 1.0).segments_free((-2.0, 0.999), (2.0, 0.999))
    assert Polygon(L_SHAPE).segments_free((0.5, 0.5), (0.5, 0.5)) == np.False_  # degenerate segment inside


@settings(max_examples=60, deadline=None)
@given(
    obstacle=st.sampled_from(
        [Circle((0.1, -0.2), 0.5), Rectangle((0.0, 0.1), (0.8, 0.3), 0.7), Polygon(L_SHAPE - 1.0)]
    ),
    ends=st.tuples(coord, coord, coord, coord),
    clearance=st.sampled_from([0.0, 0.05, 0.3]),
)
def test_segments_agree_with_dense_sampling(obstacle, ends, clearance):
    a, b = np.array(ends[:2]), np.array(ends[2:])
    n = 2001
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    sampled_min = obstacle.signed_distance(pts).min()
    spacing = float(np.hypot(*(b - a))) / (n - 1)
    exact = obstacle.segments_free(a, b, clearance)
    if sampled_min < clearance - 1e-12:
        assert not exact
    elif sampled_min - spacing / 2 > clearance + 1e-12:
        assert exact


# ------------------------------------------------------------------------------------------------
# Sampling
# ------------------------------------------------------------------------------------------------


def test_sample_free_is_free_and_reproducible():
    w = World.fig12().with_obstacles(Circle((-1.5, -1.0), 0.5), Polygon(L_SHAPE))
    pts = w.sample_free(2000, np.random.default_rng(7), clearance=OBJECT_RADIUS)
    assert pts.shape == (2000, 2)
    assert w.discs_free(pts, OBJECT_RADIUS).all()
    np.testing.assert_array_equal(pts, w.sample_free(2000, np.random.default_rng(7), clearance=OBJECT_RADIUS))
    assert not np.array_equal(pts, w.sample_free(2000, np.random.default_rng(8), clearance=OBJECT_RADIUS))
    # Roughly uniform: the quadrant counts of the open arena agree to a few sigma.
    open_pts = World().sample_free(4000, np.random.default_rng(3))
    counts = np.histogram2d(open_pts[:, 0], open_pts[:, 1], bins=2)[0].ravel()
    assert np.all(np.abs(counts - 1000) < 5 * math.sqrt(1000))
    assert w.sample_free(0, np.random.default_rng(0)).shape == (0, 2)


def test_sample_free_in_tiny_free_region():
    # Free space is a thin frame between a big box and the walls: acceptance ~ 5 %.
    w = World(2.0, 2.0).with_obstacles(Rectangle((0, 0), (1.95, 1.95)))
    pts = w.sample_free(500, np.random.default_rng(0))
    assert pts.shape == (500, 2) and w.points_free(pts).all()


def test_sample_free_raises_when_free_space_is_empty():
    covered = World().with_obstacles(Rectangle((0.0, 0.0), (6.0, 5.0)))
    with pytest.raises(GeometryError, match="essentially empty"):
        covered.sample_free(10, np.random.default_rng(0))
    with pytest.raises(GeometryError, match="leaves no free space"):
        World().sample_free(10, np.random.default_rng(0), clearance=2.2)


# ------------------------------------------------------------------------------------------------
# Bad input
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: Rectangle((0, 0), (-1, 1)), r"Rectangle\.size .*> 0"),
        (lambda: Rectangle((0, 0), (1, 0)), r"Rectangle\.size .*> 0"),
        (lambda: Rectangle((0, np.nan), (1, 1)), r"Rectangle\.center must be finite"),
        (lambda: Rectangle((0, 0, 0), (1, 1)), r"Rectangle\.center must have shape \(2,\), got shape \(3,\)"),
        (lambda: Rectangle((0, 0), (1, 1), np.inf), r"Rectangle\.angle \(rad\) must be a finite number"),
        (lambda: Rectangle((0, 0), (1, 1), "x"), r"Rectangle\.angle"),
        (lambda: Circle((0, 0), 0.0), r"Circle\.radius \(m\) must be a finite number > 0"),
        (lambda: Circle((0, 0), np.nan), r"Circle\.radius \(m\) must be a finite number > 0"),
        (lambda: Circle((0, 0), [1.0]), r"Circle\.radius"),
        (lambda: Circle(("a", 0), 1.0), r"Circle\.center must be a numeric array"),
        (lambda: Polygon([[0, 0], [1, 0]]), r"at least 3 vertices .*got 2"),
        (lambda: Polygon([[0, 0, 0], [1, 0, 0], [0, 1, 0]]), r"shape \(k, 2\).*got shape \(3, 3\)"),
        (lambda: Polygon([[0, 0], [1, 1], [2, 2]]), r"non-zero area"),
        (lambda: Polygon([[0, 0], [1, 0], [1, 1], [0, 0]]), r"repeat"),
        (lambda: Polygon([[0, 0], [2, 2], [2, 0], [0, 1]]), r"simple polygon \(edges 0 and 2 intersect\)"),
        (lambda: Polygon([[0, 0], [2, 0], [1, 0], [1, 1]]), r"simple polygon \(edges fold back"),
        (lambda: Polygon([[0, 0], [1, np.inf], [0, 1]]), r"Polygon\.vertices must be finite"),
        (lambda: World(width=0.0), r"World\.width \(m\) must be a finite number > 0"),
        (lambda: World(height=-1.0), r"World\.height \(m\) must be a finite number > 0"),
        (lambda: World(obstacles=[Circle((0, 0), 1), "box"]), r"obstacles\[1\] must be a Rectangle"),
        (lambda: World(obstacles=Circle((0, 0), 1)), r"sequence of obstacles"),
        (lambda: World(obstacles=5), r"sequence of Rectangle/Circle/Polygon"),
        (lambda: scenario("forest"), r"unknown scenario 'forest'; allowed names: open, obstacle"),
    ],
)
def test_bad_construction_raises(build, message):
    with pytest.raises(GeometryError, match=message):
        build()


W = World.fig12()


@pytest.mark.parametrize(
    ("query", "message"),
    [
        (
            lambda: W.points_free(np.zeros((3, 3))),
            r"points must have shape \(N, 2\) or \(2,\), got shape \(3, 3\)",
        ),
        (lambda: W.clearance(np.zeros(3)), r"got shape \(3,\)"),
        (lambda: W.clearance(np.zeros((2, 2, 2))), r"got shape \(2, 2, 2\)"),
        (lambda: W.clearance([[0.0, np.nan]]), r"points must be finite .*index \(0, 1\)"),
        (lambda: W.clearance([["a", 1]]), r"points must be a numeric array"),
        (lambda: W.points_free((0, 0), clearance=-0.1), r"clearance \(m\) must be a finite number >= 0"),
        (lambda: W.points_free((0, 0), clearance=np.nan), r"clearance \(m\) must be a finite number >= 0"),
        (lambda: W.discs_free((0, 0), -0.1), r"radius \(m\) must be a finite number >= 0"),
        (lambda: W.path_free(np.zeros((5, 2))), r"poses must have shape \(k, 3\).*got shape \(5, 2\)"),
        (lambda: W.path_free(np.zeros((2, 5, 3))), r"poses must have shape \(k, 3\)"),
        (lambda: W.path_free(np.zeros((0, 3))), r"at least one pose sample"),
        (lambda: W.path_free([[0.0, 0.0, np.nan]]), r"poses must be finite"),
        (lambda: W.paths_free(np.zeros((5, 3))), r"paths must have shape \(M, k, 3\).*got shape \(5, 3\)"),
        (lambda: W.segments_free(np.zeros((3, 2)), np.zeros((4, 2))), r"same shape.*\(3, 2\) and \(4, 2\)"),
        (lambda: W.segments_free((0, 0), np.zeros((1, 2))), r"same shape.*\(2,\) and \(1, 2\)"),
        (lambda: W.segments_free((0, 0), (np.inf, 0)), r"p1 must be finite"),
        (lambda: W.obstacles[0].signed_distance(np.zeros((2, 3))), r"got shape \(2, 3\)"),
        (lambda: W.obstacles[0].segments_free((0, 0), (1, 1), clearance=-1), r"clearance"),
        (lambda: W.sample_free(-1, np.random.default_rng(0)), r"n must be an integer >= 0"),
        (lambda: W.sample_free(2.5, np.random.default_rng(0)), r"n must be an integer >= 0"),
        (lambda: W.sample_free(3, 42), r"rng must be a numpy\.random\.Generator, got int"),
    ],
)
def test_bad_query_raises(query, message):
    with pytest.raises(GeometryError, match=message):
        query()


def test_geometry_error_is_value_error():
    with pytest.raises(ValueError):
        Circle((0, 0), -1.0)
