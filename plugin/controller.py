"""The live sketching session's logic, apart from any window (Open3D or otherwise).

A ``LiveController`` takes pointer events at pixel coordinates (press / move / release,
scroll) and key names, keeps the mesh, the camera, the operations drawn so far (with undo and
redo) and writes them as a stroke session. Every operation goes through
``sketch.apply_operation``, the code path ``sketchdeform apply`` replays, so a saved session
gives exactly the vertices the window showed.

Modes (keys): navigate (n: drag to orbit, right-drag or shift-drag to pan, scroll to zoom),
bend (b: a reference stroke, then a target stroke), twist (t: an axis stroke inside the model,
then an amount stroke, one degree per pixel), scale (c: an axis stroke, then a stroke whose
horizontal extent sets the bulge at the middle of the axis: +1 % per pixel to the right),
partition (p: two-point cut lines for the next bend; each part they cut off the region
moves rigidly, paper 4.2.1). Refinement of bends on / off (f),
undo (u or z), redo (r or y), save (s), cancel the stroke in progress (Esc), key map (h),
quit (q).
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .camera import Camera, framing_camera
from .errors import SketchDeformError
from .operations import Bend, Scale, Twist, View
from .region_of_interest import REGION, RIGID
from .session import Session, write_session
from .sketch import apply_operation, sketch_axis_precomputation, sketch_bend_precomputation
from .topology import AdjacencyCache

MODES = ("navigate", "bend", "twist", "scale", "partition")

#: Every key: its action (a mode, or a command) and what the key map says of it. The
#: controller dispatches on this table and the live window registers its keys from it.
KEY_BINDINGS = {
    "n": ("navigate", "navigate (drag orbit, right/shift-drag pan, scroll zoom)"),
    "b": ("bend", "bend"),
    "t": ("twist", "twist"),
    "c": ("scale", "scale"),
    "p": ("partition", "cut lines for the next bend"),
    "f": ("toggle_refine", "refine bends on/off"),
    "u": ("undo", "undo"), "z": ("undo", "undo"),
    "r": ("redo", "redo"), "y": ("redo", "redo"),
    "s": ("save", "save"),
    "escape": ("cancel", "cancel the stroke"),
    "h": ("help", "this key map"),
    "q": ("quit", "quit (saves)"),
}


def key_map() -> str:
    """The key map, from :data:`KEY_BINDINGS` (keys of one action together)."""
    seen: dict = {}
    for key, (_, text) in KEY_BINDINGS.items():
        seen.setdefault(text, []).append("Esc" if key == "escape" else key)
    return "keys: " + " | ".join(f"{'/'.join(keys)} {text}" for text, keys in seen.items())


KEY_MAP = key_map()

#: Orbit speed (radians per pixel) and zoom factor per scroll step.
ORBIT_RAD_PER_PX = 0.01
ZOOM_PER_STEP = 0.9


@dataclass
class Step:
    """One undoable step: the operations it added to the session (a "view" when the camera
    moved since the last one, then the operation) and the mesh after it."""

    ops: list
    U: np.ndarray
    F: np.ndarray


@dataclass
class Pending:
    """A first stroke (reference or axis) waiting for its second stroke."""

    type: str
    reference: np.ndarray
    camera: Camera
    pre: object
    s: np.ndarray | None = None                  # per-vertex colour value (nan: static)


class LiveController:
    """State and logic of a live sketching session.

    Parameters
    ----------
    V : (n, 3) float array
    F : (m, 3) int array
    mesh : str
        The session's ``mesh`` key (``builtin:NAME`` or a file path).
    camera : Camera, optional
        The first view (a framing camera of the mesh when None).
    output : str or Path, optional
        Where ``save`` writes the session; the autosave goes beside it
        (``NAME.autosave.strokes.json``), after every operation.
    log : callable, optional
        Receives every message (default: print).
    """

    def __init__(self, V, F, mesh="builtin:cow", camera=None, output="live.strokes.json",
                 log=print, width=800, height=600):
        self.V0 = np.asarray(V, dtype=np.float64)
        self.F0 = np.asarray(F)
        self.U, self.F = self.V0, self.F0
        self.mesh = mesh
        cam = camera if camera is not None else framing_camera(self.V0, width, height)
        self.first_camera = cam
        self._set_view_from(cam)
        self.output = Path(output)
        self.log = log
        self.mode = "navigate"
        self.steps: list[Step] = []
        self.redo_steps: list[Step] = []
        self.cuts: list = []
        self.stroke: list | None = None
        self.button = "left"
        self.pending: Pending | None = None
        self.messages: list[str] = []
        self.version = 0                 # bumps whenever the mesh or its colours change
        self.latencies: list[float] = []  # seconds from a second stroke's release to its mesh
        self._adjacency = AdjacencyCache()
        self._last_view = cam
        self.refine = False              # refine the next bends (key f)

    # -- camera -------------------------------------------------------------------------
    def _set_view_from(self, cam: Camera):
        """Take the view of ``cam``; orbiting turns about the mesh's centre's depth."""
        self.width, self.height = cam.width, cam.height
        self.eye = cam.eye.copy()
        self.up = -cam.down
        c = 0.5 * (self.V0.min(axis=0) + self.V0.max(axis=0)) if len(self.V0) else cam.eye
        depth = float((c - self.eye) @ cam.forward)
        self.target = self.eye + cam.forward * (depth if depth > 0 else 1.0)
        self.fy = float(cam.K[1, 1])
        self._camera = cam

    @property
    def camera(self) -> Camera:
        """The current view."""
        return self._camera

    def _rebuild_camera(self):
        fov = float(np.degrees(2 * np.arctan(0.5 * self.height / self.fy)))
        self._camera = Camera.look_at(self.width, self.height, self.eye, self.target, self.up,
                                      fov)

    def orbit(self, dx, dy):
        """Turn the view about its target by a drag of (dx, dy) pixels."""
        cam = self._camera
        d = self.eye - self.target
        for axis, ang in ((-cam.down, -dx * ORBIT_RAD_PER_PX), (cam.right, -dy * ORBIT_RAD_PER_PX)):
            d = _rotate(d, axis, ang)
            self.up = _rotate(self.up, axis, ang)
        self.eye = self.target + d
        self._rebuild_camera()

    def pan(self, dx, dy):
        """Slide the view by a drag of (dx, dy) pixels (the point under the cursor follows)."""
        cam = self._camera
        dist = float(np.linalg.norm(self.eye - self.target))
        move = (-dx * cam.right - dy * cam.down) * dist / self.fy
        self.eye = self.eye + move
        self.target = self.target + move
        self._rebuild_camera()

    def zoom(self, steps):
        """Move towards the target (positive steps) or away from it."""
        d = self.eye - self.target
        self.eye = self.target + d * ZOOM_PER_STEP ** float(steps)
        self._rebuild_camera()

    # -- messages -----------------------------------------------------------------------
    def say(self, text: str):
        self.messages.append(text)
        if self.log is not None:
            self.log(text)

    # -- keys ---------------------------------------------------------------------------
    def key(self, name: str) -> bool:
        """Handle a key by name ("b", "u", "escape", ...); returns False for "q" (quit)."""
        k = name.lower()
        action = KEY_BINDINGS.get("escape" if k == "esc" else k, (None,))[0]
        if action in MODES:
            self.set_mode(action)
        elif action == "quit":
            return False
        elif action is not None:
            getattr(self, action)()
        return True

    def toggle_refine(self):
        self.refine = not self.refine
        self.say(f"refinement of bends (paper 5.5) {'on' if self.refine else 'off'}")

    def help(self):
        self.say(KEY_MAP)

    def set_mode(self, mode: str):
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; use one of {', '.join(MODES)}")
        self.cancel(quiet=True)
        self.mode = mode
        hint = {"navigate": "drag to orbit, right-drag to pan, scroll to zoom",
                "bend": "draw the reference stroke along the part to bend",
                "twist": "draw the twist axis over the part",
                "scale": "draw the axis of the part to scale",
                "partition": "draw cut lines (each a straight drag) for the next bend"}[mode]
        self.say(f"mode: {mode}: {hint}")

    def cancel(self, quiet=False):
        """Drop the stroke in progress and a first stroke waiting for its second."""
        had = self.pending is not None or self.stroke is not None
        self.stroke = None
        if self.pending is not None:
            self.pending = None
            self.version += 1
        if had and not quiet:
            self.say("cancelled")

    # -- pointer ------------------------------------------------------------------------
    def press(self, x, y, button="left"):
        self.button = button
        self.stroke = [[float(x), float(y)]]

    def move(self, x, y):
        if self.stroke is None:
            return
        if self.mode == "navigate" or self.button == "right":
            px, py = self.stroke[-1]
            dx, dy = float(x) - px, float(y) - py
            if self.button == "left":
                self.orbit(dx, dy)
            else:
                self.pan(dx, dy)
        self.stroke.append([float(x), float(y)])

    def release(self, x, y):
        if self.stroke is None:
            return
        self.move(x, y)
        P = np.asarray(self.stroke, dtype=np.float64)
        self.stroke = None
        if self.mode == "navigate" or self.button == "right":
            return
        self.stroke_done(P)

    def scroll(self, dy):
        self.zoom(dy)

    # -- strokes ------------------------------------------------------------------------
    def stroke_done(self, P):
        """A finished stroke (k, 2) in the current mode."""
        P = np.asarray(P, dtype=np.float64)
        try:
            if self.mode == "partition":
                self.cuts.append(np.array([P[0], P[-1]]))
                self.say(f"cut line {len(self.cuts)} kept for the next bend: the part it cuts "
                         f"off the region moves rigidly")
            elif self.pending is None:
                self._first_stroke(P)
            else:
                self._second_stroke(P)
        except SketchDeformError as e:
            self.say(f"{e} (nothing changed)")

    def _adj(self):
        return self._adjacency.of(self.F, len(self.U))

    def _first_stroke(self, P):
        cam = self._camera
        if self.mode == "bend":
            pre = sketch_bend_precomputation(self.U, self.F, cam, P, "reference", self._adj())
            idx, s = pre.region.region, pre.s
        else:
            pre = sketch_axis_precomputation(self.U, self.F, cam, P, "reference", self._adj())
            idx, s = pre.idx, pre.s
        col = np.full(len(self.U), np.nan)
        col[pre.region.labels == RIGID] = np.inf
        col[idx] = s
        self.pending = Pending(self.mode, P, cam, pre, col)
        self.version += 1
        n = int((pre.region.labels == REGION).sum())
        second = {"bend": "now draw the target stroke",
                  "twist": "now draw the amount stroke (one degree per pixel, rightwards positive)",
                  "scale": "now drag sideways: right inflates, left shrinks"}[self.mode]
        self.say(f"{self.mode}: region of {n} vertices; {second}")

    def _second_stroke(self, P):
        p = self.pending
        t0 = time.perf_counter()
        if p.type == "bend":
            op = Bend(p.camera, reference=p.reference, target=P, partition=tuple(self.cuts),
                      refine=self.refine)
        elif p.type == "twist":
            op = Twist(p.camera, reference=p.reference, amount=P)
        else:
            bulge = 1.0 + 0.01 * float(P[-1, 0] - P[0, 0])
            if bulge <= 0:
                raise SketchDeformError("scale: the drag shrinks the part to nothing; drag "
                                        "less far to the left")
            op = Scale(p.camera, reference=p.reference,
                       profile=np.array([[0.0, 1.0], [0.5, bulge], [1.0, 1.0]]))
        self._apply(op)
        self.latencies.append(time.perf_counter() - t0)
        self.pending = None
        if p.type == "bend":
            self.cuts = []

    # -- operations, undo, redo ---------------------------------------------------------
    def _apply(self, op):
        key = f"operations[{len(self.session_operations())}]"
        U, F, _ = apply_operation(self.U, self.F, op, key, self._adj())
        ops = []
        if not _same_camera(op.camera, self._last_view):
            ops.append(View(op.camera))
        ops.append(op)
        self.steps.append(Step(ops, U, F))
        self.redo_steps.clear()
        self._last_view = op.camera
        self._show(U, F)
        self.say(f"{op.type} applied ({len(self.steps)} operation(s); u undoes)")
        self.autosave()

    def _show(self, U, F):
        self.U, self.F = U, F
        self.version += 1

    def apply_operation(self, op):
        """Apply a session operation (as read from a file) as one undoable step."""
        if isinstance(op, View):
            self._last_view = op.camera
            self.steps.append(Step([op], self.U, self.F))
            self._set_view_from(op.camera)
            return
        self._apply(op)

    def undo(self):
        if not self.steps:
            self.say("nothing to undo")
            return
        self.cancel(quiet=True)
        self.redo_steps.append(self.steps.pop())
        U, F = (self.steps[-1].U, self.steps[-1].F) if self.steps else (self.V0, self.F0)
        self._last_view = self._view_before(len(self.steps))
        self._show(U, F)
        self.say(f"undone ({len(self.steps)} operation(s) left)")
        self.autosave()

    def redo(self):
        if not self.redo_steps:
            self.say("nothing to redo")
            return
        self.cancel(quiet=True)
        step = self.redo_steps.pop()
        self.steps.append(step)
        self._last_view = self._view_before(len(self.steps))
        self._show(step.U, step.F)
        self.say(f"redone ({len(self.steps)} operation(s))")
        self.autosave()

    def _view_before(self, k):
        cam = self.first_camera
        for st in self.steps[:k]:
            for op in st.ops:
                cam = op.camera
        return cam

    # -- session ------------------------------------------------------------------------
    def session_operations(self) -> list:
        return [op for st in self.steps for op in st.ops]

    def session(self, path=None) -> Session:
        """The operations so far as a stroke session (``mesh`` relative to ``path``'s folder
        when it is a file)."""
        mesh = self.mesh
        if not mesh.startswith("builtin:") and path is not None:
            mesh = os.path.relpath(Path(mesh).resolve(), Path(path).resolve().parent)
        return Session(mesh, self.first_camera, self.session_operations())

    def save(self, path=None) -> Path:
        path = Path(path) if path is not None else self.output
        write_session(self.session(path), path)
        self.say(f"saved {path} ({len(self.steps)} operation(s))")
        return path

    @property
    def autosave_path(self) -> Path:
        name = self.output.name
        stem = name[:-len(".strokes.json")] if name.endswith(".strokes.json") else self.output.stem
        return self.output.with_name(stem + ".autosave.strokes.json")

    def autosave(self):
        write_session(self.session(self.autosave_path), self.autosave_path)

    # -- what a window draws ------------------------------------------------------------
    def colours(self):
        """(n,) region colour values while a first stroke waits (s on the region, inf on the
        rigid parts, nan elsewhere), else None."""
        return None if self.pending is None else self.pending.s

    def strokes_to_draw(self) -> list:
        """(kind, (k, 2) points) of the strokes to draw over the mesh: the stroke in progress,
        the waiting first stroke and the cut lines."""
        out = []
        if self.pending is not None:
            out.append(("reference", self.pending.reference))
        for c in self.cuts:
            out.append(("cut", c))
        if self.stroke is not None and self.mode != "navigate" and self.button == "left":
            kind = "cut" if self.mode == "partition" else (
                "reference" if self.pending is None else "target")
            out.append((kind, np.asarray(self.stroke)))
        return out


def _rotate(v, axis, angle):
    k = axis / np.linalg.norm(axis)
    c, s = np.cos(angle), np.sin(angle)
    return v * c + np.cross(k, v) * s + k * (k @ v) * (1 - c)


def _same_camera(a: Camera, b: Camera) -> bool:
    return (a.width == b.width and a.height == b.height and np.array_equal(a.K, b.K)
            and np.array_equal(a.E, b.E))


def controller_from_session(session, V, F, output, log=print) -> LiveController:
    """A controller that starts from a session's operations (each one undoable step)."""
    c = LiveController(V, F, session.mesh, session.camera, output, log)
    for op in session.operations:
        c.apply_operation(op)
    c.redo_steps.clear()
    return c
