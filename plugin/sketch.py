"""From screen strokes to deformed meshes: the steps of the paper wired together.

``sketch_bend_precomputation`` is everything that depends on the reference stroke alone
(filtering, ray cast, sketch plane, region of interest, skinning: once per stroke);
``sketch_bend_solve`` is everything that depends on the target (cheap: a live drag pays only
for this). ``run_operations`` replays a session's operations, each on the result of the one
before; the filters, the command line, the live session and the harness all call it.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from . import raycast
from .bend import BendData, SketchPlane, bend_precomputation, bend_solve
from .camera import Camera
from .errors import SketchDeformError, StrokeError
from .reference_curve import reference_curve, target_curve
from .region_of_interest import Region, region_of_interest
from .stroke import filtered_stroke


@dataclass
class SketchBend:
    """Per-stroke state of a bend: what the drag update needs."""

    camera: Camera
    Q: np.ndarray            # filtered reference stroke (k, 2)
    C: np.ndarray            # reference curve (k, 3)
    plane: SketchPlane
    region: Region
    data: BendData

    @property
    def s(self) -> np.ndarray:
        """(r,) parameters of the region vertices ``self.region.region``."""
        return self.data.s


def sketch_plane(camera: Camera, point) -> SketchPlane:
    """The sketch plane through ``point``, parallel to the image plane of ``camera``."""
    return SketchPlane(np.asarray(point, float), camera.right, camera.down, camera.forward)


def lift_reference(V, F, camera: Camera, reference, name="reference"):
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
    i, hit = raycast.first_hit_point(V, F, camera, Q)
    if i < 0:
        raise StrokeError(f"{name}: no point of the stroke hits the model; draw the stroke "
                          f"over the mesh as the camera sees it")
    return Q, reference_curve(Q, camera, hit), sketch_plane(camera, hit)


def sketch_bend_precomputation(V, F, camera: Camera, reference, name="reference") -> SketchBend:
    """Per-stroke work of a bend: paper 4.1 (curve), 4.2 (region), 4.3 (skinning)."""
    Q, C, plane = lift_reference(V, F, camera, reference, name)
    region = region_of_interest(V, F, C)
    return SketchBend(camera, Q, C, plane, region, bend_precomputation(V, C, plane, region))


def target_of(pre: SketchBend, target, name="target") -> np.ndarray:
    """The target curve (j, 3): filtered like the reference, on its sketch plane, translated to
    start where the reference starts."""
    Qt = filtered_stroke(target, name=name)
    return target_curve(Qt, pre.camera, pre.plane.origin, pre.C[0])


def sketch_bend_solve(pre: SketchBend, target, name="target") -> np.ndarray:
    """The drag update of a bend (paper 5.1): deformed positions (n, 3) for a target stroke."""
    return bend_solve(pre.data, target_of(pre, target, name))


def sketch_bend(V, F, camera: Camera, reference, target) -> np.ndarray:
    """Bend in one call: positions (n, 3) for a reference and a target screen stroke."""
    return sketch_bend_solve(sketch_bend_precomputation(V, F, camera, reference), target)


def run_operation(V, F, op, key="operation") -> np.ndarray:
    """Positions after one session operation (``session.Operation``) applied to ``V``."""
    if op.type == "view":
        return V
    if op.type == "bend":
        for opt, on in (("partition", bool(op.partition)), ("turning_offset",
                        op.turning_offset is not None), ("refine", op.refine)):
            if on:
                warnings.warn(f"{key}.{opt}: not supported by this version yet; ignored",
                              stacklevel=2)
        pre = sketch_bend_precomputation(V, F, op.camera, op.reference, f"{key}.reference")
        return sketch_bend_solve(pre, op.target, f"{key}.target")
    raise SketchDeformError(f"{key}.type: {op.type!r} operations are not supported by this "
                            f"version yet")


def run_operations(V, F, operations, stop=None) -> list:
    """Replay operations in order, each on the result of the one before.

    Parameters
    ----------
    V : (n, 3) float array
    F : (m, 3) int array
    operations : list of session.Operation
    stop : int, optional
        Replay only ``operations[:stop]``.

    Returns
    -------
    results : list of (n, 3) float arrays
        Positions after each operation (a "view" repeats the positions before it).
    """
    out = []
    U = np.asarray(V, dtype=np.float64)
    for i, op in enumerate(operations[:stop]):
        U = run_operation(U, F, op, f"operations[{i}]")
        out.append(U)
    return out
