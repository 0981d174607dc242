"""From screen strokes to deformed meshes: the steps of the paper wired together.

``sketch_bend_precomputation`` is everything that depends on the reference stroke alone
(filtering, ray cast, sketch plane, region of interest, skinning: once per stroke);
``sketch_bend_solve`` is everything that depends on the target (cheap: a live drag pays only
for this). ``run_operations`` replays a session's operations, each on the result of the one
before; the filters, the command line, the live session and the harness all call it.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import raycast
from . import tolerances as tol
from .bend import (
    BendData,
    SketchPlane,
    bend_parameters,
    bend_points,
    bend_precomputation,
    bend_solve,
    curvature_limited,
    drag_solve,
    rotation_field,
    segment_directions,
    turning_angles,
)
from .camera import Camera
from .cuts import CutPlane
from .errors import SketchDeformError, StrokeError
from .morph import morph_frame
from .operations import Bend, Operation, Scale, Twist, View, field_key
from .parallel import pinned_blas
from .polyline import arc_length_parameters, length, smoothed_curve
from .reference_curve import reference_curve, target_curve
from .refinement import InputOrigin, on_input_vertices, refined_mesh, then
from .region_of_interest import REGION, RIGID, Region, region_of_interest
from .relaxation import JointRelaxation, Turns, relaxation_precomputation, relaxed
from .smoothing import drag_basis
from .spatial import MeshBoxes, boxes_of
from .spline import control_spline
from .stroke import filtered_stroke
from .topology import AdjacencyCache, vertex_adjacency, weld
from .twist import AxisData, axis_joints, axis_precomputation, scale_solve, twist_solve


class _SkinnedStroke:
    """What a bend's and an axis's stroke objects share: their kernels' record ``data``
    (a ``skinning.SkinnedRegion``) read as the region's parameters and smoothing state."""

    data: Any

    @property
    def s(self) -> np.ndarray:
        """(r,) parameters of the region vertices (``region.region``, in the same order)."""
        return self.data.s

    @property
    def smoothed(self) -> bool:
        """Whether the stroke has the smoothing system of paper 5.4 (``smooth``)."""
        return self.data.smoothing is not None

    @property
    def drag_ready(self) -> bool:
        """Whether a drag previews through the smoothing basis (built by ``prepare_drag``)
        rather than solving exactly."""
        return self.data.basis is not None


@dataclass(eq=False)
class BendStroke(_SkinnedStroke):
    """A bend's reference stroke, built once (paper 4: curve, region, skinning, smoothing
    system) and asked for everything that depends on a target (paper 5): the exact update,
    the live drag's preview, the morph's in-betweens, the refined bend. Every face (the numpy
    API, the filters, the frames, the live window, the harness) calls these methods; none
    reaches into ``data``, the kernels' record.

    Targets are screen strokes (k, 2) and turning offsets [s, F(s)] control points, as the
    session's records hold them; ``name`` is the field's name in messages
    (``operations[0].target``).

    Attributes
    ----------
    camera : Camera
    Q : (k, 2) float array
        The filtered reference stroke.
    C : (k, 3) float array
        The reference curve.
    plane : SketchPlane
    region : Region
        Static, deformable and rigid parts (paper 4.2).
    data : BendData
        The kernels' per-stroke record (``bend.bend_precomputation``).
    """

    camera: Camera
    Q: np.ndarray            # filtered reference stroke (k, 2)
    C: np.ndarray            # reference curve (k, 3)
    plane: SketchPlane
    region: Region
    data: BendData
    F: np.ndarray | None = None          # the faces, for the joint relaxation
    boxes: MeshBoxes | None = None       # the chunks' boxes at the input, where kept
    _relaxation: JointRelaxation | None = field(default=None, init=False, repr=False)
    _relaxation_lock: Any = field(default_factory=threading.Lock, init=False, repr=False)

    def relax(self, U, turns: Turns | None = None) -> np.ndarray:
        """``U`` with the folds the bend adds at its joints relaxed (``relaxation.relaxed``;
        ``turns``: :meth:`turns` of its target): the exact update and the morph's frames go
        through it where the stroke smooths (paper 5.4; ``tolerances.RELAX_RINGS`` empty
        turns it off); ``U`` itself where nothing folds."""
        if not self._relaxes():
            return U
        with self._relaxation_lock:
            if self._relaxation is None:
                inputs = self.relaxation_inputs()
                assert inputs is not None
                self._relaxation = relaxation_precomputation(*inputs)
        return relaxed(self._relaxation, U, turns)

    def turns(self, T, scale=1.0) -> Turns:
        """How far the bend into the target curve ``T`` turns each vertex, its joint's ramp
        left out (``relaxation.Turns``, where the polish starts; ``scale``: a fraction of
        it, a morph's frame). Small: the rotation field's curves and references to the
        stroke's arrays."""
        theta = rotation_field(self.data, T, ramp=False)
        r = self.region
        parts = np.asarray(theta(self.data.s_rigid), dtype=np.float64).reshape(-1)
        return Turns(self.data.plane.n, theta, r.labels, self.s, np.asarray(r.parts), parts,
                     float(scale))

    def _relaxes(self) -> bool:
        """Whether :meth:`relax` builds a joint relaxation for this stroke."""
        return self.smoothed and self.F is not None and bool(tol.RELAX_RINGS)

    def relaxation_inputs(self) -> tuple | None:
        """(V, F, movable, boxes, held, attached): what the joint relaxation of this stroke
        is built from (``relaxation.relaxation_precomputation``): the rest positions, the
        faces, the region's vertices less its attached pieces, the chunk boxes, where the
        region has no rigid part beyond its end its tip (``tolerances.RELAX_TIP``), which
        the polish keeps, and the attached pieces with their ties to the skin, which follow
        the polish; None where :meth:`relax` leaves a result as it is."""
        if not self._relaxes():
            return None
        movable = self.region.labels == REGION
        if self.region.attached is not None:
            movable[self.region.attached] = False
        held = np.zeros(0, dtype=np.int64)
        if self.region.virtual_vertex is None and len(self.s):
            s = self.s
            held = self.region.region[s >= (1.0 - tol.RELAX_TIP) * s.max()]
        r = self.region
        attached = ((r.attached, r.attached_starts, r.bindings)
                    if r.attached is not None and len(r.attached) else ())
        return self.data.V, self.F, movable, self.boxes, held, attached

    def vertex_parameters(self) -> np.ndarray:
        """(n,) every vertex's s, the paper's Fig. 3 ramp: 0 on the static part, the curve
        parameter on the region, 1 on the rigid parts."""
        out = np.zeros(len(self.region.labels))
        out[self.region.labels == RIGID] = 1.0
        out[self.region.region] = self.s
        return out

    def prepare_drag(self) -> BendStroke:
        """Build the smoothing basis a live drag previews through (``smoothing.drag_basis``:
        once per stroke, kept; nothing without smoothing). Safe from a background thread."""
        drag_basis(self.data, self.data.joint)
        return self

    def target_curve(self, target, turning_offset=None, name="target") -> np.ndarray:
        """The target curve (j, 3) of a target stroke (:func:`bend_target`)."""
        return bend_target(self, target, name, turning_offset)

    def solve(self, target, turning_offset=None, name="target") -> np.ndarray:
        """The exact update (paper 5.1): positions (n, 3) for a target stroke, what a replay
        gives."""
        T = self.target_curve(target, turning_offset, name)
        return self.relax(bend_solve(self.data, T), self.turns(T))

    def drag(self, target, turning_offset=None, name="target") -> np.ndarray:
        """A live drag's preview: through the smoothing basis once :meth:`prepare_drag` has
        built it (within a fraction of a pixel of :meth:`solve`, about 3x cheaper), else
        :meth:`solve` without the joint relaxation (:meth:`relax`)."""
        return drag_solve(self.data, self.target_curve(target, turning_offset, name))

    def morph(self, target, fractions, turning_offset=None, name="target") -> list:
        """The in-between frames (paper 6.1) at each fraction in [0, 1] of the bend
        :meth:`solve` gives: one (n, 3) array each, 0 the mesh, 1 the bend."""
        return list(self.in_betweens(target, fractions, turning_offset, name))

    def in_betweens(self, target, fractions, turning_offset=None, name="target"):
        """:meth:`morph`'s frames one at a time (a caller that does not keep them holds one)."""
        T = self.target_curve(target, turning_offset, name)
        for a in fractions:
            yield self.relax(morph_frame(self.data, T, float(a)), self.turns(T, float(a)))

    def refined(self, F, target, turning_offset=None, name="target"):
        """The bend with adaptive refinement (paper 5.5, :func:`refined_bend`): a
        ``refinement.Refinement`` (its ``U`` and ``F``)."""
        return refined_bend(self, F, self.target_curve(target, turning_offset, name))[1]


#: The name earlier releases gave :class:`BendStroke`.
SketchBend = BendStroke


@dataclass(eq=False)
class AxisStroke(_SkinnedStroke):
    """A twist's or a scale's reference stroke, built once (paper 5.2: the axis inside the
    model, its region, skinning, and with ``smooth`` the smoothing system), and asked for the
    twist or scale of any amount. Splines are [s, F(s)] control points, as the records hold
    them.

    Attributes
    ----------
    camera : Camera
    axis : (k, 3) float array
        The axis curve.
    data : AxisData
        The kernels' per-stroke record (``twist.axis_precomputation``).
    """

    camera: Camera
    axis: np.ndarray
    data: AxisData

    @property
    def region(self) -> Region:
        return self.data.region

    @property
    def idx(self) -> np.ndarray:
        """(r,) the region's vertices, in the order of :attr:`s`."""
        return self.data.idx

    def prepare_drag(self) -> AxisStroke:
        """Build the smoothing basis a twist's drag previews through (kept; nothing without
        smoothing). Safe from a background thread."""
        drag_basis(self.data)
        return self

    def twist(self, theta: float, speed=None, drag=False, name="speed") -> np.ndarray:
        """Positions (n, 3) after a twist by ``theta`` radians at s = 1, ``speed`` the F(s)
        control points (identity when None); ``drag``: through the basis once built."""
        return twist_solve(self.data, theta, control_spline(speed, name=name), drag=drag)

    def scale(self, profile=None, name="profile") -> np.ndarray:
        """Positions (n, 3) with the region's offsets from the axis scaled by the profile
        F(s) (control points; unchanged when None)."""
        return scale_solve(self.data, control_spline(profile, name=name))


def sketch_plane(camera: Camera, point) -> SketchPlane:
    """The sketch plane through ``point``, parallel to the image plane of ``camera``."""
    return SketchPlane(np.asarray(point, float), camera.right, camera.down, camera.forward)


def lift_reference(V, F, camera: Camera, reference, name="reference", boxes=None):
    """Filter a reference stroke and lift it onto its sketch plane (paper 4.1).

    Returns
    -------
    Q : (k, 2) float array
        Filtered stroke.
    C : (k, 3) float array
        Reference curve.
    plane : SketchPlane
    """
    Q = filtered_stroke(reference, name=name)
    hit = raycast.drawn_over_point(V, F, camera, Q, boxes)
    if hit is None:
        raise StrokeError(f"{name}: no point of the stroke hits the model; draw the stroke "
                          f"over the mesh as the camera sees it")
    return Q, reference_curve(Q, camera, hit), sketch_plane(camera, hit)


def stroke_body(V, F, camera: Camera, Q, adjacency, boxes=None):
    """The vertices of the component(s) a stroke is drawn over: (n,) bool, or None on a mesh
    of one component. Of the components the stroke's rays hit first, the one hit most, and
    any other hit at least ``tolerances.BODY_HIT_SHARE`` as often (an artist's head is skin,
    eyes, lips and teeth: the cuts are the skin's). None too where no ray hits."""
    comp = adjacency.components()
    if len(comp) == 0 or comp.max() == 0:
        return None
    _, face = raycast.first_hits(V, F, camera, Q, boxes)
    face = face[face >= 0]
    if len(face) == 0:
        return None
    hits = np.bincount(comp[np.asarray(F)[face, 0]], minlength=int(comp.max()) + 1)
    chosen = np.flatnonzero(hits >= max(1.0, tol.BODY_HIT_SHARE * hits.max()))
    return np.isin(comp, chosen)


def pixel_size(camera: Camera, point) -> float:
    """The world length of one pixel of ``camera`` at the depth of ``point``."""
    depth = float((np.asarray(point, float) - camera.eye) @ camera.forward)
    return max(depth, 0.0) / float(camera.K[1, 1])


def band_width(camera: Camera, point) -> float:
    """Half-width (world units) of a fuzzy cut's band: ``tolerances.CUT_BAND_PX`` pixels of
    ``camera`` at the depth of ``point``."""
    return tol.CUT_BAND_PX * pixel_size(camera, point)


def cut_planes(camera: Camera, lines, name="partition") -> list:
    """The user's cut lines (paper 4.2.1) as cutting planes: each two-point screen line gives
    the plane through the eye and the line (so the cut lies under the line as drawn); of the
    loops where it meets the mesh, the one nearest the viewpoint among those the line crosses
    (within ``CUT_BAND_PX``) is cut."""
    out = []
    for j, L in enumerate(lines or []):
        L = np.asarray(L, dtype=np.float64)
        _, D = camera.rays(L)
        n = np.cross(D[0], D[-1])
        if np.linalg.norm(n) == 0:
            raise StrokeError(f"{name}[{j}]: the cut line has no length; drag across the part "
                              f"to cut off")
        n = n / np.linalg.norm(n)

        def choose(loops, L=L, j=j):
            if loops.count == 0:
                raise StrokeError(f"{name}[{j}]: the cut line crosses no part of the model; "
                                  f"draw it across the part to cut off")
            uv, depth = camera.project(loops.points)
            a, b = L[0], L[-1]
            t = np.clip(((uv - a) @ (b - a)) / float((b - a) @ (b - a)), 0.0, 1.0)
            near = np.linalg.norm(uv - (a + t[:, None] * (b - a)), axis=1) <= tol.CUT_BAND_PX
            near &= depth > 0
            if not near.any():
                raise StrokeError(f"{name}[{j}]: the cut line crosses no part of the model; "
                                  f"draw it across the part to cut off")
            k = np.flatnonzero(near)[np.argmin(depth[near])]
            return int(loops.point_loop[k])
        out.append(CutPlane(camera.eye.copy(), n, choose))
    return out


@pinned_blas
def sketch_bend_precomputation(V, F, camera: Camera, reference, name="reference",
                               adjacency=None, smooth=True, partition=None) -> BendStroke:
    """Per-stroke work of a bend: paper 4.1 (curve), 4.2 (region, with fuzzy cuts and the
    user's cut lines ``partition``, 4.2.1), 4.3 (skinning) and, when ``smooth`` (the default,
    as in sessions), the smoothing system of 5.4. ``adjacency``
    (``topology.vertex_adjacency(F, len(V))``) may be kept per mesh, and with it the
    spatial grouping of the faces that the ray cast and the planes then use (a call that
    builds the adjacency itself walks the whole mesh instead: the grouping pays off from the
    second stroke on a mesh)."""
    boxes = _boxes(V, F, adjacency)
    if adjacency is None:
        adjacency = vertex_adjacency(F, len(V))
    Q, C, plane = lift_reference(V, F, camera, reference, name, boxes)
    if smooth:
        C = smoothed_curve(C, curve_sigma(camera, plane.origin))
    region = region_of_interest(V, F, C, adjacency, band_width(camera, C[0]),
                                cut_planes(camera, partition, _sibling(name, "partition")),
                                boxes,
                                stroke_body(V, F, camera, Q, adjacency, boxes), camera)
    joint = 0.0                  # the joint at the start cut, in s (a length in pixels)
    if smooth and tol.JOINT_PX > 0:
        joint = tol.JOINT_PX * pixel_size(camera, plane.origin) / max(length(C), 1e-300)
    return BendStroke(camera, Q, C, plane, region,
                      bend_precomputation(V, C, plane, region, adjacency, smooth, joint,
                                          _diagonal(boxes)),
                      np.asarray(F), boxes)


def _boxes(V, F, adjacency):
    """The faces' boxes at this pose where the caller keeps the mesh's adjacency (the
    grouping is kept with it), else None."""
    return boxes_of(V, F, adjacency) if adjacency is not None else None


def _diagonal(boxes) -> float | None:
    """The pose's bounding-box diagonal from its chunk boxes where there are some (the same
    number as ``topology.bbox_diagonal``, without a pass over the vertices), else None."""
    return boxes.diagonal() if boxes is not None and len(boxes.lo) else None


def curve_sigma(camera: Camera, point) -> float:
    """The curves' smoothing length (world units): ``tolerances.CURVE_SMOOTHING_PX`` pixels of
    ``camera`` at the depth of ``point``."""
    return tol.CURVE_SMOOTHING_PX * pixel_size(camera, point)


def _raw_target(pre: BendStroke, target, name) -> np.ndarray:
    Qt = filtered_stroke(target, name=name)
    return target_curve(Qt, pre.camera, pre.plane.origin, pre.C[0])


def _smoothed_target(pre: BendStroke, T) -> np.ndarray:
    """With smoothing on, the target low-passed like the reference (``curve_sigma``)."""
    if pre.data.smoothing is None:
        return T
    return curvature_limited(smoothed_curve(T, curve_sigma(pre.camera, pre.plane.origin)),
                             pre.data)


def target_of(pre: BendStroke, target, name="target") -> np.ndarray:
    """The target curve (j, 3): filtered like the reference, on its sketch plane, translated to
    start where the reference starts, and with smoothing on low-passed like the reference."""
    return _smoothed_target(pre, _raw_target(pre, target, name))


def offset_target(T, plane: SketchPlane, F) -> np.ndarray:
    """The target curve with turning offsets (eq. 8): phi'_i = phi_i + F(s_i) - s_i at its
    interior nodes, same segment lengths and first direction, same start."""
    T2 = plane.coords(T)
    t = arc_length_parameters(T2)
    phi = turning_angles(T2) + F(t[1:-1]) - t[1:-1]
    alpha = segment_directions(T2, phi)
    L = np.linalg.norm(np.diff(T2, axis=0), axis=1)
    P2 = np.vstack([[0.0, 0.0], np.cumsum(np.column_stack([np.cos(alpha), np.sin(alpha)])
                                           * L[:, None], axis=0)]) + T2[0]
    return plane.origin + P2[:, :1] * plane.e1 + P2[:, 1:] * plane.e2


def bend_target(pre: BendStroke, target, name="target", turning_offset=None) -> np.ndarray:
    """The target curve (j, 3) of a target stroke, with turning offsets (eq. 8) when
    ``turning_offset`` ([s, F(s)] control points) is given (paper 5.3)."""
    T = _raw_target(pre, target, name)
    if turning_offset is not None:          # per node of the filtered stroke, as drawn (eq. 8)
        F = control_spline(turning_offset, name=_sibling(name, "turning_offset"))
        T = offset_target(T, pre.plane, F)
    return _smoothed_target(pre, T)


@pinned_blas
def sketch_bend_solve(pre: BendStroke, target, name="target", turning_offset=None) -> np.ndarray:
    """The drag update of a bend (paper 5.1): deformed positions (n, 3) for a target stroke;
    ``turning_offset`` ([s, F(s)] control points) bends the target's turning angles (5.3)."""
    return pre.solve(target, turning_offset, name)


def refined_bend(pre: BendStroke, F, T) -> tuple:
    """The bend into the target curve ``T`` with adaptive refinement (paper 5.5): the region's
    stretched and bent edges split, new vertices deformed with their edges' mean parameters.

    Returns
    -------
    U : (n, 3) float array
        The bend before refinement.
    r : Refinement
    """
    data = pre.data
    th = bend_parameters(data, T)                  # one smoothing solve serves both
    U = bend_solve(data, T, angles=th)
    P = np.zeros((len(data.V), 2))
    P[data.idx, 0] = data.s
    P[data.idx, 1] = th
    return U, refined_mesh(data.V, F, U, P, pre.region.labels == REGION,
                           lambda X, Q: bend_points(data, T, X, Q[:, 0], Q[:, 1]))


def lift_axis(V, F, camera: Camera, reference, name="reference", smooth=False,
              boxes=None) -> np.ndarray:
    """The twist axis (paper 5.2): per filtered stroke node, the midpoint of the nearest
    front-face hit and the back-face hit behind it; with ``smooth`` those depths low-passed
    along the stroke (``tolerances.AXIS_DEPTH_SMOOTHING``), so that a bump on the front (a
    nose on a head, a knuckle) does not kink the axis. Returns (k, 3)."""
    Q = filtered_stroke(reference, name=name)
    depth = axis_joints(raycast.all_hits(V, F, camera, Q, boxes), name)
    if smooth and tol.AXIS_DEPTH_SMOOTHING > 0 and len(Q) > 2:
        t = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))])
        sigma = tol.AXIS_DEPTH_SMOOTHING * t[-1]
        if sigma > 0:
            w = np.exp(-0.5 * ((t[:, None] - t[None, :]) / sigma) ** 2)
            depth = (w @ depth) / w.sum(axis=1)
    O, D = camera.rays(Q)
    return O + D * depth[:, None]


@pinned_blas
def sketch_axis_precomputation(V, F, camera: Camera, reference, name="reference",
                               adjacency=None, smooth=False) -> AxisStroke:
    """Per-stroke work of a twist or scale: the axis inside the model, its region, skinning,
    and with ``smooth`` the smoothing system of the twist angle or the scale (paper 5.4)."""
    boxes = _boxes(V, F, adjacency)
    if adjacency is None:
        adjacency = vertex_adjacency(F, len(V))
    A = lift_axis(V, F, camera, reference, name, smooth, boxes)
    body = stroke_body(V, F, camera, filtered_stroke(reference, name=name), adjacency, boxes)
    region = region_of_interest(V, F, A, adjacency, band_width(camera, A[0]), boxes=boxes,
                                body=body, camera=camera)
    return AxisStroke(camera, A, axis_precomputation(V, A, region, adjacency, smooth,
                                                     _diagonal(boxes)))


def twist_angle(op: Twist, key="operation") -> float:
    """theta_max in radians: ``angle`` (degrees), or the ``amount`` stroke's length at one
    degree per pixel, positive when its end lies to the right of its start."""
    if op.angle is not None:
        return float(np.radians(op.angle))
    Q = filtered_stroke(op.amount, name=field_key(key, "amount"))
    L = float(np.linalg.norm(np.diff(Q, axis=0), axis=1).sum())
    return float(np.radians(L if Q[-1, 0] >= Q[0, 0] else -L))


def _sibling(name: str, field: str) -> str:
    """The name of another field of the operation a field's name belongs to:
    ``operations[0].reference`` -> ``operations[0].partition``, ``reference`` ->
    ``partition``."""
    head, dot, _ = name.rpartition(".")
    return f"{head}{dot}{field}"


def apply_operation(V, F, op: Operation, key="operation", adjacency=None):
    """One session operation (``operations.Bend``, ``Twist``, ``Scale`` or ``View``) applied
    to ``V`` (``adjacency``: the mesh's vertex adjacency, if the caller keeps it).

    Returns
    -------
    U : (n', 3) float array
        Positions after the operation.
    F : (m', 3) int array
        Faces after it (the input's unless the bend refines the mesh, paper 5.5).
    pre : BendStroke, AxisStroke or None
        Its per-stroke state (region, parameters), for views of it.
    """
    U, F2, pre, _ = apply_operation_traced(V, F, op, key, adjacency)
    return U, F2, pre


@pinned_blas
def apply_operation_traced(V, F, op: Operation, key="operation", adjacency=None,
                           keep=True):
    """:func:`apply_operation`, and as a fourth result the ``refinement.FaceLineage`` of a
    refining bend over ``F`` (None for every other operation: its faces are ``F``).
    ``keep`` False: the caller has no use for the third result (a replay), which is then
    None, and a bend lets its skinning and smoothing system go before its joint relaxation
    is built (the same positions; the two are not held at once: on a scan, the difference
    is the command's peak memory)."""
    match op:
        case View():
            return V, F, None, None
        case Bend():
            pre = sketch_bend_precomputation(V, F, op.camera, op.reference,
                                             field_key(key, "reference"), adjacency, op.smooth,
                                             op.partition)
            name = field_key(key, "target")
            if op.refine:
                r = pre.refined(F, op.target, op.turning_offset, name)
                return checked_result(r.U, key), r.F, pre if keep else None, r.lineage
            if keep:
                return (checked_result(pre.solve(op.target, op.turning_offset, name), key), F,
                        pre, None)
            T = pre.target_curve(op.target, op.turning_offset, name)
            U = bend_solve(pre.data, T)
            inputs, turns = pre.relaxation_inputs(), pre.turns(T)
            del pre                  # (its skinning and smoothing system; inputs keep the boxes)
            if inputs is not None:
                U = relaxed(relaxation_precomputation(*inputs), U, turns)
            return checked_result(U, key), F, None, None
        case Twist():
            theta = twist_angle(op, key)
            axis = sketch_axis_precomputation(V, F, op.camera, op.reference,
                                              field_key(key, "reference"), adjacency, op.smooth)
            return checked_result(axis.twist(theta, op.speed, name=field_key(key, "speed")),
                                  key), F, axis if keep else None, None
        case Scale():
            axis = sketch_axis_precomputation(V, F, op.camera, op.reference,
                                              field_key(key, "reference"), adjacency, op.smooth)
            return (checked_result(axis.scale(op.profile, field_key(key, "profile")), key), F,
                    axis if keep else None, None)
    raise SketchDeformError(f"{key}: not an operation ({type(op).__name__}); build a Bend, "
                            f"Twist, Scale or View")


def checked_result(U, key: str):
    """``U``, or an error naming the operation when a coordinate is not finite (no operation
    may hand on a NaN or an infinity)."""
    if not np.all(np.isfinite(U)):
        raise SketchDeformError(f"{key or 'operation'}: the deformation gives non-finite "
                                f"coordinates (the strokes or the spline values are too "
                                f"extreme for this mesh); draw a gentler stroke")
    return U


def run_operation(V, F, op, key="operation"):
    """(U, F) after one session operation applied to (``V``, ``F``)."""
    U, F2, _ = apply_operation(V, F, op, key)
    return U, F2


def replay(V, F, operations, progress=None, log=None) -> tuple:
    """(U, F) after every operation, each on the result of the one before (the arrays of
    :func:`replay_mesh`)."""
    r = replay_mesh(V, F, operations, progress, log)
    return r.U, r.F


@dataclass(frozen=True)
class Replayed:
    """A replayed mesh: positions ``U`` and faces ``F`` on the input's vertices (count and
    order kept, new vertices of a refinement after them), and ``origin``, for a refined
    result, where its new vertices and faces lie in the input's (``refinement.InputOrigin``:
    what carries the input's attributes over; None when the faces are the input's)."""

    U: np.ndarray
    F: np.ndarray
    origin: InputOrigin | None


def replay_mesh(V, F, operations, progress=None, log=None) -> Replayed:
    """Every operation, each on the result of the one before, keeping only the current mesh
    (memory stays flat in the number of operations); ``progress(i, op)``, when given, is
    called before each.

    The operations run on the mesh with its coincident vertices welded (a seam or a soup then
    bends like the surface it shows); the result is on the input's vertices again, their
    count and order kept (``topology.Weld.unwelded``; a refinement's new vertices after
    them, ``refinement.on_input_vertices``); ``log(message)``, when given, hears how many
    were welded."""
    F_in = np.asarray(F)
    w = weld(np.asarray(V, dtype=np.float64), F_in)
    if w.merged and log is not None:
        log(f"welded {w.merged} coincident vertices for the computation ({len(V)} -> "
            f"{len(w.V)}); the result keeps all {len(V)}")
    U, F2, lineage = replay_traced(w.V, w.F, operations, progress)
    if lineage is None:
        U, F2 = w.unwelded(U, F2, F_in)
        return Replayed(U, F2, None)
    U, F2, origin = on_input_vertices(U, F2, lineage, F_in, w.inverse)
    return Replayed(U, F2, origin)


def replay_traced(V, F, operations, progress=None, key=None) -> tuple:
    """(U, F, lineage) after every operation, on the mesh as given (no weld): the
    ``refinement.FaceLineage`` of the refinements, composed (None where nothing refined).
    ``key``: the name messages give every operation (``operations[i]`` by default)."""
    U, F = np.asarray(V, dtype=np.float64), np.asarray(F)
    cache = AdjacencyCache()
    lineage = None
    for i, op in enumerate(operations):
        if progress is not None:
            progress(i, op)
        name = f"operations[{i}]" if key is None else key
        U, F, _, step = apply_operation_traced(U, F, op, name, cache.of(F, len(U)),
                                               keep=False)
        lineage = then(lineage, step)
    return U, F, lineage


def run_operations(V, F, operations, stop=None) -> list:
    """Replay operations in order, each on the result of the one before.

    Parameters
    ----------
    V : (n, 3) float array
    F : (m, 3) int array
    operations : list of operations.Bend, Twist, Scale or View
    stop : int, optional
        Replay only ``operations[:stop]``.

    Returns
    -------
    results : list of (U, F) pairs
        Positions and faces after each operation (a "view" repeats the mesh before it; the
        faces change only where a bend refines, paper 5.5).
    """
    out = []
    U = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    cache = AdjacencyCache()
    for i, op in enumerate(operations[:stop]):
        U, F, _ = apply_operation(U, F, op, f"operations[{i}]", cache.of(F, len(U)))
        out.append((U, F))
    return out
