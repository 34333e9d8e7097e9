"""The checks every layer shares: numbers, poses, random generators, and polygon area.

Each check returns the validated value (as a float, an int or a float array) or raises a
`tailkit.errors.TailkitError` subclass whose message names the argument, what was wrong and what is allowed.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tailkit.angles import wrap_to_pi
from tailkit.errors import GeometryError, TailkitError

#: The float array type of the public API (poses, particles, lengths).
FloatArray = NDArray[np.float64]


def positive_number(value: object, name: str, unit: str = "m", error: type[TailkitError] | None = None) -> float:
    """``value`` as a float if it is a finite real number > 0, else raise ``error`` (default GeometryError)."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        x = math.nan
    if not math.isfinite(x) or x <= 0.0:
        raise (error or GeometryError)(f"{name} must be a finite number > 0 ({unit}), got {value!r}")
    return x


def integer_at_least(value: object, name: str, low: int, error: type[TailkitError] | None = None) -> int:
    """``value`` as an int if it is an integer (not a bool) >= ``low``, else raise ``error`` (default TailkitError)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise (error or TailkitError)(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def pose(value: object, name: str, wrap: bool = False, error: type[TailkitError] = GeometryError) -> FloatArray:
    """One finite pose (x, y, theta) as a new (3,) float array; ``wrap`` maps theta to [-pi, pi)."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} must be a finite pose (x, y, theta) in m, m, rad, got {value!r}") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise error(f"{name} must be a finite pose (x, y, theta) of shape (3,) in m, m, rad, got {value!r}")
    if wrap:
        a[2] = wrap_to_pi(a[2])
    return a


def poses(value: ArrayLike, name: str, error: type[TailkitError] = GeometryError) -> FloatArray:
    """Finite poses of shape (3,) or (n, 3) as a float array of the same shape."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} must be poses (x, y, theta) of shape (3,) or (n, 3), got {value!r}") from None
    if not (a.shape == (3,) or (a.ndim == 2 and a.shape[1] == 3)):
        raise error(f"{name} must have shape (3,) or (n, 3) = (x, y, theta), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        rows = np.flatnonzero(~np.all(np.isfinite(np.atleast_2d(a)), axis=1))
        raise error(f"{name} contains NaN or inf in {rows.size} row(s); first bad row {int(rows[0])}")
    return a


def generator(rng: object, name: str = "rng", error: type[TailkitError] = TailkitError) -> np.random.Generator:
    """``rng`` if it is a ``numpy.random.Generator`` (every random draw of tailkit goes through one)."""
    if not isinstance(rng, np.random.Generator):
        raise error(
            f"{name} must be a numpy.random.Generator, got {type(rng).__name__} "
            "(make one with numpy.random.default_rng(seed))"
        )
    return rng


def polygon_area(vertices: ArrayLike) -> float:
    """Signed area (m^2) of a polygon (k, 2): positive when the vertices run counterclockwise."""
    v = np.asarray(vertices, dtype=float)
    w = np.roll(v, -1, axis=0)
    return 0.5 * float(np.sum(v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]))
