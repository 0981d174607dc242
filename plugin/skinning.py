"""Skinning (paper 4.3): each region vertex hangs on its closest point of the curve.

The closest point is found over the curve's segments (not just its nodes); its normalized arc
length is the vertex's parameter s in [0, 1].
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

from . import tolerances as tol
from .parallel import for_chunks
from .polyline import arc_length_parameters, point_at
from .smoothing import RingValues, SmoothingBasis, SmoothingData, region_smoothing, smoothing_solve
from .spatial import bounds

if TYPE_CHECKING:
    from .region_of_interest import Region


def closest_point_parameters(X, C, chunk: int | None = None) -> np.ndarray:
    """Normalized arc length of the closest point of the polyline ``C`` to each point of ``X``.

    Vectorized over chunks of points. Per point, the nearest node comes from one float32
    matrix product over the chunk's candidate nodes: the nodes of those groups of ``_GROUP``
    consecutive nodes that come near some point of the chunk (a group's centre node and
    radius bound its nodes' distances, and the farther groups enter through that bound only).
    The segments around the nearest node (``_WINDOW`` on each side) are measured exactly in
    float64 and the closest kept. That is the closest of all segments wherever every node
    beyond them is provably farther (a segment whose two ends are at least d from a point
    comes no closer than sqrt(d^2 - |seg|^2 / 4); float32 rounding taken into account):
    nearly every point of a limb. The few others (a point nearly as close to a far part of
    the curve) are measured against every candidate segment, the winner and its neighbours
    again in float64, as before.

    Parameters
    ----------
    X : (n, 3) float array
        Query points.
    C : (k, 3) float array
        Polyline nodes, k >= 2.
    chunk : int, optional
        Rows per chunk at most (default ``tolerances.CLOSEST_POINT_CHUNK``, read at call
        time, as ``tolerances.CLOSEST_POINT_CELLS`` is).

    Returns
    -------
    s : (n,) float array
        Parameters in [0, 1].
    """
    chunk = int(tol.CLOSEST_POINT_CHUNK if chunk is None else chunk)     # read at call time
    X = np.asarray(X, dtype=np.float64)
    cv = _Curve.of(np.asarray(C, dtype=np.float64), chunk)
    s_out = np.empty(len(X))

    def part(sl):                             # rows sl: independent of the other rows
        for a in range(sl.start, sl.stop, _ROWS):
            b = min(sl.stop, a + _ROWS)
            s_out[a:b] = _closest_block(cv, X[a:b] - cv.origin)
    for_chunks(part, len(X))
    return s_out


@dataclass(frozen=True)
class _Curve:
    """What :func:`closest_point_parameters` measures every point against, made once per
    curve: its segments (relative to ``origin``, the nodes' mean, to limit cancellation in
    |x - a|^2), the float32 matrices whose products with a point augmented by a 1 give the
    squared distances, the nodes' groups and their bounds, and the rows per chunk."""

    origin: np.ndarray
    A: np.ndarray                 # segment starts (K, 3)
    D: np.ndarray                 # segment vectors (K, 3)
    DDsafe: np.ndarray            # |d|^2, 1 where a segment is a point
    tnode: np.ndarray             # the nodes' arc-length parameters (K + 1,)
    B1: np.ndarray                # (4, K): q = (y - a).d
    B2: np.ndarray                # (4, K): |a|^2 - 2 y.a
    DD32: np.ndarray
    iDD32: np.ndarray
    seg_lo: np.ndarray            # the segments' boxes
    seg_hi: np.ndarray
    corner: np.ndarray            # (8, 3) bool: a box's corners
    Bn: np.ndarray                # (4, K + 1): |c|^2 - 2 y.c
    cmax: float
    L2: float                     # the longest segment's squared length
    Ac: list                      # A and D a coordinate at a time
    Dc: list
    grp: np.ndarray               # each node's group
    rad_max: np.float32           # no node farther than this from its group's centre
    BgT: np.ndarray               # (ng, 4): the groups' centres' rows of Bn
    reach: np.float32
    node_rows: int                # rows per chunk: a chunk's float32 work arrays hold at
    seg_rows: int                 # most CLOSEST_POINT_CELLS values

    @property
    def K(self) -> int:
        return len(self.D)

    @classmethod
    def of(cls, C, chunk: int) -> _Curve:
        origin = C.mean(axis=0)
        A = C[:-1] - origin
        D = np.diff(C, axis=0)
        K = len(D)
        cells = int(tol.CLOSEST_POINT_CELLS)
        node_rows = max(1, min(chunk, max(64, cells // (K + 1))))
        seg_rows = max(1, min(chunk, max(64, cells // (3 * K))))
        DD = np.einsum("ij,ij->i", D, D)
        DDsafe = np.where(DD > 0, DD, 1.0)
        AD = np.einsum("ij,ij->i", A, D)
        AA = np.einsum("ij,ij->i", A, A)
        # With c = clip(q, 0, |d|^2), q = (y - a).d, the squared distance to a segment is
        # |y|^2 + (|a|^2 - 2 y.a) + c (c - 2 q) / |d|^2; |y|^2 is common to all segments.
        # Both brackets come out of matrix products with y augmented by a 1.
        B1 = np.vstack([D.T, -AD[None]]).astype(np.float32)
        B2 = np.vstack([-2.0 * A.T, AA[None]]).astype(np.float32)
        Pn = C - origin                                            # nodes (K + 1, 3)
        PP = np.einsum("ij,ij->i", Pn, Pn)
        Bn = np.vstack([-2.0 * Pn.T, PP[None]]).astype(np.float32)
        cmax = float(np.sqrt(PP.max()))
        L2 = float(DD.max())
        # the nodes in groups of _GROUP, each with a centre node, all within rad_max of it:
        # a point's distance to a centre less rad_max bounds its distance to the group's nodes
        ng = -(-(K + 1) // _GROUP)
        mid = np.minimum(np.arange(ng) * _GROUP + _GROUP // 2, K)
        grp = np.arange(K + 1) // _GROUP
        rad_max = np.float32(float(np.linalg.norm(Pn - Pn[mid[grp]], axis=1).max())
                             * (1 + 1e-6) + 1e-12 * (cmax + 1.0))
        return cls(origin, A, D, DDsafe, arc_length_parameters(C), B1, B2,
                   DD.astype(np.float32), (1.0 / DDsafe).astype(np.float32),
                   np.minimum(A, A + D), np.maximum(A, A + D),
                   np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], dtype=bool),
                   Bn, cmax, L2, [np.ascontiguousarray(A[:, c]) for c in range(3)],
                   [np.ascontiguousarray(D[:, c]) for c in range(3)], grp, rad_max,
                   np.ascontiguousarray(Bn[:, mid].T), np.float32(2.0 * np.sqrt(L2)),
                   node_rows, seg_rows)


def _by_segments(cv: _Curve, Y, Y1) -> np.ndarray:
    """Parameters of the points ``Y`` (m, 3) (``Y1``: float32, augmented by a 1) against
    every candidate segment: the general case."""
    A, D, K = cv.A, cv.D, cv.K
    m = len(Y)
    seg = np.empty(m, dtype=np.intp)
    for i0 in range(0, m, cv.seg_rows):       # chunks of vertices, each a matrix product
        Yc = Y1[i0:i0 + cv.seg_rows]
        # Exact pruning: no point of the chunk's box is farther from its closest segment than
        # UB (the distance to a segment is convex, so its maximum over the box is at a
        # corner); a segment whose box is farther than UB from the chunk's box cannot win.
        Y64 = Y[i0:i0 + cv.seg_rows]
        lo, hi = bounds(Y64)
        ub = _point_segment_distance(np.where(cv.corner, hi, lo), A, D,
                                     cv.DDsafe).max(axis=0).min()
        gap = np.maximum(np.maximum(cv.seg_lo - hi, lo - cv.seg_hi), 0.0)
        cand = np.flatnonzero(np.einsum("ij,ij->i", gap, gap)
                              <= ub * ub * (1 + 1e-9) + 1e-300)
        q = Yc @ cv.B1[:, cand]
        wq = Yc @ cv.B2[:, cand]
        c = np.maximum(q, 0.0)
        np.minimum(c, cv.DD32[cand], out=c)
        q *= -2.0
        q += c
        q *= c
        q *= cv.iDD32[cand]
        wq += q
        seg[i0:i0 + cv.seg_rows] = cand[np.argmin(wq, axis=1)]
    # Exact float64 measure of the winner; where its closest point is a node (t clipped to 0
    # or 1) the neighbour segment through that node may be closer by float32 rounding.
    so, d_out, t_out = _on_segment(Y, seg, A, D, cv.DDsafe, cv.tnode)
    for off, at in ((-1, 0.0), (1, 1.0)):
        i = np.flatnonzero((t_out == at) & (seg + off >= 0) & (seg + off < K))
        if len(i):
            s2, d2, _ = _on_segment(Y[i], seg[i] + off, A, D, cv.DDsafe, cv.tnode)
            better = d2 < d_out[i]
            so[i[better]] = s2[better]
    return so


def _by_nodes(cv: _Curve, Yc, YcT, yyc) -> tuple:
    """One chunk's nearest node ``j`` (float32 products), the squared distance less |y|^2 to
    the nearest node beyond its window, and a bound on the skipped groups' nodes."""
    K, w, grp = cv.K, _WINDOW, cv.grp
    m = len(Yc)
    sl32 = (1e-6 * (np.sqrt(yyc) + cv.cmax) ** 2).astype(np.float32)
    # squared distances to the groups' centres, a group per row (reductions over the groups
    # then run along whole rows). The nearest centre bounds each point's nearest node from
    # above (u); a group whose centre is farther than u + rad from every point has its nodes
    # farther than u (a point's nearest) plus two segments: neither a point's nearest nor
    # close enough to matter below, only its bound enters.
    dc = cv.BgT @ YcT                                          # (ng, m)
    dc += yyc.astype(np.float32)
    u = dc.min(axis=0)
    u += sl32
    u = np.sqrt(u, out=u)
    u += cv.reach + cv.rad_max
    u *= u
    u += sl32
    skip = (dc > u).all(axis=1)
    if skip.any():                        # nodes of skipped groups: at least far from y
        far = dc[skip].min(axis=0)
        far -= sl32
        np.maximum(far, 0.0, out=far)
        far = np.sqrt(far, out=far)
        far -= cv.rad_max
        np.maximum(far, 0.0, out=far)
        far *= far
    else:
        far = np.full(m, np.inf, np.float32)
    cand = np.flatnonzero(~skip[grp])
    Dn = Yc @ cv.Bn[:, cand]                                   # |c|^2 - 2 y.c, float32 (m, c)
    at = np.argmin(Dn, axis=1)
    j = cand[at]
    # the nearest node beyond the window's segments (all but j-w+1 .. j+w-1): each of those
    # that is a candidate masked in its column (one that is not: j's again)
    where = np.full(K + 2 * w, -1, dtype=np.intp)
    where[cand + w] = np.arange(len(cand))
    rows = np.arange(m) * len(cand)
    flat = Dn.reshape(-1)
    for off in range(-w + 1, w):
        col = where[j + (off + w)]
        col = np.where(col >= 0, col, at)
        col += rows
        flat[col] = np.inf
    rows += np.argmin(Dn, axis=1)                            # argmin: faster than min here
    return j, flat[rows].astype(np.float64), far.astype(np.float64)


def _closest_block(cv: _Curve, Y) -> np.ndarray:
    """Parameters of a block of points ``Y`` (m, 3), relative to ``cv.origin`` (their work
    arrays stay small): the nearest node's window measured exactly, the unproven rows by
    :func:`_by_segments`."""
    K, w, tnode = cv.K, _WINDOW, cv.tnode
    m = len(Y)
    Y1 = np.empty((m, 4), dtype=np.float32)
    Y1[:, :3] = Y
    Y1[:, 3] = 1.0
    Y1T = np.ascontiguousarray(Y1.T)
    y = [np.ascontiguousarray(Y[:, c]) for c in range(3)]
    yy = y[0] * y[0]
    yy += y[1] * y[1]
    yy += y[2] * y[2]
    j = np.empty(m, dtype=np.intp)
    beyond = np.empty(m)                      # squared distance to the nearest node beyond
    for i0 in range(0, m, cv.node_rows):
        c = slice(i0, i0 + cv.node_rows)
        j[c], dn, far2 = _by_nodes(cv, Y1[c], Y1T[:, c], yy[c])
        dn += yy[c]
        beyond[c] = np.minimum(dn, far2)
    # the segments around the nearest node, exactly (float64, a coordinate at a time)
    best_d = np.full(m, np.inf)
    best_k = np.zeros(m, dtype=np.intp)
    best_t = np.zeros(m)
    for off in range(-w, w):
        kk = j + off
        inside = (kk >= 0) & (kk < K)
        np.clip(kk, 0, K - 1, out=kk)
        dk = [cv.Dc[q][kk] for q in range(3)]
        r = [y[q] - cv.Ac[q][kk] for q in range(3)]
        t = r[0] * dk[0]
        t += r[1] * dk[1]
        t += r[2] * dk[2]
        t /= cv.DDsafe[kk]
        np.clip(t, 0.0, 1.0, out=t)
        d2 = np.zeros(m)
        for q in range(3):
            dk[q] *= t
            r[q] -= dk[q]
            r[q] *= r[q]
            d2 += r[q]
        better = inside & (d2 < best_d)
        best_d[better], best_k[better], best_t[better] = d2[better], kk[better], t[better]
    so = tnode[best_k] + best_t * (tnode[best_k + 1] - tnode[best_k])
    # proven where every node beyond is farther than sqrt(best^2 + |seg|^2 / 4), with room
    # for the float32 rounding of |y|^2 + (|c|^2 - 2 y.c)
    slack = 1e-6 * (np.sqrt(yy) + cv.cmax) ** 2
    todo = np.flatnonzero(~(best_d <= beyond - 0.25 * cv.L2 - slack))
    if len(todo):
        so[todo] = _by_segments(cv, Y[todo], Y1[todo])
    return so


#: Segments measured exactly on each side of a point's nearest node.
_WINDOW = 2

#: Nodes per group: a chunk measures the nodes of the groups near its points only.
_GROUP = 8

#: Rows whose work arrays the kernel holds at once (per thread).
_ROWS = 32768


def _on_segment(Y, j, A, D, DDsafe, tnode):
    """Parameter, squared distance and segment t of the closest point of segment j to Y."""
    R = Y - A[j]
    Dj = D[j]
    t = np.clip(np.einsum("ij,ij->i", R, Dj) / DDsafe[j], 0.0, 1.0)
    R -= t[:, None] * Dj
    return tnode[j] + t * (tnode[j + 1] - tnode[j]), np.einsum("ij,ij->i", R, R), t


def _point_segment_distance(P, A, D, DDsafe):
    """(p, K) distances from points ``P`` (p, 3) to segments a + t d."""
    R = P[:, None, :] - A[None]
    t = np.clip(np.einsum("pki,ki->pk", R, D) / DDsafe, 0.0, 1.0)
    R -= t[..., None] * D[None]
    return np.sqrt(np.einsum("pki,pki->pk", R, R))


def virtual_vertex_parameters(region, C) -> np.ndarray:
    """Parameters s (g,) on curve ``C`` (k, 3) of a region's virtual vertices (paper 4.3: each
    carries one rigid part)."""
    vv = np.asarray(region.virtual_vertices, dtype=np.float64).reshape(-1, 3)
    if len(vv) == 0:
        return np.zeros(0)
    return closest_point_parameters(vv, C)


@dataclass(frozen=True)
class AttachedPieces:
    """The separate components that sit on the region (``Region.attached``: an eye, a tooth, a
    garment), which the solves move rigidly: each piece by the rigid motion (or, for a scale,
    the similarity) that best fits where the region's field puts its vertices (Kabsch). The
    field is the skin's under them (each vertex is tied into the region's smoothing), so
    pieces that touch follow one motion and an eye keeps its socket.

    Attributes
    ----------
    rows : (a,) int array
        Their vertices, piece by piece.
    piece : (a,) int array
        The piece of each row.
    centred : (a, 3) float array
        Rest positions less their piece's rest centre.
    """

    rows: np.ndarray
    piece: np.ndarray
    centred: np.ndarray

    @classmethod
    def of(cls, V, region) -> AttachedPieces | None:
        rows = np.asarray(region.attached, dtype=np.int64)
        if not len(rows):
            return None
        starts = np.asarray(region.attached_starts, dtype=np.int64)
        piece = np.repeat(np.arange(len(starts) - 1), np.diff(starts))
        X = np.asarray(V, dtype=np.float64)[rows]
        return cls(rows, piece, X - _piece_means(X, piece, len(starts) - 1)[piece])

    def fit(self, U, V, similarity=False) -> None:
        """Move each piece of ``U`` (n, 3; written in place) by the rigid motion (with
        ``similarity``, rotation, translation and one scale) that best fits its rows of ``U``
        to its rest shape; a piece the solve left at ``V`` stays bitwise, and one with a
        non-finite row is left as it is."""
        p = int(self.piece[-1]) + 1
        Y = U[self.rows]
        moved = np.zeros(p, dtype=bool)
        moved[self.piece[np.any(Y != V[self.rows], axis=1)]] = True
        if not moved.any():
            return
        cy = _piece_means(Y, self.piece, p)
        X = self.centred
        H = np.empty((p, 3, 3))
        for i in range(3):
            for j in range(3):
                H[:, i, j] = np.bincount(self.piece, X[:, i] * Y[:, j], minlength=p)
        bad = ~np.isfinite(H).all(axis=(1, 2))    # left as the solve put them (and refused
        H[bad] = np.eye(3)                        # there: checked_result); no SVD error
        moved &= ~bad
        Us, S, Vt = np.linalg.svd(H)
        d = np.sign(np.linalg.det(np.matmul(Us, Vt)))
        d[d == 0] = 1.0
        Us[:, :, 2] *= d[:, None]
        R = np.matmul(Us, Vt)                     # rows x: x @ R is the rotated row
        if similarity:
            S[:, 2] *= d
            xx = np.bincount(self.piece, np.einsum("ij,ij->i", X, X), minlength=p)
            R *= np.where(xx > 0, S.sum(axis=1) / np.where(xx > 0, xx, 1.0), 1.0)[:, None, None]
        out = np.einsum("ai,aij->aj", X, R[self.piece]) + cy[self.piece]
        keep = moved[self.piece]
        U[self.rows[keep]] = out[keep]


def _piece_means(X, piece, p) -> np.ndarray:
    count = np.maximum(np.bincount(piece, minlength=p), 1)
    return np.column_stack([np.bincount(piece, X[:, k], minlength=p) for k in range(3)]) \
        / count[:, None]


@dataclass
class SkinnedRegion:
    """A stroke's region skinned to its curve (paper 4.3): what a bend, a twist and a scale
    share, built once per stroke by :func:`skin_region`.

    Attributes
    ----------
    V : (n, 3) float array
        Rest positions of the whole mesh (not copied; never written).
    curve : (k, 3) float array
        The curve the region hangs on (a bend's reference curve, a twist's axis).
    region : region_of_interest.Region
    idx : (r,) int array
        Region vertices.
    s : (r,) float array
        Their parameters (smoothed for a bend, paper 5.4).
    anchors : (r, 3) float array
        Their curve points R(s), about which they move.
    rest : (r, 3) float array
        Their rest positions (a contiguous copy, so an update reads no scattered rows).
    rigid : (g,) int array
        Rigid vertices.
    s_rigid : (p,) float array
        Parameter of each rigid part's virtual vertex (empty without rigid parts).
    parts : list of (g_i,) int arrays
        The vertices of each rigid part (``region.rigid_parts``).
    smoothing : smoothing.SmoothingData or None
        The smoothing system of the region's parameters (paper 5.4), or None.
    ring : smoothing.RingValues or None
        Values of its fixed ring.
    free : (r,) bool array or None
        Region rows in the system (the others, past the curve's far end, are held).
    attached : AttachedPieces or None
        The components that sit on the region (moved rigidly by :meth:`settle`), or None.
    basis : smoothing.SmoothingBasis or None
        The smoothing in closed form for a live drag, once built (``smoothing.drag_basis``;
        not part of a replay).
    """

    V: np.ndarray
    curve: np.ndarray
    region: Region
    idx: np.ndarray
    s: np.ndarray
    anchors: np.ndarray
    rest: np.ndarray
    rigid: np.ndarray
    s_rigid: np.ndarray
    parts: list
    smoothing: SmoothingData | None
    ring: RingValues | None
    free: np.ndarray | None
    attached: AttachedPieces | None
    basis: SmoothingBasis | None = field(default=None, init=False, repr=False, compare=False)

    def shared(self) -> dict:
        """The fields as keyword arguments (for the records that extend this one)."""
        return {f.name: getattr(self, f.name) for f in fields(SkinnedRegion) if f.init}

    def settle(self, U, similarity=False):
        """``U`` (n, 3) with the attached pieces moved rigidly (``AttachedPieces.fit``, in
        place); every solve's last step. Returns ``U``."""
        if self.attached is not None:
            self.attached.fit(U, self.V, similarity)
        return U


def skin_region(V, C, region: Region, adjacency=None, smooth=False,
                smooth_s=False, diagonal=None) -> SkinnedRegion:
    """Skin the region to the curve ``C`` (k, 3): each vertex's parameter s, its curve point
    and the rigid parts' virtual vertices; with ``smooth`` (which needs the mesh's
    ``adjacency``) the smoothing system of the region's parameters (paper 5.4), and with
    ``smooth_s`` s itself smoothed by it (a bend's, once per stroke). Vertices past the far end
    hang on the curve's last point: held, not smoothed. ``diagonal``: the mesh's bounding-box
    diagonal where the caller has it (``smoothing.smoothing_precomputation``)."""
    V = np.asarray(V, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    idx = region.region
    rest = np.take(V, idx, axis=0)
    s = closest_point_parameters(rest, C)
    s_rigid = virtual_vertex_parameters(region, C)
    smoothing = ring = free = None
    bindings = np.asarray(region.bindings, dtype=np.int64).reshape(-1, 2)
    if smooth:
        if len(bindings) and adjacency is not None:
            # attached pieces: the skin's field (the region's rows: all its system reads)
            adjacency = adjacency.with_edges(bindings, rows=idx)
        smoothing, ring, free = region_smoothing(V, adjacency, region, idx, s >= 1.0,
                                                   diagonal)
        if smooth_s:
            s = s.copy()
            s[free] = np.clip(smoothing_solve(smoothing, s[free], ring(s_rigid, s)), 0.0, 1.0)
    anchors = point_at(C, s, arc_length_parameters(C))
    return SkinnedRegion(V, C, region, idx, s, anchors, rest, region.rigid, s_rigid,
                         region.rigid_parts, smoothing, ring, free,
                         AttachedPieces.of(V, region))
