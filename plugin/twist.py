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
from .skinning import SkinnedRegion, skin_region
from .smoothing import smoothing_solve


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
class AxisData(SkinnedRegion):
    """What ``axis_precomputation`` keeps for ``twist_solve`` / ``scale_solve``: the region
    skinned to the axis (``skinning.SkinnedRegion``: ``curve`` is the axis, ``anchors`` the
    axis points; the smoothing system, when there is one, smooths the twist angle) and the
    parts of the twist displacement that do not change with the angle.

    Attributes
    ----------
    D : (r, 3) float array
        Offsets v - R(s).
    radial, normal : (r, 3) float arrays
        d - k (k.d) and k x d for the blended tangent k (Rodrigues), so a drag update pays
        only for a sine and a cosine per vertex.
    """

    D: np.ndarray
    radial: np.ndarray
    normal: np.ndarray


def axis_precomputation(V, A, region: Region, adjacency=None, smooth=False,
                        diagonal=None) -> AxisData:
    """Skin the region to the axis ``A`` (k, 3); with ``smooth`` (which needs the mesh's
    ``adjacency``) also build the smoothing system of the twist angle (paper 5.4)
    (``diagonal``: the mesh's bounding-box diagonal where the caller has it)."""
    skin = skin_region(V, A, region, adjacency, smooth, diagonal=diagonal)
    K = blended_tangent(skin.curve, skin.s, arc_length_parameters(skin.curve))
    D = skin.rest - skin.anchors
    kd = (K * D).sum(axis=1)
    return AxisData(**skin.shared(), D=D, radial=D - K * kd[:, None], normal=np.cross(K, D))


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


def twist_solve(data: AxisData, theta_max: float, speed=None, drag=False) -> np.ndarray:
    """Positions (n, 3) after a twist by ``theta_max`` radians at s = 1; ``speed`` is F (a
    callable), identity when None. With ``drag`` and the region's ``smoothing.drag_basis``
    built, the angle is smoothed through the basis (a live drag's preview, within a fraction
    of a pixel of the exact twist) instead of solved; a drag's cosines and sines are float32
    then, and without smoothing (within 1e-7 of the exact rotation)."""
    U = data.V.copy()
    F = speed if speed is not None else (lambda q: np.asarray(q, float))
    th_all = None
    sm = data.smoothing
    if sm is not None:
        th_g = np.asarray(F(data.s_rigid), float).reshape(-1) * theta_max
        th_all = np.asarray(F(data.s), float) * theta_max
        basis = data.basis if drag else None
        if basis is not None:
            nodes = np.asarray(F(basis.nodes), float).reshape(-1) * theta_max
            th_all = basis.smoothed(th_all, np.concatenate([nodes, th_g]))
        else:
            assert data.ring is not None              # built with the smoothing system
            th_all[data.free] = smoothing_solve(sm, th_all[data.free],
                                                data.ring(th_g, th_all))

    trig32 = drag and (sm is None or data.basis is not None)   # a preview, as a bend's

    def part(sl):                             # region rows sl, elementwise
        th = (np.asarray(F(data.s[sl]), float) * theta_max if th_all is None
              else th_all[sl].copy())
        if trig32:
            t32 = th.astype(np.float32)
            c1 = np.cos(t32).astype(np.float64)
            sn = np.sin(t32, out=t32).astype(np.float64)
        else:
            c1 = np.cos(th)
            sn = np.sin(th, out=th)
        c1 -= 1.0
        X = data.radial[sl] * c1[:, None]
        X += data.normal[sl] * sn[:, None]
        X += data.rest[sl]
        U[data.idx[sl]] = X

    def rigid_parts():                        # a few parts, each one rotation
        th = np.asarray(F(data.s_rigid), float).reshape(-1) * theta_max
        P, K = point_at(data.curve, data.s_rigid), blended_tangent(data.curve, data.s_rigid)
        for g, idx in enumerate(data.parts):
            X = data.V[idx]
            U[idx] = X + rotate_about(X, P[g], K[g], np.full(len(idx), th[g]))
    for_chunks(part, len(data.idx), also=[rigid_parts] if len(data.rigid) else [])
    return data.settle(U)


def scale_solve(data: AxisData, profile=None) -> np.ndarray:
    """Positions (n, 3) with each region offset v - vr scaled by F(s) (``profile``, constant
    1 when None); the rigid part is scaled by F at its virtual vertex about its axis point.
    With the region's smoothing system (paper 5.4), F - 1 is smoothed over the region as a
    twist's angle is (the static ring at 0, each rigid part at its own F - 1), so a profile
    that starts away from 1 or changes fast along s does not leave a ridge where s does."""
    U = data.V.copy()
    if profile is None:
        return U
    f_rigid = np.asarray(profile(data.s_rigid), float).reshape(-1) - 1.0
    if len(data.idx):
        f = np.asarray(profile(data.s), float) - 1.0
        if data.smoothing is not None:
            assert data.ring is not None and data.free is not None
            f[data.free] = smoothing_solve(data.smoothing, f[data.free],
                                           data.ring(f_rigid, f))
        U[data.idx] = data.rest + f[:, None] * data.D
    if len(data.rigid):
        P = point_at(data.curve, data.s_rigid)
        for g, idx in enumerate(data.parts):
            U[idx] = data.V[idx] + f_rigid[g] * (data.V[idx] - P[g])
    return data.settle(U, similarity=True)
