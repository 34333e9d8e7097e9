"""The pymunk scene: floor friction against the analytic values, path tracking, the chain, determinism."""

import numpy as np
import pymunk
import pytest

from tailkit import GeometryError, TailkitError, dubins
from tailkit.paths import RobotPath
from tailkit.shapes import OBJECT_SHAPES, object_outline
from tailkit.sim.scene import Scene, SimConfig
from tailkit.system import G, TailSystem
from tailkit.world import World

SYSTEM = TailSystem.paper()
WORLD = World.paper()


def _scene(**kw):
    return Scene(SYSTEM, WORLD, kw.pop("obj", (0.0, 0.0, 0.0)), kw.pop("robot", (-1.5, 1.5, 0.0)), **kw)


def test_sliding_object_stops_at_the_coulomb_distance():
    scene = _scene()
    scene.object.velocity = (1.0, 0.0)
    scene.settle(1.0)
    analytic = 1.0**2 / (2 * SYSTEM.mu_o * G)  # v^2 / (2 mu g)
    assert scene.object_pose[0] == pytest.approx(analytic, rel=0.05)
    assert np.hypot(*scene.object.velocity) < 1e-6


def test_spinning_object_stops_at_the_friction_torque():
    scene = _scene()
    scene.object.angular_velocity = 5.0
    scene.settle(1.0)
    inertia = SYSTEM.M_o * SYSTEM.r**2 / 2
    torque = 2 / 3 * SYSTEM.mu_o * SYSTEM.M_o * G * SYSTEM.r  # uniform pressure on a disc
    assert scene.object_pose[2] == pytest.approx(inertia * 5.0**2 / (2 * torque), rel=0.1)


def test_robot_tracks_its_path_and_the_chain_holds_together():
    start = np.array([-1.5, 0.5, 0.0])
    path = RobotPath.from_dubins(dubins.shortest_path(start, [0.5, -0.5, -1.0], SYSTEM.turning_radius))
    scene = _scene(robot=start, obj=(1.5, 1.5, 0.0))
    gaps = []
    scene.drive(path, 0.4, on_step=lambda s: gaps.append(s.tail_points))
    np.testing.assert_allclose(scene.robot_pose[:2], path.end[:2], atol=1e-6)
    assert np.cos(scene.robot_pose[2] - path.end[2]) == pytest.approx(1.0, abs=1e-9)
    assert scene.time == pytest.approx(path.length / 0.4, abs=scene.config.dt)
    link = SYSTEM.L / scene.config.n_links
    for pts in gaps[:: max(len(gaps) // 20, 1)]:
        # Joints are soft constraints: a link stretches by at most a millimetre or two while turning.
        np.testing.assert_allclose(np.linalg.norm(np.diff(pts, axis=0), axis=1), link, atol=0.0015)


def test_chain_trails_behind_a_straight_drive():
    start = np.array([-1.0, 0.0, 0.0])
    scene = _scene(robot=start, obj=(1.5, 1.5, 0.0))
    scene.drive(RobotPath.straight(start, 1.0), 0.4)
    pts = scene.tail_points
    # The chain lies straight behind the robot, along the path it drove.
    assert np.allclose(pts[:, 1], 0.0, atol=0.01)
    assert pts[-1, 0] == pytest.approx(pts[0, 0] - SYSTEM.L, abs=0.02)


def test_reverse_drive():
    start = np.array([0.0, -1.0, 0.0])
    scene = _scene(robot=start, obj=(1.5, 1.5, 0.0))
    scene.drive(RobotPath.straight(start, -0.3), 0.4)
    np.testing.assert_allclose(scene.robot_pose, [-0.3, -1.0, 0.0], atol=1e-6)


def test_same_inputs_same_run():
    def run():
        start = np.array([-0.5, 0.0, 0.0])
        scene = _scene(robot=start, obj=(0.0, 0.2, 0.0))
        scene.drive(RobotPath(start, [0, 1, 0], [0.4, 1.0, 0.5], [1.0, 0.3, 1.0]), 0.4)
        return scene.object_pose, scene.link_poses

    (a, la), (b, lb) = run(), run()
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(la, lb)


def test_walls_hold_the_object():
    scene = _scene(obj=(2.4, 0.0, 0.0))
    scene.object.velocity = (3.0, 0.0)
    scene.settle(1.0)
    assert WORLD.discs_free(scene.object_pose[:2], SYSTEM.r * 0.9)


def test_walls_stop_the_robot():
    # A path straight into the right-hand wall (x = 2.59 m): the car stops where its body touches it.
    scene = _scene(robot=(2.0, 1.0, 0.0))
    assert not scene.bumped
    scene.drive(RobotPath.straight((2.0, 1.0, 0.0), 1.5), 0.4)
    x = scene.robot_pose[0]
    assert scene.bumped and 2.59 - 0.125 - 0.01 < x <= 2.59 - 0.125
    # Driving away from the wall is free again, and a free path does not set the flag.
    scene.bumped = False
    scene.drive(RobotPath.straight((x, 1.0, np.pi), 0.5), 0.4)
    assert not scene.bumped and scene.robot_pose[0] == pytest.approx(x - 0.5, abs=1e-6)


@pytest.mark.parametrize("shape", OBJECT_SHAPES)
def test_object_shapes_have_the_cylinders_perimeter(shape):
    outline = object_outline(shape, SYSTEM.r)
    if outline is not None:
        perimeter = np.linalg.norm(np.roll(outline, -1, axis=0) - outline, axis=1).sum()
        assert perimeter == pytest.approx(2 * np.pi * SYSTEM.r)
    scene = _scene(config=SimConfig(object_shape=shape))
    scene.object.velocity = (0.5, 0.0)
    scene.settle(0.5)
    assert 0.0 < scene.object_pose[0] < 0.5


def test_bad_inputs():
    with pytest.raises(TailkitError, match="unknown object shape 'hexagon'"):
        SimConfig(object_shape="hexagon")
    with pytest.raises(TailkitError, match="dt must lie in"):
        SimConfig(dt=0.5)
    with pytest.raises(GeometryError, match="tail must be 21 finite joint positions"):
        _scene(tail=np.zeros((5, 2)))
    with pytest.raises(GeometryError, match="object_pose must be a finite pose"):
        _scene(obj=(0.0, np.nan, 0.0))
    with pytest.raises(TailkitError, match="speed must be > 0"):
        _scene().drive(RobotPath.straight((0, 0, 0), 0.1), 0.0)


def test_star_keeps_its_points():
    """pymunk polygons are convex hulls, so the star is built of convex pieces: its notches stay empty."""
    scene = _scene(config=SimConfig(object_shape="star"))
    outline = object_outline("star", SYSTEM.r)
    tip, notch = outline[0], outline[1]
    outer = np.linalg.norm(tip)
    between = outer * 0.95 * np.array([np.cos(np.pi / 5), np.sin(np.pi / 5)])  # at a notch's angle
    hit = [scene.space.point_query_nearest(tuple(p), 0.0, pymunk.ShapeFilter()) for p in (0.9 * tip, between)]
    assert hit[0] is not None and hit[0].shape.body is scene.object
    assert hit[1] is None or hit[1].shape.body is not scene.object
    assert np.linalg.norm(notch) < outer
