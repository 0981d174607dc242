"""sketchdeform: sketch-based mesh deformation (Kho & Garland, "Sketching Mesh Deformations",
I3D 2005) for the Python geometry ecosystem.

``import sketchdeform`` loads the compiled MeshLab filter plugin into pymeshlab (where
pymeshlab is installed and the plugin is built: ``sketchdeform build-plugin``) and binds its
filters onto ``pymeshlab.MeshSet`` (at once when pymeshlab is already imported, else as soon as
it is): ``apply_coord_sketch_bend``, ``apply_coord_sketch_twist``,
``apply_coord_sketch_scale``, ``compute_selection_sketch_region``, ``apply_sketch_session``,
``generate_sketch_morph_frames`` and ``apply_sketch_live_window`` (see
``sketchdeform.filters``). The kernels (camera, stroke, reference_curve, region_of_interest,
skinning, bend, twist, ...) are pure numpy/scipy and work without pymeshlab, Open3D or
moderngl.
"""
import contextlib

from ._version import __version__  # noqa: F401  (sketchdeform.__version__)
from .camera import Camera
from .errors import (
    CameraError,
    MeshError,
    RegionError,
    SessionError,
    SketchDeformError,
    SplineError,
    StrokeError,
)


def _bind_filters():
    from . import meshlab
    meshlab.load()


class _BindWhenImported:
    """A meta-path finder that binds the filters right after pymeshlab's own import, so that
    ``import sketchdeform`` stays light (the command line's ``--help``, the kernels) and a
    later ``import pymeshlab`` finds the filters on ``MeshSet`` all the same."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if name != "pymeshlab":
            return None
        import importlib.util
        import sys
        sys.meta_path[:] = [f for f in sys.meta_path if f is not _BindWhenImported]
        spec = importlib.util.find_spec(name)            # the real one
        loader = getattr(spec, "loader", None)
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        run = loader.exec_module

        def exec_module(module):
            with _gnutls_not_implicit():
                run(module)
            _bind_filters()
        loader.exec_module = exec_module
        return spec


@contextlib.contextmanager
def _gnutls_not_implicit():
    """While pymeshlab is imported, ``GNUTLS_NO_IMPLICIT_INIT=1`` (unless the environment
    sets it). pymeshlab's plugins bring a GnuTLS (with libcurl) that otherwise initializes
    itself in its library constructor, on the thread that imports pymeshlab; where that is
    not the main thread, its destructor then aborts the process at exit ("malloc_consolidate():
    unaligned fastbin chunk detected", exit 134, in libtasn1 under GnuTLS's deinit). Nothing
    pymeshlab does here needs TLS, and libcurl initializes GnuTLS itself when it does."""
    import os
    key = "GNUTLS_NO_IMPLICIT_INIT"
    ours = key not in os.environ
    if ours:
        os.environ[key] = "1"
    try:
        yield
    finally:
        if ours:
            os.environ.pop(key, None)


def _install():
    import sys
    if sys.modules.get("pymeshlab") is not None:        # already imported: bind now
        _bind_filters()
    elif _BindWhenImported not in sys.meta_path:
        sys.meta_path.insert(0, _BindWhenImported)      # type: ignore[arg-type]


_install()


#: The numpy API (``sketchdeform.api``), exported under the package's names.
_API = {"sketch_bend": "bend", "sketch_bend_refined": "bend_refined",
        "sketch_twist": "twist", "sketch_scale": "scale", "sketch_region": "region",
        "sketch_morph": "morph", "sketch_bend_precomputation": "bend_precomputation",
        "sketch_bend_update": "bend_update",
        "sketch_axis_precomputation": "axis_precomputation",
        "sketch_twist_update": "twist_update", "sketch_scale_update": "scale_update",
        "RegionResult": "RegionResult"}


def __getattr__(name):
    if name in _API:
        from . import api
        return getattr(api, _API[name])
    if name == "SketchFilterError":
        from .meshlab import filter_error_type
        return filter_error_type()
    if name in ("Session", "read_session", "write_session"):
        from . import session
        return getattr(session, name)
    raise AttributeError(f"module 'sketchdeform' has no attribute {name!r}")


def __dir__():
    """The module's names with the lazily loaded ones (the numpy API, the session reader)."""
    return sorted(set(globals()) | set(__all__))


__all__ = ["Camera", "Session", "read_session", "write_session", "SketchDeformError",
           "SketchFilterError", "StrokeError", "CameraError", "SessionError", "SplineError",
           "RegionError", "MeshError", *_API]
