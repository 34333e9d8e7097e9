"""Exceptions raised by tailkit, and the one check of a positive number that several modules share.

Every error is also a ``ValueError`` so that callers who only know the standard library can catch it.
"""

from __future__ import annotations

import math

import numpy as np


class TailkitError(ValueError):
    """Base class of every error tailkit raises on bad input or bad data."""


class ParameterError(TailkitError):
    """A physical parameter is outside its allowed range (the message names field and range)."""


class ModelDataError(TailkitError):
    """A motion-model or recorded-run file, or an array of recorded runs, cannot be used."""


class PlanningError(TailkitError):
    """A planning request cannot be met (no vertex reaches the goal, or the tree cannot grow)."""


class GeometryError(TailkitError):
    """A pose, radius, obstacle or path query is malformed (wrong shape, NaN, non-positive size)."""


def positive_number(value: object, name: str, unit: str = "m", error: type[TailkitError] | None = None) -> float:
    """``value`` as a float if it is a finite number > 0, else raise ``error`` (default GeometryError)."""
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
