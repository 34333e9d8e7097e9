"""`tailkit.sim.contacts`: the calibration's own runs, with what touched the object and how hard."""

import numpy as np

from tailkit.calibration import read_runs
from tailkit.datafiles import data_dir
from tailkit.sim.contacts import contact_study

RUNS = 3


def test_the_study_runs_are_the_committed_calibration_runs():
    records = contact_study("U2", RUNS, seed=0)
    committed = read_runs(data_dir() / "sim_U2.csv").object_delta[:RUNS]
    np.testing.assert_allclose([r.object_delta for r in records], committed, atol=1e-5)
    # The first three committed strikes: a clean hit, one where the car's body also touched, and a miss.
    clean, touched, miss = records
    assert clean.hit and not clean.body_touched and touched.body_touched and not miss.hit
    # A clean hit: the chain's angular impulse turns the object Appendix A's way, the contacts lie on the
    # object's front on the direction's side, and the touching links move faster than the car (1.5 m/s).
    assert clean.angular_impulse > 0 and clean.object_delta[2] > 0
    assert 0 < np.median(clean.bearings) < np.pi / 2 and clean.link_speeds.max() > 2 * 1.5
    assert clean.impulse[0] > 0  # pushed along phi
    assert not np.any(miss.impulse) and miss.angular_impulse == 0 and len(miss.bearings) == 0
