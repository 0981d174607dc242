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

    Vectorized over chunks of points: the squared point-segment distances of a chunk come
    from one matrix product (float32, cache-sized chunks); the winner and its two neighbour
    segments are then measured again exactly in float64 and the closest of the three is kept,
    so ties at nodes and float32 rounding cannot pick a farther point.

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
    K = len(D)
    DD = np.einsum("ij,ij->i", D, D)
    DDsafe = np.where(DD > 0, DD, 1.0)
    AD = np.einsum("ij,ij->i", A, D)
    AA = np.einsum("ij,ij->i", A, A)
    tnode = arc_length_parameters(C)
    n = len(X)
    seg = np.empty(n, dtype=np.intp)
    # With c = clip(q, 0, |d|^2), q = (y - a).d, the squared distance to a segment is
    # |y|^2 + (|a|^2 - 2 y.a) + c (c - 2 q) / |d|^2; |y|^2 is common to all segments. Both
    # brackets come out of matrix products with y augmented by a 1.
    B1 = np.vstack([D.T, -AD[None]]).astype(np.float32)            # (4, K): q
    B2 = np.vstack([-2.0 * A.T, AA[None]]).astype(np.float32)      # (4, K): |a|^2 - 2 y.a
    DD32, iDD32 = DD.astype(np.float32), (1.0 / DDsafe).astype(np.float32)
    Y1 = np.empty((n, 4), dtype=np.float32)
    Y1[:, :3] = X - origin
    Y1[:, 3] = 1.0
    for i0 in range(0, n, chunk):             # chunks of vertices, each a matrix product
        Yc = Y1[i0:i0 + chunk]
        q = Yc @ B1
        w = Yc @ B2
        c = np.clip(q, 0.0, DD32)
        q *= -2.0
        q += c
        q *= c
        q *= iDD32
        w += q
        seg[i0:i0 + chunk] = np.argmin(w, axis=1)
    Y = X - origin
    best_s = None
    best_d = None
    for off in (-1, 0, 1):                    # exact float64 check of winner and neighbours
        j = np.clip(seg + off, 0, K - 1)
        tt = np.clip(np.einsum("ij,ij->i", Y - A[j], D[j]) / DDsafe[j], 0.0, 1.0)
        R = Y - A[j] - tt[:, None] * D[j]
        d = np.einsum("ij,ij->i", R, R)
        sj = tnode[j] + tt * (tnode[j + 1] - tnode[j])
        if best_s is None:
            best_s, best_d = sj, d
        else:
            better = d < best_d
            best_s = np.where(better, sj, best_s)
            best_d = np.where(better, d, best_d)
    return best_s
