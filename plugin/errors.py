"""Named exception types.

Every error a user can cause derives from :class:`SketchDeformError` and says what is wrong
and how to fix it. The pymeshlab filters re-raise them as :class:`SketchFilterError`, which
also derives from ``pymeshlab.PyMeshLabException`` (see ``sketchdeform.filters``), so a
pipeline catching pymeshlab's errors catches ours too.
"""


class SketchDeformError(ValueError):
    """Base class: bad input that the user can fix. The message names the problem and the fix."""


class StrokeError(SketchDeformError):
    """A stroke is unusable (too few distinct points, misses the model, ...)."""


class CameraError(SketchDeformError):
    """A camera is malformed (non-finite or singular matrices, bad size, ...)."""


class SessionError(SketchDeformError):
    """A stroke-session file breaks ../shared/spec/STROKES.md (names the key)."""


class SplineError(SketchDeformError):
    """Spline control points are out of order, outside [0, 1], or malformed."""


class RegionError(SketchDeformError):
    """The region of interest cannot be found from the stroke (cut planes, loops)."""


class MeshError(SketchDeformError):
    """The mesh cannot be used (empty, not triangles, unreadable file, ...)."""
