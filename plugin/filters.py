"""The sketch filters' computation, apart from MeshLab: parameters in, a :class:`FilterResult` out.

The compiled MeshLab plugin (``plugin/meshlab_cpp/``) owns the filters: their names, parameters,
help text, ``.mlx`` recording and the document. It hands every call to :func:`run_filter`,
either in-process (pymeshlab: ``sketchdeform.meshlab`` installs a ctypes handler) or, in the
MeshLab GUI, through a long-lived ``sketchdeform meshlab-worker`` on a copy of the mesh. Both
paths run this one function, so they agree bitwise with each other and with ``sketchdeform
apply``.

Parameter values arrive as MeshLab stores them: strokes, cameras and splines as JSON text,
flags as booleans, the twist angle as a number. Every value is checked here, and a bad one is
a :class:`~sketchdeform.errors.SketchDeformError` naming the parameter and the fix; the
plugin turns it into MeshLab's error (``PyMeshLabException`` in pymeshlab) before anything
changes.
"""
from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import SketchDeformError
from .meshio import MESH_MAGIC, check_mesh, read_sdmesh, write_sdmesh  # noqa: F401
from .operations import operation_from_dict, parse_camera, stroke_points
from .refinement import FaceLineage, InputOrigin, on_input_vertices
from .region_of_interest import REGION
from .session import read_session
from .sketch import checked_result, replay_traced, sketch_bend_precomputation
from .topology import weld

#: The plugin's filter table: every filter's Python and MeshLab names, help and parameters
#: (name, label, help, type, default, hidden; ``gui_only`` for MeshLab's view, a shot that
#: pymeshlab cannot pass), as ``filter_sketchdeform.cpp`` declares them. The C++ is the
#: source: the compiled plugin exports the table and ``python docs/make_reference.py`` writes
#: it to ``filter_table.json`` (a test keeps the file equal to the built plugin's export);
#: everything below is derived from it.
TABLE: list[dict] = json.loads((Path(__file__).with_name("filter_table.json"))
                               .read_text(encoding="utf-8"))

#: What each parameter is, by its name: "stroke", "stroke?" (optional), "strokes" (cut
#: lines), "camera", "spline", "frames" (JSON text), "number" (a number as text: exact, where
#: pymeshlab would pass a MeshLab float in single precision), "bool", "file". A new
#: parameter's name needs its kind here (a test says so).
KINDS = {"reference": "stroke", "target": "stroke", "amount": "stroke?", "partition": "strokes",
         "camera": "camera", "turning_offset": "spline", "speed": "spline",
         "profile": "spline", "frames": "frames", "angle": "number", "smooth": "bool",
         "refine": "bool", "edit": "bool", "session": "file"}
#: Where one filter's parameter is of another kind than its name's.
KIND_OF = {("apply_sketch_live_window", "camera"): "camera?"}


def _kind(filter_name: str, parameter: str) -> str:
    kind = KIND_OF.get((filter_name, parameter)) or KINDS.get(parameter)
    if kind is None:
        raise RuntimeError(f"filter_table.json: {filter_name}'s parameter {parameter!r} has no "
                           f"kind; add it to sketchdeform.filters.KINDS")
    return kind


#: Every filter's parameters that pymeshlab passes, in the plugin's order, with their kind.
FILTERS = {f["python_name"]: {p["name"]: _kind(f["python_name"], p["name"])
                              for p in f["parameters"] if not p.get("gui_only")}
           for f in TABLE}

#: The plugin's defaults per filter of its flags, numbers and frames, which a call may leave
#: out (what MeshLab records when they are left alone). A scale does not smooth unless asked,
#: as in a session, so that an ``.mlx`` recorded before the parameter existed scales as it
#: did.
DEFAULTS: dict[str, dict[str, object]] = {
    name: d for name, d in (
        (f["python_name"], {p["name"]: p["default"] for p in f["parameters"]
                            if not p.get("gui_only")
                            and _kind(f["python_name"], p["name"]) in ("bool", "number", "frames")})
        for f in TABLE) if d}


@dataclass
class Layer:
    """A new mesh layer: its name, positions (n, 3) and faces (m, 3)."""

    name: str
    V: np.ndarray
    F: np.ndarray


@dataclass
class FilterResult:
    """What a filter call hands back to MeshLab; nothing is applied before it is complete.

    Attributes
    ----------
    mesh : tuple of ((n, 3) float array, (m, 3) int array) or None
        The current mesh's new positions and faces (new faces only where a bend refines).
    quality : (n,) float array or None
        Per-vertex quality (the region's s).
    vertex_selection, face_selection : (n,) and (m,) bool arrays or None
    vertex_colors : (n, 4) uint8 array or None
        RGBA per vertex for a view to draw over the mesh (the edit tool's region; alpha 0:
        not drawn), never written into the document.
    moved : tuple of ((k,) int array, (k, 3) float array, int) or None
        Instead of ``mesh``, where only some vertices of an n-vertex mesh moved (the edit
        tool's drag): their indices, their positions and n; the faces stay.
    layers : list of Layer
        Layers to add (morph frames), the current mesh unchanged.
    log : list of str
        Lines for MeshLab's log.
    origin : refinement.InputOrigin or None
        Where ``mesh`` was refined: its first ``origin.n_input`` vertices are the current
        mesh's, the new ones and the new faces lie in its faces as ``origin`` says (what
        carries the mesh's colours, quality and texture coordinates over).
    """

    mesh: tuple | None = None
    quality: np.ndarray | None = None
    vertex_selection: np.ndarray | None = None
    face_selection: np.ndarray | None = None
    vertex_colors: np.ndarray | None = None
    moved: tuple | None = None
    layers: list = field(default_factory=list)
    log: list = field(default_factory=list)
    origin: InputOrigin | None = None

    def to_bytes(self) -> bytes:
        """The result file the plugin reads after an external run (``SDRES1``: records of a
        4-byte tag, two int64 counts and the payload, little-endian)."""
        out = [RESULT_MAGIC]

        def rec(tag, a, b, *payload):
            out.append(tag + struct.pack("<qq", a, b))
            out.extend(payload)
        if self.mesh is not None:
            U, F = self.mesh
            rec(b"MESH", len(U), len(F), _f64(U), _i32(F))
        if self.quality is not None:
            rec(b"QUAL", len(self.quality), 0, _f64(self.quality))
        if self.vertex_selection is not None:
            fsel = self.face_selection if self.face_selection is not None else np.zeros(0)
            rec(b"VSEL", len(self.vertex_selection), len(fsel), _u8(self.vertex_selection),
                _u8(fsel))
        if self.moved is not None:
            idx, P, n = self.moved
            rec(b"VMOV", len(idx), n, _i32(idx), _f64(P))
        if self.vertex_colors is not None:
            rec(b"VCOL", len(self.vertex_colors), 0, _u8(self.vertex_colors))
        if self.origin is not None:
            o = self.origin
            rec(b"ORIG", len(o.vertex_from), len(o.lineage.parent), struct.pack("<q", o.n_input),
                _i32(o.vertex_from), _f64(o.vertex_weights), _i32(o.lineage.parent),
                _f64(o.lineage.weights))
        for layer in self.layers:
            name = layer.name.encode("utf-8")
            rec(b"LAYR", len(layer.V), len(layer.F), struct.pack("<q", len(name)), name,
                _f64(layer.V), _i32(layer.F))
        for line in self.log:
            text = line.encode("utf-8")
            rec(b"LOGM", len(text), 0, text)
        return b"".join(out)


    @classmethod
    def from_bytes(cls, data: bytes) -> FilterResult:
        """The result :meth:`to_bytes` wrote (what the plugin reads, read the same way)."""
        if data[:8] != RESULT_MAGIC:
            raise SketchDeformError("result file: not a sketchdeform result (SDRES1)")
        out, at = cls(), 8

        def take(n):
            nonlocal at
            if n < 0 or at + n > len(data):
                raise SketchDeformError("result file: cut short")
            at += n
            return data[at - n:at]

        def arr(dtype, count, width=1):
            a = np.frombuffer(take(count * width * np.dtype(dtype).itemsize), dtype=dtype)
            return a.reshape(count, width) if width > 1 else a.copy()
        while at < len(data):
            tag = take(4)
            a, b = struct.unpack("<qq", take(16))
            if tag == b"MESH":
                out.mesh = (arr("<f8", a, 3).astype(np.float64), arr("<i4", b, 3).astype(np.int32))
            elif tag == b"QUAL":
                out.quality = arr("<f8", a).astype(np.float64)
            elif tag == b"VSEL":
                out.vertex_selection = arr(np.uint8, a).astype(bool)
                out.face_selection = arr(np.uint8, b).astype(bool)
            elif tag == b"VMOV":
                idx = arr("<i4", a).astype(np.int64)
                out.moved = (idx, arr("<f8", a, 3).astype(np.float64), int(b))
            elif tag == b"VCOL":
                out.vertex_colors = arr(np.uint8, a, 4).copy()
            elif tag == b"ORIG":
                (n,) = struct.unpack("<q", take(8))
                vf = arr("<i4", a, 3).astype(np.int64)
                vw = arr("<f8", a, 3).astype(np.float64)
                parent = arr("<i4", b).astype(np.int64)
                cw = arr("<f8", b, 9).astype(np.float64).reshape(b, 3, 3)
                out.origin = InputOrigin(int(n), vf, vw, FaceLineage(parent, cw))
            elif tag == b"LAYR":
                (n,) = struct.unpack("<q", take(8))
                name = take(n).decode("utf-8")
                out.layers.append(Layer(name, arr("<f8", a, 3).astype(np.float64),
                                        arr("<i4", b, 3).astype(np.int32)))
            elif tag == b"LOGM":
                out.log.append(take(a).decode("utf-8"))
            else:
                raise SketchDeformError(f"result file: unknown record {tag!r}")
        return out


RESULT_MAGIC = b"SDRES1\0\0"


def _f64(a):
    return np.ascontiguousarray(a, dtype="<f8").tobytes()


def _i32(a):
    return np.ascontiguousarray(a, dtype="<i4").tobytes()


def _u8(a):
    return np.ascontiguousarray(a, dtype=np.uint8).tobytes()


# -- parameters --------------------------------------------------------------------------------

def _json(text, key, what):
    if not isinstance(text, str):
        raise SketchDeformError(f"{key}: must be {what} as JSON text")
    try:
        return json.loads(text, parse_constant=_no_constant(key))
    except json.JSONDecodeError as e:
        raise SketchDeformError(f"{key}: not valid JSON ({e.msg} at column {e.colno}); give "
                                f"{what}") from None


def _no_constant(key):
    def reject(name):
        raise SketchDeformError(f"{key}: contains {name}; every number must be finite")
    return reject


def _required(params, key, what):
    v = params.get(key, "")
    if v == "" or v is None:
        raise SketchDeformError(f"{key}: required, {what}")
    return v


STROKE_WHAT = "a list of [x, y] screen points, e.g. [[325, 418], [320, 516]]"
SPLINE_WHAT = "spline control points [[s, F(s)], ...] with s increasing in [0, 1]"
PARTITION_WHAT = "a list of cut lines, each two [x, y] screen points"


def _text(params, key, what, optional=False):
    """A JSON-text parameter decoded into the session's form (lists of numbers), or absent
    (None) where ``optional`` and left empty: the transport undone, nothing checked yet."""
    if optional and params.get(key, "") in ("", None):
        return None
    return _json(_required(params, key, what), key, what)


def _stroke(params, key):
    """A stroke parameter of a filter that is not an operation (the region, the morph)."""
    return stroke_points(_text(params, key, STROKE_WHAT), key)


def _camera(params):
    what = ('a camera object, e.g. {"width": 800, "height": 600, "eye": [0, 0, 3], '
            '"target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40}; in MeshLab\'s dialog, '
            'View > Get shot (Current Trackball) makes the 3D view the camera')
    return parse_camera(_json(_required(params, "camera", what), "camera", what), "camera")


def _flag(params, key):
    v = params[key]
    if not isinstance(v, bool):
        raise SketchDeformError(f"{key}: must be true or false, got {v!r}")
    return v


def check_params(name, params) -> dict:
    """``params`` with the filter's defaults filled in; unknown names are an error."""
    if name not in FILTERS:
        raise SketchDeformError(f"{name}: not a sketchdeform filter; use one of "
                                f"{', '.join(FILTERS)}")
    unknown = sorted(set(params) - set(FILTERS[name]))
    if unknown:
        raise SketchDeformError(f"{unknown[0]}: {name} has no such parameter; its parameters "
                                f"are {', '.join(FILTERS[name])}")
    return {**DEFAULTS.get(name, {}), **params}


def operation(name, params):
    """The session operation (``operations.Bend``, ``Twist`` or ``Scale``) a deformation
    filter's parameters describe: the same record ``sketchdeform apply`` replays. The
    parameters are turned into the session's JSON form here and checked once, by
    ``operations.operation_from_dict``, the validator of the session files."""
    params = check_params(name, params)
    camera = _camera(params)
    if name == "apply_coord_sketch_bend":
        o = {"type": "bend", "reference": _text(params, "reference", STROKE_WHAT),
             "target": _text(params, "target", STROKE_WHAT),
             "partition": _text(params, "partition", PARTITION_WHAT, optional=True) or [],
             "turning_offset": _text(params, "turning_offset", SPLINE_WHAT, optional=True),
             "smooth": params["smooth"], "refine": params["refine"]}
    elif name == "apply_coord_sketch_twist":
        angle = _number(params, "angle", "a number of degrees")
        amount = _text(params, "amount", STROKE_WHAT, optional=True)
        if (amount is None) == (angle == 0):
            raise SketchDeformError("angle: give exactly one of a non-zero angle (degrees) or "
                                    "an amount stroke (one degree per pixel)")
        o = {"type": "twist", "reference": _text(params, "reference", STROKE_WHAT),
             **({"angle": angle} if amount is None else {"amount": amount}),
             "speed": _text(params, "speed", SPLINE_WHAT, optional=True),
             "smooth": params["smooth"]}
    elif name == "apply_coord_sketch_scale":
        o = {"type": "scale", "reference": _text(params, "reference", STROKE_WHAT),
             "profile": _text(params, "profile", SPLINE_WHAT, optional=True),
             "smooth": params["smooth"]}
    else:
        raise SketchDeformError(f"{name}: not a deformation filter")
    return operation_from_dict(o, "", camera)


def _number(params, key, what):
    v = params[key]
    try:
        x = float(v) if isinstance(v, str) else None
    except ValueError:
        x = None
    if x is None:
        raise SketchDeformError(f"{key}: must be {what} (as text, e.g. \"30\"), got {v!r}")
    return x


def _frames(params):
    fr = _json(params["frames"], "frames", "a list of fractions")
    if not isinstance(fr, list) or not fr or not all(
            isinstance(a, (int, float)) and not isinstance(a, bool) and 0 <= a <= 1 for a in fr):
        raise SketchDeformError("frames: give a non-empty list of fractions in [0, 1] (0 the "
                                "input, 1 the full bend)")
    return np.asarray(fr, dtype=np.float64)


def _session_path(params, must_exist=True) -> Path:
    p = params.get("session", "")
    if not isinstance(p, str) or not p:
        raise SketchDeformError("session: required, the path of a *.strokes.json file")
    path = Path(p).expanduser()
    if must_exist and not path.is_file():
        raise SketchDeformError(f"session: no such file {p!r}; give the path of a "
                                f"*.strokes.json file")
    return path


# -- the filters -------------------------------------------------------------------------------

def run_filter(name: str, params: dict, V, F) -> FilterResult:
    """Compute one filter call on the mesh (``V`` (n, 3), ``F`` (m, 3)).

    Parameters
    ----------
    name : str
        The filter's python name (a key of :data:`FILTERS`).
    params : dict
        Parameter values as MeshLab holds them (JSON text, booleans, numbers).
    V : (n, 3) float array
    F : (m, 3) int array

    Returns
    -------
    FilterResult

    Raises
    ------
    SketchDeformError
        A bad parameter or a stroke that cannot be used; the message names the parameter.
    """
    params = check_params(name, params)
    V, F = check_mesh(V, F, "current mesh")
    w = weld(V, F)                       # a triangle soup bends like the surface it shows
    if w.merged == 0:
        return _run(name, params, V, F)
    return _unwelded(_run(name, params, w.V, w.F), w, F)


def _unwelded(r: FilterResult, w, F) -> FilterResult:
    """A result computed on the welded mesh, on the caller's vertices again (every copy of a
    position moves alike; a refined mesh's new vertices after them, a copy per side of a
    seam)."""
    inv = w.inverse
    origin = None
    mesh: tuple | None = None
    if r.mesh is not None and r.origin is not None:
        U, F2, origin = on_input_vertices(r.mesh[0], r.mesh[1], r.origin.lineage, F, inv)
        mesh = (U, F2)
    elif r.mesh is not None:
        mesh = w.unwelded(*r.mesh, F)
    vsel = None if r.vertex_selection is None else r.vertex_selection[inv]
    return FilterResult(
        mesh=mesh, quality=None if r.quality is None else r.quality[inv],
        vertex_selection=vsel, face_selection=None if vsel is None else vsel[F].all(axis=1),
        layers=[Layer(layer.name, layer.V[inv], F) for layer in r.layers],
        log=[f"sketchdeform: welded {w.merged} coincident vertices for the computation"] +
            r.log, origin=origin)


def _replayed(V, F, operations, key=None, log=()) -> FilterResult:
    """The operations replayed on the mesh as the filter has it, with the refinements' origin
    over its vertices and faces."""
    U, F2, lineage = replay_traced(V, F, operations, key=key)
    origin = None
    if lineage is not None:
        U, F2, origin = on_input_vertices(U, F2, lineage, F, np.arange(len(V)))
    return FilterResult(mesh=(U, F2), origin=origin, log=list(log))


def _run(name, params, V, F) -> FilterResult:
    if name in ("apply_coord_sketch_bend", "apply_coord_sketch_twist",
                "apply_coord_sketch_scale"):
        return _replayed(V, F, [operation(name, params)], key="")
    if name == "compute_selection_sketch_region":
        return _region(V, F, params)
    if name == "apply_sketch_session":
        path = _session_path(params)
        session = read_session(path)
        return _replayed(V, F, session.operations,
                         log=[f"sketchdeform: replayed {len(session.operations)} "
                              f"operation(s) of {path.name}"])
    if name == "generate_sketch_morph_frames":
        return _morph(V, F, params)
    if name == "apply_sketch_live_window":
        return _live_window(V, F, params)
    raise SketchDeformError(f"{name}: not a sketchdeform filter")   # check_params caught it


def _region(V, F, params):
    pre = sketch_bend_precomputation(V, F, _camera(params), _stroke(params, "reference"))
    vsel = pre.region.labels == REGION
    return FilterResult(quality=pre.vertex_parameters(), vertex_selection=vsel,
                        face_selection=vsel[F].all(axis=1),
                        log=[f"sketchdeform: region of {int(vsel.sum())} vertices"])


def morph_layer_name(fraction) -> str:
    """A morph frame's layer name: its percent of the bend, a decimal point written p
    (``morph_25``, ``morph_12p5``): MeshLab shows a layer's name up to its last dot."""
    return f"morph_{100 * float(fraction):g}".replace(".", "p")


def _morph(V, F, params):
    fr = _frames(params)
    pre = sketch_bend_precomputation(V, F, _camera(params), _stroke(params, "reference"))
    frames = pre.morph(_stroke(params, "target"), fr)
    return FilterResult(layers=[Layer(morph_layer_name(a), checked_result(U, "target"), F)
                                for a, U in zip(fr, frames, strict=True)])


def _live_window(V, F, params):
    """Open ``sketchdeform live`` on the mesh (unless the session exists and ``edit`` is off),
    then replay the session it saved."""
    path = _session_path(params, must_exist=False)
    camera = _camera(params) if params.get("camera") not in ("", None) else None
    log = []
    if _flag(params, "edit") or not path.is_file():
        with tempfile.TemporaryDirectory(prefix="sketchdeform-") as tmp:
            mesh = write_sdmesh(Path(tmp) / "mesh.sdmesh", V, F)
            start = str(path) if path.is_file() else str(mesh)
            cmd = [sys.executable, "-m", "sketchdeform", "live", start, "-o", str(path)]
            if path.is_file():
                cmd += ["--mesh", str(mesh)]
                if camera is not None:
                    log.append(f"sketchdeform: camera not used: the window goes on from "
                               f"{path.name} in its own camera")
            elif camera is not None:                # a new session, in the view given
                view = Path(tmp) / "camera.json"
                view.write_text(json.dumps(camera.to_dict()), encoding="utf-8")
                cmd += ["--camera", str(view), "--size", str(camera.width), str(camera.height)]
            env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
            done = subprocess.run(cmd, stderr=subprocess.PIPE, text=True, env=env)
            if done.returncode != 0:
                lines = done.stderr.strip().splitlines() or [f"exit {done.returncode}"]
                raise SketchDeformError(lines[-1].removeprefix("sketchdeform: error: "))
        if not path.is_file():
            raise SketchDeformError(f"session: the window closed without saving {path}; "
                                    f"draw an operation and quit with q")
    session = read_session(path)
    return _replayed(V, F, session.operations,
                     log=log + [f"sketchdeform: applied {len(session.operations)} "
                                f"operation(s) of {path}"])
