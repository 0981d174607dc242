"""Topology and per-face geometry of a triangle mesh, in one place for every algorithm: the
face sides and their edge keys, unique edges, the faces of an edge, the vertex adjacency
(once per mesh, with cheap per-stroke edge cuts), boundaries, face normals and the
bounding-box diagonal (the length every relative tolerance multiplies)."""
from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from . import compiled
from . import tolerances as tol
from .spatial import bounds, face_groups


@dataclass
class MeshWork:
    """What a mesh's :class:`VertexAdjacency` keeps for the strokes on it, each part built on
    first use by the function named, none of it a result (every result is the same without
    it). The rule: the adjacency is one mesh's, its faces and vertex count; a replay or a
    session makes a new one when the faces change (``AdjacencyCache``), and all of this goes
    with it. Within one mesh:

    Attributes
    ----------
    face_groups : (F, spatial.FaceGroups) or None
        The faces' spatial groups (:meth:`VertexAdjacency.face_groups`), for the faces array
        ``F`` they were built from (another array: built again). Their order comes from the
        pose they were first built at; any pose uses them.
    patches : VertexPatches or None
        The cut patches (:meth:`VertexAdjacency.patches`), topology only.
    cut_once : bool
        Whether a cut has run on the mesh (the patches are built at its second:
        :meth:`VertexAdjacency.patches_for_cuts`).
    components : (n,) int array or None
        The connected component of each vertex (:meth:`VertexAdjacency.components`).
    pose_boxes : (FaceGroups, (n, 3) array, spatial.MeshBoxes) or None
        The last pose asked of ``spatial.boxes_of``, a copy, and its chunk boxes, for the
        groups they were made with (other groups: made again); a new pose makes again the
        boxes of the chunks whose vertices moved.
    """

    face_groups: tuple | None = None
    patches: VertexPatches | None = None
    cut_once: bool = False
    components: np.ndarray | None = None
    pose_boxes: tuple | None = None


@dataclass
class VertexAdjacency:
    """Symmetric vertex adjacency (CSR, sorted, no duplicates) of a mesh, and the per-mesh
    work the strokes on it share (``work``, a :class:`MeshWork`: the face groups, the cut
    patches, the components, the last pose's face boxes; see its rule).

    Attributes
    ----------
    n : int
        Number of vertices.
    indptr : (n + 1,) int64 array
    indices : (nnz,) int array
        The CSR structure (int32 below 2**31 vertices).
    work : MeshWork
    """

    n: int
    indptr: np.ndarray
    indices: np.ndarray
    work: MeshWork = field(default_factory=MeshWork, repr=False, compare=False)

    @functools.cached_property
    def rows(self) -> np.ndarray:
        """(nnz,) the row of each entry (built on first use; kept per mesh only if used)."""
        return np.repeat(np.arange(self.n, dtype=self.indices.dtype), np.diff(self.indptr))

    @functools.cached_property
    def keys(self) -> np.ndarray:
        """(nnz,) int64 ``rows * n + indices``, sorted (built on first use)."""
        return self.rows.astype(np.int64) * self.n + self.indices

    def entries(self, rows):
        """(q, pos): for every entry of the adjacency's ``rows`` (k,), in order, the index
        into ``rows`` it belongs to and its position in ``indices``; both int32 while the
        positions fit, vectorized."""
        rows = np.asarray(rows, dtype=np.int64).ravel()
        start = self.indptr[rows]
        count = self.indptr[rows + 1] - start
        total = int(count.sum())
        it = np.int32 if max(len(rows), len(self.indices)) + total < 2**31 - 1 else np.int64
        q = np.repeat(np.arange(len(rows), dtype=it), count)
        pos = np.repeat((start - (np.cumsum(count) - count)).astype(it), count)
        pos += np.arange(total, dtype=it)
        return q, pos

    def face_groups(self, V, F):
        """The spatial grouping of the faces ``F`` (``spatial.FaceGroups``), built on first use
        (its order from this pose ``V``) and kept with the adjacency while ``F`` is the same
        array: per mesh, like the adjacency."""
        kept = self.work.face_groups
        if kept is None or kept[0] is not F:
            kept = self.work.face_groups = (F, face_groups(V, F))
        return kept[1]

    def patches(self) -> VertexPatches:
        """The mesh's :class:`VertexPatches`, built on first use and kept with the adjacency
        (topology only: every pose shares them). Their order is the kept face groups' (a
        spatial order), else the vertices' own."""
        kept = self.work.patches
        if kept is None:
            groups = self.work.face_groups
            kept = self.work.patches = vertex_patches(
                self, None if groups is None else groups[1].order)
        return kept

    def patches_for_cuts(self) -> VertexPatches | None:
        """What ``components_without_edges`` works on: the kept :meth:`patches`, else None on
        the first call and on meshes below ``tolerances.PATCH_MIN_VERTICES`` vertices (read at
        call time), and on the second call they are built (a one-stroke filter call never
        pays for them; a session, a replay or a live window does once)."""
        kept = self.work.patches
        if kept is not None or self.n < max(1, tol.PATCH_MIN_VERTICES):
            return kept
        if not self.work.cut_once:
            self.work.cut_once = True
            return None
        return self.patches()

    def components(self) -> np.ndarray:
        """(n,) the connected component of each vertex (scipy's numbering), built on first use
        and kept with the adjacency (topology only: every pose shares them)."""
        kept = self.work.components
        if kept is None:
            kept = self.work.components = _components(self.indptr, self.indices, self.n,
                                                      sorted_rows=True)
        return kept

    def with_edges(self, E, rows=None) -> VertexAdjacency:
        """A new adjacency with the undirected edges ``E`` (e, 2) added (those already there
        are kept once), each row's neighbours in increasing order: the new entries inserted
        at their places in one copy of the indices (the rows that gain none are copied as
        they are, so their order must be increasing already, as the adjacency builds them).
        With ``rows`` (sorted, distinct vertex indices) only those rows have neighbours, the
        others none: all that a system over those rows reads (the skin's smoothing), made
        without a pass over the whole mesh's entries. :meth:`with_edges_sparse` is the
        reference (the same arrays, on ``rows``); none of this one's kept work comes with
        it."""
        E = np.asarray(E, dtype=np.int64).reshape(-1, 2)
        E = E[E[:, 0] != E[:, 1]]                   # no vertex is its own neighbour
        n = self.n
        base = self
        key = _sorted_distinct(np.concatenate([E[:, 0] * n + E[:, 1], E[:, 1] * n + E[:, 0]]))
        if rows is not None:
            rows = np.asarray(rows, dtype=np.int64)
            count = np.zeros(n, dtype=np.int64)
            count[rows] = self.indptr[rows + 1] - self.indptr[rows]
            q, pos = self.entries(rows)
            base = VertexAdjacency(n, np.concatenate([[0], np.cumsum(count)]),
                                   self.indices[pos])
            mine = np.zeros(n, dtype=bool)
            mine[rows] = True
            key = key[mine[key // n]]
        elif not len(key):
            return self
        a, b = key // n, key % n                   # distinct directed pairs, by (a, b)
        new = base.find(a, b) < 0
        a, b, key = a[new], b[new], key[new]
        # each new entry's place: its row's start plus the row's old neighbours below it
        touched = _sorted_distinct(a)
        q, pos = base.entries(touched)
        old = touched[q] * n + base.indices[pos]    # (increasing: rows sorted, each in order)
        below = np.searchsorted(old, key) - np.searchsorted(old, a * n)
        indices = np.insert(base.indices, base.indptr[a] + below, b.astype(base.indices.dtype))
        indptr = base.indptr + np.concatenate([[0], np.cumsum(np.bincount(a, minlength=n))])
        return VertexAdjacency(n, indptr.astype(np.int64), indices)

    def with_edges_sparse(self, E) -> VertexAdjacency:
        """:meth:`with_edges` through a sparse matrix of the whole mesh (the reference)."""
        E = np.asarray(E, dtype=np.int64).reshape(-1, 2)
        E = E[E[:, 0] != E[:, 1]]
        if not len(E):
            return self
        n = self.n
        rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(self.indptr))  # not kept
        a = np.concatenate([rows, E[:, 0], E[:, 1]])
        b = np.concatenate([self.indices.astype(np.int64), E[:, 1], E[:, 0]])
        G = sp.csr_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(n, n))
        G.sum_duplicates()
        idt = self.indices.dtype
        return VertexAdjacency(n, G.indptr.astype(np.int64), np.array(G.indices, dtype=idt))

    def find(self, a, b) -> np.ndarray:
        """Entry positions of the directed pairs (a, b) (q,) each, -1 where b is no neighbour
        of a: a search within each row (a mesh's rows are short), nothing per mesh."""
        b = np.asarray(b, dtype=np.int64).ravel()
        q, pos = self.entries(a)
        out = np.full(len(b), -1, dtype=np.int64)
        hit = self.indices[pos] == b[q]
        out[q[hit]] = pos[hit]
        return out


def vertex_adjacency(F, n: int) -> VertexAdjacency:
    """The vertex adjacency of faces ``F`` (m, 3) over ``n`` vertices (once per mesh): the
    compiled kernel (``compiled.vertex_adjacency_arrays``: a counting sort of the sides and a
    sort of each short row), else :func:`vertex_adjacency_numpy`, the same arrays.

    The directed sides, both ways, as int8 ones in a sparse matrix that scipy turns into CSR
    by a counting sort over the rows (each row's few entries then sorted, duplicates summed):
    no sort of the whole key array. Rows and columns are int32 below 2**31 vertices; only the
    CSR arrays are kept (the same arrays as the sorted keys gave, faster and smaller:
    docs/SETTINGS.md)."""
    arrays = compiled.vertex_adjacency_arrays(F, n)
    if arrays is not None:
        return VertexAdjacency(n, *arrays)
    return vertex_adjacency_numpy(F, n)


def vertex_adjacency_numpy(F, n: int) -> VertexAdjacency:
    """:func:`vertex_adjacency` in numpy and scipy: the compiled kernel's reference."""
    F = np.asarray(F)
    idt = np.int32 if n < 2**31 - 1 else np.int64
    a = F.ravel().astype(idt)
    b = np.take(F, [1, 2, 0], axis=1).ravel().astype(idt)
    if np.any(a == b):                              # a degenerate face's side (i, i): no edge
        keep = a != b
        a, b = a[keep], b[keep]
    G = sp.coo_matrix((np.ones(2 * len(a), dtype=np.int8),
                       (np.concatenate([a, b]), np.concatenate([b, a]))), shape=(n, n))
    del a, b
    G = G.tocsr()                                   # duplicates summed, rows sorted
    if not G.has_canonical_format:                  # (scipy gives it so; never rely on it)
        G.sum_duplicates()
    indices = np.array(G.indices, dtype=idt)       # a copy: no view of a longer buffer
    indptr = G.indptr.astype(np.int64)
    return VertexAdjacency(n, indptr, indices)


class AdjacencyCache:
    """The vertex adjacency of the mesh a replay or a live session is at: built once per mesh,
    and again only when the faces change (a refined bend returns new faces) or the vertex
    count does. The one rule every replay uses."""

    def __init__(self):
        self._faces = None
        self._n = -1
        self._adjacency: VertexAdjacency | None = None

    def of(self, F, n: int) -> VertexAdjacency:
        if self._adjacency is None or F is not self._faces or n != self._n:
            self._adjacency = vertex_adjacency(F, n)
            self._faces, self._n = F, n
        return self._adjacency


@dataclass(frozen=True)
class VertexPatches:
    """A mesh's vertices in connected patches of about ``tolerances.PATCH_VERTICES`` each,
    built once per mesh (topology only: every pose of the mesh shares them). The pieces a
    stroke's cuts leave are then found on a small graph: a node per patch that no cut edge
    touches, a node per vertex of those some cut edge does (``components_without_edges``), so
    a finger's stroke on a million-vertex scan pays for the patches its cuts cross, not for
    the whole mesh.

    Attributes
    ----------
    of : (n,) int array
        Patch of each vertex.
    members : (n,) int array
        The vertices patch by patch, each patch's in increasing order.
    position : (n,) int array
        Where each vertex is in ``members``.
    start : (p + 1,) int64 array
        Patch k's vertices are ``members[start[k]:start[k + 1]]``.
    edges : (e, 2) int array
        The pairs of patches that a mesh edge joins, each once, the smaller first.
    """

    of: np.ndarray
    members: np.ndarray
    position: np.ndarray
    start: np.ndarray
    edges: np.ndarray

    @property
    def count(self) -> int:
        return len(self.start) - 1


def vertex_patches(adj: VertexAdjacency, order=None, size: int | None = None) -> VertexPatches:
    """Cut the vertices into runs of ``size`` (default ``tolerances.PATCH_VERTICES``, read at
    call time) along ``order`` (n,) (a spatial order, so the runs are compact; None: as
    stored), and each run into its connected pieces: the patches (:class:`VertexPatches`).
    The order only makes the patches few and their borders short; it never changes a result
    that uses them."""
    size = max(1, int(tol.PATCH_VERTICES if size is None else size))
    n = adj.n
    it = adj.indices.dtype
    if order is None:
        cell = np.arange(n, dtype=it) // size
    else:
        cell = np.empty(n, dtype=it)
        cell[np.asarray(order)] = np.arange(n, dtype=it) // size
    # each entry's row, made here and dropped (``adj.rows`` would keep it: 4 bytes an entry)
    rows = np.repeat(np.arange(n, dtype=it), np.diff(adj.indptr))
    out = np.repeat(cell, np.diff(adj.indptr)) != cell[adj.indices]
    del cell
    # the runs' own edges, the others turned into loops (which join nothing): the same rows
    ind = adj.indices.copy()
    ind[out] = rows[out]
    of = _components(adj.indptr, ind, n).astype(it)
    del ind
    count = int(of.max()) + 1 if n else 0
    pa, pb = of[rows[out]], of[adj.indices[out]]
    del rows, out
    low = pa < pb
    indptr, ind = _pair_graph(pa[low], pb[low], count)
    edges = np.column_stack([np.repeat(np.arange(count, dtype=it), np.diff(indptr)), ind])
    del pa, pb, low
    # the members by a counting sort over the patches (scipy's COO to CSR), in vertex order
    M = sp.coo_matrix((np.ones(n, dtype=np.int8), (of, np.arange(n, dtype=it))),
                      shape=(count, n)).tocsr()
    members = np.array(M.indices, dtype=it)
    start = M.indptr.astype(np.int64)
    del M
    position = np.empty(n, dtype=it)
    position[members] = np.arange(n, dtype=it)
    return VertexPatches(of, members, position, start, edges)


def _pair_graph(a, b, count: int):
    """(indptr, indices): the distinct pairs (a, b) over ``count`` nodes as CSR rows, each
    row's sorted (a counting sort: scipy's COO to CSR, the repeats summed)."""
    it = np.int32 if count < 2**31 - 1 else np.int64
    G = sp.coo_matrix((np.ones(len(a), dtype=np.int8), (a.astype(it), b.astype(it))),
                      shape=(count, count)).tocsr()
    G.sum_duplicates()
    return G.indptr.astype(np.int64), np.array(G.indices, dtype=it)


def _sorted_distinct(x) -> np.ndarray:
    """``np.unique(x)`` of integers by one sort (numpy's hashing unique is slower here)."""
    x = np.sort(x)
    return x[np.concatenate([[True], x[1:] != x[:-1]])] if len(x) else x


def _components(indptr, indices, n: int, sorted_rows: bool = False) -> np.ndarray:
    """Components of the symmetric graph (``indptr``, ``indices``) over ``n`` nodes
    (``sorted_rows``: each row's indices are sorted): scipy's labels, numbered in the order of
    each component's smallest node. The kernels' union-find where they are loaded (the same
    labels, without holding the GIL: a live window's frames go on while its warm-up finds
    them), else :func:`_components_scipy`."""
    fast = compiled.components(indptr, indices, n) if n else None
    if fast is not None:
        return fast
    return _components_scipy(indptr, indices, n, sorted_rows)


def _components_scipy(indptr, indices, n: int, sorted_rows: bool = False) -> np.ndarray:
    """:func:`_components` by scipy's ``connected_components`` (the reference)."""
    # float64 ones, what connected_components works in (an int8 graph is copied to it), as
    # one value broadcast: the graph's structure is all it reads (less memory and time:
    # docs/SETTINGS.md)
    G = sp.csr_matrix((np.broadcast_to(np.float64(1.0), indices.shape), indices, indptr),
                      shape=(n, n))
    G.has_sorted_indices = sorted_rows
    # The graph is symmetric, so its strongly connected components are its components (and
    # scipy finds them without building the transpose).
    return connected_components(G, directed=True, connection="strong")[1]


def components_without_edges(adj: VertexAdjacency, E) -> np.ndarray:
    """Connected component of each vertex once the undirected edges ``E`` (e, 2) are cut.

    The components are numbered in the order of their smallest vertex (scipy's order). On a
    mesh of ``tolerances.PATCH_MIN_VERTICES`` or more, the second call on an adjacency
    builds its :class:`VertexPatches` (kept with it) and from then on works on the patches
    the cuts leave whole and the vertices of the others (the same labels).

    Returns
    -------
    labels : (n,) int array
    """
    E = np.asarray(E, dtype=np.int64).reshape(-1, 2)
    patches = adj.patches_for_cuts()
    if patches is not None:
        return _components_of_patches(adj, patches, E)
    n = adj.n
    a = np.concatenate([E[:, 0], E[:, 1]])
    pos = adj.find(a, np.concatenate([E[:, 1], E[:, 0]]))
    hit = pos >= 0                                    # pairs that are not edges cut nothing
    pos, first = np.unique(pos[hit], return_index=True)
    keep = np.ones(len(adj.indices), dtype=bool)
    keep[pos] = False
    removed = np.bincount(a[hit][first], minlength=n)
    indptr = adj.indptr - np.concatenate([[0], np.cumsum(removed)])
    return _components(indptr, adj.indices[keep], n, sorted_rows=True)


def _components_of_patches(adj: VertexAdjacency, pt: VertexPatches, E) -> np.ndarray:
    """:func:`_components_of_patches_numpy`'s labels by the compiled kernels (a union-find
    over the patches and the touched ones' vertices: ``compiled.patch_components``, the same
    labels), else by numpy."""
    fast = compiled.patch_components(adj.indptr, adj.indices, pt.of, pt.members, pt.position,
                                     pt.start, pt.edges, E)
    return fast if fast is not None else _components_of_patches_numpy(adj, pt, E)


def _components_of_patches_numpy(adj: VertexAdjacency, pt: VertexPatches, E) -> np.ndarray:
    """``components_without_edges`` through the patches: nodes 0 .. p-1 are the patches (those
    a cut edge touches stand alone, their vertices being nodes p .. p+d-1), arcs the patch
    pairs between whole patches and every uncut adjacency entry of the touched ones."""
    P, of = pt.count, pt.of
    touched = np.zeros(P, dtype=bool)
    touched[of[E.ravel()]] = True
    D = np.flatnonzero(touched)
    a, cnt = pt.start[D], pt.start[D + 1] - pt.start[D]
    at = np.zeros(P, dtype=np.int64)                  # where each touched patch's vertices go
    at[D] = np.cumsum(cnt) - cnt
    dv = pt.members[np.repeat(a - at[D], cnt) + np.arange(int(cnt.sum()))]
    # the touched vertices' adjacency entries, less the cut ones
    cut = adj.find(np.concatenate([E[:, 0], E[:, 1]]), np.concatenate([E[:, 1], E[:, 0]]))
    q, pos = adj.entries(dv)
    keep = ~np.isin(pos, cut[cut >= 0])
    q, w = q[keep], adj.indices[pos[keep]]
    pw = of[w]
    inner = touched[pw]                               # to another touched patch's vertex
    node = pw.astype(np.int64)
    node[inner] = P + pt.position[w[inner]] - pt.start[pw[inner]] + at[pw[inner]]
    own = P + q.astype(np.int64)
    whole = ~(touched[pt.edges[:, 0]] | touched[pt.edges[:, 1]])
    e0, e1 = pt.edges[whole, 0], pt.edges[whole, 1]
    # symmetric: whole pairs both ways, touched-to-whole entries both ways, touched-to-
    # touched entries as they are (each is there from both ends)
    N = P + len(dv)
    indptr, ind = _pair_graph(np.concatenate([e0, e1, own, node[~inner]]),
                              np.concatenate([e1, e0, node, own[~inner]]), N)
    L = _components(indptr, ind, N, sorted_rows=True)
    # scipy numbers components by their smallest node; number them by their smallest vertex
    # (what the whole mesh's graph gives): a whole patch's is its first member, a touched
    # patch's node has none
    big = np.iinfo(np.int64).max
    least = np.concatenate([np.where(touched, big, pt.members[pt.start[:-1]].astype(np.int64)),
                            dv.astype(np.int64)])
    nc = int(L.max()) + 1
    low = np.full(nc, big, dtype=np.int64)
    np.minimum.at(low, L, least)
    rank = np.empty(nc, dtype=np.int64)
    rank[np.argsort(low, kind="stable")] = np.arange(nc)
    label = rank[L].astype(np.int32 if nc < 2**31 - 1 else np.int64)
    comp = label[of]
    comp[dv] = label[P:]
    return comp


def face_sides(F):
    """The three sides of every face, ends sorted: side j of face f runs from ``F[f, j]`` to
    ``F[f, (j + 1) % 3]`` and is entry ``3 f + j``.

    Returns
    -------
    lo, hi : (3 m,) int64 arrays
        Smaller and larger end of each side.
    """
    F = np.asarray(F, dtype=np.int64)
    a = F.ravel()
    b = np.take(F, [1, 2, 0], axis=1).ravel()
    return np.minimum(a, b), np.maximum(a, b)


def unique_edges(F):
    """Undirected edges of faces ``F`` (m, 3).

    Returns
    -------
    E : (e, 2) int array
        Each edge once, ends sorted.
    slot : (m, 3) int array
        Edge index of face side j (from F[:, j] to F[:, (j + 1) % 3]).
    """
    F = np.asarray(F, dtype=np.int64)
    lo, hi = face_sides(F)
    key = lo * (int(F.max()) + 1 if len(F) else 1) + hi
    order = np.argsort(key, kind="stable")
    ks = key[order]
    first = np.concatenate([[True], ks[1:] != ks[:-1]])
    eid = np.cumsum(first) - 1
    slot = np.empty(len(key), dtype=np.int64)
    slot[order] = eid
    E = np.column_stack([lo[order][first], hi[order][first]])
    return E, slot.reshape(-1, 3)


def edge_faces(F, faces, E, nv: int):
    """The two faces among ``faces`` of each edge of ``E`` (e, 2) (-1 where there are fewer).

    Returns
    -------
    fa, fb : (e,) int arrays
    """
    lo, hi = face_sides(np.asarray(F)[faces])             # the faces only, then int64
    key = lo * nv + hi
    order = np.argsort(key, kind="stable")
    ks = key[order]
    fid = np.repeat(np.asarray(faces), 3)[order]
    E = np.asarray(E, dtype=np.int64).reshape(-1, 2)
    q = E.min(axis=1) * nv + E.max(axis=1)
    first = np.searchsorted(ks, q, side="left")
    last = np.searchsorted(ks, q, side="right")
    if len(fid) == 0:                                     # no faces: no edge has one
        none = np.full(len(E), -1, dtype=np.int64)
        return none, none.copy()
    fa = np.where(last > first, fid[np.minimum(first, len(fid) - 1)], -1)
    fb = np.where(last - first >= 2, fid[np.minimum(first + 1, len(fid) - 1)], -1)
    return fa, fb


def has_boundary(F) -> bool:
    """True when some edge of faces ``F`` has only one face (the mesh is open)."""
    _, slot = unique_edges(F)
    return bool((np.bincount(slot.ravel()) == 1).any())


def face_normals(V, F, corners=None) -> np.ndarray:
    """(m, 3) unit face normals in float64 (zero for degenerate faces); ``corners`` is
    (V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]) when the caller has them."""
    a, b, c = corners if corners is not None else (np.take(V, F[:, k], axis=0) for k in range(3))
    u, v = b - a, c - a
    N = np.empty_like(u)                  # the cross product, written out (np.cross is slow)
    N[:, 0] = u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1]
    N[:, 1] = u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2]
    N[:, 2] = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    L = np.sqrt(N[:, 0] * N[:, 0] + N[:, 1] * N[:, 1] + N[:, 2] * N[:, 2])[:, None]
    return np.divide(N, L, out=np.zeros_like(N), where=L > 0)


def vertex_normals(V, F) -> np.ndarray:
    """(n, 3) unit vertex normals: the area-weighted sum of the faces' normals round each
    vertex (zero where a vertex has no face of any area)."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    a, b, c = (np.take(V, F[:, k], axis=0) for k in range(3))
    A = np.cross(b - a, c - a)                  # twice the area times the unit normal
    idx = F.ravel()
    N = np.column_stack([np.bincount(idx, weights=np.repeat(A[:, j], 3), minlength=len(V))
                         for j in range(3)])
    L = np.linalg.norm(N, axis=1)[:, None]
    return np.divide(N, L, out=np.zeros_like(N), where=L > 0)


def bbox_diagonal(V) -> float:
    """Length of the bounding box's diagonal of the points ``V`` (n, 3) (0 for none)."""
    V = np.asarray(V, dtype=np.float64)
    if not len(V):
        return 0.0
    lo, hi = bounds(V)
    return float(np.linalg.norm(hi - lo))


@dataclass
class Weld:
    """A mesh with its coincident vertices merged (see :func:`weld`).

    Attributes
    ----------
    V : (nw, 3) float array
        One vertex per distinct position, in order of first appearance.
    F : (m, 3) int array
        The faces on those vertices.
    inverse : (n,) int array
        The welded vertex of each input vertex: ``V[inverse]`` is the input's positions.
    merged : int
        How many input vertices were merged into others (0: nothing welded; then ``V`` and
        ``F`` are the input arrays themselves).
    """

    V: np.ndarray
    F: np.ndarray
    inverse: np.ndarray
    merged: int

    def unwelded(self, U, F_out, F_in):
        """A result (``U``, ``F_out``) computed on the welded mesh, on the input's vertices
        again: every copy of a position moves alike, the input's faces ``F_in`` stay. A
        refined result (``F_out`` not the welded faces) stays welded here: its new vertices
        belong to no input vertex (``refinement.on_input_vertices`` puts it on the input's
        vertices, given the refinement's lineage)."""
        if self.merged == 0:
            return U, (F_in if F_out is self.F else F_out)
        if F_out is not self.F:
            return U, F_out
        return np.take(U, self.inverse, axis=0), F_in


#: The odd multipliers of :func:`weld`'s key (of x, y and z's bits, xor-ed).
WELD_HASH = (0x9E3779B97F4A7C15, 0xC2B2AE3D27D4EB4F, 0x165667B19E3779F9)


def weld(V, F) -> Weld:
    """Merge vertices at exactly the same position (a triangle soup, an unwelded seam from a
    scanner or an exporter), so that a cut and a flood fill see one connected surface. The
    first occurrence of each position is kept, in input order.

    The positions are hashed to one 64-bit key each (their bits: -0.0 as 0.0); only vertices
    whose key another vertex shares are compared in full, so a mesh with nothing to weld costs
    one sort of n integers (:func:`weld_exact` is the reference: the same result)."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    n = len(V)
    if n == 0:
        return Weld(V, F, np.zeros(0, dtype=np.int64), 0)
    bits = np.ascontiguousarray(V + 0.0).view(np.uint64)          # -0.0 == 0.0
    a, b, c = (np.uint64(m) for m in WELD_HASH)
    key = bits[:, 0] * a
    key ^= bits[:, 1] * b
    key ^= bits[:, 2] * c
    order = compiled.stable_argsort(key)
    sk = key[order]
    tied = sk[1:] == sk[:-1]
    if not tied.any():
        return Weld(V, F, np.arange(n), 0)
    shared = np.zeros(n, dtype=bool)
    shared[1:] = tied
    shared[:-1] |= tied
    if np.count_nonzero(shared) > n // 2:           # mostly repeats (a soup): sort the rows
        return weld_exact(V, F)
    cand = np.sort(order[shared])                   # ascending: a group's first is its least
    rows = np.ascontiguousarray(bits[cand]).view(np.dtype((np.void, 24))).ravel()
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    rep = np.arange(n)
    rep[cand] = cand[first[inverse.ravel()]]
    keep = rep == np.arange(n)
    merged = n - int(np.count_nonzero(keep))
    if merged == 0:                                 # keys alike, positions not
        return Weld(V, F, np.arange(n), 0)
    ids = np.cumsum(keep) - 1                       # welded ids in order of first appearance
    inverse = ids[rep]
    return Weld(V[keep], inverse[F].astype(F.dtype), inverse, merged)


def weld_exact(V, F) -> Weld:
    """:func:`weld` by a sort of the whole rows: the reference the hashed one is tested
    against."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    if len(V) == 0:
        return Weld(V, F, np.zeros(0, dtype=np.int64), 0)
    rows = np.ascontiguousarray(V + 0.0).view(np.dtype((np.void, 24))).ravel()   # -0.0 == 0.0
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    merged = len(V) - len(first)
    if merged == 0:
        return Weld(V, F, np.arange(len(V)), 0)
    order = np.argsort(first)                       # welded ids in order of first appearance
    rank = np.empty(len(first), dtype=np.int64)
    rank[order] = np.arange(len(first))
    inverse = rank[inverse.ravel()]
    return Weld(V[first[order]], inverse[F].astype(F.dtype), inverse, merged)


@dataclass(frozen=True)
class DisplayProxy:
    """A coarse stand-in of a mesh for drawing (:func:`display_proxy`): some of its vertices
    and faces between them, so that any pose of the mesh draws as ``U[vertices]`` with
    ``faces``.

    Attributes
    ----------
    vertices : (k,) int64 array
        The mesh's vertices kept, one per grid cell (the one nearest the mean of the cell's),
        increasing.
    faces : (g, 3) int32 array
        Faces over ``vertices`` (indices into it): the mesh's faces whose corners fall in
        three different cells, each set of three cells once, in the mesh's orientation, less
        those turned against the faces they stand for.
    cell : float
        The grid's cell size.
    two_sided : (t,) int array
        The faces (rows of ``faces``) that turn away from the mesh's own normals at their
        corners (the area-weighted vertex normals summed): drawn from both sides, as
        :meth:`triangles` gives them, or a renderer that culls back faces would show the
        background through them.
    """

    vertices: np.ndarray
    faces: np.ndarray
    cell: float
    two_sided: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def triangles(self) -> np.ndarray:
        """(g + t, 3) int32: what to draw, ``faces`` and each two-sided face again, turned."""
        if not len(self.two_sided):
            return self.faces
        return np.concatenate([self.faces, self.faces[self.two_sided][:, ::-1]])


def display_proxy(V, F, faces: int) -> DisplayProxy:
    """A stand-in of at most ``faces`` triangles drawn (two-sided ones twice) for the mesh
    (``V``, ``F``), by vertex clustering: the vertices are binned in a grid of cubic cells,
    each cell drawn as its vertex nearest the cell's vertices' mean (the first of those
    equally near), and each face between three cells kept once (what the live window draws of
    a scan whose every frame would take seconds in a software renderer). A face that turns
    against the faces it stands for (the sum of their area vectors), or has no area, is left
    out: it is the back sheet of a fold the clustering made, and drawn it would show as a dark
    or a see-through speck (3.8 % of the faces on a 5M-vertex cow, before; its other sheets
    cover the place). A face that turns away from the mesh's own normals at its corners is
    drawn from both sides (``two_sided``: culled, it let the background through; 0.6 % of the
    faces there). The cell starts where a cell holds about as many vertices as the mesh has
    faces per allowed face, and grows by a quarter until the faces drawn fit. A mesh with at
    most ``faces`` faces is its own stand-in."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    limit = max(1, int(faces))
    if len(F) <= limit:
        return DisplayProxy(np.arange(len(V), dtype=np.int64), F.astype(np.int32), 0.0)
    lo, hi = bounds(V)
    sample = F[:: max(1, len(F) // 20_000)]
    edge = float(np.median(np.linalg.norm(V[sample[:, 0]] - V[sample[:, 1]], axis=1)))
    cell = max(edge, 1e-12 * float((hi - lo).max()), 1e-300) * np.sqrt(1.5 * len(F) / limit)
    while True:
        label, chosen = _cells(V, lo, cell)
        G = label[F]
        keep = (G[:, 0] != G[:, 1]) & (G[:, 1] != G[:, 2]) & (G[:, 0] != G[:, 2])
        G = G[keep]
        a, b, c = G[:, 0], G[:, 1], G[:, 2]
        small, large = np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)
        k = len(chosen)
        tri = (small * k + (a + b + c - small - large)) * k + large if k < 2**21 else \
            np.column_stack([small, a + b + c - small - large, large])
        del small, large
        once, inverse = np.unique(tri, return_index=True, return_inverse=True,
                                  axis=None if tri.ndim == 1 else 0)[1:]
        del tri
        # each face as the sorted cells' turn (+1) or the other (-1), its area vector so turned,
        # summed over the faces of each set of three cells
        turn = np.where(((a < b).astype(np.int8) + (b < c) + (c < a)) == 2, 1.0, -1.0)
        del a, b, c
        kept = np.flatnonzero(keep)
        inverse = inverse.ravel()
        stood = np.zeros((len(once), 3))
        for s in range(0, len(kept), 1 << 20):           # in blocks: no (faces, 3) copies
            f = F[kept[s:s + (1 << 20)]]
            area = np.cross(V[f[:, 1]] - V[f[:, 0]], V[f[:, 2]] - V[f[:, 0]])
            area *= turn[s:s + len(f), None]
            for j in range(3):
                stood[:, j] += np.bincount(inverse[s:s + len(f)], weights=area[:, j],
                                           minlength=len(once))
        del kept, inverse
        G = G[once]
        X = V[chosen]
        drawn = np.cross(X[G[:, 1]] - X[G[:, 0]], X[G[:, 2]] - X[G[:, 0]])
        agree = np.einsum("ij,ij->i", drawn, stood) * turn[once] > 0
        G = G[agree][np.argsort(once[agree])]              # in the mesh's order of faces
        if len(G) <= limit:
            two = _turned_from_surface(V, F, chosen, G)
            if len(G) + len(two) <= limit:
                break
        cell *= 1.25
    # the cells in the order of their kept vertices, so the kept vertices increase
    order = np.argsort(chosen, kind="stable")
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    return DisplayProxy(chosen[order].astype(np.int64), rank[G].astype(np.int32), float(cell),
                        two)


def _turned_from_surface(V, F, kept, G) -> np.ndarray:
    """The rows of ``G`` (faces over the vertices ``kept``) whose normal points away from the
    sum of the mesh's own area-weighted vertex normals at their corners: ``vertex_normals``'
    sums before their scaling, at the kept vertices only (the faces with a kept corner, in
    blocks of 1M faces; the whole mesh's would take about 1 GB at 5M vertices)."""
    at = np.full(len(V), -1, dtype=np.int64)
    at[kept] = np.arange(len(kept))
    N = np.zeros((len(kept), 3))
    for s in range(0, len(F), 1 << 20):
        f = np.asarray(F[s:s + (1 << 20)])
        a = at[f]
        hit = (a >= 0).any(axis=1)
        f, a = f[hit], a[hit]
        area = np.cross(V[f[:, 1]] - V[f[:, 0]], V[f[:, 2]] - V[f[:, 0]])
        for c in range(3):
            m = a[:, c] >= 0
            for j in range(3):
                N[:, j] += np.bincount(a[m, c], weights=area[m, j], minlength=len(kept))
    X = V[kept]
    drawn = np.cross(X[G[:, 1]] - X[G[:, 0]], X[G[:, 2]] - X[G[:, 0]])
    return np.flatnonzero(np.einsum("ij,ij->i", drawn, N[G].sum(axis=1)) < 0.0)


def _cells(V, lo, cell):
    """The grid cells of :func:`display_proxy`: each vertex's cell (numbered in the order of
    the cells' keys) and each cell's vertex nearest the mean of the cell's vertices."""
    q = ((V - lo) / cell).astype(np.int64)          # (>= 0: floor)
    dims = q.max(axis=0) + 1
    key = (q[:, 0] * dims[1] + q[:, 1]) * dims[2] + q[:, 2]
    del q
    order = compiled.stable_argsort(key)
    ks = key[order]
    new = np.empty(len(ks), dtype=bool)
    new[:1] = True
    np.not_equal(ks[1:], ks[:-1], out=new[1:])
    del key, ks
    label = np.empty(len(V), dtype=np.int64)
    label[order] = np.cumsum(new) - 1
    starts = np.flatnonzero(new)
    del new
    count = np.diff(np.r_[starts, len(V)]).astype(np.float64)
    far = np.zeros(len(V))
    for j in range(3):                                   # squared distance to the cell's mean
        mean = np.bincount(label, weights=V[:, j], minlength=len(starts)) / count
        far += (V[:, j] - mean[label]) ** 2
    far = far[order]                                     # in cell order, index order within
    nearest = far == np.minimum.reduceat(far, starts)[label[order]]
    at = np.flatnonzero(nearest)
    cells = label[order[at]]
    chosen = order[at[np.r_[True, cells[1:] != cells[:-1]]]]
    return label, chosen
