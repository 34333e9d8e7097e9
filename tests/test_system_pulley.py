"""The physical parameters and the free-body analysis of the drag (Sec. III, IV-B)."""

import math

import numpy as np
import pytest

from tailkit import ParameterError, pulley
from tailkit.system import G, TailSystem


def test_paper_setup_in_si():
    s = TailSystem.paper()
    assert (s.M_o, s.mu_o, s.r) == (0.030, 0.6655, 0.075)
    assert (s.M_r, s.M_t, s.L, s.mu_t, s.L_min) == (0.700, 0.035, 0.70, 0.5952, 0.20)
    assert s.max_drag_travel == pytest.approx(0.50)
    assert s.max_drag_distance == pytest.approx(0.25)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("M_o", 0.0, "M_o must be > 0 kg"),
        ("M_t", -0.1, "M_t must be > 0 kg"),
        ("L", -1.0, "L must be > 0 m"),
        ("r", 0.0, "r must be > 0 m"),
        ("mu_t", -0.2, "mu_t must be >= 0"),
        ("mu_ot", float("nan"), "mu_ot must be finite"),
        ("L_min", 0.7, "L .tail length. must be greater than L_min"),
        ("L", 0.15, "must be greater than L_min"),
        ("M_r", "heavy", "M_r must be a real number"),
    ],
)
def test_non_physical_values_are_rejected(field, value, match):
    with pytest.raises(ParameterError, match=match):
        TailSystem.paper().replace(**{field: value})


def test_unknown_field_is_rejected():
    with pytest.raises(ParameterError, match="unknown TailSystem field"):
        TailSystem.paper().replace(mass=1.0)


def test_ideal_pulley_tensions_are_equal_and_balance_the_object():
    s = TailSystem.paper()
    t = pulley.tensions(s, np.linspace(0.0, 0.3, 4))
    F_o = s.mu_o * s.M_o * G
    np.testing.assert_allclose(t.T_L, t.T_R)
    np.testing.assert_allclose(t.T_L + t.T_R, F_o)  # Eq. 7
    np.testing.assert_allclose(t.T_L, t.F_r - t.F_t)  # Eq. 6
    # The left side's floor friction grows with its length, so the robot must pull harder.
    assert np.all(np.diff(t.F_r) > 0)


def test_capstan_loads_the_pulled_side_more():
    s = TailSystem.paper()
    t = pulley.tensions(s, 0.1, capstan=True)
    assert float(t.T_L / t.T_R) == pytest.approx(math.exp(s.mu_ot * math.pi))
    assert float(t.T_L + t.T_R) == pytest.approx(s.mu_o * s.M_o * G)


def test_analytic_l_min():
    s = TailSystem.paper()
    ideal = pulley.l_min(s, capstan=False)
    # mu_o M_o L / (2 mu_t M_t) for the ideal pulley: 33.5 cm, above the 20 cm the paper measured.
    assert ideal == pytest.approx(s.mu_o * s.M_o * s.L / (2 * s.mu_t * s.M_t))
    assert ideal == pytest.approx(0.3354, abs=1e-4)
    # With the tail-object friction the capstan lowers T_R and L_min to the measured value.
    assert pulley.l_min(s) == pytest.approx(s.L_min, abs=0.005)
    # Without tail-object friction the capstan reduces to the ideal pulley.
    assert pulley.l_min(s.replace(mu_ot=0.0)) == pytest.approx(ideal)


def test_drag_profile_two_phases():
    s = TailSystem.paper()
    travel = np.linspace(0.0, 1.2, 241)
    p = pulley.drag_profile(s, travel, capstan=False)
    one, two = p.phase == 1, p.phase == 2
    assert one[0] and two[-1] and np.all(np.diff(p.phase) >= 0)
    # Phase 1 is the pulley: the object makes half the robot's travel; phase 2 moves 1:1.
    np.testing.assert_allclose(p.object_travel[one], 0.5 * travel[one])
    np.testing.assert_allclose(np.diff(p.object_travel[two]), np.diff(travel[two]))
    # Phase 1 ends where the right side has shrunk to the analytic L_min.
    assert p.slip_length == pytest.approx(pulley.l_min(s, capstan=False))
    assert p.slip_travel == pytest.approx(2 * (s.L - math.pi * s.r - p.slip_length))
    # The tail's length is conserved: left + right + wrapped = L.
    np.testing.assert_allclose(p.left_length + p.right_length + math.pi * s.r, s.L)
    # The right side can hold T_R throughout phase 1.
    hold = s.mu_t * s.M_t * G * p.right_length / s.L
    assert np.all(hold[one] >= p.T_R[one] - 1e-12)


def test_paper_bound_on_robot_travel_stays_in_phase_one():
    # With the capstan-corrected L_min, the paper's bound L - L_min lies inside phase 1.
    s = TailSystem.paper()
    p = pulley.drag_profile(s, [s.max_drag_travel])
    assert p.phase[0] == 1
    assert p.slip_travel == pytest.approx(0.527, abs=0.005)


def test_drag_profile_rejects_bad_input():
    s = TailSystem.paper()
    with pytest.raises(ParameterError, match="robot_travel"):
        pulley.drag_profile(s, [-0.1])
    with pytest.raises(ParameterError, match="right_length0"):
        pulley.drag_profile(s, [0.1], right_length0=2.0)
    with pytest.raises(ParameterError, match="wrap_angle"):
        pulley.drag_profile(s, [0.1], wrap_angle=-1.0)
    with pytest.raises(ParameterError, match="left_length"):
        pulley.tensions(s, 1.5)


def test_u0_displacement_eq8():
    s = TailSystem.paper()
    out = pulley.u0_displacement(s, [0.1, 0.25], direction=[1, -1])
    np.testing.assert_allclose(out, [[0.1, 0.0, 2 * 0.1 / 0.075], [0.25, 0.0, -2 * 0.25 / 0.075]])


@pytest.mark.parametrize("d", [0.0, -0.1, 0.2501, float("nan")])
def test_u0_distance_is_limited_by_the_tail(d):
    with pytest.raises(ParameterError, match=r"\(0, \(L - L_min\)/2 = 0.2500\] m"):
        pulley.u0_displacement(TailSystem.paper(), d)
