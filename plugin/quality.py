"""Quality numbers of a deformed mesh beyond the paper: faces that pass through other faces,
faces folded onto their neighbours, and the enclosed volume, in numpy/scipy (a kernel: the
harness reports them per session, a test holds every recorded session to them); the crossing
test between two sets of faces, which the joint relaxation runs per patch, by the compiled
kernels where they are loaded.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import compiled
from .topology import edge_faces, face_normals, unique_edges

#: Two faces sharing an edge count as folded onto each other when their normals turn by more
#: than this (degrees): a crease sharper than 60 degrees of dihedral angle.
FOLD_DEGREES = 120.0

#: Faces tested against each other per chunk (memory stays a few hundred MB).
PAIR_CHUNK = 200_000

#: Faces of :func:`faces_crossing`'s first set whose box pairs are found at a time.
CROSSING_BLOCK = 4096


def volume(V, F) -> float:
    """The signed volume a closed mesh encloses (divergence theorem; open meshes: the cone
    from the origin)."""
    V = np.asarray(V, dtype=np.float64)
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _candidate_pairs(V, F):
    """Pairs of faces (i < j) whose bounding spheres overlap and that share no vertex."""
    from scipy.spatial import cKDTree
    T = V[F]
    c = T.mean(axis=1)
    r = np.linalg.norm(T - c[:, None, :], axis=2).max(axis=1)
    if not len(r):
        return np.zeros((0, 2), dtype=np.int64)
    # An artist's mesh mixes tiny faces with long ones (seams, caps, a loincloth): one radius
    # for all (twice the largest face's) pairs every face with thousands. Faces go into
    # levels of radius (doubling from the median); two levels meet within their two largest
    # radii, so each face meets only the faces near it of its own size or larger.
    med = max(float(np.median(r)), 1e-300)
    level = np.clip(np.floor(np.log2(np.maximum(r, med) / med)), 0, 60).astype(np.int64)
    members = [np.flatnonzero(level == k) for k in np.unique(level)]
    trees = [(m, cKDTree(c[m]), float(r[m].max())) for m in members]
    pairs: Any = []
    for a, (ma, ta, ra) in enumerate(trees):
        p = ta.query_pairs(2.0 * ra, output_type="ndarray")
        pairs.append(ma[p.reshape(-1, 2)])
        for mb, tb, rb in trees[a + 1:]:
            d = ta.sparse_distance_matrix(tb, ra + rb, output_type="ndarray")
            pairs.append(np.column_stack([ma[d["i"]], mb[d["j"]]]))
    pairs = np.vstack(pairs).astype(np.int64)
    pairs = np.column_stack([pairs.min(axis=1), pairs.max(axis=1)])
    if not len(pairs):
        return pairs.reshape(0, 2)
    i, j = pairs[:, 0], pairs[:, 1]
    near = np.linalg.norm(c[i] - c[j], axis=1) <= r[i] + r[j]
    i, j = i[near], j[near]
    Fi, Fj = F[i], F[j]
    share = (Fi[:, :, None] == Fj[:, None, :]).any(axis=(1, 2))
    return np.column_stack([i[~share], j[~share]])


def _edges_cross(P, Q, A, B, C, eps=1e-12):
    """(k,) bool: the segments P->Q pass through the interiors of the triangles ABC (strictly:
    touching and coplanar contact do not count)."""
    D = Q - P
    e1, e2 = B - A, C - A
    h = np.cross(D, e2)
    det = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(det) > eps * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1) * \
        np.linalg.norm(D, axis=1)
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = P - A
    u = inv * np.einsum("ij,ij->i", s, h)
    q = np.cross(s, e1)
    v = inv * np.einsum("ij,ij->i", D, q)
    t = inv * np.einsum("ij,ij->i", e2, q)
    return ok & (u > 0) & (v > 0) & (u + v < 1) & (t > 0) & (t < 1)


def self_intersecting_faces(V, F) -> np.ndarray:
    """(m,) bool: faces that pass through another face sharing no vertex with them (an edge of
    one crosses the other's interior). Coplanar contact is not counted, so flat fans (a
    cylinder's caps) do not show up after a rotation, as they do in MeshLab's test."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    hit = np.zeros(len(F), dtype=bool)
    pairs = _candidate_pairs(V, F)
    for k in range(0, len(pairs), PAIR_CHUNK):
        i, j = pairs[k:k + PAIR_CHUNK, 0], pairs[k:k + PAIR_CHUNK, 1]
        X = np.zeros(len(i), dtype=bool)
        for a, b in ((i, j), (j, i)):
            Ta, Tb = V[F[a]], V[F[b]]
            for e in range(3):
                X |= _edges_cross(Ta[:, e], Ta[:, (e + 1) % 3], Tb[:, 0], Tb[:, 1], Tb[:, 2])
        hit[i[X]] = True
        hit[j[X]] = True
    return hit


def overlapping_boxes(lo_a, hi_a, lo_b, hi_b) -> tuple[np.ndarray, np.ndarray]:
    """(i, j): every pair of a box ``i`` of a and a box ``j`` of b that overlap (closed
    boxes; ``lo``/``hi`` (k, 3)), each once, in no particular order. Sweep and prune along
    the axis the boxes spread most: two boxes overlap on an axis exactly when one's low end
    lies in the other's interval, which sorting the low ends finds by bisection; only those
    pairs are tested on the other axes (not every pair of boxes)."""
    lo_a, hi_a, lo_b, hi_b = (np.asarray(x, dtype=np.float64) for x in (lo_a, hi_a, lo_b, hi_b))
    if not len(lo_a) or not len(lo_b):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    ext = np.maximum(hi_a.max(axis=0), hi_b.max(axis=0)) - np.minimum(lo_a.min(axis=0),
                                                                       lo_b.min(axis=0))
    ax = int(np.argmax(ext))

    def within(lo_p, hi_p, lo_q, side):
        """(p, q) where q's low end lies in p's interval (from p's low end: ``side``)."""
        order = np.argsort(lo_q[:, ax], kind="stable")
        keys = lo_q[order, ax]
        start = np.searchsorted(keys, lo_p[:, ax], side=side)
        count = np.maximum(np.searchsorted(keys, hi_p[:, ax], side="right") - start, 0)
        p = np.repeat(np.arange(len(lo_p)), count)
        at = np.repeat(start - np.concatenate([[0], np.cumsum(count)[:-1]]), count)
        return p, order[at + np.arange(len(p))]
    i1, j1 = within(lo_a, hi_a, lo_b, "left")          # b starts in [lo_a, hi_a]
    j2, i2 = within(lo_b, hi_b, lo_a, "right")         # a starts in (lo_b, hi_b]
    i, j = np.concatenate([i1, i2]), np.concatenate([j1, j2])
    keep = np.all((lo_a[i] <= hi_b[j]) & (lo_b[j] <= hi_a[i]), axis=1)
    return i[keep], j[keep]


def faces_crossing(V, F, a, b) -> np.ndarray:
    """(len(a),) bool: which of the faces ``a`` (indices into ``F``) pass through one of the
    faces ``b`` sharing no vertex with them, at positions ``V`` (the test of
    :func:`self_intersecting_faces`, between two sets of faces): the kernels' where they are
    loaded, else :func:`faces_crossing_numpy` (the reference, the same booleans)."""
    if not len(a) or not len(b):
        return np.zeros(len(a), dtype=bool)
    fast = compiled.faces_crossing(V, F, a, b)
    return fast if fast is not None else faces_crossing_numpy(V, F, a, b)


def faces_crossing_numpy(V, F, a, b) -> np.ndarray:
    """:func:`faces_crossing` in numpy: the pairs whose boxes overlap
    (:func:`overlapping_boxes`, ``CROSSING_BLOCK`` faces of ``a`` at a time), less those
    sharing a vertex, tested edge by edge (:func:`_edges_cross`)."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    a, b = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
    out = np.zeros(len(a), dtype=bool)
    if not len(a) or not len(b):
        return out
    Ta, Tb = V[F[a]], V[F[b]]
    lo_a, hi_a, lo_b, hi_b = Ta.min(axis=1), Ta.max(axis=1), Tb.min(axis=1), Tb.max(axis=1)
    for k in range(0, len(a), CROSSING_BLOCK):
        blk = slice(k, k + CROSSING_BLOCK)
        i, j = overlapping_boxes(lo_a[blk], hi_a[blk], lo_b, hi_b)
        i += k
        share = (F[a[i]][:, :, None] == F[b[j]][:, None, :]).any(axis=(1, 2))
        i, j = i[~share], j[~share]
        X = np.zeros(len(i), dtype=bool)
        for P, Q in ((Ta[i], Tb[j]), (Tb[j], Ta[i])):
            for e in range(3):
                X |= _edges_cross(P[:, e], P[:, (e + 1) % 3], Q[:, 0], Q[:, 1], Q[:, 2])
        out[i[X]] = True
    return out


def _edge_pairs(F, n: int):
    """(fa, fb): the two faces of each edge that has two (the pairs a fold is between)."""
    E = unique_edges(F)[0]
    fa, fb = edge_faces(F, np.arange(len(F)), E, n)
    m = (fa >= 0) & (fb >= 0)
    return fa[m], fb[m]


def _pair_dots(X, F, fa, fb) -> np.ndarray:
    """The dot products of the pairs' face normals at positions ``X``."""
    N = face_normals(np.asarray(X, dtype=np.float64), F)
    return np.einsum("ij,ij->i", N[fa], N[fb])


def _faces_of_pairs(m: int, fa, fb, bad) -> np.ndarray:
    out = np.zeros(m, dtype=bool)
    out[fa[bad]] = True
    out[fb[bad]] = True
    return out


def folded_faces(V, F, degrees=None) -> np.ndarray:
    """(m,) bool: faces whose normal turns by more than ``degrees`` (default
    :data:`FOLD_DEGREES`, read at call time) against a neighbour across an edge."""
    degrees = FOLD_DEGREES if degrees is None else degrees
    F = np.asarray(F, dtype=np.int64)
    fa, fb = _edge_pairs(F, len(V))
    bad = _pair_dots(V, F, fa, fb) < np.cos(np.radians(degrees))
    return _faces_of_pairs(len(F), fa, fb, bad)


def folds_added(V, U, F, degrees=None) -> np.ndarray:
    """(m,) bool: faces of a pair (across an edge) that is folded in ``U`` (as in
    :func:`folded_faces`) and was not in ``V``, where the pair's angle changed at all (its
    normals' dot product by more than 1e-9): a sliver the deformation only moved rigidly,
    whose normal rounding turns, is no fold added."""
    degrees = FOLD_DEGREES if degrees is None else degrees
    F = np.asarray(F, dtype=np.int64)
    fa, fb = _edge_pairs(F, len(V))
    before, after = _pair_dots(V, F, fa, fb), _pair_dots(U, F, fa, fb)
    c = np.cos(np.radians(degrees))
    bad = (after < c) & ~(before < c) & (np.abs(after - before) > 1e-9)
    return _faces_of_pairs(len(F), fa, fb, bad)


@dataclass(frozen=True)
class Quality:
    """Quality of a deformation, input against result.

    Attributes
    ----------
    intersecting_before, intersecting_after : int
        Faces passing through other faces (:func:`self_intersecting_faces`).
    folded_before, folded_after : int
        Faces folded onto a neighbour (:func:`folded_faces`).
    volume_change : float
        Result's volume over the input's, minus 1 (0.02 is 2 % more).
    """

    intersecting_before: int
    intersecting_after: int
    folded_before: int
    folded_after: int
    volume_change: float

    @property
    def new_intersecting(self) -> int:
        return max(0, self.intersecting_after - self.intersecting_before)

    @property
    def new_folded(self) -> int:
        return max(0, self.folded_after - self.folded_before)

    def to_dict(self) -> dict:
        return {"intersecting faces": f"{self.intersecting_before} -> {self.intersecting_after}",
                "folded faces": f"{self.folded_before} -> {self.folded_after}",
                "volume": f"{100 * self.volume_change:+.2f} %"}


def quality(V, F, U, FU) -> Quality:
    """:class:`Quality` of the deformation of (V, F) into (U, FU)."""
    v0 = volume(V, F)
    return Quality(int(self_intersecting_faces(V, F).sum()),
                   int(self_intersecting_faces(U, FU).sum()),
                   int(folded_faces(V, F).sum()), int(folded_faces(U, FU).sum()),
                   volume(U, FU) / v0 - 1.0 if v0 else float("nan"))
