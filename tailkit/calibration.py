"""Recorded runs and Gaussian fitting (the protocol of Kim & Shell, Appendix A).

A run is one execution of a primitive with phi = 0 from the object at (0, 0, 0): it yields the object's
pose change (dx, dy, dtheta) and the robot's final pose relative to the object's new position, both in
the model frame of `tailkit.motion_models`. Runs recorded at another phi or direction are mapped into that
frame with `to_model_frame` first.

Files are plain CSV with a commented header (units, primitive, object shape, source); a file without a
``# shape:`` line (written before other shapes were calibrated) holds runs of the cylinder. `append_run`
writes one run in one write call, flushed and fsynced, so a calibration that crashes or is interrupted keeps every run
recorded before. A write cut short (a full disk, a crash mid-write) leaves at most a torn final row, a
last line without its newline: `read_runs` reports it (`TornRowWarning`) and leaves it out, and the next
`append_run` drops it from the file before appending, so resuming loses nothing else. A run that is not
finite is refused when it is recorded, and with a ``system`` given, runs whose sizes are implausible for
it (`tailkit.motion_models.scale_problem`: a file in cm labelled m) are refused on reading and recording.

What a file claims is checked wherever it is used: `read_runs` refuses a row that is not finite (naming
the file and the row) and, given the ``primitive`` it is read for, a file of another primitive;
`append_run` refuses a run of another primitive, shape or source (the source names the physical setup).
A file whose first write was cut short inside its header holds no run; `drop_torn_row` empties it, so the
next append writes the header again.

Angles: dtheta may be recorded unwrapped (total rotation, e.g. 4.9 rad) or wrapped to [-pi, pi). The fit
treats it as circular: deviations are taken about the circular mean, and the mean is reported in the 2*pi
window nearest the arithmetic mean of the recorded values, so both recordings give the same model.
"""

from __future__ import annotations

import csv
import io
import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from tailkit.angles import TWO_PI, wrap_to_pi
from tailkit.errors import ModelDataError, TailkitError
from tailkit.motion_models import (
    SCALE_HINT,
    GaussianMotionModel,
    MotionModels,
    Primitive,
    PulleyDragModel,
    scale_problem,
)
from tailkit.robot_geometry import u0_robot_offset
from tailkit.shapes import check_shape
from tailkit.storage import atomic_write, cut_torn_line
from tailkit.system import TailSystem
from tailkit.validation import FloatArray

RUN_COLUMNS = ("dx_m", "dy_m", "dtheta_rad", "robot_dx_m", "robot_dy_m", "robot_dtheta_rad")
#: The extra column of U0 runs: the commanded drag distance d (m).
DRAG_COLUMN = "d_m"
#: Smallest number of runs `fit_gaussian` accepts by default (the paper recorded "over 20").
MIN_RUNS = 10


class TornRowWarning(UserWarning):
    """A run file ends in a row without its newline: a write cut short. The row is left out."""


@dataclass(frozen=True)
class GaussianFit:
    """Mean (3,) and covariance (3, 3) of pose changes in (m, m, rad), and the number of runs used."""

    mean: FloatArray
    cov: FloatArray
    n: int


def _check_runs(samples: ArrayLike, name: str, min_runs: int) -> FloatArray:
    x = np.asarray(samples, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ModelDataError(f"{name} must be an (n, 3) array of pose changes (m, m, rad), got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        bad = np.flatnonzero(~np.all(np.isfinite(x), axis=1))
        raise ModelDataError(f"{name} has NaN or infinite values in run(s) {bad.tolist()}")
    if len(x) < min_runs:
        raise ModelDataError(f"{name}: {len(x)} runs are too few to fit a 3-D Gaussian; need at least {min_runs}")
    return x


def fit_gaussian(samples: ArrayLike, min_runs: int = MIN_RUNS, definite: bool = True) -> GaussianFit:
    """Fit mean and (unbiased) covariance to pose changes (n, 3), the heading treated as circular.

    Raises ModelDataError for a wrong shape, NaN, fewer than ``min_runs`` runs, or (with ``definite``) a
    degenerate covariance, e.g. runs that all lie on a line.
    """
    x = _check_runs(samples, "samples", max(int(min_runs), 4))
    theta = x[:, 2]
    circ = np.arctan2(np.sin(theta).mean(), np.cos(theta).mean())
    # Put the circular mean in the 2*pi window nearest the arithmetic mean (keeps 4.9 rad as 4.9 rad).
    circ += TWO_PI * np.round((theta.mean() - circ) / TWO_PI)
    dev = x - np.array([x[:, 0].mean(), x[:, 1].mean(), circ])
    dev[:, 2] = wrap_to_pi(dev[:, 2])
    mean = np.array([x[:, 0].mean(), x[:, 1].mean(), circ + dev[:, 2].mean()])
    dev[:, 2] -= dev[:, 2].mean()
    cov = dev.T @ dev / (len(x) - 1)
    w = np.linalg.eigvalsh(cov)
    if definite and w[0] <= 1e-10 * max(w[-1], 1e-300):
        raise ModelDataError(
            f"the runs give a degenerate covariance (eigenvalues {w.tolist()}): they do not spread in all "
            "three of dx, dy, dtheta; record more varied runs"
        )
    return GaussianFit(mean, cov, len(x))


@dataclass(frozen=True, eq=False)
class RecordedRuns:
    """Runs of one primitive in the model frame.

    Attributes:
        primitive: which primitive was run.
        object_delta: (n, 3) object pose changes (m, m, rad).
        robot_relative: (n, 3) robot pose relative to the object's new position (m, m, rad).
        source: free text (who, where, simulated or real).
        d: (n,) commanded drag distances of U0 runs (m), or None.
        shape: the object that was moved (`tailkit.shapes.OBJECT_SHAPES`).
    """

    primitive: Primitive
    object_delta: FloatArray
    robot_relative: FloatArray
    source: str = ""
    d: FloatArray | None = None
    shape: str = "cylinder"

    def __post_init__(self) -> None:
        object.__setattr__(self, "primitive", Primitive.parse(self.primitive))
        check_shape(self.shape)
        obj = np.asarray(self.object_delta, dtype=float)
        rob = np.asarray(self.robot_relative, dtype=float)
        obj, rob = (a.reshape(1, 3) if a.shape == (3,) else a.reshape(0, 3) if a.size == 0 else a for a in (obj, rob))
        if obj.shape != rob.shape or obj.ndim != 2 or obj.shape[1] != 3:
            raise ModelDataError(
                f"object_delta {obj.shape} and robot_relative {rob.shape} must both be (n, 3) with the same n"
            )
        object.__setattr__(self, "object_delta", obj)
        object.__setattr__(self, "robot_relative", rob)
        if self.d is not None:
            d = np.asarray(self.d, dtype=float).reshape(-1)
            if self.primitive is not Primitive.U0 or d.shape != (len(obj),) or not np.all(np.isfinite(d) & (d > 0)):
                raise ModelDataError(f"d must be {len(obj)} positive drag distances (m) of U0 runs, got {self.d!r}")
            object.__setattr__(self, "d", d)

    def __len__(self) -> int:
        return len(self.object_delta)

    def first(self, n: int) -> RecordedRuns:
        """The first ``n`` runs (all of them if there are fewer): run k of a calibration is always the same."""
        d = None if self.d is None else self.d[:n]
        return RecordedRuns(self.primitive, self.object_delta[:n], self.robot_relative[:n], self.source, d, self.shape)

    def fit(self, min_runs: int = MIN_RUNS) -> GaussianMotionModel:
        """Fit the primitive's Gaussian model (Eq. 9/10): object change and robot relative pose."""
        obj = fit_gaussian(self.object_delta, min_runs)
        # The robot's heading error may be exactly zero (as in the paper's Sigma2), so only PSD is required.
        rob = fit_gaussian(self.robot_relative, min_runs, definite=False)
        return GaussianMotionModel(
            obj.mean,
            obj.cov,
            rob.mean,
            rob.cov,
            name=self.primitive.name,
            source=f"fitted from {len(self)} recorded runs" + (f" ({self.source})" if self.source else ""),
        )


def _header(primitive: Primitive, source: str, with_d: bool, shape: str) -> str:
    columns = RUN_COLUMNS + ((DRAG_COLUMN,) if with_d else ())
    return (
        "# tailkit recorded runs, format tailkit.runs/1\n"
        f"# primitive: {primitive.name}\n"
        f"# shape: {shape}\n"
        f"# source: {source.replace(chr(10), ' ')}\n"
        "# frame: model frame (phi = 0, direction +1); robot pose relative to the object's new position\n"
        "# units: m, m, rad\n" + ",".join(columns) + "\n"
    )


def _row(object_delta: ArrayLike, robot_relative: ArrayLike, d: float | None = None) -> str:
    try:
        vals = np.concatenate(
            [np.asarray(object_delta, dtype=float).ravel(), np.asarray(robot_relative, dtype=float).ravel()]
        )
    except (TypeError, ValueError) as exc:
        raise ModelDataError(
            f"a run is 3 object and 3 robot numbers, got {object_delta!r}, {robot_relative!r}"
        ) from exc
    if vals.shape != (6,):
        raise ModelDataError(f"a run needs 3 object and 3 robot values, got {vals.size} values")
    if not np.all(np.isfinite(vals)):
        raise ModelDataError(f"a run must be finite numbers; got NaN or infinity in {vals.tolist()}")
    if d is not None:
        try:
            dd = float(d)
        except (TypeError, ValueError):
            dd = np.nan
        if not (np.isfinite(dd) and dd > 0):
            raise ModelDataError(f"d (a U0 run's drag distance) must be a finite number > 0 m, got {d!r}")
        vals = np.r_[vals, dd]
    return ",".join(repr(float(v)) for v in vals) + "\n"


def _check_scale(runs: RecordedRuns, system: TailSystem, where: str) -> None:
    """Refuse runs whose sizes are implausible for ``system`` (see the module docstring)."""
    for i in range(len(runs)):
        obj, rob = runs.object_delta[i], runs.robot_relative[i]
        problem = scale_problem(system, [np.hypot(*obj[:2]), np.hypot(*rob[:2])], [obj[2]])
        if problem:
            raise ModelDataError(f"{where}: run {i + 1} moves by {problem}; the header says m: {SCALE_HINT}")


def drop_torn_row(path: str | os.PathLike) -> str | None:
    """Cut a torn final row (no newline, see the module docstring) from a run file; returns it, or None.

    A file left holding a cut header and no run (its first write was cut short) is emptied.
    """
    torn = cut_torn_line(path)
    if torn is not None:
        text = torn.decode("utf-8", "replace")
        warnings.warn(f"{path}: dropped a torn final row (a write cut short): {text!r}", TornRowWarning, stacklevel=2)
    path = Path(path)
    if path.exists() and path.stat().st_size and _torn_header(path.read_bytes()):
        with open(path, "rb+") as fh:
            fh.truncate(0)
            os.fsync(fh.fileno())
        warnings.warn(f"{path}: its header was cut short and it holds no run; emptied", TornRowWarning, stacklevel=2)
    return None if torn is None else text


def _torn_header(data: bytes) -> bool:
    """Whether ``data`` is a run file's header cut short: comment lines (and at most the column header
    line) without every header field, and no data row."""
    lines = data.decode("utf-8", "replace").splitlines()
    comments = [line for line in lines if line.startswith("#")]
    rest = [line for line in lines if not line.startswith("#") and line.strip()]
    complete = any(line.startswith("# units:") for line in comments)
    return bool(comments) and lines[0].startswith("# tailkit recorded runs") and not rest and not complete


def write_runs(path: str | os.PathLike, runs: RecordedRuns) -> Path:
    """Write all runs to a CSV file, replacing it atomically (`tailkit.storage.atomic_write`)."""
    ds = [None] * len(runs) if runs.d is None else runs.d
    body = "".join(_row(o, r, d) for o, r, d in zip(runs.object_delta, runs.robot_relative, ds, strict=True))
    return atomic_write(path, _header(runs.primitive, runs.source, runs.d is not None, runs.shape) + body)


def append_run(
    path: str | os.PathLike,
    primitive: Primitive | int | str,
    object_delta: ArrayLike,
    robot_relative: ArrayLike,
    source: str = "",
    d: float | None = None,
    system: TailSystem | None = None,
    shape: str = "cylinder",
) -> Path:
    """Append one run to a CSV file, writing the header if the file is new, in one write call, fsynced.

    ``d`` is a U0 run's commanded drag distance (m); a file records it for all its runs or for none.
    ``shape`` is the object moved; a file holds runs of one shape. A torn final row already in the file
    is dropped first (`drop_torn_row`). The run must be finite and, with ``system``, of plausible size
    for it (see the module docstring); else ModelDataError and the file is left as it was.
    """
    path = Path(path)
    p = Primitive.parse(primitive)
    check_shape(shape)
    if d is not None and p is not Primitive.U0:
        raise ModelDataError(f"only U0 runs have a drag distance d; got d={d!r} for a {p.name} run")
    row = _row(object_delta, robot_relative, d)
    if system is not None:
        _check_scale(
            RecordedRuns(p, np.asarray(object_delta, float), np.asarray(robot_relative, float)),
            system,
            f"a {p.name} run for {path}",
        )
    if path.exists() and path.stat().st_size > 0:
        drop_torn_row(path)
        existing = read_runs(path, system)
        if existing.primitive is not p:
            raise ModelDataError(f"{path} records {existing.primitive.name} runs; cannot append a {p.name} run")
        if source and existing.source != source.replace(chr(10), " "):
            raise ModelDataError(
                f"{path} records runs of {existing.source!r}; cannot append a run of {source!r} (another setup or "
                "calibration: use another file)"
            )
        if existing.shape != shape:
            raise ModelDataError(f"{path} records runs of the {existing.shape}; cannot append a run of the {shape}")
        if (existing.d is not None) != (d is not None):
            raise ModelDataError(f"{path}: its runs {'have' if existing.d is not None else 'lack'} a d_m column")
        text = row
    else:
        path.parent.mkdir(parents=True, exist_ok=True)
        text = _header(p, source, d is not None, shape) + row
    data = text.encode("utf-8")
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        # One write: a failure leaves at most a torn last row, which the next append drops.
        written = os.write(fd, data)
        if written != len(data):
            raise OSError(f"only {written} of {len(data)} bytes of a run were written to {path} (disk full?)")
        os.fsync(fd)
    finally:
        os.close(fd)
    return path


def read_runs(
    path: str | os.PathLike, system: TailSystem | None = None, primitive: Primitive | int | str | None = None
) -> RecordedRuns:
    """Read a CSV of recorded runs (as written by `write_runs` / `append_run`).

    A torn final row (no newline) is left out with a `TornRowWarning`. A row that is not finite is refused
    (ModelDataError naming the file and the row). With ``system``, runs of implausible size for it are
    refused (ModelDataError naming the likely unit error); with ``primitive``, a file of another primitive.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelDataError(f"cannot read recorded runs {path}: {exc}") from exc
    if text and not text.endswith("\n"):
        keep = text.rfind("\n") + 1
        warnings.warn(
            f"{path}: its final row {text[keep:]!r} is torn (no newline: a write cut short); it is left out "
            "(the next append_run or calibrate drops it from the file)",
            TornRowWarning,
            stacklevel=2,
        )
        text = text[:keep]
    meta: dict[str, str] = {}
    lines = []
    for line in text.splitlines():
        if line.startswith("#"):
            key, _, value = line[1:].partition(":")
            meta[key.strip()] = value.strip()
        elif line.strip():
            lines.append(line)
    if "primitive" not in meta or meta.get("units") != "m, m, rad":
        raise ModelDataError(f"{path}: missing '# primitive:' or '# units: m, m, rad' header line")
    reader = csv.reader(io.StringIO("\n".join(lines)))
    header = next(reader, None)
    allowed = (RUN_COLUMNS, RUN_COLUMNS + (DRAG_COLUMN,))
    if header is None or tuple(header) not in allowed:
        raise ModelDataError(
            f"{path}: column header must be {','.join(RUN_COLUMNS)} (U0: plus {DRAG_COLUMN}), got {header}"
        )
    k = len(header)
    rows = list(reader)
    for i, row in enumerate(rows, start=1):
        if len(row) != k:
            raise ModelDataError(f"{path}: data row {i} has {len(row)} values; a run has {k} ({','.join(header)})")
    try:
        values = np.array([[float(v) for v in row] for row in rows], dtype=float).reshape(-1, k)
    except ValueError as exc:
        raise ModelDataError(f"{path}: a row is not {k} numbers ({exc})") from exc
    bad = np.flatnonzero(~np.all(np.isfinite(values), axis=1))
    if bad.size:
        raise ModelDataError(
            f"{path}: data row {int(bad[0]) + 1} is not finite (NaN or infinity; {bad.size} rows in all); a run is "
            "finite numbers"
        )
    if primitive is not None and Primitive.parse(meta["primitive"]) is not Primitive.parse(primitive):
        raise ModelDataError(
            f"{path} records {meta['primitive']} runs (its '# primitive:' line); it is read as the "
            f"{Primitive.parse(primitive).name} runs"
        )
    d = values[:, 6] if k == 7 else None
    shape = meta.get("shape", "cylinder")
    try:
        check_shape(shape)
    except TailkitError as exc:
        raise ModelDataError(f"{path}: {exc}") from None
    runs = RecordedRuns(
        Primitive.parse(meta["primitive"]), values[:, :3], values[:, 3:6], meta.get("source", ""), d, shape
    )
    if system is not None:
        _check_scale(runs, system, str(path))
    return runs


def fit_drag_model(runs: RecordedRuns, system: TailSystem, min_runs: int = MIN_RUNS) -> PulleyDragModel:
    """The U0 model of runs at several drag distances: mean pose change = offset + gain * d (least squares).

    The wrap before the drag moves the object too, so the fit keeps an offset; with runs all at one d the
    mean is taken as proportional to d (no offset). The covariance of the residuals is the model's noise,
    the same for every d. The robot's path is fixed by d, so its mean pose follows from the object's
    (`tailkit.motion_models.PulleyDragModel`); its covariance is that of the recorded residuals.
    """
    if runs.primitive is not Primitive.U0 or runs.d is None:
        raise ModelDataError("fit_drag_model needs U0 runs recorded with their drag distance d (column d_m)")
    obj = _check_runs(runs.object_delta, "object_delta", max(int(min_runs), 4))
    d = runs.d
    if np.ptp(d) <= 1e-9 * max(d.max(), 1.0):
        offset, gain = np.zeros(3), obj.mean(axis=0) / d[0]
    else:
        A = np.column_stack([np.ones_like(d), d])
        (offset, gain), *_ = np.linalg.lstsq(A, obj, rcond=None)
    res = obj - (offset + d[:, None] * gain)
    noise = res.T @ res / (len(d) - 2)
    rob_res = runs.robot_relative - (u0_robot_offset(system, d) - np.column_stack([obj[:, :2] - res[:, :2], 0 * d]))
    robot_cov = rob_res.T @ rob_res / (len(d) - 2)
    note = f"fitted from {len(d)} recorded runs at d in [{d.min():.3f}, {d.max():.3f}] m" + (
        f" ({runs.source})" if runs.source else ""
    )
    return PulleyDragModel(system, noise, robot_cov, source=note, gain=gain, offset=offset)


def model_summary(models: MotionModels, d: float | None = None) -> dict[str, dict[str, list[float]]]:
    """JSON-ready means of a model set, by primitive: ``mean`` object pose change (dx, dy m, dtheta rad) in
    the model frame, its standard deviations ``sd``, and the robot's ``robot_mean`` relative to the object.
    U0 is taken at drag distance d (m; default (L - L_min) / 2)."""
    out = {}
    for p in Primitive:
        g = models.model(p, d)
        out[p.name] = {
            "mean": g.mean.tolist(),
            "sd": np.sqrt(np.diag(g.cov)).tolist(),
            "robot_mean": g.robot_mean.tolist(),
        }
    return out


def model_table(models: Mapping[str, MotionModels], d: float | None = None) -> str:
    """Side-by-side text table of model sets (e.g. fitted beside the paper's Appendix A).

    One row per primitive and model set: `model_summary`'s numbers (the mean object pose change, dx, dy in
    m, dtheta in rad, in the model frame, its standard deviations, and the robot's mean pose relative to
    the object). U0 is shown at drag distance d (m; default (L - L_min) / 2).
    """
    head = (
        f"{'':4s}{'models':>12s} {'dx':>7s} {'dy':>7s} {'dth':>7s}   {'sd dx':>6s} {'sd dy':>6s} {'sd dth':>6s}"
        f"   {'robot x':>7s} {'robot y':>7s}"
    )
    rows = [head]
    summaries = {name: model_summary(m, d) for name, m in models.items()}
    for p in Primitive:
        for name, s in summaries.items():
            (mx, my, mt), (sx, sy, st), (rx, ry, _) = s[p.name]["mean"], s[p.name]["sd"], s[p.name]["robot_mean"]
            rows.append(
                f"{p.name:4s}{name:>12s} {mx:7.3f} {my:7.3f} {mt:7.2f}   {sx:6.3f} {sy:6.3f} {st:6.2f}   "
                f"{rx:7.3f} {ry:7.3f}"
            )
    return "\n".join(rows)
