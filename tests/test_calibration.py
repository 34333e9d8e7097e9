"""Fitting Gaussian motion models from recorded runs (Appendix A protocol)."""

import numpy as np
import pytest

from tailkit import ModelDataError
from tailkit.angles import wrap_to_pi
from tailkit.calibration import RecordedRuns, append_run, fit_gaussian, read_runs, write_runs
from tailkit.motion_models import MotionModels, Primitive, to_model_frame

MODELS = MotionModels.paper()


@pytest.mark.parametrize("name", ["U1", "U2"])
def test_fit_recovers_the_paper_models(name):
    m = MODELS.model(name)
    x = m.sample_displacements(0.0, 50_000, np.random.default_rng(5))
    fit = fit_gaussian(x)
    sd = np.sqrt(np.diag(m.cov))
    np.testing.assert_allclose(fit.mean, m.mean, atol=float(sd.max()) * 0.03)
    np.testing.assert_allclose(fit.cov, m.cov, rtol=0.05, atol=0.03 * float(np.outer(sd, sd).max()))
    assert fit.n == 50_000


def test_fit_handles_wrapped_headings():
    m = MODELS.u1
    x = m.sample_displacements(0.0, 20_000, np.random.default_rng(1))
    wrapped = x.copy()
    wrapped[:, 2] = wrap_to_pi(x[:, 2])  # 4.9 rad is recorded as -1.38 rad
    a, b = fit_gaussian(x), fit_gaussian(wrapped)
    assert a.mean[2] == pytest.approx(4.899, abs=0.01)
    assert wrap_to_pi(a.mean[2] - b.mean[2]) == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(a.cov, b.cov, rtol=1e-9)
    # A cloud straddling +-pi: the naive mean would be near 0 with a huge variance.
    rng = np.random.default_rng(2)
    th = wrap_to_pi(np.pi + 0.05 * rng.standard_normal(500))
    f = fit_gaussian(np.column_stack([rng.normal(size=500), rng.normal(size=500), th]))
    assert abs(wrap_to_pi(f.mean[2] - np.pi)) < 0.01
    assert f.cov[2, 2] == pytest.approx(0.0025, rel=0.15)


def test_fit_checks():
    rng = np.random.default_rng(0)
    with pytest.raises(ModelDataError, match="too few"):
        fit_gaussian(rng.normal(size=(5, 3)))
    with pytest.raises(ModelDataError, match="shape"):
        fit_gaussian(rng.normal(size=(30, 2)))
    x = rng.normal(size=(30, 3))
    x[4, 1] = np.nan
    with pytest.raises(ModelDataError, match=r"NaN or infinite values in run\(s\) \[4\]"):
        fit_gaussian(x)
    line = np.outer(np.linspace(0, 1, 30), [1.0, 2.0, 0.5])
    with pytest.raises(ModelDataError, match="degenerate"):
        fit_gaussian(line)


def test_model_frame_round_trip():
    rng = np.random.default_rng(3)
    local = rng.normal(size=(50, 3))
    phi = rng.uniform(-np.pi, np.pi, 50)
    direction = rng.choice([1, -1], 50)
    from tailkit.motion_models import frame_to_world

    np.testing.assert_allclose(to_model_frame(frame_to_world(local, phi, direction), phi, direction), local)


def _runs(n, seed=0):
    rng = np.random.default_rng(seed)
    obj = MODELS.u2.sample_displacements(0.0, n, rng)
    rob = MODELS.u2.robot_mean + rng.normal(scale=0.01, size=(n, 3))
    return RecordedRuns(Primitive.U2, obj, rob, source="synthetic")


def test_runs_file_round_trip_and_fit(tmp_path):
    runs = _runs(40)
    path = write_runs(tmp_path / "u2.csv", runs)
    text = path.read_text()
    assert "# units: m, m, rad" in text and "# primitive: U2" in text
    back = read_runs(path)
    np.testing.assert_array_equal(back.object_delta, runs.object_delta)
    np.testing.assert_array_equal(back.robot_relative, runs.robot_relative)
    model = back.fit()
    assert model.name == "U2" and "40 recorded runs" in model.source
    assert np.linalg.norm(model.mean[:2] - MODELS.u2.mean[:2]) < 0.08
    # The fitted model plugs into the planner's model set.
    assert MODELS.replace("U2", model).u2 is model


def test_append_keeps_earlier_runs(tmp_path):
    path = tmp_path / "u1.csv"
    runs = _runs(12, seed=4)
    for o, r in zip(runs.object_delta[:7], runs.robot_relative[:7], strict=True):
        append_run(path, "U2", o, r, source="sim")
    # A run interrupted before it finished writes nothing; the file still reads back whole.
    with pytest.raises(ModelDataError):
        append_run(path, "U2", [0.1, 0.2], [0, 0, 0])
    back = read_runs(path)
    assert len(back) == 7
    np.testing.assert_array_equal(back.object_delta, runs.object_delta[:7])
    with pytest.raises(ModelDataError, match="records U2 runs"):
        append_run(path, "U1", [0.1, 0, 1], [0, 0, 0])


def test_bad_run_files(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("dx_m,dy_m\n1,2\n")
    with pytest.raises(ModelDataError, match="header"):
        read_runs(p)
    with pytest.raises(ModelDataError, match="cannot read"):
        read_runs(tmp_path / "none.csv")
    with pytest.raises(ModelDataError, match="same n"):
        RecordedRuns("U1", np.zeros((3, 3)), np.zeros((2, 3)))


def test_runs_must_be_n_by_3_and_rows_6_values(tmp_path):
    with pytest.raises(ModelDataError, match="same n"):
        RecordedRuns("U1", np.zeros((3, 20)), np.zeros((3, 20)))  # transposed, not (n, 3)
    path = write_runs(tmp_path / "r.csv", _runs(3))
    path.write_text(path.read_text() + "1,2,3\n")
    with pytest.raises(ModelDataError, match="data row 4 has 3 values"):
        read_runs(path)


def test_u0_fit_recovers_offset_and_gain_and_the_d_column_round_trips(tmp_path):
    """U0 runs at several drag distances: the fit is offset + gain * d, with the residual covariance."""
    from tailkit.calibration import fit_drag_model
    from tailkit.robot_geometry import u0_robot_offset
    from tailkit.system import TailSystem

    system = TailSystem.paper()
    rng = np.random.default_rng(3)
    d = rng.uniform(0.05, system.max_drag_distance, 200)
    offset, gain = np.array([-0.1, 0.02, 0.4]), np.array([0.8, -0.3, 12.0])
    noise = rng.normal(0.0, [0.01, 0.005, 0.1], (200, 3))
    obj = offset + d[:, None] * gain + noise
    rob = u0_robot_offset(system, d) - np.column_stack([obj[:, :2], np.zeros(200)])
    path = tmp_path / "u0.csv"
    for o, r, dd in zip(obj, rob, d, strict=True):
        append_run(path, "U0", o, r, source="synthetic", d=dd)
    runs = read_runs(path)
    np.testing.assert_array_equal(runs.d, d)
    assert [ln for ln in path.read_text().splitlines() if not ln.startswith("#")][0].endswith(",d_m")
    model = fit_drag_model(runs, system)
    assert np.all(np.abs(model.offset - offset) < [0.006, 0.003, 0.06])  # about 2 standard errors
    assert np.all(np.abs(model.gain - gain) < [0.04, 0.02, 0.4])  # about 2 standard errors
    np.testing.assert_allclose(np.sqrt(np.diag(model.noise_cov)), [0.01, 0.005, 0.1], rtol=0.15)
    with pytest.raises(ModelDataError, match="have a d_m column"):
        append_run(path, "U0", obj[0], rob[0])
    with pytest.raises(ModelDataError, match="only U0 runs"):
        append_run(tmp_path / "u1.csv", "U1", obj[0], rob[0], d=0.1)
    with pytest.raises(ModelDataError, match="drag distance"):
        fit_drag_model(RecordedRuns("U0", obj, rob), system)
