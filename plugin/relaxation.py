"""Joint relaxation, beyond the paper: where a bend folds faces at a joint, a few rings of the
region round each fold are relaxed, and kept only where that mends the joint.

The paper's bend (eq. 6, smoothed by 5.4) can crease the inside of a joint: neighbouring
vertices turn by angles that differ more than the skin between them can take, and pairs of
faces fold onto each other (a crease sharper than ``quality.FOLD_DEGREES`` that the input did
not have). Each fold's vertices, grown by ``tolerances.RELAX_RINGS`` rings over the region's
skin, make a patch; the patch's displacement from the input is replaced by the harmonic one
(cotangent weights, clamped to ``[0, RELAX_MAX_WEIGHT]``) that agrees with the bend on the
patch's border, which takes the kink out of the displacement without pulling the compressed
inner side back to its rest length (what made an as-rigid-as-possible relaxation buckle).
A patch is kept only when it adds no fold and no face through a face among the faces it
moves, and removes at least one of either; else the bend stays as it was there.

Where the patches leave folds (a joint sheared along the whole part, as an arm lowered from
above the head, where each section turns less than the curve it hangs on), the region's skin
is polished as rigid as possible (:func:`polished`: Sorkine and Alexa's local and global
steps from the bend, ``tolerances.RELAX_POLISH`` of them, started once from the turns of the
curve each section hangs on, :class:`Turns`, and once from the rotations that fit the bend),
the static part, the rigid parts and a region's tip with no rigid part beyond it
(``tolerances.RELAX_TIP``) held where the bend put them, so the tip still lands where the
target puts it; the components that sit on the region (``Region.attached``) follow the skin
they are tied to rigidly. The start that mends more is kept by the patches' rule over every
face it moves, and the patches are then tried again round what is left.

Only the region's skin moves: static vertices stay bitwise, rigid parts exactly where the
bend put them, and the attached components too unless the polish moves the skin under them
(then each takes one rigid motion). A bend that folds nothing is returned unchanged (the
same array): an identity target, a rigid motion and every bend that keeps its joints clean
are untouched.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import splu

from . import compiled
from . import tolerances as tol
from .quality import FOLD_DEGREES, faces_crossing
from .region_of_interest import REGION, RIGID
from .skinning import AttachedPieces
from .spatial import MeshBoxes, boxes_at
from .topology import face_normals, face_sides


def _csr(keys, values, count):
    """(indptr, values sorted by key): a CSR grouping of ``values`` by ``keys`` in [0, count)."""
    order = compiled.stable_argsort(keys)
    return np.concatenate([[0], np.cumsum(np.bincount(keys, minlength=count))]), values[order]


def _gather(indptr, values, rows) -> np.ndarray:
    """The distinct values of the CSR ``rows``."""
    start, stop = indptr[rows], indptr[rows + 1]
    count = stop - start
    at = np.repeat(start - np.concatenate([[0], np.cumsum(count)[:-1]]), count)
    return np.unique(values[at + np.arange(int(count.sum()))])


@dataclass(frozen=True)
class JointRelaxation:
    """What a stroke's relaxation needs of the input, made once per stroke (on its first
    exact update).

    Attributes
    ----------
    V : (n, 3) float array
        The input's positions.
    F : (m, 3) int array
        The faces.
    movable : (n,) bool array
        The region's skin: the vertices a patch may move.
    faces : (q,) int array
        The faces within one ring of ``movable`` (where a bend can fold).
    fa, fb : (p,) int arrays
        The pairs of them across an edge, as indices into ``faces``. These three are of
        ``compiled.pair_index_type(F)``: int32 beside int32 faces (at 5M vertices the
        pairs are 10M: 84 MB less than int64).
    rest : (p,) float array
        The pairs' normals' dot products in the input.
    boxes : MeshBoxes or None
        The boxes of the mesh's vertex chunks at ``V`` (``spatial.MeshBoxes``, of the face
        groups kept with its adjacency), where the stroke had them: the faces a patch can run
        into are then looked for among the groups near it, not in a pass over every face
        (the same faces).
    held : (h,) int array
        Vertices of ``movable`` the polish (:func:`polished`) keeps where the bend put them:
        the tip of a region with no rigid part beyond its end (``tolerances.RELAX_TIP``), so
        that it still lands where the target puts it. Empty by default.
    attached : tuple
        ``Region.attached``, ``attached_starts`` and ``bindings`` (the separate pieces that
        sit on the region, and the skin vertices each vertex of theirs is tied to), or ():
        where the polish moves the skin a piece sits on, the piece follows it rigidly.

    The incidences a patch is grown and measured by (the faces of ``faces`` round each
    vertex, the pairs each face is in: CSR rows) are made on the first bend that folds.
    """

    V: np.ndarray
    F: np.ndarray
    movable: np.ndarray
    faces: np.ndarray
    fa: np.ndarray
    fb: np.ndarray
    rest: np.ndarray
    boxes: MeshBoxes | None = None
    held: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    attached: tuple = ()
    _incidence: list = field(default_factory=list, repr=False)
    _polish: list = field(default_factory=list, repr=False)
    _lock: Any = field(default_factory=threading.RLock, repr=False)

    def _rows(self, which: int):
        with self._lock:
            if not self._incidence:
                F, sub = self.F, self.faces
                fa, fb = sub[self.fa], sub[self.fb]
                self._incidence.extend([
                    _csr(F[sub].ravel(), np.repeat(sub, 3), len(self.V)),
                    _csr(np.concatenate([fa, fb]), np.tile(np.arange(len(fa)), 2), len(F))])
        return self._incidence[which]

    def faces_of(self, vertices) -> np.ndarray:
        """The faces round ``vertices`` (indices)."""
        indptr, faces = self._rows(0)
        return _gather(indptr, faces, vertices)

    def grown(self, vertices, rings: int) -> np.ndarray:
        """``vertices`` (indices) grown by ``rings`` rings over the faces, within ``movable``."""
        v = np.asarray(vertices, dtype=np.int64)
        for _ in range(rings):
            w = np.unique(self.F[self.faces_of(v)].ravel())
            v = w[self.movable[w]]
        return v

    def pairs_of(self, faces) -> np.ndarray:
        """The pairs (indices) the ``faces`` (of ``F``) are in."""
        indptr, pairs = self._rows(1)
        return _gather(indptr, pairs, faces)


@dataclass(frozen=True)
class Turns:
    """How far the bend turns each vertex about the sketch plane's normal, its sections
    turned with the curve they hang on (the joint's ramp left out): where the polish starts
    (:func:`polished`), so that a part sheared along its length turns back whole.

    Attributes
    ----------
    normal : (3,) float array
        The sketch plane's unit normal.
    theta : callable
        ``theta(s) -> (k,) float array``: the turn at curve parameters ``s``.
    labels : (n,) int array
        ``Region.labels``: the static part turns by 0.
    s : (r,) float array
        The region vertices' parameters, in the order of their indices.
    parts : (n,) int array
        ``Region.parts``: each rigid vertex's part (-1 elsewhere).
    part_turns : (g,) float array
        The turn of each rigid part.
    scale : float
        A factor on every turn (a morph's in-between frame turns a fraction of the way).
    """

    normal: np.ndarray
    theta: Any
    labels: np.ndarray
    s: np.ndarray
    parts: np.ndarray
    part_turns: np.ndarray
    scale: float = 1.0

    def at(self, vertices) -> np.ndarray:
        """(k,) the turn of each of the ``vertices`` (indices)."""
        v = np.asarray(vertices, dtype=np.int64)
        out = np.zeros(len(v))
        lab = self.labels[v]
        reg = np.flatnonzero(lab == REGION)
        if len(reg):
            region = np.flatnonzero(self.labels == REGION)
            out[reg] = np.asarray(self.theta(self.s[np.searchsorted(region, v[reg])]),
                                  dtype=np.float64)
        rig = np.flatnonzero(lab == RIGID)
        if len(rig) and len(self.part_turns):
            out[rig] = self.part_turns[self.parts[v[rig]]]
        return self.scale * out

    def rotations(self, vertices) -> np.ndarray:
        """(k, 3, 3) the rotations by :meth:`at` about ``normal`` (Rodrigues)."""
        th = self.at(vertices)
        n = np.asarray(self.normal, dtype=np.float64)
        K = np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])
        c, sn = np.cos(th), np.sin(th)
        return (np.eye(3)[None] + sn[:, None, None] * K[None]
                + (1.0 - c)[:, None, None] * (K @ K)[None])


def region_faces(F, n: int, movable) -> tuple:
    """(faces, fa, fb): the faces of ``F`` within one ring of the ``movable`` vertices (n,)
    bool, where a bend of them can fold (indices, in order), and their pairs across each edge
    they share (indices into ``faces``; where more than two share an edge, each with the
    next), in the order of the edges' ends: the kernels' counting sort where they are
    loaded, else numpy's (the reference, the same arrays). The indices are of
    ``compiled.pair_index_type(F)`` (int32 beside int32 faces) either way."""
    F = compiled.faces_array(F)
    fast = compiled.region_faces(F, n, movable) if len(F) else None
    if fast is not None:
        return fast
    it = compiled.pair_index_type(F)
    return tuple(a.astype(it, copy=False) for a in region_faces_numpy(F, n, movable))


def region_faces_numpy(F, n: int, movable) -> tuple:
    """:func:`region_faces` in numpy: one stable sort of the faces' sides by their ends."""
    F = np.asarray(F)
    movable = np.asarray(movable, dtype=bool)
    near = np.zeros(n, dtype=bool)
    near[F[movable[F].any(axis=1)].ravel()] = True
    faces = np.flatnonzero(near[F].any(axis=1))
    lo, hi = face_sides(F[faces])
    key = lo * (int(hi.max() if len(hi) else 0) + 1) + hi
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = np.flatnonzero(ks[1:] == ks[:-1])
    owner = order // 3
    return faces, owner[same], owner[same + 1]


def relaxation_precomputation(V, F, movable, boxes: MeshBoxes | None = None,
                               held=None, attached=()) -> JointRelaxation:
    """The pairs of faces that can fold when the ``movable`` vertices (n,) bool move
    (:func:`region_faces`), their normals' dot products in ``V``, and the incidences a
    patch is grown and measured by; ``boxes``: the chunks' boxes at ``V``, where kept;
    ``held``, ``attached``: what the polish keeps and the pieces that follow it
    (``JointRelaxation.held``, ``attached``)."""
    V = np.asarray(V, dtype=np.float64)
    F = compiled.faces_array(F)
    movable = np.asarray(movable, dtype=bool)
    faces, fa, fb = region_faces(F, len(V), movable)
    held = np.zeros(0, dtype=np.int64) if held is None else np.asarray(held, dtype=np.int64)
    if attached and not len(attached[0]):
        attached = ()
    return JointRelaxation(V, F, movable, faces, fa, fb, pair_dots(V, F, faces, fa, fb),
                           boxes, held, tuple(np.asarray(a, dtype=np.int64) for a in attached))


def pair_dots(U, F, faces, fa, fb) -> np.ndarray:
    """(p,) the dot products of the unit normals (``topology.face_normals``) of the pairs
    ``fa``, ``fb`` (indices into ``faces``, faces of ``F``) at positions ``U``, summed in
    order: the kernels' ``sd_pair_dots`` where they are loaded, else numpy (the reference,
    the same bits)."""
    fast = compiled.pair_dots(U, F, faces, fa, fb)
    if fast is not None:
        return fast
    return pair_dots_numpy(U, F, faces, fa, fb)


def pair_dots_numpy(U, F, faces, fa, fb) -> np.ndarray:
    """:func:`pair_dots` in numpy."""
    N = face_normals(U, F[faces])
    A, B = N[fa], N[fb]
    d = A[:, 0] * B[:, 0]
    d += A[:, 1] * B[:, 1]
    d += A[:, 2] * B[:, 2]
    return d


def folded_pairs(rel: JointRelaxation, U) -> np.ndarray:
    """The pairs (indices, increasing) folded in ``U`` that were not in the input, where
    their angle changed at all (``quality.folds_added``): the kernels' where they are
    loaded, else :func:`folds`'s numpy (the same pairs)."""
    c = float(np.cos(np.radians(FOLD_DEGREES)))
    fast = compiled.pair_dots(U, rel.F, rel.faces, rel.fa, rel.fb, rel.rest, c)
    if fast is not None:
        return fast
    return np.flatnonzero(folds(rel, U))


def folds(rel: JointRelaxation, U, pairs=None) -> np.ndarray:
    """(p,) bool (or over ``pairs``, indices into the pairs): pairs folded in ``U`` that were
    not in the input, where their angle changed at all (``quality.folds_added``), in
    numpy."""
    c = np.cos(np.radians(FOLD_DEGREES))
    if pairs is None:
        after, rest = pair_dots_numpy(U, rel.F, rel.faces, rel.fa, rel.fb), rel.rest
    else:
        two = np.arange(2 * len(pairs))
        faces = np.concatenate([rel.faces[rel.fa[pairs]], rel.faces[rel.fb[pairs]]])
        after = pair_dots_numpy(U, rel.F, faces, two[:len(pairs)], two[len(pairs):])
        rest = rel.rest[pairs]
    return (after < c) & ~(rest < c) & (np.abs(after - rest) > 1e-9)


def _patches(rel: JointRelaxation, free):
    """The connected parts of the ``free`` vertices (indices; over the faces' edges between
    them): a list of vertex index arrays."""
    n = len(rel.V)
    mask = np.zeros(n, dtype=bool)
    mask[free] = True
    faces = rel.F[rel.faces_of(free)]
    inner = faces[mask[faces].all(axis=1)]
    g = sp.coo_matrix((np.ones(3 * len(inner)), (inner.ravel(), np.roll(inner, 1, 1).ravel())),
                      shape=(n, n))
    _, label = connected_components(g, directed=False)
    lab = label[free]
    order = np.argsort(lab, kind="stable")
    return np.split(free[order], np.flatnonzero(np.diff(lab[order])) + 1)


def _cotangents(V, Fp):
    """(i, j, w): the half-edges of the faces ``Fp`` both ways, each with half the cotangent
    of the angle opposite it in ``V``, clamped to ``[0, RELAX_MAX_WEIGHT]`` (an edge of two
    faces appears once per face)."""
    I: list = []
    J: list = []
    w: list = []
    for k in range(3):
        i, j, o = Fp[:, k], Fp[:, (k + 1) % 3], Fp[:, (k + 2) % 3]
        a, b = V[i] - V[o], V[j] - V[o]
        cross = np.linalg.norm(np.cross(a, b), axis=1)
        cot = np.einsum("ij,ij->i", a, b) / np.maximum(cross, 1e-300)
        wk = np.clip(0.5 * cot, 0.0, tol.RELAX_MAX_WEIGHT)
        I += [i, j]
        J += [j, i]
        w += [wk, wk]
    return np.concatenate(I), np.concatenate(J), np.concatenate(w)


def _harmonic(rel: JointRelaxation, W, patch) -> np.ndarray | None:
    """Positions of the ``patch`` vertices whose displacement from the input is harmonic
    (clamped cotangent weights) and equals ``W``'s on the patch's border; None where the
    patch has no border or its system is singular."""
    V = rel.V
    n = len(V)
    inside = np.zeros(n, dtype=bool)
    inside[patch] = True
    Ia, Ja, wa = _cotangents(V, rel.F[rel.faces_of(patch)])
    keep = inside[Ia]
    rows, cols, wv = Ia[keep], Ja[keep], wa[keep]
    border = ~inside[cols]
    if not border.any():
        return None
    local = np.full(n, -1, dtype=np.int64)
    local[patch] = np.arange(len(patch))
    k = len(patch)
    diag = np.bincount(local[rows], weights=wv, minlength=k)
    off = ~border
    A = sp.csc_matrix((np.concatenate([diag, -wv[off]]),
                       (np.concatenate([np.arange(k), local[rows[off]]]),
                        np.concatenate([np.arange(k), local[cols[off]]]))), shape=(k, k))
    rhs = np.zeros((k, 3))
    np.add.at(rhs, local[rows[border]], wv[border, None] * (W[cols[border]] - V[cols[border]]))
    try:
        d = splu(A).solve(rhs)
    except RuntimeError:                     # singular: a patch cut off by zero weights
        return None
    out = V[patch] + d
    return out if np.all(np.isfinite(out)) else None


@dataclass(frozen=True)
class _Polish:
    """The as-rigid-as-possible system of :func:`polished`, made once per stroke (on the
    first bend the patches leave folded).

    ``free``: the vertices it moves (the region's skin less ``held`` and the pieces of it
    that touch nothing held). ``ai``, ``aj``: every half-edge of the faces round them
    (:func:`_cotangents`); ``rot``: three sparse matrices, the k-th summing each
    half-edge's weight times the k-th coordinate of its rest vector into its ``ai``'s row,
    so that ``rot[k] @ (X[ai] - X[aj])`` is the k-th row of each vertex's covariance (a row
    per vertex of those faces). ``ri``, ``rj``, ``e``: the half-edges from a free vertex,
    their ends as rows of ``rot`` and their rest vectors; ``inner`` sums them (half weight)
    into their free vertex's row of the system; ``outer`` and ``held``: the weights of those
    that end at a vertex that stays, and that vertex. ``ring``: the vertices of ``rot``'s
    rows. ``lu``: the system's factors."""

    free: np.ndarray
    ai: np.ndarray
    aj: np.ndarray
    rot: tuple
    ri: np.ndarray
    rj: np.ndarray
    e: np.ndarray
    inner: Any
    outer: Any
    held: np.ndarray
    ring: np.ndarray
    lu: Any


def _polish_system(rel: JointRelaxation) -> _Polish | None:
    """The :class:`_Polish` of ``rel``, made on first use and kept; None where nothing can
    move, more than ``tolerances.RELAX_POLISH_VERTICES`` could, or the system is
    singular."""
    with rel._lock:
        if not rel._polish:
            rel._polish.append(_make_polish(rel))
    return rel._polish[0]


def _make_polish(rel: JointRelaxation) -> _Polish | None:
    V, n = rel.V, len(rel.V)
    free = rel.movable.copy()
    free[rel.held] = False
    if not free.any() or free.sum() > tol.RELAX_POLISH_VERTICES:
        return None
    Fp = rel.F[rel.faces_of(np.flatnonzero(free))]
    ai, aj, aw = _cotangents(V, Fp)
    # A piece of the skin that touches nothing held would float: it stays as the bend put it.
    both = free[ai] & free[aj]
    g = sp.coo_matrix((np.ones(int(both.sum())), (ai[both], aj[both])), shape=(n, n))
    _, label = connected_components(g, directed=False)
    tied = np.zeros(int(label.max()) + 1, dtype=bool)
    tied[label[ai[free[ai] & ~free[aj]]]] = True
    free &= tied[label]
    rows = free[ai]
    if not rows.any():
        return None
    i, j, w = ai[rows], aj[rows], aw[rows]
    ring = np.unique(Fp)
    at = np.full(n, -1, dtype=np.int64)
    at[ring] = np.arange(len(ring))
    fv = np.flatnonzero(free)
    local = np.full(n, -1, dtype=np.int64)
    local[fv] = np.arange(len(fv))
    k, h = len(fv), len(i)
    inn = free[j]
    diag = np.bincount(local[i], weights=w, minlength=k)
    A = sp.csc_matrix((np.concatenate([diag, -w[inn]]),
                       (np.concatenate([np.arange(k), local[i[inn]]]),
                        np.concatenate([np.arange(k), local[j[inn]]]))), shape=(k, k))
    try:
        lu = splu(A)
    except RuntimeError:                     # singular: a piece cut off by zero weights
        return None
    out = ~inn
    m = int(out.sum())
    ae = V[ai] - V[aj]
    return _Polish(
        fv, ai, aj,
        tuple(sp.csr_matrix((aw * ae[:, c], (at[ai], np.arange(len(ai)))),
                            shape=(len(ring), len(ai))) for c in range(3)),
        at[i], at[j], V[i] - V[j],
        sp.csr_matrix((0.5 * w, (local[i], np.arange(h))), shape=(k, h)),
        sp.csr_matrix((w[out], (local[i[out]], np.arange(m))), shape=(k, m)),
        j[out], ring, lu)


def _det3(M) -> np.ndarray:
    """(k,) the determinants of the (k, 3, 3) matrices ``M``, by cofactors (LAPACK's batched
    determinant is an LU per matrix)."""
    return (M[:, 0, 0] * (M[:, 1, 1] * M[:, 2, 2] - M[:, 1, 2] * M[:, 2, 1])
            - M[:, 0, 1] * (M[:, 1, 0] * M[:, 2, 2] - M[:, 1, 2] * M[:, 2, 0])
            + M[:, 0, 2] * (M[:, 1, 0] * M[:, 2, 1] - M[:, 1, 1] * M[:, 2, 0]))


def polished(rel: JointRelaxation, W, iterations: int, turns: Turns | None = None
             ) -> tuple | None:
    """(free, positions): the region's skin (less ``rel.held`` and the pieces that touch
    nothing held) made as rigid as possible (Sorkine and Alexa's local and global steps,
    ``iterations`` of them, clamped cotangent weights), starting from ``W`` with every other
    vertex where ``W`` has it; None where nothing can move or the result is not finite.
    With ``turns``, the first step's rotations are the bend's (:class:`Turns`), not those
    that fit ``W`` best."""
    ps = _polish_system(rel)
    if ps is None:
        return None
    X = np.array(W, dtype=np.float64, copy=True)
    for k in range(iterations):
        if k == 0 and turns is not None:
            R = turns.rotations(ps.ring)
            b = np.einsum("hab,hb->ha", R[ps.ri] + R[ps.rj], ps.e)
            X[ps.free] = ps.lu.solve(ps.inner @ b + ps.outer @ X[ps.held])
            continue
        d = X[ps.ai] - X[ps.aj]
        S = np.stack([np.asarray(r @ d) for r in ps.rot], axis=1)
        u, _, vt = np.linalg.svd(S)
        flip = _det3(u) * _det3(vt) < 0
        u[flip, :, 2] *= -1                    # the nearest rotation, not a reflection
        R = np.matmul(vt.transpose(0, 2, 1), u.transpose(0, 2, 1))
        b = np.einsum("hab,hb->ha", R[ps.ri] + R[ps.rj], ps.e)
        X[ps.free] = ps.lu.solve(ps.inner @ b + ps.outer @ X[ps.held])
    out = X[ps.free]
    return (ps.free, out) if np.all(np.isfinite(out)) else None


#: Faces whose corners are gathered at a time for their boxes (bounds the temporary).
_BOX_CHUNK = 1 << 18


def faces_near(X, F, lo, hi) -> np.ndarray:
    """The faces of ``F`` (indices, increasing) whose boxes at ``X`` overlap the closed box
    ``lo``..``hi``: the kernels' one pass over the faces where they are loaded, else
    :func:`faces_near_numpy` (the same faces)."""
    fast = compiled.faces_near(X, F, lo, hi)
    return fast if fast is not None else faces_near_numpy(X, F, lo, hi)


def faces_near_numpy(X, F, lo, hi) -> np.ndarray:
    """:func:`faces_near` in numpy, ``_BOX_CHUNK`` faces at a time."""
    out = []
    for k in range(0, len(F), _BOX_CHUNK):
        T = X[F[k:k + _BOX_CHUNK]]
        inside = np.all((T.min(axis=1) <= hi) & (T.max(axis=1) >= lo), axis=1)
        out.append(np.flatnonzero(inside) + k)
    return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


def _near(rel: JointRelaxation, W, boxes: MeshBoxes | None, P) -> np.ndarray:
    """The faces (increasing) whose boxes at ``W`` overlap the box of the points ``P``
    (k, 3): those a patch moving through them can run into. With ``boxes`` (the chunks'
    boxes at ``W``) only the groups near it are tested, else every face (the same faces)."""
    lo, hi = P.min(axis=0), P.max(axis=0)
    if boxes is None:
        return faces_near(W, rel.F, lo, hi)
    maybe = boxes.near_box(lo, hi)
    return maybe[faces_near(W, rel.F[maybe], lo, hi)]


def _try(rel: JointRelaxation, W, patch, boxes: MeshBoxes | None = None, X=None):
    """(gain, positions, moved faces, (folds, crossings) after) of relaxing ``patch`` in
    ``W`` (:func:`_harmonic`, or to the positions ``X`` where given), or None where that adds
    a fold or a face through a face among the faces it moves, or mends nothing. ``W`` is
    changed in the patch while the relaxed patch is measured and then given back its own
    values (no copy of the whole mesh per patch)."""
    if X is None:
        X = _harmonic(rel, W, patch)
    if X is None:
        return None
    moved = rel.faces_of(patch)
    pairs = rel.pairs_of(moved)
    corners = rel.F[moved].ravel()
    held = W[patch]                                     # (a copy: fancy indexing)
    P = [W[corners]]
    W[patch] = X
    try:
        P.append(W[corners])
    finally:
        W[patch] = held
    near = _near(rel, W, boxes, np.concatenate(P))
    before = (int(folds(rel, W, pairs).sum()), int(faces_crossing(W, rel.F, moved, near).sum()))
    W[patch] = X
    try:
        after = (int(folds(rel, W, pairs).sum()),
                 int(faces_crossing(W, rel.F, moved, near).sum()))
    finally:
        W[patch] = held
    if after[0] > before[0] or after[1] > before[1] or after == before:
        return None
    return 2 * (before[1] - after[1]) + (before[0] - after[0]), X, moved, after


def _followed(rel: JointRelaxation, W, free, X) -> tuple:
    """(vertices, positions): the polish's ``free`` vertices at ``X`` and the attached pieces
    (``rel.attached``) tied to skin among them, each moved by the solves' own rigid fit
    (``skinning.AttachedPieces.fit``) to where the skin it is tied to takes it (each vertex
    by the mean displacement of its tied skin vertices), so that an eye or a nail stays on
    the part it sits on. Pieces tied to skin the polish leaves are left out."""
    if not rel.attached:
        return free, X
    att, starts, bind = rel.attached
    n = len(W)
    at = np.full(n, -1, dtype=np.int64)
    at[free] = np.arange(len(free))
    row = np.full(n, -1, dtype=np.int64)
    row[att] = np.arange(len(att))
    r, skin = row[bind[:, 0]], bind[:, 1]
    keep = (r >= 0) & (at[skin] >= 0)
    if not keep.any():
        return free, X
    r, skin = r[keep], skin[keep]
    count = np.maximum(np.bincount(r, minlength=len(att)), 1)
    d = X[at[skin]] - W[skin]
    shift = np.column_stack([np.bincount(r, d[:, k], minlength=len(att)) for k in range(3)])
    before = W[att]
    Y = before + shift / count[:, None]
    piece = np.repeat(np.arange(len(starts) - 1), np.diff(starts))
    rest = rel.V[att]
    means = np.column_stack([np.bincount(piece, rest[:, k]) for k in range(3)]) \
        / np.maximum(np.bincount(piece), 1)[:, None]
    AttachedPieces(np.arange(len(att)), piece, rest - means[piece]).fit(Y, before)
    moved = np.flatnonzero((Y != before).any(axis=1))
    return np.concatenate([free, att[moved]]), np.vstack([X, Y[moved]])


def relaxed(rel: JointRelaxation, U, turns: Turns | None = None) -> np.ndarray:
    """``U`` (n, 3) with its joints relaxed: each patch round the folds it adds harmonic
    where that mends it; where folds are left, the whole skin polished as rigid as possible
    (:func:`polished`, ``tolerances.RELAX_POLISH``; with ``turns``, started from them and,
    unless that mends every fold, from the rotations that fit, the one that mends more
    kept; the attached pieces following, :func:`_followed`) where that mends more than it
    breaks, and the patches round what is left tried again (module docstring); ``U`` itself
    when it folds nothing."""
    bad = folded_pairs(rel, U)
    if not len(bad):
        return U
    W = np.array(U, dtype=np.float64, copy=True)
    boxes = boxes_at(W, rel.boxes, rel.V) if rel.boxes is not None else None
    boxes = _mend(rel, W, bad, boxes)
    bad = folded_pairs(rel, W)
    if not len(bad) or not tol.RELAX_POLISH:
        return W
    best: tuple | None = None                  # (gain, free, positions, left after)
    for start in ([turns, None] if turns is not None else [None]):
        got = polished(rel, W, tol.RELAX_POLISH, start)
        if got is not None:
            got = _followed(rel, W, *got)
        tried = None if got is None else _try(rel, W, got[0], boxes, got[1])
        if got is not None and tried is not None and (best is None or tried[0] > best[0]):
            best = (tried[0], got[0], got[1], tried[3])
        if best is not None and best[3] == (0, 0):         # mended: the other start can wait
            break
    if best is None:
        return W
    free, X = best[1], best[2]
    W[free] = X
    if boxes is not None:
        boxes = boxes.moved(W, free)
    bad = folded_pairs(rel, W)
    if len(bad):
        _mend(rel, W, bad, boxes)
    return W


def _mend(rel: JointRelaxation, W, bad, boxes: MeshBoxes | None) -> MeshBoxes | None:
    """Relax, in ``W`` (changed in place), the patch round each of the folded pairs ``bad``
    where that mends it (the smaller patch, else the larger, ``tolerances.RELAX_RINGS``);
    returns ``boxes`` moved with it."""
    seeds = np.unique(rel.F[rel.faces[np.concatenate([rel.fa[bad], rel.fb[bad]])]].ravel())
    seeds = seeds[rel.movable[seeds]]
    small, large = tol.RELAX_RINGS
    for patch in _patches(rel, rel.grown(seeds, small)):
        best = _try(rel, W, patch, boxes)
        if best is None or best[3] != (0, 0):            # not mended: try the larger patch
            wider = rel.grown(patch, large - small)
            other = _try(rel, W, wider, boxes)
            if other is not None and (best is None or other[0] > best[0]):
                best, patch = other, wider
        if best is not None:
            W[patch] = best[1]
            if boxes is not None:
                boxes = boxes.moved(W, patch)
    return boxes
