"""Skinning (paper 4.3): each region vertex hangs on its closest point of the curve.

The closest point is found over the curve's segments (not just its nodes); its normalized arc
length is the vertex's parameter s in [0, 1].
"""
from __future__ import annotations

import numpy as np

from . import tolerances as tol
from .polyline import arc_length_parameters


def closest_point_parameters(X, C, chunk: int = tol.CLOSEST_POINT_CHUNK) -> np.ndarray:
    """Normalized arc length of the closest point of the polyline ``C`` to each point of ``X``.

    Vectorized over chunks of points with the matrix-product form of the point-segment
    distance; the winning segment's parameter is then recomputed exactly.

    Parameters
    ----------
    X : (n, 3) float array
        Query points.
    C : (k, 3) float array
        Polyline nodes, k >= 2.
    chunk : int
        Rows per chunk.

    Returns
    -------
    s : (n,) float array
        Parameters in [0, 1].
    """
    X = np.asarray(X, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    origin = C.mean(axis=0)                   # centre to limit cancellation in |x - a|^2
    A = C[:-1] - origin                       # segment starts (K, 3)
    D = np.diff(C, axis=0)                    # segment vectors (K, 3)
    DD = np.einsum("ij,ij->i", D, D)
    DDsafe = np.where(DD > 0, DD, 1.0)
    AD = np.einsum("ij,ij->i", A, D)
    AA = np.einsum("ij,ij->i", A, A)
    tnode = arc_length_parameters(C)
    n = len(X)
    seg = np.empty(n, dtype=np.intp)
    for i0 in range(0, n, chunk):             # chunks of thousands of vertices
        Y = X[i0:i0 + chunk] - origin
        YD = Y @ D.T                          # (m, K)
        YA = Y @ A.T
        q = YD - AD                           # (y - a) . d
        t = np.clip(q / DDsafe, 0.0, 1.0)
        # |y - a - t d|^2 = |y|^2 - 2 y.a + |a|^2 - 2 t q + t^2 |d|^2 ; |y|^2 is common.
        d2 = AA - 2.0 * YA + t * (t * DD - 2.0 * q)
        seg[i0:i0 + chunk] = np.argmin(d2, axis=1)
    Y = X - origin
    Ds = D[seg]
    tt = np.clip(np.einsum("ij,ij->i", Y - A[seg], Ds) / DDsafe[seg], 0.0, 1.0)
    return tnode[seg] + tt * (tnode[seg + 1] - tnode[seg])
