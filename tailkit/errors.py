"""Exceptions raised by tailkit (the checks that raise them live in `tailkit.validation`).

Every error is also a ``ValueError`` so that callers who only know the standard library can catch it.
"""

from __future__ import annotations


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
