"""Named exception types.

Every error a user can cause derives from :class:`SketchDeformError` and says what is wrong
and how to fix it. The MeshLab filters raise them as ``pymeshlab.PyMeshLabException`` (through
``apply_filter``) or as :class:`SketchFilterError` (through the bound ``MeshSet`` methods),
which derives from both ``PyMeshLabException`` and :class:`SketchDeformError`, so a pipeline
catching pymeshlab's errors catches ours too. It is made on first use, so that this module
does not import pymeshlab.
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


#: What to do about a failed file operation, by its errno (ENOSPC, EACCES, EROFS, ENOTDIR,
#: ENOENT, EFBIG); anything else gets the general hint.
_OS_HINTS = {28: "the disk is full; free some space", 13: "permission denied; check its "
             "permissions", 30: "the file system is read-only; write elsewhere",
             20: "a part of the path is a file, not a folder; check the path",
             2: "no such file or folder; check the path",
             27: "the file is larger than a file size limit allows; raise the limit"}


def os_error_hint(errno: int | None) -> str:
    """The fix for a failed file operation of error number ``errno``."""
    return _OS_HINTS.get(errno or 0, "check the path and its permissions")
