"""Physics of the simulated primitives: the Fig. 3 free-body drag and U0, U1, U2 executed in pymunk.

The numbers quoted in the assertions were measured in this scene (SI units: m, s, rad).
"""

import numpy as np
import pytest

from tailkit import ParameterError, TailkitError
from tailkit.command import Command
from tailkit.motion_models import Primitive
from tailkit.sim.free_body import SWEEP, PulleyRun, laid_tail, pulley_experiment, slip_sweep
from tailkit.sim.physical_primitives import DriveRules, PrimitiveDriver
from tailkit.sim.robot import simulated_primitive_set
from tailkit.sim.scene import Scene, SimConfig
from tailkit.system import TailSystem
from tailkit.world import World

PRIMS = simulated_primitive_set()  # the paper's models with the simulated car's geometry
SYSTEM = PRIMS.system
WORLD = World.paper()
#: (object pose, robot pose, phi, direction): starts in the middle of the arena, about 0.9 m apart.
STARTS = [
    ((0.0, 0.0, 0.0), (-0.8, 0.3, 0.0), 0.3, 1),
    ((0.2, -0.1, 1.0), (0.9, 0.6, 2.0), -2.0, -1),
    ((-0.2, 0.3, -2.0), (-0.3, -0.7, 1.5), 1.8, 1),
]


D_MAX = SYSTEM.max_drag_distance


def _d(p):
    """U0's command takes the largest drag distance; U1 and U2 take none."""
    return D_MAX if p is Primitive.U0 else None


def _executor(obj=(0.0, 0.0, 0.0), robot=(-0.8, 0.3, 0.0), config=None):
    return PrimitiveDriver(Scene(SYSTEM, WORLD, obj, robot), PRIMS, config)


# --------------------------------------------------------------------------------------------------
# The free-body experiment of Fig. 3
# --------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def capstan_runs() -> dict[float, PulleyRun]:
    """The laid-tail drag for three tail-object frictions mu_ot (0.27 is the paper system's)."""
    return {mu: pulley_experiment(TailSystem.paper().replace(mu_ot=mu)) for mu in (0.0, 0.27, 0.5)}


def test_laid_tail_wraps_the_object_as_in_fig3():
    config = SimConfig()
    robot, joints = laid_tail(SYSTEM, config)
    link = SYSTEM.L / config.n_links
    assert joints.shape == (config.n_links + 1, 2)
    np.testing.assert_allclose(np.linalg.norm(np.diff(joints, axis=0), axis=1), link, rtol=1e-6)
    # The chain starts at the robot's rear and never cuts into the object (at the origin).
    np.testing.assert_allclose(joints[0], robot[:2] - [0.5 * config.robot_size[0], 0.0], atol=1e-12)
    assert np.min(np.linalg.norm(joints, axis=1)) >= SYSTEM.r + config.link_radius
    # Left strand on the robot's side (-y), right strand on the other side (+y), ending ahead of the object.
    assert robot[1] < 0 and joints[-1, 1] > 0 and joints[-1, 0] > 0
    with pytest.raises(TailkitError, match="must be shorter than L"):
        laid_tail(SYSTEM, config, left=0.6)


def test_phase_one_is_an_ideal_pulley(capstan_runs):
    run = capstan_runs[0.27]
    assert run.ratio() == pytest.approx(0.5, abs=0.05)  # measured 0.506
    # Before the slip the free end of the tail stays put (static friction holds the right side).
    early = run.robot_travel <= 0.15
    assert np.max(run.end_travel[early]) < 0.01
    assert np.all(np.diff(run.robot_travel) >= 0)


def test_slip_onset_is_below_l_min_as_the_object_turns(capstan_runs):
    run = capstan_runs[0.27]
    assert run.l_min == pytest.approx(0.201, abs=0.002)  # the capstan-corrected L_min of the paper system
    onset = run.slip_onset()  # measured 0.158 m; the paper measured about 20 cm
    # The chain sliding round the object turns it (2.4 rad over the drag), and a turning object's floor
    # friction is shared with its sliding (the limit surface, `tailkit.sim.scene`), so it holds the
    # strands less than the capstan analysis, which takes the object as only sliding, assumes (README).
    assert 0.7 <= onset / run.l_min <= 0.9
    assert run.object_rotation[-1] > 1.5
    # After the slip the free end follows the robot: it has moved a good part of the last window's travel.
    i = run.slip_index()
    assert run.end_travel[-1] - run.end_travel[i] > 0.3 * (run.robot_travel[-1] - run.robot_travel[i])


def test_more_tail_object_friction_slips_earlier(capstan_runs):
    """The capstan trend of the analysis: more mu_ot, less tension on the right side, shorter L_min."""
    onsets = [capstan_runs[mu].slip_onset() for mu in (0.0, 0.27, 0.5)]  # measured 0.30, 0.16, 0.12 m
    l_mins = [capstan_runs[mu].l_min for mu in (0.0, 0.27, 0.5)]
    assert onsets[0] > onsets[1] > onsets[2], onsets
    assert l_mins[0] > l_mins[1] > l_mins[2], l_mins


def test_slip_point_against_the_capstan_analysis_across_the_sweep():
    """The paper's parameters and two others (a longer tail, a lighter object): the physics slips at
    0.64-0.79 of the analysis' L_min (measured 0.79, 0.78, 0.64), the pulley ratio stays 1/2."""
    rows = slip_sweep(SWEEP[:3])
    assert [(r["L"], r["M_o"]) for r in rows] == [(0.70, 0.030), (0.90, 0.030), (0.70, 0.020)]
    for row in rows:
        assert 0.55 <= row["ratio"] <= 0.9, row
        assert row["pulley"] == pytest.approx(0.5, abs=0.05), row


def test_pulley_run_rejects_what_it_cannot_measure(capstan_runs):
    run = capstan_runs[0.27]
    with pytest.raises(TailkitError, match="no recorded steps with robot travel"):
        run.ratio(start=5.0, stop=6.0)
    short = pulley_experiment(SYSTEM, travel=0.05)
    with pytest.raises(TailkitError, match="never slipped"):
        short.slip_index()


def test_free_body_refuses_a_bad_drag():
    with pytest.raises(TailkitError, match="travel must be a finite number > 0"):
        pulley_experiment(SYSTEM, travel=-0.1)


# --------------------------------------------------------------------------------------------------
# U0, U1, U2 on the scene
# --------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def primitive_runs():
    """Every primitive from every start of STARTS: {Primitive: [PrimitiveRun, ...]}."""
    out = {}
    for p in Primitive:
        out[p] = []
        for obj, robot, phi, direction in STARTS:
            out[p].append(_executor(obj, robot).execute(Command(p, phi, direction, _d(p))))
    return out


@pytest.mark.parametrize(
    ("p", "low", "high"),
    [(Primitive.U0, 0.05, 0.20), (Primitive.U1, 0.06, 0.25), (Primitive.U2, 0.60, 1.80)],
)
def test_every_primitive_moves_the_object_along_phi(primitive_runs, p, low, high):
    runs = primitive_runs[p]
    dx = np.array([r.object_delta[0] for r in runs])  # measured ~0.10 (U0), ~0.14 (U1), ~1.3 (U2) m
    assert np.all(dx > 0), dx
    assert low < dx.mean() < high, dx
    for r in runs:
        # A U1 whose chain slipped off in the wrap (the README: 17 of 30 calibration runs) drags on for
        # DriveRules.max_drag (2 m) and may reach a wall; the object, left behind, does not.
        assert not (r.object_hit if p is Primitive.U1 else r.collided), "mid-arena starts touch no wall"
        assert r.duration > 0 and r.travel > 0
        assert r.command.primitive is p
        assert np.all(np.isfinite(r.object_delta))


def test_the_strike_moves_the_object_farthest(primitive_runs):
    mean = {p: np.mean([r.object_delta[0] for r in runs]) for p, runs in primitive_runs.items()}
    assert mean[Primitive.U2] > 3 * max(mean[Primitive.U0], mean[Primitive.U1])


def test_u0_records_its_drag_distance_and_others_none(primitive_runs):
    assert all(r.command.d == pytest.approx(SYSTEM.max_drag_distance) for r in primitive_runs[Primitive.U0])
    assert all(r.command.d is None for p in (Primitive.U1, Primitive.U2) for r in primitive_runs[p])


def _tag_drives(ex: PrimitiveDriver) -> tuple[list[int], dict[int, np.ndarray]]:
    """Count the executor's drives ([count]) and record the object pose as each one starts ({k: pose})."""
    count, marks = [0], {}
    drive = ex._drive

    def counting(*args, **kwargs):
        count[0] += 1
        marks[count[0]] = ex.scene.object_pose
        return drive(*args, **kwargs)

    ex._drive = counting
    return count, marks


def test_u2_ends_at_the_stand_off_relative_to_where_the_object_lay():
    """U2's u+ drives to X_any of Eq. 10 computed from the object's actual rest pose after the strike.

    The tail's sweep on the way may push the object again (measured up to 0.35 m with the strike turned
    0.6 rad about the object: the path to the stand-off behind the object crosses it), so the exact
    relation holds with the pose at the start of u+, and the final relative pose is within that of the
    model's robot mean.
    """
    model = PRIMS.model(Primitive.U2)
    for obj, robot, phi, direction in STARTS:
        ex = _executor(obj, robot)
        count, marks = _tag_drives(ex)
        run = ex.execute(Command(Primitive.U2, phi, direction))
        assert count[0] == 3  # u-, the strike circle, u+
        target = model.robot_poses(marks[3], phi, None, direction)[0]
        np.testing.assert_allclose(run.robot_after[:2], target[:2], atol=1e-3)
        assert np.cos(run.robot_after[2] - target[2]) == pytest.approx(1.0, abs=1e-6)
        pushed = np.hypot(*(run.object_after[:2] - marks[3][:2]))
        assert pushed < 0.4
        assert np.hypot(*(run.robot_relative[:2] - model.robot_mean[:2])) < pushed + 0.1


def test_u0_release_keeps_the_robot_off_the_object():
    """U0's u+ reverses d over the tail on an arc that swings away: the robot's disc never reaches the object
    and the object barely moves while the tail is released (the drag itself moves it ~10 cm)."""
    cfg = DriveRules()
    keep = SYSTEM.r + cfg.robot_radius
    for obj, robot, phi, direction in STARTS + [((0.1, 0.1, 0.5), (0.9, -0.4, -2.5), 2.5, -1)]:
        ex = _executor(obj, robot, cfg)
        drives, marks = _tag_drives(ex)  # u-, the 2d drag, the release
        gaps: list[float] = []

        def on_sample(s, _drives=drives, _gaps=gaps):
            if _drives[0] == 3:
                _gaps.append(float(np.hypot(*(s.robot_pose[:2] - s.object_pose[:2]))))

        ex.subscribe(on_sample)
        run = ex.execute(Command(Primitive.U0, phi, direction, D_MAX))
        assert drives[0] == 3 and len(gaps) > 5
        # measured >= 0.28 m
        assert min(gaps) > keep, f"robot disc within {min(gaps):.3f} m of the object (keep {keep} m)"
        released = np.hypot(*(run.object_after[:2] - marks[3][:2]))
        dragged = np.hypot(*(marks[3][:2] - run.object_before[:2]))
        assert released < 0.02, released  # measured <= 0.012 m
        assert dragged > 4 * released
        assert not run.robot_hit


def test_same_scene_same_commands_same_run():
    def run():
        ex = _executor((0.1, -0.2, 0.4), (-0.7, 0.5, -1.0))
        return [ex.execute(Command(p, phi, -1)) for p, phi in ((Primitive.U1, 0.7), (Primitive.U2, -1.2))]

    a, b = run(), run()
    for ra, rb in zip(a, b, strict=True):
        np.testing.assert_array_equal(ra.object_after, rb.object_after)
        np.testing.assert_array_equal(ra.robot_after, rb.robot_after)
        assert ra.duration == rb.duration
    # The second primitive starts where the first left the scene.
    np.testing.assert_array_equal(a[1].object_before, a[0].object_after)


def test_trajectory_records_every_sixth_step():
    ex = _executor()
    run = ex.execute(Command(Primitive.U2, 0.0, 1))
    times, robot, links, obj = ex.trajectory.arrays()
    dt = ex.scene.config.dt
    assert len(times) == int(round(run.duration / dt)) // ex.config.record_every
    np.testing.assert_allclose(np.diff(times), ex.config.record_every * dt, rtol=1e-9)
    assert links.shape == (len(times), ex.scene.config.n_links, 3) and robot.shape == obj.shape == (len(times), 3)


@pytest.mark.parametrize(
    ("args", "error", "message"),
    [
        ((Primitive.U1, np.nan, 1), TailkitError, "phi must be a finite angle"),
        ((Primitive.U2, np.inf, 1), TailkitError, "phi must be a finite angle"),
        ((Primitive.U1, 0.0, 0), TailkitError, r"direction must be \+1"),
        ((Primitive.U0, 0.0, 1, SYSTEM.max_drag_distance * 1.01), ParameterError, "U0 drag distance d must lie"),
        ((Primitive.U0, 0.0, 1, 0.0), TailkitError, "drag distance d must be a finite number > 0"),
        (("U3", 0.0, 1), TailkitError, "unknown primitive 'U3'"),
    ],
)
def test_bad_commands_raise_before_anything_moves(args, error, message):
    ex = _executor()
    with pytest.raises(error, match=message):
        ex.execute(Command(*args))
    assert ex.scene.time == 0.0 and len(ex.trajectory) == 0
    assert issubclass(error, ValueError)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"rest_speed": 0.0},
        {"rest_time": -1.0},
        {"max_drag": np.nan},
        {"max_wait": np.inf},
        {"robot_radius": "big"},
        {"record_every": 0},
        {"record_every": 2.0},
        {"record_every": True},
    ],
)
def test_bad_execution_config_raises(kwargs):
    name = next(iter(kwargs))
    with pytest.raises(TailkitError, match=name):
        DriveRules(**kwargs)
