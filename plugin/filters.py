"""PyMeshLab filters: bound onto ``pymeshlab.MeshSet`` by ``import sketchdeform``.

Named the way pymeshlab names its own (``verb_target_method``): ``apply_coord_*`` changes the
current mesh's coordinates in place, ``compute_*`` adds attributes or selections. Each filter
computes its whole result before it touches the MeshSet, so a bad input raises
:class:`SketchFilterError` (a ``pymeshlab.PyMeshLabException``) and leaves the mesh as it was.

PyMeshLab has no setter for vertex positions, so a filter hands its result over as custom
per-vertex scalar attributes and copies them with pymeshlab's own ``compute_coord_by_function``
(exact: muparser works in double precision). PyMeshLab cannot remove custom attributes;
their names start with ``sketchdeform_`` and mesh savers do not write them.
"""
from __future__ import annotations

import functools
import itertools
from pathlib import Path

import numpy as np
import pymeshlab

from .camera import Camera
from .errors import SketchDeformError
from .meshio import check_mesh
from .region_of_interest import REGION, RIGID
from .session import Operation, parse_camera, read_session, spline_points, stroke_points
from .sketch import run_operation, run_operations, sketch_bend_precomputation


class SketchFilterError(pymeshlab.PyMeshLabException, SketchDeformError):
    """Raised by the sketchdeform filters; a ``pymeshlab.PyMeshLabException`` and a
    ``SketchDeformError``. The message names the problem and the fix."""


_names = itertools.count()


def _camera(camera) -> Camera:
    if isinstance(camera, Camera):
        return camera
    if isinstance(camera, dict):
        return parse_camera(camera, "camera")
    if hasattr(camera, "intrinsic") and hasattr(camera, "extrinsic"):   # Open3D parameters
        intr = camera.intrinsic
        return Camera(intr.width, intr.height, np.asarray(intr.intrinsic_matrix),
                      np.asarray(camera.extrinsic))
    raise SketchFilterError("camera: give a sketchdeform.Camera, a dict in the stroke-session "
                            "camera form, or open3d PinholeCameraParameters")


def _current(ms):
    if ms.mesh_number() == 0:
        raise SketchFilterError("the MeshSet has no mesh; load one first (load_new_mesh)")
    m = ms.current_mesh()
    try:
        V, F = check_mesh(m.vertex_matrix(), m.face_matrix(), "current mesh")
    except SketchDeformError as e:
        raise SketchFilterError(str(e)) from None
    return m, V, F


def _scalar(m, values, tag):
    name = f"sketchdeform_{next(_names)}_{tag}"
    m.add_vertex_custom_scalar_attribute(np.ascontiguousarray(values, dtype=np.float64), name)
    return name


def set_vertex_positions(ms, U):
    """Replace the current mesh's vertex positions by ``U`` (n, 3), in place (same layer)."""
    m = ms.current_mesh()
    U = np.asarray(U, dtype=np.float64)
    names = [_scalar(m, U[:, k], "xyz"[k]) for k in range(3)]
    ms.compute_coord_by_function(x=names[0], y=names[1], z=names[2])


def _set_mesh(ms, U, F):
    """Write a result into the current mesh: its positions in place when the faces are the
    same; a refined result (paper 5.5) replaces the current mesh by a new one with the same
    name, made current (pymeshlab cannot add vertices to a mesh in place)."""
    m = ms.current_mesh()
    if len(U) == m.vertex_number() and np.array_equal(F, m.face_matrix()):
        set_vertex_positions(ms, U)
        return
    name = m.label()
    ms.delete_current_mesh()
    ms.add_mesh(pymeshlab.Mesh(np.ascontiguousarray(U, dtype=np.float64),
                               np.ascontiguousarray(F, dtype=np.int32)), name)


def _guard(fn):
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except SketchFilterError:
            raise
        except SketchDeformError as e:
            raise SketchFilterError(str(e)) from None
    return wrapper


def _stroke(P, key):
    return stroke_points(np.asarray(P, float).tolist(), key)


def _cut_lines(lines):
    """The session reader's check of ``partition`` (each line exactly two screen points)."""
    if lines is None:
        return []
    from .session import parse_partition
    return parse_partition([np.asarray(L, float).tolist() for L in lines], "partition")


def _spline(P, key):
    return None if P is None else spline_points(np.asarray(P, float).tolist(), key)


@_guard
def apply_coord_sketch_bend(self, reference, target, camera, turning_offset=None,
                            smooth: bool = True, refine: bool = False, partition=None):
    """Bend the current mesh the way ``reference`` would bend into ``target`` (paper 5.1).

    Parameters
    ----------
    reference, target : (k, 2) array-like
        Raw screen strokes in pixels of ``camera`` (filtered as in paper 4.1).
    camera : Camera, dict or open3d.camera.PinholeCameraParameters
        The view the strokes were drawn in.
    turning_offset : (c, 2) array-like, optional
        Spline control points [s, F(s)] offsetting the target's turning angles (5.3, eq. 8).
    smooth : bool
        Smooth the deformation parameters (paper 5.4; default True).
    refine : bool
        Adaptive refinement (paper 5.5; default False): split the region's stretched and bent
        edges. The mesh then has more vertices, so the current mesh is replaced by the refined
        one (same name, made current; per-vertex attributes are not carried over).
    partition : list of (2, 2) array-like, optional
        Cut lines (paper 4.2.1), each two screen points: every part they cut off the region
        moves rigidly, with its own virtual vertex.
    """
    _, V, F = _current(self)
    op = Operation("bend", _camera(camera), reference=_stroke(reference, "reference"),
                   target=_stroke(target, "target"),
                   turning_offset=_spline(turning_offset, "turning_offset"),
                   smooth=bool(smooth), refine=bool(refine),
                   partition=_cut_lines(partition))
    _set_mesh(self, *run_operation(V, F, op, "bend"))


@_guard
def apply_coord_sketch_twist(self, reference, camera, angle=None, amount=None, speed=None,
                             smooth: bool = True):
    """Twist the current mesh about an axis inside it (paper 5.2).

    Parameters
    ----------
    reference : (k, 2) array-like
        The axis stroke (screen pixels); each node's ray must enter and leave the model.
    camera : Camera, dict or open3d PinholeCameraParameters
    angle : float, optional
        Maximum twist in degrees, reached at s = 1.
    amount : (j, 2) array-like, optional
        Instead of ``angle``: a stroke whose length sets it (one degree per pixel, positive
        when its end lies to the right of its start).
    speed : (c, 2) array-like, optional
        Spline control points [s, F(s)]: theta(s) = F(s) theta_max (identity when absent).
    smooth : bool
        Smooth the twist angle over the region (paper 5.4; default True).
    """
    _, V, F = _current(self)
    if (angle is None) == (amount is None):
        raise SketchFilterError("twist: give exactly one of angle (degrees) or amount (a stroke)")
    op = Operation("twist", _camera(camera), reference=_stroke(reference, "reference"),
                   angle=None if angle is None else float(angle),
                   amount=None if amount is None else _stroke(amount, "amount"),
                   speed=_spline(speed, "speed"), smooth=bool(smooth))
    if op.angle is not None and not np.isfinite(op.angle):
        raise SketchFilterError("angle: must be a finite number of degrees")
    _set_mesh(self, *run_operation(V, F, op, "twist"))


@_guard
def apply_coord_sketch_scale(self, reference, camera, profile=None):
    """Scale each vertex's offset from an axis inside the model by F(s) (paper 5.3);
    ``profile`` is spline control points [s, F(s)] (constant 1 when absent)."""
    _, V, F = _current(self)
    op = Operation("scale", _camera(camera), reference=_stroke(reference, "reference"),
                   profile=_spline(profile, "profile"))
    _set_mesh(self, *run_operation(V, F, op, "scale"))


@_guard
def compute_selection_sketch_region(self, reference, camera):
    """Select the region of interest of a reference stroke (paper 4.2) and write each vertex's
    parameter s into vertex quality (paper 4.3, Fig. 3): s in [0, 1] on the region, 0 on the
    static part, 1 on the rigid part. The region's vertices and the faces all of whose
    vertices are in it are selected; the coordinates do not change."""
    m, V, F = _current(self)
    pre = sketch_bend_precomputation(V, F, _camera(camera), _stroke(reference, "reference"))
    q = np.zeros(len(V))
    q[pre.region.labels == RIGID] = 1.0
    q[pre.region.region] = pre.s
    sel = (pre.region.labels == REGION).astype(np.float64)
    qn, sn = _scalar(m, q, "s"), _scalar(m, sel, "sel")
    self.compute_scalar_by_function_per_vertex(q=qn)
    self.compute_selection_by_condition_per_vertex(condselect=f"{sn} > 0.5")
    self.compute_selection_transfer_vertex_to_face(inclusive=True)


@_guard
def apply_sketch_session(self, path):
    """Replay the operations of a stroke-session file on the current mesh (its ``mesh`` key is
    not used: the session's strokes are applied to whatever mesh is current)."""
    _, V, F = _current(self)
    session = read_session(Path(path))
    results = run_operations(V, F, session.operations)
    if results:
        _set_mesh(self, *results[-1])


@_guard
def generate_sketch_morph_frames(self, reference, target, camera, frames=(0.0, 0.25, 0.5, 0.75, 1.0)):
    """Add one mesh layer per morph frame (paper 6.1) of the bend of the current mesh from
    ``reference`` into ``target``; the current mesh itself is not changed."""
    from .morph import morph_frame
    from .sketch import target_of
    m, V, F = _current(self)
    ref, tgt = _stroke(reference, "reference"), _stroke(target, "target")
    fr = np.asarray(frames, dtype=np.float64).ravel()
    if len(fr) == 0 or np.any(~np.isfinite(fr)) or np.any((fr < 0) | (fr > 1)):
        raise SketchFilterError("frames: give fractions in [0, 1] (0 the input, 1 the full bend)")
    pre = sketch_bend_precomputation(V, F, _camera(camera), ref)
    T = target_of(pre, tgt)
    Us = [morph_frame(pre.data, T, a) for a in fr]     # all computed before any layer is added
    base = m.label() or "mesh"
    for a, U in zip(fr, Us):
        self.add_mesh(pymeshlab.Mesh(vertex_matrix=U, face_matrix=F),
                      mesh_name=f"{base}_morph_{a:.3f}", set_as_current=False)


FILTERS = (apply_coord_sketch_bend, apply_coord_sketch_twist, apply_coord_sketch_scale,
           compute_selection_sketch_region, apply_sketch_session, generate_sketch_morph_frames)


def bind():
    """Bind the filters onto ``pymeshlab.MeshSet`` (idempotent)."""
    for f in FILTERS:
        setattr(pymeshlab.MeshSet, f.__name__, f)
