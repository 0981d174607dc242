"""Spline controls (paper 5.3): a smooth (C1) curve F through control points [s, F(s)]."""
from __future__ import annotations

import numpy as np

from .errors import SplineError


def control_spline(P, default=None, name="spline"):
    """A C1 function through the control points ``P`` (c, 2).

    Piecewise cubic Hermite (PCHIP): passes through every point, C1, and does not overshoot
    between them; constant beyond the first and last control points; one point gives a
    constant.

    Parameters
    ----------
    P : (c, 2) float array or None
        [s, F(s)] with s strictly increasing in [0, 1].
    default : callable, optional
        Returned when ``P`` is None.

    Returns
    -------
    F : callable
        ``F(s) -> (n,) float array``.
    """
    if P is None:
        return default
    P = check_control_points(P, name)
    s, y = P[:, 0], P[:, 1]
    if len(P) == 1:
        return lambda q: np.full(np.shape(q), y[0])
    from scipy.interpolate import PchipInterpolator  # here: slow to import (docs/SETTINGS.md)
    f = PchipInterpolator(s, y, extrapolate=False)

    def F(q):
        q = np.clip(np.asarray(q, dtype=np.float64), s[0], s[-1])
        return f(q)
    return F


def check_control_points(P, name="spline") -> np.ndarray:
    """Checked (c, 2) control points: at least one, finite, s in [0, 1] strictly increasing.

    Raises
    ------
    SplineError
        Naming ``name`` and the fix.
    """
    P = np.asarray(P, dtype=np.float64).reshape(-1, 2)
    if len(P) < 1:
        raise SplineError(f"{name}: needs at least one [s, F(s)] control point")
    if not np.all(np.isfinite(P)):
        raise SplineError(f"{name}: control points must be finite numbers")
    s = P[:, 0]
    if np.any(s < 0) or np.any(s > 1):
        raise SplineError(f"{name}: control point s values must lie in [0, 1], got "
                          f"{s[(s < 0) | (s > 1)][0]:g}")
    if np.any(np.diff(s) <= 0):
        raise SplineError(f"{name}: control point s values must be strictly increasing; sort "
                          f"them and drop repeats")
    return P


def identity(s):
    return np.asarray(s, dtype=np.float64).copy()


def one(s):
    return np.ones(np.shape(s))
