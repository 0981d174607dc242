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
from .errors import SessionError
from .files import write_text
from .operations import (  # noqa: F401
    OPERATION_TYPES,
    Bend,
    Operation,
    Scale,
    Twist,
    View,
    is_number,
    operation_from_dict,
    parse_camera,
    parse_partition,
    spline_points,
    stroke_points,
)

FORMAT = "sketchdeform-strokes"
VERSION = 1


@dataclass
class Session:
    """A stroke session.

    Attributes
    ----------
    mesh : str
        ``builtin:NAME`` or a path relative to the session file.
    camera : Camera
        The first camera.
    operations : list of operations.Bend, Twist, Scale or View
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
                  "operations": [op.to_dict() for op in self.operations]})
        if self.morph_operation is not None and self.morph_frames is not None:
            d["morph"] = {"operation": int(self.morph_operation),
                          "frames": [float(a) for a in self.morph_frames]}
        return d


# -- reading ---------------------------------------------------------------------------------

#: A session's morph frames where its ``morph`` names none (spec/STROKES.md): 0, 0.25 .. 1.
MORPH_FRAMES = (0.0, 0.25, 0.5, 0.75, 1.0)

#: The largest session file read (bytes): a recorded session of a long live sitting is a few
#: MB; more is not a session (``/dev/zero``, a mesh given by mistake) and is refused unread.
MAX_SESSION_BYTES = 256 * 1024 * 1024


def read_text_file(path, what: str = "session", limit: int = MAX_SESSION_BYTES) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes. A FIFO, a device or a
    socket is refused before it is opened for reading (it could block for ever or never end),
    and so is a larger file.

    Raises
    ------
    SessionError
        Not a regular file, or too large; the message says what to give instead.
    FileNotFoundError, OSError, UnicodeDecodeError
        As reading it raises them.
    """
    import stat
    path = Path(path)
    st = path.stat()
    if not stat.S_ISREG(st.st_mode):
        stdin = " (or - for standard input)" if what == "session" else ""
        raise SessionError(f"{path}: not a regular file (a pipe, a device or a socket); give "
                           f"a {what} file saved on disk{stdin}")
    if st.st_size > limit:
        raise SessionError(f"{path}: {st.st_size} bytes, more than a {what} file holds "
                           f"(at most {limit}); give the {what} file itself")
    with open(path, "rb") as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise SessionError(f"{path}: more than {limit} bytes, more than a {what} file holds; "
                           f"give the {what} file itself")
    return data.decode("utf-8")


def read_session(path) -> Session:
    """Read and check a ``*.strokes.json`` file.

    Raises
    ------
    SessionError
        The file is missing, not JSON, or breaks the spec; the message names the key.
    """
    path = Path(path)
    try:
        text = read_text_file(path, "session")
    except FileNotFoundError:
        raise SessionError(f"{path}: no such session file; give the path of a "
                           f"*.strokes.json") from None
    except (OSError, UnicodeDecodeError) as e:
        raise SessionError(f"{path}: cannot read it as UTF-8 text ({e})") from None
    try:
        data = json.loads(text, parse_constant=_reject_constant)
        return _from_file(data, path)
    except RecursionError:
        raise SessionError(f"{path}: nested too deeply to be a stroke session (see the "
                           f"format: an object of operations, each a few lists deep)") from None
    except _NonFinite as e:
        raise SessionError(f"{path}: contains {e.args[0]}; every number must be finite") from None
    except json.JSONDecodeError as e:
        raise SessionError(f"{path}: not valid JSON (line {e.lineno}, column {e.colno}: "
                           f"{e.msg})") from None
    except ValueError as e:              # e.g. an integer of more digits than Python reads
        raise SessionError(f"{path}: not a stroke session ({e})") from None


def _from_file(data, path) -> Session:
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
    if not isinstance(version, int) or isinstance(version, bool) or version != VERSION:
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
        op = operation_from_dict(o, f"operations[{i}]", cam)
        if isinstance(op, View):
            cam = op.camera
        ops.append(op)
    morph_op = morph_frames = None
    if "morph" in data and data["morph"] is not None:
        m = data["morph"]
        if not isinstance(m, dict):
            raise SessionError("morph: must be an object with operation and frames")
        k = m.get("operation")
        if not ops:
            raise SessionError("morph: the session has no operations to morph; remove 'morph' "
                               "or add a bend")
        if not isinstance(k, int) or isinstance(k, bool) or not 0 <= k < len(ops):
            raise SessionError(f"morph.operation: must be the index of an operation "
                               f"(0..{len(ops) - 1}), got {k!r}")
        if not isinstance(ops[k], Bend):
            raise SessionError(f"morph.operation: operation {k} is a {ops[k].type!r}, not a "
                               f"'bend'; name the index of a bend")
        fr = m.get("frames", list(MORPH_FRAMES))
        if (not isinstance(fr, list) or not fr or
                not all(is_number(a) for a in fr)):
            raise SessionError("morph.frames: must be a non-empty list of numbers in [0, 1]")
        morph_frames = np.asarray(fr, dtype=np.float64)
        if np.any(morph_frames < 0) or np.any(morph_frames > 1):
            raise SessionError("morph.frames: fractions must lie in [0, 1] (0 the input, 1 the "
                               "full bend)")
        morph_op = k
    known = {"format", "version", "mesh", "camera", "operations", "morph"}
    extra = {k: v for k, v in data.items() if k not in known}
    return Session(mesh, camera, ops, morph_op, morph_frames, None, extra)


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

def write_session(session: Session, path) -> Path:
    """Write ``session`` as JSON to ``path`` (atomically, with the umask's permissions:
    ``files.atomic_write``; a reader sees the old file or the new one, and concurrent
    writers never collide)."""
    return write_text(path, json.dumps(session.to_dict(), indent=1) + "\n")
