"""The physical system: robot, passive chain tail and object (Kim & Shell, Sec. III and VI-A).

The parameter tuple of the paper is p = <M_o, mu_o, M_r, mu_r, M_t, mu_t, L, mu_ot>; tailkit adds the
object radius r, the minimum right-hand tail length L_min (Sec. IV-B, Appendix A) and the robot's
minimum turning radius, which the Dubins paths need. All values are SI: kg, m, dimensionless friction.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields, replace

from tailkit.errors import ParameterError

#: Standard gravity (m/s^2).
G = 9.81

_MASSES = ("M_o", "M_r", "M_t")
_FRICTIONS = ("mu_o", "mu_r", "mu_t", "mu_ot")
_LENGTHS = ("L", "r", "L_min", "turning_radius")


@dataclass(frozen=True)
class TailSystem:
    """Physical parameters of the robot-tail-object system (SI units).

    Attributes:
        M_o: object mass (kg).
        mu_o: object-floor friction coefficient.
        M_r: robot mass (kg).
        mu_r: robot-floor friction coefficient (tyres).
        M_t: tail mass (kg).
        mu_t: tail-floor friction coefficient.
        L: tail length (m).
        mu_ot: object-tail friction coefficient.
        r: object radius (m).
        L_min: minimum length of the tail's right-hand side before it slips (m); must be below L.
        turning_radius: the robot's minimum turning radius (m), used for every Dubins path.
    """

    M_o: float
    mu_o: float
    M_r: float
    mu_r: float
    M_t: float
    mu_t: float
    L: float
    mu_ot: float
    r: float
    L_min: float
    turning_radius: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            # numpy scalars (float32, int64, ...) are real numbers too; booleans are not.
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ParameterError(f"{f.name} must be a real number, got {value!r}")
            if not math.isfinite(value):
                raise ParameterError(f"{f.name} must be finite, got {value!r}")
            object.__setattr__(self, f.name, float(value))
        for name in _MASSES + _LENGTHS:
            if getattr(self, name) <= 0.0:
                unit = "kg" if name in _MASSES else "m"
                raise ParameterError(f"{name} must be > 0 {unit}, got {getattr(self, name)!r}")
        for name in _FRICTIONS:
            if getattr(self, name) < 0.0:
                raise ParameterError(f"{name} must be >= 0 (a friction coefficient), got {getattr(self, name)!r}")
        if self.L <= self.L_min:
            raise ParameterError(
                f"L (tail length) must be greater than L_min; got L={self.L!r} m, L_min={self.L_min!r} m"
            )

    @classmethod
    def paper(cls) -> TailSystem:
        """The setup of Sec. VI-A in SI units.

        Measured in the paper: cylinder 30 g, mu_o 0.6655, radius 7.5 cm; robot 700 g; chain tail 35 g,
        70 cm, mu_t 0.5952; L_min about 20 cm (Appendix A). Not reported, so chosen here and documented:
        mu_r = 0.8 (rubber tyres on a lab floor), turning_radius = 0.30 m (a small RC car at steering
        lock), and mu_ot = 0.27, the tail-object friction at which the capstan-corrected free-body
        analysis (`tailkit.pulley.l_min`) reproduces the measured 20 cm; it is a fitted value, not a
        measurement.
        """
        return cls(
            M_o=0.030,
            mu_o=0.6655,
            M_r=0.700,
            mu_r=0.8,
            M_t=0.035,
            mu_t=0.5952,
            L=0.70,
            mu_ot=0.27,
            r=0.075,
            L_min=0.20,
            turning_radius=0.30,
        )

    def replace(self, **changes: float) -> TailSystem:
        """A copy with some fields changed (validated again)."""
        unknown = set(changes) - {f.name for f in fields(self)}
        if unknown:
            allowed = ", ".join(f.name for f in fields(self))
            raise ParameterError(f"unknown TailSystem field(s) {sorted(unknown)}; allowed: {allowed}")
        return replace(self, **changes)

    @property
    def max_drag_travel(self) -> float:
        """Largest robot travel of one U0 drag (m): L - L_min (Sec. IV-B)."""
        return self.L - self.L_min

    @property
    def max_drag_distance(self) -> float:
        """Largest object displacement d of one U0 drag (m): half the robot travel (pulley)."""
        return 0.5 * self.max_drag_travel
