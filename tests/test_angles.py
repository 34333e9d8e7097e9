"""The shared angle helpers."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from tailkit.angles import TWO_PI, mod_2pi, mod_angle, wrap_angle, wrap_to_pi

angles = st.floats(-1e6, 1e6, allow_nan=False) | st.sampled_from([-5e-324, -1e-17, 0.0, np.pi, -np.pi, TWO_PI])


@given(angles)
def test_ranges_and_equivalence(a):
    m, w = float(mod_2pi(a)), float(wrap_to_pi(a))
    assert 0.0 <= m < TWO_PI
    assert -np.pi <= w < np.pi
    assert abs(np.sin(m) - np.sin(a)) < 1e-9 and abs(np.cos(w) - np.cos(a)) < 1e-9


def test_edges():
    np.testing.assert_array_equal(mod_2pi([-5e-324, 0.0, TWO_PI]), [0.0, 0.0, 0.0])
    assert wrap_to_pi(np.pi) == -np.pi


def test_compiled_scalar_wrap_is_bitwise_wrap_to_pi():
    """The simulation's and the compiled kernels' `wrap_angle` gives `wrap_to_pi`'s very bits."""
    a = np.concatenate(
        [
            np.random.default_rng(0).uniform(-50.0, 50.0, 2000),
            [0.0, -0.0, np.pi, -np.pi, TWO_PI, -TWO_PI, 1e-300, -1e-300, np.nextafter(np.pi, 0.0), 3 * np.pi],
        ]
    )
    np.testing.assert_array_equal([wrap_angle(x) for x in a], wrap_to_pi(a))
    np.testing.assert_array_equal([mod_angle(x) for x in a], mod_2pi(a))
