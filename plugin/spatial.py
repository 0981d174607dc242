"""Boxes over a mesh's faces, so that a plane or a screen window pays for the faces near it,
not for the whole mesh (a finger's stroke on a million-vertex scan).

Once per mesh (:class:`FaceGroups`) the vertices are cut into chunks of
``tolerances.SPATIAL_CHUNK`` (in their own order where that is compact, else along a Morton
curve of the first pose seen) and the faces are grouped by the chunks of their three
vertices. Per pose (:func:`mesh_boxes`) each chunk gets the box of its vertices: a few
reductions. A query classifies the chunks (wholly on one side of a plane, or of a screen
window, or not) and keeps the face groups whose chunks are not all wholly on one side: a
superset of the faces a whole-mesh pass would find, returned sorted, so the caller's exact
test gives the same answer. The order only makes the boxes tight (a deformed pose keeps its
chunks compact: deformations are continuous); it never changes a result.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import tolerances as tol


def bounds(V) -> tuple:
    """(lo, hi), each (d,): the per-coordinate least and greatest of the points ``V`` (n, d),
    n >= 1. An axis-0 reduction of a narrow array is slow on numpy 2.4: the rows are reduced
    in blocks of 1024 seen as one wide row each (contiguous, vectorized across it), then the
    block's 1024 points folded (exact, as any min and max; measured: docs/SETTINGS.md)."""
    V = np.asarray(V)
    n, d = V.shape[0], (V.shape[1] if V.ndim > 1 else 1)
    B = 1024
    if n < 4 * B or not V.flags.c_contiguous or V.ndim != 2:
        return (np.array([V[:, k].min() for k in range(d)]),
                np.array([V[:, k].max() for k in range(d)]))
    full = n // B * B
    W = V[:full].reshape(-1, B * d)
    lo = W.min(axis=0).reshape(B, d).min(axis=0)
    hi = W.max(axis=0).reshape(B, d).max(axis=0)
    if full < n:
        lo = np.minimum(lo, np.array([V[full:, k].min() for k in range(d)]))
        hi = np.maximum(hi, np.array([V[full:, k].max() for k in range(d)]))
    return lo, hi


def plane_distance(X, p, n) -> np.ndarray:
    """(k,) signed distances (times |n|) of the points ``X`` (k, 3) to the plane through ``p``
    with normal ``n``, written out per coordinate: each row's value does not depend on the
    other rows (a matrix product's may), so a subset's distances are bitwise the whole
    mesh's."""
    X = np.asarray(X, dtype=np.float64).reshape(-1, 3)
    n = np.asarray(n, dtype=np.float64)
    d = X[:, 0] * n[0]
    d += X[:, 1] * n[1]
    d += X[:, 2] * n[2]
    d -= float(np.dot(p, n))
    return d


def _spread(q) -> np.ndarray:
    """Bits 0-9 of ``q`` (an int array, 32 bits or more) spread to every third bit (the
    Morton interleave), in place where ``q`` is writable."""
    q &= 0x3FF
    for shift, mask in ((16, 0x030000FF), (8, 0x0300F00F), (4, 0x030C30C3), (2, 0x09249249)):
        q |= q << shift
        q &= mask
    return q


def morton_order(V) -> np.ndarray:
    """(n,) the vertices ``V`` (n, 3) sorted along a Morton curve of cubic cells, 1024 along
    the longest side of their bounding box (stable: ties keep their order)."""
    V = np.asarray(V, dtype=np.float64)
    if len(V) == 0:
        return np.zeros(0, dtype=np.int64)
    lo, hi = bounds(V)
    ext = float((hi - lo).max())
    scale = 1023.0 / ext if ext > 0 else 0.0
    code = np.zeros(len(V), dtype=np.int32)           # 30 bits
    for k in range(3):
        q = V[:, k] - lo[k]
        q *= scale
        np.clip(q, 0, 1023, out=q)                       # infinities to the ends,
        q[np.isnan(q)] = 0.0                             # NaN to 0
        c = _spread(q.astype(np.int32))
        c <<= k
        code |= c
    return np.argsort(code, kind="stable")


@dataclass(frozen=True)
class FaceGroups:
    """A mesh's faces grouped by the vertex chunks they use (once per mesh; see the module).

    Attributes
    ----------
    order : (n,) int array or None
        The vertices in spatial order (None: as stored); chunk c is
        ``order[c * chunk:(c + 1) * chunk]``.
    chunk : int
        Vertices per chunk.
    chunks : (k, 3) int array
        Per group, the chunks of its faces' vertices, sorted (a face within one chunk c:
        (c, c, c)).
    faces : (m,) int array
        The faces, group by group (sorted within a group).
    starts : (k + 1,) int array
        Group j's faces are ``faces[starts[j]:starts[j + 1]]``.
    """

    order: np.ndarray | None
    chunk: int
    chunks: np.ndarray
    faces: np.ndarray
    starts: np.ndarray

    @functools.cached_property
    def rank(self) -> np.ndarray | None:
        """(n,) where each vertex is in ``order`` (None: as stored): its chunk is rank //
        chunk. Built on first use, kept."""
        if self.order is None:
            return None
        order = np.asarray(self.order)
        rank = np.empty(len(order), dtype=order.dtype)
        rank[order] = np.arange(len(order), dtype=order.dtype)
        return rank

    @functools.cached_property
    def chunk_columns(self) -> tuple:
        """``chunks``' three columns, each contiguous and intp (what a gather by them costs
        least with): built on first use, kept."""
        return tuple(np.ascontiguousarray(self.chunks[:, k], dtype=np.intp) for k in range(3))

    def faces_where(self, keep) -> np.ndarray:
        """The faces (sorted) of the groups ``keep`` (k,) bool."""
        sel = np.flatnonzero(keep)
        a, b = self.starts[sel], self.starts[sel + 1]
        cnt = b - a
        total = int(cnt.sum())
        pos = np.repeat(a - (np.cumsum(cnt) - cnt), cnt) + np.arange(total)
        return np.sort(self.faces[pos])


def face_groups(V, F, chunk: int | None = None) -> FaceGroups:
    """Group the faces ``F`` (m, 3) of a mesh with vertices ``V`` (n, 3) (:class:`FaceGroups`;
    ``chunk`` defaults to ``tolerances.SPATIAL_CHUNK``, read at call time). The vertices keep
    their own order where its chunks are about as compact as a Morton order's (a scanner's or
    a generator's rows: no gather per pose), else they are sorted along a Morton curve."""
    chunk = max(1, int(tol.SPATIAL_CHUNK if chunk is None else chunk))
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    n = len(V)
    order: np.ndarray | None = morton_order(V)
    if _spread_of(V, None, chunk) <= 1.5 * _spread_of(V, order, chunk):
        order = None
    g = max(1, -(-n // chunk))
    it: Any = np.int32 if max(n, len(F)) < 2**31 - 1 else np.int64
    if order is None:
        a, b, c = (np.asarray(F[:, k], dtype=it) // chunk for k in range(3))
    else:
        order = order.astype(it)
        rank = np.empty(n, dtype=it)
        rank[order] = np.arange(n, dtype=it)
        a, b, c = (rank[F[:, k]] // chunk for k in range(3))
        del rank
    lo = np.minimum(np.minimum(a, b), c)               # each face's chunks, sorted
    hi = np.maximum(np.maximum(a, b), c)
    mid = a + b + c - lo - hi                          # the middle one
    del a, b, c
    key = lo.astype(np.int64) * g
    key += mid
    key *= g
    key += hi
    faces = np.argsort(key, kind="stable").astype(it)   # (runs: numpy's timsort beats a radix)
    ks = key[faces]
    del key
    first = np.flatnonzero(np.concatenate([[True], ks[1:] != ks[:-1]])) if len(ks) else \
        np.zeros(0, dtype=np.int64)
    del ks
    starts = np.append(first, len(faces)).astype(np.int64)
    f0 = faces[first]
    return FaceGroups(order, chunk, np.column_stack([lo[f0], mid[f0], hi[f0]]), faces, starts)


def _spread_of(V, order, chunk) -> float:
    """Sum of the chunks' box diagonals for the vertex order ``order`` (None: as stored)."""
    lo, hi = _chunk_boxes(V, order, chunk)
    d = hi - lo
    return float(np.sqrt((d * d).sum(axis=1)).sum())


def _chunk_boxes(V, order, chunk):
    """(lo, hi), each (g, 3): the boxes of the vertex chunks (one pass per coordinate)."""
    n = len(V)
    g = max(1, -(-n // chunk))
    lo, hi = np.empty((g, 3)), np.empty((g, 3))
    pad = g * chunk - n
    if order is not None:
        order = np.asarray(order, dtype=np.intp)    # numpy's 1-D take is slow on int32
    for k in range(3):
        x = V[:, k]
        x = np.take(x, order) if order is not None else np.ascontiguousarray(x)
        if pad:
            x = np.concatenate([x, np.full(pad, x[-1] if n else 0.0)])
        x = x.reshape(g, chunk)
        lo[:, k] = x.min(axis=1)
        hi[:, k] = x.max(axis=1)
    return lo, hi


@dataclass
class MeshBoxes:
    """The boxes of a mesh's vertex chunks at one pose (:func:`mesh_boxes`).

    Attributes
    ----------
    groups : FaceGroups
    lo, hi : (g, 3) float arrays
        Per chunk, the box of its vertices.
    """

    groups: FaceGroups
    lo: np.ndarray
    hi: np.ndarray
    #: The chunks' projected extents in the last camera asked (its key, then the corners'
    #: x and y ranges and the chunks reaching behind it): a stroke's casts share one view.
    _view: tuple | None = field(default=None, repr=False, compare=False)

    def _faces(self, out, on) -> np.ndarray:
        """Faces of the groups not wholly on one side: ``out`` (g,) int per chunk, a side
        code (0: none), and ``on`` (g,) bool, chunks always kept."""
        c0, c1, c2 = self.groups.chunk_columns
        keep = out[c0]
        keep &= out[c1]
        keep &= out[c2]
        keep = keep == 0
        if on.any():
            keep |= on[c0]
            keep |= on[c1]
            keep |= on[c2]
        return self.groups.faces_where(keep)

    def near_plane(self, p, n, reach=0.0) -> np.ndarray:
        """The faces (sorted) that may have a vertex within ``reach`` of the plane through
        ``p`` with normal ``n`` (in ``plane_distance``'s units) or vertices on both of its
        sides: every face a whole-mesh test would find is among them."""
        n = np.asarray(n, dtype=np.float64)
        c = 0.5 * (self.lo + self.hi)
        h = 0.5 * (self.hi - self.lo)
        d = plane_distance(c, p, n)
        r = h @ np.abs(n)
        slack = r + float(reach) + 1e-9 * (np.abs(d) + r + abs(float(np.dot(p, n))) + reach)
        out = np.where(d > slack, 1, 0) | np.where(d < -slack, 2, 0)
        return self._faces(out.astype(np.uint8), np.zeros(len(d), dtype=bool))

    def diagonal(self) -> float:
        """The length of the pose's bounding box's diagonal (``topology.bbox_diagonal`` of
        its positions, the same number: a min and a max of the chunks' are its own)."""
        if not len(self.lo):
            return 0.0
        return float(np.linalg.norm(self.hi.max(axis=0) - self.lo.min(axis=0)))

    def near_box(self, lo, hi) -> np.ndarray:
        """The faces (sorted) whose boxes may overlap the closed box ``lo``..``hi`` (3 each):
        all but those whose vertices' chunks all lie beyond one side of it (every face whose
        own box overlaps it is among them)."""
        lo = np.asarray(lo, dtype=np.float64)
        hi = np.asarray(hi, dtype=np.float64)
        code = np.zeros(len(self.lo), dtype=np.uint8)
        for k in range(3):
            code |= (self.lo[:, k] > hi[k]).astype(np.uint8) << (2 * k)
            code |= (self.hi[:, k] < lo[k]).astype(np.uint8) << (2 * k + 1)
        return self._faces(code, np.zeros(len(code), dtype=bool))

    def moved(self, V, rows) -> MeshBoxes:
        """These boxes with the chunks of the vertices ``rows`` made again at the pose ``V``
        (the others kept: ``V`` is this pose elsewhere)."""
        return _boxes_moved(np.asarray(V, dtype=np.float64), self.groups, self, rows)

    def in_window(self, camera, lo, hi) -> np.ndarray:
        """The faces (sorted) that may project into the screen rectangle [``lo``, ``hi``] of
        ``camera``: all but those whose vertices' chunks all lie beyond one side of it (a
        chunk whose box reaches to or behind the camera plane lies beyond none).

        A box's points project into the hull of its 8 projected corners (where all 8 lie in
        front), and the projection is affine up to the divide: each corner's homogeneous
        screen point is the centre's plus or minus the three half-extents' images, so the
        corners cost a few broadcast adds, not a projection each (measured:
        docs/SETTINGS.md)."""
        xlo, xhi, ylo, yhi, behind = self._projected(camera)
        # a little slack: a corner computed this way may round apart from a vertex's own
        # projection; a chunk is out only when it is clearly beyond the (padded) window
        lo = np.asarray(lo, dtype=np.float64)
        hi = np.asarray(hi, dtype=np.float64)
        eps = 1e-6 * (1.0 + float(np.abs(lo).max()) + float(np.abs(hi).max()))
        with np.errstate(invalid="ignore"):        # every corner beyond a side: its extreme
            code = ((xhi < lo[0] - eps).astype(np.uint8) | ((xlo > hi[0] + eps) << 1)
                    | ((yhi < lo[1] - eps) << 2) | ((ylo > hi[1] + eps) << 3)).astype(np.uint8)
        return self._faces(np.where(behind, 0, code).astype(np.uint8), behind)

    def _projected(self, camera):
        """Per chunk, the x and y ranges of its box's 8 projected corners in ``camera`` and
        whether it reaches to or behind the camera plane; kept for the last camera."""
        key = (camera.K.tobytes(), camera.E.tobytes())
        if self._view is not None and self._view[0] == key:
            return self._view[1]
        c = 0.5 * (self.lo + self.hi)
        h = 0.5 * (self.hi - self.lo)
        R, t = camera.R, camera.E[:3, 3]
        M = np.vstack([camera.K @ R, R[2:3]])          # world -> (u, v, w, camera z)
        m = np.concatenate([camera.K @ t, t[2:3]])
        sign = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], float) * 2 - 1
        base = c @ M.T + m                               # (g, 4): the centres'

        def corners(j):                                  # (g, 8): component j at the corners
            out = base[:, j, None] + (h[:, 0, None] * M[j, 0]) * sign[:, 0]
            out += (h[:, 1, None] * M[j, 1]) * sign[:, 1]
            out += (h[:, 2, None] * M[j, 2]) * sign[:, 2]
            return out
        w, z = corners(2), corners(3)
        behind = ~((z > 0) & (w > 0)).all(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            x = corners(0) / w
            y = corners(1) / w
            # NaN anywhere keeps the chunk (as a corner's failed comparison did)
            xlo, xhi = x.min(axis=1), x.max(axis=1)
            ylo, yhi = y.min(axis=1), y.max(axis=1)
        out = (xlo, xhi, ylo, yhi, behind)
        self._view = (key, out)
        return out


def mesh_boxes(V, groups: FaceGroups) -> MeshBoxes:
    """The chunks' boxes at the pose ``V`` (n, 3)."""
    lo, hi = _chunk_boxes(np.asarray(V, dtype=np.float64), groups.order, groups.chunk)
    return MeshBoxes(groups, lo, hi)


def boxes_of(V, F, adjacency) -> MeshBoxes:
    """The chunk boxes of the mesh (``V``, ``F``) at this pose, its face groups kept with its
    ``adjacency`` (``topology.VertexAdjacency``), and so are a copy of the last pose and its
    boxes (``adjacency.work``, ``topology.MeshWork``): a pose that differs from it in some
    vertices (a bend moves its region and rigid parts; the rest stays bitwise) has the boxes
    of those vertices' chunks made again, the others kept (the same boxes: a box is a min and
    a max, exact whichever rows are read)."""
    groups = adjacency.face_groups(V, F)
    V = np.asarray(V, dtype=np.float64)
    kept = adjacency.work.pose_boxes
    if kept is None or kept[0] is not groups or kept[1].shape != V.shape:
        boxes = mesh_boxes(V, groups)
        adjacency.work.pose_boxes = (groups, V.copy(), boxes)
        return boxes
    last, boxes = kept[1], kept[2]
    rows = changed_rows(V, last)
    if rows is not None and len(rows) == 0:
        return boxes
    if rows is None:
        boxes = mesh_boxes(V, groups)
        np.copyto(last, V)
    else:
        boxes = _boxes_moved(V, groups, boxes, rows)
        flat = (rows[:, None] * 3 + np.arange(3)).ravel()
        last.reshape(-1)[flat] = V.reshape(-1)[flat]
    adjacency.work.pose_boxes = (groups, last, boxes)
    return boxes


def changed_rows(V, last) -> np.ndarray | None:
    """The rows (increasing) where the pose ``V`` differs from the pose ``last`` (both (n, 3)
    float64; NaN counts as changed), or None where more than an eighth changed (a sample of
    the rows is compared first: where much of the mesh moved, nothing more is compared)."""
    sample = (V[::61] != last[::61]).any(axis=1)
    if len(sample) and sample.mean() > 1 / 8:
        return None
    ne = (V.reshape(-1) != last.reshape(-1)).reshape(-1, 3)
    rows = np.flatnonzero(ne[:, 0] | ne[:, 1] | ne[:, 2])
    return None if len(rows) > len(V) // 8 else rows


def boxes_at(V, boxes: MeshBoxes, last) -> MeshBoxes:
    """The chunks' boxes at the pose ``V`` from ``boxes``, those at the pose ``last``: the
    chunks of the rows that changed made again (every chunk where much changed)."""
    V = np.asarray(V, dtype=np.float64)
    rows = changed_rows(V, last)
    if rows is None:
        return mesh_boxes(V, boxes.groups)
    return boxes if len(rows) == 0 else _boxes_moved(V, boxes.groups, boxes, rows)


def _boxes_moved(V, groups: FaceGroups, boxes: MeshBoxes, rows) -> MeshBoxes:
    """``boxes`` with the chunks of the vertices ``rows`` made again at the pose ``V``."""
    n, chunk = len(V), groups.chunk
    rank = groups.rank
    cs = np.unique((rows if rank is None else rank[rows]) // chunk)
    # the chunks' positions in the order; the last chunk's past the end read its last vertex
    # (as _chunk_boxes pads it)
    pos = np.minimum((cs[:, None] * chunk + np.arange(chunk)).ravel(), n - 1)
    at = pos if groups.order is None else np.asarray(groups.order)[pos]
    P = np.take(V, at, axis=0)
    lo, hi = boxes.lo.copy(), boxes.hi.copy()
    for k in range(3):
        x = P[:, k].reshape(len(cs), chunk)
        lo[cs, k] = x.min(axis=1)
        hi[cs, k] = x.max(axis=1)
    return MeshBoxes(groups, lo, hi)
