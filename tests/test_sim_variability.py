"""The physics' seeded variability (`tailkit.sim.variability`): one seed gives one run, two seeds two, and
every spread stays within its stated half-width."""

import numpy as np
import pytest

from tailkit import TailkitError
from tailkit.motion_models import Primitive
from tailkit.sim.calibration_runs import CalibrationSetup, one_run
from tailkit.sim.physical_primitives import DriveRules, PrimitiveDriver
from tailkit.sim.robot import simulated_primitive_set
from tailkit.sim.scene import Scene, SimConfig
from tailkit.sim.variability import Variability, Variation
from tailkit.world import World

WORLD = World.paper()
SETUP = CalibrationSetup(simulated_primitive_set(), WORLD, SimConfig(), DriveRules())


def _run(seed):
    run = one_run(SETUP, Primitive.U1, np.random.default_rng(seed))
    return np.r_[run.object_after, run.robot_after, run.duration]


def test_one_seed_one_run_two_seeds_two():
    a, b, c = _run(7), _run(7), _run(8)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_the_variability_changes_a_run_from_one_start():
    # One start, one command: only the variation's draw differs, and the object ends elsewhere.
    prims = SETUP.primitive_set
    ends = []
    for seed in (1, 2):
        scene = Scene(prims.system, WORLD, (0.0, 0.0, 0.0), (-0.8, 0.3, 0.0), rng=np.random.default_rng(seed))
        PrimitiveDriver(scene, prims).execute(prims.command("U1", 0.3, 1))
        ends.append(scene.object_pose)
    assert np.hypot(*(ends[0][:2] - ends[1][:2])) > 1e-3


def test_draws_stay_within_their_spreads():
    spread = Variability()
    rng = np.random.default_rng(0)
    draws = [Variation(spread, WORLD.bounds, rng) for _ in range(200)]
    friction = np.array([[v.object_friction, v.tail_friction] for v in draws])
    speed = np.array([v.speed for v in draws])
    assert np.all(np.abs(friction - 1) <= spread.friction_run) and friction.std() > 0.03
    assert np.all(np.abs(speed - 1) <= spread.speed) and speed.std() > 0.02
    xy = rng.uniform(-3, 3, (500, 2))  # some off the arena: the edge patch
    patches = np.array([draws[0].patch_index(x, y) for x, y in xy])
    assert np.all(np.abs(patches - 1) <= spread.friction_patch) and len(np.unique(patches)) > 50
    s = np.linspace(0, 5, 400)
    offsets = np.array([draws[0].path_offsets(s) for _ in range(50)])
    assert np.all(offsets[:, 0] == 0) and np.abs(offsets).max() <= spread.path_error
    assert np.abs(offsets).max() > 0.5 * spread.path_error


def test_no_variability_is_the_nominal_scene():
    v = Variation(Variability.none(), WORLD.bounds, np.random.default_rng(3))
    assert v.object_friction == v.tail_friction == v.speed == 1.0 and v.patch_index(0.3, -0.2) == 1.0
    assert not np.any(v.path_offsets(np.linspace(0, 2, 9)))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"friction_run": 1.0}, "friction_run must lie in"),
        ({"speed": -0.1}, "speed must lie in"),
        ({"path_error": 0.5}, "path_error must lie in"),
        ({"patch_size": 0.0}, "patch_size"),
    ],
)
def test_bad_spreads_are_refused(kwargs, match):
    with pytest.raises(TailkitError, match=match):
        Variability(**kwargs)


def test_a_varying_scene_needs_a_generator():
    prims = SETUP.primitive_set
    with pytest.raises(TailkitError, match="needs rng"):
        Scene(prims.system, WORLD, (0.0, 0.0, 0.0), (-0.8, 0.3, 0.0), variability=Variability())
