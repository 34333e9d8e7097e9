"""Robot paths and the primitives' robot motions <u-, u, u+> (Sec. IV-A, IV-D)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tailkit import GeometryError, TailkitError, dubins
from tailkit.angles import wrap_to_pi
from tailkit.command import Command
from tailkit.paths import RobotPath
from tailkit.primitives import ROBOT_RADIUS, Primitive, PrimitiveSet
from tailkit.robot_geometry import U0_TAKE_UP, U0_WRAP_CENTRE, u0_grasp, u0_robot_offset

P = PrimitiveSet.paper()
RHO = P.system.turning_radius


def _d(p):
    """U0 commands drag the largest distance; U1 and U2 take none."""
    return P.system.max_drag_distance if Primitive.parse(p) is Primitive.U0 else None


def _close_pose(a, b, atol=1e-9):
    a, b = np.asarray(a), np.asarray(b)
    assert np.allclose(a[..., :2], b[..., :2], atol=atol)
    assert np.allclose(wrap_to_pi(a[..., 2] - b[..., 2]), 0.0, atol=atol)


def test_straight_forward_and_reverse():
    fwd = RobotPath.straight([0, 0, np.pi / 2], 0.5)
    _close_pose(fwd.end, [0, 0.5, np.pi / 2])
    back = RobotPath.straight([0, 0, np.pi / 2], -0.5)
    _close_pose(back.end, [0, -0.5, np.pi / 2])
    assert back.length == pytest.approx(0.5)


def test_arc_and_sampling():
    arc = RobotPath.arc([1, 0, np.pi / 2], 1, np.pi, 1.0)  # half circle around the origin
    _close_pose(arc.end, [-1, 0, -np.pi / 2])
    assert arc.length == pytest.approx(np.pi)
    xy = arc.sample(0.01)
    np.testing.assert_allclose(np.hypot(xy[:, 0], xy[:, 1]), 1.0)
    steps = np.hypot(*np.diff(xy[:, :2], axis=0).T)
    assert steps.max() <= 0.01 + 1e-12
    _close_pose(xy[0], arc.start)
    _close_pose(xy[-1], arc.end)


def test_dubins_conversion_and_joining():
    d = dubins.shortest_path([0, 0, 0], [1, 1, np.pi], RHO)
    path = RobotPath.from_dubins(d)
    assert path.length == pytest.approx(d.length)
    _close_pose(path.end, d.goal)
    joined = path.then(RobotPath.straight(path.end, 0.3))
    assert joined.length == pytest.approx(d.length + 0.3)
    with pytest.raises(GeometryError, match="do not join"):
        path.then(RobotPath.straight([5, 5, 0], 0.3))


def test_path_bad_input():
    with pytest.raises(GeometryError, match="turns must be"):
        RobotPath([0, 0, 0], [2], [1.0], [1.0])
    with pytest.raises(GeometryError, match="radii"):
        RobotPath([0, 0, 0], [1], [1.0], [0.0])
    with pytest.raises(GeometryError, match="step must be"):
        RobotPath.straight([0, 0, 0], 1.0).sample(0.0)
    with pytest.raises(GeometryError, match=r"s must be distances in \[0, 1"):
        RobotPath.straight([0, 0, 0], 1.0).pose_at(1.5)


poses = st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-np.pi, np.pi))


@settings(max_examples=30, deadline=None)
@given(
    prim=st.sampled_from(list(Primitive)),
    obj=poses,
    robot=poses,
    phi=st.floats(-np.pi, np.pi),
    direction=st.sampled_from([1, -1]),
)
def test_motions_are_continuous_and_consistent(prim, obj, robot, phi, direction):
    m = P.motions(Command(prim, phi, direction, _d(prim)), obj, robot)
    parts = m.parts
    _close_pose(parts[0].start, robot, 1e-9)
    for a, b in zip(parts[:-1], parts[1:], strict=False):
        _close_pose(a.end, b.start, 1e-6)
    # The robot ends where the model puts it relative to the predicted object pose.
    model = P.model(prim)
    after = np.asarray(obj) + model.displacement_mean(phi, direction)
    _close_pose(m.robot_end, model.robot_poses(after, phi, None, direction)[0], 1e-6)
    # Times are lengths over the primitive's speed; the vectorized times agree.
    speed = 1.5 if prim is Primitive.U2 else 0.4
    assert m.time == pytest.approx(m.length / speed)
    vec = P.execution_times(prim, [obj, obj], [robot, robot], [phi, phi], [direction, direction])
    np.testing.assert_allclose(vec, m.time, rtol=1e-9)


@pytest.mark.parametrize("prim", list(Primitive))
def test_wall_clearance_bound_is_reached_by_every_path(prim):
    """The planner skips paths whose bound is below its robot's radius: the bound must never lie below the
    path's true least wall clearance, and it is attained (up to rounding) at a point of the path."""
    rng = np.random.default_rng(int(prim))
    n, hw, hh = 300, 2.59, 2.135
    obj = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-2.5, 2.5, n), rng.uniform(-4, 4, n)])
    robot = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-2.5, 2.5, n), rng.uniform(-4, 4, n)])
    phi, sign = rng.uniform(-4, 4, n), rng.choice([-1.0, 1.0], n)
    d = rng.uniform(0.05, P.system.max_drag_distance, n) if prim is Primitive.U0 else None
    bound = P.wall_clearance_bound(prim, obj, phi, sign, d, None, (hw, hh))
    batch, _ = P.path_batch(prim, obj, robot, phi, sign, d)
    s = batch.total_lengths[:, None] * np.linspace(0.0, 1.0, 4001)
    xy = batch.poses_at(s)[..., :2]
    # The sampled least clearance overestimates the path's by at most the spacing (1-Lipschitz).
    sampled = np.minimum(hw - np.abs(xy[..., 0]), hh - np.abs(xy[..., 1])).min(axis=1)
    inside = sampled > 0  # the formula above is the clearance inside the arena
    spacing = batch.total_lengths / 4000
    assert inside.sum() > n // 4
    assert np.all(bound[inside] >= sampled[inside] - spacing[inside] - 1e-9)
    assert np.mean(np.abs(bound - sampled)[inside] < 0.05) > 0.2  # often attained: not a loose guess
    # Without walls nothing is bounded.
    assert np.all(np.isinf(P.wall_clearance_bound(prim, obj, phi, sign, d)))


def test_u0_pulley_geometry():
    d = 0.2
    m = P.motions(Command("U0", 0.0, 1, d), [0, 0, 0], [-1, 0, 0])
    # u-: a straight lead-in (it lays the tail out straight), heading phi, then one
    # steering-lock circle round U0_WRAP_CENTRE (5 cm ahead, 14 cm left of the object), left where it was
    # entered: on the object's right, heading phi (u0_grasp).
    cx, cy = U0_WRAP_CENTRE
    _close_pose(m.move.start, [cx, cy - RHO, 0.0])
    _close_pose(m.move.start, u0_grasp(P.system))
    assert m.init.lengths[-2] == pytest.approx(P.lead_in) and m.init.turns[-2] == 0
    wrap = m.init.sample(0.01)[-int(2 * np.pi * RHO / 0.01) + 5 :, :2]
    np.testing.assert_allclose(np.hypot(wrap[:, 0] - cx, wrap[:, 1] - cy), RHO, atol=1e-6)
    assert m.init.lengths[-1] == pytest.approx(2 * np.pi * RHO) and m.init.turns[-1] == 1
    # The car's body (0.15 m wide, side on to the object on the circle) passes just clear of the object; the
    # planner's 0.12 m collision disc overlaps it (it is a bound for walls and obstacles).
    closest = np.hypot(*wrap.T).min()
    assert closest == pytest.approx(RHO - np.hypot(cx, cy), abs=1e-3)
    assert P.system.r + 0.075 < closest < P.system.r + ROBOT_RADIUS
    # The robot takes up the slack and drags 2d along phi (Eq. 8), then reverses d on an arc away.
    assert m.move.length == pytest.approx(U0_TAKE_UP + 2 * d)
    _close_pose(m.move.end, [cx + U0_TAKE_UP + 2 * d, cy - RHO, 0.0])
    assert m.term.length == pytest.approx(d)
    assert np.all(m.term.lengths < 0) and np.all(m.term.turns == -1)
    _close_pose(m.robot_end, u0_robot_offset(P.system, d)[0])
    assert np.all(m.term.sample(0.01)[:, 1] <= cy - RHO + 1e-9)  # the release swings it away from the object
    # Mirror: clockwise wraps the other way.
    mm = P.motions(Command("U0", 0.0, -1, d), [0, 0, 0], [-1, 0, 0])
    _close_pose(mm.move.start, [cx, RHO - cy, 0.0])


def test_u2_strike_circle_geometry():
    phi = np.pi / 2
    m = P.motions(Command("U2", phi, 1), [0, 0, 0], [-1, 0, 0])
    # The strike circle has the turning radius (steering lock) and turns against the direction: right for
    # +1; its centre lies rho + reach from the object.
    xy = m.move.sample(0.01)[:, :2]
    start = m.move.start
    c = start[:2] - RHO * np.array([-np.sin(start[2]), np.cos(start[2])])
    np.testing.assert_allclose(np.hypot(*(xy - c).T), RHO, atol=1e-9)
    assert np.hypot(*c) == pytest.approx(RHO + P.strike_reach)
    assert np.all(m.move.turns == -1)
    # The entry heading is phi turned by the strike bearing, and the strike lasts strike_turns rounds.
    assert start[2] == pytest.approx(phi + P.strike_bearing)
    assert m.move.length == pytest.approx(2 * np.pi * P.strike_turns * RHO)
    mirror = P.motions(Command("U2", phi, -1), [0, 0, 0], [-1, 0, 0])
    assert mirror.move.start[2] == pytest.approx(phi - P.strike_bearing) and np.all(mirror.move.turns == 1)


def test_u2_is_faster_per_metre_than_u1():
    # Fig. 4: object travel per unit time grows from U0 to U2.
    rate = {}
    for p in Primitive:
        t = P.motions(Command(p, 0.0, 1, _d(p)), [0, 0, 0], [-0.6, 0, 0]).time
        rate[p] = np.hypot(*P.model(p).mean[:2]) / t
    assert rate[Primitive.U0] < rate[Primitive.U1] < rate[Primitive.U2]


def test_primitives_bad_input():
    with pytest.raises(TailkitError, match="unknown primitive"):
        P.motions(Command("U7", 0.0), [0, 0, 0], [0, 0, 0])
    with pytest.raises(TailkitError, match="direction must be"):
        P.motions(Command("U1", 0.0, direction=2), [0, 0, 0], [0, 0, 0])
    with pytest.raises(TailkitError, match="object poses must be finite"):
        P.execution_times("U1", [[0, np.nan, 0]], [[0, 0, 0]], 0.0)
    with pytest.raises(TailkitError, match="drag_speed must be a finite number > 0"):
        PrimitiveSet(P.system, P.models, drag_speed=0.0)


def test_arc_angle_must_be_non_negative():
    with pytest.raises(GeometryError, match="angle must be a finite turn >= 0"):
        RobotPath.arc([0, 0, 0], 1, -1.0, 0.3)
