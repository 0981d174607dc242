"""Cuts (paper 4.2, 4.2.1): the loops where a plane meets the mesh, the plain cut of a loop,
and the fuzzy cut, a plane's loop refined by a minimum cut through a band.

A cutting plane meets the surface in loops of triangles, but a plane rarely lies where a
person would cut: at a crease, where a limb meets the body. Around the chosen loop the
triangles within ``width`` of the plane form a fuzzy band; the cut is the minimum cut of the
band's dual graph (a node per triangle, an arc per shared edge) between the band's two sides,
each arc weighing its edge's length times (its dihedral angle + ``tolerances.CUT_ANGLE_FLOOR``):
the cut is short and runs where the surface bends little (a smooth boundary), and the floor
keeps it short on flat ground. The minimum cut is what the source still reaches in the
residual graph of a maximum flow (:func:`min_cut_source`: the compiled kernels' Boykov and
Kolmogorov flow, scipy's ``maximum_flow`` the reference; the set is the same for every
maximum flow). The band's graph (its faces, arcs, border and the faces around it) is the
compiled kernels' too where they are built (:func:`band_graph`; numpy's
:func:`band_graph_numpy` the reference).

Crossing triangles of the plane's other loops are left out of the band, so a limb that touches
the body at the plane still gets a cut around the limb alone.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components, maximum_flow
from scipy.spatial import cKDTree

from . import compiled, parallel
from . import tolerances as tol
from .spatial import plane_distance
from .topology import edge_faces, face_normals, face_sides


def min_cut_source_scipy(C, s: int, t: int) -> np.ndarray:
    """The source side of the minimum cut of the integer capacities ``C`` (square, sparse)
    between the nodes ``s`` and ``t`` ((n,) bool): scipy's ``maximum_flow`` (Dinic's), then
    what the source still reaches in the residual graph ``C - flow``: the reference of
    :func:`min_cut_source`."""
    C = sp.csr_matrix(C)
    flow = maximum_flow(C, s, t, method="dinic").flow
    R = (C - flow).tocsr()                                  # residual capacities
    R.data[R.data < 0] = 0
    R.eliminate_zeros()
    reach = breadth_first_order(R, s, directed=True, return_predecessors=False)
    plus = np.zeros(C.shape[0], dtype=bool)
    plus[reach] = True
    return plus


def min_cut_source(C, s: int, t: int) -> np.ndarray:
    """:func:`min_cut_source_scipy`'s set by the compiled kernels
    (``compiled.min_cut_source``, the same set), else by scipy."""
    fast = compiled.min_cut_source(C, s, t)
    return fast if fast is not None else min_cut_source_scipy(C, s, t)


@dataclass
class PlaneLoops:
    """The loops where a plane meets a triangle mesh.

    Attributes
    ----------
    faces : (c,) int array
        Indices of the faces that cross the plane.
    loop : (c,) int array
        Loop label of each crossing face, 0 .. count-1.
    count : int
        Number of loops.
    points : (e, 3) float array
        Points where crossing edges meet the plane.
    point_loop : (e,) int array
        Loop label of each crossing point.
    edges : (e, 2) int array
        The crossing edge of each point.
    segments : (c, 2) int array, optional
        Per crossing face, its two crossing points (indices into ``points``): the loops as
        polylines in the plane.
    """

    faces: np.ndarray
    loop: np.ndarray
    count: int
    points: np.ndarray
    point_loop: np.ndarray
    edges: np.ndarray
    segments: np.ndarray | None = None

    def nearest(self, p) -> int:
        """Label of the loop holding the crossing nearest ``p`` (-1 when there is none)."""
        if self.count == 0:
            return -1
        d = np.linalg.norm(self.points - np.asarray(p, float), axis=1)
        return int(self.point_loop[np.argmin(d)])

    def loop_faces(self, label: int) -> np.ndarray:
        return self.faces[self.loop == label] if label >= 0 else self.faces[:0]

    def loop_edges(self, label: int) -> np.ndarray:
        return self.edges[self.point_loop == label] if label >= 0 else self.edges[:0]

    def loop_points(self, label: int) -> np.ndarray:
        return self.points[self.point_loop == label] if label >= 0 else self.points[:0]

    def on(self, body) -> PlaneLoops:
        """The loops on ``body`` ((nv,) bool per vertex, or None: all of them), relabelled
        0 .. count-1 in their order: the loops of the part a stroke is drawn over, without
        those of the eyes, teeth or clothes beside it."""
        if body is None or self.count == 0:
            return self
        keep = np.zeros(self.count, dtype=bool)
        keep[self.point_loop[body[self.edges[:, 0]]]] = True
        if keep.all():
            return self
        new = np.cumsum(keep) - 1
        fk, pk = keep[self.loop], keep[self.point_loop]
        seg = None
        if self.segments is not None:
            seg = (np.cumsum(pk) - 1)[self.segments[fk]]
        return PlaneLoops(self.faces[fk], new[self.loop[fk]], int(keep.sum()), self.points[pk],
                          new[self.point_loop[pk]], self.edges[pk], seg)

    def seen_first(self, eye, p, n) -> int:
        """Label of the loop that the line of sight from ``eye`` through ``p`` meets first in
        the plane (normal ``n``), -1 where it meets none. A stroke's cutting planes hold the
        viewing direction (the curve lies parallel to the screen), so this is the loop the
        stroke was drawn over at ``p``: the limb's outline, not a nostril or a fold beside
        the curve that happens to lie nearer."""
        if self.count == 0 or self.segments is None or len(self.segments) == 0:
            return -1
        p = np.asarray(p, dtype=np.float64)
        n = np.asarray(n, dtype=np.float64)
        d = p - np.asarray(eye, dtype=np.float64)
        d = d - (d @ n) * n                       # the sight line, within the plane
        nd = float(np.linalg.norm(d))
        if nd == 0.0:
            return -1
        u = d / nd
        crosses, x = _line_crossings(self.points - p, self.segments, u, np.cross(n, u))
        ahead = x > -nd                           # in front of the eye
        if not ahead.any():
            return -1
        hit = np.flatnonzero(crosses)[ahead][np.argmin(x[ahead])]
        return int(self.loop[hit])

    def encloses(self, label: int, q, n) -> bool:
        """True where the point ``q`` (on the plane, normal ``n``) lies inside loop ``label``
        as a polygon of the plane (an odd number of its segments cross a line from q)."""
        if label < 0 or self.segments is None:
            return False
        seg = self.segments[self.loop == label]
        if not len(seg):
            return False
        n = np.asarray(n, dtype=np.float64)
        X = self.points - np.asarray(q, dtype=np.float64)
        u = np.cross(n, [1.0, 0.0, 0.0])
        if np.linalg.norm(u) < 0.5:
            u = np.cross(n, [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        _, x = _line_crossings(X, seg, u, np.cross(n, u))
        return bool(np.count_nonzero(x > 0.0) % 2)

    def loop_size(self, label: int) -> float:
        """Largest distance of a loop's crossing points from their centroid (0 if none)."""
        X = self.loop_points(label)
        if len(X) == 0:
            return 0.0
        return float(np.linalg.norm(X - X.mean(axis=0), axis=1).max())


def _line_crossings(X, segments, u, w):
    """Where the segments (pairs of rows of ``X``, points relative to a point q of the plane)
    cross the line through q along ``u`` (``w``: the plane's direction across it): which
    segments cross, (s,) bool, and where along ``u`` each crossing one does."""
    along, across = X @ u, X @ w
    a, b = segments[:, 0], segments[:, 1]
    ya, yb = across[a], across[b]
    crosses = (ya <= 0.0) != (yb <= 0.0)
    ya, yb = ya[crosses], yb[crosses]
    xa, xb = along[a[crosses]], along[b[crosses]]
    return crosses, xa + (xb - xa) * ya / (ya - yb)


def plane_loops(V, F, p, n, boxes=None) -> PlaneLoops:
    """Loops of triangles where the plane through ``p`` with normal ``n`` meets the mesh.

    Parameters
    ----------
    V : (nv, 3) float array
    F : (m, 3) int array
    p : (3,) float array
        A point of the plane.
    n : (3,) float array
        The plane's normal; vertices with (v - p) . n >= 0 are on its positive side
        (``spatial.plane_distance``).
    boxes : spatial.MeshBoxes, optional
        The mesh's chunk boxes at ``V``: only the faces near the plane are looked at (the
        same loops, at the cost of the faces near it).

    Returns
    -------
    PlaneLoops
    """
    F = np.asarray(F)
    cf, da = _plane_faces(V, F, p, n, boxes)
    if len(cf) == 0:
        return PlaneLoops(cf, cf, 0, np.zeros((0, 3)), cf, np.zeros((0, 2), np.int64))
    a = np.take(F, cf, axis=0)
    sa = da >= 0.0
    nxt = [1, 2, 0]
    b, sb, db = a[:, nxt], sa[:, nxt], da[:, nxt]
    ec = sa != sb                                 # the two crossing edges of each face
    fi = np.broadcast_to(np.arange(len(cf))[:, None], a.shape)[ec]
    swap = a > b
    lo = np.where(swap, b, a)[ec].astype(np.int64)
    hi = np.where(swap, a, b)[ec].astype(np.int64)
    dlo = np.where(swap, db, da)[ec]
    dhi = np.where(swap, da, db)[ec]
    key = lo * len(V) + hi
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = ks[1:] == ks[:-1]                      # the same edge seen from its two faces
    u, w = fi[order[:-1][same]], fi[order[1:][same]]
    G = sp.coo_matrix((np.ones(len(u)), (u, w)), shape=(len(cf), len(cf)))
    count, loop = connected_components(G, directed=False)
    # One crossing point per distinct edge.
    first = np.concatenate([[True], ~same])
    eo = order[first]
    ia, ib = lo[eo], hi[eo]
    t = dlo[eo] / (dlo[eo] - dhi[eo])
    Va = np.take(V, ia, axis=0)
    X = Va + t[:, None] * (np.take(V, ib, axis=0) - Va)
    # each face's two crossing edges (its entries, in face order) -> their points
    point = np.empty(len(key), dtype=np.int64)
    point[order] = np.cumsum(first) - 1
    return PlaneLoops(cf, loop, int(count), X, loop[fi[eo]], np.column_stack([ia, ib]),
                      point.reshape(-1, 2))


def _plane_faces(V, F, p, n, boxes=None, reach=None):
    """The faces (sorted) with corners on both sides of the plane (``reach`` None) or with a
    corner within ``reach`` of it, and the plane distances of their corners (c, 3); with
    ``boxes`` only the faces near the plane are looked at (the same faces)."""
    if boxes is None:
        sd = plane_distance(V, p, n)
        s = sd >= 0.0 if reach is None else np.abs(sd) <= reach
        c = [s[F[:, k]] for k in range(3)]
        keep = (c[0] != c[1]) | (c[0] != c[2]) if reach is None else c[0] | c[1] | c[2]
        f = np.flatnonzero(keep)
        return f, sd[np.take(F, f, axis=0)]
    cand = boxes.near_plane(p, n, 0.0 if reach is None else reach)
    sdc = plane_distance(np.take(V, np.take(F, cand, axis=0).ravel(), axis=0), p, n).reshape(-1, 3)
    if reach is None:
        sc = sdc >= 0.0
        keep = (sc[:, 0] != sc[:, 1]) | (sc[:, 0] != sc[:, 2])
    else:
        keep = (np.abs(sdc) <= reach).any(axis=1)
    return cand[keep], np.compress(keep, sdc, axis=0)


@dataclass
class CutPlane:
    """A cutting plane the user drew (paper 4.2.1): a point, a unit normal and ``choose``,
    which picks the loop to cut from the plane's ``PlaneLoops`` (the one nearest the viewpoint
    along the drawn line) and returns its label (-1: none)."""

    p: np.ndarray
    n: np.ndarray
    choose: object


def cut(V, F, loops, label, p, n, width, boxes=None) -> Cut:
    """The cut of loop ``label``: fuzzy (a band of half-width ``width``) when ``width`` > 0,
    else the plain loop (``boxes``: the mesh's ``spatial.MeshBoxes`` at ``V``, optional)."""
    if width > 0:
        return fuzzy_cut(V, F, loops, label, p, n, width, boxes)
    return loop_cut(V, F, loops, label, p, n)


@dataclass
class Cut:
    """A cut through a mesh: the edges to take out of its connectivity and its two sides.

    Attributes
    ----------
    edges : (e, 2) int array
        Vertex pairs whose edges the cut removes.
    pos, neg : int arrays
        Vertices next to the cut on the plane's positive and negative side.
    faces : (c,) int array
        The cut's triangles (the band, or the plain loop's crossing triangles).
    points : (k, 3) float array
        Where the cutting plane crosses the chosen loop's edges.
    """

    edges: np.ndarray
    pos: np.ndarray
    neg: np.ndarray
    faces: np.ndarray
    points: np.ndarray

    @property
    def centre(self) -> np.ndarray:
        """(3,) mean of the points: a rigid part's virtual vertex (paper 4.3)."""
        return self.points.mean(axis=0) if len(self.points) else np.full(3, np.nan)

    @property
    def size(self) -> float:
        """Largest distance of a point from the centre (0 for an empty cut)."""
        if len(self.points) == 0:
            return 0.0
        return float(np.linalg.norm(self.points - self.centre, axis=1).max())


def loop_cut(V, F, loops, label, p, n) -> Cut:
    """The plain cut of loop ``label`` of ``loops`` (a :class:`PlaneLoops`): its
    crossing edges, sides by the plane through ``p`` with normal ``n``."""
    E = np.asarray(loops.loop_edges(label), dtype=np.int64).reshape(-1, 2)
    v = np.unique(E)
    up = (np.take(V, v, axis=0) - p) @ n >= 0.0
    return Cut(E, v[up], v[~up], np.asarray(loops.loop_faces(label), np.int64),
               loops.loop_points(label))


def _dual_arcs(F, faces, nv):
    """Arcs between faces of ``faces`` that share an edge: (i, j) local indices and the
    shared edge's two vertices, plus the faces' edges seen from outside the set."""
    lo, hi = face_sides(np.take(F, faces, axis=0))
    key = lo * nv + hi
    fi = np.repeat(np.arange(len(faces)), 3)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = ks[1:] == ks[:-1]
    first, second = order[:-1][same], order[1:][same]     # the two sides of each shared edge
    i, j = fi[first], fi[second]
    e = np.column_stack([lo[first], hi[first]])
    inner = np.zeros(len(key), dtype=bool)
    inner[first] = True
    inner[second] = True
    return i, j, e, fi[~inner], np.column_stack([lo[~inner], hi[~inner]])


def band_graph_numpy(F, nv: int, cand, seeds, local):
    """The fuzzy cut's band graph: of the candidate faces ``cand`` (increasing), the band (the
    candidates joined by shared sides to those at positions ``seeds``), its arcs (i, j:
    band-local faces sharing the side e (a, 2)), its border sides (the band-local face ``bf``
    of each side no other candidate shares and ``other``, the first face of ``local``
    (increasing) beside it, -1 if none) and the ring (the faces of ``local`` with a corner on
    a band face). The reference of :func:`band_graph`."""
    i, j, e, bf, be = _dual_arcs(F, cand, nv)
    G = sp.coo_matrix((np.ones(len(i)), (i, j)), shape=(len(cand), len(cand)))
    _, comp = connected_components(G, directed=False)
    keep = np.isin(comp, np.unique(comp[seeds]))
    band = cand[keep]
    ids = np.full(len(keep), -1)
    ids[keep] = np.arange(len(band))
    m = keep[i] & keep[j]
    i, j, e = ids[i[m]], ids[j[m]], e[m]
    mb = keep[bf]
    bf, be = ids[bf[mb]], be[mb]
    # the faces around the band (sharing a vertex with it): the band's border sides' other
    # faces are among them, and so are all edges the cut can remove
    inband = np.zeros(nv, dtype=bool)
    inband[np.take(F, band, axis=0).ravel()] = True
    ring = local[inband[np.take(F, local, axis=0)].any(axis=1)]
    # a border side's other face is the first face of the ring beside it outside the band
    isband = np.zeros(len(F), dtype=bool)
    isband[band] = True
    other, _ = edge_faces(F, ring[~isband[ring]], be, nv)
    return band, i, j, e, bf, other, ring


def band_graph(F, nv: int, cand, seeds, local):
    """:func:`band_graph_numpy`'s arrays by the compiled kernels (``compiled.band_graph``:
    the same band, border and ring, the same arcs in another order, which no capacity or cut
    depends on), else by numpy."""
    fast = compiled.band_graph(F, nv, cand, seeds, local)
    return fast if fast is not None else band_graph_numpy(F, nv, cand, seeds, local)


def fuzzy_cut(V, F, loops, label, p, n, width, boxes=None) -> Cut:
    """The minimum cut through the band of width ``width`` around loop ``label``.

    Parameters
    ----------
    V : (nv, 3) float array
    F : (m, 3) int array
    loops : region_of_interest.PlaneLoops
        The plane's loops; ``label`` the chosen one.
    p, n : (3,) float arrays
        The plane (point, unit normal).
    width : float
        Band half-width, world units (a few pixels at the stroke's depth).
    boxes : spatial.MeshBoxes, optional
        The mesh's chunk boxes at ``V``: only the faces near the plane are looked at.

    Returns
    -------
    Cut
        The plain loop's cut where the band has no two sides to separate.
    """
    plain = loop_cut(V, F, loops, label, p, n)
    if width <= 0 or label < 0:
        return plain
    F = np.asarray(F)
    nv = len(V)
    lf = loops.loop_faces(label)
    # vertices in the slab and in a tube around the chosen loop: the band nearest it, not all
    # of the plane's neighbourhood
    Flf = np.take(F, lf, axis=0)
    edge = np.take(V, Flf[:, 0], axis=0) - np.take(V, Flf[:, 1], axis=0)
    h = float(np.median(np.linalg.norm(edge, axis=1)))
    # the faces with a vertex this close to the plane hold the band and every face around it
    reach = max(width, float(np.abs(plane_distance(np.take(V, Flf.ravel(), axis=0), p, n)).max()))
    local_f, sdl = _plane_faces(V, F, p, n, boxes, reach)
    Fl = np.take(F, local_f, axis=0)
    mark = np.zeros(nv, dtype=bool)
    mark[Fl[np.abs(sdl) <= width]] = True
    vs = np.flatnonzero(mark)
    # (the nearest loop point only where it is within the tube: a bound a hair wider, so
    # that every distance the test reads is the one an unbounded query gives; both cores)
    tube = width + h
    d, _ = cKDTree(loops.loop_points(label)).query(
        np.take(V, vs, axis=0), distance_upper_bound=tube * (1 + 1e-9) + 1e-300,
        workers=parallel.WORKERS)
    vin = np.zeros(nv, dtype=bool)
    vin[vs[d <= tube]] = True
    # triangles inside slab and tube, and the loop's own; the other loops stay out
    near = np.zeros(len(F), dtype=bool)
    near[local_f[vin[Fl].all(axis=1)]] = True
    near[lf] = True
    near[loops.faces[loops.loop != label]] = False
    cand = np.flatnonzero(near)
    band, i, j, e, bf, other, ring = band_graph(F, nv, cand, np.searchsorted(cand, lf),
                                                local_f)
    vb = np.take(F, band, axis=0)
    has = other >= 0
    side = plane_distance(np.take(V, np.take(F, other[has], axis=0).ravel(), axis=0), p, n)
    side = side.reshape(-1, 3).mean(axis=1) >= 0.0
    src = np.unique(bf[has][side])
    snk = np.unique(bf[has][~side])
    both = np.intersect1d(src, snk)                         # touching both sides: neither
    src, snk = np.setdiff1d(src, both), np.setdiff1d(snk, both)
    if len(src) == 0 or len(snk) == 0 or len(i) == 0:
        return plain
    # capacities: length x (dihedral angle + floor)
    N = face_normals(V, vb)
    ang = np.arccos(np.clip((np.take(N, i, axis=0) * np.take(N, j, axis=0)).sum(axis=1), -1.0, 1.0))
    w = np.linalg.norm(np.take(V, e[:, 0], axis=0) - np.take(V, e[:, 1], axis=0), axis=1) * \
        (ang + tol.CUT_ANGLE_FLOOR)
    cap = np.maximum(1, np.round(w / max(w.max(), 1e-300) * tol.CUT_FLOW_SCALE)).astype(np.int64)
    big = np.iinfo(np.int32).max                           # source and sink arcs
    nb = len(band)
    S, T = nb, nb + 1
    rows = np.concatenate([i, j, np.full(len(src), S), snk])
    cols = np.concatenate([j, i, src, np.full(len(snk), T)])
    caps = np.concatenate([cap, cap, np.full(len(src) + len(snk), big)])
    C = sp.csr_matrix((caps.astype(np.int32), (rows, cols)), shape=(nb + 2, nb + 2))
    C.sum_duplicates()
    plus = min_cut_source(C, S, T)[:nb]
    # vertex sides: + on + band faces only, - on - band faces only; the vertices the cut runs
    # through (on both) and all others by the plane, so the cut shifts by no more than the
    # plane's crossing edges do (a band one triangle wide gives back the plain loop)
    # (only the vertices of the faces around the band are read)
    lo, hi = face_sides(np.take(F, ring, axis=0))
    mark = np.zeros(nv, dtype=bool)
    mark[lo] = True
    mark[hi] = True
    U = np.flatnonzero(mark)
    sigma = np.zeros(nv, dtype=bool)
    sigma[U] = plane_distance(np.take(V, U, axis=0), p, n) >= 0.0
    on_p = np.zeros(nv, dtype=bool)
    on_n = np.zeros(nv, dtype=bool)
    on_p[np.compress(plus, vb, axis=0).ravel()] = True
    on_n[np.compress(~plus, vb, axis=0).ravel()] = True
    sigma[U[on_p[U] & ~on_n[U]]] = True
    sigma[U[on_n[U] & ~on_p[U]]] = False
    # the cut: every edge of the triangles touching the band whose ends now disagree
    diff = sigma[lo] != sigma[hi]
    key = np.sort(lo[diff] * nv + hi[diff])
    key = key[np.concatenate([[True], key[1:] != key[:-1]])] if len(key) else key
    E = np.column_stack([key // nv, key % nv])
    if len(E) == 0:
        return plain
    v = np.unique(E)
    # the plane's crossing points stay the cut's points: its centre (the virtual vertex) and
    # size are the loop's, so a rigid part beyond an end cut keeps s = 1
    return Cut(E, v[sigma[v]], v[~sigma[v]], band, plain.points)
