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


def smoothed_curve(C, sigma: float) -> np.ndarray:
    """The polyline ``C`` (k, d) low-passed along its arc length: resampled every
    ``sigma / 4``, each coordinate convolved with a Gaussian of standard deviation ``sigma``
    (a length), the ends extended by point reflection so that both end points and the
    directions at the ends stay. ``sigma <= 0`` or a curve shorter than ``sigma`` is returned
    as is. A length scale of the curve's own, so the result does not depend on any mesh."""
    C = np.asarray(C, dtype=np.float64)
    L = length(C)
    if not sigma > 0 or len(C) < 3 or L <= sigma:
        return C.copy()
    h = sigma / 4.0
    n = int(np.ceil(L / h)) + 1
    P = point_at(C, np.linspace(0.0, 1.0, n))
    m = min(n - 1, int(np.ceil(3 * sigma / h)))
    head = 2 * P[0] - P[m:0:-1]                 # point reflection about the ends
    tail = 2 * P[-1] - P[-2:-m - 2:-1]
    X = np.vstack([head, P, tail])
    k = np.arange(-m, m + 1) * h
    w = np.exp(-0.5 * (k / sigma) ** 2)
    w /= w.sum()
    out = np.column_stack([np.convolve(X[:, j], w, mode="valid") for j in range(X.shape[1])])
    out[0], out[-1] = P[0], P[-1]
    return out
