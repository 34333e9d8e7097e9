"""What varies from run to run in the physics, as on the paper's robot (Kim & Shell, Sec. VI-A, VI-E).

The paper names its sources of variability: "The tail configuration was not tracked", "friction varies
depending on whether the object (and tail, including just some segments of it) are moving or not", and
"it was difficult to assure that the robot maintained a fixed velocity". `Variability` holds the spreads,
each with its source; `Variation` is one seeded draw of them for one scene:

* floor friction: a factor per run for the object's and for the tail's contact with the floor, times a
  factor per floor patch (a square grid over the arena), both uniform about 1;
* the car's speed: a factor per scene (the battery's state of charge sets an unregulated RC car's
  speed);
* its path-tracking error: a smooth sideways deviation from each commanded path, zero where the path
  starts, up to ``path_error`` (a sum of two sines of random phase along the path).

The tail's initial configuration is drawn where a run starts (`tailkit.sim.calibration_runs.random_tail`);
what the lead-in leaves of it is then the physics'. Same generator state, same draw. Units: m, s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tailkit.errors import TailkitError
from tailkit.validation import FloatArray, generator, positive_number


@dataclass(frozen=True)
class Variability:
    """Half-widths of the uniform spreads of `Variation` (0 turns one off).

    Attributes:
        friction_run: of the per-run factor of the object's and of the tail's floor friction. 0.10: the
            paper gives mu_o and mu_t to four digits with no spread; handbook figures for the repeatability
            of friction coefficients of nominally identical surfaces are about +-10 % (ASM Handbook vol. 18,
            "Friction, Lubrication, and Wear Technology", on friction test scatter).
        friction_patch: of the per-patch factor of the floor (the same handbook figure, for the floor's
            wear and dust from place to place).
        patch_size: side (m) of a floor patch; 0.25 m, the scale of the tail's footprint, so that "just some
            segments of it" lie on another patch.
        speed: of the per-scene speed factor. 0.08: an unregulated brushed RC car's speed follows its
            battery voltage, and a 2-cell LiPo pack runs from 8.4 V charged to about 7.2 V under load
            (cell datasheets: 4.2 V full, 3.6-3.7 V nominal), +-8 % about the middle.
        path_error: largest sideways deviation (m) from a commanded path. 0.05: the paper's tracker errs by
            +-5 cm, and a car steered from it follows its path no better.
        path_wavelength: (m) of the longer sine of the deviation; the shorter is a third of it. 1.0 m:
            about one steering-lock circle, the scale on which an RC car's steering trim drifts.
    """

    friction_run: float = 0.10
    friction_patch: float = 0.10
    patch_size: float = 0.25
    speed: float = 0.08
    path_error: float = 0.05
    path_wavelength: float = 1.0

    def __post_init__(self) -> None:
        for name in ("friction_run", "friction_patch", "speed"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0.0 <= v < 1.0):
                raise TailkitError(f"{name} must lie in [0, 1) (a half-width of a factor about 1), got {v!r}")
        if not (np.isfinite(self.path_error) and 0.0 <= self.path_error <= 0.2):
            raise TailkitError(f"path_error must lie in [0, 0.2] m, got {self.path_error!r}")
        for name in ("patch_size", "path_wavelength"):
            positive_number(getattr(self, name), name, "m", TailkitError)

    @classmethod
    def none(cls) -> Variability:
        """No variability: the nominal physics (free-body checks, tests of the deterministic scene)."""
        return cls(0.0, 0.0, 0.25, 0.0, 0.0, 1.0)


class Variation:
    """One seeded draw of `Variability` for a scene over the arena ``bounds`` (xmin, ymin, xmax, ymax).

    Attributes:
        object_friction, tail_friction: the per-run factors of the object's and the tail's floor friction.
        speed: the car's speed factor.
    """

    def __init__(self, spread: Variability, bounds: ArrayLike, rng: np.random.Generator) -> None:
        self.spread, self.rng = spread, generator(rng)
        self._origin = np.asarray(bounds, dtype=float)[:2]
        size = np.asarray(bounds, dtype=float)[2:] - self._origin
        cells = np.maximum(np.ceil(size / spread.patch_size).astype(int), 1)
        self.object_friction, self.tail_friction, self.speed = 1.0 + rng.uniform(-1.0, 1.0, 3) * np.array(
            [spread.friction_run, spread.friction_run, spread.speed]
        )
        patches = 1.0 + spread.friction_patch * rng.uniform(-1.0, 1.0, tuple(cells))
        self._patch_list, self._patches_shape = patches.tolist(), patches.shape
        self._x0, self._y0, self._size = float(self._origin[0]), float(self._origin[1]), float(spread.patch_size)

    def patch_index(self, x: float, y: float) -> float:
        """The floor's friction factor at the point (x, y) (m); a point off the arena takes the edge patch.
        Scalar, as the scene asks it for each body every step."""
        nx, ny = self._patches_shape
        i = min(max(int((x - self._x0) // self._size), 0), nx - 1)
        j = min(max(int((y - self._y0) // self._size), 0), ny - 1)
        return self._patch_list[i][j]

    def path_offsets(self, s: ArrayLike) -> FloatArray:
        """Sideways deviations (n,) in m at distances ``s`` (n,) along one commanded path (a new draw per
        call: each path is tracked with its own error), zero at s = 0."""
        a = self.spread
        if a.path_error == 0.0:
            return np.zeros(np.shape(s))
        k = 2 * np.pi / np.array([a.path_wavelength, a.path_wavelength / 3])
        phase = self.rng.uniform(-np.pi, np.pi, 2)
        weight = self.rng.uniform(-1.0, 1.0, 2) * 0.25 * a.path_error  # |sum| <= 2 (|w1| + |w2|) <= path_error
        arg = np.outer(np.asarray(s, dtype=float), k) + phase
        return (np.sin(arg) - np.sin(phase)) @ weight
