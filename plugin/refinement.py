"""Adaptive refinement of a deformed region (paper 5.5).

An edge of the region is split at its midpoint where the deformation stretches it or bends
across it:

- stretch: its deformed length is over ``stretch`` (1.5) times its rest length, and over
  ``stretch`` times the original mesh's local edge length (each vertex carries the mean rest
  length of its original edges; a new vertex the mean of its edge's ends), so the halves of a
  split edge are tested again (the recursion) and stop once they are back to the mesh's own
  resolution;
- bend: the tentative midpoint, deformed, makes an angle below ``bend`` (pi - pi/24) with the
  two half edges.

A new vertex takes its rest position and deformation parameters as the means of its edge's
ends and is deformed like every other vertex (``deform``). Splits go in rounds; in each round
every face splits at most one edge (each face claims its longest marked edge, and an edge is
split when all its faces claim it: longest-edge bisection), so the mesh stays a manifold
triangle mesh with the same boundary loops and genus, and no vertex is added outside the
region.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import tolerances as tol
from .topology import unique_edges


@dataclass
class Refinement:
    """A refined mesh.

    Attributes
    ----------
    V : (n', 3) float array
        Rest positions (the input's rows first, new vertices after them).
    F : (m', 3) int array
        Faces, with the input's orientation.
    U : (n', 3) float array
        Deformed positions (the input's rows unchanged).
    P : (n', p) float array
        Deformation parameters.
    region : (n',) bool array
        Where edges may split (new vertices are region vertices).
    rounds : int
        Rounds of splits made.
    """

    V: np.ndarray
    F: np.ndarray
    U: np.ndarray
    P: np.ndarray
    region: np.ndarray
    rounds: int


def _angle_below(Ua, Ub, Um, limit):
    """True where the angle at Um between Ua and Ub is below ``limit``."""
    x, y = Ua - Um, Ub - Um
    nx, ny = np.linalg.norm(x, axis=1), np.linalg.norm(y, axis=1)
    c = (x * y).sum(axis=1) / np.maximum(nx * ny, np.finfo(float).tiny)
    return c > np.cos(limit)


def refined_mesh(V, F, U, P, region, deform, stretch=None, bend=None,
                 max_rounds=None) -> Refinement:
    """Split the region's stretched and bent edges (paper 5.5).

    Parameters
    ----------
    V : (n, 3) float array
        Rest positions.
    F : (m, 3) int array
    U : (n, 3) float array
        Deformed positions.
    P : (n, p) float array
        Per-vertex deformation parameters (only region rows are read).
    region : (n,) bool array
        Vertices of the deformed region; an edge splits only when both its ends are in it.
    deform : callable
        ``deform(X, Q) -> (k, 3)``: deformed positions of rest points ``X`` (k, 3) with
        parameters ``Q`` (k, p), the same map that gave ``U``.
    stretch : float, optional
        Split above this stretch (default 1.5).
    bend : float, optional
        Split where the deformed midpoint's angle is below this (default pi - pi/24).
    max_rounds : int, optional
        A safety bound on the rounds (each round at most halves the marked edges).

    Returns
    -------
    Refinement
        New arrays; the inputs are not modified.
    """
    V = np.array(V, dtype=np.float64)
    U = np.array(U, dtype=np.float64)
    P = np.array(P, dtype=np.float64).reshape(len(V), -1)
    F = np.array(F, dtype=np.int64)
    region = np.array(region, dtype=bool)
    E0, _ = unique_edges(F)
    L0 = np.linalg.norm(V[E0[:, 0]] - V[E0[:, 1]], axis=1)
    cnt = np.bincount(E0.ravel(), minlength=len(V))
    h = np.bincount(E0.ravel(), weights=np.repeat(L0, 2), minlength=len(V)) / np.maximum(cnt, 1)
    rounds = 0
    stretch = tol.REFINE_STRETCH if stretch is None else stretch       # read at call time
    bend = tol.REFINE_BEND_ANGLE if bend is None else bend
    max_rounds = tol.REFINE_MAX_ROUNDS if max_rounds is None else max_rounds
    budget = tol.REFINE_MAX_GROWTH * len(F)
    for rounds in range(1, max_rounds + 1):
        E, slot = unique_edges(F)
        a, b = E[:, 0], E[:, 1]
        cand = np.flatnonzero(region[a] & region[b])
        if len(cand) == 0:
            rounds -= 1
            break
        a, b = a[cand], b[cand]
        Ld = np.linalg.norm(U[a] - U[b], axis=1)
        Lr = np.linalg.norm(V[a] - V[b], axis=1)
        href = 0.5 * (h[a] + h[b])
        Xm = 0.5 * (V[a] + V[b])
        Pm = 0.5 * (P[a] + P[b])
        Um = np.asarray(deform(Xm, Pm), dtype=np.float64)
        mark = (Ld > stretch * Lr) & (Ld > stretch * href)
        mark |= (Ld > tol.REFINE_MIN_EDGE_RATIO * href) & _angle_below(U[a], U[b], Um, bend)
        if not mark.any():
            rounds -= 1
            break
        # each face claims its longest marked edge; an edge splits when all its faces claim it
        # (ranks by length, then edge index: no ties, so the longest marked edge always splits)
        me = cand[mark]
        rank = np.full(len(E), -1, dtype=np.int64)
        rank[me[np.lexsort((me, Ld[mark]))]] = np.arange(len(me))
        side = rank[slot]
        best = np.argmax(side, axis=1)
        fr = np.arange(len(F))
        claimed = np.where(side[fr, best] >= 0, slot[fr, best], -1)
        faces_of = np.bincount(slot.ravel(), minlength=len(E))
        claims = np.bincount(claimed[claimed >= 0], minlength=len(E))
        split = (rank >= 0) & (claims == faces_of)
        if not split.any():
            rounds -= 1
            break
        # new vertices
        sid = np.flatnonzero(split)
        if len(F) + 2 * len(sid) > budget:           # bounded: stop, refined as far as allowed
            rounds -= 1
            break
        pos = np.searchsorted(cand, sid)
        new = np.full(len(E), -1, dtype=np.int64)
        new[sid] = len(V) + np.arange(len(sid))
        V = np.vstack([V, Xm[pos]])
        U = np.vstack([U, Um[pos]])
        P = np.vstack([P, Pm[pos]])
        h = np.concatenate([h, href[pos]])
        region = np.concatenate([region, np.ones(len(sid), dtype=bool)])
        # faces: side j = (f[j], f[j+1]) split at m -> (f[j], m, f[j+2]) and (m, f[j+1], f[j+2])
        f_split = np.flatnonzero(split[claimed.clip(0)] & (claimed >= 0))
        j = best[f_split]
        Fs = F[f_split]
        r = np.arange(len(f_split))
        p0, p1, p2 = Fs[r, j], Fs[r, (j + 1) % 3], Fs[r, (j + 2) % 3]
        m = new[claimed[f_split]]
        F = F.copy()
        F[f_split] = np.column_stack([p0, m, p2])
        F = np.vstack([F, np.column_stack([m, p1, p2])])
    return Refinement(V, F, U, P, region, rounds)
