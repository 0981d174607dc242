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
nothing means no static part. Pieces that no cut touches (other components) stay static,
except those that sit on the moving part (an eye, a tooth, a garment): they move with the
rigid part they sit on, or with the skin of the region under them (:func:`_attached`).
The cuts themselves (a plane's loops, plain and fuzzy cuts of 4.2.1) are in ``cuts``. Where one
loop does not separate the mesh (higher genus) the plane's other loops join the cut, each kept
only where the sides would merge without it. The user's cut lines cut further pieces off the
region; each becomes a rigid part with its own virtual vertex (4.3), except a piece next to
the end cut, which moves with the part beyond it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import compiled
from . import tolerances as tol
from .cuts import cut, loop_cut, plane_loops
from .errors import RegionError
from .parallel import run_all
from .polyline import arc_length_parameters, point_at
from .topology import VertexAdjacency, components_without_edges, vertex_adjacency

STATIC, REGION, RIGID = 0, 1, 2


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
    attached : (a,) int array, optional
        REGION vertices of the separate components that sit on the region (an eye, a
        tooth, a garment; ``tolerances.ATTACH_REACH``), piece by piece; empty by default.
    attached_starts : (p + 1,) int array, optional
        Where each such piece's vertices start in ``attached``.
    bindings : (b, 2) int array, optional
        (attached vertex, one of the ``tolerances.ATTACH_SKIN_NEIGHBOURS`` region vertices
        of the cut pieces nearest it): the edges that tie each attached vertex into the
        region's smoothing (paper 5.4), so that it takes the parameter and the angles of the
        skin it sits on.
    """

    labels: np.ndarray
    start_faces: np.ndarray
    end_faces: np.ndarray
    virtual_vertex: np.ndarray | None
    parts: np.ndarray | None = None
    virtual_vertices: np.ndarray | None = None
    cut_faces: np.ndarray | None = None
    attached: np.ndarray | None = None
    attached_starts: np.ndarray | None = None
    bindings: np.ndarray | None = None

    def __post_init__(self):
        if self.parts is None:                      # one rigid part at most: beyond the end
            self.parts = np.where(self.labels == RIGID, 0, -1)
            vv = [] if self.virtual_vertex is None else [self.virtual_vertex]
            self.virtual_vertices = np.asarray(vv, dtype=np.float64).reshape(-1, 3)
        if self.cut_faces is None:
            self.cut_faces = np.zeros(0, dtype=np.int64)
        if self.attached is None:
            self.attached = np.zeros(0, dtype=np.int64)
            self.attached_starts = np.zeros(1, dtype=np.int64)
        if self.bindings is None:
            self.bindings = np.zeros((0, 2), dtype=np.int64)

    @property
    def rigid_parts(self) -> list:
        """Vertex indices of each rigid part, in part order."""
        parts = np.asarray(self.parts)                 # both set by __post_init__
        g_count = len(np.asarray(self.virtual_vertices).reshape(-1, 3))
        rig = np.flatnonzero(parts >= 0)                # sort the rigid vertices only
        order = rig[np.argsort(parts[rig], kind="stable")]
        ps = parts[order]
        cuts = np.searchsorted(ps, np.arange(g_count + 1))
        return [order[cuts[g]:cuts[g + 1]] for g in range(g_count)]

    @property
    def region(self) -> np.ndarray:
        return np.flatnonzero(self.labels == REGION)

    @property
    def rigid(self) -> np.ndarray:
        return np.flatnonzero(self.labels == RIGID)

    @property
    def static(self) -> np.ndarray:
        return np.flatnonzero(self.labels == STATIC)


@dataclass
class Parts:
    """The mesh's pieces once cuts are taken out of its connectivity.

    Attributes
    ----------
    comp : (n,) int array
        Piece of each vertex.
    region, static, rigid : (pieces,) bool arrays
        Which pieces the cuts mark as region, static and rigid.
    conflict : str or None
        "start", "end" or "around" when a piece is marked twice (the cuts do not separate).
    """

    comp: np.ndarray
    region: np.ndarray
    static: np.ndarray
    rigid: np.ndarray
    conflict: str | None


def _parts(adjacency, cut0, cut1, extra, V, p0, body=None) -> Parts:
    """The pieces once the cuts are taken out. ``extra`` holds (plane, Cut) pairs of the
    planes' other loops (plane 0: start, 1: end); each acts as its plane's cut does (region on
    the side the curve runs into)."""
    cuts = [(0, cut0), (1, cut1)] + list(extra)
    E = np.vstack([c.edges for _, c in cuts])
    comp = components_without_edges(adjacency, E)
    nc = comp.max() + 1 if len(comp) else 0
    isR, isS, isG = (np.zeros(nc, dtype=bool) for _ in range(3))
    for end, c in cuts:
        if end == 0:
            isR[comp[c.pos]] = True
            isS[comp[c.neg]] = True
        else:
            isR[comp[c.neg]] = True
            isG[comp[c.pos]] = True
    if not len(cut0.edges) and not len(cut1.edges):
        # Neither plane meets the surface: the piece the curve starts on is the region.
        on = np.arange(len(V)) if body is None else np.flatnonzero(body)
        isR[comp[on[np.argmin(np.linalg.norm(V[on] - p0, axis=1))]]] = True
    conflict = ("start" if np.any(isR & isS) else "end" if np.any(isR & isG)
                else "around" if np.any(isS & isG) else None)
    return Parts(comp, isR, isS, isG, conflict)


_CONFLICT = {
    "start": "the cut at the start of the reference stroke does not separate the mesh (the "
             "surface goes around it, e.g. a handle or a hole); start the stroke where a cut "
             "across the limb separates it from the body",
    "end": "the cut at the end of the reference stroke does not separate the mesh (the "
           "surface goes around it, e.g. a handle or a hole); end the stroke where a cut "
           "across the limb separates its tip, or past the tip",
    "around": "the part beyond the end of the reference stroke is connected to the part before "
              "its start (around a handle or a hole), so it can neither stay nor move rigidly; "
              "draw the stroke along a limb, or past its tip"}


def region_of_interest(V, F, C, adjacency: VertexAdjacency | None = None, width=0.0,
                       partitions=None, boxes=None, body=None, camera=None) -> Region:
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
    width : float, optional
        Half-width (world units) of the fuzzy band around each cut (paper 4.2.1); 0 (the
        default) cuts along the plain plane loops.
    partitions : list of CutPlane, optional
        The user's cut lines: each piece of the region they cut off becomes a rigid part with
        its own virtual vertex, the centre of its cut (4.2.1, 4.3).
    boxes : spatial.MeshBoxes, optional
        The mesh's chunk boxes at ``V`` (``spatial.boxes_of``): the planes look at the faces
        near them only (the same region; without it every plane walks the whole mesh).
    body : (n,) bool array, optional
        The vertices of the component(s) the stroke is drawn over (``sketch.stroke_body``):
        only their loops are cuts (not an eye's or a lip's that the plane meets beside the
        curve); None: every loop.
    camera : camera.Camera, optional
        The camera the stroke was drawn in: a plane's cut is then the loop the stroke lies
        over as seen (:func:`limb_loop`); None: the nearest loop.

    Returns
    -------
    Region

    Raises
    ------
    RegionError
        A cut does not separate the mesh even with all loops of its plane (4.2: on a surface
        of higher genus a plane's other loops join the cut, each kept only where the two sides
        would merge without it), or no part of the mesh lies between the cuts.
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    C = np.asarray(C, dtype=np.float64)
    ends = end_cuts(V, F, C, boxes, body, camera)
    (p0, n0, loops0, l0), (p1, n1, loops1, l1) = ends
    cut0, cut1 = run_all(lambda: cut(V, F, loops0, l0, p0, n0, width, boxes),
                         lambda: cut(V, F, loops1, l1, p1, n1, width, boxes))
    if adjacency is None:
        adjacency = vertex_adjacency(F, len(V))
    pieces = _parts(adjacency, cut0, cut1, [], V, p0, body)
    if pieces.conflict and width > 0:
        # a band that reaches past the limb (onto the body beside it) may not separate: the
        # plain loop of that end then cuts instead
        plain0 = loop_cut(V, F, loops0, l0, p0, n0)
        plain1 = loop_cut(V, F, loops1, l1, p1, n1)
        for c0, c1 in ((plain0, cut1), (cut0, plain1), (plain0, plain1)):
            r = _parts(adjacency, c0, c1, [], V, p0, body)
            if not r.conflict:
                cut0, cut1, pieces = c0, c1, r
                break
        else:
            cut0, cut1 = plain0, plain1
    if pieces.conflict:
        # Higher genus: all the planes' other loops join the cut, then each one leaves it again
        # unless that merges the sides (farthest from the curve's ends first).
        far = []
        for k, ((p, n, loops, lab), end) in enumerate(zip(ends, (C[0], C[-1]), strict=True)):
            for other in range(loops.count):
                if other != lab:
                    d = float(np.linalg.norm(loops.loop_points(other).mean(axis=0) - end))
                    far.append((d, (k, cut(V, F, loops, other, p, n, width, boxes))))
        extra = [c for _, c in sorted(far, key=lambda dc: -dc[0])]
        res = _parts(adjacency, cut0, cut1, extra, V, p0, body)
        if res.conflict:
            raise RegionError(_CONFLICT[pieces.conflict])
        for c in list(extra):
            trial = [x for x in extra if x is not c]
            r = _parts(adjacency, cut0, cut1, trial, V, p0, body)
            if not r.conflict:
                extra, res = trial, r
        pieces = res
    per_piece = np.full(len(pieces.region), STATIC, dtype=np.int8)   # one gather per vertex
    per_piece[pieces.region] = REGION
    per_piece[pieces.rigid] = RIGID
    labels = per_piece[pieces.comp]
    if not np.any(labels == REGION):
        raise RegionError("no part of the mesh lies between the two ends of the reference "
                          "stroke; draw the stroke along the part to deform")
    parts = np.where(labels == RIGID, 0, -1)
    has_end = bool(np.any(labels == RIGID))
    vv = [cut1.centre] if has_end else []
    cut_faces = np.zeros(0, dtype=np.int64)
    if partitions:
        labels, parts, vv, cut_faces = _partitioned(V, F, C, adjacency, labels, parts, vv,
                                                    cut0, cut1, partitions, width, boxes)
    free = ~(pieces.region | pieces.static | pieces.rigid)     # pieces no cut touched
    on_skin: tuple = ()
    if tol.ATTACH_REACH > 0 and free.any():
        labels, parts, vv, on_skin = _attached(V, pieces.comp, free, labels, parts, vv)
    return Region(labels, cut0.faces, cut1.faces, cut1.centre if has_end else None, parts,
                  np.asarray(vv, dtype=np.float64).reshape(-1, 3), cut_faces, *on_skin)


def _partitioned(V, F, C, adjacency, labels, parts, vv, cut0, cut1, partitions, width,
                 boxes=None):
    """Rigid parts cut off the region by the user's cut lines (paper 4.2.1). A piece between
    a cut line and the end cut joins the rigid part beyond the end cut (one transform, so the
    two do not come apart); every other piece gets its own virtual vertex."""
    has_end = len(vv) > 0
    pcuts = []
    for cp in partitions:
        loops = plane_loops(V, F, cp.p, cp.n, boxes)
        lab = cp.choose(loops)
        if lab >= 0:
            pcuts.append(cut(V, F, loops, lab, cp.p, cp.n, width, boxes))
    if not pcuts:
        return labels, parts, vv, np.zeros(0, dtype=np.int64)
    E = np.vstack([cut0.edges, cut1.edges] + [c.edges for c in pcuts])
    comp = components_without_edges(adjacency, E)
    reg = labels == REGION
    # the freely deformable region: the piece the start cut bounds (else the end cut, else
    # the piece nearest the curve's start)
    seeds = cut0.pos if len(cut0.pos) else cut1.neg
    seeds = seeds[reg[seeds]]
    if len(seeds) == 0:
        ri = np.flatnonzero(reg)
        seeds = ri[[np.argmin(np.linalg.norm(V[ri] - C[0], axis=1))]]
    main = np.unique(comp[seeds])
    labels, parts, vv = labels.copy(), parts.copy(), list(vv)
    for piece in np.setdiff1d(np.unique(comp[reg]), main):
        touching = [c for c in pcuts if np.any(comp[np.concatenate([c.pos, c.neg])] == piece)]
        if not touching:
            continue
        idx = np.flatnonzero(reg & (comp == piece))
        labels[idx] = RIGID
        if has_end and np.any(comp[cut1.neg] == piece):
            parts[idx] = 0              # next to the end cut: one body with the part beyond
            continue
        parts[idx] = len(vv)
        vv.append(touching[0].centre)
    return labels, parts, vv, np.concatenate([c.faces for c in pcuts])


def _attached(V, comp, free, labels, parts, vv):
    """Components that sit on the moving part move with it (``tolerances.ATTACH_REACH``):
    each free piece (one that no cut touched: an eye, a tooth, a nail, a garment) whose centre
    lies in the moving part's box, and most of whose vertices have a moving vertex of the cut
    pieces as their nearest, moves with what it sits on:

    - on a rigid part (most of those nearest vertices are rigid): it joins that part, one body
      with it (the most of their parts);
    - on the region: it joins the region, each of its vertices tied to the region vertices
      nearest it (``Region.bindings``), so that it takes the parameter and the angles of the
      skin under it (the smoothing, paper 5.4); the solves then move each such piece by the
      rigid motion that fits its vertices best (``skinning.AttachedPieces.fit``). Pieces
      that touch (an eye and its lid, teeth in a gum) are one piece (:func:`_touching`).

    Other pieces stay static, bitwise. Returns (labels, parts, vv, on_skin): ``on_skin`` is
    () or the Region's (attached, attached_starts, bindings)."""
    moving = labels != STATIC
    cut_pieces = ~free[comp]
    lo, hi = V[moving].min(axis=0), V[moving].max(axis=0)
    reach = tol.ATTACH_REACH * float(np.linalg.norm(hi - lo))
    lo, hi = lo - reach, hi + reach
    order = compiled.stable_argsort(comp)
    bounds = np.searchsorted(comp[order], np.arange(len(free) + 1))
    chosen = []
    for p in np.flatnonzero(free):
        idx = order[bounds[p]:bounds[p + 1]]
        centre = V[idx].mean(axis=0)
        if np.all(centre >= lo) and np.all(centre <= hi):
            chosen.append(idx)
    if not chosen:
        return labels, parts, vv, ()
    from scipy.spatial import cKDTree
    every = np.concatenate(chosen)
    # the cut pieces' vertices within reach of the chosen pieces' box: the only ones a query
    # bounded by reach can return (not a tree of the whole body per stroke)
    P = V[every]
    near_lo, near_hi = P.min(axis=0) - reach, P.max(axis=0) + reach
    inside = cut_pieces.copy()
    for c in range(3):
        x = V[:, c]
        inside &= (x >= near_lo[c]) & (x <= near_hi[c])
    body = np.flatnonzero(inside)
    if not len(body):                           # nothing to sit on within reach
        return labels, parts, vv, ()
    tree = cKDTree(V[body])
    labels, parts, vv = labels.copy(), parts.copy(), list(vv)
    on_region = []
    d_all, j_all = tree.query(P, distance_upper_bound=reach, workers=-1)
    at = np.concatenate([[0], np.cumsum([len(i) for i in chosen])])
    for k, idx in enumerate(chosen):
        d, j = d_all[at[k]:at[k + 1]], j_all[at[k]:at[k + 1]]
        near = np.isfinite(d)
        if not near.any():
            continue
        nearest = body[j[near]]
        on = moving[nearest]
        if 2 * int(on.sum()) <= len(idx):
            continue                            # it sits on the static part: it stays
        held = parts[nearest[on]]
        held = held[held >= 0]
        if 2 * len(held) > int(on.sum()):       # on a rigid part: one body with it
            labels[idx] = RIGID
            parts[idx] = int(np.bincount(held).argmax())
        else:
            on_region.append(idx)
    if not on_region:
        return labels, parts, vv, ()
    skin = np.flatnonzero(cut_pieces & (labels == REGION))
    on_region = _touching(V, on_region)
    attached = np.concatenate(on_region).astype(np.int64)
    starts = np.concatenate([[0], np.cumsum([len(i) for i in on_region])]).astype(np.int64)
    k = max(1, min(int(tol.ATTACH_SKIN_NEIGHBOURS), len(skin)))
    _, j = cKDTree(V[skin]).query(V[attached], k=k, workers=-1)
    j = j.reshape(len(attached), k)
    labels[attached] = REGION
    bindings = np.column_stack([np.repeat(attached, k), skin[j.ravel()]])
    return labels, parts, vv, (attached, starts, bindings)


def _touching(V, pieces) -> list:
    """``pieces`` (lists of vertex indices) merged where they touch or pass into each other (a
    tooth set in its gum, an eye under its lid): two pieces are one where a vertex of one
    lies within twice the pieces' typical vertex spacing (the median distance of a vertex to
    its nearest neighbour) of a vertex of the other. Such pieces then move as one body."""
    if len(pieces) < 2:
        return pieces
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree
    rows = np.concatenate(pieces)
    label = np.repeat(np.arange(len(pieces)), [len(p) for p in pieces])
    tree = cKDTree(V[rows])
    d, _ = tree.query(V[rows[::7]], k=2, workers=-1)       # a sample gives the spacing
    spacing = float(np.median(d[:, 1]))
    if not spacing > 0:
        return pieces
    d, j = tree.query(V[rows], k=tol.ATTACH_TOUCH_NEIGHBOURS,
                      distance_upper_bound=tol.ATTACH_TOUCH * spacing, workers=-1)
    hit = np.isfinite(d)
    a = np.repeat(label[:, None], d.shape[1], axis=1)[hit]
    b = label[j[hit]]
    other = a != b
    g = len(pieces)
    graph = coo_matrix((np.ones(int(other.sum())), (a[other], b[other])), shape=(g, g))
    count, merged = connected_components(graph, directed=False)
    if count == g:
        return pieces
    return [np.concatenate([pieces[k] for k in np.flatnonzero(merged == c)])
            for c in range(count)]


def curve_frame(C, s, t=None):
    """Point and unit tangent of the polyline ``C`` at parameter ``s`` (the tangent of the
    segment holding s; at the ends, of the end segments)."""
    if t is None:
        t = arc_length_parameters(C)
    j = int(np.clip(np.searchsorted(t, s, side="right") - 1, 0, len(C) - 2))
    return point_at(C, np.array([s]), t)[0], _unit(C[j + 1] - C[j])


def end_cuts(V, F, C, boxes=None, body=None, camera=None):
    """The cuts at both ends of the curve: for each end, (point, normal, PlaneLoops, label).

    The normal points along the curve (into the region at the start, out of it at the end).
    A loop that is far larger than the limb's cross-section in the middle of the curve
    (``tol.LOOP_SIZE_RATIO``) slices the body rather than the limb (a stroke begun at the
    armpit); the cut then moves along the curve, in steps of ``tol.LOOP_SEARCH_STEP``, to
    the first loop that fits the limb, and what lies before it stays on the end's side. A
    plane whose loops all lie far from the curve (past the hand of a stroke run beyond it, the
    plane across a leg far below) meets nothing of the limb: that end has no cut. With
    ``body`` (a vertex mask) only the loops on it count; with ``camera`` the loop is the one
    the stroke lies over as seen (:func:`limb_loop`).
    """
    t = arc_length_parameters(C)
    pm, nm = curve_frame(C, 0.5, t)
    frames = [curve_frame(C, s, t) for s in (0.0, 1.0)]
    # the middle's plane and both end planes at once (what the search starts from)
    mid, *first = run_all(*(lambda p=p, n=n: plane_loops(V, F, p, n, boxes).on(body)
                            for p, n in [(pm, nm)] + frames))
    size_mid = mid.loop_size(limb_loop(mid, pm, nm, camera))
    # how far from the curve a loop may lie and still be the limb's: as far as the middle's
    # (a stroke drawn beside the limb) twice over, plus LOOP_SIZE_RATIO of its size
    reach = np.inf
    if size_mid > 0:
        reach = 2.0 * float(np.min(np.linalg.norm(mid.points - pm, axis=1))) + \
            tol.LOOP_SIZE_RATIO * size_mid
    cuts = []
    for e, (sign, s_end) in enumerate(((1.0, 0.0), (-1.0, 1.0))):
        best = None
        steps = np.arange(0.0, tol.LOOP_SEARCH_MAX + 1e-12, tol.LOOP_SEARCH_STEP)
        for k, ds in enumerate(steps):
            s = s_end + sign * ds
            if k == 0:
                (p, n), loops = frames[e], first[e]
            else:
                p, n = curve_frame(C, s, t)
                loops = plane_loops(V, F, p, n, boxes).on(body)
            lab = limb_loop(loops, p, n, camera)
            if lab >= 0 and np.min(np.linalg.norm(loops.points - p, axis=1)) > reach:
                lab = -1       # the plane meets only other parts, far off (past a fingertip)
            if k == 0:
                best = (p, n, loops, lab)
            if lab < 0 or size_mid == 0.0:
                break
            if loops.loop_size(lab) <= tol.LOOP_SIZE_RATIO * size_mid:
                best = (p, n, loops, lab)
                break
        cuts.append(best)
    return cuts


def limb_loop(loops, p, n, camera=None) -> int:
    """The loop of a plane (point ``p`` on the curve, normal ``n``) that is the limb's: the
    nearest loop (the paper's choice), unless it lies inside the loop that the line of sight
    through ``p`` in ``camera`` meets first (a stroke's planes hold the viewing direction):
    then that one, the outline the stroke was drawn over, not a nostril or a mouth inside a
    head that happens to lie nearer the curve. A stroke drawn a little beside a limb keeps
    the limb (the body seen behind it does not hold it)."""
    near = loops.nearest(p)
    if camera is None or near < 0:
        return near
    seen = loops.seen_first(camera.eye, p, n)
    if seen < 0 or seen == near:
        return near
    return seen if loops.encloses(seen, loops.loop_points(near).mean(axis=0), n) else near


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    nv = np.linalg.norm(v)
    if nv == 0:
        raise RegionError("the reference curve has a zero-length end segment; redraw the stroke")
    return v / nv
