"""A top-down pymunk scene of the robot, its chain tail and the object (Kim & Shell, Sec. III and VI-A).

* The robot is a kinematic body: it follows its commanded path exactly at the commanded speed, as the
  paper assumes a robot "powerful enough to drag the tail along with the load of the object".
* The tail is a chain of ``n_links`` rigid segments joined by pivots, the first pinned to the robot's
  rear; robot and links share a collision group, so they do not collide with each other.
* The object is a dynamic body: the paper's cylinder, or a square, triangle or star of comparable
  perimeter (Sec. VI-D).
* Floor friction, top-down: every dynamic body is tied to the static body by a PivotJoint whose force is
  capped at mu m g and a GearJoint whose torque is capped at the body's friction torque tau, both with
  ``max_bias = 0`` so they only resist motion (the idiom of pymunk's ``examples/tank.py``). The object,
  when it slides and spins at once, shares its friction between the two, as a real contact patch does:
  its caps follow the ellipsoidal limit surface of Howe & Cutkosky ("Practical force-motion models for
  sliding manipulation", IJRR 1996), F = mu m g v / sqrt(v^2 + (c w)^2) and torque = tau c w /
  sqrt(v^2 + (c w)^2) with c = tau / (mu m g) = 2r/3, set every control step from its velocity (both
  whole at rest). With separate caps a struck object lost its spin at the full torque while it slid, and
  the strike barely turned it (README). A link's c is a quarter of its 3.5 cm, so its caps stay whole.
* Contact friction between chain and object is mu_ot (pymunk multiplies the two shapes' frictions, so
  links carry 1 and the object mu_ot).
* Variability (`tailkit.sim.variability`): floor friction per run and per floor patch, the car's speed
  and its path-tracking error, drawn from a seeded generator; `Variability.none()` gives the nominal
  physics.

The scene steps at a fixed ``dt`` split into ``substeps``; its only randomness is the `Variation` drawn
from the generator it is given, so the same inputs and seed give the same run. Units: m, kg, s, rad.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pymunk
from numpy.typing import ArrayLike, NDArray

from tailkit.angles import rotation_matrices, wrap_angle
from tailkit.errors import GeometryError, TailkitError
from tailkit.paths import RobotPath
from tailkit.shapes import check_shape, object_outline
from tailkit.sim.variability import Variability, Variation
from tailkit.system import G, TailSystem
from tailkit.validation import FloatArray, generator, integer_at_least, polygon_area, pose, positive_number
from tailkit.world import Circle, Polygon, Rectangle, World

#: Control steps between updates of the links' floor-friction caps (`Scene.step`).
LINK_CAPS_EVERY = 6


def _convex_pieces(outline: FloatArray) -> list[FloatArray]:
    """Convex parts of an outline for pymunk, whose polygons are convex hulls: the star is its inner
    pentagon plus five tip triangles; convex outlines are themselves."""
    if len(outline) != 10:
        return [outline]
    inner = outline[1::2]
    tips = [np.array([outline[i - 1], outline[i], outline[(i + 1) % 10]]) for i in range(0, 10, 2)]
    return [inner, *tips]


@dataclass(frozen=True)
class SimConfig:
    """Numerical and geometric settings of the scene.

    Attributes:
        n_links: chain links of the tail.
        dt: control and recording step (s).
        substeps: physics steps a control step.
        iterations: constraint solver iterations.
        link_radius: half thickness of a link (m).
        robot_size: robot body length and width (m).
        object_shape: one of OBJECT_SHAPES.
    """

    n_links: int = 20
    dt: float = 1 / 120
    substeps: int = 4
    iterations: int = 30
    link_radius: float = 0.006
    robot_size: tuple[float, float] = (0.25, 0.15)
    object_shape: str = "cylinder"

    def __post_init__(self) -> None:
        for name in ("n_links", "substeps", "iterations"):
            integer_at_least(getattr(self, name), name, 1)
        size = self.robot_size
        if isinstance(size, str) or not hasattr(size, "__len__") or len(size) != 2:
            raise TailkitError(f"robot_size must be (length, width) in m, two numbers > 0, got {size!r}")
        length, width = (positive_number(v, "robot_size (length, width)", "m", TailkitError) for v in size)
        object.__setattr__(self, "robot_size", (length, width))
        object.__setattr__(self, "link_radius", positive_number(self.link_radius, "link_radius", "m", TailkitError))
        if not (np.isfinite(self.dt) and 0 < self.dt <= 0.05):
            raise TailkitError(f"dt must lie in (0, 0.05] s, got {self.dt!r}")
        check_shape(self.object_shape)


def _robot_corners(robot: FloatArray, size: tuple[float, float]) -> FloatArray:
    """Corners (..., 4, 2) of the robot's body at poses ``robot`` (..., 3), counterclockwise."""
    half = 0.5 * np.array(size)
    local = half * np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]])
    rot = rotation_matrices(robot[..., 2])  # (..., 2, 2)
    return robot[..., None, :2] + np.einsum("kj,...ij->...ki", local, rot)


def _check_placement(system: TailSystem, world: World, cfg: SimConfig, obj: FloatArray, robot: FloatArray) -> None:
    """Refuse physically impossible starts: the object (its outline) or the robot's body outside the arena
    or in an obstacle, or the two overlapping (the object's disc of radius r against the robot's box)."""
    xmin, ymin, xmax, ymax = world.bounds
    outline = object_outline(cfg.object_shape, system.r)
    if outline is None:
        ring = obj[:2] + system.r * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])
        free = bool(world.discs_free(obj[:2], system.r))
    else:
        ring = obj[:2] + outline @ rotation_matrices(obj[2]).T
        free = bool(np.all(world.points_free(ring)) and np.all(world.segments_free(ring, np.roll(ring, -1, axis=0))))
    corners = _robot_corners(robot, cfg.robot_size)
    for name, pts in (("object", ring), ("robot", corners)):
        if np.any((pts[:, 0] < xmin) | (pts[:, 0] > xmax) | (pts[:, 1] < ymin) | (pts[:, 1] > ymax)):
            raise GeometryError(
                f"{name}_pose {(obj if name == 'object' else robot).round(4).tolist()} puts the {name} outside the "
                f"arena x in [{xmin}, {xmax}], y in [{ymin}, {ymax}] m"
            )
    if not free:
        raise GeometryError(f"object_pose {obj.round(4).tolist()} puts the object inside or on an obstacle")
    if not np.all(world.segments_free(corners, np.roll(corners, -1, axis=0))) or not world.points_free(robot[:2]):
        raise GeometryError(f"robot_pose {robot.round(4).tolist()} puts the robot's body on an obstacle")
    local = rotation_matrices(robot[2]).T @ (obj[:2] - robot[:2])  # the object in the robot's frame
    gap = np.hypot(*np.maximum(np.abs(local) - 0.5 * np.array(cfg.robot_size), 0.0))
    if gap < system.r:
        raise GeometryError(
            f"object_pose {obj.round(4).tolist()} and robot_pose {robot.round(4).tolist()} overlap: the object's "
            f"centre is {gap:.3f} m from the robot's body, less than its radius {system.r} m"
        )


def _floor_friction(space: pymunk.Space, body: pymunk.Body) -> tuple[pymunk.PivotJoint, pymunk.GearJoint]:
    """The joints that carry a body's floor friction; their caps are set every step (`Scene._floor_caps`)."""
    pivot = pymunk.PivotJoint(space.static_body, body, (0, 0), (0, 0))
    gear = pymunk.GearJoint(space.static_body, body, 0.0, 1.0)
    pivot.max_bias = gear.max_bias = 0.0
    space.add(pivot, gear)
    return pivot, gear


class Scene:
    """Robot, chain tail and object in the world's arena.

    Args:
        system: physical parameters (masses, frictions, tail length, object radius).
        world: arena and static obstacles (walls and obstacles are static shapes).
        object_pose: object pose (3,).
        robot_pose: robot pose (3,).
        tail: (n_links + 1, 2) joint positions of the chain from the robot's rear outwards; default a
            straight chain behind the robot.
        config: numerical settings.
        rng: generator of the scene's `Variation` (required when ``variability`` is not none).
        variability: the spreads drawn; default `Variability()` with an ``rng``, the nominal physics
            (`Variability.none()`) without one.
    """

    def __init__(
        self,
        system: TailSystem,
        world: World,
        object_pose: ArrayLike,
        robot_pose: ArrayLike,
        tail: ArrayLike | None = None,
        config: SimConfig | None = None,
        rng: np.random.Generator | None = None,
        variability: Variability | None = None,
    ) -> None:
        self.system, self.world, self.config = system, world, config or SimConfig()
        cfg = self.config
        obj, robot = pose(object_pose, "object_pose"), pose(robot_pose, "robot_pose")
        _check_placement(system, world, cfg, obj, robot)
        spread = variability or (Variability.none() if rng is None else Variability())
        if not isinstance(spread, Variability):
            raise TailkitError(f"variability must be a tailkit.sim.Variability, got {type(spread).__name__}")
        if rng is None and spread != Variability.none():
            raise TailkitError("a scene with variability needs rng, a numpy Generator (same seed, same run)")
        # Without variability the draw is all ones and no offsets, whatever the generator.
        self.variation = Variation(spread, world.bounds, np.random.default_rng(0) if rng is None else generator(rng))
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.iterations = cfg.iterations
        space.collision_slop = 1e-4  # the default 0.1 is 10 cm in metres
        self.space, self.time = space, 0.0
        self.bumped = False  # whether `drive` stopped the robot at a wall or an obstacle
        self._add_world(world)

        length, width = cfg.robot_size
        self.robot = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.robot.position, self.robot.angle = tuple(robot[:2]), float(robot[2])
        hull = pymunk.Poly.create_box(self.robot, (length, width))
        group = pymunk.ShapeFilter(group=1)
        hull.filter = group
        space.add(self.robot, hull)
        self._rear = (-0.5 * length, 0.0)

        joints = self._tail_points(robot, tail)
        m_link = system.M_t / cfg.n_links
        self.links: list[pymunk.Body] = []
        self._link_joints: list[tuple[pymunk.PivotJoint, pymunk.GearJoint]] = []
        self._link_caps: list[tuple[float, float]] = []  # nominal (force, torque) of each link, times its run factor
        previous = self.robot
        for a, b in zip(joints[:-1], joints[1:], strict=True):
            mid, half = 0.5 * (a + b), 0.5 * (b - a)
            body = pymunk.Body(m_link, pymunk.moment_for_segment(m_link, tuple(-half), tuple(half), cfg.link_radius))
            body.position = tuple(mid)
            seg = pymunk.Segment(body, tuple(-half), tuple(half), cfg.link_radius)
            seg.friction, seg.filter = 1.0, group
            space.add(body, seg)
            pin = pymunk.PivotJoint(previous, body, tuple(a))
            pin.collide_bodies = False
            space.add(pin)
            force = system.mu_t * m_link * G * self.variation.tail_friction
            self._link_joints.append(_floor_friction(space, body))
            self._link_caps.append((force, force * float(np.linalg.norm(b - a)) / 4))
            self.links.append(body)
            previous = body

        outline = object_outline(cfg.object_shape, system.r)
        pieces = [] if outline is None else _convex_pieces(outline)
        if outline is None:
            moment = pymunk.moment_for_circle(system.M_o, 0, system.r)
        else:
            areas = np.array([polygon_area(p) for p in pieces])
            masses = system.M_o * areas / areas.sum()
            moment = sum(pymunk.moment_for_poly(m, [tuple(q) for q in p]) for m, p in zip(masses, pieces, strict=True))
        self.object = pymunk.Body(system.M_o, moment)
        self.object.position, self.object.angle = tuple(obj[:2]), float(obj[2])
        shapes = (
            [pymunk.Circle(self.object, system.r)]
            if outline is None
            else [pymunk.Poly(self.object, [tuple(q) for q in p]) for p in pieces]
        )
        for shape in shapes:
            shape.friction = system.mu_ot
        space.add(self.object, *shapes)
        force = system.mu_o * system.M_o * G * self.variation.object_friction
        self._object_joints = _floor_friction(space, self.object)
        self._object_caps = (force, 2 / 3 * force * system.r)
        self._object_arm = 2 / 3 * system.r  # c = torque / force of the limit surface (m)
        self._steps = 0
        self._link_mu = [-1.0] * len(self.links)  # the patch factor each link's caps were last set for
        self._floor_caps()

    def _floor_caps(self, links: bool = True) -> None:
        """Set the floor-friction caps of the object, from its floor patch and its velocity, and (``links``)
        of the chain's links, from their floor patches (module docstring). Plain loops: for 21 bodies they
        are faster than numpy."""
        patch = self.variation.patch_index
        body, (pivot, gear) = self.object, self._object_joints
        (x, y), (vx, vy) = body.position, body.velocity
        mu = patch(x, y)
        v, w = math.hypot(vx, vy), self._object_arm * abs(body.angular_velocity)
        norm = math.hypot(v, w)
        force, torque = mu * self._object_caps[0], mu * self._object_caps[1]
        if norm > 1e-4:  # sliding or spinning; at rest (to 0.1 mm/s) static friction resists both wholly
            force, torque = force * v / norm, torque * w / norm
        pivot.max_force, gear.max_force = force, torque
        if links:
            for k, (link, (pivot, gear), (force, torque)) in enumerate(
                zip(self.links, self._link_joints, self._link_caps, strict=True)
            ):
                mu = patch(*link.position)
                if mu != self._link_mu[k]:  # a link changes patch rarely; setting a cap costs more than reading
                    self._link_mu[k] = mu
                    pivot.max_force, gear.max_force = mu * force, mu * torque

    def _add_world(self, world: World) -> None:
        xmin, ymin, xmax, ymax = world.bounds
        corners = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]
        static = self.space.static_body
        shapes: list[pymunk.Shape] = [pymunk.Segment(static, corners[i], corners[(i + 1) % 4], 0.01) for i in range(4)]
        for ob in world.obstacles:
            if isinstance(ob, Circle):
                shapes.append(pymunk.Circle(static, ob.radius, tuple(ob.center)))
            elif isinstance(ob, Rectangle):
                shapes.append(pymunk.Poly(static, [tuple(p) for p in ob.corners]))
            elif isinstance(ob, Polygon):
                # pymunk polygons are convex: a non-convex obstacle becomes its edges as thin segments.
                v = np.asarray(ob.vertices)
                shapes += [
                    pymunk.Segment(static, tuple(v[i]), tuple(v[(i + 1) % len(v)]), 0.005) for i in range(len(v))
                ]
        for s in shapes:
            s.friction = 0.5
        self.space.add(*shapes)

    def _tail_points(self, robot: FloatArray, tail: ArrayLike | None) -> FloatArray:
        n = self.config.n_links
        rear = robot[:2] + self._rear[0] * np.array([np.cos(robot[2]), np.sin(robot[2])])
        if tail is None:
            back = -np.array([np.cos(robot[2]), np.sin(robot[2])])
            return rear + np.outer(np.linspace(0, self.system.L, n + 1), back)
        pts = np.asarray(tail, dtype=float)
        if pts.shape != (n + 1, 2) or not np.all(np.isfinite(pts)):
            raise GeometryError(f"tail must be {n + 1} finite joint positions of shape ({n + 1}, 2), got {pts.shape}")
        lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if not np.allclose(lengths, self.system.L / n, rtol=0.02) or not np.allclose(pts[0], rear, atol=1e-3):
            raise GeometryError(
                f"tail joints must start at the robot's rear {rear.round(4).tolist()} and be L/n = "
                f"{self.system.L / n:.4f} m apart"
            )
        return pts

    # -- state ---------------------------------------------------------------------------------------
    @property
    def robot_pose(self) -> FloatArray:
        """Robot pose (3,)."""
        return np.array([*self.robot.position, wrap_angle(self.robot.angle)], dtype=float)

    @property
    def object_pose(self) -> FloatArray:
        """Object pose (3,); theta is the total rotation, not wrapped (rad)."""
        return np.array([*self.object.position, self.object.angle], dtype=float)

    @property
    def link_poses(self) -> FloatArray:
        """Centre poses (n_links, 3) of the chain links."""
        return np.array([[*b.position, b.angle] for b in self.links], dtype=float)

    @property
    def tail_points(self) -> FloatArray:
        """Joint positions (n_links + 1, 2) from the robot's rear to the free end."""
        pts = [np.array(self.robot.local_to_world(self._rear))]
        for b, s in zip(self.links, (next(iter(b.shapes)) for b in self.links), strict=True):
            pts.append(np.array(b.local_to_world(s.b)))
        return np.array(pts)

    # -- stepping ------------------------------------------------------------------------------------
    def step(self) -> None:
        """Advance one control step ``dt`` (``substeps`` physics steps)."""
        h = self.config.dt / self.config.substeps
        # The object's caps every step (its spin decides a strike); the links' every LINK_CAPS_EVERY steps,
        # in which the car at its strike speed (1.63 m/s) moves 8 cm, a third of a floor patch.
        self._steps += 1
        self._floor_caps(links=self._steps % LINK_CAPS_EVERY == 0)
        for _ in range(self.config.substeps):
            self.space.step(h)
        self.time += self.config.dt

    def drive(
        self,
        path: RobotPath,
        speed: float,
        on_step: Callable[[Scene], None] | None = None,
        until: Callable[[Scene], bool] | None = None,
    ) -> bool:
        """Drive the robot along ``path`` at ``speed`` (m/s), then stop; ``on_step(scene)`` after each step.

        The kinematic robot's velocity is set every step to reach the path's next pose, offset sideways by
        the variation's path-tracking error, at the commanded speed times the variation's speed factor
        (reverse segments are driven backwards). ``until(scene)``, checked after each step,
        stops the robot early when it returns True. Returns whether it did.

        A kinematic body would pass through walls, a car cannot: where the path's next pose would put the
        robot's body outside the arena or on an obstacle, the robot stops there, the rest of the path is
        dropped and ``bumped`` is set. A bumped robot is off the paths planned after that one, so it drives
        none of them (`drive` returns False at once) until the caller clears ``bumped``.
        """
        if not np.isfinite(speed) or speed <= 0:
            raise TailkitError(f"speed must be > 0 m/s, got {speed!r}")
        if self.bumped:
            return False
        dt = self.config.dt
        speed *= self.variation.speed
        steps = max(int(np.ceil(path.length / (speed * dt))), 1)
        s = np.linspace(0.0, path.length, steps + 1)[1:]
        targets = path.pose_at(s)
        side = self.variation.path_offsets(s)  # the car tracks its path to within its error, sideways
        targets[:, :2] += side[:, None] * np.column_stack([-np.sin(targets[:, 2]), np.cos(targets[:, 2])])
        free = self.bodies_free(targets)  # once for the whole path, not every control step
        stopped = False
        for target, ok in zip(targets, free, strict=True):
            if not ok:
                self.bumped = True
                break
            here = self.robot_pose
            self.robot.velocity = tuple((target[:2] - here[:2]) / dt)
            self.robot.angular_velocity = wrap_angle(target[2] - here[2]) / dt
            if self._tick(on_step, until):
                stopped = True
                break
        self.stop_robot()
        return stopped

    def bodies_free(self, robots: ArrayLike) -> NDArray[np.bool_]:
        """Whether the robot's body at each pose of ``robots`` (n, 3) lies inside the arena and off every
        obstacle: (n,) bool."""
        corners = _robot_corners(np.asarray(robots, dtype=float).reshape(-1, 3), self.config.robot_size)
        a, b = corners.reshape(-1, 2), np.roll(corners, -1, axis=1).reshape(-1, 2)
        free = self.world.points_free(a) & self.world.segments_free(a, b)
        return free.reshape(-1, 4).all(axis=1)  # type: ignore[return-value]

    def settle(
        self,
        seconds: float,
        on_step: Callable[[Scene], None] | None = None,
        until: Callable[[Scene], bool] | None = None,
    ) -> bool:
        """Let the scene run with the robot stopped for up to ``seconds`` (s); ``until`` as in `drive`."""
        return any(self._tick(on_step, until) for _ in range(max(int(round(seconds / self.config.dt)), 0)))

    def _tick(self, on_step: Callable[[Scene], None] | None, until: Callable[[Scene], bool] | None) -> bool:
        """One control step, then ``on_step``; returns whether ``until`` asks to stop."""
        self.step()
        if on_step is not None:
            on_step(self)
        return until is not None and bool(until(self))

    def stop_robot(self) -> None:
        """Stop the robot where it is."""
        self.robot.velocity, self.robot.angular_velocity = (0.0, 0.0), 0.0

    @property
    def object_speed(self) -> float:
        """Object speed (m/s)."""
        return float(np.hypot(*self.object.velocity))
