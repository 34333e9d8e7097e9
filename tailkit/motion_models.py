"""Motion models of the three primitives (Kim & Shell, Eqs. 8-10, Appendix A).

Each model predicts the object's pose change for one primitive executed in direction ``phi`` (rad) with a
rotation ``direction`` (+1 counterclockwise, -1 clockwise), and the robot's pose once it has stopped (for
U0 where the robot's path leaves it, `tailkit.robot_geometry.u0_robot_offset`):

* U0, quasi-static pulley drag: deterministic (Eq. 8) with a small added variance (`PulleyDragModel`);
* U1, stick-slip drag, and U2, high-speed strike: Gaussians fitted from runs (`GaussianMotionModel`).

Model frame. Means and covariances are stored for phi = 0 and direction +1, as the paper measured them
(Fig. 13). Direction -1 is the mirror image about the drag axis (dy and dtheta change sign); phi then
rotates the translation and its covariance. A robot mean (ahead, left, heading offset) is the robot's
pose relative to the object's new position in that same frame; its heading is phi plus the offset.

Model files (``data/*.json``) carry their length unit (m or cm) and source; `load_models` converts to SI.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtr

from tailkit.angles import TWO_PI, wrap_to_pi
from tailkit.datafiles import data_file
from tailkit.errors import ModelDataError, TailkitError
from tailkit.pulley import check_drag_distance, u0_displacement
from tailkit.robot_geometry import u0_robot_offset
from tailkit.shapes import check_shape
from tailkit.storage import json_numbers, read_json, write_json
from tailkit.system import TailSystem
from tailkit.validation import FloatArray, generator

MODEL_FORMAT = "tailkit.motion_models/1"


class Primitive(IntEnum):
    """The three motion primitives of the paper."""

    U0 = 0  #: quasi-static pulley drag, deterministic
    U1 = 1  #: drag through stick-slip until the object stops, stochastic
    U2 = 2  #: high-speed strike with the stiffened tail, stochastic

    @classmethod
    def parse(cls, value: Primitive | int | str) -> Primitive:
        """Accept a Primitive, its index (0-2) or its name ('U0', 'u1', ...)."""
        if isinstance(value, str):
            try:
                return cls[value.strip().upper()]
            except KeyError:
                pass
        elif isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            if int(value) in (0, 1, 2):
                return cls(int(value))
        raise TailkitError(f"unknown primitive {value!r}; allowed: U0, U1, U2 (or 0, 1, 2)")


def check_direction(direction: ArrayLike) -> FloatArray:
    """Validate rotation directions (+1 counterclockwise, -1 clockwise); returns them as floats."""
    d = np.asarray(direction)
    if d.dtype == bool or not np.all((d == 1) | (d == -1)):
        raise TailkitError(f"direction must be +1 (counterclockwise) or -1 (clockwise), got {direction!r}")
    return d.astype(float)


def _as_pose(state: ArrayLike, name: str) -> FloatArray:
    s = np.asarray(state)
    # float32 particle arrays stay float32: converting a tree's particles would copy hundreds of MB.
    if s.dtype.kind != "f":
        s = s.astype(float)
    if s.shape[-1:] != (3,):
        raise TailkitError(f"{name} must be a pose (x, y, theta) or an array of shape (n, 3), got shape {s.shape}")
    if not np.all(np.isfinite(s)):
        raise TailkitError(f"{name} contains NaN or infinity: {state!r}")
    return s


def _as_phi(phi: ArrayLike) -> FloatArray:
    p = np.asarray(phi, dtype=float)
    if not np.all(np.isfinite(p)):
        raise TailkitError(f"phi must be finite angles in rad, got {phi!r}")
    return p


def frame_to_world(local: ArrayLike, phi: ArrayLike, direction: ArrayLike = 1) -> FloatArray:
    """Map pose changes from the model frame (phi = 0, direction +1) to the world.

    Args:
        local: (..., 3) changes (dx, dy, dtheta) in m, m, rad.
        phi: drag direction (rad), broadcast against ``local[..., 0]``.
        direction: +1 or -1, broadcast likewise; -1 mirrors dy and dtheta.
    Returns:
        (..., 3) world-frame changes.
    """
    v = np.asarray(local, dtype=float)
    return _to_world(v[..., 0], v[..., 1], v[..., 2], _as_phi(phi), check_direction(direction))


def _to_world(dx: FloatArray, dy: FloatArray, dth: FloatArray, phi: FloatArray, sign: FloatArray) -> FloatArray:
    """`frame_to_world` on component arrays (validated), stacked to (..., 3)."""
    c, s = np.cos(phi), np.sin(phi)
    dy, dth = sign * dy, sign * dth
    return np.stack(np.broadcast_arrays(c * dx - s * dy, s * dx + c * dy, dth), axis=-1)


def to_model_frame(world_delta: ArrayLike, phi: ArrayLike, direction: ArrayLike = 1) -> FloatArray:
    """Inverse of `frame_to_world`: world-frame pose changes (n, 3) of runs at phi, direction -> model frame."""
    sign = check_direction(direction)
    local = frame_to_world(world_delta, -np.asarray(phi, dtype=float), 1)
    local[..., 1] *= sign
    local[..., 2] *= sign
    return local


def aim(local_mean: ArrayLike, direction: ArrayLike, start_xy: ArrayLike, target_xy: ArrayLike) -> FloatArray:
    """Drag direction phi (rad) that sends an object at ``start_xy`` (..., 2) towards ``target_xy`` (..., 2).

    The mean displacement ``local_mean`` (..., 3) of the model frame drifts sideways (U1 and U2 do not move
    straight along phi), so phi is the bearing to the target minus that drift angle, mirrored for
    ``direction`` -1. This is how the adjustable planner re-aims (Alg. 2 line 7; Sec. VI-B).
    """
    local = np.asarray(local_mean, dtype=float)
    sign = check_direction(direction)
    to = np.asarray(target_xy, dtype=float) - np.asarray(start_xy, dtype=float)
    drift = np.arctan2(sign * local[..., 1], local[..., 0])
    return np.arctan2(to[..., 1], to[..., 0]) - drift


def covariance_to_world(cov: ArrayLike, phi: ArrayLike, direction: ArrayLike = 1) -> FloatArray:
    """Rotate (and mirror) a model-frame covariance (3, 3) for drag directions phi: shape phi.shape + (3, 3)."""
    sign = check_direction(direction)
    p = _as_phi(phi)
    p, sign = np.broadcast_arrays(p, sign)
    c, s = np.cos(p), np.sin(p)
    T = np.zeros(p.shape + (3, 3))
    T[..., 0, 0], T[..., 0, 1] = c, -s * sign
    T[..., 1, 0], T[..., 1, 1] = s, c * sign
    T[..., 2, 2] = sign
    return T @ np.asarray(cov, dtype=float) @ np.swapaxes(T, -1, -2)


def _matrix_sqrt(cov: FloatArray) -> FloatArray:
    """A factor S with S @ S.T == cov for a symmetric positive semi-definite matrix."""
    w, V = np.linalg.eigh(cov)
    return V * np.sqrt(np.clip(w, 0.0, None))


def _check_cov(cov: ArrayLike, name: str, definite: bool) -> FloatArray:
    c = np.array(cov, dtype=float)
    if c.shape != (3, 3):
        raise ModelDataError(f"{name} must be a 3x3 covariance, got shape {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ModelDataError(f"{name} contains NaN or infinity")
    if not np.allclose(c, c.T, rtol=1e-9, atol=1e-15):
        raise ModelDataError(f"{name} must be symmetric, got {c.tolist()}")
    w = np.linalg.eigvalsh(c)
    scale = max(float(np.max(np.abs(w))), 1e-300)
    if definite and w[0] <= 1e-12 * scale:
        raise ModelDataError(
            f"{name} is degenerate (eigenvalues {w.tolist()}); a motion model needs a positive-definite covariance"
        )
    if w[0] < -1e-9 * scale:
        raise ModelDataError(f"{name} is not positive semi-definite (eigenvalues {w.tolist()})")
    c.setflags(write=False)
    return c


def _check_vec(v: ArrayLike, name: str) -> FloatArray:
    a = np.array(v, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ModelDataError(f"{name} must be 3 finite numbers (dx m, dy m, dtheta rad), got {v!r}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class ToleranceRegion:
    """A region around a target pose: within ``radius`` (m) in position and ``angle`` (rad) in heading.

    ``angle = pi`` (the default) accepts any heading. The accuracy objective J2 uses these regions.
    """

    radius: float
    angle: float = np.pi

    def __post_init__(self) -> None:
        if not np.isfinite(self.radius) or self.radius <= 0.0:
            raise TailkitError(f"ToleranceRegion.radius must be > 0 m, got {self.radius!r}")
        if not np.isfinite(self.angle) or not 0.0 < self.angle <= np.pi:
            raise TailkitError(f"ToleranceRegion.angle must lie in (0, pi] rad, got {self.angle!r}")

    def contains(self, states: ArrayLike, target: ArrayLike) -> NDArray[np.bool_]:
        """Which poses (..., 3) lie in the region around target(s) (3,) or (..., 3)."""
        s = _as_pose(states, "states")
        t = _as_pose(target, "target").astype(s.dtype, copy=False)
        dx, dy = s[..., 0] - t[..., 0], s[..., 1] - t[..., 1]
        close = dx * dx + dy * dy <= self.radius**2
        if self.angle >= np.pi:
            return close
        return close & (np.abs(wrap_to_pi(s[..., 2] - t[..., 2])) <= self.angle)

    def fraction(self, particles: ArrayLike, target: ArrayLike, weights: ArrayLike | None = None) -> FloatArray:
        """Weighted fraction of particles (..., P, 3) within the region around target(s) (..., 3)."""
        t = _as_pose(target, "target")[..., None, :]
        inside = self.contains(particles, t).astype(float)
        if weights is None:
            return inside.mean(axis=-1)
        w = np.asarray(weights, dtype=float)
        return (inside * w).sum(axis=-1) / w.sum(axis=-1)


# Gauss-Legendre nodes for `gaussian_region_probability`; 64 nodes over +-8 sigma resolve a Gaussian to ~1e-10.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


def _window_probability(mean: FloatArray, std: FloatArray, center: FloatArray, half: float) -> FloatArray:
    """P(|wrap(theta - center)| <= half) for theta ~ N(mean, std^2), elementwise, summed over the 2*pi copies."""
    copies = np.arange(-3, 4) if np.max(std) < 1.0 else np.arange(-12, 13)
    k = copies.reshape((-1,) + (1,) * np.ndim(mean))
    lo = (center - half + TWO_PI * k - mean) / std
    hi = (center + half + TWO_PI * k - mean) / std
    return np.clip((ndtr(hi) - ndtr(lo)).sum(axis=0), 0.0, 1.0)


def gaussian_region_probability(
    means: ArrayLike, covs: ArrayLike, targets: ArrayLike, region: ToleranceRegion
) -> FloatArray:
    """P(X in ``region`` around its target) for X ~ N(mean, cov) in (x, y, theta), by nested Gauss-Legendre.

    Args:
        means: (m, 3) means (m, m, rad); covs: (m, 3, 3) or one (3, 3) covariance; targets: (m, 3) or (3,).
        region: the tolerance region (radius m, heading half-width rad).
    Returns:
        (m,) probabilities. x runs over the disc clipped to mean +- 8 sigma_x, y over the disc's chord
        clipped to the conditional mean +- 8 sigma_{y|x} (64 nodes each resolve a Gaussian to ~1e-10); the
        heading window is integrated in closed form given (x, y).
    """
    mu = np.atleast_2d(np.asarray(means, dtype=float))
    m = len(mu)
    cov = np.broadcast_to(np.asarray(covs, dtype=float), (m, 3, 3))
    tgt = np.broadcast_to(np.asarray(targets, dtype=float), (m, 3))
    out = np.empty(m)
    for i in range(0, m, 256):  # bounded temporaries: (256, 64, 64) a block
        sl = slice(i, i + 256)
        out[sl] = _region_block(mu[sl], cov[sl], tgt[sl], region)
    return out


def _region_block(mu: FloatArray, cov: FloatArray, tgt: FloatArray, region: ToleranceRegion) -> FloatArray:
    mx, my, mt = mu.T
    sxx, sxy, syy = cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 1]
    sx = np.sqrt(sxx)
    R, (cx, cy, ct) = region.radius, tgt.T
    a, b = np.maximum(cx - R, mx - 8 * sx), np.minimum(cx + R, mx + 8 * sx)
    empty = a >= b
    b = np.where(empty, a, b)
    half, mid = (0.5 * (b - a))[:, None], (0.5 * (a + b))[:, None]
    x = half * _GL_X + mid  # (m, n)
    wx = half * _GL_W * np.exp(-0.5 * ((x - mx[:, None]) / sx[:, None]) ** 2) / (sx[:, None] * np.sqrt(TWO_PI))
    my_x = my[:, None] + (sxy / sxx)[:, None] * (x - mx[:, None])
    sy_x = np.sqrt(np.maximum(syy - sxy**2 / sxx, 1e-300))[:, None, None]
    h = np.sqrt(np.clip(R**2 - (x - cx[:, None]) ** 2, 0.0, None))
    lo = np.maximum(cy[:, None] - h, my_x - 8 * sy_x[..., 0])
    hi = np.minimum(cy[:, None] + h, my_x + 8 * sy_x[..., 0])
    span = np.clip(hi - lo, 0.0, None)[..., None]
    y = 0.5 * span * _GL_X + 0.5 * (lo + hi)[..., None]  # (m, n, n)
    wy = 0.5 * span * _GL_W * np.exp(-0.5 * ((y - my_x[..., None]) / sy_x) ** 2) / (sy_x * np.sqrt(TWO_PI))
    if region.angle >= np.pi:
        pt: FloatArray | float = 1.0
    else:
        # theta | (x, y) is Gaussian with a mean linear in (x, y) and a constant variance.
        gain = np.linalg.solve(cov[:, :2, :2], cov[:, :2, 2:])[..., 0]  # (m, 2)
        var = np.maximum(cov[:, 2, 2] - np.einsum("mi,mi->m", cov[:, 2, :2], gain), 1e-300)
        mt_xy = (
            mt[:, None, None]
            + gain[:, 0, None, None] * (x[..., None] - mx[:, None, None])
            + gain[:, 1, None, None] * (y - my[:, None, None])
        )
        pt = _window_probability(mt_xy, np.sqrt(var)[:, None, None], ct[:, None, None], region.angle)
    p = np.sum(wx[..., None] * wy * pt, axis=(1, 2))
    return np.where(empty, 0.0, np.clip(p, 0.0, 1.0))


@dataclass(frozen=True, eq=False)
class GaussianMotionModel:
    """A primitive's stochastic transition (Eqs. 9 and 10), in SI units and the model frame.

    Attributes:
        mean: (3,) mean object pose change (dx m, dy m, dtheta rad) for phi = 0, direction +1.
        cov: (3, 3) its covariance (m^2, m*rad, rad^2), positive definite.
        robot_mean: (3,) robot pose relative to the object's new position (m, m, rad offset from phi).
        robot_cov: (3, 3) its covariance, positive semi-definite (the paper's has zero heading variance).
        name: label, e.g. "U1".
        source: where the numbers come from.
        cov_sqrt, robot_cov_sqrt: square roots S of cov and robot_cov (S @ S.T equals each), for sampling.
    """

    mean: FloatArray
    cov: FloatArray
    robot_mean: FloatArray
    robot_cov: FloatArray
    name: str = ""
    source: str = ""
    cov_sqrt: FloatArray = field(init=False, repr=False)
    robot_cov_sqrt: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        label = self.name or "model"
        object.__setattr__(self, "mean", _check_vec(self.mean, f"{label}.mean"))
        object.__setattr__(self, "cov", _check_cov(self.cov, f"{label}.cov", definite=True))
        object.__setattr__(self, "robot_mean", _check_vec(self.robot_mean, f"{label}.robot_mean"))
        object.__setattr__(self, "robot_cov", _check_cov(self.robot_cov, f"{label}.robot_cov", definite=False))
        object.__setattr__(self, "cov_sqrt", _matrix_sqrt(self.cov))
        object.__setattr__(self, "robot_cov_sqrt", _matrix_sqrt(self.robot_cov))

    def displacement_mean(self, phi: ArrayLike = 0.0, direction: ArrayLike = 1) -> FloatArray:
        """World-frame mean pose change for drag direction(s) phi: shape phi.shape + (3,)."""
        return frame_to_world(self.mean, phi, direction)

    def displacement_cov(self, phi: ArrayLike = 0.0, direction: ArrayLike = 1) -> FloatArray:
        """World-frame covariance of the pose change: shape phi.shape + (3, 3)."""
        return covariance_to_world(self.cov, phi, direction)

    def sample_displacements(
        self,
        phi: ArrayLike,
        n: int,
        rng: np.random.Generator,
        direction: ArrayLike = 1,
        mean: ArrayLike | None = None,
    ) -> FloatArray:
        """Draw n world-frame pose changes, shape (n, 3); phi and direction may be (n,) arrays (one per draw).

        ``mean`` replaces the model-frame mean, e.g. by (n, 3) U0 means for per-draw drag distances.
        """
        n = _check_count(n)
        z = _normal(rng, (3, n))
        centre = self.mean if mean is None else np.asarray(mean, dtype=float)
        S = self.cov_sqrt
        # Component by component on contiguous (n,) arrays: several times faster than an (n, 3) @ (3, 3).
        local = [centre[..., i] + S[i, 0] * z[0] + S[i, 1] * z[1] + S[i, 2] * z[2] for i in range(3)]
        return _to_world(local[0], local[1], local[2], _as_phi(phi), check_direction(direction))

    def sample(
        self, state: ArrayLike, phi: ArrayLike, n: int, rng: np.random.Generator, direction: ArrayLike = 1
    ) -> FloatArray:
        """Next object states (n, 3) from ``state`` (3,) or per-draw states (n, 3); theta wrapped to [-pi, pi)."""
        s = _as_pose(state, "state")
        out = s + self.sample_displacements(phi, n, rng, direction)
        out[:, 2] = wrap_to_pi(out[:, 2])
        return out

    def robot_poses(
        self,
        object_states: ArrayLike,
        phi: ArrayLike,
        rng: np.random.Generator | None = None,
        direction: ArrayLike = 1,
    ) -> FloatArray:
        """Robot poses (n, 3) after the primitive, relative to the object's new states (n, 3).

        With ``rng=None`` the mean pose is returned (the planner's deterministic robot, Design Decision 2);
        otherwise the relative pose is drawn from N(robot_mean, robot_cov).
        """
        obj = np.atleast_2d(_as_pose(object_states, "object_states"))
        rel = np.broadcast_to(self.robot_mean, obj.shape).copy()
        if rng is not None:
            rel += np.dot(_normal(rng, (len(obj), 3)), self.robot_cov_sqrt.T)
        phi_arr = np.broadcast_to(_as_phi(phi), obj.shape[:1])
        world = frame_to_world(rel, phi_arr, direction)
        out = np.empty_like(obj)
        out[:, :2] = obj[:, :2] + world[:, :2]
        out[:, 2] = wrap_to_pi(phi_arr + world[:, 2])
        return out

    def probability_within(
        self, state: ArrayLike, phi: float, target: ArrayLike, region: ToleranceRegion, direction: int = 1
    ) -> float:
        """Probability that the next object state lies in ``region`` around ``target`` (exact quadrature)."""
        s = _as_pose(state, "state")
        t = _as_pose(target, "target")
        mean = s + self.displacement_mean(phi, direction)
        return float(gaussian_region_probability(mean, self.displacement_cov(phi, direction), t, region)[0])

    def to_dict(self) -> dict:
        """JSON-ready dict in SI (use with a file whose length_unit is 'm')."""
        return {
            "kind": "gaussian",
            "mean": self.mean.tolist(),
            "cov": self.cov.tolist(),
            "robot_mean": self.robot_mean.tolist(),
            "robot_cov": self.robot_cov.tolist(),
            "note": self.source,
        }


@dataclass(frozen=True, eq=False)
class PulleyDragModel:
    """U0 (Eq. 8): object moves d along phi and turns 2d/r; the robot drags 2d, then releases the tail.

    Attributes:
        system: physical parameters (r, L, L_min bound d; the turning radius fixes the robot's path).
        noise_cov: (3, 3) the small variance added to Eq. 8 (m^2, m*rad, rad^2), positive definite.
        robot_cov: (3, 3) robot pose error, as Sigma2.
        source: where the numbers come from.
        gain: (3,) fitted mean pose change per metre of d (m/m, m/m, rad/m), or None for Eq. 8's (1, 0, 2/r).
        offset: (3,) fitted mean pose change at d = 0 (m, m, rad): what the wrap itself does; None for 0.
            `tailkit.calibration.fit_drag_model` fits both from runs.

    The robot's path is fixed by d (`u0_robot_offset`), so its mean pose relative to the object's new
    position is that offset minus the object's mean displacement.
    """

    system: TailSystem
    noise_cov: FloatArray
    robot_cov: FloatArray
    source: str = ""
    gain: FloatArray | None = None
    offset: FloatArray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise_cov", _check_cov(self.noise_cov, "U0.noise_cov", definite=True))
        object.__setattr__(self, "robot_cov", _check_cov(self.robot_cov, "U0.robot_cov", definite=False))
        for name in ("gain", "offset"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _check_vec(getattr(self, name), f"U0.{name}"))
        if self.offset is not None and self.gain is None:
            raise TailkitError("U0.offset is part of a fitted model: give the gain too")

    def local_means(self, d: ArrayLike) -> FloatArray:
        """Mean object pose changes (n, 3) in the model frame for drag distances d (n,) in m."""
        dd = check_drag_distance(self.system, np.atleast_1d(np.asarray(d, dtype=float)))
        if self.gain is None:
            return np.atleast_2d(u0_displacement(self.system, dd))
        return (0.0 if self.offset is None else self.offset) + dd[:, None] * self.gain

    def at(self, d: float | None = None) -> GaussianMotionModel:
        """The U0 transition for drag distance d (m) as a Gaussian model; default d = (L - L_min) / 2."""
        d = self.system.max_drag_distance if d is None else d
        mean = self.local_means(d)[0]
        robot = u0_robot_offset(self.system, d)[0] - np.r_[mean[:2], 0.0]
        return GaussianMotionModel(mean, self.noise_cov, robot, self.robot_cov, name="U0", source=self.source)


@dataclass(frozen=True, eq=False)
class MotionModels:
    """The models of U0, U1 and U2 that the planner and the notebooks use.

    ``shape`` is the object they were calibrated with (`tailkit.shapes.OBJECT_SHAPES`; the paper's models
    are the cylinder's). A simulated robot refuses models of another shape than the object in its scene.
    """

    u0: PulleyDragModel
    u1: GaussianMotionModel
    u2: GaussianMotionModel
    source: str = ""
    shape: str = "cylinder"

    def __post_init__(self) -> None:
        check_shape(self.shape)

    @classmethod
    def paper(cls, system: TailSystem | None = None) -> MotionModels:
        """The paper's models (``data/paper_models.json``) for ``system`` (default: the paper's setup)."""
        return load_models(data_file("paper_models.json"), system)

    def model(self, primitive: Primitive | int | str, d: float | None = None) -> GaussianMotionModel:
        """The Gaussian transition of a primitive (U0 needs its drag distance d, default the largest)."""
        p = Primitive.parse(primitive)
        if p is Primitive.U0:
            return self.u0.at(d)
        return self.u1 if p is Primitive.U1 else self.u2

    def replace(self, primitive: Primitive | int | str, model: GaussianMotionModel | PulleyDragModel) -> MotionModels:
        """A copy with one model replaced (e.g. by one fitted from recorded runs).

        U0 takes a `PulleyDragModel` (Eq. 8, or fitted by `tailkit.calibration.fit_drag_model`), U1 and U2 a
        `GaussianMotionModel`.
        """
        p = Primitive.parse(primitive)
        kind = PulleyDragModel if p is Primitive.U0 else GaussianMotionModel
        if not isinstance(model, kind):
            raise TailkitError(f"{p.name}'s model must be a {kind.__name__}, got {type(model).__name__}")
        kwargs: dict[str, Any] = dict(u0=self.u0, u1=self.u1, u2=self.u2, source=self.source, shape=self.shape)
        kwargs[p.name.lower()] = model
        return MotionModels(**kwargs)


_LENGTH_SCALE = {"m": 1.0, "cm": 0.01}


def _to_si(cov: ArrayLike, scale: float) -> FloatArray:
    """Convert a (x, y, theta) covariance from length unit to metres."""
    s = np.array([scale, scale, 1.0])
    return np.asarray(cov, dtype=float) * np.outer(s, s)


def load_models(path: str | os.PathLike, system: TailSystem | None = None) -> MotionModels:
    """Read a model file (JSON, format ``tailkit.motion_models/1``) into SI `MotionModels`."""
    path = Path(path)
    try:
        doc = read_json(path, "motion-model file")
    except TailkitError as exc:
        raise ModelDataError(str(exc)) from None
    if not isinstance(doc, dict):
        raise ModelDataError(f"{path}: a motion-model file is a JSON object, got a {type(doc).__name__}")
    if doc.get("format") != MODEL_FORMAT:
        raise ModelDataError(f"{path}: format must be {MODEL_FORMAT!r}, got {doc.get('format')!r}")
    unit = doc.get("length_unit")
    if unit not in _LENGTH_SCALE or doc.get("angle_unit") != "rad":
        raise ModelDataError(
            f"{path}: length_unit must be one of {sorted(_LENGTH_SCALE)} and angle_unit 'rad', "
            f"got {unit!r} and {doc.get('angle_unit')!r}"
        )
    k = _LENGTH_SCALE[unit]
    vec = np.array([k, k, 1.0])
    system = system or TailSystem.paper()
    models = doc.get("models")
    if not isinstance(models, Mapping):
        raise ModelDataError(f"{path}: 'models' must be an object with entries U0, U1, U2, got {models!r:.60}")
    missing = {"U0", "U1", "U2"} - set(models)
    if missing:
        raise ModelDataError(f"{path}: models {sorted(missing)} missing; a model file holds U0, U1 and U2")
    wrong = [name for name in ("U0", "U1", "U2") if not isinstance(models[name], Mapping)]
    if wrong:
        raise ModelDataError(f"{path}: model entries {wrong} must be JSON objects")
    source = doc.get("source", "")
    shape = doc.get("shape", "cylinder")  # files written before shapes were calibrated are the cylinder's
    try:
        check_shape(shape)
    except TailkitError as exc:
        raise ModelDataError(f"{path}: {exc}") from None

    def num(entry: str, key: str, shape: tuple[int, ...]) -> FloatArray:
        # Strict JSON types: a string or a bool where a number belongs is refused, not converted.
        return json_numbers(models[entry].get(key), f"{path}: {entry}'s {key!r}", shape, ModelDataError)

    if not all(isinstance(t, str) for t in [source] + [models[n].get("note", source) for n in ("U0", "U1", "U2")]):
        raise ModelDataError(f"{path}: 'source' and every model's 'note' must be JSON strings")
    try:
        u0 = models["U0"]
        pulley = PulleyDragModel(
            system,
            _to_si(num("U0", "noise_cov", (3, 3)), k),
            _to_si(num("U0", "robot_cov", (3, 3)), k),
            source=u0.get("note", source),
            gain=None if u0.get("gain") is None else num("U0", "gain", (3,)) * np.array([1.0, 1.0, 1 / k]),
            offset=None if u0.get("offset") is None else num("U0", "offset", (3,)) * vec,
        )
        gauss = {
            name: GaussianMotionModel(
                num(name, "mean", (3,)) * vec,
                _to_si(num(name, "cov", (3, 3)), k),
                num(name, "robot_mean", (3,)) * vec,
                _to_si(num(name, "robot_cov", (3, 3)), k),
                name=name,
                source=m.get("note", source),
            )
            for name, m in ((n, models[n]) for n in ("U1", "U2"))
        }
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, ModelDataError):
            raise
        raise ModelDataError(f"{path}: malformed model entry ({exc!r})") from exc
    loaded = MotionModels(pulley, gauss["U1"], gauss["U2"], source=source, shape=shape)
    problem = models_scale_problem(loaded)
    if problem:
        raise ModelDataError(f"{path}: {problem}; the file says length_unit {unit!r}: {SCALE_HINT}")
    return loaded


#: Farthest (m, in tail lengths L) one primitive can plausibly move the object, or leave the robot from it.
#: The tail only pushes or drags the object while the robot drives it, and the paper's longest move, the
#: U2 strike, is about 0.8 m with L = 0.7 m: five tail lengths is implausible on any such system.
PLAUSIBLE_TAILS = 5.0
#: What an implausibly large value most likely means.
SCALE_HINT = "is it in cm but labelled m, or are its values 100x too large?"


def scale_problem(system: TailSystem, lengths: ArrayLike, angles: ArrayLike = ()) -> str | None:
    """Why ``lengths`` (m) or ``angles`` (rad) are implausible for one primitive of ``system``, or None.

    A length may be at most `PLAUSIBLE_TAILS` tail lengths; an angle at most what an object rolling that
    far along the tail turns (that length over the object's radius).
    """
    reach = PLAUSIBLE_TAILS * system.L
    size, turn = np.abs(np.asarray(lengths, dtype=float)), np.abs(np.asarray(angles, dtype=float))
    if size.size and size.max() > reach:
        return f"{size.max():.4g} m, more than {PLAUSIBLE_TAILS:g} tail lengths ({reach:.3g} m)"
    if turn.size and turn.max() > reach / system.r:
        return f"{turn.max():.4g} rad, more than the object turns rolling {reach:.3g} m ({reach / system.r:.3g} rad)"
    return None


def models_scale_problem(models: MotionModels) -> str | None:
    """Which model value is implausible for the models' system (`scale_problem`), or None."""
    system = models.u0.system
    for name in ("U0", "U1", "U2"):
        g = models.model(name)  # U0 at its largest drag distance
        sd, rsd = np.sqrt(np.diag(g.cov)), np.sqrt(np.diag(g.robot_cov))
        for what, lengths, angles in (
            ("mean step", [np.hypot(*g.mean[:2])], [g.mean[2]]),
            ("step standard deviation", sd[:2], sd[2:]),
            ("robot mean distance from the object", [np.hypot(*g.robot_mean[:2])], []),
            ("robot standard deviation", rsd[:2], []),
        ):
            problem = scale_problem(system, lengths, angles)
            if problem:
                return f"{name}'s {what} is {problem}"
    return None


def save_models(path: str | os.PathLike, models: MotionModels, source: str) -> Path:
    """Write `MotionModels` as a JSON model file in SI units (``length_unit`` 'm'), atomically; returns the path."""
    u0 = models.u0
    doc = {
        "format": MODEL_FORMAT,
        "source": source,
        "shape": models.shape,
        "length_unit": "m",
        "angle_unit": "rad",
        "frame": "Object pose change for phi = 0 and direction +1; robot mean relative to the object's new "
        "position in the drag frame. Covariances in m^2, m*rad, rad^2.",
        "models": {
            "U0": {
                "kind": "pulley",
                "noise_cov": u0.noise_cov.tolist(),
                "robot_cov": u0.robot_cov.tolist(),
                "gain": None if u0.gain is None else u0.gain.tolist(),
                "offset": None if u0.offset is None else u0.offset.tolist(),
                "note": u0.source,
            },
            "U1": models.u1.to_dict(),
            "U2": models.u2.to_dict(),
        },
    }
    return write_json(path, doc, indent=2)


def _check_count(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise TailkitError(f"n (number of samples) must be a positive integer, got {n!r}")
    return int(n)


def _normal(rng: np.random.Generator, shape: tuple[int, int]) -> FloatArray:
    return generator(rng).standard_normal(shape)
