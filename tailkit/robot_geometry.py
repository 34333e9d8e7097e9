"""Where the robot drives relative to the object in U0 and U1: the wrap, the grasp, the drag and the release.

Every value of the primitives' robot geometry is defined here, below the motion models, because U0's
motion model (`tailkit.motion_models.PulleyDragModel`) and its fit (`tailkit.calibration.fit_drag_model`)
need where U0 leaves the robot (`u0_robot_offset`). The values a user may tune (U0's and U1's lead-in and
wrap turns, U2's strike) are the defaults of `tailkit.primitives.PrimitiveSet`'s fields, which carry them
per primitive set; `PrimitiveSet` builds every robot path from those fields and the fixed values here.

Poses are relative to the object's start in the model frame (phi = 0, rotation direction +1: ahead, left,
heading offset); the mirror image gives direction -1. Lengths in m, angles in rad.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from tailkit.dubins import advance
from tailkit.system import TailSystem
from tailkit.validation import FloatArray

#: Centre of U0's and U1's wrap circle relative to the object, in the model frame (m): 5 cm along phi and
#: 14 cm to the left. The robot drives a straight lead-in (`tailkit.primitives.PrimitiveSet.lead_in`) along
#: the circle's tangent 16 cm to the right of the object, heading phi, circles once at steering lock (its
#: body 1 mm clear of the object) and leaves the circle where it entered, heading phi (`u0_grasp`): the
#: chain, laid straight by the lead-in, winds round the object the same way from any start, and the drag
#: pulls along phi as Eq. 8's robot moves (2d A). Measured (30 calibration runs; the documentation's
#: simulation guide): the object moves d +- 25 % in every run with d <= 0.2 m and never loses the chain; a
#: circle round (0.08, 0.08), left heading across phi, without the lead-in, lost the chain in 12 of 30 runs
#: and moved the object 0.15-0.20 m whatever d. Centres nearer 10 cm ahead put the body on the object.
U0_WRAP_CENTRE = (0.05, 0.14)
#: Robot travel (m) of U0's drag before Eq. 8's 2d: the take-up of the wound chain's slack. Measured in the
#: physics: the object moves 7 mm over the first 0.20 m of drag, then about 0.4 of the robot's travel; with
#: 0.24 m the calibration runs' forward / d is 0.80-1.22 for d <= 0.2 m (92 runs of 4 seeds; docs/results.md).
U0_TAKE_UP = 0.24
#: U0's release u+ reverses d on a steering-lock arc of this turn (times the rotation direction): it swings
#: the robot, which drags on the object's right heading along phi for direction +1, away from it.
U0_RELEASE_TURN = -1.0

#: Defaults of `tailkit.primitives.PrimitiveSet`'s tunable fields (the measured choices behind them:
#: docs/decisions.md and the simulation guide). The straight lead-in (m) before the wrap circle, which lays
#: the tail out behind the robot, and the rounds of that circle in U0's and U1's u-:
LEAD_IN = 0.6
WRAP_TURNS = 1.0
#: U2's u: rounds of the steering-lock circle, the strike entry's distance (m) from the object's centre, and
#: the angle (rad, times the direction) by which the strike is turned about the object.
STRIKE_TURNS = 2.25
STRIKE_REACH = 0.2
STRIKE_BEARING = 0.6


def u0_grasp(system: TailSystem) -> FloatArray:
    """The robot's pose (3,) where U0's and U1's drag begins, relative to the object, in the model frame.

    It is the start and end of the wrap circle (radius rho round `U0_WRAP_CENTRE`, counterclockwise in the
    model frame): the circle's point on the right of its centre, heading phi (0).
    """
    cx, cy = U0_WRAP_CENTRE
    return np.array([cx, cy - system.turning_radius, 0.0])


def u0_robot_offset(system: TailSystem, d: ArrayLike) -> FloatArray:
    """The robot's pose (n, 3) once U0 is complete, relative to the object's start, in the model frame.

    The drag starts at the grasp pose (`u0_grasp`); the robot drags `U0_TAKE_UP` + 2d straight along phi,
    then releases the tail by reversing d on a steering-lock arc that swings its body away from the object
    (a straight reverse would run back along the object's side).
    """
    dd = np.atleast_1d(np.asarray(d, dtype=float))
    rho = system.turning_radius
    gx, gy, gth = u0_grasp(system)
    x, y, th = advance(gx + U0_TAKE_UP + 2 * dd, np.full(dd.shape, gy), gth, U0_RELEASE_TURN, -dd, rho)
    return np.column_stack([x, y, np.broadcast_to(th, dd.shape)])
