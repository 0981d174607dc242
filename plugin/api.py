"""The numpy API: arrays in, arrays out, for every operation of the paper.

One-call functions (:func:`bend`, :func:`twist`, :func:`scale`, :func:`region`,
:func:`morph`) build the same operation records a session holds and run the replay's code
path, so a call gives bitwise what ``sketchdeform apply`` gives for the same strokes. For
interactive use, each deformation also has a precompute / update pair (libigl's habit): the
precomputation is everything that depends on the first stroke (region, skinning, the
smoothing system), the update is the cheap part a drag pays for.

Meshes are (V, F) arrays, or one mesh object in place of both (``F=None``): an
``open3d.geometry.TriangleMesh``, a ``trimesh.Trimesh`` or a ``pymeshlab.Mesh``.

Cameras are a :class:`~sketchdeform.camera.Camera` or a dict in either form of the session's
``camera`` key (``eye``/``target``/``up``/``fov_y`` or ``intrinsic``/``extrinsic``, with
``width`` and ``height``). Strokes are (k, 2) arrays of pixels of that camera's image, origin
at the top-left corner, y down. Errors are :class:`~sketchdeform.errors.SketchDeformError`
naming the argument.

Examples
--------
>>> from sketchdeform import api
>>> from sketchdeform.builtin_meshes import cylinder
>>> V, F = cylinder(0.1, 1.0, 24, 33)
>>> cam = {"width": 600, "height": 600, "eye": [0, 0.5, 3], "target": [0, 0.5, 0],
...        "up": [0, 1, 0], "fov_y": 30}
>>> ref = [[300, 400], [300, 300], [300, 200]]
>>> U = api.bend(V, F, cam, ref, [[300, 400], [330, 300], [400, 230]])
>>> U.shape == V.shape
True
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import Camera
from .errors import CameraError, MeshError
from .operations import Bend, Scale, Twist, parse_camera
from .parallel import pinned_blas
from .session import MORPH_FRAMES


def _mesh(V, F=None):
    """(V, F) arrays, or a mesh object in ``V`` with ``F`` None: an
    ``open3d.geometry.TriangleMesh`` (``vertices``, ``triangles``), an
    ``open3d.t.geometry.TriangleMesh`` (``vertex.positions``, ``triangle.indices``), a
    ``trimesh.Trimesh`` (``vertices``, ``faces``) or a ``pymeshlab.Mesh``
    (``vertex_matrix()``, ``face_matrix()``)."""
    from .meshio import check_mesh
    if F is None:
        m = V
        if hasattr(m, "vertex_matrix") and hasattr(m, "face_matrix"):
            V, F = m.vertex_matrix(), m.face_matrix()
        elif hasattr(m, "vertex") and hasattr(m, "triangle"):     # Open3D's tensor mesh
            V, F = m.vertex.positions.numpy(), m.triangle.indices.numpy()
        elif hasattr(m, "vertices") and hasattr(m, "faces"):     # trimesh (before its
            V, F = np.asarray(m.vertices), np.asarray(m.faces)   # .triangles, (m, 3, 3))
        elif hasattr(m, "vertices") and hasattr(m, "triangles"):
            V, F = np.asarray(m.vertices), np.asarray(m.triangles)
        else:
            raise MeshError("mesh: give (V, F) arrays, an open3d TriangleMesh (legacy or "
                            "tensor), a trimesh.Trimesh or a pymeshlab.Mesh")
    return check_mesh(V, F, "mesh")


def _like(mesh, U):
    """The positions ``U`` handed back the way the caller gave the mesh (``mesh``: the object,
    None for arrays): an array for arrays; for a mesh object a copy of it, of its own type,
    with its attributes (colours, texture coordinates, ...) and ``U`` as its vertices, normals
    recomputed where it had them."""
    if mesh is None:
        return U
    if hasattr(mesh, "vertex_matrix"):                       # pymeshlab.Mesh
        import pymeshlab
        kw = {}
        if mesh.has_vertex_color():
            kw["v_color_matrix"] = mesh.vertex_color_matrix()
        if mesh.has_vertex_scalar():
            kw["v_scalar_array"] = mesh.vertex_scalar_array()
        if mesh.has_vertex_tex_coord():
            kw["v_tex_coords_matrix"] = mesh.vertex_tex_coord_matrix()
        if mesh.has_wedge_tex_coord():
            kw["w_tex_coords_matrix"] = mesh.wedge_tex_coord_matrix()
        return pymeshlab.Mesh(vertex_matrix=U, face_matrix=mesh.face_matrix(), **kw)
    if hasattr(mesh, "vertex") and hasattr(mesh, "triangle"):  # Open3D tensor mesh
        import open3d as o3d
        out = mesh.clone()
        out.vertex.positions = o3d.core.Tensor(                # type: ignore[call-overload]
            U.astype(mesh.vertex.positions.numpy().dtype, copy=False))
        if "normals" in out.vertex:
            out.compute_vertex_normals()
        return out
    if hasattr(mesh, "triangles") and not hasattr(mesh, "faces"):   # Open3D legacy
        import open3d as o3d
        out = o3d.geometry.TriangleMesh(mesh)
        out.vertices = o3d.utility.Vector3dVector(U)
        if mesh.has_vertex_normals():
            out.compute_vertex_normals()
        if mesh.has_triangle_normals():
            out.compute_triangle_normals()
        return out
    out = mesh.copy()                                        # trimesh: its caches follow
    out.vertices = U
    return out


def _apply(V, F, op):
    """(U, F) of one operation through the replay's path (coincident vertices welded for
    the computation, the result on the caller's vertices)."""
    from .sketch import replay
    return replay(V, F, [op])


def _cam(camera) -> Camera:
    """Every camera form the filters take: a :class:`Camera`, a dict in a session's camera
    forms (look-at, pinhole, Open3D's camera or view JSON), Open3D
    ``PinholeCameraParameters``, or the path of a JSON file holding one of those."""
    import json
    import os

    from .camera import from_open3d_parameters, is_open3d_parameters
    if is_open3d_parameters(camera):
        return from_open3d_parameters(camera)
    if isinstance(camera, (str, os.PathLike)):
        try:
            with open(camera, encoding="utf-8") as f:
                camera = json.load(f)
        except (OSError, ValueError) as e:
            raise CameraError(f"camera: cannot read the camera file {str(camera)!r} ({e}); give "
                            f"a JSON file (a session's camera, or Open3D's)") from None
    if not isinstance(camera, (dict, Camera)):
        raise CameraError(f"camera: got a {type(camera).__name__}; give a sketchdeform.Camera, a "
                        f"dict (look-at or pinhole form), Open3D PinholeCameraParameters or "
                        f"the path of a camera JSON file")
    return parse_camera(camera, "camera")


def _result(U, F, F_in):
    if F is not F_in and len(F) != len(F_in):
        raise MeshError("the bend refined the mesh: use bend_refined, which returns the new "
                        "faces too")
    return U


def bend(V, F, camera, reference, target, *, turning_offset=None, partition=(),
         smooth=True) -> np.ndarray:
    """Bend the mesh the way ``reference`` would bend into ``target`` (paper 5.1).

    Parameters
    ----------
    V : (n, 3) float array
    F : (m, 3) int array
    camera : Camera or dict
    reference, target : (k, 2) array-like
        Raw screen strokes (filtered as in paper 4.1).
    turning_offset : (c, 2) array-like, optional
        Spline control points [s, F(s)] offsetting the target's turning angles (5.3).
    partition : sequence of (2, 2) array-like, optional
        Cut lines (4.2.1): each part they cut off the region moves rigidly.
    smooth : bool
        Smooth the deformation parameters (5.4).

    Returns
    -------
    U : (n, 3) float array, or a mesh of the caller's type
        Deformed positions; static rows are bitwise copies of ``V``. Given a mesh object
        (``F`` None), a copy of it with these positions and its own attributes.
    """
    mesh = V if F is None else None
    V, F = _mesh(V, F)
    op = Bend(_cam(camera), reference, target, partition, turning_offset, smooth)
    U, F2 = _apply(V, F, op)
    return _like(mesh, _result(U, F2, F))


def bend_refined(V, F, camera, reference, target, *, turning_offset=None, partition=(),
                 smooth=True) -> tuple[np.ndarray, np.ndarray]:
    """:func:`bend` with adaptive refinement (paper 5.5).

    Returns
    -------
    U : (n', 3) float array
        The input's vertices, deformed, then the new ones.
    F : (m', 3) int array
    """
    V, F = _mesh(V, F)
    op = Bend(_cam(camera), reference, target, partition, turning_offset, smooth, refine=True)
    return _apply(V, F, op)


def twist(V, F, camera, reference, *, angle=None, amount=None, speed=None,
          smooth=True) -> np.ndarray:
    """Twist about the axis inside the model under ``reference`` (paper 5.2) by ``angle``
    degrees or by the ``amount`` stroke (one degree per pixel, positive rightwards): exactly
    one of the two. ``speed``: [s, F(s)] control points, theta(s) = F(s) theta_max.

    Returns
    -------
    U : (n, 3) float array
    """
    mesh = V if F is None else None
    V, F = _mesh(V, F)
    op = Twist(_cam(camera), reference, angle, amount, speed, smooth)
    return _like(mesh, _apply(V, F, op)[0])


def scale(V, F, camera, reference, profile, *, smooth=True) -> np.ndarray:
    """Scale each region vertex's offset from the axis under ``reference`` by the spline
    ``profile`` ([s, F(s)] control points; paper 5.3); ``smooth`` smooths F - 1 over the
    region (paper 5.4: no ridge where the profile starts away from 1 or changes fast).

    Returns
    -------
    U : (n, 3) float array
    """
    mesh = V if F is None else None
    V, F = _mesh(V, F)
    return _like(mesh, _apply(V, F, Scale(_cam(camera), reference, profile, smooth))[0])


@dataclass(frozen=True)
class RegionResult:
    """The region of a reference stroke (paper 4.2, 4.3).

    Attributes
    ----------
    labels : (n,) int8 array
        ``region_of_interest.STATIC`` (0), ``REGION`` (1) or ``RIGID`` (2) per vertex.
    s : (n,) float array
        The curve parameter of each region vertex (smoothed, paper 5.4), 1 on the rigid
        parts, 0 on the static part: the paper's Fig. 3 ramp.
    curve : (k, 3) float array
        The reference curve on its sketch plane.
    """

    labels: np.ndarray
    s: np.ndarray
    curve: np.ndarray


def region(V, F, camera, reference, *, partition=()) -> RegionResult:
    """Static, deformable and rigid parts of the mesh for ``reference``, and each vertex's
    parameter s."""
    from .operations import parse_partition, stroke_points
    from .sketch import sketch_bend_precomputation
    V, F = _mesh(V, F)
    pre = sketch_bend_precomputation(V, F, _cam(camera), stroke_points(reference, "reference"),
                                     "reference",
                                     partition=parse_partition(list(partition), "partition"))
    return RegionResult(pre.region.labels.copy(), pre.vertex_parameters(), pre.C.copy())


def morph(V, F, camera, reference, target, fractions=MORPH_FRAMES, *,
          turning_offset=None) -> list:
    """In-between frames of a bend (paper 6.1): one (n, 3) array per fraction (0 the input,
    1 the full bend :func:`bend` gives, with its ``turning_offset``)."""
    from .operations import stroke_points
    from .sketch import checked_result, sketch_bend_precomputation
    V, F = _mesh(V, F)
    fr = np.asarray(fractions, dtype=np.float64).reshape(-1)
    if len(fr) == 0 or not np.all((fr >= 0) & (fr <= 1)):
        raise MeshError("fractions: give numbers in [0, 1] (0 the input, 1 the full bend)")
    pre = sketch_bend_precomputation(V, F, _cam(camera), stroke_points(reference, "reference"))
    frames = pre.morph(stroke_points(target, "target"), fr, turning_offset)
    return [checked_result(U, "target") for U in frames]


# -- precompute / update pairs -----------------------------------------------------------------

def bend_precomputation(V, F, camera, reference, *, partition=(), smooth=True):
    """The per-stroke work of a bend (region, skinning, smoothing system): a
    ``sketch.BendStroke``; pass it to :func:`bend_update` for every target (a drag)."""
    from .operations import parse_partition, stroke_points
    from .sketch import sketch_bend_precomputation
    V, F = _mesh(V, F)
    return sketch_bend_precomputation(V, F, _cam(camera),
                                      stroke_points(np.asarray(reference, float), "reference"),
                                      "reference", smooth=smooth,
                                      partition=parse_partition(list(partition), "partition"))


def bend_update(pre, target, *, turning_offset=None, drag=False) -> np.ndarray:
    """The drag update of a bend: positions (n, 3) for ``target``. With ``drag``, a preview
    through the stroke's smoothing basis (``BendStroke.prepare_drag``, built once, on the first
    such call), within a fraction of a pixel of the exact update and cheaper (docs/SPEED.md);
    without, exactly what a replay gives."""
    from .operations import stroke_points
    from .parallel import blas_threads
    from .sketch import checked_result
    T = stroke_points(np.asarray(target, float), "target")
    with blas_threads():
        if not drag:
            return checked_result(pre.solve(T, turning_offset), "target")
        return checked_result(pre.prepare_drag().drag(T, turning_offset), "target")


def axis_precomputation(V, F, camera, reference, *, smooth=True):
    """The per-stroke work of a twist or scale (the axis inside the model, region, skinning):
    a ``sketch.AxisStroke``; pass it to :func:`twist_update` or :func:`scale_update`."""
    from .operations import stroke_points
    from .sketch import sketch_axis_precomputation
    V, F = _mesh(V, F)
    return sketch_axis_precomputation(V, F, _cam(camera),
                                      stroke_points(np.asarray(reference, float), "reference"),
                                      smooth=smooth)


@pinned_blas
def twist_update(pre, angle, *, speed=None, drag=False) -> np.ndarray:
    """Positions (n, 3) after a twist by ``angle`` degrees at s = 1; ``drag`` as in
    :func:`bend_update`."""
    from .sketch import checked_result
    if drag:
        pre.prepare_drag()
    return checked_result(pre.twist(float(np.radians(angle)), speed, drag=drag), "angle")


@pinned_blas
def scale_update(pre, profile) -> np.ndarray:
    """Positions (n, 3) with the region's offsets from the axis scaled by ``profile``."""
    from .sketch import checked_result
    return checked_result(pre.scale(profile), "profile")
