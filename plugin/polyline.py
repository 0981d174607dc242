"""Polylines parameterized by normalized arc length s in [0, 1]."""
from __future__ import annotations

import numpy as np


def arc_length_parameters(C) -> np.ndarray:
    """Normalized arc length of each node.

    Parameters
    ----------
    C : (k, d) float array
        Polyline nodes.

    Returns
    -------
    t : (k,) float array
        t[0] = 0, t[-1] = 1, non-decreasing.
    """
    C = np.asarray(C, dtype=np.float64)
    L = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(C, axis=0), axis=1))])
    return L / L[-1]


def point_at(C, s, t=None) -> np.ndarray:
    """Points of the polyline at normalized arc length ``s``.

    Parameters
    ----------
    C : (k, d) float array
    s : (n,) float array
        Parameters in [0, 1] (clamped).
    t : (k,) float array, optional
        ``arc_length_parameters(C)``, if already known.

    Returns
    -------
    X : (n, d) float array
    """
    C = np.asarray(C, dtype=np.float64)
    if t is None:
        t = arc_length_parameters(C)
    s = np.asarray(s, dtype=np.float64)
    # np.interp per coordinate: the same arithmetic as the bend's drag update uses, so a
    # target equal to the reference gives bitwise equal points.
    return np.column_stack([np.interp(s, t, C[:, k]) for k in range(C.shape[1])])


def length(C) -> float:
    """Total length of the polyline ``C`` (k, d)."""
    return float(np.linalg.norm(np.diff(np.asarray(C, float), axis=0), axis=1).sum())
