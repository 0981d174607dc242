"""Ray casting of stroke rays against the mesh, in numpy, float64.

Only the triangles whose screen-space bounding box contains one of the query pixels can be
hit by the rays through those pixels, so the rays are tested against those triangles alone
(an exact cull for a pinhole camera; triangles reaching behind the camera are always kept):
a stroke has a few dozen rays and the cull leaves few triangles, so a vectorized
ray-triangle test over them is enough, and a stroke needs no ray-tracing library (Open3D is
for the live window only). Distances are then refined on the hit triangle's plane.
"""
from __future__ import annotations

import numpy as np

from . import tolerances as tol
from .camera import Camera
from .topology import bbox_diagonal

#: Ray-triangle pairs tested per block (bounds the temporary arrays: ~100 bytes a pair).
PAIRS_PER_BLOCK = 1 << 20


def candidate_faces(V, F, camera: Camera, P, pad: float = 1.0, boxes=None) -> np.ndarray:
    """Faces whose projected bounding box (padded by ``pad`` pixels) contains a point of ``P``.

    A face is out when all three of its vertices lie beyond the same side of the query
    window (Cohen-Sutherland outcodes); vertices at or behind the camera plane get no
    outcode, so faces reaching behind the camera are always kept.

    Parameters
    ----------
    V : (n, 3) float array
    F : (m, 3) int array
    camera : Camera
    P : (k, 2) float array
        Screen points.
    pad : float, optional
    boxes : spatial.MeshBoxes, optional
        The mesh's chunk boxes at ``V``: only the faces of the chunks that may project into
        the window are projected (the same faces, at the cost of those near the stroke).

    Returns
    -------
    f : (c,) int array
    """
    P = np.asarray(P, dtype=np.float64).reshape(-1, 2)
    lo, hi = P.min(axis=0) - pad, P.max(axis=0) + pad
    F = np.asarray(F)
    if boxes is None:
        X, z = camera.project(V)
        code = _outcodes(X, z, lo, hi)
        f = np.flatnonzero((code[F[:, 0]] & code[F[:, 1]] & code[F[:, 2]]) == 0)
        Ff = np.take(F, f, axis=0)
        Xf, zf = np.take(X, Ff, axis=0), z[Ff]
    else:
        f = boxes.in_window(camera, lo, hi)
        Xf, zf = camera.project(np.take(V, np.take(F, f, axis=0).ravel(), axis=0))
        Xf, zf = Xf.reshape(-1, 3, 2), zf.reshape(-1, 3)
        code = _outcodes(Xf.reshape(-1, 2), zf.ravel(), lo, hi).reshape(-1, 3)
        keep = (code[:, 0] & code[:, 1] & code[:, 2]) == 0
        f, Xf, zf = f[keep], np.compress(keep, Xf, axis=0), np.compress(keep, zf, axis=0)
    if len(P) > 1 and len(f):
        # A long stroke's window is large: keep the faces whose box holds some point. The
        # points are marked on a 1-pixel grid over their window; a summed-area table then
        # counts the marks inside each face's box in constant time (a superset at cell
        # granularity: the ray cast decides).
        front = (zf > 0).all(axis=1)
        origin = lo
        W, H = (np.floor(hi - origin).astype(int) + 1)
        marks = np.zeros((H, W), dtype=np.int32)
        ij = np.floor(P - origin).astype(int)
        marks[ij[:, 1], ij[:, 0]] = 1
        S = np.zeros((H + 1, W + 1), dtype=np.int32)
        S[1:, 1:] = marks.cumsum(axis=0).cumsum(axis=1)     # S[y + 1, x + 1]: marks to (x, y)
        with np.errstate(invalid="ignore"):
            flo = np.floor(Xf.min(axis=1) - pad - origin)
            fhi = np.floor(Xf.max(axis=1) + pad - origin)
        flo = np.nan_to_num(flo, nan=0.0, posinf=0.0, neginf=0.0)
        fhi = np.nan_to_num(fhi, nan=-1.0, posinf=-1.0, neginf=-1.0)
        x0 = np.clip(flo[:, 0], 0, W - 1).astype(int)
        y0 = np.clip(flo[:, 1], 0, H - 1).astype(int)
        x1 = np.clip(fhi[:, 0], 0, W - 1).astype(int)
        y1 = np.clip(fhi[:, 1], 0, H - 1).astype(int)
        inside = (fhi[:, 0] >= 0) & (fhi[:, 1] >= 0) & (flo[:, 0] <= W - 1) & \
            (flo[:, 1] <= H - 1)
        count = S[y1 + 1, x1 + 1] - S[y0, x1 + 1] - S[y1 + 1, x0] + S[y0, x0]
        count[~inside] = 0
        f = f[(count > 0) | ~front]
    return f


def _outcodes(X, z, lo, hi) -> np.ndarray:
    """(k,) uint8 Cohen-Sutherland outcodes of screen points ``X`` (k, 2) against the window
    [``lo``, ``hi``]; 0 for points at or behind the camera plane (``z`` <= 0)."""
    with np.errstate(invalid="ignore"):
        code = ((X[:, 0] < lo[0]).astype(np.uint8) | ((X[:, 0] > hi[0]) << 1).astype(np.uint8)
                | ((X[:, 1] < lo[1]) << 2).astype(np.uint8)
                | ((X[:, 1] > hi[1]) << 3).astype(np.uint8))
    code[~(z > 0)] = 0
    return code


def ray_face_pairs(V, F, camera: Camera, faces, P, pad: float = 1.0):
    """The (ray, candidate) pairs worth a ray-triangle test: candidate ``faces[c]`` for the
    ray through ``P[r]`` where the face's projected box (padded by ``pad`` pixels) holds that
    point, or where the face reaches behind the camera. A long stroke's candidates are the
    faces near any of its points; each ray then tests only those near its own (the same hits,
    in the same order, as testing every pair).

    Returns
    -------
    ray, cand : (p,) int arrays
        Sorted by ray, then by candidate.
    """
    P = np.asarray(P, dtype=np.float64).reshape(-1, 2)
    faces = np.asarray(faces, dtype=np.int64)
    rays, cands = [], []
    block = max(1, PAIRS_PER_BLOCK // max(len(P), 1))
    for c0 in range(0, len(faces), block):
        Fc = np.take(F, faces[c0:c0 + block], axis=0)
        X, z = camera.project(np.take(V, Fc.ravel(), axis=0))
        X, z = X.reshape(-1, 3, 2), z.reshape(-1, 3)
        with np.errstate(invalid="ignore"):
            lo, hi = X.min(axis=1) - pad, X.max(axis=1) + pad
        behind = np.asarray(~(z > 0).all(axis=1))
        with np.errstate(invalid="ignore"):
            inside = ((P[:, None, 0] >= lo[None, :, 0]) & (P[:, None, 0] <= hi[None, :, 0]) &
                      (P[:, None, 1] >= lo[None, :, 1]) & (P[:, None, 1] <= hi[None, :, 1]))
        inside |= behind[None, :]
        r, c = np.nonzero(inside)
        rays.append(r)
        cands.append(c + c0)
    ray, cand = np.concatenate(rays), np.concatenate(cands)
    o = np.lexsort((cand, ray))
    return ray[o], cand[o]


def pair_intersections(V, F, faces, O, D, ray, cand):
    """The hits of the given (ray, candidate) pairs only (``ray_face_pairs``), as
    :func:`intersections` returns them (Moller-Trumbore in float64, edges included, both
    facings, ahead of the origin): a pair's arithmetic does not depend on the others, so a
    subset of pairs finds the same hits with the same distances."""
    faces = np.asarray(faces, dtype=np.int64)
    rays, hit_faces, ts = [], [], []
    for k0 in range(0, len(ray), PAIRS_PER_BLOCK):
        r, c = ray[k0:k0 + PAIRS_PER_BLOCK], cand[k0:k0 + PAIRS_PER_BLOCK]
        Fc = np.take(F, faces[c], axis=0)
        A = np.take(V, Fc[:, 0], axis=0)
        E1 = np.take(V, Fc[:, 1], axis=0) - A
        E2 = np.take(V, Fc[:, 2], axis=0) - A
        o, d = O[r], D[r]
        p = np.cross(d, E2)
        det = np.einsum("pj,pj->p", p, E1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            s = o - A
            u = np.einsum("pj,pj->p", s, p) * inv
            q = np.cross(s, E1)
            v = np.einsum("pj,pj->p", d, q) * inv
            t = np.einsum("pj,pj->p", q, E2) * inv
            ok = (det != 0) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & np.isfinite(t)
        rays.append(r[ok])
        hit_faces.append(faces[c[ok]])
        ts.append(t[ok])
    if not rays:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    return np.concatenate(rays), np.concatenate(hit_faces), np.concatenate(ts)


def _cast(V, F, camera: Camera, f, P, O, D):
    """The hits of the rays through ``P`` among the candidates ``f``: every pair for one ray,
    the pairs near each ray's point for several."""
    if len(P) == 1:
        return intersections(V, F, f, O, D)
    return pair_intersections(V, F, f, O, D, *ray_face_pairs(V, F, camera, f, P))


def intersections(V, F, faces, O, D):
    """Every hit of the rays (``O``, ``D``) with the triangles ``F[faces]`` (Moller-Trumbore
    in float64, edges included, both facings, ahead of the origin).

    Parameters
    ----------
    V : (n, 3) float array
    F : (m, 3) int array
    faces : (c,) int array
        Candidate faces (indices into ``F``).
    O, D : (k, 3) float arrays
        Ray origins and unit directions.

    Returns
    -------
    ray : (h,) int array
        Ray of each hit, ascending.
    face : (h,) int array
        Face hit (index into ``F``).
    t : (h,) float array
        Distance along the ray.
    """
    faces = np.asarray(faces, dtype=np.int64)
    k, c = len(O), len(faces)
    return pair_intersections(V, F, faces, O, D, np.repeat(np.arange(k), c),
                              np.tile(np.arange(c), k))


def first_hits(V, F, camera: Camera, P, boxes=None) -> tuple[np.ndarray, np.ndarray]:
    """Nearest hit of the ray through each screen point.

    Returns
    -------
    t : (k,) float array
        Distance along the unit ray to the nearest hit (inf on a miss).
    face : (k,) int array
        Index into ``F`` of the face hit (-1 on a miss).
    """
    P = np.asarray(P, dtype=np.float64).reshape(-1, 2)
    t_out, face_out = np.full(len(P), np.inf), np.full(len(P), -1)
    if len(P) == 0:
        return t_out, face_out
    f = candidate_faces(V, F, camera, P, boxes=boxes)
    if len(f) == 0:
        return t_out, face_out
    O, D = camera.rays(P)
    ray, face, t = _cast(V, F, camera, f, P, O, D)
    o = np.lexsort((face, t, ray))                   # per ray: nearest, then lowest face
    ray, face, t = ray[o], face[o], t[o]
    first = np.ones(len(ray), bool)
    first[1:] = ray[1:] != ray[:-1]
    t_out[ray[first]] = t[first]
    face_out[ray[first]] = face[first]
    return t_out, face_out


def first_hit_point(V, F, camera: Camera, Q, boxes=None):
    """The first stroke point (in drawing order) whose ray hits the model, and where.

    Returns
    -------
    i : int
        Index into ``Q`` of that point, or -1 when no ray hits.
    X : (3,) float array or None
        The hit point, refined in float64 on the hit triangle's plane.
    """
    Q = np.asarray(Q, dtype=np.float64)
    for part in (slice(0, 1), slice(0, len(Q))):          # usually the first point hits
        t, face = first_hits(V, F, camera, Q[part], boxes)
        hit = np.flatnonzero(face >= 0)
        if len(hit):
            i = int(hit[0])
            O, D = camera.rays(Q[i:i + 1])
            t, _ = _plane_hits(V, F, face[i:i + 1], O, D, t[i:i + 1])
            return i, O[0] + t[0] * D[0]
    return -1, None


def drawn_over_point(V, F, camera: Camera, Q, boxes=None):
    """Where the sketch plane passes (paper 4.1, beyond it where a stroke crosses a depth
    jump): the stroke splits into runs of hits without a jump in depth (steeper than
    ``tolerances.DEPTH_JUMP_SLOPE`` pixels of depth a pixel, at a spacing of
    ``tolerances.DEPTH_JUMP_STEP_PX``) or a miss. Where the longest run (in pixels) is not
    the first, its first hit; else the paper's first hit (:func:`first_hit_point`, the same
    point bitwise).

    The stroke is sampled adaptively: its end after its first hit (one ray more than the
    paper's; its middle too where the end is off the model); where that lies deeper or
    nearer than the smallest jump, the middle of every interval whose ends differ in hitting
    or change depth faster than ``tolerances.DEPTH_JUMP_SEARCH_SLOPE``, down to the spacing.

    Returns
    -------
    X : (3,) float array or None
        None where no ray hits.
    """
    Q = np.asarray(Q, dtype=np.float64)
    if len(Q) < 2:
        return first_hit_point(V, F, camera, Q, boxes)[1]
    step = float(tol.DEPTH_JUMP_STEP_PX)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))])
    K = float(camera.K[1, 1])

    def cast(a):
        # one point a cast: the faces a cast looks at are those near all its rays, so rays
        # far apart on the screen cost less apart (docs/SPEED.md)
        S = np.column_stack([np.interp(a, s, Q[:, 0]), np.interp(a, s, Q[:, 1])])
        got = [first_hits(V, F, camera, S[j:j + 1], boxes) for j in range(len(S))]
        t = np.concatenate([g[0] for g in got])
        face = np.concatenate([g[1] for g in got])
        _, D = camera.rays(S)
        return np.where(face >= 0, t * (D @ camera.forward), np.inf), t, face

    # the paper's first hit, then the middle and the end of the stroke
    i, X = first_hit_point(V, F, camera, Q, boxes)
    if i < 0:
        return None
    if s[-1] - s[i] <= step:
        return X
    a = np.array([s[i], s[-1]])
    depth, t, face = cast(a)
    if face[1] < 0:                       # the end is off the model: the middle tells
        a = np.array([s[i], 0.5 * (s[i] + s[-1]), s[-1]])
        d2, t2, f2 = cast(a[1:2])
        depth, t, face = (np.insert(depth, 1, d2), np.insert(t, 1, t2), np.insert(face, 1, f2))
    far = np.abs(depth[1:] - depth[0]) > tol.DEPTH_JUMP_SLOPE * step * depth[0] / K
    if not np.any(far & (face[1:] >= 0)):
        return X                          # no jump as deep as the smallest one: the paper's
    for _ in range(64):                            # each round halves the intervals it splits
        hit = face >= 0
        da = np.diff(a)
        with np.errstate(invalid="ignore"):
            fast = np.abs(np.diff(depth)) > tol.DEPTH_JUMP_SEARCH_SLOPE * da * \
                np.minimum(depth[1:], depth[:-1]) / K
        split = (da > step) & ((hit[1:] != hit[:-1]) | (hit[1:] & hit[:-1] & fast))
        if not split.any():
            break
        mid = 0.5 * (a[:-1] + a[1:])[split]
        d2, t2, f2 = cast(mid)
        order = np.argsort(np.concatenate([a, mid]), kind="stable")
        a = np.concatenate([a, mid])[order]
        depth = np.concatenate([depth, d2])[order]
        t = np.concatenate([t, t2])[order]
        face = np.concatenate([face, f2])[order]
    hit = face >= 0
    da = np.diff(a)
    with np.errstate(invalid="ignore"):
        jump = np.abs(np.diff(depth)) > tol.DEPTH_JUMP_SLOPE * np.maximum(da, step) * \
            np.minimum(depth[1:], depth[:-1]) / K
    joined = hit[1:] & hit[:-1] & ~jump           # the interval lies on one part
    start = hit & ~np.concatenate([[False], joined])
    run = np.cumsum(start) - 1
    length = np.bincount(run[1:][joined], weights=da[joined], minlength=int(run.max()) + 1)
    best = int(np.argmax(length))
    if best == 0 or length[best] <= length[0]:
        return X
    k = int(np.flatnonzero(start)[best])
    O1, D1 = camera.rays(np.column_stack([np.interp(a[k:k + 1], s, Q[:, 0]),
                                          np.interp(a[k:k + 1], s, Q[:, 1])]))
    tk, _ = _plane_hits(V, F, face[k:k + 1], O1, D1, t[k:k + 1])
    return O1[0] + tk[0] * D1[0]


def all_hits(V, F, camera: Camera, P, boxes=None):
    """Every hit of the ray through each screen point, sorted by distance, duplicates (a ray
    through a shared edge) merged.

    Returns
    -------
    hits : list of (t (h,) float array, face (h,) int array, front (h,) bool array)
        One entry per screen point; ``front`` is True where the ray enters the surface
        (faces oriented outwards).
    """
    P = np.asarray(P, dtype=np.float64).reshape(-1, 2)
    f = candidate_faces(V, F, camera, P, boxes=boxes)
    out = []
    if len(f) == 0:
        return [(np.zeros(0), np.zeros(0, int), np.zeros(0, bool)) for _ in range(len(P))]
    O, D = camera.rays(P)
    rid, pid, T = _cast(V, F, camera, f, P, O, D)
    split = np.searchsorted(rid, np.arange(len(P) + 1))
    T, den = _plane_hits(V, F, pid, O[rid], D[rid], T)
    front = den < 0
    merge = tol.HIT_MERGE_RTOL * (bbox_diagonal(V) if boxes is None else boxes.diagonal())
    for r in range(len(P)):                               # per stroke node, not per vertex
        sl = slice(split[r], split[r + 1])
        t, fr, fc = T[sl], front[sl], pid[sl]
        o = np.argsort(t, kind="stable")
        t, fr, fc = t[o], fr[o], fc[o]
        keep = np.ones(len(t), bool)
        keep[1:] = (np.diff(t) > merge) | (fr[1:] != fr[:-1])
        out.append((t[keep], fc[keep], fr[keep]))
    return out


def _plane_hits(V, F, faces, O, D, t32):
    """Float64 distances along rays (O, D) to the planes of ``faces`` (``t32``, the
    ray-triangle test's, is kept where a ray runs parallel to its face), and the dot products
    of the face normals with the ray directions (negative: the ray enters through a front
    face)."""
    Fc = np.take(F, faces, axis=0)
    a = np.take(V, Fc[:, 0], axis=0)
    Fn = np.cross(np.take(V, Fc[:, 1], axis=0) - a, np.take(V, Fc[:, 2], axis=0) - a)
    den = np.einsum("ij,ij->i", Fn, D)
    num = np.einsum("ij,ij->i", Fn, a - O)
    ok = den != 0
    return np.where(ok, num / np.where(ok, den, 1.0), t32), den
