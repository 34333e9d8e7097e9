"""The objects tailkit can move: the paper's cylinder and the shapes of Sec. VI-D (square, triangle, star).

Sim-free: the physics (`tailkit.sim.scene`), the plots and the 3-D view all draw an object from its outline.
Units: m.
"""

from __future__ import annotations

import numpy as np

from tailkit.errors import TailkitError
from tailkit.validation import FloatArray

OBJECT_SHAPES = ("cylinder", "square", "triangle", "star")


def check_shape(shape: object) -> str:
    """``shape`` if it is one of `OBJECT_SHAPES`; else TailkitError naming the allowed ones."""
    if not isinstance(shape, str) or shape not in OBJECT_SHAPES:
        raise TailkitError(f"unknown object shape {shape!r}; allowed: {', '.join(OBJECT_SHAPES)}")
    return shape


def object_outline(shape: str, radius: float) -> FloatArray | None:
    """Vertices (k, 2) of a non-circular object whose perimeter equals the cylinder's (2 pi r); None for it.

    Counterclockwise, centred on the centroid; the triangle and the star point along +x (the object's
    heading). The simulation and the 3-D view both draw the object from this outline.
    """
    if check_shape(shape) == "cylinder":
        return None
    perimeter = 2 * np.pi * radius
    if shape == "star":
        k = np.arange(10)
        rho = np.where(k % 2 == 0, 1.0, 0.5)
        pts = np.column_stack([rho * np.cos(k * np.pi / 5), rho * np.sin(k * np.pi / 5)])
    else:
        n = 4 if shape == "square" else 3
        a = np.arange(n) * 2 * np.pi / n + (np.pi / 4 if n == 4 else 0.0)
        pts = np.column_stack([np.cos(a), np.sin(a)])
    edges = np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1).sum()
    return pts * (perimeter / edges)
