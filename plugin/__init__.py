"""sketchdeform: sketch-based mesh deformation (Kho & Garland, "Sketching Mesh Deformations",
I3D 2005) for the Python geometry ecosystem.

``import sketchdeform`` binds the filters onto ``pymeshlab.MeshSet``:
``apply_coord_sketch_bend``, ``compute_selection_sketch_region``, ``apply_sketch_session`` (see
``sketchdeform.filters``). The kernels (camera, stroke, reference_curve, region_of_interest,
skinning, bend, ...) are pure numpy/scipy.
"""
__version__ = "0.1.0"

from .errors import (CameraError, MeshError, RegionError, SessionError, SketchDeformError,
                     SplineError, StrokeError)
from .camera import Camera
from .session import Session, read_session, write_session
from . import filters as _filters

SketchFilterError = _filters.SketchFilterError
_filters.bind()

__all__ = ["Camera", "Session", "read_session", "write_session", "SketchDeformError",
           "SketchFilterError", "StrokeError", "CameraError", "SessionError", "SplineError",
           "RegionError", "MeshError"]
