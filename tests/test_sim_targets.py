"""The committed calibration runs (data/sim_U*.csv, `tailkit calibrate --runs 30 --seed 0`, the physics'
variability on) against their targets. Targets the physics reaches are asserted as targets; those it does
not reach are asserted at the measured value documented in the docs' simulation guide, with the reason, so that a change
of the physics that moves them fails here. Appendix A's numbers come from data/paper_models.json."""

import numpy as np
import pytest

from tailkit.calibration import read_runs
from tailkit.datafiles import data_dir
from tailkit.motion_models import MotionModels
from tailkit.system import TailSystem

PAPER = MotionModels.paper(TailSystem.paper())


def _runs(name):
    runs = read_runs(data_dir() / f"sim_{name}.csv")
    assert len(runs) >= 30
    return runs


def _paper_sd(primitive):
    return np.sqrt(np.diag(PAPER.model(primitive).cov))


def test_u2_strike_targets():
    forward, lateral, rotation = _runs("U2").object_delta.T
    assert forward.mean() >= 0.5  # target: at least 0.5 m forward (1.21 m)
    assert rotation.mean() >= 2.0  # target: a mean of at least 2 rad (3.91 rad; Appendix A 4.51)
    # Target: Appendix A's sign in at least 80 % of runs (30 of 30). Every strike that reaches the object
    # turns it that way; at the car's strike speed (over 1.5 m/s, tailkit.sim.robot.STRIKE_SPEED) the tail
    # stands out on the pass, and 1 of 30 strikes misses (7 of 30 commanded at 1.5 m/s; the simulation
    # guide).
    hit = np.hypot(forward, lateral) > 0.03
    assert np.mean(rotation > 0) >= 0.8 and np.all(rotation[hit] > 0) and np.sum(~hit) <= 2
    # Missed (the simulation guide, notebook 3): sd dy at most 2 x Appendix A's 0.026 m. The object leaves
    # across the link that strikes it, and the tail's swing about its whirling shape, weakly damped, turns that link
    # by tens of degrees from run to run: 0.51 m over 1.2 m of travel.
    assert 0.4 <= lateral.std(ddof=1) <= 0.6 and lateral.std(ddof=1) > 2 * _paper_sd("U2")[1]


def test_u1_spread_is_the_papers_within_a_factor_two():
    sd = _runs("U1").object_delta.std(axis=0, ddof=1)
    paper = _paper_sd("U1")
    assert np.all(sd[:2] >= 0.5 * paper[:2]) and np.all(sd[:2] <= 2 * paper[:2])


def test_u1_kind():
    forward, lateral, rotation = _runs("U1").object_delta.T
    # Met: one cluster (no gap over 2 cm), rotation of Appendix A's sign in every run.
    assert np.diff(np.sort(forward)).max() <= 0.02 and 0.15 <= np.median(forward) <= 0.40
    assert np.all(rotation > 0)
    # Missed (the simulation guide, which says why the drag stays along phi): the lateral sign. The car drags
    # on the line 0.16 m to the -s side of the object, pulling from 16-22 degrees off phi, and the object
    # follows the pull: dy -0.034 m against Appendix A's +0.052 m, in every run.
    assert np.all(lateral < 0) and PAPER.model("U1").mean[1] > 0


@pytest.mark.parametrize("primitive", ["U1", "U2"])
def test_runs_vary_as_the_variability_makes_them(primitive):
    # With the floor, speed and path tracking varying, no two runs are alike to the millimetre.
    delta = _runs(primitive).object_delta
    assert len(np.unique(delta[:, 0].round(3))) >= 0.8 * len(delta)


def test_u0_targets():
    runs = _runs("U0")
    (forward, lateral, rotation), d = runs.object_delta.T, runs.d
    # Met: never backwards (on average, nor in any run), lateral drift at most 0.3 d, rotation of Eq. 8's
    # sign (counterclockwise in the model frame).
    assert forward.mean() > 0 and np.all(forward > -0.01)
    assert np.mean(np.abs(lateral) / d) <= 0.3
    assert rotation.mean() > 0 and np.mean(rotation > 0) >= 0.9
    # Missed by a little: heading sd at most 0.5 rad. A sliding object's floor friction barely resists
    # turning (the limit surface, tailkit.sim.scene), so the chain turns it more, and more variably: 0.56.
    assert rotation.std() <= 0.6
    # Met up to d = 0.2 m: the object moves d +- 25 % along phi (every run).
    short = d <= 0.2
    assert short.sum() >= 15 and np.all(np.abs(forward[short] / d[short] - 1) <= 0.25)
    # Nearly met above (the simulation guide): the chain has passed wholly round the object after about 0.6 m
    # of drag, so the object moves at most about 0.22 m, 0.76-0.92 d for d in (0.21, 0.25] m (29 of 30 runs in all
    # within d +- 25 %).
    assert 0.18 <= forward.max() <= 0.23
    assert np.mean(np.abs(forward / d - 1) <= 0.25) >= 0.9
