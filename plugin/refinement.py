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
    lineage : FaceLineage
        Where each face of ``F`` lies in the input's faces.
    """

    V: np.ndarray
    F: np.ndarray
    U: np.ndarray
    P: np.ndarray
    region: np.ndarray
    rounds: int
    lineage: FaceLineage


@dataclass(frozen=True)
class FaceLineage:
    """Where the faces of a refined mesh lie in the faces it was refined from: face ``f``
    lies in input face ``parent[f]``, and its corner ``c`` is the point of weights
    ``weights[f, c]`` (barycentric, over the parent's three corners in their order). An
    input vertex's corner has a unit row; a new vertex's weights are halves, quarters, ...
    (midpoints of midpoints), exact in binary. Attributes of the input (colours, quality,
    texture coordinates per vertex or per wedge) follow: a corner's is the weighted sum of
    its parent's.

    Attributes
    ----------
    parent : (m',) int64 array
    weights : (m', 3, 3) float64 array
    """

    parent: np.ndarray
    weights: np.ndarray

    @staticmethod
    def identity(m: int) -> FaceLineage:
        """Every face its own parent."""
        return FaceLineage(np.arange(m, dtype=np.int64),
                           np.broadcast_to(np.eye(3), (m, 3, 3)).copy())

    def then(self, later: FaceLineage) -> FaceLineage:
        """The lineage of a second refinement (``later``, of the faces this one made) taken
        back to this one's input."""
        return FaceLineage(self.parent[later.parent],
                           np.einsum("fcj,fjk->fck", later.weights, self.weights[later.parent]))

    @property
    def unchanged(self) -> bool:
        """Whether every face is its input face as it was (nothing was split)."""
        m = len(self.parent)
        return bool(np.array_equal(self.parent, np.arange(m))
                    and np.array_equal(self.weights, np.broadcast_to(np.eye(3), (m, 3, 3))))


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
    parent = np.arange(len(F), dtype=np.int64)
    W = np.broadcast_to(np.eye(3), (len(F), 3, 3)).copy()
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
        # where the new corners lie in the input's faces (the midpoint of corners j and j+1)
        Ws = W[f_split]
        w0, w1, w2 = Ws[r, j], Ws[r, (j + 1) % 3], Ws[r, (j + 2) % 3]
        wm = 0.5 * (w0 + w1)
        W[f_split] = np.stack([w0, wm, w2], axis=1)
        W = np.concatenate([W, np.stack([wm, w1, w2], axis=1)])
        parent = np.concatenate([parent, parent[f_split]])
    return Refinement(V, F, U, P, region, rounds, FaceLineage(parent, W))


def then(first: FaceLineage | None, later: FaceLineage | None) -> FaceLineage | None:
    """Two lineages one after the other (None: the faces are the ones before)."""
    if later is None:
        return first
    return later if first is None else first.then(later)


@dataclass(frozen=True)
class InputOrigin:
    """Where a refined result's vertices and faces come from in the input mesh, so that the
    input's attributes can be carried over (:func:`on_input_vertices`). The result's first
    ``n_input`` vertices are the input's, in order; vertex ``n_input + k`` is the point of
    weights ``vertex_weights[k]`` over the input vertices ``vertex_from[k]``; its faces are
    described by ``lineage`` over the input's faces.

    Attributes
    ----------
    n_input : int
    vertex_from : (k, 3) int64 array
    vertex_weights : (k, 3) float64 array
    lineage : FaceLineage
    computed : (n_input + k,) int64 array or None
        The vertex of the computation's mesh (welded, refined) each result vertex shows:
        what carries per-vertex values of the computation (a region's colours) over.
    """

    n_input: int
    vertex_from: np.ndarray
    vertex_weights: np.ndarray
    lineage: FaceLineage
    computed: np.ndarray | None = None

    def vertex_values(self, A):
        """A per-vertex attribute of the input ((n_input, ...) array) on the result's
        vertices: the input's rows as they were, new ones interpolated."""
        A = np.asarray(A)
        new = np.einsum("kj,kj...->k...", self.vertex_weights, A[self.vertex_from])
        return np.concatenate([A, new.astype(A.dtype, copy=False)])

    def face_values(self, A):
        """A per-face attribute of the input on the result's faces (each its parent's)."""
        return np.asarray(A)[self.lineage.parent]

    def wedge_values(self, A):
        """A per-corner attribute of the input ((m, 3, ...): texture coordinates per wedge) on
        the result's corners, interpolated within each parent face."""
        A = np.asarray(A)
        return np.einsum("fcj,fj...->fc...", self.lineage.weights, A[self.lineage.parent])


def on_input_vertices(U, F_out, lineage: FaceLineage, F_in, inverse):
    """A refined result (``U``, ``F_out``, computed on the welded input: ``inverse`` gives
    each input vertex's welded vertex, ``F_in`` the input's faces on its own vertices) put on
    the input's vertices again: their count and order kept, every copy of a welded position
    moved alike, and each new vertex after them. A new vertex on a seam (an edge whose sides'
    faces use different copies of its ends) gets a copy per side, so that each copy can carry
    its side's attributes.

    Returns
    -------
    U2 : (n + k, 3) float array
    F2 : (m', 3) int array
    origin : InputOrigin
    """
    F_in = np.asarray(F_in)
    inverse = np.asarray(inverse)
    n = len(inverse)
    W = lineage.weights
    corners = F_in[lineage.parent]                               # (m', 3) input vertices
    own = W == 1.0
    old = own.any(axis=2)
    F2 = np.empty(F_out.shape, dtype=np.int64)
    f, c = np.nonzero(old)
    F2[f, c] = corners[f, np.argmax(own[f, c], axis=1)]
    f, c = np.nonzero(~old)
    if len(f) == 0:
        return np.take(U, inverse, axis=0), F2.astype(F_in.dtype), InputOrigin(
            n, np.zeros((0, 3), dtype=np.int64), np.zeros((0, 3)), lineage,
            np.asarray(inverse, dtype=np.int64))
    w = W[f, c]                                                  # (q, 3)
    ids = np.where(w > 0, corners[f], -1)
    order = np.argsort(ids, axis=1, kind="stable")
    ids = np.take_along_axis(ids, order, axis=1)
    w = np.take_along_axis(w, order, axis=1)
    keys = np.column_stack([F_out[f, c], ids])
    _, first, which = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    F2[f, c] = n + which.ravel()
    computed = np.concatenate([inverse, F_out[f[first], c[first]]]).astype(np.int64)
    U2 = U[computed]
    origin = InputOrigin(n, np.maximum(ids[first], 0), w[first], lineage, computed)
    return U2, F2.astype(F_in.dtype), origin
