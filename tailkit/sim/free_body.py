"""The free-body experiment of Fig. 3 in the physics: a tail laid round the object, dragged straight.

The analysis of `tailkit.pulley` assumes the tail already wraps the object's rear, its right side lying on
the floor ahead of the object and its left side leading to the robot. This module lays the simulated
chain exactly so (a U: left strand, half circle round the object, right strand), drags it straight along
phi and records what the pulley model predicts:

* phase 1: the object moves half the robot's travel (`PulleyRun.ratio`);
* the transition: the right side starts to slip once it is shorter than about L_min
  (`PulleyRun.slip_onset`); `slip_sweep` compares that with the analysis over L, M_o, mu_ot and r.

The right side is measured from the physics' own contacts: it starts at the outermost point where a link
touches the object (pymunk's contact points), not from the joints within a distance of the surface: the
free strand leaves the object tangentially, so a 1.5 cm threshold would count up to
sqrt(2 (r + link radius) 1.5 cm) ~ 5 cm of it as wrapped and put the slip point at 0.70 of the capstan
L_min; the measured tensions at the chain joints show the floor holding the right side to
mu_t M_t g L_R / L, as the analysis says. With contacts the sweep agrees within 15 % (0.193 against
0.201 m for the paper).

The same experiment runs with the other object shapes (Sec. VI-D): the chain is laid round the rear of
the object's convex hull (a star's over its points), so the wrap angle is pi for every shape, and the
analysis (tension split, L_min) does not depend on the outline. `PulleyRun.turn_rate` measures the
object's rotation against Eq. 8's 2d/r.

Units: m, s, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymunk

from tailkit.errors import TailkitError
from tailkit.paths import RobotPath
from tailkit.pulley import l_min
from tailkit.shapes import object_outline
from tailkit.sim.scene import Scene, SimConfig
from tailkit.system import TailSystem
from tailkit.validation import FloatArray, positive_number
from tailkit.world import World

#: The right side slips once its free end moves at this fraction of the robot's speed (averaged over
#: `SLIP_WINDOW` m of robot travel): the solver lets a loaded chain creep by a few per cent.
SLIP_SPEED = 0.10
SLIP_WINDOW = 0.05


def _polyline_points(vertices: FloatArray, spacing: float, count: int) -> FloatArray:
    """``count`` points along a dense polyline whose successive straight-line distances are ``spacing``."""
    out = [vertices[0]]
    i = 0
    while len(out) < count:
        # the first dense vertex at least ``spacing`` from the last point, then interpolate back onto the circle
        while i < len(vertices) - 1 and np.linalg.norm(vertices[i + 1] - out[-1]) < spacing:
            i += 1
        if i >= len(vertices) - 1:
            raise TailkitError("the laid tail is longer than its layout; lengthen the right strand")
        a, b = vertices[i], vertices[i + 1]
        p, d = out[-1], b - a
        # solve |a + t d - p| = spacing for t in [0, 1]
        qa, qb, qc = d @ d, 2 * d @ (a - p), (a - p) @ (a - p) - spacing**2
        t = (-qb + np.sqrt(max(qb * qb - 4 * qa * qc, 0.0))) / (2 * qa)
        out.append(a + t * d)
    return np.array(out)


def _rear_wrap(system: TailSystem, config: SimConfig, offset: float, n: int = 2000) -> FloatArray:
    """Points (n, 2) round the rear half of the object (at the origin, heading +x), ``offset`` m off its
    convex hull, from its lowest point (-y) through -x to its highest (+y).

    Each point is the hull's support point for an outward normal plus ``offset`` times that normal, so a
    hull vertex gives an arc and a hull edge a straight run (the joining chord); a circle gives a circle.
    """
    a = np.linspace(-0.5 * np.pi, -1.5 * np.pi, n)[1:-1]  # open: the lowest and highest faces are straight runs
    normal = np.column_stack([np.cos(a), np.sin(a)])
    outline = object_outline(config.object_shape, system.r)
    if outline is None:
        return (system.r + offset) * normal
    support = outline[np.argmax(normal @ outline.T, axis=1)]
    return support + offset * normal


def laid_tail(
    system: TailSystem, config: SimConfig, left: float = 0.10, gap: float = 0.001
) -> tuple[FloatArray, FloatArray]:
    """The robot pose (3,) and chain joints (n_links + 1, 2) of Fig. 3 for an object at the origin, phi = 0.

    The robot heads +x on the object's right (-y) side, its rear ``left`` m ahead of the object's centre;
    the chain runs back from the rear, round the object's rear at ``link_radius + gap`` from its convex
    hull (for the cylinder: ``r + link_radius + gap`` from its centre), and forward along the left (+y)
    side: the right strand (in the paper's naming: the side away from the robot).
    """
    left = positive_number(left, "left", "m", TailkitError)
    wrap = _rear_wrap(system, config, config.link_radius + gap)
    low, high = wrap[0, 1], wrap[-1, 1]
    arc = float(np.linalg.norm(np.diff(wrap, axis=0), axis=1).sum() + abs(left - wrap[0, 0]))
    if left + arc >= system.L:
        raise TailkitError(f"left ({left} m) plus the wrap ({arc:.3f} m) must be shorter than L = {system.L} m")
    pts = np.vstack([[left, low], wrap, [wrap[-1, 0] + system.L + 0.1, high]])
    joints = _polyline_points(pts, system.L / config.n_links, config.n_links + 1)
    robot = np.array([left + 0.5 * config.robot_size[0], low, 0.0])
    return robot, joints


@dataclass(frozen=True, eq=False)
class PulleyRun:
    """What the straight drag of a laid tail recorded, one entry a control step (all arrays (k,)).

    Attributes:
        robot_travel: distance the robot has driven (m).
        object_travel: object displacement along the drag direction (m).
        right_length: length of the tail's right side, from the last link touching the object to the
            free end (m), to the link's length.
        end_travel: distance the free end of the tail has moved (m).
        l_min: the analytic L_min of `tailkit.pulley.l_min` (capstan friction), for comparison (m).
        object_rotation: the object's rotation since the start (rad).
    """

    robot_travel: FloatArray
    object_travel: FloatArray
    right_length: FloatArray
    end_travel: FloatArray
    l_min: float
    object_rotation: FloatArray

    def _phase_one(self, start: float, stop: float) -> np.ndarray:
        sel = (self.robot_travel >= start) & (self.robot_travel <= stop)
        if sel.sum() < 2:
            raise TailkitError(f"no recorded steps with robot travel in [{start}, {stop}] m")
        return sel

    def ratio(self, start: float = 0.04, stop: float = 0.20) -> float:
        """Slope of object travel over robot travel (least squares) for robot travel in [start, stop] m.

        The ideal pulley of phase 1 gives 0.5.
        """
        sel = self._phase_one(start, stop)
        return float(np.polyfit(self.robot_travel[sel], self.object_travel[sel], 1)[0])

    def turn_rate(self, start: float = 0.04, stop: float = 0.20) -> float:
        """Slope of the object's rotation over its travel (rad/m, least squares) for robot travel in
        [start, stop] m; Eq. 8 says 2/r in size (the object turns 2d/r while it moves d)."""
        sel = self._phase_one(start, stop)
        return float(np.polyfit(self.object_travel[sel], self.object_rotation[sel], 1)[0])

    def slip_index(self) -> int:
        """Index of the first step, past the first window, where the free end moves at `SLIP_SPEED`."""
        ahead = np.searchsorted(self.robot_travel, self.robot_travel + SLIP_WINDOW)
        ok = ahead < len(self.robot_travel)
        i = np.flatnonzero(ok)
        rate = (self.end_travel[ahead[i]] - self.end_travel[i]) / (self.robot_travel[ahead[i]] - self.robot_travel[i])
        hit = i[(rate >= SLIP_SPEED) & (self.robot_travel[i] >= SLIP_WINDOW)]
        if hit.size == 0:
            raise TailkitError("the right side never slipped; drag further")
        return int(hit[0])

    def slip_onset(self) -> float:
        """Length of the right side (m) when it starts to slip; the model says about L_min."""
        return float(self.right_length[self.slip_index()])


def _arbiters(body: pymunk.Body) -> list[pymunk.Arbiter]:
    found: list[pymunk.Arbiter] = []
    body.each_arbiter(found.append)
    return found


def right_side_length(scene: Scene) -> float:
    """Length (m) of the chain from its outermost contact with the object to the free end; 0 without contact.

    The contact is pymunk's: the last link with a contact point, measured along that link from its inner
    joint, so the resolution is the solver's, not the link length.
    """
    pts = scene.tail_points
    link = scene.system.L / scene.config.n_links
    last, along = -1, 0.0
    for i, body in enumerate(scene.links):
        points = [np.array(c.point_a) for arb in _arbiters(body) for c in arb.contact_point_set.points]
        if points:
            u = (pts[i + 1] - pts[i]) / link
            last, along = i, max(float((q - pts[i]) @ u) for q in points)
    return (scene.config.n_links - last) * link - along if last >= 0 else 0.0


def pulley_experiment(
    system: TailSystem,
    config: SimConfig | None = None,
    left: float = 0.10,
    travel: float = 0.6,
    speed: float = 0.4,
) -> PulleyRun:
    """Lay the tail as in Fig. 3 (`laid_tail`, round ``config.object_shape``), drag it ``travel`` m at
    ``speed`` m/s and record the run."""
    config = config or SimConfig()
    robot, joints = laid_tail(system, config, left)
    scene = Scene(system, World(), np.zeros(3), robot, tail=joints, config=config)
    end0 = joints[-1].copy()
    rows: list[tuple[float, float, float, float, float]] = []

    def record(s: Scene) -> None:
        end = float(np.linalg.norm(s.tail_points[-1] - end0))
        obj = s.object_pose
        rows.append((s.robot_pose[0] - robot[0], obj[0], right_side_length(s), end, obj[2]))

    scene.drive(RobotPath.straight(robot, positive_number(travel, "travel", "m", TailkitError)), speed, record)
    a = np.array(rows)
    return PulleyRun(a[:, 0], a[:, 1], a[:, 2], a[:, 3], l_min(system), a[:, 4])


#: The sweep of `slip_sweep`: (L m, M_o kg, mu_ot, r m), the paper's system first.
SWEEP = (
    (0.70, 0.030, 0.27, 0.075),
    (0.90, 0.030, 0.27, 0.075),
    (0.70, 0.020, 0.27, 0.075),
    (0.70, 0.030, 0.15, 0.075),
    (0.70, 0.030, 0.50, 0.075),
    (0.70, 0.030, 0.27, 0.050),
    (0.90, 0.020, 0.15, 0.050),
)


def slip_sweep(
    cases: tuple[tuple[float, float, float, float], ...] = SWEEP,
    system: TailSystem | None = None,
    config: SimConfig | None = None,
) -> list[dict[str, float]]:
    """Slip onset in the physics against the capstan L_min (`tailkit.pulley.l_min`) for each case.

    Each case (L, M_o, mu_ot, r) replaces those fields of ``system`` (default the paper's); the tail is
    dragged twice its own length (a square's right side held the whole length in one case), round
    ``config``'s object (default the cylinder). Returns one row a case: the
    four parameters, ``sim`` and ``analysis`` (m), their ``ratio``, and the phase-1 travel ratio ``pulley``
    (0.5 for an ideal pulley).
    """
    base = system or TailSystem.paper()
    rows = []
    for L, M_o, mu_ot, r in cases:
        s = base.replace(L=L, M_o=M_o, mu_ot=mu_ot, r=r)
        run = pulley_experiment(s, config, travel=2 * L)
        onset = run.slip_onset()
        row = {"L": L, "M_o": M_o, "mu_ot": mu_ot, "r": r, "sim": onset, "analysis": run.l_min}
        rows.append({**row, "ratio": onset / run.l_min, "pulley": run.ratio()})
    return rows
