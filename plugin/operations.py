"""The operations of a stroke session (../shared/spec/STROKES.md), one frozen class per type.

Each class holds its strokes and options as checked values, reads itself from a session's
JSON object (:meth:`from_dict`), writes itself back (:meth:`to_dict`, unknown keys kept) and
checks its own rules on construction, so the session reader, the MeshLab filters, the live
controller and the views build and read the same records. ``sketch.apply_operation``
dispatches on the class. Adding an operation is: a class here, an entry in
:data:`OPERATION_TYPES`, an arm in ``apply_operation``.

Errors name the key: a rule broken by a constructor names the field (``angle: ...``);
:meth:`from_dict` puts the operation's key in front (``operations[1].angle: ...``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, Union

import numpy as np

from .camera import Camera, from_open3d, from_open3d_view
from .errors import CameraError, SessionError, SplineError
from .spline import check_control_points
from .stroke import stroke_problem

#: Twists beyond this many degrees are refused (a hundred turns).
MAX_TWIST_DEGREES = 36000.0

#: The largest image side a camera may have, in pixels.
MAX_IMAGE_PX = 16384

#: Stroke points may lie this many image sizes outside the image (a stroke begun beside the
#: view is fine; a sample at 1e300 is not a stroke).
SCREEN_MARGIN = 1.0


def on_screen(P, camera: Camera, key) -> None:
    """Refuse a stroke with points farther than ``SCREEN_MARGIN`` image sizes outside the
    camera's image: its rays mean nothing, and the cull's cost follows the stroke's extent."""
    if P is None or not len(P):
        return
    W, H = camera.width, camera.height
    lo = np.array([-SCREEN_MARGIN * W, -SCREEN_MARGIN * H])
    hi = np.array([(1 + SCREEN_MARGIN) * W, (1 + SCREEN_MARGIN) * H])
    bad = np.flatnonzero(~np.all((P >= lo) & (P <= hi), axis=1))
    if len(bad):
        i = int(bad[0])
        raise SessionError(f"{key}: point {i} {P[i].tolist()} lies far outside the {W} x {H} "
                           f"image; strokes are pixels of the camera's image (x 0..{W}, y "
                           f"0..{H})")


# -- values ------------------------------------------------------------------------------------

def is_number(x) -> bool:
    """A finite JSON number that a float holds (booleans are not numbers; neither is an
    integer too large for a float)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    try:
        return math.isfinite(x)
    except OverflowError:                # an int beyond the float range
        return False


def point_list(v, key, what="[x, y] screen points") -> np.ndarray:
    """(k, 2) float array from a JSON list of number pairs."""
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if not isinstance(v, list) or not all(
            isinstance(p, list) and len(p) == 2 and all(is_number(x) for x in p) for p in v):
        raise SessionError(f"{key}: must be a list of {what} (pairs of numbers)")
    return np.asarray(v, dtype=np.float64).reshape(-1, 2)


def stroke_points(v, key) -> np.ndarray:
    """A raw stroke: a list of [x, y] pixels that ``stroke.stroke_problem`` accepts (the rule
    the stroke filter applies too)."""
    if v is None:
        raise SessionError(f"{key}: required, a list of [x, y] screen points")
    P = point_list(v, key)
    problem = stroke_problem(P)
    if problem is not None:
        raise SessionError(f"{key}: {problem}")
    return P


def spline_points(v, key) -> np.ndarray | None:
    """Spline control points [s, F(s)]: s strictly increasing, in [0, 1]."""
    if v is None:
        return None
    P = point_list(v, key, what="[s, F(s)] control points")
    try:
        return check_control_points(P, key)
    except SplineError as e:
        raise SessionError(str(e)) from None


def parse_partition(part, key) -> tuple:
    """Cut lines: a list of lines, each exactly two distinct [x, y] screen points."""
    if isinstance(part, np.ndarray):
        part = part.tolist()
    if not isinstance(part, (list, tuple)):
        raise SessionError(f"{key}: must be a list of cut lines, each two screen points")
    out = []
    for j, line in enumerate(part):
        pts = stroke_points(line, f"{key}[{j}]")
        if len(pts) != 2:
            raise SessionError(f"{key}[{j}]: a cut line is exactly two screen points, got "
                               f"{len(pts)}")
        out.append(pts)
    return tuple(out)


def flag(v, key) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise SessionError(f"{key}: must be true or false")
    return bool(v)


def _matrix(v, shape, key):
    try:
        A = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        A = None
    if A is None or A.shape != shape or v is None or _has_bool(v):
        raise SessionError(f"{key}: must be a {' x '.join(map(str, shape))} array of numbers")
    if not np.all(np.isfinite(A)):
        raise SessionError(f"{key}: contains NaN or infinite numbers; give finite values")
    return A


def _has_bool(v):
    if isinstance(v, (list, tuple)):
        return any(_has_bool(x) for x in v)
    return isinstance(v, (bool, str))


def parse_camera(c, key="camera", size=None) -> Camera:
    """A :class:`Camera` from any form of the spec's ``camera`` object: look-at, pinhole, and
    the two Open3D forms (``PinholeCameraParameters`` and a ``ViewTrajectory`` view).

    ``size`` ``(width, height)`` stands in for missing ``width`` and ``height`` (the command
    line's ``--size``; an Open3D view does not record its window's size).
    """
    if isinstance(c, Camera):
        return c
    if not isinstance(c, dict):
        raise SessionError(f"{key}: must be an object")
    if c.get("class_name") == "PinholeCameraParameters":
        return _open3d_camera(c, key)
    if size is not None:
        c = {"width": size[0], "height": size[1], **c}
    if c.get("class_name") == "ViewTrajectory" or "front" in c or "lookat" in c:
        return _open3d_view(c, key)
    _check_size(c, key)
    try:
        if "intrinsic" in c or "extrinsic" in c:
            K = _matrix(c.get("intrinsic"), (3, 3), f"{key}.intrinsic")
            E = _matrix(c.get("extrinsic"), (4, 4), f"{key}.extrinsic")
            return Camera(c["width"], c["height"], K, E)
        if all(k in c for k in ("eye", "target", "up", "fov_y")):
            for k in ("eye", "target", "up"):
                _matrix(c[k], (3,), f"{key}.{k}")
            if not is_number(c["fov_y"]):
                raise SessionError(f"{key}.fov_y: must be a number of degrees")
            return Camera.look_at(c["width"], c["height"], c["eye"], c["target"], c["up"],
                                  c["fov_y"])
    except CameraError as e:
        raise SessionError(f"{key}: {e}") from None
    raise SessionError(f"{key}: give either intrinsic and extrinsic (pinhole form) or eye, target, "
                       f"up and fov_y (look-at form)")


#: What a missing or bad width / height is ({k}: the key, {max}: MAX_IMAGE_PX).
_SIZE = "required, a positive integer number of pixels (at most {max})"


def _check_size(c, key, what=_SIZE):
    """``c["width"]`` and ``c["height"]``: integers from 1 to MAX_IMAGE_PX, or one line naming
    the key and saying ``what`` it must be."""
    for k in ("width", "height"):
        v = c.get(k)
        if not isinstance(v, int) or isinstance(v, bool) or not 0 < v <= MAX_IMAGE_PX:
            raise SessionError(f"{key}.{k}: " + what.format(k=k, max=MAX_IMAGE_PX))


def _open3d_camera(c, key) -> Camera:
    """The JSON ``open3d.io.write_pinhole_camera_parameters`` writes: ``intrinsic`` with
    ``width``, ``height`` and a column-major ``intrinsic_matrix`` (pixel-centre convention),
    a column-major ``extrinsic``."""
    intr = c.get("intrinsic")
    if not isinstance(intr, dict):
        raise SessionError(f"{key}.intrinsic: an Open3D camera needs an intrinsic object with "
                           f"width, height and intrinsic_matrix")
    _check_size(intr, f"{key}.intrinsic")
    K = _matrix(intr.get("intrinsic_matrix"), (9,), f"{key}.intrinsic.intrinsic_matrix")
    E = _matrix(c.get("extrinsic"), (16,), f"{key}.extrinsic")
    try:
        return from_open3d(intr["width"], intr["height"], K.reshape(3, 3).T,
                           E.reshape(4, 4).T)                    # column-major in the file
    except CameraError as e:
        raise SessionError(f"{key}: {e}") from None


#: The keys of one Open3D view (an entry of a ``ViewTrajectory``'s ``trajectory``).
OPEN3D_VIEW_KEYS = ("front", "lookat", "up", "zoom", "field_of_view", "boundingbox_min",
                    "boundingbox_max")


def _open3d_view(c, key) -> Camera:
    """The view JSON Open3D's legacy Visualizer copies (Ctrl+C): a ``ViewTrajectory`` with one
    view, or that view alone, plus the window's ``width`` and ``height`` (not in the file)."""
    _check_size(c, key, "an Open3D view does not record its window's size; add {k} (the "
                        "window's, a positive integer number of pixels, at most {max})")
    view, where = c, key
    if c.get("class_name") == "ViewTrajectory":
        t = c.get("trajectory")
        if not isinstance(t, list) or len(t) != 1 or not isinstance(t[0], dict):
            raise SessionError(f"{key}.trajectory: give exactly one view (Open3D's copied view "
                               f"holds one); a trajectory of several is not a camera")
        view, where = t[0], f"{key}.trajectory[0]"
    for k in OPEN3D_VIEW_KEYS:
        if k not in view:
            raise SessionError(f"{where}.{k}: required in an Open3D view (copy the view again "
                               f"with Ctrl+C in Open3D's window)")
    for k in ("zoom", "field_of_view"):
        if not is_number(view[k]):
            raise SessionError(f"{where}.{k}: must be a number")
    vecs = {k: _matrix(view[k], (3,), f"{where}.{k}") for k in OPEN3D_VIEW_KEYS
            if k not in ("zoom", "field_of_view")}
    try:
        return from_open3d_view(c["width"], c["height"], vecs["front"], vecs["lookat"],
                                vecs["up"], view["zoom"], view["field_of_view"],
                                vecs["boundingbox_min"], vecs["boundingbox_max"])
    except CameraError as e:
        raise SessionError(f"{where}: {e}") from None


def _frozen(a):
    """A read-only float64 copy (the records are values: nobody may edit them in place)."""
    if a is None:
        return None
    a = np.array(a, dtype=np.float64)
    a.flags.writeable = False
    return a


def field_key(key: str, name: str) -> str:
    """The name of an operation's field in messages: ``operations[0].target``, or just
    ``target`` where the operation has no key of its own (a filter's parameters)."""
    return f"{key}.{name}" if key else name


def _keyed(key, fn, *args):
    """Run a constructor, putting the operation's key (if it has one) in front of the field
    it names."""
    try:
        return fn(*args)
    except SessionError as e:
        msg = str(e)
        if not key:
            raise
        raise SessionError(f"{key}.{msg}" if msg[:1].isalpha() else f"{key}{msg}") from None


# -- the operations ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Bend:
    """Bend (paper 5.1): the region under ``reference`` bends the way it would bend into
    ``target``.

    Attributes
    ----------
    camera : Camera
        The camera the strokes were drawn in.
    reference, target : (k, 2) float arrays
        Raw screen strokes.
    partition : tuple of (2, 2) float arrays
        Cut lines (paper 4.2.1): each part they cut off the region moves rigidly.
    turning_offset : (c, 2) float array or None
        Spline control points [s, F(s)] offsetting the target's turning angles (5.3).
    smooth, refine : bool
        Smoothing (5.4, default on) and adaptive refinement (5.5, default off).
    extra : dict
        Keys of the JSON object this implementation does not know (written back unchanged).
    """

    type: ClassVar[str] = "bend"
    camera: Camera
    reference: np.ndarray
    target: np.ndarray
    partition: tuple = ()
    turning_offset: np.ndarray | None = None
    smooth: bool = True
    refine: bool = False
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "reference", _frozen(stroke_points(self.reference, "reference")))
        object.__setattr__(self, "target", _frozen(stroke_points(self.target, "target")))
        object.__setattr__(self, "partition", tuple(
            _frozen(p) for p in parse_partition(self.partition, "partition")))
        object.__setattr__(self, "turning_offset",
                           _frozen(spline_points(_list(self.turning_offset), "turning_offset")))
        object.__setattr__(self, "smooth", flag(self.smooth, "smooth"))
        object.__setattr__(self, "refine", flag(self.refine, "refine"))
        on_screen(self.reference, self.camera, "reference")
        on_screen(self.target, self.camera, "target")
        for j, line in enumerate(self.partition):
            on_screen(line, self.camera, f"partition[{j}]")

    @classmethod
    def from_dict(cls, o: dict, key: str, camera: Camera) -> "Bend":
        return _keyed(key, lambda: cls(
            camera, _required(o, "reference"), _required(o, "target"), o.get("partition", []),
            o.get("turning_offset"), o.get("smooth", True), o.get("refine", False),
            _unknown(o, cls)))

    def to_dict(self) -> dict:
        d = {**self.extra, "type": self.type, "reference": self.reference.tolist(),
             "target": self.target.tolist()}
        if self.partition:
            d["partition"] = [p.tolist() for p in self.partition]
        if self.turning_offset is not None:
            d["turning_offset"] = self.turning_offset.tolist()
        d["smooth"] = self.smooth
        d["refine"] = self.refine
        return d


@dataclass(frozen=True)
class Twist:
    """Twist (paper 5.2) about the axis inside the model under ``reference``, by ``angle``
    degrees or by the ``amount`` stroke (one degree per pixel, positive rightwards): exactly
    one of the two. ``speed`` ([s, F(s)] control points): theta(s) = F(s) theta_max.
    ``smooth`` (an optional key this implementation adds, default true) smooths the angle."""

    type: ClassVar[str] = "twist"
    camera: Camera
    reference: np.ndarray
    angle: float | None = None
    amount: np.ndarray | None = None
    speed: np.ndarray | None = None
    smooth: bool = True
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        if (self.angle is None) == (self.amount is None):
            raise SessionError("angle: a twist needs exactly one of 'angle' (degrees) or "
                               "'amount' (a stroke, one degree per pixel)")
        object.__setattr__(self, "reference", _frozen(stroke_points(self.reference, "reference")))
        if self.angle is not None:
            if not is_number(self.angle) and not isinstance(self.angle, np.floating):
                raise SessionError(f"angle: must be a finite number of degrees, got "
                                   f"{self.angle!r}")
            if not abs(float(self.angle)) <= MAX_TWIST_DEGREES:
                raise SessionError(f"angle: {self.angle!r} degrees is beyond "
                                   f"+-{MAX_TWIST_DEGREES:g} (a hundred turns); give a smaller "
                                   f"angle")
            object.__setattr__(self, "angle", float(self.angle))
        else:
            object.__setattr__(self, "amount", _frozen(stroke_points(self.amount, "amount")))
        object.__setattr__(self, "speed", _frozen(spline_points(_list(self.speed), "speed")))
        object.__setattr__(self, "smooth", flag(self.smooth, "smooth"))
        on_screen(self.reference, self.camera, "reference")
        on_screen(self.amount, self.camera, "amount")

    @classmethod
    def from_dict(cls, o: dict, key: str, camera: Camera) -> "Twist":
        if ("angle" in o) == ("amount" in o):
            raise SessionError(f"{key or 'angle'}: a twist needs exactly one of 'angle' "
                               f"(degrees) or 'amount' (a stroke, one degree per pixel)")
        if "amount" in o and o["amount"] is None:
            raise SessionError(f"{field_key(key, 'amount')}: required, a list of [x, y] screen "
                               f"points")
        return _keyed(key, lambda: cls(
            camera, _required(o, "reference"), o.get("angle"), o.get("amount"), o.get("speed"),
            o.get("smooth", True), _unknown(o, cls)))

    def to_dict(self) -> dict:
        d = {**self.extra, "type": self.type, "reference": self.reference.tolist()}
        if self.amount is None:
            d["angle"] = self.angle
        else:
            d["amount"] = self.amount.tolist()
        if self.speed is not None:
            d["speed"] = self.speed.tolist()
        d["smooth"] = self.smooth
        return d


@dataclass(frozen=True)
class Scale:
    """Local scale (paper 5.3): offsets from the axis under ``reference`` scaled by the
    spline ``profile`` ([s, F(s)] control points; constant 1 when absent). ``smooth`` (an
    optional key this implementation adds) smooths F - 1 over the region (paper 5.4), so a
    profile that starts away from 1 or changes fast leaves no ridge; absent in a file it is
    false, as the format's scale has always been, and it is written only when true."""

    type: ClassVar[str] = "scale"
    camera: Camera
    reference: np.ndarray
    profile: np.ndarray | None = None
    smooth: bool = False
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "reference", _frozen(stroke_points(self.reference, "reference")))
        object.__setattr__(self, "profile", _frozen(spline_points(_list(self.profile), "profile")))
        object.__setattr__(self, "smooth", flag(self.smooth, "smooth"))
        on_screen(self.reference, self.camera, "reference")

    @classmethod
    def from_dict(cls, o: dict, key: str, camera: Camera) -> "Scale":
        return _keyed(key, lambda: cls(camera, _required(o, "reference"), o.get("profile"),
                                       o.get("smooth", False), _unknown(o, cls)))

    def to_dict(self) -> dict:
        d = {**self.extra, "type": self.type, "reference": self.reference.tolist()}
        if self.profile is not None:
            d["profile"] = self.profile.tolist()
        if self.smooth:
            d["smooth"] = True
        return d


@dataclass(frozen=True)
class View:
    """A change of view: later operations were drawn in ``camera``."""

    type: ClassVar[str] = "view"
    camera: Camera
    extra: dict = field(default_factory=dict, compare=False)

    @classmethod
    def from_dict(cls, o: dict, key: str, camera: Camera) -> "View":
        if "camera" not in o:
            raise SessionError(f"{key}.camera: a 'view' operation needs a camera")
        return cls(parse_camera(o["camera"], f"{key}.camera"), _unknown(o, cls))

    def to_dict(self) -> dict:
        return {**self.extra, "type": self.type, "camera": self.camera.to_dict()}


Operation = Union[Bend, Twist, Scale, View]

#: The session's ``type`` names and their classes.
OPERATION_TYPES = {cls.type: cls for cls in (Bend, Twist, Scale, View)}

_KNOWN = {Bend: {"reference", "target", "partition", "turning_offset", "smooth", "refine"},
          Twist: {"reference", "angle", "amount", "speed", "smooth"},
          Scale: {"reference", "profile", "smooth"}, View: {"camera"}}


def _unknown(o, cls) -> dict:
    return {k: v for k, v in o.items() if k != "type" and k not in _KNOWN[cls]}


def _required(o, name):
    v = o.get(name)
    if v is None:
        raise SessionError(f"{name}: required, a list of [x, y] screen points")
    return v


def _list(v):
    return v.tolist() if isinstance(v, np.ndarray) else v


def operation_from_dict(o, key: str, camera: Camera) -> Operation:
    """The operation a session's JSON object describes (``camera``: the one in effect): the
    one validator every face's transport goes through once. ``key`` names the operation in
    messages (``operations[2]``); empty where the fields are a filter's parameters, which
    messages name bare (``target: ...``)."""
    if not isinstance(o, dict):
        raise SessionError(f"{key}: each operation must be an object with a 'type'")
    t = o.get("type")
    if not isinstance(t, str) or t not in OPERATION_TYPES:
        raise SessionError(f"{key}.type: unknown operation type {t!r}; use one of "
                           f"{', '.join(OPERATION_TYPES)}")
    return OPERATION_TYPES[t].from_dict(o, key, camera)
