"""What the robot is told to do: one primitive with its parameters (Kim & Shell, Sec. IV: U(phi)).

A `Command` is the value a plan holds a step, `tailkit.robot.Robot.execute` takes and a recorded run
carries: the primitive, its drag direction phi (rad), the object's rotation direction (+1 counterclockwise,
-1 clockwise) and, for U0 only, the drag distance d (m) of Eq. 8. Trees keep the same four fields as arrays
(`tailkit.planning.tree.Tree`: ``kinds``, ``phis``, ``directions``, ``distances``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from tailkit.errors import TailkitError
from tailkit.motion_models import Primitive, check_direction
from tailkit.validation import positive_number


@dataclass(frozen=True)
class Command:
    """One primitive to execute.

    Attributes:
        primitive: U0, U1 or U2 (a `Primitive`, its index or its name).
        phi: drag direction (rad), any finite angle.
        direction: +1 (counterclockwise) or -1 (clockwise) rotation of the object.
        d: U0's drag distance (m, > 0; the robot drags 2d); None for U1 and U2, which have none.
    """

    primitive: Primitive
    phi: float
    direction: int = 1
    d: float | None = None

    def __post_init__(self) -> None:
        p = Primitive.parse(self.primitive)
        object.__setattr__(self, "primitive", p)
        try:
            phi = float(self.phi)
        except (TypeError, ValueError):
            phi = math.nan
        if not math.isfinite(phi):
            raise TailkitError(f"phi must be a finite angle (rad), got {self.phi!r}")
        object.__setattr__(self, "phi", phi)
        object.__setattr__(self, "direction", int(check_direction(self.direction)))
        if p is Primitive.U0:
            if self.d is None:
                raise TailkitError("a U0 command needs its drag distance d (m), e.g. TailSystem.max_drag_distance")
            object.__setattr__(self, "d", positive_number(self.d, "U0's drag distance d", "m", TailkitError))
        elif self.d is not None:
            raise TailkitError(f"only U0 takes a drag distance d; {p.name} got d = {self.d!r}")

    def to_dict(self) -> dict:
        """JSON-ready form (SI units)."""
        return {"primitive": self.primitive.name, "phi_rad": self.phi, "direction": self.direction, "d_m": self.d}
