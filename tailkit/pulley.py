"""Free-body analysis of the quasi-static drag (Kim & Shell, Sec. IV-B, Fig. 3) and the U0 closed form.

The robot pulls the tail's left side with force F_r; the tail wraps the object (wrap angle beta) and its
right side lies on the floor. Newton's second law in the drag direction gives

    T_L = F_r - F_t                      (Eq. 6, F_t: floor friction of the left side)
    T_L + T_R = F_o                      (Eq. 7, F_o = mu_o M_o g: floor friction of the object)

While static friction holds the right side, the system is an ideal pulley: T_L = T_R = F_o / 2 and the
object moves d while the robot moves 2d (phase 1). The right side can hold at most mu_t M_t g L_R / L;
as the robot drags, L_R shrinks by half the robot travel, and once that capacity drops below T_R the whole
tail slips (phase 2). The length where that happens is L_min = T_R L / (mu_t M_t g).

With friction between tail and object (mu_ot) the tail slides around the object like a belt over a
capstan, so the pulled side carries more: T_L = T_R exp(mu_ot beta) (``capstan=True``). That lowers T_R
and so L_min; the paper's ideal pulley (``capstan=False``) is the frictionless limit.

Forces are in N, lengths in m, angles in rad. Functions broadcast over numpy arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tailkit.errors import ParameterError
from tailkit.system import G, TailSystem
from tailkit.validation import FloatArray


@dataclass(frozen=True)
class Tensions:
    """Forces of the drag free-body diagram (N), each broadcast to the shape of the query."""

    F_o: FloatArray  #: object-floor friction, mu_o M_o g
    T_L: FloatArray  #: tension of the tail's left (robot) side at the object
    T_R: FloatArray  #: tension of the tail's right (free) side at the object
    F_t: FloatArray  #: floor friction on the left side of the tail
    F_r: FloatArray  #: force the robot must apply, T_L + F_t


def _check_wrap(wrap_angle: float) -> float:
    if not np.isfinite(wrap_angle) or wrap_angle < 0.0:
        raise ParameterError(f"wrap_angle must be a finite angle >= 0 rad, got {wrap_angle!r}")
    return float(wrap_angle)


def tension_split(system: TailSystem, wrap_angle: float = np.pi, capstan: bool = False) -> float:
    """Fraction T_R / F_o of the object's friction carried by the right side (1/2 for an ideal pulley)."""
    beta = _check_wrap(wrap_angle)
    if not capstan:
        return 0.5
    return 1.0 / (1.0 + np.exp(system.mu_ot * beta))


def tensions(system: TailSystem, left_length: ArrayLike, wrap_angle: float = np.pi, capstan: bool = False) -> Tensions:
    """Tensions and forces of phase 1 (right side held by the floor) for a left-side length (m)."""
    left = np.asarray(left_length, dtype=float)
    if np.any(~np.isfinite(left)) or np.any(left < 0.0) or np.any(left > system.L):
        raise ParameterError(f"left_length must lie in [0, L={system.L}] m, got {left_length!r}")
    F_o = np.full_like(left, system.mu_o * system.M_o * G)
    T_R = tension_split(system, wrap_angle, capstan) * F_o
    T_L = F_o - T_R
    F_t = system.mu_t * system.M_t * G * left / system.L
    return Tensions(F_o=F_o, T_L=T_L, T_R=T_R, F_t=F_t, F_r=T_L + F_t)


def l_min(system: TailSystem, wrap_angle: float = np.pi, capstan: bool = True) -> float:
    """Analytic minimum right-side length (m) below which the right side slips.

    Friction balance T_R = mu_t (M_t L_R / L) g solved for L_R. With ``capstan=False`` this is the ideal
    pulley of the paper's Eq. 7; the default includes the tail-object friction mu_ot.
    """
    T_R = tension_split(system, wrap_angle, capstan) * system.mu_o * system.M_o * G
    return float(T_R * system.L / (system.mu_t * system.M_t * G))


@dataclass(frozen=True)
class DragProfile:
    """The two frictional phases of a straight drag as functions of robot travel (arrays of shape (n,)).

    ``phase`` is 1 while the floor holds the right side (pulley, object at half the robot's speed) and 2
    once the whole tail slides (object, tail and robot move together). ``slip_travel`` is the robot travel
    (m) at which phase 1 ends; ``slip_length`` the right-side length (m) there.
    """

    robot_travel: FloatArray
    object_travel: FloatArray
    left_length: FloatArray
    right_length: FloatArray
    T_L: FloatArray
    T_R: FloatArray
    F_r: FloatArray
    phase: NDArray[np.int8]
    slip_travel: float
    slip_length: float


def drag_profile(
    system: TailSystem,
    robot_travel: ArrayLike,
    wrap_angle: float = np.pi,
    capstan: bool = True,
    right_length0: float | None = None,
) -> DragProfile:
    """Quasi-static drag along a straight line, phase 1 then phase 2.

    Args:
        system: physical parameters.
        robot_travel: robot travel since the drag started (m), shape (n,), values >= 0.
        wrap_angle: angle of tail in contact with the object (rad); pi is a half wrap.
        capstan: include tail-object friction (see module docstring).
        right_length0: right-side length when the drag starts (m). Default: the whole tail except the
            part in contact with the object, L - wrap_angle * r, with the left side initially empty.
    """
    s = np.atleast_1d(np.asarray(robot_travel, dtype=float))
    if s.ndim != 1 or np.any(~np.isfinite(s)) or np.any(s < 0.0):
        raise ParameterError(f"robot_travel must be a 1-D array of finite values >= 0 m, got {robot_travel!r}")
    contact = _check_wrap(wrap_angle) * system.r
    if contact >= system.L:
        raise ParameterError(f"wrap_angle * r = {contact:.3f} m must be shorter than the tail L = {system.L} m")
    free = system.L - contact
    R0 = free if right_length0 is None else float(right_length0)
    if not 0.0 <= R0 <= free:
        raise ParameterError(f"right_length0 must lie in [0, L - wrap_angle*r = {free:.3f}] m, got {R0!r}")
    L_slip = min(l_min(system, wrap_angle, capstan), R0)
    s_slip = 2.0 * (R0 - L_slip)
    in1 = s <= s_slip
    # Phase 1: right end fixed, so the object makes half the robot's travel; phase 2: all move together.
    obj = np.where(in1, 0.5 * s, 0.5 * s_slip + (s - s_slip))
    right = np.where(in1, R0 - 0.5 * s, L_slip)
    left = free - right
    F_o = system.mu_o * system.M_o * G
    hold = system.mu_t * system.M_t * G * right / system.L
    T_R = np.where(in1, tension_split(system, wrap_angle, capstan) * F_o, hold)
    T_L = F_o - T_R
    F_r = T_L + system.mu_t * system.M_t * G * left / system.L
    return DragProfile(
        robot_travel=s,
        object_travel=obj,
        left_length=left,
        right_length=right,
        T_L=T_L,
        T_R=T_R,
        F_r=F_r,
        phase=np.where(in1, 1, 2).astype(np.int8),
        slip_travel=float(s_slip),
        slip_length=float(L_slip),
    )


#: Smallest U0 drag distance d (m) that trees and calibration runs draw (the largest is (L - L_min) / 2). The
#: paper gives none; below about 5 cm the tracker's +-5 cm error exceeds the motion.
U0_MIN_DISTANCE = 0.05


def check_drag_distance(system: TailSystem, d: ArrayLike | None) -> FloatArray:
    """Validate U0 drag distances d (m): 0 < d <= (L - L_min) / 2, so the robot travels at most L - L_min."""
    arr = np.asarray(d, dtype=float)
    d_max = system.max_drag_distance
    if np.any(~np.isfinite(arr)) or np.any(arr <= 0.0) or np.any(arr > d_max * (1.0 + 1e-12)):
        raise ParameterError(
            f"U0 drag distance d must lie in (0, (L - L_min)/2 = {d_max:.4f}] m "
            f"(robot travel 2d at most L - L_min), got {d!r}"
        )
    return arr


def u0_displacement(system: TailSystem, d: ArrayLike, direction: ArrayLike = 1) -> FloatArray:
    """Object pose change of U0 (Eq. 8) in the drag frame (phi = 0): (d, 0, direction * 2d / r).

    Shape: d broadcast with direction, plus a trailing axis of 3. direction is +1 (counterclockwise
    rotation) or -1 (clockwise).
    """
    dd = check_drag_distance(system, d)
    sign = np.asarray(direction, dtype=float)
    dd, sign = np.broadcast_arrays(dd, sign)
    return np.stack([dd, np.zeros_like(dd), sign * 2.0 * dd / system.r], axis=-1)
