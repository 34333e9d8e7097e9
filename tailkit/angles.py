"""Angle helpers shared by every module (radians throughout).

``np.mod`` is avoided on purpose: on arrays holding NaN it is very slow, ``x - 2*pi*floor(x / 2*pi)``
is not (measured: about 50x slower on NaN-holding arrays).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

TWO_PI = 2.0 * np.pi


def mod_2pi(angle: ArrayLike) -> NDArray[np.float64]:
    """Map angles (rad, any shape) into [0, 2*pi)."""
    a = np.asarray(angle, dtype=float)
    out = a - TWO_PI * np.floor(a / TWO_PI)
    # Rounding at the edges: a tiny negative input whose quotient underflows to -0 stays negative, and
    # one that rounds up gives exactly 2*pi; fold both into [0, 2*pi).
    out = np.where(out < 0.0, out + TWO_PI, out)
    return np.where(out >= TWO_PI, out - TWO_PI, out)


def wrap_to_pi(angle: ArrayLike) -> NDArray[np.float64]:
    """Map angles (rad, any shape) into [-pi, pi)."""
    return mod_2pi(np.asarray(angle, dtype=float) + np.pi) - np.pi


@numba.njit(cache=True, nogil=True)
def mod_angle(angle: float) -> float:
    """`mod_2pi` of one angle (rad), compiled for compiled callers; the same bits as `mod_2pi`."""
    out = angle - TWO_PI * np.floor(angle / TWO_PI)
    if out < 0.0:
        out += TWO_PI
    if out >= TWO_PI:
        out -= TWO_PI
    return out


@numba.njit(cache=True, nogil=True)
def wrap_angle(angle: float) -> float:
    """`wrap_to_pi` of one angle (rad), compiled for compiled callers; the same bits as `wrap_to_pi`."""
    return mod_angle(angle + np.pi) - np.pi


def rotation_matrices(phi: ArrayLike) -> NDArray[np.float64]:
    """2-D rotation matrices for angles ``phi`` (rad, shape S) as an array of shape S + (2, 2)."""
    p = np.asarray(phi, dtype=float)
    c, s = np.cos(p), np.sin(p)
    return np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=-2)
