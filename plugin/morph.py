"""Skeleton-based morph (paper 6.1): in-between frames of a bend.

The in-between curve at fraction a has the total length interpolated linearly between the
reference and the target, and the rotation field a * theta(s) of the full bend; its
segment directions are the reference's plus a times the difference, integrated from the
reference's first point over the union of both curves' node parameters (so a = 0 gives the
reference and a = 1 the target, up to rounding). The region is deformed with that curve as
the target. Linear vertex interpolation is here for comparison.
"""
from __future__ import annotations

import numpy as np

from .bend import BendData, bend_solve, rotation_field, segment_directions
from .polyline import arc_length_parameters, length


def _piecewise_direction(C2, s):
    """Unwrapped direction of the segment of planar polyline ``C2`` holding each s."""
    t = arc_length_parameters(C2)
    alpha = segment_directions(C2)
    j = np.clip(np.searchsorted(t, s, side="right") - 1, 0, len(alpha) - 1)
    return alpha[j]


def in_between_curve(data: BendData, T, a: float) -> np.ndarray:
    """The in-between curve (j, 3) at fraction ``a`` of the bend of ``data`` into ``T``."""
    C, pl = data.curve, data.plane
    C2, T2 = pl.coords(C), pl.coords(T)
    su = np.union1d(arc_length_parameters(C2), arc_length_parameters(T2))
    mid = 0.5 * (su[:-1] + su[1:])
    ar = _piecewise_direction(C2, mid)
    at = _piecewise_direction(T2, mid)
    at = at - 2 * np.pi * np.round((at[0] - ar[0]) / (2 * np.pi))   # global turn in [-pi, pi]
    beta = ar + a * (at - ar)
    L = (1.0 - a) * length(C) + a * length(T)
    steps = np.diff(su) * L
    d = np.column_stack([np.cos(beta), np.sin(beta)]) * steps[:, None]
    P2 = np.vstack([[0.0, 0.0], np.cumsum(d, axis=0)]) + C2[0]
    return pl.origin + P2[:, :1] * pl.e1 + P2[:, 1:] * pl.e2


def morph_frame(data: BendData, T, a: float) -> np.ndarray:
    """Positions (n, 3) of the in-between frame at fraction ``a`` in [0, 1]."""
    theta = rotation_field(data, T)
    return bend_solve(data, in_between_curve(data, T, a),
                      theta=lambda s, a_ref=None: a * theta(s, a_ref))


def morph_frames(data: BendData, T, fractions) -> list:
    """In-between frames at each fraction."""
    return [morph_frame(data, T, float(a)) for a in fractions]


def linear_frame(V, U, a: float) -> np.ndarray:
    """Linear vertex interpolation between ``V`` and ``U`` (for comparison)."""
    return (1.0 - a) * np.asarray(V, float) + a * np.asarray(U, float)
