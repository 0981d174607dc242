"""Region of interest (paper 4.2): cutting planes at the curve's ends, their triangle loops,
and a flood fill into static, deformable and rigid parts.

A cutting plane at each end of the 3D reference curve is perpendicular to the curve there.
Where it meets the surface it makes one or more loops of crossing triangles; of those, the
loop holding the crossing nearest the curve's end point is the cut. The crossing edges of the
two cuts are taken out of the mesh's connectivity and what remains falls apart into pieces:

- static: the pieces on the start side of the start cut (they never move);
- region: the pieces between the two cuts (each vertex hangs on the curve);
- rigid: the pieces beyond the end cut (moved by one transform, that of a virtual vertex at
  the centre of the end cut).

Sides follow the stroke's direction: the start side is where the stroke begins, whichever way
it was drawn. An end plane that meets nothing means no rigid part; a start plane that meets
nothing means no static part. Pieces that no cut touches (other components) stay static.
The loop finder is one function (:func:`plane_loops`) so that a better one (the fuzzy min-cut
of 4.2.1) can replace it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from . import tolerances as tol
from .adjacency import VertexAdjacency, components_without_edges, vertex_adjacency
from .errors import RegionError
from .polyline import arc_length_parameters, point_at

STATIC, REGION, RIGID = 0, 1, 2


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
    """

    faces: np.ndarray
    loop: np.ndarray
    count: int
    points: np.ndarray
    point_loop: np.ndarray
    edges: np.ndarray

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

    def loop_size(self, label: int) -> float:
        """Largest distance of a loop's crossing points from their centroid (0 if none)."""
        X = self.loop_points(label)
        if len(X) == 0:
            return 0.0
        return float(np.linalg.norm(X - X.mean(axis=0), axis=1).max())


@dataclass
class Region:
    """Static / region / rigid partition of a mesh's vertices.

    Attributes
    ----------
    labels : (n,) int8 array
        STATIC (0), REGION (1) or RIGID (2) per vertex.
    start_faces, end_faces : (c,) int arrays
        Faces of the start and end cuts (empty where a plane met nothing).
    virtual_vertex : (3,) float array or None
        Centre of the end cut, which carries the rigid part beyond it; None without one.
    parts : (n,) int array, optional
        Rigid part of each RIGID vertex (-1 elsewhere): part 0 is beyond the end cut when
        there is one, the others are cut off by the user's cut lines (paper 4.2.1).
    virtual_vertices : (g, 3) float array, optional
        The virtual vertex of each rigid part (4.3): the centre of the cut that bounds it.
    cut_faces : (c,) int array, optional
        Faces of the user's cut lines' cuts.
    """

    labels: np.ndarray
    start_faces: np.ndarray
    end_faces: np.ndarray
    virtual_vertex: np.ndarray | None
    parts: np.ndarray | None = None
    virtual_vertices: np.ndarray | None = None
    cut_faces: np.ndarray | None = None

    def __post_init__(self):
        if self.parts is None:                      # one rigid part at most: beyond the end
            self.parts = np.where(self.labels == RIGID, 0, -1)
            vv = [] if self.virtual_vertex is None else [self.virtual_vertex]
            self.virtual_vertices = np.asarray(vv, dtype=np.float64).reshape(-1, 3)
        if self.cut_faces is None:
            self.cut_faces = np.zeros(0, dtype=np.int64)

    @property
    def rigid_parts(self) -> list:
        """Vertex indices of each rigid part, in part order."""
        order = np.argsort(self.parts, kind="stable")
        ps = self.parts[order]
        cuts = np.searchsorted(ps, np.arange(len(self.virtual_vertices) + 1))
        return [order[cuts[g]:cuts[g + 1]] for g in range(len(self.virtual_vertices))]

    @property
    def region(self) -> np.ndarray:
        return np.flatnonzero(self.labels == REGION)

    @property
    def rigid(self) -> np.ndarray:
        return np.flatnonzero(self.labels == RIGID)

    @property
    def static(self) -> np.ndarray:
        return np.flatnonzero(self.labels == STATIC)


def plane_loops(V, F, p, n) -> PlaneLoops:
    """Loops of triangles where the plane through ``p`` with normal ``n`` meets the mesh.

    Parameters
    ----------
    V : (nv, 3) float array
    F : (m, 3) int array
    p : (3,) float array
        A point of the plane.
    n : (3,) float array
        The plane's normal; vertices with (v - p) . n >= 0 are on its positive side.

    Returns
    -------
    PlaneLoops
    """
    sd = V @ n
    sd -= float(np.dot(p, n))
    side = sd >= 0.0
    a0 = side[F[:, 0]]
    crossing = (a0 != side[F[:, 1]]) | (a0 != side[F[:, 2]])
    cf = np.flatnonzero(crossing)
    if len(cf) == 0:
        return PlaneLoops(cf, cf, 0, np.zeros((0, 3)), cf, np.zeros((0, 2), np.int64))
    Fc = F[cf]
    a = Fc
    b = Fc[:, [1, 2, 0]]
    ec = side[a] != side[b]                       # the two crossing edges of each face
    fi = np.broadcast_to(np.arange(len(cf))[:, None], a.shape)[ec]
    lo = np.minimum(a, b)[ec].astype(np.int64)
    hi = np.maximum(a, b)[ec].astype(np.int64)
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
    t = sd[ia] / (sd[ia] - sd[ib])
    X = V[ia] + t[:, None] * (V[ib] - V[ia])
    return PlaneLoops(cf, loop, int(count), X, loop[fi[eo]], np.column_stack([ia, ib]))


def region_of_interest(V, F, C, adjacency: VertexAdjacency | None = None) -> Region:
    """Static, deformable and rigid parts for the reference curve ``C``.

    Parameters
    ----------
    V : (n, 3) float array
    F : (m, 3) int array
    C : (k, 3) float array
        The 3D reference curve, k >= 2.
    adjacency : VertexAdjacency, optional
        ``vertex_adjacency(F, len(V))``, if the caller keeps it per mesh (it is built here
        otherwise; it costs about as much as the rest of this function).

    Returns
    -------
    Region

    Raises
    ------
    RegionError
        A cut does not separate the mesh (the surface goes around it), or no part of the mesh
        lies between the cuts.
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    C = np.asarray(C, dtype=np.float64)
    (p0, n0, loops0, l0), (p1, n1, loops1, l1) = end_cuts(V, F, C)
    f0, f1 = loops0.loop_faces(l0), loops1.loop_faces(l1)

    # Cut the crossing edges of the two loops: what remains falls apart into the parts.
    if adjacency is None:
        adjacency = vertex_adjacency(F, len(V))
    comp = components_without_edges(adjacency, np.vstack([loops0.loop_edges(l0),
                                                          loops1.loop_edges(l1)]))
    ncomp = comp.max() + 1 if len(comp) else 0

    isR = np.zeros(ncomp, dtype=bool)
    isS = np.zeros(ncomp, dtype=bool)
    isG = np.zeros(ncomp, dtype=bool)
    if len(f0):
        v0 = np.unique(F[f0])
        pos = (V[v0] - p0) @ n0 >= 0.0
        isR[comp[v0[pos]]] = True
        isS[comp[v0[~pos]]] = True
    if len(f1):
        v1 = np.unique(F[f1])
        pos = (V[v1] - p1) @ n1 >= 0.0
        isR[comp[v1[~pos]]] = True
        isG[comp[v1[pos]]] = True
    if not len(f0) and not len(f1):
        # Neither plane meets the surface: the piece the curve starts on is the region.
        isR[comp[np.argmin(np.linalg.norm(V - p0, axis=1))]] = True
    if np.any(isR & isS):
        raise RegionError(
            "the cut at the start of the reference stroke does not separate the mesh (the "
            "surface goes around it, e.g. a handle or a hole); start the stroke where a cut "
            "across the limb separates it from the body")
    if np.any(isR & isG):
        raise RegionError(
            "the cut at the end of the reference stroke does not separate the mesh (the "
            "surface goes around it, e.g. a handle or a hole); end the stroke where a cut "
            "across the limb separates its tip, or past the tip")
    if np.any(isS & isG):
        raise RegionError(
            "the part beyond the end of the reference stroke is connected to the part before its "
            "start (around a handle or a hole), so it can neither stay nor move rigidly; draw "
            "the stroke along a limb, or past its tip")
    labels = np.full(len(V), STATIC, dtype=np.int8)
    labels[isR[comp]] = REGION
    labels[isG[comp]] = RIGID
    if not np.any(labels == REGION):
        raise RegionError("no part of the mesh lies between the two ends of the reference "
                          "stroke; draw the stroke along the part to deform")
    vv = None
    if np.any(labels == RIGID):
        vv = loops1.loop_points(l1).mean(axis=0)
    return Region(labels, f0, f1, vv)


def curve_frame(C, s, t=None):
    """Point and unit tangent of the polyline ``C`` at parameter ``s`` (the tangent of the
    segment holding s; at the ends, of the end segments)."""
    if t is None:
        t = arc_length_parameters(C)
    j = int(np.clip(np.searchsorted(t, s, side="right") - 1, 0, len(C) - 2))
    return point_at(C, np.array([s]), t)[0], _unit(C[j + 1] - C[j])


def end_cuts(V, F, C):
    """The cuts at both ends of the curve: for each end, (point, normal, PlaneLoops, label).

    The normal points along the curve (into the region at the start, out of it at the end).
    A loop that is far larger than the limb's cross-section in the middle of the curve
    (``tol.LOOP_SIZE_RATIO``) slices the body rather than the limb (a stroke begun at the
    armpit); the cut then moves along the curve, in steps of ``tol.LOOP_SEARCH_STEP``, to
    the first loop that fits the limb, and what lies before it stays on the end's side.
    """
    t = arc_length_parameters(C)
    pm, nm = curve_frame(C, 0.5, t)
    mid = plane_loops(V, F, pm, nm)
    size_mid = mid.loop_size(mid.nearest(pm))
    cuts = []
    for sign, s_end in ((1.0, 0.0), (-1.0, 1.0)):
        best = None
        steps = np.arange(0.0, tol.LOOP_SEARCH_MAX + 1e-12, tol.LOOP_SEARCH_STEP)
        for k, ds in enumerate(steps):
            s = s_end + sign * ds
            p, n = curve_frame(C, s, t)
            loops = plane_loops(V, F, p, n)
            lab = loops.nearest(p)
            if k == 0:
                best = (p, n, loops, lab)
            if lab < 0 or size_mid == 0.0:
                break
            if loops.loop_size(lab) <= tol.LOOP_SIZE_RATIO * size_mid:
                best = (p, n, loops, lab)
                break
        cuts.append(best)
    return cuts


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    nv = np.linalg.norm(v)
    if nv == 0:
        raise RegionError("the reference curve has a zero-length end segment; redraw the stroke")
    return v / nv
