"""tailkit: manipulating objects with a compliant, unactuated robot tail.

An implementation of Kim & Shell, "Using a compliant, unactuated tail to manipulate objects".
SI units throughout (m, s, kg, rad); poses are (x, y, theta).
"""

from tailkit.errors import GeometryError, ModelDataError, ParameterError, TailkitError

__all__ = ["GeometryError", "ModelDataError", "ParameterError", "TailkitError"]
__version__ = "0.1.0"
