"""The compiled MeshLab plugin from Python: load it into pymeshlab, compute its filters
in-process, and bind them as ``pymeshlab.MeshSet`` methods. Finding and building it is
``meshlab_build``'s, the GUI's external runs ``meshlab_worker``'s (both re-exported here).

``import sketchdeform`` calls :func:`load` where pymeshlab is installed. The plugin
(``plugin/meshlab_cpp/filter_sketchdeform.cpp``) is then one of MeshLab's own filter plugins:
listed by ``pymeshlab.filter_list()``, run by ``apply_filter``, recorded by
``save_filter_script`` and replayed from ``.mlx``. Its ``applyFilter`` calls back into this
process through a ctypes handler (ctypes takes the GIL itself), which runs
:func:`sketchdeform.filters.run_filter` and hands the result back; the plugin writes it into
the mesh (no custom attributes left behind) after the whole computation succeeded.

``sketchdeform build-plugin`` builds it (CMake, a C++17 compiler, Qt5 headers) against the
vendored MeshLab headers (``third_party/meshlab-2025.07``) and the pymeshlab wheel's
``libmeshlab-common.so``.
"""
from __future__ import annotations

import ctypes
import json
import os
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np

from .camera import Camera, from_open3d_parameters, is_open3d_parameters
from .errors import SketchDeformError
from .filter_docs import (  # noqa: F401 (re-exported: the docs are sketchdeform.meshlab's too)
    PARAMETER_KINDS,
    filter_docs,
    method_doc,
    method_signature,
    reference_markdown,
)
from .filters import FILTERS, run_filter
from .meshlab_build import (  # noqa: F401 (re-exported: the build is sketchdeform.meshlab's too)
    EDIT_PLUGIN_NAME,
    PLUGIN_NAME,
    PYMESHLAB_VERSION,
    SOURCE_DIR,
    VENDORED,
    PluginError,
    _double_plugin,
    _stale,
    build,
    build_dir,
    packaged_plugin,
    plugin_path,
    pymeshlab_lib_dir,
)
from .meshlab_worker import WORKER_PROTOCOL, run_external, serve_worker  # noqa: F401

#: The version of the C interface this package speaks (``SKETCHDEFORM_ABI_VERSION`` of
#: ``meshlab_cpp/sketchdeform_abi.h``); a plugin built for another is refused on load.
ABI_VERSION = 2
_HANDLER_TYPE = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                 ctypes.c_void_p)
_state: dict[str, Any] = {"lib": None, "handler": None, "path": None}


def loaded_plugin() -> Path | None:
    """The double plugin :func:`load` loaded into this process (None before it did)."""
    return _state["path"]


def load(required: bool = False) -> bool:
    """Load the double-precision plugin into pymeshlab, install the in-process handler and
    bind the filters onto ``pymeshlab.MeshSet`` (idempotent). Without a built plugin the
    filters are bound as methods that say how to build it (or raise, with ``required``).

    Loaded off the main thread, it also has the process end at exit before pymeshlab's
    libraries' exit-time destructors, which abort there now and then on a heap the thread's
    imports left corrupted (README: Troubleshooting); the exit status and the C streams'
    output are kept."""
    import pymeshlab
    if _state["lib"] is not None:
        return True
    path, why = _double_plugin()
    if why is not None:
        if required:
            raise PluginError(f"{why}; run: sketchdeform build-plugin")
        _bind_missing(pymeshlab, f"{why}; run: sketchdeform build-plugin")
        return False
    try:
        pymeshlab.load_plugin(str(path))
    except pymeshlab.PyMeshLabException as e:
        if "already loaded" not in str(e):
            raise PluginError(f"pymeshlab cannot load {path} ({e}); rebuild it with "
                              f"sketchdeform build-plugin (pymeshlab=={PYMESHLAB_VERSION})"
                              ) from None
    lib = ctypes.CDLL(str(path))
    abi = lib.sketchdeform_abi_version()
    if abi != ABI_VERSION:
        raise PluginError(f"{path} speaks version {abi} of the plugin's C interface, this "
                          f"sketchdeform version {ABI_VERSION}; rebuild it with: sketchdeform "
                          f"build-plugin")
    _declare(lib)
    handler = _HANDLER_TYPE(_handle)
    lib.sketchdeform_set_handler(handler)
    _state.update(lib=lib, handler=handler, path=path)     # the handler must stay alive
    if threading.current_thread() is not threading.main_thread():
        lib.sketchdeform_skip_exit_destructors()
    _bind(pymeshlab)
    return True


def _declare(lib):
    vp, i64, dp, ip, cp = (ctypes.c_void_p, ctypes.c_longlong, ctypes.c_void_p,
                           ctypes.c_void_p, ctypes.c_char_p)
    lib.sketchdeform_set_handler.argtypes = [_HANDLER_TYPE]
    lib.sketchdeform_meshlab_version.restype = cp
    lib.sd_vertex_count.argtypes = lib.sd_face_count.argtypes = [vp]
    lib.sd_vertex_count.restype = lib.sd_face_count.restype = i64
    lib.sd_get_mesh.argtypes = [vp, dp, ip]
    lib.sd_set_mesh.argtypes = [vp, dp, i64, ip, i64]
    lib.sd_set_origin.argtypes = [vp, i64, ip, dp, i64, ip, dp, i64]
    lib.sd_set_quality.argtypes = [vp, dp, i64]
    lib.sd_set_selection.argtypes = [vp, dp, i64, dp, i64]
    lib.sd_add_layer.argtypes = [vp, cp, dp, i64, ip, i64]
    lib.sd_set_error.argtypes = lib.sd_log.argtypes = [vp, cp]
    lib.sd_progress.argtypes = [vp, ctypes.c_int, cp]
    lib.sketchdeform_filter_docs.restype = cp
    lib.sketchdeform_skip_exit_destructors.argtypes = []


def _ptr(a):
    return a.ctypes.data_as(ctypes.c_void_p)


def _handle(name, params, ctx) -> int:
    """The plugin's in-process handler: mesh from the plugin, :func:`run_filter`, result back.
    Never raises (an exception in a ctypes callback would be lost): errors go to the plugin,
    which raises them as MeshLab errors."""
    lib = _state["lib"]
    try:
        nv, nf = lib.sd_vertex_count(ctx), lib.sd_face_count(ctx)
        V = np.empty((nv, 3), dtype=np.float64)
        F = np.empty((nf, 3), dtype=np.int32)
        lib.sd_get_mesh(ctx, _ptr(V), _ptr(F))
        r = run_filter(name.decode(), json.loads(params.decode()), V, F)
        if r.mesh is not None:
            U = np.ascontiguousarray(r.mesh[0], dtype=np.float64)
            F2 = np.ascontiguousarray(r.mesh[1], dtype=np.int32)
            lib.sd_set_mesh(ctx, _ptr(U), len(U), _ptr(F2), len(F2))
        if r.origin is not None:
            o = r.origin
            vf = np.ascontiguousarray(o.vertex_from, dtype=np.int32)
            vw = np.ascontiguousarray(o.vertex_weights, dtype=np.float64)
            fp = np.ascontiguousarray(o.lineage.parent, dtype=np.int32)
            cw = np.ascontiguousarray(o.lineage.weights, dtype=np.float64)
            lib.sd_set_origin(ctx, o.n_input, _ptr(vf), _ptr(vw), len(vf), _ptr(fp), _ptr(cw),
                              len(fp))
        if r.quality is not None:
            q = np.ascontiguousarray(r.quality, dtype=np.float64)
            lib.sd_set_quality(ctx, _ptr(q), len(q))
        if r.vertex_selection is not None:
            vs = np.ascontiguousarray(r.vertex_selection, dtype=np.uint8)
            fs = np.ascontiguousarray(r.face_selection, dtype=np.uint8)
            lib.sd_set_selection(ctx, _ptr(vs), len(vs), _ptr(fs), len(fs))
        for layer in r.layers:
            LV = np.ascontiguousarray(layer.V, dtype=np.float64)
            LF = np.ascontiguousarray(layer.F, dtype=np.int32)
            lib.sd_add_layer(ctx, layer.name.encode(), _ptr(LV), len(LV), _ptr(LF), len(LF))
        for line in r.log:
            lib.sd_log(ctx, line.encode())
        return 0
    except SketchDeformError as e:
        lib.sd_set_error(ctx, str(e).encode())
    except BaseException as e:                      # noqa: BLE001 (reported, not swallowed)
        lib.sd_set_error(ctx, f"sketchdeform: internal error ({type(e).__name__}: {e}); "
                              f"please report it with the call that caused it".encode())
    return 1


# -- MeshSet methods ---------------------------------------------------------------------------

def _jsonable(v):
    if isinstance(v, Camera):
        return v.to_dict()
    if is_open3d_parameters(v):                                   # Open3D camera parameters
        return from_open3d_parameters(v).to_dict()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


def to_parameter(filter_name: str, key: str, value):
    """A Python value as the plugin's parameter: arrays, lists, dicts and cameras become JSON
    text; flags must be booleans and numbers numbers (a bad one names the parameter)."""
    kind = FILTERS[filter_name][key]
    if kind == "bool":
        if not isinstance(value, (bool, np.bool_)):
            raise SketchDeformError(f"{key}: must be True or False, got {value!r}")
        return bool(value)
    if kind == "number":
        if isinstance(value, str):
            return value
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
            raise SketchDeformError(f"{key}: must be a number, got {value!r}")
        return repr(float(value))                   # exact: the shortest text of the double
    if kind == "file":
        if not isinstance(value, (str, os.PathLike)):
            raise SketchDeformError(f"{key}: must be a file path, got {value!r}")
        return str(Path(value).expanduser().resolve())
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    try:
        return json.dumps(_jsonable(value), allow_nan=False)
    except (TypeError, ValueError) as e:
        raise SketchDeformError(f"{key}: cannot be written as JSON ({e}); give lists of "
                                f"finite numbers") from None


def _method(name, error_type):
    keys = list(FILTERS[name])

    def method(self, *args, **kwargs):
        try:
            if len(args) > len(keys):
                raise SketchDeformError(f"{name}: takes at most {len(keys)} positional "
                                        f"parameters ({', '.join(keys)}), got {len(args)}")
            for k, v in zip(keys, args, strict=False):
                if k in kwargs:
                    raise SketchDeformError(f"{k}: given twice (by position and by name)")
                kwargs[k] = v
            for k in kwargs:
                if k not in FILTERS[name]:
                    raise SketchDeformError(f"{k}: {name} has no such parameter; its "
                                            f"parameters are {', '.join(keys)}")
            values = {k: to_parameter(name, k, v) for k, v in kwargs.items()}
            if self.mesh_number() == 0:
                raise SketchDeformError("the MeshSet has no mesh; load one first "
                                        "(load_new_mesh)")
            return self.apply_filter(name, **values)
        except error_type:
            raise
        except Exception as e:      # PyMeshLabException from the plugin, or ours above
            raise error_type(_details(str(e))) from None
    method.__name__ = method.__qualname__ = name
    method.__doc__ = method_doc(name)
    method.__signature__ = method_signature(name)    # type: ignore[attr-defined]
    return method


def _details(message: str) -> str:
    """The plugin's own line out of pymeshlab's "Failed to apply filter: NAME / Details: ..."."""
    head, sep, tail = message.partition("Details: ")
    return tail.strip() if sep and head.startswith("Failed to apply filter") else message


def plugin_filter_docs() -> list:
    """The table the built plugin exports (``sketchdeform_filter_docs``): what
    ``filter_table.json`` is written from, and must equal."""
    load(required=True)
    return json.loads(_state["lib"].sketchdeform_filter_docs().decode())


#: A MeshSet of our own, kept for the process: after a failed call a cheap filter succeeds on
#: it, so pymeshlab's log pointer points into it rather than into the failed MeshSet.
_log_holder: list = []


def _reset_log_pointer(pymeshlab, original):
    """Run a filter that cannot fail on the private MeshSet (``original``: the unguarded
    ``apply_filter``): pymeshlab then points its log at that set, which lives as long as the
    process."""
    if not _log_holder:
        _log_holder.append(pymeshlab.MeshSet())
    holder = _log_holder[0]
    original(holder, "create_cube", size=1.0)
    holder.clear()


def _guard_apply_filter(pymeshlab):
    """Work around a pymeshlab 2025.7 bug: a filter that raises leaves pymeshlab's static log
    pointer on the failing MeshSet's log (``applyFilterRPL`` resets it only on success), so
    once that MeshSet is freed the next load or filter of any MeshSet writes into freed memory
    and the process dies. After a failed ``MeshSet.apply_filter`` (which the bound methods
    call) or ``apply_filter_script`` (an ``.mlx`` replay), a filter succeeds at once on a
    private MeshSet kept for the process, which moves the pointer there: the failed MeshSet
    may be freed (memory stays flat however many calls fail)."""
    original = pymeshlab.MeshSet.apply_filter
    if getattr(original, "_sketchdeform_guard", False):
        return

    def guarded(call):
        def method(self, *args, **kwargs):
            try:
                return call(self, *args, **kwargs)
            except BaseException:
                _reset_log_pointer(pymeshlab, original)
                raise
        method.__name__, method.__doc__ = call.__name__, call.__doc__
        method._sketchdeform_guard = True             # type: ignore[attr-defined]
        return method
    pymeshlab.MeshSet.apply_filter_script = guarded(pymeshlab.MeshSet.apply_filter_script)
    pymeshlab.MeshSet.apply_filter = guarded(original)


def _bind(pymeshlab):
    _guard_apply_filter(pymeshlab)
    for name in FILTERS:
        setattr(pymeshlab.MeshSet, name, _method(name, filter_error_type()))


def _bind_missing(pymeshlab, why):
    err = filter_error_type()

    def missing(name):
        def method(self, *args, **kwargs):
            raise err(why)
        method.__name__ = name
        method.__doc__ = why
        return method
    for name in FILTERS:
        setattr(pymeshlab.MeshSet, name, missing(name))


_filter_error = None


def filter_error_type():
    """``SketchFilterError``: a ``pymeshlab.PyMeshLabException`` and a
    :class:`SketchDeformError` (made once, on first use: it needs pymeshlab)."""
    global _filter_error
    if _filter_error is None:
        import pymeshlab

        class SketchFilterError(pymeshlab.PyMeshLabException, SketchDeformError):
            """Raised by the sketchdeform filters' ``MeshSet`` methods; the message names the
            parameter and the fix, and the mesh is left as it was."""
        SketchFilterError.__module__ = "sketchdeform"
        SketchFilterError.__qualname__ = "SketchFilterError"
        _filter_error = SketchFilterError
    return _filter_error


if __name__ == "__main__":          # pragma: no cover
    sys.exit(run_external(*sys.argv[1:5]))
