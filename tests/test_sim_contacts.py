"""`tailkit.sim.contacts`: the calibration's own runs, with what touched the object and how hard."""

from dataclasses import replace

import numpy as np
import pytest

from tailkit.calibration import read_runs
from tailkit.datafiles import data_dir
from tailkit.errors import TailkitError
from tailkit.sim.calibration_runs import default_setup
from tailkit.sim.contacts import contact_study, free_whirl, wrap_variant
from tailkit.sim.robot import STRIKE_SPEED

RUNS = 3


def test_the_study_runs_are_the_committed_calibration_runs():
    records = contact_study("U2", RUNS, seed=0)
    committed = read_runs(data_dir() / "sim_U2.csv").object_delta[:RUNS]
    np.testing.assert_allclose([r.object_delta for r in records], committed, atol=1e-5)
    # The first three committed strikes: a clean hit, one where the car's body also touched, a clean hit.
    clean, touched, other = records
    assert clean.hit and not clean.body_touched and touched.body_touched and other.hit and not other.body_touched
    # A clean hit: the chain's angular impulse turns the object Appendix A's way, the contacts lie on the
    # object's front on the direction's side, and the touching links move faster than the car (1.63 m/s).
    for r in (clean, other):
        assert r.angular_impulse > 0 and r.object_delta[2] > 0
        assert 0 < np.median(r.bearings) < np.pi / 2 and r.link_speeds.max() > 2 * STRIKE_SPEED
        assert r.impulse[0] > 0  # pushed along phi


def test_the_whirling_tail_swings_for_rounds():
    # The tail stands out of the circle after the first round and swings about that shape by tens of
    # degrees, still over 0.5 rad in the third round: the swing that scatters a strike's departure.
    whirl = free_whirl(3.0)
    swing = whirl.lag_swing()
    assert len(swing) == 3 and swing[2] > 0.5
    later = whirl.rounds >= 1.0
    assert whirl.tip_radius[later].min() > 0.5 and whirl.tip_radius.max() <= 0.3 + 0.7 + 0.05
    with pytest.raises(TailkitError, match="rounds"):
        free_whirl(0.0)


def test_a_wrap_variant_re_runs_u1_with_its_side_and_drag_angle():
    base = default_setup()

    def u1(**variant):
        setup = replace(base, primitive_set=wrap_variant(base.primitive_set, **variant))
        return contact_study("U1", 1, seed=0, setup=setup)[0].object_delta

    # The defaults drive the calibration's own U1: its first committed run.
    committed = read_runs(data_dir() / "sim_U1.csv").object_delta[0]
    np.testing.assert_allclose(u1(), committed, atol=1e-5)
    # The wrap mirrored across phi turns the object the other way and drifts it to the other side.
    mirrored = u1(wrap_sense=-1)
    assert committed[1] < 0 < committed[2] and mirrored[1] > 0 > mirrored[2]
    for bad, match in (({"wrap_sense": 0}, "wrap_sense"), ({"drag_angle": 2.0}, "drag_angle")):
        with pytest.raises(TailkitError, match=match):
            wrap_variant(base.primitive_set, **bad)
    for centre in ((0.0, np.nan), ("ahead", "left"), (0.05, 0.14, 0.0)):
        with pytest.raises(TailkitError, match="wrap_centre"):
            wrap_variant(base.primitive_set, wrap_centre=centre)
