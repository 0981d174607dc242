"""Twist about the curve (paper 5.2) and local scale (paper 5.3).

The axis lies inside the model: for each node of the filtered stroke the ray's nearest
front-face hit and the next back-face hit are found, and the joint is their midpoint. A
region vertex with parameter s turns by theta(s) = F(s) theta_max about the axis tangent
t(s) (blended linearly between segment midpoints, eq. 7) through its axis point vr:

    v' = T(vr) R(t(s), theta) T(-vr) v

Scale multiplies the offset v - vr by F(s). The rigid part moves with its virtual vertex.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import StrokeError
from .parallel import for_chunks
from .polyline import arc_length_parameters, point_at
from .region_of_interest import Region
from .skinning import closest_point_parameters, virtual_vertex_parameters
from .smoothing import SmoothingData, region_smoothing, smoothing_solve


def axis_joints(hits, name="reference"):
    """Joint points of the twist axis from each node's ray hits.

    Parameters
    ----------
    hits : list of (t, face, front)
        Per node, from ``raycast.all_hits`` (sorted, duplicates merged).

    Returns
    -------
    depth : (k,) float array
        Ray distance of each joint: midway between the first front hit and the next back hit.
    """
    out = np.empty(len(hits))
    for i, (t, _, front) in enumerate(hits):         # one entry per stroke node
        f = np.flatnonzero(front)
        if len(t) == 0:
            raise StrokeError(f"{name}: node {i} of the twist axis misses the model; draw the "
                              f"axis over the model")
        first = f[0] if len(f) else 0
        back = np.flatnonzero(~front[first + 1:])
        if not front[first] or len(back) == 0:
            raise StrokeError(f"{name}: node {i} of the twist axis has only one hit (no back "
                              f"face behind it); draw the axis over a closed part of the model")
        out[i] = 0.5 * (t[first] + t[first + 1 + back[0]])
    return out


def blended_tangent(A, s, t=None):
    """(n, 3) unit tangents of polyline ``A`` at ``s``, blended linearly between segment
    midpoints (eq. 7)."""
    if t is None:
        t = arc_length_parameters(A)
    D = np.diff(A, axis=0)
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    mid = 0.5 * (t[:-1] + t[1:])
    T = np.column_stack([np.interp(s, mid, D[:, k]) for k in range(3)])
    return T / np.linalg.norm(T, axis=1, keepdims=True)


@dataclass
class AxisData:
    """What ``axis_precomputation`` keeps for ``twist_solve`` / ``scale_solve``.

    Attributes
    ----------
    V : (n, 3) float array
        Rest positions (not copied; never written).
    A : (k, 3) float array
        The axis.
    region : Region
    idx : (r,) int array
        Region vertices; ``s`` (r,) their parameters, ``vr`` (r, 3) their axis points.
    Vr, D : (r, 3) float arrays
        Their rest positions and offsets v - vr.
    radial, normal : (r, 3) float arrays
        The parts of the twist displacement that do not change with the angle (Rodrigues):
        d - k (k.d) and k x d for the blended tangent k, so a drag update pays only for a
        sine and a cosine per vertex.
    rigid : (g,) int array
    s_rigid : (g,) float array
        Parameter of each rigid part's virtual vertex; ``parts`` their vertices.
    smoothing : SmoothingData or None
        Smoothing system of the twist angle over the region (paper 5.4), or None; ``ring``
        and ``free`` as in ``bend.BendData``.
    """

    V: np.ndarray
    A: np.ndarray
    region: Region
    idx: np.ndarray
    s: np.ndarray
    vr: np.ndarray
    Vr: np.ndarray
    D: np.ndarray
    radial: np.ndarray
    normal: np.ndarray
    rigid: np.ndarray
    s_rigid: np.ndarray
    smoothing: SmoothingData | None = None
    ring: object = None
    free: np.ndarray | None = None
    parts: list = None


def axis_precomputation(V, A, region: Region, adjacency=None, smooth=False) -> AxisData:
    """Skin the region to the axis ``A`` (k, 3); with ``smooth`` (which needs the mesh's
    ``adjacency``) also build the smoothing system of the twist angle (paper 5.4)."""
    V = np.asarray(V, dtype=np.float64)
    t = arc_length_parameters(A)
    idx = region.region
    Vr = V[idx]
    s = closest_point_parameters(Vr, A)
    vr = point_at(A, s, t)
    K = blended_tangent(A, s, t)
    D = Vr - vr
    kd = (K * D).sum(axis=1)
    s_rigid = virtual_vertex_parameters(region, A)
    smoothing = ring = free = None
    if smooth:
        smoothing, ring, free = region_smoothing(V, adjacency, region, idx, s >= 1.0)
    return AxisData(V, A, region, idx, s, vr, Vr, D, D - K * kd[:, None], np.cross(K, D),
                    region.rigid, s_rigid, smoothing, ring, free, region.rigid_parts)


def rotate_about(X, P, K, theta):
    """Rotate points X (n, 3) by theta (n,) about unit axes K (n, 3) through P (n, 3)
    (Rodrigues; P, K and theta broadcast, so one axis may serve all points); returns the
    displacement, exactly zero where theta is 0."""
    D = X - P
    c1 = np.cos(theta) - 1.0
    sn = np.sin(theta)
    kd = (K * D).sum(axis=1)
    # R d - d = (cos - 1) (d - k (k.d)) + sin (k x d)
    return c1[:, None] * (D - K * kd[:, None]) + sn[:, None] * np.cross(K, D)


def twist_solve(data: AxisData, theta_max: float, speed=None) -> np.ndarray:
    """Positions (n, 3) after a twist by ``theta_max`` radians at s = 1; ``speed`` is F (a
    callable), identity when None."""
    U = data.V.copy()
    F = speed if speed is not None else (lambda q: np.asarray(q, float))
    th_all = None
    sm = data.smoothing
    if sm is not None:
        th_g = np.asarray(F(data.s_rigid), float).reshape(-1) * theta_max
        th_all = np.asarray(F(data.s), float) * theta_max
        th_all[data.free] = smoothing_solve(sm, th_all[data.free], data.ring(th_g, th_all))

    def part(sl):                             # region rows sl, elementwise
        th = (np.asarray(F(data.s[sl]), float) * theta_max if th_all is None
              else th_all[sl].copy())
        c1 = np.cos(th)
        c1 -= 1.0
        sn = np.sin(th, out=th)
        X = data.radial[sl] * c1[:, None]
        X += data.normal[sl] * sn[:, None]
        X += data.Vr[sl]
        U[data.idx[sl]] = X

    def rigid_parts():                        # a few parts, each one rotation
        th = np.asarray(F(data.s_rigid), float).reshape(-1) * theta_max
        P, K = point_at(data.A, data.s_rigid), blended_tangent(data.A, data.s_rigid)
        for g, idx in enumerate(data.parts):
            X = data.V[idx]
            U[idx] = X + rotate_about(X, P[g], K[g], np.full(len(idx), th[g]))
    for_chunks(part, len(data.idx), also=[rigid_parts] if len(data.rigid) else [])
    return U


def scale_solve(data: AxisData, profile=None) -> np.ndarray:
    """Positions (n, 3) with each region offset v - vr scaled by F(s) (``profile``, constant
    1 when None); the rigid part is scaled by F at its virtual vertex about its axis point."""
    U = data.V.copy()
    if profile is None:
        return U
    if len(data.idx):
        f = np.asarray(profile(data.s), float) - 1.0
        U[data.idx] = data.Vr + f[:, None] * data.D
    if len(data.rigid):
        f = np.asarray(profile(data.s_rigid), float).reshape(-1) - 1.0
        P = point_at(data.A, data.s_rigid)
        for g, idx in enumerate(data.parts):
            U[idx] = data.V[idx] + f[g] * (data.V[idx] - P[g])
    return U
