"""Tests of tailkit.dubins: exactness against OMPL and an independent textbook reference, edge cases, input
validation. Lengths in m, angles in rad."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tailkit.angles import wrap_to_pi
from tailkit.dubins import (
    WORDS,
    DubinsPath,
    all_paths,
    path_lengths,
    shortest_pair,
    shortest_path,
    shortest_segments,
)
from tailkit.errors import GeometryError

TWO_PI = 2.0 * math.pi
ARENA = (5.18, 4.27)  # m

coord = st.floats(-5.0, 5.0, allow_nan=False)
heading = st.floats(-4.0 * math.pi, 4.0 * math.pi, allow_nan=False)
radii = st.floats(0.05, 3.0)
poses = st.tuples(coord, coord, heading).map(np.array)

FAST = settings(max_examples=150, deadline=None)


def random_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    """n random poses in the arena, shape (n, 3)."""
    return np.column_stack(
        [rng.uniform(0, ARENA[0], n), rng.uniform(0, ARENA[1], n), rng.uniform(-math.pi, math.pi, n)]
    )


def tie_slack(radius: float, length: float) -> float:
    """Words within 1e-12 (radius + length) m count as tied (the first in WORDS wins): allowed excess, m."""
    return 1.01e-12 * (radius + length)


def pose_error(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """(position error in m, absolute heading error in rad) between poses of shape (3,)."""
    return float(np.hypot(a[0] - b[0], a[1] - b[1])), abs(float(wrap_to_pi(a[2] - b[2])))


# ----------------------------------------------------------------------------------------------------------
# Independent helpers: exact driving of a control word and the textbook (alpha, beta, d) formulas
# ----------------------------------------------------------------------------------------------------------


def drive(q0, word: str, angles, radius: float) -> np.ndarray:
    """Drive a word from q0; ``angles`` are normalized segment lengths (turning angles for arcs)."""
    x, y, th = map(float, q0)
    for c, a in zip(word, angles, strict=True):
        if c == "S":
            x, y = x + a * radius * math.cos(th), y + a * radius * math.sin(th)
        else:
            k = 1.0 if c == "L" else -1.0
            cx, cy = x - k * radius * math.sin(th), y + k * radius * math.cos(th)  # circle centre
            th = th + k * a
            x, y = cx + k * radius * math.sin(th), cy - k * radius * math.cos(th)
    return np.array([x, y, th])


def rk4_end(path: DubinsPath, steps_per_segment: int = 400) -> np.ndarray:
    """End pose of a path by RK4 integration of x' = cos th, y' = sin th, th' = kappa (brute force)."""
    state = np.array(path.start, dtype=float)
    for c, seg in zip(path.word, path.segments, strict=True):
        kappa = {"L": 1.0, "R": -1.0, "S": 0.0}[c] / path.radius
        h = seg / steps_per_segment

        def f(s, kappa=kappa):
            return np.array([math.cos(s[2]), math.sin(s[2]), kappa])

        for _ in range(steps_per_segment):
            k1 = f(state)
            k2 = f(state + 0.5 * h * k1)
            k3 = f(state + 0.5 * h * k2)
            k4 = f(state + h * k3)
            state = state + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return state


def textbook_lengths(q0, q1, radius: float) -> dict[str, float]:
    """Slow scalar reference: classical formulas in the frame of the start-goal line (alpha, beta, d).

    Written independently of the module (which works with turning-circle centres). Returns normalized
    word lengths, inf when infeasible.
    """

    def m(a):
        return a % TWO_PI

    dx, dy = (q1[0] - q0[0]) / radius, (q1[1] - q0[1]) / radius
    d = math.hypot(dx, dy)
    phi = math.atan2(dy, dx)
    a, b = m(q0[2] - phi), m(q1[2] - phi)
    sa, ca, sb, cb, cab = math.sin(a), math.cos(a), math.sin(b), math.cos(b), math.cos(a - b)
    out = {}
    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
    th = math.atan2(cb - ca, d + sa - sb)
    out["LSL"] = m(th - a) + math.sqrt(max(p2, 0.0)) + m(b - th)
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
    th = math.atan2(ca - cb, d - sa + sb)
    out["RSR"] = m(a - th) + math.sqrt(max(p2, 0.0)) + m(th - b)
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
    if p2 >= -1e-9:
        p = math.sqrt(max(p2, 0.0))
        th = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out["LSR"] = m(th - a) + p + m(th - b)
    p2 = d * d - 2 + 2 * cab - 2 * d * (sa + sb)
    if p2 >= -1e-9:
        p = math.sqrt(max(p2, 0.0))
        th = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out["RSL"] = m(a - th) + p + m(b - th)
    c = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
    if abs(c) <= 1 + 1e-9:
        p = m(TWO_PI - math.acos(max(-1.0, min(1.0, c))))
        t = m(a - math.atan2(ca - cb, d - sa + sb) + p / 2)
        out["RLR"] = t + p + m(a - b - t + p)
    c = (6 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8
    if abs(c) <= 1 + 1e-9:
        p = m(TWO_PI - math.acos(max(-1.0, min(1.0, c))))
        t = m(-a - math.atan2(ca - cb, d + sa - sb) + p / 2)
        out["LRL"] = t + p + m(b - a - t + p)
    return {w: out.get(w, math.inf) for w in WORDS}


# ----------------------------------------------------------------------------------------------------------
# OMPL oracle
# ----------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("radius", [0.3, 1.7])
def test_lengths_match_ompl(radius):
    ob = pytest.importorskip("ompl.base")
    rng = np.random.default_rng(11)
    n = 400
    q0, q1 = random_poses(rng, n), random_poses(rng, n)
    q1[: n // 2, :2] = q0[: n // 2, :2] + rng.normal(0.0, radius, (n // 2, 2))  # many close pairs
    space = ob.DubinsStateSpace(turningRadius=radius)
    s0, s1 = space.allocState(), space.allocState()
    ref = np.empty(n)
    for i in range(n):
        s0.setX(q0[i, 0]), s0.setY(q0[i, 1]), s0.setYaw(q0[i, 2])
        s1.setX(q1[i, 0]), s1.setY(q1[i, 1]), s1.setYaw(q1[i, 2])
        ref[i] = space.distance(s0, s1)
    lengths, words = path_lengths(q0, q1, radius, return_words=True)
    np.testing.assert_allclose(lengths, ref, rtol=0, atol=1e-9)
    assert set(np.unique(words)) >= {0, 1, 2, 3}  # the sample exercises the CSC words at least


def test_ccc_words_match_ompl():
    ob = pytest.importorskip("ompl.base")
    rng = np.random.default_rng(5)
    radius = 0.5
    q0 = random_poses(rng, 3000)
    q1 = q0.copy()
    q1[:, :2] += rng.normal(0.0, 0.4 * radius, (3000, 2))
    q1[:, 2] = q0[:, 2] + math.pi + rng.normal(0.0, 0.3, 3000)  # short hops that turn around favour CCC
    lengths, words = path_lengths(q0, q1, radius, return_words=True)
    ccc = np.flatnonzero(words >= 4)
    assert ccc.size >= 50
    space = ob.DubinsStateSpace(turningRadius=radius)
    s0, s1 = space.allocState(), space.allocState()
    for i in ccc[:200]:
        s0.setX(q0[i, 0]), s0.setY(q0[i, 1]), s0.setYaw(q0[i, 2])
        s1.setX(q1[i, 0]), s1.setY(q1[i, 1]), s1.setYaw(q1[i, 2])
        assert lengths[i] == pytest.approx(space.distance(s0, s1), abs=1e-9)


# ----------------------------------------------------------------------------------------------------------
# Independent of OMPL
# ----------------------------------------------------------------------------------------------------------


def test_matches_textbook_reference_and_every_word_reaches_goal():
    rng = np.random.default_rng(3)
    radius = 0.3
    q0, q1 = random_poses(rng, 300), random_poses(rng, 300)
    q1[:150, :2] = q0[:150, :2] + rng.normal(0, 0.5, (150, 2))
    for a, b in zip(q0, q1, strict=True):
        ref = textbook_lengths(a, b, radius)
        paths = all_paths(a, b, radius)
        best = shortest_path(a, b, radius)
        assert best.length == pytest.approx(min(ref.values()) * radius, abs=1e-9)
        assert best.length == pytest.approx(min(p.length for p in paths.values()), abs=0)
        for word, p in paths.items():
            assert p.length == pytest.approx(ref[word] * radius, abs=1e-9), word
            dpos, dth = pose_error(drive(a, word, p.segments / radius, radius), b)
            assert dpos < 1e-9 and dth < 1e-9, (word, dpos, dth)
        # Words the reference finds feasible by a margin are feasible here too.
        assert {w for w, v in ref.items() if v < math.inf} >= set(paths) | {"LSL", "RSR"}


def test_rk4_integration_reaches_goal():
    rng = np.random.default_rng(8)
    for a, b in zip(random_poses(rng, 12), random_poses(rng, 12), strict=True):
        for p in all_paths(a, b, 0.4).values():
            dpos, dth = pose_error(rk4_end(p), b)
            assert dpos < 1e-7 and dth < 1e-9, (p.word, dpos, dth)


@FAST
@given(q0=poses, q1=poses, radius=radii)
def test_shortest_path_properties(q0, q1, radius):
    path = shortest_path(q0, q1, radius)
    assert path.word in WORDS
    assert path.segments.shape == (3,) and np.all(path.segments >= 0)
    # It reaches the goal (closed-form evaluation) ...
    dpos, dth = pose_error(path.pose_at(path.length)[0], q1)
    assert dpos <= 1e-9 * max(1.0, radius) and dth <= 1e-9
    # ... and independently (exact composition of the arcs and straight).
    dpos, dth = pose_error(drive(q0, path.word, path.segments / radius, radius), q1)
    assert dpos <= 1e-9 * max(1.0, radius) and dth <= 1e-9
    # Shortest of the feasible words; bounds: Euclidean distance <= length <= d + 2r + 4*pi*r (an LSL path).
    shortest_word = min(p.length for p in all_paths(q0, q1, radius).values())
    assert shortest_word <= path.length <= shortest_word + tie_slack(radius, path.length)
    dist = math.hypot(q1[0] - q0[0], q1[1] - q0[1])
    assert dist - 1e-9 * max(1.0, radius) <= path.length <= dist + (2 + 4 * math.pi) * radius + 1e-9
    # path_lengths agrees with shortest_path.
    lengths, words = path_lengths(q0, q1, radius, return_words=True)
    assert lengths.shape == (1,) and words.shape == (1,)
    assert lengths[0] == pytest.approx(path.length, rel=1e-12, abs=1e-15) and WORDS[words[0]] == path.word


@FAST
@given(q0=poses, q1=poses, radius=radii, step=st.floats(0.01, 1.0))
def test_sample_spacing_curvature_and_endpoints(q0, q1, radius, step):
    path = shortest_path(q0, q1, radius)
    pts = path.sample(step)
    k = pts.shape[0]
    assert pts.ndim == 2 and pts.shape[1] == 3 and k >= 2
    last_gap = path.length - step * (k - 2)  # rows at 0, step, ..., (k-2)*step, then the path length
    assert -1e-12 <= last_gap <= step * (1 + 1e-9)
    assert k == 2 or last_gap > 1e-9 * step * (1 - 1e-6)
    np.testing.assert_array_equal(pts[0], path.start)
    np.testing.assert_array_equal(pts[-1], path.goal)
    assert np.all((pts[:, 2] >= -math.pi) & (pts[:, 2] < math.pi))
    # The goal is the genuine end of the curve, not just pasted on.
    dpos, dth = pose_error(path.pose_at(path.length)[0], q1)
    assert dpos <= 1e-9 * max(1.0, radius) and dth <= 1e-9
    # Arc lengths between rows: step, ..., step, then the remainder.
    ds = np.full(k - 1, step)
    ds[-1] = last_gap
    assert np.all(ds <= step * (1 + 1e-9))
    chord = np.hypot(*np.diff(pts[:, :2], axis=0).T)
    dth = np.abs(wrap_to_pi(np.diff(pts[:, 2])))
    tol = 1e-9 * max(1.0, radius)
    assert np.all(chord <= ds + tol)  # spacing <= step
    # Curvature <= 1/radius: heading turns at most ds/radius, and a chord of a curve of length ds with
    # curvature <= 1/r is at least the chord of the tightest arc, 2 r sin(ds / 2r) (for ds <= pi r).
    assert np.all(dth <= np.minimum(ds / radius, math.pi) + 1e-9)
    short = ds <= math.pi * radius
    assert np.all(chord[short] >= 2 * radius * np.sin(ds[short] / (2 * radius)) - tol)
    # The direction of each chord stays within ds/r of the heading at its start (plus what the position
    # tolerance subtends: the last row is the goal itself, which the path reaches within 1e-10 r).
    moving = chord > 1e-6 * radius
    chord_dir = np.arctan2(*np.diff(pts[:, 1::-1], axis=0).T)
    dev = np.abs(wrap_to_pi(chord_dir - pts[:-1, 2]))
    assert np.all(dev[moving] <= ds[moving] / radius + 1e-9 + 2 * tol / chord[moving])


def test_pose_at_vectorized_and_matches_sample():
    path = shortest_path([0.0, 0.0, 0.0], [1.0, 2.0, 2.5], 0.5)
    s = np.linspace(0.0, path.length, 57)
    pts = path.pose_at(s)
    assert pts.shape == (57, 3)
    assert path.pose_at(0.0).shape == (1, 3)
    np.testing.assert_allclose(path.pose_at(s[7]), pts[7:8], atol=1e-15)
    np.testing.assert_allclose(pts[0], path.start, atol=1e-15)
    # Segment boundaries are where the composition of the word says they are.
    cum = np.cumsum(path.segments)
    for i in range(2):
        expect = drive(path.start, path.word[: i + 1], path.segments[: i + 1] / 0.5, 0.5)
        dpos, dth = pose_error(path.pose_at(cum[i])[0], expect)
        assert dpos < 1e-12 and dth < 1e-12
    with pytest.raises(GeometryError, match="path length"):
        path.pose_at(path.length + 1e-3)
    with pytest.raises(GeometryError, match="path length"):
        path.pose_at([-0.1])


def test_compiled_pair_is_bitwise_the_vectorized_shortest_path():
    """The compiled callers' `shortest_pair` (PrimitiveSet.path_batch) gives shortest_segments' very bits."""
    rng = np.random.default_rng(4)
    q0, q1 = random_poses(rng, 400), random_poses(rng, 400)
    q1[:50] = q0[:50]  # coincident
    q1[50:100, :2] = q0[50:100, :2] + 1e-12  # nearly coincident: ties and the tolerance rules
    q1[100:150] = q0[100:150] + [0.5, 0.0, 2 * np.pi]  # headings off by a full turn
    words, segments = shortest_segments(q0, q1, 0.3)
    pairs = np.array([shortest_pair(*a, *b, 0.3) for a, b in zip(q0, q1, strict=True)])
    np.testing.assert_array_equal(pairs[:, 0], words)
    np.testing.assert_array_equal(pairs[:, 1:], segments)


def test_path_lengths_vectorized_and_broadcast():
    rng = np.random.default_rng(1)
    radius = 0.3
    q0, q1 = random_poses(rng, 500), random_poses(rng, 500)
    lengths, words = path_lengths(q0, q1, radius, return_words=True)
    assert lengths.shape == (500,) and words.shape == (500,) and np.issubdtype(words.dtype, np.integer)
    for i in range(0, 500, 25):
        p = shortest_path(q0[i], q1[i], radius)
        assert lengths[i] == pytest.approx(p.length, abs=1e-12) and WORDS[words[i]] == p.word
    # A single (3,) pose broadcasts against (N, 3), on either side.
    np.testing.assert_allclose(path_lengths(q0[0], q1, radius), path_lengths(np.repeat(q0[:1], 500, 0), q1, radius))
    np.testing.assert_allclose(path_lengths(q0, q1[3], radius), path_lengths(q0, np.repeat(q1[3:4], 500, 0), radius))
    assert path_lengths(np.empty((0, 3)), np.empty((0, 3)), radius).shape == (0,)
    # shortest_segments: same words, segments (m) of the per-pair shortest path.
    seg_words, segments = shortest_segments(q0, q1, radius)
    assert seg_words.shape == (500,) and segments.shape == (500, 3)
    np.testing.assert_array_equal(seg_words, words)
    np.testing.assert_allclose(segments.sum(axis=1), lengths, rtol=1e-14, atol=1e-15)
    for i in range(0, 500, 50):
        np.testing.assert_allclose(segments[i], shortest_path(q0[i], q1[i], radius).segments, atol=1e-15)
    # Chunk boundaries (blocks of 2**15 pairs) change nothing.
    big0, big1 = random_poses(rng, 70_000), random_poses(rng, 70_000)
    big = path_lengths(big0, big1, radius)
    np.testing.assert_array_equal(big[32760:32780], path_lengths(big0[32760:32780], big1[32760:32780], radius))


# ----------------------------------------------------------------------------------------------------------
# Edge cases where textbook implementations go wrong
# ----------------------------------------------------------------------------------------------------------


@FAST
@given(q0=poses, radius=radii, phi=st.floats(1e-6, TWO_PI - 1e-6), turn=st.sampled_from([1.0, -1.0]))
def test_goal_on_turning_circle_is_pure_arc(q0, radius, phi, turn):
    goal = drive(q0, "L" if turn > 0 else "R", [phi], radius)
    path = shortest_path(q0, goal, radius)
    assert path.length == pytest.approx(phi * radius, rel=1e-9, abs=1e-9 * radius)  # no extra 2*pi*r loop
    # path_lengths agrees, also with the heading expressed as turned (not wrapped) and shifted by 2*pi.
    assert path_lengths(q0, goal + [0, 0, TWO_PI], radius)[0] == pytest.approx(path.length, abs=1e-9 * radius)


@FAST
@given(q0=poses, dist=st.floats(1e-6, 20.0), radius=radii)
def test_straight_ahead_is_straight_line(q0, dist, radius):
    goal = q0 + [dist * math.cos(q0[2]), dist * math.sin(q0[2]), 0.0]
    path = shortest_path(q0, goal, radius)
    assert path.length == pytest.approx(dist, rel=1e-9, abs=1e-11 * radius)  # ties within 1e-12 (r + L)
    # Rounding of ``goal`` leaves a lateral offset of ~1e-16 m, so an S-curve (LSR/RSL with two tiny arcs)
    # can be as short as LSL; whatever the word, it must not turn.
    assert path.word in ("LSL", "RSR", "LSR", "RSL")
    assert path.segments[0] + path.segments[2] <= dist + 1e-9 * radius
    assert np.abs(wrap_to_pi(path.sample(max(dist, 1e-3) / 7)[:, 2] - q0[2])).max() <= 1e-6 + dist / radius


@FAST
@given(x=coord, y=coord, dist=st.floats(1e-9, 20.0), radius=radii, backwards=st.booleans())
def test_exact_straight_line_is_lsl_with_zero_arcs(x, y, dist, radius, backwards):
    heading, goal_x = (-math.pi, x - dist) if backwards else (0.0, x + dist)
    path = shortest_path([x, y, heading], [goal_x, y, heading], radius)
    assert path.word == "LSL"
    assert path.segments[0] == 0.0 and path.segments[2] == 0.0
    assert path.length == pytest.approx(abs(goal_x - x), rel=1e-12)


@FAST
@given(q0=poses, radius=radii, noise=st.floats(0.0, 1e-13))
def test_coincident_poses(q0, radius, noise):
    path = shortest_path(q0, q0 + noise, radius)
    assert path.length == 0.0 and path.word == "LSL"
    np.testing.assert_array_equal(path.segments, 0.0)
    assert path_lengths(q0, q0 + [0, 0, -TWO_PI], radius)[0] == 0.0  # same heading, other number
    pts = path.sample(0.1)
    assert pts.shape == (2, 3)


@FAST
@given(q0=poses, x=coord, y=coord, radius=radii)
def test_heading_plus_minus_pi_identical(q0, x, y, radius):
    a = shortest_path(q0, [x, y, math.pi], radius)
    b = shortest_path(q0, [x, y, -math.pi], radius)
    assert a.word == b.word and a.length == b.length
    np.testing.assert_array_equal(a.segments, b.segments)
    c = shortest_path([x, y, math.pi], q0, radius)
    d = shortest_path([x, y, -math.pi], q0, radius)
    assert c.length == d.length and c.word == d.word


@FAST
@given(q0=poses, x=coord, y=coord, radius=radii, eps=st.floats(1e-15, 1e-3))
def test_heading_two_pi_minus_eps_same_as_minus_eps(q0, x, y, radius, eps):
    a = shortest_path(q0, [x, y, TWO_PI - eps], radius)
    b = shortest_path(q0, [x, y, -eps], radius)
    assert a.length == pytest.approx(b.length, rel=1e-9, abs=1e-9)
    c = path_lengths([x, y, TWO_PI - eps], q0, radius)[0]
    d = path_lengths([x, y, -eps], q0, radius)[0]
    assert c == pytest.approx(d, rel=1e-9, abs=1e-9)


@settings(max_examples=300, deadline=None)
@given(
    q0=poses,
    radius=radii,
    word=st.sampled_from(WORDS),
    t=st.one_of(st.just(0.0), st.floats(0.0, TWO_PI - 1e-6)),
    q=st.one_of(st.just(0.0), st.floats(0.0, TWO_PI - 1e-6)),
    straight=st.one_of(st.just(0.0), st.floats(0.0, 10.0)),
    middle=st.one_of(st.just(math.pi), st.floats(math.pi, TWO_PI - 1e-6)),
)
def test_each_word_recovers_its_own_path(q0, radius, word, t, q, straight, middle):
    """Drive a word, then ask for that word between the end points: same segments (unique decomposition).

    Covers the tangent cases: LSR/RSL with a zero straight (touching circles, sqrt argument ~0) and
    RLR/LRL with a middle arc of exactly pi (circles 4r apart, acos argument ~1), and arcs of 0 (which
    must not come back as full loops).
    """
    if word in ("LSL", "RSR"):
        assume(straight > 1e-3)  # with concentric circles the split between the two arcs is arbitrary
    p = middle if word in ("RLR", "LRL") else straight
    goal = drive(q0, word, [t, p, q], radius)
    paths = all_paths(q0, goal, radius)
    assert word in paths, f"{word} declared infeasible"
    got = paths[word]
    dpos, dth = pose_error(drive(q0, word, got.segments / radius, radius), goal)
    assert dpos <= 1e-9 * max(1.0, radius) and dth <= 1e-9
    expected = (t + p + q) * radius
    ccc = word in ("RLR", "LRL")
    degenerate = (word in ("LSR", "RSL") and p == 0.0) or (ccc and (p == math.pi or p > TWO_PI - 1e-3))
    if degenerate:
        # Tangent circles (zero straight, middle arc pi) or nearly concentric outer circles (middle arc ~2*pi):
        # the word's family is degenerate there, and a zero first or last arc can reach the goal within
        # 1e-10 r although the driven arc was up to 2*pi - 1e-6. Never longer, though.
        assert got.length <= expected + 1e-8 * radius
    else:
        assert got.length == pytest.approx(expected, rel=1e-8, abs=1e-8 * radius)
    assert shortest_path(q0, goal, radius).length <= got.length + tie_slack(radius, got.length)


def test_tangent_inner_words_exactly():
    # L quarter turn, no straight, R quarter turn: the two circles touch (D == 2 up to rounding).
    for radius in (0.3, 1.0, 7.0):
        for th0 in (0.0, 0.1, math.pi / 3, -math.pi, 2.0):
            for word in ("LSR", "RSL"):
                goal = drive([0.2, -0.1, th0], word, [math.pi / 2, 0.0, math.pi / 2], radius)
                paths = all_paths([0.2, -0.1, th0], goal, radius)
                assert word in paths
                assert paths[word].length == pytest.approx(math.pi * radius, rel=1e-9)
                assert paths[word].segments[1] == pytest.approx(0.0, abs=1e-6 * radius)


def test_long_middle_arc_of_ccc():
    # A short hop that turns around: RLR or LRL with a middle arc longer than pi is the shortest path.
    radius = 1.0
    path = shortest_path([0, 0, 0], [0.5, 0.0, math.pi], radius)
    assert path.word in ("RLR", "LRL")
    assert path.segments[1] / radius > math.pi
    dpos, dth = pose_error(drive([0, 0, 0], path.word, path.segments / radius, radius), [0.5, 0.0, math.pi])
    assert dpos < 1e-12 and dth < 1e-12


def test_regressions_found_by_hypothesis():
    # Subnormal heading: mod_2pi(-5e-324) is -5e-324 (x / 2*pi underflows); segments must stay >= 0.
    path = shortest_path([0.0, 0.0, 5e-324], [1.0, 5e-324, 5e-324], 1.0)
    assert path.length == pytest.approx(1.0, rel=1e-12) and np.all(path.segments >= 0.0)
    # Nearly concentric outer circles (middle arc 2*pi - 1e-6): gamma is mostly rounding, no loop for t = 0.
    q0 = np.array([0.0, 0.0, 0.0])
    goal = drive(q0, "RLR", [0.0, TWO_PI - 1e-6, 1.5], 1.875)
    assert all_paths(q0, goal, 1.875)["RLR"].length == pytest.approx((TWO_PI - 1e-6 + 1.5) * 1.875, rel=1e-9)
    # The tolerance is not a licence to skip real loops: a 1e-9 m sidestep (2e-8 radii) needs ~2*pi*r.
    path = shortest_path([0.0, 0.0, 0.0], [0.0, 1e-9, 0.0], 0.05)
    assert path.length > 6.0 * 0.05
    # Short hop straight ahead from y = 1 (rounding leaves a lateral offset): no spurious digits lost.
    q0 = np.array([0.0, 1.0, 1.0])
    goal = q0 + [1e-5 * math.cos(1.0), 1e-5 * math.sin(1.0), 0.0]
    assert shortest_path(q0, goal, 0.25).length == pytest.approx(1e-5, rel=1e-9)


def test_scaling_property_random():
    rng = np.random.default_rng(21)
    q0, q1 = random_poses(rng, 2000), random_poses(rng, 2000)
    base = path_lengths(q0, q1, 0.3)
    for k in (0.1, 0.37, 2.0, 13.0):
        s = np.array([k, k, 1.0])
        np.testing.assert_allclose(path_lengths(q0 * s, q1 * s, 0.3 * k), k * base, rtol=1e-9)


@FAST
@given(q0=poses, q1=poses, radius=radii, e=st.integers(-3, 4))
def test_scaling_property_exact(q0, q1, radius, e):
    k = 2.0**e  # exact in floating point, so the normalized problem is bit-identical
    s = np.array([k, k, 1.0])
    a = shortest_path(q0, q1, radius)
    b = shortest_path(q0 * s, q1 * s, radius * k)
    assert b.word == a.word and b.length == pytest.approx(k * a.length, rel=1e-12)


# ----------------------------------------------------------------------------------------------------------
# Bad input
# ----------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("radius", [0.0, -1.0, math.nan, math.inf, "abc", None])
def test_bad_radius(radius):
    with pytest.raises(GeometryError, match="radius must be a finite number > 0"):
        shortest_path([0, 0, 0], [1, 0, 0], radius)
    with pytest.raises(GeometryError, match="radius"):
        path_lengths(np.zeros((2, 3)), np.ones((2, 3)), radius)


def test_bad_shapes_and_values():
    with pytest.raises(GeometryError, match=r"q0 must have shape \(3,\).*got shape \(2,\)"):
        shortest_path([0, 0], [1, 0, 0], 1.0)
    with pytest.raises(GeometryError, match=r"q1 must have shape \(3,\).*got shape \(1, 3\)"):
        shortest_path([0, 0, 0], [[1, 0, 0]], 1.0)
    with pytest.raises(GeometryError, match=r"Q0 must have shape \(N, 3\) or \(3,\).*got shape \(4, 2\)"):
        path_lengths(np.zeros((4, 2)), np.zeros((4, 3)), 1.0)
    with pytest.raises(GeometryError, match=r"Q1 must have shape \(N, 3\).*got shape \(2, 3, 1\)"):
        path_lengths(np.zeros((2, 3)), np.zeros((2, 3, 1)), 1.0)
    with pytest.raises(GeometryError, match=r"same number of poses.*\(4, 3\) and \(5, 3\)"):
        path_lengths(np.zeros((4, 3)), np.zeros((5, 3)), 1.0)
    with pytest.raises(GeometryError, match="q1 contains NaN or inf"):
        shortest_path([0, 0, 0], [1, math.nan, 0], 1.0)
    bad = np.zeros((6, 3))
    bad[4, 2] = math.inf
    with pytest.raises(GeometryError, match="Q1 contains NaN or inf in 1 row.*first bad row 4"):
        path_lengths(np.ones((6, 3)), bad, 1.0)
    with pytest.raises(GeometryError, match="must be numeric"):
        shortest_path(["a", 0, 0], [1, 0, 0], 1.0)


@pytest.mark.parametrize("step", [0.0, -0.1, math.nan, math.inf])
def test_bad_step(step):
    path = shortest_path([0, 0, 0], [1, 1, 1], 0.3)
    with pytest.raises(GeometryError, match="step must be a finite number > 0"):
        path.sample(step)


def test_path_is_frozen_and_validated():
    path = shortest_path([0, 0, 0], [1, 1, 1], 0.3)
    with pytest.raises(AttributeError):
        path.word = "RSR"
    with pytest.raises(ValueError):
        path.segments[0] = 1.0  # read-only array
    with pytest.raises(GeometryError, match="word must be one of"):
        DubinsPath(start=[0, 0, 0], goal=[1, 0, 0], radius=1.0, word="SSS", segments=[0, 1, 0])
    with pytest.raises(GeometryError, match="segments must be finite and >= 0"):
        DubinsPath(start=[0, 0, 0], goal=[1, 0, 0], radius=1.0, word="LSL", segments=[0, -1, 0])
