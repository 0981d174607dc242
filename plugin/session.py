"""Stroke sessions: read and write ../shared/spec/STROKES.md, version 1.

One reader serves the pymeshlab filters, the command line, the live session and the harness.
It checks everything the spec lists up front, so that a bad file is rejected before anything
is computed, with a message that names the key and the fix. Unknown keys are ignored (the
format may grow optional keys); the version and format name are checked.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .camera import Camera
from .errors import CameraError, SessionError, SplineError
from .spline import check_control_points

FORMAT = "sketchdeform-strokes"
VERSION = 1
OPERATION_TYPES = ("bend", "twist", "scale", "view")


@dataclass
class Operation:
    """One operation of a session, with the camera in effect when it was drawn.

    Attributes
    ----------
    type : str
        "bend", "twist", "scale" or "view".
    camera : Camera
        For "view", the new camera; otherwise the camera the strokes were drawn in.
    reference, target, amount : (k, 2) float arrays or None
        Raw screen strokes.
    partition : list of (2, 2) float arrays
        Cut lines (bend).
    turning_offset, speed, profile : (c, 2) float arrays or None
        Spline control points [s, F(s)].
    angle : float or None
        Twist angle in degrees.
    smooth, refine : bool
        Bend options (defaults true, false); twists take ``smooth`` too (an optional key
        this implementation adds, default true).
    raw : dict
        The operation as read (unknown keys kept, written back unchanged).
    """

    type: str
    camera: Camera
    reference: np.ndarray | None = None
    target: np.ndarray | None = None
    amount: np.ndarray | None = None
    partition: list = field(default_factory=list)
    turning_offset: np.ndarray | None = None
    speed: np.ndarray | None = None
    profile: np.ndarray | None = None
    angle: float | None = None
    smooth: bool = True
    refine: bool = False
    raw: dict = field(default_factory=dict)


@dataclass
class Session:
    """A stroke session.

    Attributes
    ----------
    mesh : str
        ``builtin:NAME`` or a path relative to the session file.
    camera : Camera
        The first camera.
    operations : list of Operation
    morph_operation : int or None
        Index of the bend operation to morph, if the session has a ``morph``.
    morph_frames : (f,) float array or None
    path : Path or None
        Where the session was read from (for relative mesh paths).
    """

    mesh: str
    camera: Camera
    operations: list
    morph_operation: int | None = None
    morph_frames: np.ndarray | None = None
    path: Path | None = None
    extra: dict = field(default_factory=dict)

    def mesh_path(self) -> str:
        """``mesh`` resolved: ``builtin:NAME`` as is, a path relative to the session file."""
        if self.mesh.startswith("builtin:"):
            return self.mesh
        p = Path(self.mesh)
        if not p.is_absolute() and self.path is not None:
            p = self.path.parent / p
        return str(p)

    def to_dict(self) -> dict:
        d = dict(self.extra)
        d.update({"format": FORMAT, "version": VERSION, "mesh": self.mesh,
                  "camera": self.camera.to_dict(),
                  "operations": [_operation_to_dict(op) for op in self.operations]})
        if self.morph_operation is not None:
            d["morph"] = {"operation": int(self.morph_operation),
                          "frames": [float(a) for a in self.morph_frames]}
        return d


# -- reading ---------------------------------------------------------------------------------

def read_session(path) -> Session:
    """Read and check a ``*.strokes.json`` file.

    Raises
    ------
    SessionError
        The file is missing, not JSON, or breaks the spec; the message names the key.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SessionError(f"{path}: no such session file; give the path of a *.strokes.json")
    except (OSError, UnicodeDecodeError) as e:
        raise SessionError(f"{path}: cannot read it as UTF-8 text ({e})")
    try:
        data = json.loads(text, parse_constant=_reject_constant)
    except _NonFinite as e:
        raise SessionError(f"{path}: contains {e.args[0]}; every number must be finite")
    except json.JSONDecodeError as e:
        raise SessionError(f"{path}: not valid JSON (line {e.lineno}, column {e.colno}: {e.msg})")
    s = session_from_dict(data, where=str(path))
    s.path = path
    return s


class _NonFinite(Exception):
    pass


def _reject_constant(name):
    raise _NonFinite(name)


def session_from_dict(data, where: str = "session") -> Session:
    """Check a decoded session and build a :class:`Session`."""
    if not isinstance(data, dict):
        raise SessionError(f"{where}: the top level must be a JSON object")
    _check_finite(data, "")
    fmt = data.get("format")
    if fmt != FORMAT:
        raise SessionError(f'format: expected "{FORMAT}", got {fmt!r}; is this a stroke session?')
    version = data.get("version")
    if version != VERSION:
        raise SessionError(f"version: this sketchdeform reads version {VERSION}, the file says "
                           f"{version!r}; upgrade sketchdeform or write version {VERSION}")
    mesh = data.get("mesh")
    if not isinstance(mesh, str) or not mesh:
        raise SessionError('mesh: required, a string: "builtin:NAME" or a path relative to the '
                           "session file")
    if "camera" not in data:
        raise SessionError("camera: required (pinhole intrinsic/extrinsic or eye/target/up/fov_y, "
                           "plus width and height)")
    camera = parse_camera(data["camera"], "camera")
    ops_raw = data.get("operations")
    if not isinstance(ops_raw, list):
        raise SessionError("operations: required, a list of operations")
    ops = []
    cam = camera
    for i, o in enumerate(ops_raw):
        op = _parse_operation(o, f"operations[{i}]", cam)
        if op.type == "view":
            cam = op.camera
        ops.append(op)
    morph_op = morph_frames = None
    if "morph" in data and data["morph"] is not None:
        m = data["morph"]
        if not isinstance(m, dict):
            raise SessionError("morph: must be an object with operation and frames")
        k = m.get("operation")
        if not isinstance(k, int) or isinstance(k, bool) or not 0 <= k < len(ops):
            raise SessionError(f"morph.operation: must be the index of an operation "
                               f"(0..{len(ops) - 1}), got {k!r}")
        if ops[k].type != "bend":
            raise SessionError(f"morph.operation: operation {k} is a {ops[k].type!r}, not a "
                               f"'bend'; name the index of a bend")
        fr = m.get("frames", [0.0, 0.25, 0.5, 0.75, 1.0])
        if (not isinstance(fr, list) or not fr or
                not all(_is_number(a) for a in fr)):
            raise SessionError("morph.frames: must be a non-empty list of numbers in [0, 1]")
        morph_frames = np.asarray(fr, dtype=np.float64)
        if np.any(morph_frames < 0) or np.any(morph_frames > 1):
            raise SessionError("morph.frames: fractions must lie in [0, 1] (0 the input, 1 the "
                               "full bend)")
        morph_op = k
    known = {"format", "version", "mesh", "camera", "operations", "morph"}
    extra = {k: v for k, v in data.items() if k not in known}
    return Session(mesh, camera, ops, morph_op, morph_frames, None, extra)


def parse_camera(c, key="camera") -> Camera:
    """A :class:`Camera` from either form of the spec's ``camera`` object."""
    if not isinstance(c, dict):
        raise SessionError(f"{key}: must be an object")
    for k in ("width", "height"):
        v = c.get(k)
        if not isinstance(v, int) or isinstance(v, bool) or v <= 0:
            raise SessionError(f"{key}.{k}: required, a positive integer number of pixels")
    try:
        if "intrinsic" in c or "extrinsic" in c:
            K = _matrix(c.get("intrinsic"), (3, 3), f"{key}.intrinsic")
            E = _matrix(c.get("extrinsic"), (4, 4), f"{key}.extrinsic")
            return Camera(c["width"], c["height"], K, E)
        if all(k in c for k in ("eye", "target", "up", "fov_y")):
            for k in ("eye", "target", "up"):
                _matrix(c[k], (3,), f"{key}.{k}")
            if not _is_number(c["fov_y"]):
                raise SessionError(f"{key}.fov_y: must be a number of degrees")
            return Camera.look_at(c["width"], c["height"], c["eye"], c["target"], c["up"],
                                  c["fov_y"])
    except CameraError as e:
        raise SessionError(f"{key}: {e}") from None
    raise SessionError(f"{key}: give either intrinsic and extrinsic (pinhole form) or eye, target, "
                       f"up and fov_y (look-at form)")


def _parse_operation(o, key, camera) -> Operation:
    if not isinstance(o, dict):
        raise SessionError(f"{key}: each operation must be an object with a 'type'")
    t = o.get("type")
    if t not in OPERATION_TYPES:
        raise SessionError(f"{key}.type: unknown operation type {t!r}; use one of "
                           f"{', '.join(OPERATION_TYPES)}")
    if t == "view":
        if "camera" not in o:
            raise SessionError(f"{key}.camera: a 'view' operation needs a camera")
        return Operation("view", parse_camera(o["camera"], f"{key}.camera"), raw=o)
    op = Operation(t, camera, raw=o)
    op.reference = stroke_points(o.get("reference"), f"{key}.reference")
    if t == "bend":
        op.target = stroke_points(o.get("target"), f"{key}.target")
        op.partition = parse_partition(o.get("partition", []), f"{key}.partition")
        op.turning_offset = spline_points(o.get("turning_offset"), f"{key}.turning_offset")
        op.smooth = _flag(o, "smooth", True, key)
        op.refine = _flag(o, "refine", False, key)
    elif t == "twist":
        has_angle, has_amount = "angle" in o, "amount" in o
        if has_angle == has_amount:
            raise SessionError(f"{key}: a twist needs exactly one of 'angle' (degrees) or "
                               f"'amount' (a stroke, one degree per pixel)")
        if has_angle:
            if not _is_number(o["angle"]):
                raise SessionError(f"{key}.angle: must be a number of degrees")
            op.angle = float(o["angle"])
        else:
            op.amount = stroke_points(o["amount"], f"{key}.amount")
        op.speed = spline_points(o.get("speed"), f"{key}.speed")
        op.smooth = _flag(o, "smooth", True, key)       # optional key (an extension)
    elif t == "scale":
        op.profile = spline_points(o.get("profile"), f"{key}.profile")
    return op


def parse_partition(part, key) -> list:
    """Cut lines: a list of lines, each exactly two distinct [x, y] screen points."""
    if not isinstance(part, list):
        raise SessionError(f"{key}: must be a list of cut lines, each two screen points")
    out = []
    for j, line in enumerate(part):
        pts = stroke_points(line, f"{key}[{j}]")
        if len(pts) != 2:
            raise SessionError(f"{key}[{j}]: a cut line is exactly two screen points, got "
                               f"{len(pts)}")
        out.append(pts)
    return out


def stroke_points(v, key) -> np.ndarray:
    """A raw stroke: a list of [x, y] pixels with at least two distinct points."""
    if v is None:
        raise SessionError(f"{key}: required, a list of [x, y] screen points")
    P = _point_list(v, key)
    if len(P) < 2 or not np.any(np.abs(P - P[0]).max(axis=1) > 0):
        raise SessionError(f"{key}: a stroke needs at least two distinct points, got "
                           f"{len(np.unique(P, axis=0)) if len(P) else 0}; draw a longer stroke")
    return P


def spline_points(v, key) -> np.ndarray | None:
    """Spline control points [s, F(s)]: s strictly increasing, in [0, 1]."""
    if v is None:
        return None
    P = _point_list(v, key, what="[s, F(s)] control points")
    try:
        return check_control_points(P, key)
    except SplineError as e:
        raise SessionError(str(e)) from None


def _point_list(v, key, what="[x, y] screen points"):
    if not isinstance(v, list) or not all(
            isinstance(p, list) and len(p) == 2 and all(_is_number(x) for x in p) for p in v):
        raise SessionError(f"{key}: must be a list of {what} (pairs of numbers)")
    return np.asarray(v, dtype=np.float64).reshape(-1, 2)


def _matrix(v, shape, key):
    try:
        A = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        A = None
    if A is None or A.shape != shape or v is None:
        raise SessionError(f"{key}: must be a {' x '.join(map(str, shape))} array of numbers")
    if not np.all(np.isfinite(A)):
        raise SessionError(f"{key}: contains NaN or infinite numbers; give finite values")
    return A


def _flag(o, name, default, key):
    v = o.get(name, default)
    if not isinstance(v, bool):
        raise SessionError(f"{key}.{name}: must be true or false")
    return v


def _is_number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _check_finite(v, key):
    """NaN or infinity anywhere (from a dict built in Python; the file reader catches them in
    the text already)."""
    if isinstance(v, float) and not math.isfinite(v):
        raise SessionError(f"{key or 'session'}: NaN or infinite number; every number must be "
                           f"finite")
    if isinstance(v, dict):
        for k, x in v.items():
            _check_finite(x, f"{key}.{k}" if key else str(k))
    elif isinstance(v, list):
        for i, x in enumerate(v):
            _check_finite(x, f"{key}[{i}]")


# -- writing ---------------------------------------------------------------------------------

def _operation_to_dict(op: Operation) -> dict:
    d = dict(op.raw)
    d["type"] = op.type
    if op.type == "view":
        d["camera"] = op.camera.to_dict()
        return d
    d["reference"] = op.reference.tolist()
    if op.type == "bend":
        d["target"] = op.target.tolist()
        if op.partition:
            d["partition"] = [p.tolist() for p in op.partition]
        if op.turning_offset is not None:
            d["turning_offset"] = op.turning_offset.tolist()
        d["smooth"] = bool(op.smooth)
        d["refine"] = bool(op.refine)
    elif op.type == "twist":
        if op.angle is not None:
            d["angle"] = op.angle
        else:
            d["amount"] = op.amount.tolist()
        if op.speed is not None:
            d["speed"] = op.speed.tolist()
        d["smooth"] = bool(op.smooth)
    elif op.type == "scale" and op.profile is not None:
        d["profile"] = op.profile.tolist()
    return d


def write_session(session: Session, path) -> Path:
    """Write ``session`` as JSON to ``path`` (atomically: a temporary file, then a rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(session.to_dict(), indent=1) + "\n", encoding="utf-8")
    tmp.replace(path)
    return path
