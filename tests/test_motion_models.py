"""Stochastic primitives (Eqs. 8-10, Appendix A): data file, frames, sampling, tolerance probabilities."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tailkit import ModelDataError, TailkitError
from tailkit.angles import wrap_to_pi
from tailkit.motion_models import (
    GaussianMotionModel,
    MotionModels,
    Primitive,
    PulleyDragModel,
    ToleranceRegion,
    covariance_to_world,
    frame_to_world,
    load_models,
    save_models,
)
from tailkit.robot_geometry import u0_robot_offset
from tailkit.system import TailSystem

MODELS = MotionModels.paper()
CM = 0.01


def test_paper_values_in_si():
    np.testing.assert_allclose(MODELS.u1.mean, [26.9 * CM, 5.23 * CM, 4.899])
    np.testing.assert_allclose(MODELS.u2.mean, [80.04 * CM, -4.57 * CM, 4.51])
    assert MODELS.u1.cov[0, 0] == pytest.approx(5.1673 * CM**2)
    assert MODELS.u1.cov[0, 2] == pytest.approx(0.2215 * CM)
    assert MODELS.u1.cov[2, 2] == pytest.approx(0.0183)
    assert MODELS.u2.cov[1, 2] == pytest.approx(0.902 * CM)
    # Sigma2 = Sigma4 = diag(3, 0.1, 0) cm^2.
    for m in (MODELS.u1, MODELS.u2):
        np.testing.assert_allclose(m.robot_cov, np.diag([3 * CM**2, 0.1 * CM**2, 0.0]))


def test_u0_is_eq8_with_small_variance():
    s = TailSystem.paper()
    m = MODELS.model("U0", d=0.2)
    np.testing.assert_allclose(m.mean, [0.2, 0.0, 2 * 0.2 / s.r])
    assert np.sqrt(m.cov[0, 0]) == pytest.approx(0.005)
    # The robot drags 2d from beside the object and reverses d on an arc away from it: the model's robot
    # mean is where the U0 robot path of tailkit.primitives ends, relative to the object's new position.
    from tailkit.command import Command
    from tailkit.primitives import PrimitiveSet

    motions = PrimitiveSet(s, MODELS).motions(Command("U0", 0.0, 1, 0.2), [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0])
    end = motions.robot_end
    np.testing.assert_allclose(m.robot_mean, [end[0] - 0.2, end[1], end[2]], atol=1e-12)
    assert np.hypot(*m.robot_mean[:2]) > s.turning_radius  # it swung away from the object
    assert MODELS.model(Primitive.U0).mean[0] == pytest.approx(s.max_drag_distance)


@settings(max_examples=50, deadline=None)
@given(phi=st.floats(-10, 10), direction=st.sampled_from([1, -1]))
def test_rotation_and_mirror_preserve_distance_and_spread(phi, direction):
    m = MODELS.u1
    mean = m.displacement_mean(phi, direction)
    assert np.hypot(*mean[:2]) == pytest.approx(np.hypot(*m.mean[:2]))
    assert mean[2] == pytest.approx(direction * m.mean[2])
    cov = m.displacement_cov(phi, direction)
    np.testing.assert_allclose(np.linalg.eigvalsh(cov), np.linalg.eigvalsh(m.cov), rtol=1e-9, atol=1e-15)
    assert np.trace(cov[:2, :2]) == pytest.approx(np.trace(m.cov[:2, :2]))


def test_rotation_by_quarter_turn_and_mirror():
    v = frame_to_world([1.0, 2.0, 3.0], np.pi / 2, 1)
    np.testing.assert_allclose(v, [-2.0, 1.0, 3.0], atol=1e-12)
    v = frame_to_world([1.0, 2.0, 3.0], 0.0, -1)
    np.testing.assert_allclose(v, [1.0, -2.0, -3.0])
    cov = covariance_to_world(MODELS.u2.cov, 0.0, -1)
    assert cov[0, 1] == pytest.approx(-MODELS.u2.cov[0, 1])
    assert cov[1, 2] == pytest.approx(MODELS.u2.cov[1, 2])  # both signs flip


@pytest.mark.parametrize("name", ["U1", "U2"])
@pytest.mark.parametrize(("phi", "direction"), [(0.0, 1), (2.0, -1), (-2.6, 1)])
def test_sample_statistics_match_the_model(name, phi, direction):
    m = MODELS.model(name)
    rng = np.random.default_rng(7)
    start = np.array([0.4, -0.3, 0.2])
    x = m.sample(start, phi, 40_000, rng, direction)
    assert x.shape == (40_000, 3)
    assert np.all((x[:, 2] >= -np.pi) & (x[:, 2] < np.pi))
    delta = x - start
    expect = m.displacement_mean(phi, direction)
    delta[:, 2] = expect[2] + wrap_to_pi(delta[:, 2] - expect[2])
    np.testing.assert_allclose(delta.mean(axis=0), expect, atol=4 * np.sqrt(np.diag(m.cov)).max() / 200)
    cov = m.displacement_cov(phi, direction)
    sd = np.sqrt(np.diag(cov))
    # Sampling error of a covariance entry is about sd_i sd_j / sqrt(n) = 0.005 sd_i sd_j here.
    assert np.all(np.abs(np.cov(delta.T) - cov) <= 0.03 * np.outer(sd, sd))


def test_per_particle_phi_is_vectorized():
    m = MODELS.u1
    phi = np.array([0.0, np.pi / 2, np.pi])
    a = m.sample_displacements(phi, 3, np.random.default_rng(3))
    z = np.random.default_rng(3).standard_normal((3, 3))  # (component, draw)
    local = m.mean + z.T @ m.cov_sqrt.T
    np.testing.assert_allclose(a, frame_to_world(local, phi, 1))


def test_same_seed_same_samples():
    a = MODELS.u2.sample([0, 0, 0], 1.0, 100, np.random.default_rng(42))
    b = MODELS.u2.sample([0, 0, 0], 1.0, 100, np.random.default_rng(42))
    np.testing.assert_array_equal(a, b)


def test_robot_poses_relative_to_object():
    m = MODELS.u1
    obj = np.array([[1.0, 2.0, 0.3]])
    r = m.robot_poses(obj, np.pi / 2)
    # Robot mean (0.56 ahead, 0.21 to the right, heading phi) rotated by 90 degrees.
    np.testing.assert_allclose(r[0, :2], [1.0 + 0.21, 2.0 + 0.56], atol=1e-12)
    assert wrap_to_pi(r[0, 2] - np.pi / 2) == pytest.approx(0.0, abs=1e-12)
    noisy = m.robot_poses(np.repeat(obj, 20_000, 0), 0.0, np.random.default_rng(0))
    assert np.std(noisy[:, 0]) == pytest.approx(np.sqrt(3) * CM, rel=0.05)
    assert np.std(noisy[:, 2]) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("name", ["U0", "U1", "U2"])
@pytest.mark.parametrize(("offset", "radius", "angle"), [(0.0, 0.05, 0.2), (0.03, 0.04, np.pi), (0.1, 0.3, 0.5)])
def test_probability_within_matches_monte_carlo(name, offset, radius, angle):
    m = MODELS.model(name)
    start, phi = np.array([0.2, 0.1, -0.5]), 0.7
    target = start + m.displacement_mean(phi, 1) + np.array([offset, -offset, 0.1])
    region = ToleranceRegion(radius, angle)
    p = m.probability_within(start, phi, target, region)
    x = m.sample(start, phi, 200_000, np.random.default_rng(11))
    mc = region.fraction(x, target)
    assert 0.0 <= p <= 1.0
    assert p == pytest.approx(float(mc), abs=4 * np.sqrt(max(mc * (1 - mc), 1e-6) / 200_000) + 1e-4)


def test_tolerance_region_fraction_with_weights():
    region = ToleranceRegion(0.1, 0.5)
    particles = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.4], [0.0, 0.2, 0.0], [0.0, 0.0, 3.0]])
    assert region.contains(particles, [0, 0, 0]).tolist() == [True, True, False, False]
    assert region.fraction(particles, [0, 0, 0]) == pytest.approx(0.5)
    assert region.fraction(particles, [0, 0, 0], weights=[3, 1, 0, 0]) == pytest.approx(1.0)
    # Headings near +pi and -pi are close.
    assert region.contains([[0, 0, np.pi - 0.1]], [0, 0, -np.pi + 0.1]).tolist() == [True]


def test_model_file_round_trip(tmp_path):
    path = save_models(tmp_path / "models.json", MODELS, source="test")
    back = load_models(path)
    for a, b in ((MODELS.u1, back.u1), (MODELS.u2, back.u2), (MODELS.u0.at(), back.u0.at())):
        np.testing.assert_allclose(a.mean, b.mean)
        np.testing.assert_allclose(a.cov, b.cov)
        np.testing.assert_allclose(a.robot_mean, b.robot_mean)
    assert json.loads(path.read_text())["length_unit"] == "m"


def test_replace_with_fitted_model():
    new = GaussianMotionModel([0.2, 0, 3], np.eye(3) * 1e-3, [0.5, 0, 0], np.zeros((3, 3)), name="U1")
    assert MODELS.replace("U1", new).u1 is new
    with pytest.raises(TailkitError, match="U0's model must be a PulleyDragModel"):
        MODELS.replace("U0", new)
    # A fitted U0: mean = offset + gain * d; its robot mean follows the robot's path (u0_robot_offset).
    u0 = PulleyDragModel(
        MODELS.u0.system, np.eye(3) * 1e-4, np.eye(3) * 1e-4, gain=[0.5, -0.1, 10.0], offset=[-0.1, 0.0, 0.5]
    )
    models = MODELS.replace("U0", u0)
    np.testing.assert_allclose(models.model("U0", 0.2).mean, [0.0, -0.02, 2.5])
    np.testing.assert_allclose(models.model("U0", 0.2).cov, np.eye(3) * 1e-4)
    off = u0_robot_offset(MODELS.u0.system, 0.2)[0]
    np.testing.assert_allclose(models.model("U0", 0.2).robot_mean, off - [0.0, -0.02, 0.0])
    with pytest.raises(TailkitError, match="give the gain too"):
        PulleyDragModel(MODELS.u0.system, np.eye(3), np.eye(3), offset=[0.0, 0.0, 0.0])


def test_bad_inputs_have_clear_errors(tmp_path):
    rng = np.random.default_rng(0)
    with pytest.raises(TailkitError, match=r"direction must be \+1"):
        MODELS.u1.sample([0, 0, 0], 0.0, 5, rng, direction=0)
    with pytest.raises(TailkitError, match="shape"):
        MODELS.u1.sample([0, 0], 0.0, 5, rng)
    with pytest.raises(TailkitError, match="NaN"):
        MODELS.u1.sample([0, np.nan, 0], 0.0, 5, rng)
    with pytest.raises(TailkitError, match="positive integer"):
        MODELS.u1.sample([0, 0, 0], 0.0, 0, rng)
    with pytest.raises(TailkitError, match="numpy.random.Generator"):
        MODELS.u1.sample([0, 0, 0], 0.0, 3, 42)
    with pytest.raises(TailkitError, match="unknown primitive 'U3'"):
        MODELS.model("U3")
    with pytest.raises(TailkitError, match="radius must be > 0"):
        ToleranceRegion(0.0)
    with pytest.raises(TailkitError, match="target must be a pose"):
        ToleranceRegion(0.1).fraction(np.zeros((4, 3)), 0.0)
    with pytest.raises(TailkitError, match=r"angle must lie in \(0, pi\]"):
        ToleranceRegion(0.1, 4.0)
    with pytest.raises(ModelDataError, match="degenerate"):
        GaussianMotionModel([0, 0, 0], np.diag([1.0, 1.0, 0.0]), [0, 0, 0], np.eye(3))
    with pytest.raises(ModelDataError, match="symmetric"):
        GaussianMotionModel([0, 0, 0], [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]], [0, 0, 0], np.eye(3))
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "tailkit.motion_models/1", "length_unit": "inch", "angle_unit": "rad"}))
    with pytest.raises(ModelDataError, match="length_unit must be one of"):
        load_models(bad)
    with pytest.raises(ModelDataError, match="cannot read"):
        load_models(tmp_path / "missing.json")
