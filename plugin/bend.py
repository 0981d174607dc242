"""Sketch-based bend (paper 5.1).

The reference curve R and the target curve T lie in one sketch plane (normal n, in-plane
basis e1, e2). A vertex v with parameter s hangs on the reference point vr = R(s); it moves to

    v' = T(vt) Rot(theta(s)) T(-vr) v                                  (eq. 6)

with vt = T(s) and theta(s) the rotation about n that takes the reference's direction at s to
the target's. Directions come from signed exterior turning angles phi_i (their sum is the
total turning angle, eq. 1); inside a segment the turning angle is blended linearly between
the segment midpoints (eq. 2-4), so theta is continuous, and theta(0) is the global rotation
between the first segments (eq. 5). The rigid part moves with its virtual vertex; the static
part is never written.

With smoothing (paper 5.4, ``smoothing``), s is smoothed over the region once per stroke and
theta once per update, both blended into the static neighbours (s = 0, theta = 0: they stay
put) and the rigid ones (the virtual vertex's s and theta).

``bend_precomputation`` does the per-stroke work (skinning, frames); ``bend_solve`` is the
cheap drag update (target -> positions).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import compiled
from . import tolerances as tol
from .parallel import for_chunks
from .polyline import arc_length_parameters, point_at
from .region_of_interest import Region
from .skinning import SkinnedRegion, skin_region
from .smoothing import smoothing_solve


def turning_angles(C2) -> np.ndarray:
    """Signed exterior turning angles at the interior nodes of a planar polyline.

    Parameters
    ----------
    C2 : (k, 2) float array

    Returns
    -------
    phi : (k-2,) float array
        In (-pi, pi]; positive turns from e1 towards e2.
    """
    d = np.diff(np.asarray(C2, dtype=np.float64), axis=0)
    a = np.arctan2(d[:, 1], d[:, 0])
    return np.angle(np.exp(1j * np.diff(a)))


def total_turning_angle(C2) -> float:
    """Total turning angle (eq. 1) of a planar polyline ``C2`` (k, 2)."""
    return float(turning_angles(C2).sum())


def segment_directions(C2, phi=None) -> np.ndarray:
    """Unwrapped direction angle of each segment: the first segment's angle plus the running
    sum of turning angles ``phi`` (``turning_angles(C2)`` unless given)."""
    d = np.diff(np.asarray(C2, dtype=np.float64), axis=0)
    a0 = np.arctan2(d[0, 1], d[0, 0])
    if phi is None:
        phi = turning_angles(C2)
    return a0 + np.concatenate([[0.0], np.cumsum(phi)])


def blended_direction(C2, s, t=None, alpha=None) -> np.ndarray:
    """Direction angle of a planar polyline at parameters ``s``, blended linearly between
    segment midpoints (eq. 2-4) and constant before the first and after the last midpoint.

    Parameters
    ----------
    C2 : (k, 2) float array
    s : (n,) float array
    t : (k,) float array, optional
        Node parameters, ``arc_length_parameters(C2)``.
    alpha : (k-1,) float array, optional
        Segment directions, ``segment_directions(C2)``.

    Returns
    -------
    a : (n,) float array
    """
    if t is None:
        t = arc_length_parameters(C2)
    if alpha is None:
        alpha = segment_directions(C2)
    mid = 0.5 * (t[:-1] + t[1:])
    return np.interp(s, mid, alpha)


@dataclass
class SketchPlane:
    """The sketch plane: a point, the in-plane basis e1 (screen right), e2 (screen down) and
    the normal n = e1 x e2 (the viewing direction)."""

    origin: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    n: np.ndarray

    def coords(self, X) -> np.ndarray:
        """(k, 2) in-plane coordinates of points ``X`` (k, 3)."""
        D = np.asarray(X, dtype=np.float64) - self.origin
        return np.column_stack([D @ self.e1, D @ self.e2])


@dataclass
class BendData(SkinnedRegion):
    """What ``bend_precomputation`` keeps for ``bend_solve``: the skinned region
    (``skinning.SkinnedRegion``: ``curve`` is the reference curve, ``s`` smoothed when the bend
    is) and the bend's own per-stroke values.

    Attributes
    ----------
    plane : SketchPlane
    flat_idx : (3 r,) int array
        Positions of the region's coordinates in the flattened (n, 3) array (one flat scatter).
    d1, d2 : (r,) float arrays
        In-plane components of v - R(s).
    a_ref : (r,) float array
        Blended reference direction at s.
    joint : float
        The least length (in s) over which the rotation grows from 0 at the start cut to the
        bend's (0: it starts at once, the paper's pivot); see :func:`joint_ramp`.
    start_radius : float
        The part's radius at the start cut (median distance of the region's vertices with
        s < 0.1 to their curve points), in s: a joint turning by theta(0) is made at least
        ``JOINT_RADII * start_radius * |theta(0)|`` long, so that its inner side, bent no
        tighter than the part is thick, does not fold.
    radius : (k,) float array or None
        With smoothing on, the part's radius (largest in-plane distance of its vertices to
        their curve points) in ``RADIUS_BINS`` bins of s: the bend's curvature against the
        reference's is held below it (:func:`curvature_limited`).
    """

    plane: SketchPlane
    flat_idx: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    a_ref: np.ndarray
    joint: float = 0.0
    start_radius: float = 0.0
    radius: np.ndarray | None = None
    layout: DragLayout | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def C2(self):
        return self.plane.coords(self.curve)

    def drag_layout(self) -> DragLayout:
        """The rows laid out for :func:`drag_solve`, built on the first drag (kept)."""
        if self.layout is None:
            self.layout = DragLayout.of(self)
        return self.layout


@dataclass
class DragLayout:
    """A bend's rows laid out for a live drag (:func:`drag_solve`), built once per stroke on
    its first drag: what eq. 6 reads per row, in the order it reads it.

    In plane coordinates the region row's displacement is (T2(s) - R2(s)) plus the rotated
    offset, both in the plane, so a drag interpolates the target once (its two plane
    coordinates as one complex value) instead of once per coordinate.

    Attributes
    ----------
    anchor2 : (r,) complex array
        The region rows' curve points R(s) in plane coordinates (x + iy), interpolated as a
        drag interpolates its target (so the reference as target moves nothing, bitwise).
    rest : (r, 3) float array
        Their rest positions (the stroke's ``BendData.rest`` itself, not a copy).
    flat : (r, 3) int array
        Where those go in the positions' flat array (``BendData.flat_idx`` seen as rows).
    rigid_rest : (q, 3) float array
        The rigid parts' rest rows, part after part.
    rigid_flat : (3 q,) int array
        Where they go in the positions' flat array.
    rigid_starts : (g + 1,) int array
        Where each part's rows start in ``rigid_rest``.
    """

    anchor2: np.ndarray
    rest: np.ndarray
    flat: np.ndarray
    rigid_rest: np.ndarray
    rigid_flat: np.ndarray
    rigid_starts: np.ndarray

    @classmethod
    def of(cls, data: BendData) -> DragLayout:
        C2 = data.C2
        anchor2 = np.interp(data.s, arc_length_parameters(data.curve),
                            C2[:, 0] + 1j * C2[:, 1])
        flat = np.ascontiguousarray(data.flat_idx, dtype=np.int64).reshape(-1, 3)
        rows = np.concatenate(data.parts) if data.parts else np.zeros(0, dtype=np.int64)
        starts = np.concatenate([[0], np.cumsum([len(p) for p in data.parts])]).astype(np.int64)
        return cls(anchor2, np.ascontiguousarray(data.rest, dtype=np.float64), flat, data.V[rows],
                   (rows[:, None] * 3 + np.arange(3)).ravel(), starts)


def bend_precomputation(V, C, plane: SketchPlane, region: Region, adjacency=None,
                        smooth=False, joint=0.0, diagonal=None) -> BendData:
    """Per-stroke precomputation: skin the region to the reference curve (paper 4.3).

    Parameters
    ----------
    V : (n, 3) float array
        Vertex positions.
    C : (k, 3) float array
        Reference curve on the sketch plane.
    plane : SketchPlane
    region : Region
        From ``region_of_interest``.
    adjacency : VertexAdjacency, optional
        The mesh's (``topology.vertex_adjacency``); needed when ``smooth``.
    smooth : bool, optional
        Smooth s now and theta at every update (paper 5.4); default False.
    joint : float, optional
        ``BendData.joint``: the length in s of the joint at the start cut (default 0).
    diagonal : float, optional
        The mesh's bounding-box diagonal where the caller has it (``spatial.MeshBoxes``):
        the smoothing's scale, else computed from ``V``.

    Returns
    -------
    BendData
    """
    skin = skin_region(V, C, region, adjacency, smooth, smooth_s=True, diagonal=diagonal)
    D = skin.rest - skin.anchors
    d1, d2 = D @ plane.e1, D @ plane.e2
    a_ref = blended_direction(plane.coords(skin.curve), skin.s,
                              arc_length_parameters(plane.coords(skin.curve)))
    flat_idx = (skin.idx[:, None] * 3 + np.arange(3)).ravel()
    start_radius = 0.0
    if joint > 0 and len(skin.s):
        near = skin.s < 0.1
        L = float(np.linalg.norm(np.diff(C, axis=0), axis=1).sum())
        if near.any() and L > 0:
            start_radius = float(np.median(np.linalg.norm(D[near], axis=1))) / L
    radius = None
    if joint > 0 and len(skin.s):
        radius = _radius_profile(skin.s, np.hypot(d1, d2))
    return BendData(**skin.shared(), plane=plane, flat_idx=flat_idx, d1=d1, d2=d2, a_ref=a_ref,
                    joint=float(joint), start_radius=start_radius, radius=radius)


#: Bins of s for the part's radius profile.
RADIUS_BINS = 24


def _radius_profile(s, r) -> np.ndarray:
    """(RADIUS_BINS,) the largest ``r`` per bin of ``s``; empty bins take their neighbours'."""
    b = np.minimum((np.asarray(s) * RADIUS_BINS).astype(np.int64), RADIUS_BINS - 1)
    out = np.full(RADIUS_BINS, -1.0)
    np.maximum.at(out, b, r)
    have = out >= 0
    if not have.all():
        k = np.arange(RADIUS_BINS)
        out = np.interp(k, k[have], out[have])
    return out


def _spread_excess(rel, cap) -> np.ndarray:
    """``rel`` (n,) with every |rel_i| held to ``cap_i``: each node's excess goes to the nearest
    nodes with room for it (alternately after and before, the nearest first), so the sum stays
    and the turning moves as little as it can. A loop over the few nodes over their cap (a
    stroke's nodes: hundreds), not over the mesh."""
    new = [float(v) for v in rel]
    cap = [float(c) for c in cap]
    n = len(new)
    for i in sorted(range(n), key=lambda j: -abs(new[j]) + cap[j]):
        e = abs(new[i]) - cap[i]
        if e <= 0:
            continue
        sgn = 1.0 if new[i] > 0 else -1.0
        new[i] = sgn * cap[i]
        for k in range(1, n):
            for j in (i + k, i - k):
                if 0 <= j < n and e > 0:
                    room = cap[j] - sgn * new[j]
                    if room > 0:
                        take = min(room, e)
                        new[j] += sgn * take
                        e -= take
            if e <= 0:
                break
        if e > 0:                                        # no room anywhere: keep it here
            new[i] += sgn * e
    return np.array(new)


def curvature_limited(T, data: "BendData") -> np.ndarray:
    """The target curve with its bending against the reference held to radii of at least
    ``tolerances.BEND_RADII`` times the part's radius at each s: where the target turns
    tighter than the part is thick (its inner side would pass through itself), the extra
    turning spreads to the neighbouring nodes (the total turning stays, segment lengths too).
    Returned unchanged (the same array) where nothing is too tight, so a target equal to the
    reference changes nothing."""
    if data.radius is None or not tol.BEND_RADII > 0 or len(T) < 4:
        return T
    pl = data.plane
    T2 = pl.coords(T)
    seg = np.diff(T2, axis=0)
    lseg = np.linalg.norm(seg, axis=1)
    L = float(lseg.sum())
    if not L > 0 or np.any(lseg <= 0):
        return T
    ang = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
    tau = np.diff(ang)                                   # turning at the interior nodes
    t = np.concatenate([[0.0], np.cumsum(lseg)]) / L
    si = t[1:-1]
    C2 = pl.coords(data.curve)
    cs = np.diff(C2, axis=0)
    cl = np.linalg.norm(cs, axis=1)
    tc = np.concatenate([[0.0], np.cumsum(cl)]) / max(float(cl.sum()), 1e-300)
    cang = np.unwrap(np.arctan2(cs[:, 1], cs[:, 0]))
    mids = 0.5 * (tc[1:] + tc[:-1])
    half = 0.5 * (lseg[1:] + lseg[:-1]) / L
    phi_c = lambda q: np.interp(q, mids, cang)           # noqa: E731
    rel = tau - (phi_c(si + half / 2) - phi_c(si - half / 2))
    r = np.interp(si, (np.arange(RADIUS_BINS) + 0.5) / RADIUS_BINS, data.radius)
    cap = 0.5 * (lseg[1:] + lseg[:-1]) / np.maximum(tol.BEND_RADII * r, 1e-300)
    if np.all(np.abs(rel) <= cap):
        return T
    new = _spread_excess(rel, cap)
    tau_new = tau + (new - rel)
    a = ang[0] + np.concatenate([[0.0], np.cumsum(tau_new)])
    P2 = np.vstack([T2[:1], T2[0] + np.cumsum(np.column_stack([np.cos(a), np.sin(a)])
                                              * lseg[:, None], axis=0)])
    return pl.origin + P2[:, :1] * pl.e1 + P2[:, 1:] * pl.e2


def joint_ramp(s, joint: float):
    """(n,) weights of the rotation near the start cut: 0 at s = 0 rising smoothly
    (smoothstep) to 1 at s = ``joint``; all ones when ``joint`` is 0. A bend whose target
    leaves the start in another direction than the reference turns the part there: over a
    joint of a fixed length rather than at once along the cut, where the static side would
    crease and fold."""
    s = np.asarray(s, dtype=np.float64)
    if not joint > 0:
        return np.ones_like(s)
    w = np.clip(s / joint, 0.0, 1.0)
    return w * w * (3.0 - 2.0 * w)


def bend_solve(data: BendData, T, theta=None, angles=None) -> np.ndarray:
    """The drag update: positions for the target curve ``T``.

    Parameters
    ----------
    data : BendData
    T : (j, 3) float array
        Target curve on the sketch plane, starting where the reference starts.
    theta : callable, optional
        ``theta(s, a_ref=None) -> (n,) float array``, the rotation field to use instead of
        ``rotation_field(data, T)`` (the morph's in-between rotations); ``a_ref``, when given,
        is the reference's blended direction at s, already known for the region.
    angles : (r,) float array, optional
        The region's angles, ``bend_parameters(data, T, theta)``, when the caller already has
        them (a refinement needs them too); computed here otherwise.

    Returns
    -------
    U : (n, 3) float array
        Deformed positions; static rows are bitwise copies of ``data.V``.
    """
    T = np.asarray(T, dtype=np.float64)
    if theta is None:
        theta = rotation_field(data, T)
    th_all = angles
    if th_all is None and data.smoothing is not None:
        th_all = bend_parameters(data, T, theta)
    if th_all is None:
        return _positions(data, T, theta, _field_angles(data, theta))

    def angles_of(sl):
        return np.array(th_all[sl], dtype=np.float64)
    return _positions(data, T, theta, angles_of)


def _field_angles(data: BendData, theta):
    """``angles_of`` for :func:`_positions`: the rotation field at the rows' s, unsmoothed."""
    def angles_of(sl):
        return np.array(theta(data.s[sl], data.a_ref[sl]), dtype=np.float64)
    return angles_of


#: Region rows a core moves at a time in :func:`_positions` (elementwise: any split gives the
#: same positions; a block's work arrays are a few MB, not the region's size, which on a scan
#: was the command's peak memory).
_POSITION_ROWS = 1 << 15


def _positions(data: BendData, T, theta, angles_of) -> np.ndarray:
    """Eq. 6 over the region (rows split over the cores) and the rigid parts' transforms:
    ``angles_of(sl)`` gives the region rows' angles, a new float64 array."""
    pl = data.plane
    tt = arc_length_parameters(T)
    U = data.V.copy()
    flat = data.flat_idx.reshape(-1, 3)
    th_rigid = _rigid_angles(data, theta)

    def part(sl):                         # in blocks: the work arrays stay small
        for lo in range(sl.start, sl.stop, _POSITION_ROWS):
            rows(slice(lo, min(sl.stop, lo + _POSITION_ROWS)))

    def rows(sl):                         # region rows sl, elementwise throughout
        s = data.s[sl]
        th = angles_of(sl)
        cm1 = np.cos(th)
        sn = np.sin(th, out=th)
        cm1 -= 1.0
        d1, d2 = data.d1[sl], data.d2[sl]
        r1 = cm1 * d1
        r1 -= sn * d2
        r2 = sn * d1
        r2 += cm1 * d2
        disp = np.empty((len(s), 3))
        for k in range(3):                # three coordinates, each a vectorized pass
            col = np.interp(s, tt, T[:, k])   # vt = T(s), column k
            col -= data.anchors[sl, k]
            col += r1 * pl.e1[k]
            col += r2 * pl.e2[k]
            disp[:, k] = col
        disp += data.rest[sl]
        U.reshape(-1)[flat[sl].ravel()] = disp.ravel()

    def rigid_parts():                    # a few parts, each one transform
        vr_g = point_at(data.curve, data.s_rigid)
        vt_g = point_at(T, data.s_rigid, tt)
        for g, idx in enumerate(data.parts):
            Xg = data.V[idx]
            U[idx] = Xg + rigid_displacement(Xg, vr_g[g], vt_g[g], th_rigid[g], pl)
    for_chunks(part, len(data.idx), also=[rigid_parts] if len(data.rigid) else [])
    return data.settle(U)


def drag_solve(data: BendData, T) -> np.ndarray:
    """:func:`bend_solve` for a live drag, its cosines and sines taken in float32 (a few times
    faster; within 1e-7 of the exact rotation, far below a pixel): without smoothing, the
    exact angles; with it and the region's ``smoothing.drag_basis`` built, theta smoothed
    through the basis (a matrix product instead of a solve), within a fraction of a pixel of
    the exact bend. With smoothing and no basis yet, exactly ``bend_solve(data, T)``. A
    release solves exactly."""
    basis = data.basis
    if basis is None and data.smoothing is not None:
        return bend_solve(data, T)
    T = np.asarray(T, dtype=np.float64)
    theta = rotation_field(data, T)
    if data.smoothing is None:
        return _drag_positions(data, T, theta, _field_angles(data, theta))
    assert basis is not None                  # smoothing with no basis solved exactly above
    p = np.concatenate([theta(basis.nodes), _rigid_angles(data, theta)])

    def angles_of(sl):
        return basis.smoothed(theta(data.s[sl], data.a_ref[sl]), p, sl)
    return _drag_positions(data, T, theta, angles_of)


def _drag_positions(data: BendData, T, theta, angles_of) -> np.ndarray:
    """:func:`_positions` for a live drag, through the stroke's :class:`DragLayout`: the
    cosines and sines in float32, the target interpolated once in plane coordinates, and each
    worker given its share of the region rows and of the rigid rows alike. The reference as
    target gives ``data.V`` bitwise; otherwise within rounding of the exact update."""
    lay = data.drag_layout()
    pl = data.plane
    T2 = pl.coords(T)
    zT = T2[:, 0] + 1j * T2[:, 1]
    tt = arc_length_parameters(T)
    U = data.V.copy()
    Uf = U.reshape(-1)
    r, q = len(data.idx), len(lay.rigid_rest)
    n = r + q
    th_rigid = _rigid_angles(data, theta)
    vr_g = point_at(data.curve, data.s_rigid)
    vt_g = point_at(T, data.s_rigid, tt)

    def region_rows(sl):
        th = angles_of(sl).astype(np.float32)
        cm1 = np.cos(th)
        sn = np.sin(th, out=th)
        cm1 -= 1.0
        w = np.interp(data.s[sl], tt, zT)
        if compiled.bend_drag_rows(cm1, sn, data.d1, data.d2, w, lay.anchor2, pl.e1, pl.e2,
                                   lay.rest, lay.flat, sl.start, sl.stop, Uf):
            return                            # the same arithmetic below, in one pass
        d1, d2 = data.d1[sl], data.d2[sl]
        w -= lay.anchor2[sl]
        a = cm1 * d1
        a -= sn * d2
        a += w.real
        b = sn * d1
        b += cm1 * d2
        b += w.imag
        for k in range(3):
            col = a * pl.e1[k]
            col += b * pl.e2[k]
            col += lay.rest[sl, k]
            Uf[lay.flat[sl, k]] = col

    def rigid_rows(lo, hi):
        st = lay.rigid_starts
        for g in range(len(st) - 1):
            a, b = max(lo, int(st[g])), min(hi, int(st[g + 1]))
            if a < b:
                X = lay.rigid_rest[a:b]
                Uf[lay.rigid_flat[3 * a:3 * b]] = (
                    X + rigid_displacement(X, vr_g[g], vt_g[g], th_rigid[g], pl)).ravel()

    def part(sl):                             # its share of both kinds of rows
        lo, hi = sl.start * r // n, sl.stop * r // n
        if lo < hi:
            region_rows(slice(lo, hi))
        lo, hi = sl.start * q // n, sl.stop * q // n
        if lo < hi:
            rigid_rows(lo, hi)
    for_chunks(part, n)
    return data.settle(U)


def _rigid_angles(data: BendData, theta) -> np.ndarray:
    """theta (g,) of each rigid part (at its virtual vertex's s)."""
    if len(data.s_rigid) == 0:
        return np.zeros(0)
    return np.asarray(theta(data.s_rigid), dtype=np.float64).reshape(-1)


def bend_parameters(data: BendData, T, theta=None) -> np.ndarray:
    """theta (r,) of each region vertex for the target ``T``: the rotation field at its s,
    smoothed over the region when ``data`` carries a smoothing system (paper 5.4)."""
    if theta is None:
        theta = rotation_field(data, np.asarray(T, dtype=np.float64))
    th = np.array(theta(data.s, data.a_ref), dtype=np.float64)
    if data.smoothing is not None:
        assert data.ring is not None                  # built with the smoothing system
        th[data.free] = smoothing_solve(data.smoothing, th[data.free],
                                        data.ring(_rigid_angles(data, theta), th))
    return th


def bend_points(data: BendData, T, X, s, theta) -> np.ndarray:
    """Positions (k, 3) of rest points ``X`` (k, 3) with parameters ``s`` and ``theta`` (k,)
    under the bend into ``T`` (eq. 6): what a region vertex with those parameters does."""
    T = np.asarray(T, dtype=np.float64)
    X = np.asarray(X, dtype=np.float64)
    s = np.asarray(s, dtype=np.float64)
    th = np.asarray(theta, dtype=np.float64)
    pl = data.plane
    vr = point_at(data.curve, s)
    D = X - vr
    d1, d2 = D @ pl.e1, D @ pl.e2
    c1, sn = np.cos(th) - 1.0, np.sin(th)
    r1, r2 = c1 * d1 - sn * d2, sn * d1 + c1 * d2
    return X + (point_at(T, s) - vr) + r1[:, None] * pl.e1 + r2[:, None] * pl.e2


def rotation_field(data: BendData, T, ramp=True):
    """theta(s) of the bend into ``T``: blended target direction minus reference direction,
    on the branch where the global rotation theta(0) lies in [-pi, pi] (what the morph turns
    through); ``ramp`` False leaves the joint's ramp (:func:`joint_ramp`) out."""
    T2 = data.plane.coords(T)
    C2 = data.C2
    tt2, alpha_t = arc_length_parameters(T2), segment_directions(T2)
    tr2, alpha_r = arc_length_parameters(C2), segment_directions(C2)
    alpha_t = alpha_t - 2 * np.pi * np.round((alpha_t[0] - alpha_r[0]) / (2 * np.pi))

    joint = data.joint if ramp else 0.0
    if joint > 0:                     # no tighter than the part is thick (JOINT_RADII)
        th0 = float(blended_direction(T2, np.zeros(1), tt2, alpha_t)[0]
                    - blended_direction(C2, np.zeros(1), tr2, alpha_r)[0])
        joint = min(1.0, max(joint, tol.JOINT_RADII * data.start_radius * abs(th0)))

    def theta(s, a_ref=None):
        if a_ref is None:
            a_ref = blended_direction(C2, s, tr2, alpha_r)
        th = blended_direction(T2, s, tt2, alpha_t)
        th -= a_ref
        if joint > 0 and np.ndim(th):     # the ramp is exactly 1 from s = joint on
            near = np.flatnonzero(np.asarray(s) < joint)
            th[near] *= joint_ramp(np.asarray(s)[near], joint)
        elif joint > 0:
            th = th * joint_ramp(s, joint)
        return th
    return theta


def rigid_displacement(X, vr, vt, theta, plane: SketchPlane) -> np.ndarray:
    """Displacement of points ``X`` (g, 3) under T(vt) Rot(theta about n) T(-vr), written so that
    theta = 0 and vt = vr give exactly zero."""
    c1 = np.cos(theta) - 1.0
    sn = np.sin(theta)
    e1, e2 = plane.e1, plane.e2
    M = c1 * (np.outer(e1, e1) + np.outer(e2, e2)) + sn * (np.outer(e2, e1) - np.outer(e1, e2))
    return (X - vr) @ M.T + (vt - vr)
