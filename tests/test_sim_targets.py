"""The simulated robot's calibration targets: the committed calibration runs (data/sim_U*.csv,
`tailkit calibrate --runs 30 --seed 0`) against the targets. Targets the physics reaches are asserted as
targets; the one it does not reach (U0's d +- 25 % above d = 0.2 m) is asserted at its measured value (the
documentation's simulation guide gives the reason), so that a change of the physics that moves it fails
here."""

import numpy as np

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


def test_u0_targets():
    runs = _runs("U0")
    (forward, lateral, rotation), d = runs.object_delta.T, runs.d
    # Met: never backwards (on average, nor in any run), lateral drift at most 0.3 d, rotation of Eq. 8's
    # sign (counterclockwise in the model frame), heading sd at most 0.5 rad.
    assert forward.mean() > 0 and np.all(forward > -0.01)
    assert np.mean(np.abs(lateral) / d) <= 0.3
    assert rotation.mean() > 0 and np.mean(rotation > 0) >= 0.9
    assert rotation.std() <= 0.5
    # Met up to d = 0.2 m: the object moves d +- 25 % along phi (every run).
    short = d <= 0.2
    assert short.sum() >= 15 and np.all(np.abs(forward[short] / d[short] - 1) <= 0.25)
    # Missed above (the README): the chain has passed wholly round the object after about 0.6 m of drag,
    # so the object moves at most about 0.16 m, 0.62-0.76 d for d in (0.21, 0.25] m.
    assert 0.14 <= forward.max() <= 0.18
    assert np.all(forward[d > 0.21] < 0.18)


def test_u1_one_cluster_in_range():
    forward = np.sort(_runs("U1").object_delta[:, 0])
    # Met: one cluster (no gap, a few mm of spread) at 0.15-0.40 m; the chain lets go where U0's does.
    assert forward.std() <= 0.02 and np.diff(forward).max() <= 0.02
    assert 0.15 <= forward.min() and forward.max() <= 0.40
