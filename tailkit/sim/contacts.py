"""What the tail does to the object during a primitive: contacts, impulses and what they set.

`contact_study` executes calibration runs (`tailkit.sim.calibration_runs.one_run`, the same random starts
and variability) and, every control step, reads pymunk's arbiters between the object and the chain's
links or the car's body. Per run it sums the chain's impulse on the object and its angular impulse about
the object's centre, both in the model frame (phi = 0, direction +1), and notes where the contacts were:
the bearing of each contact point on the object's surface and the speed of the touching link. Notebook 3
uses it to show what sets the strike's rotation and U1's sideways motion; with a `WrapVariant`'s robot
geometry it re-runs U1 with its wrap mirrored, moved, or left at another angle to phi. `free_whirl` drives the strike's
circle with nothing in the tail's way and records how the tail's end swings about the shape it whirls in:
the swing that sets the direction in which a struck object leaves.

An arbiter holds the impulse of the last physics substep of a control step; the study counts it for all
``substeps`` of the step, an estimate good to the change of the contact within one step (1/120 s).
Units: N s, N m s, m/s, rad.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import ArrayLike

from tailkit.angles import wrap_to_pi
from tailkit.command import Command
from tailkit.errors import TailkitError
from tailkit.motion_models import Primitive, to_model_frame
from tailkit.paths import RobotPath
from tailkit.primitives import PathGeometry, PrimitiveSet
from tailkit.robot_geometry import U0_WRAP_CENTRE
from tailkit.sim.calibration_runs import CalibrationSetup, default_setup, one_run
from tailkit.sim.robot import simulated_primitive_set
from tailkit.sim.scene import Scene
from tailkit.validation import FloatArray, integer_at_least, positive_number
from tailkit.world import World


@dataclass(frozen=True, eq=False)
class ContactRecord:
    """The contacts of one run.

    Attributes:
        command: what was commanded.
        object_delta: the object's pose change (3,), model frame.
        impulse: the chain's total impulse on the object (2,), model frame (N s).
        angular_impulse: the chain's angular impulse about the object's centre, times the direction (N m s):
            positive turns the object Appendix A's way.
        bearings: bearing (k,) of every contact point on the object's surface, seen from its centre, in the
            model frame (rad; 0 ahead along phi, +pi/2 on the direction's side).
        link_speeds: speed (k,) of the touching link at each contact point (m/s).
        first_link: index of the first link to touch the object (0 at the car), -1 if none did.
        body_touched: whether the car's body touched the object.
    """

    command: Command
    object_delta: FloatArray
    impulse: FloatArray
    angular_impulse: float
    bearings: FloatArray
    link_speeds: FloatArray
    first_link: int
    body_touched: bool

    @property
    def hit(self) -> bool:
        """Whether the chain touched the object at all."""
        return self.first_link >= 0


class _Recorder:
    """A scene listener summing the chain's contacts with the object every control step."""

    def __init__(self) -> None:
        self.impulse, self.angular = np.zeros(2), 0.0
        self.points: list[tuple[float, ...]] = []
        self.first_link, self.body_touched = -1, False

    def __call__(self, scene: Scene) -> None:
        obj = scene.object
        links = {id(b): i for i, b in enumerate(scene.links)}
        steps = scene.config.substeps
        centre = np.array(obj.position)

        def read(arb) -> None:
            a, b = arb.shapes
            sign = 1.0 if a.body is obj else -1.0  # total_impulse acts on the first shape's body
            other = b.body if a.body is obj else a.body
            if other is scene.robot:
                self.body_touched = True
                return
            i = links.get(id(other))
            if i is None:  # a wall or an obstacle
                return
            if self.first_link < 0:
                self.first_link = i
            j = sign * steps * np.array(arb.total_impulse)
            self.impulse += j
            for cp in arb.contact_point_set.points:
                p = np.array(cp.point_a if a.body is obj else cp.point_b) - centre
                self.angular += p[0] * j[1] - p[1] * j[0]
                self.points.append((*p, float(np.hypot(*other.velocity_at_world_point(tuple(p + centre))))))

        obj.each_arbiter(read)

    def record(self, command: Command, delta: FloatArray) -> ContactRecord:
        pts = np.array(self.points).reshape(-1, 3)
        # Contact points and impulse into the model frame (rotation by -phi, mirrored for direction -1).
        local = np.array([to_model_frame(np.r_[p[:2], 0.0], command.phi, command.direction)[:2] for p in pts])
        local = local.reshape(-1, 2)
        return ContactRecord(
            command,
            delta,
            to_model_frame(np.r_[self.impulse, 0.0], command.phi, command.direction)[:2],
            command.direction * self.angular,
            np.arctan2(local[:, 1], local[:, 0]),
            pts[:, 2],
            self.first_link,
            self.body_touched,
        )


def contact_study(
    primitive: Primitive | int | str,
    n_runs: int,
    seed: int = 0,
    setup: CalibrationSetup | None = None,
) -> list[ContactRecord]:
    """``n_runs`` calibration runs of ``primitive`` (run k from the k-th child of ``seed``, as `calibrate`
    records them) with their contacts; ``setup`` defaults to the calibration's (`default_setup`)."""
    p = Primitive.parse(primitive)
    integer_at_least(n_runs, "n_runs", 1)
    setup = setup or default_setup("cylinder")
    setup = replace(setup, drive_rules=replace(setup.drive_rules, record_every=1))  # every step, same physics
    children = np.random.SeedSequence([seed, int(p)]).spawn(n_runs)
    out = []
    for child in children:
        recorder = _Recorder()
        run = one_run(setup, p, np.random.default_rng(child), listener=recorder)
        out.append(recorder.record(run.command, run.object_delta))
    return out


@dataclass(frozen=True, eq=False)
class WrapVariant(PrimitiveSet):
    """A `PrimitiveSet` whose U0 and U1 wrap and drag differ from `tailkit.robot_geometry`'s, to measure
    what sets U1's sideways motion and rotation (`wrap_variant` builds one; `contact_study` runs it).

    Attributes (model frame: phi = 0, direction +1; lengths in m, angles in rad):
        wrap_centre: centre (2,) of the wrap circle relative to the object (`U0_WRAP_CENTRE` by default).
        drag_angle: the robot leaves the circle, and drags, heading phi + s * drag_angle: its exit (and the
            lead-in's tangent, one round) turned by drag_angle about the centre; positive turns the drag
            towards the circle's side of the object.
        wrap_sense: +1, the circle turns with the direction (the default geometry); -1, the whole wrap and
            drag mirrored across phi: the circle turns against the direction, the drag on the s side.
    """

    wrap_centre: tuple[float, float] = U0_WRAP_CENTRE
    drag_angle: float = 0.0
    wrap_sense: int = 1

    def __post_init__(self) -> None:
        super().__post_init__()
        try:
            centre = np.asarray(self.wrap_centre, dtype=float)
        except (TypeError, ValueError):  # not numbers: the check below says what is allowed
            centre = np.full(1, np.nan)
        if centre.shape != (2,) or not np.all(np.isfinite(centre)):
            raise TailkitError(f"wrap_centre must be a finite point (x, y) in m, got {self.wrap_centre!r}")
        object.__setattr__(self, "wrap_centre", (float(centre[0]), float(centre[1])))
        if not (np.isfinite(self.drag_angle) and abs(self.drag_angle) < np.pi / 2):
            raise TailkitError(f"drag_angle must be an angle in (-pi/2, pi/2) rad, got {self.drag_angle!r}")
        if self.wrap_sense not in (-1, 1):
            raise TailkitError(f"wrap_sense must be +1 or -1, got {self.wrap_sense!r}")

    def _geometry(
        self,
        p: Primitive,
        objects: ArrayLike,
        phi: ArrayLike,
        direction: ArrayLike,
        d: ArrayLike | None,
        objects_after: ArrayLike | None,
    ) -> PathGeometry:
        # The compiled kernels build every wrap from the grasp pose (the circle's exit, turning s) and s.
        g = super()._geometry(p, objects, phi, direction, d, objects_after)
        (cx, cy), a, rho = self.wrap_centre, self.drag_angle, self.system.turning_radius
        grasp = np.array([cx + rho * np.sin(a), cy - rho * np.cos(a), a])
        return g._replace(grasp=grasp, sign=self.wrap_sense * g.sign)


def wrap_variant(
    primitive_set: PrimitiveSet,
    wrap_centre: tuple[float, float] = U0_WRAP_CENTRE,
    drag_angle: float = 0.0,
    wrap_sense: int = 1,
) -> WrapVariant:
    """``primitive_set`` with U0's and U1's wrap and drag varied (`WrapVariant`); the defaults give its own
    paths."""
    kept = {f.name: getattr(primitive_set, f.name) for f in fields(PrimitiveSet)}
    return WrapVariant(**kept, wrap_centre=wrap_centre, drag_angle=drag_angle, wrap_sense=wrap_sense)


@dataclass(frozen=True, eq=False)
class WhirlRecord:
    """The tail whirled on the steering-lock circle with nothing in its way (`free_whirl`).

    Attributes:
        rounds: (n,) the car's progress round the circle (rounds), one sample a control step.
        tip_radius: (n,) distance of the tail's end from the circle's centre (m).
        lag: (n,) angle (rad) by which the tail's end trails the car about the circle's centre.
    """

    rounds: FloatArray
    tip_radius: FloatArray
    lag: FloatArray

    def lag_swing(self) -> FloatArray:
        """The lag's range (max - min, rad) within each whole round (k,): how far the tail swings."""
        k = np.floor(self.rounds).astype(int)
        return np.array([np.ptp(self.lag[k == i]) for i in range(int(self.rounds[-1]))])


def free_whirl(rounds: float = 6.0, speed: float | None = None) -> WhirlRecord:
    """Drive ``rounds`` of the steering-lock circle at ``speed`` (m/s; default the simulated car's strike
    speed) in the nominal scene, the tail straight behind the car at the start and the object far away."""
    positive_number(rounds, "rounds", "rounds", TailkitError)
    prims = simulated_primitive_set()
    speed = prims.strike_speed if speed is None else positive_number(speed, "speed", "m/s", TailkitError)
    rho = prims.system.turning_radius
    world = World.paper()
    corner = np.array(world.bounds[2:]) - 0.3  # the object, out of the tail's reach (the circle's is 1 m)
    start = np.array([0.0, -rho, 0.0])  # a left circle round the origin
    scene = Scene(prims.system, world, np.r_[corner, 0.0], start)
    samples: list[tuple[float, float, float]] = []

    def record(s: Scene) -> None:
        car, tip = s.robot_pose[:2], np.array(s.links[-1].position)
        a_car, a_tip = np.arctan2(car[1], car[0]), np.arctan2(tip[1], tip[0])
        samples.append((float(np.hypot(*tip)), a_car, a_tip))

    length = 2 * np.pi * rho * rounds
    scene.drive(RobotPath(start, np.ones(1), np.array([length]), np.array([rho])), speed, record)
    radius, a_car, a_tip = np.array(samples).T
    progress = np.unwrap(np.r_[-np.pi / 2, a_car])[1:] + np.pi / 2  # from the start, at -pi/2
    return WhirlRecord(progress / (2 * np.pi), radius, wrap_to_pi(a_car - a_tip))
