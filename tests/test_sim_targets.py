"""Issue 9, point 3: the committed calibration runs (data/sim_U*.csv, `tailkit calibrate --runs 30 --seed 0`)
against the targets. Targets the physics reaches are asserted as targets; the ones it does not reach are
asserted at the measured value documented in README-sim.md, with the reason, so that a change of the
physics that moves them fails here."""

import numpy as np
import pytest

from tailkit.calibration import read_runs
from tailkit.datafiles import data_dir


def _runs(name):
    runs = read_runs(data_dir() / f"sim_{name}.csv")
    assert len(runs) >= 30
    return runs


def test_u2_strike_targets():
    delta = _runs("U2").object_delta
    forward, lateral, rotation = delta.mean(axis=0)
    assert forward >= 0.5  # target: at least 0.5 m forward
    assert abs(lateral) <= 0.5 * forward  # target: lateral drift at most half of it
    assert rotation > 0  # target: the sign of Appendix A's +4.51 rad (model frame)


def test_u0_targets_met_and_missed():
    runs = _runs("U0")
    delta, d = runs.object_delta, runs.d
    # Met: never backwards on average (nor in any run), lateral drift at most 0.3 d, rotation of Eq. 8's sign.
    assert delta[:, 0].mean() > 0 and np.all(delta[:, 0] > -0.01)
    assert np.mean(np.abs(delta[:, 1]) / d) <= 0.3
    assert delta[:, 2].mean() > 0
    # Missed (README-sim.md): the wound chain slips off during the wrap in a third or more of the runs
    # (the object moves < 2 cm), and where it holds the object moves 0.15-0.20 m whatever d, so forward/d
    # lies within +-25 % in only about a third of the runs and the heading sd is about 1.1 rad, not <= 0.5.
    missed = delta[:, 0] < 0.02
    assert 0.25 <= missed.mean() <= 0.55
    held = delta[~missed, 0]
    assert 0.10 <= np.median(held) <= 0.25
    within = np.abs(delta[:, 0] / d - 1) <= 0.25
    assert within.mean() < 0.6
    assert delta[:, 2].std() == pytest.approx(1.1, abs=0.4)


def test_u1_targets_missed_by_the_same_bimodality():
    forward = _runs("U1").object_delta[:, 0]
    # Missed (README-sim.md): not one cluster, the same slip-off as U0's wrap: a third to two thirds of
    # the runs move the object < 2.5 cm, the others 0.1-0.25 m; the mean is below the 0.15 m target.
    slipped = forward < 0.025
    assert 0.3 <= slipped.mean() <= 0.7
    assert 0.1 <= np.median(forward[~slipped]) <= 0.25
    assert forward.mean() < 0.15
