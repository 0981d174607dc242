import numpy as np
import pytest

from sketchdeform.errors import SplineError
from sketchdeform.spline import control_spline


def test_passes_through_points_and_is_c1():
    P = np.array([[0.0, 1.0], [0.3, 1.8], [0.6, 0.7], [1.0, 1.0]])
    F = control_spline(P)
    assert np.allclose(F(P[:, 0]), P[:, 1])
    s = np.linspace(0, 1, 20001)
    d = np.diff(F(s)) / np.diff(s)
    assert np.abs(np.diff(d)).max() < 0.05            # no jump in the derivative


def test_constant_beyond_and_single_point():
    F = control_spline([[0.2, 2.0], [0.8, 3.0]])
    assert np.allclose(F([0.0, 0.1, 0.9, 1.0]), [2, 2, 3, 3])
    assert np.allclose(control_spline([[0.5, 1.5]])(np.linspace(0, 1, 5)), 1.5)
    assert control_spline(None, default="d") == "d"


@pytest.mark.parametrize("P,msg", [([[0.5, 1], [0.2, 1]], "strictly increasing"),
                                   ([[0.3, 1], [0.3, 2]], "strictly increasing"),
                                   ([[-0.1, 1], [0.5, 1]], r"lie in \[0, 1\]"),
                                   ([[0.0, 1], [1.5, 1]], r"lie in \[0, 1\]"),
                                   ([], "at least one")])
def test_bad_control_points(P, msg):
    with pytest.raises(SplineError, match=msg):
        control_spline(P, name="profile")
