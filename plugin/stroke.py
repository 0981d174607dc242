"""Stroke filtering (paper 4.1): an averaging filter, then segments shorter than 5 px merged."""
from __future__ import annotations

import numpy as np

from . import tolerances as tol
from .errors import StrokeError


def drawn_points(P) -> np.ndarray:
    """The stroke's samples without exact repeats: a sample closer than
    ``tolerances.DISTINCT_PX`` on both axes to the one before it (a mouse that did not move
    between samples) is dropped."""
    keep = np.ones(len(P), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(P, axis=0)) > tol.DISTINCT_PX, axis=1)
    return P[keep]


def stroke_problem(P) -> str | None:
    """What makes the finite (k, 2) screen stroke ``P`` unusable, or None: the one rule every
    face and the filter below apply. A stroke needs two distinct points (``drawn_points``) and
    two ends: one that ends where it starts (to ``DISTINCT_PX``) has no end for the cut planes
    or the twist's amount to measure from."""
    D = drawn_points(P)
    if len(D) < 2:
        return (f"a stroke needs at least two distinct points, got {len(D)}; draw a longer "
                f"stroke")
    if np.hypot(*(D[-1] - D[0])) <= tol.DISTINCT_PX:
        return "the stroke ends where it starts; draw a stroke with two ends"
    return None


def filtered_stroke(P, merge_px: float | None = None, half_width: int | None = None,
                    name: str = "stroke") -> np.ndarray:
    """Filter a raw screen stroke the way the paper does.

    Parameters
    ----------
    P : (k, 2) float array
        Raw screen samples in pixels, in drawing order.
    merge_px : float
        Segments shorter than this (pixels) are merged with their neighbours.
    half_width : int
        Half-width of the averaging window; the end points are kept as drawn.
    name : str
        How the stroke is named in error messages.

    Returns
    -------
    Q : (j, 2) float array
        Filtered stroke, j >= 2, consecutive points at least ``merge_px`` apart except that the
        last point is always the stroke's (averaged) last point.

    Raises
    ------
    StrokeError
        Non-finite coordinates, or a stroke ``stroke_problem`` rejects.
    """
    P = np.asarray(P, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 2:
        raise StrokeError(f"{name}: expected a list of [x, y] screen points, got shape {P.shape}")
    if not np.all(np.isfinite(P)):
        raise StrokeError(f"{name}: contains NaN or infinite coordinates; give finite pixels")
    problem = stroke_problem(P)
    if problem is not None:
        raise StrokeError(f"{name}: {problem}")
    P = drawn_points(P)
    # Averaging filter: a moving mean over 2*h+1 samples, window shrunk near the ends so the
    # end points stay where they were drawn.
    merge_px = tol.MERGE_PX if merge_px is None else merge_px          # read at call time
    h = int(tol.AVERAGING_HALF_WIDTH if half_width is None else half_width)
    if h > 0 and len(P) > 2:
        c = np.vstack([np.zeros((1, 2)), np.cumsum(P, axis=0)])
        i = np.arange(len(P))
        w = np.minimum(np.minimum(i, len(P) - 1 - i), h)
        A = (c[i + w + 1] - c[i - w]) / (2 * w + 1)[:, None]
    else:
        A = P.copy()
    # Merge short segments: walk the stroke keeping a point once it is merge_px from the last
    # kept one. The walk is over stroke samples (hundreds), not over mesh vertices.
    kept = _merge_walk(A, merge_px)
    end = len(A) - 1
    if kept[-1] != end:
        if len(kept) > 1:
            kept[-1] = end       # fold the short tail into the last segment
        else:
            kept.append(end)
    return A[kept]


#: Samples ahead of each point whose distances the merge walk measures at once.
_AHEAD = 32


def _merge_walk(A, merge_px) -> list:
    """Indices of the points of ``A`` (k, 2) kept by the merge walk: 0, then each point at
    least ``merge_px`` from the one kept before it. The distances from every point to the
    ``_AHEAD`` after it are measured in one vectorized pass (the same ``np.hypot`` of the
    same differences as a point-by-point walk), so the walk itself only follows indices."""
    k = len(A)
    w = min(_AHEAD, k - 1)
    if w <= 0:
        return [0]
    i = np.arange(k)[:, None]
    j = np.minimum(i + 1 + np.arange(w)[None, :], k - 1)
    far = np.hypot(A[j, 0] - A[i, 0], A[j, 1] - A[i, 1]) >= merge_px
    far &= (i + 1 + np.arange(w)[None, :]) < k           # past the end: nothing
    first = np.where(far.any(axis=1), far.argmax(axis=1), -1).tolist()
    kept = [0]
    at = 0
    while True:
        f = first[at]
        if f >= 0:
            at = at + 1 + f
        else:                                            # none within _AHEAD: look further
            last = A[at]
            nxt = -1
            for q in range(at + 1 + w, k):
                if np.hypot(*(A[q] - last)) >= merge_px:
                    nxt = q
                    break
            if nxt < 0:
                break
            at = nxt
        kept.append(at)
    return kept
