"""``sketchdeform meshlab-edit-worker``: the computation behind MeshLab's Sketch Deform edit
tool (``plugin/meshlab_cpp/edit_sketchdeform.cpp``), the live window's controller on
MeshLab's canvas.

The tool draws the strokes and the region over MeshLab's 3D view and forwards the pointer
and the keys, in pixels of the view, to one long-lived worker per MeshLab process. The worker
keeps a :class:`~sketchdeform.controller.LiveController` per tool session: the same modes,
keys, cut lines, spline handles, morph, undo and redo as ``sketchdeform live``, and the same
operations through ``sketch.apply_operation``, so the saved session replays to the vertices
the tool showed.

The protocol is one JSON line each way (``EDIT_PROTOCOL``, the plugin's
``SKETCHDEFORM_EDIT_PROTOCOL``):

- the worker's first line: ``{"sketchdeform": version, "protocol": n, "keys": [[key,
  label], ...], "colours": {kind: [r, g, b]}}``;
- ``{"start": {"mesh": .sdmesh path, "file": the mesh's file or "", "session": where "s"
  saves, "camera": the view, "inset_bottom": pixels}}``: a new controller on that mesh (bend
  mode); ``inset_bottom`` (optional, 0) is the height of what MeshLab draws along the view's
  bottom edge (its info area), which the spline strip stays above;
- ``{"events": [["press", x, y, "left"|"right"], ["move", x, y], ["release", x, y],
  ["key", name], ...], "camera": the view, "result": .sdres path}``: the events in order,
  then at most one preview (so the moves that arrived while the last answer was computed
  cost one update, not one each) or one frame of a morph playing;
- ``{"stop": true}``: the controller is dropped (the autosave has every operation).

Each answer is ``{"ok": true, "mesh": bool, "colours": bool, "status": line, "messages":
[...], "strokes": [[kind, [[x, y], ...]], ...], "playing": bool, "previews": n}``, with the
shown positions (``mesh``: the rows that moved since the last answer, or the whole mesh
where a bend refined it) and the region's colours (``colours``: RGBA, alpha 0 where the mesh
is not coloured) in the result file when they changed; or ``{"error": message}``, the
mesh left as it was. The view (a camera in the session's pinhole form) is taken when a stroke
starts with no first stroke waiting; a first stroke waiting in another view is cancelled.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from .colours import STROKE_RGB8, region_colours
from .errors import SketchDeformError
from .refinement import FaceLineage, on_input_vertices
from .spline_strip import STRIP_BOTTOM_PX

#: The line protocol with the edit tool: ``SKETCHDEFORM_EDIT_PROTOCOL`` of sketchdeform_abi.h.
EDIT_PROTOCOL = 1

#: Keys the tool does not pass on: MeshLab navigates (a right drag, the wheel), MeshLab quits.
_NOT_IN_MESHLAB = ("n", "q", "escape")

#: Keys only the tool has: MeshLab's layers.
MESHLAB_KEYS = {"l": "the last bend's morph as layers (frames 0, 0.25 .. 1)"}


def region_rgba(values) -> np.ndarray | None:
    """(n, 4) uint8 RGBA of the controller's region values (``colours.region_colours``),
    alpha 0 on the static part (nan: the tool leaves MeshLab's own colours there); None for
    None."""
    if values is None:
        return None
    v = np.asarray(values, dtype=np.float64)
    out = np.zeros((len(v), 4), dtype=np.uint8)
    out[:, :3] = np.round(255 * region_colours(v, len(v))).astype(np.uint8)
    out[:, 3] = np.where(np.isnan(v), 0, 255)
    return out


class EditSession:
    """One activation of the tool: the controller on the mesh MeshLab handed over (coincident
    vertices welded for the computation, as the filters do; answers on MeshLab's vertices)."""

    def __init__(self, start: dict):
        from .controller import LiveController
        from .meshio import read_sdmesh
        from .operations import parse_camera
        from .topology import weld
        V, F = read_sdmesh(_text(start, "mesh"))
        self.F_in = np.asarray(F)
        self.weld = weld(np.asarray(V, dtype=np.float64), self.F_in)
        camera = parse_camera(start.get("camera"), "camera")
        file = str(start.get("file") or "")
        session = str(start.get("session") or "") or "sketch.strokes.json"
        self.messages: list[str] = []
        self.ctl = LiveController(self.weld.V, self.weld.F, mesh=file or "mesh.sdmesh",
                                  camera=camera, output=session, log=self.messages.append,
                                  width=camera.width, height=camera.height)
        self.ctl.set_mode("bend")
        self.ctl.warm_up()            # the mesh's caches, before the first stroke
        self.ctl.strip_bottom = STRIP_BOTTOM_PX + _inset(start, camera.height)
        # what the tool shows now (kept, so that a new array is never taken for it), and the
        # positions MeshLab holds (a drag sends the rows that differ)
        self._shown = (self.ctl.shown_positions(), self.ctl.F)
        self._held = np.asarray(V, dtype=np.float64)
        self._refined: tuple = (None, None, None)   # the faces, their MeshLab form, origin
        self._coloured = None
        self._drag: tuple | None = None  # (previews, time, second stroke) at the last press
        self._drag_busy = 0.0            # seconds answering since the last press
        self._layers: list = []          # (name, positions) for MeshLab's layers, to send
        if self.weld.merged:
            self.messages.append(f"welded {self.weld.merged} coincident vertices for the "
                                 f"computation; the mesh keeps all {len(V)}")

    def events(self, req: dict, result: str) -> dict:
        from .operations import parse_camera
        t0 = time.perf_counter()
        camera = parse_camera(req["camera"], "camera") if req.get("camera") else None
        ctl = self.ctl
        for ev in req.get("events", []):
            kind = ev[0] if isinstance(ev, list) and ev else None
            if kind == "press":
                self._view(camera)
                x, y = _xy(ev)
                ctl.press(x, y, str(ev[3]) if len(ev) > 3 else "left")
                self._drag = (ctl.previews, time.perf_counter(), ctl.pending is not None)
                self._drag_busy, t0 = 0.0, time.perf_counter()
            elif kind == "move":
                ctl.move(*_xy(ev))
            elif kind == "release":
                ctl.release(*_xy(ev))
                self._say_drag(self._drag_busy + time.perf_counter() - t0)
            elif kind == "key" and len(ev) == 2 and isinstance(ev[1], str):
                name = str(ev[1]).lower()
                if name in _NOT_IN_MESHLAB:
                    ctl.say(f"{name}: not in MeshLab (a right drag turns the view, "
                            "the wheel zooms, a right double click centres it)")
                elif name == "l":
                    self._morph_layers()
                elif name == "h":                 # the tool's own keys
                    from .keys import key_map
                    ctl.say(key_map(meshlab_keys()))
                else:
                    ctl.key(name)
            else:
                raise SketchDeformError(f"edit request: unknown event {ev!r}")
        if ctl.playback:
            ctl.advance_playback()
        else:
            ctl.update_preview()
        answer = self._answer(result)
        if self._drag is not None:
            self._drag_busy += time.perf_counter() - t0
        return answer

    def _morph_layers(self):
        """The last bend's morph frames (the session's, 0, 0.25 .. 1) for MeshLab's layers,
        sent with the next answer; the morph is kept in the session."""
        from .filters import morph_layer_name
        from .session import MORPH_FRAMES as fractions
        frames = self.ctl.morph_frames(fractions)
        if frames is None:
            return
        self._layers = [(morph_layer_name(a), U) for a, U in zip(fractions, frames, strict=True)]
        self.ctl.say(f"morph: {len(frames)} frames of the last bend added as layers; kept in "
                     f"the session")

    def _say_drag(self, busy: float):
        """After a second stroke: how often the mesh followed it, and the worker's share
        (``busy`` seconds answering the drag's requests; MeshLab draws the rest)."""
        if self._drag is None or not self._drag[2]:
            return
        n, dt = self.ctl.previews - self._drag[0], time.perf_counter() - self._drag[1]
        if n and dt > 0:
            self.ctl.say(f"drag: the mesh followed {n} times in {dt:.1f} s "
                         f"({n / dt:.0f} updates a second; the worker {1000 * busy / n:.0f} ms "
                         f"an update)")
        self._drag = None

    def _view(self, camera):
        """Take MeshLab's view for a stroke that starts with nothing waiting; a first stroke
        waiting in another view is dropped (its pixels mean nothing in this one)."""
        from .controller import _same_camera
        ctl = self.ctl
        if camera is None or _same_camera(camera, ctl.camera):
            return
        if ctl.pending is not None:
            ctl.cancel(quiet=True)
            ctl.error("the view moved since the first stroke: draw it again in this view")
        ctl.set_view(camera)

    def _on_meshlab(self, P):
        """(W, F, origin) of a pose ``P`` of the controller's mesh on MeshLab's vertices:
        unwelded (origin None) while the mesh is not refined; refined, MeshLab's vertices
        first and the new ones after them, with where they lie in the mesh the tool started
        on (``origin``: MeshLab carries the attributes over), kept while the faces stay (a
        drag moves only the positions)."""
        ctl = self.ctl
        if ctl.lineage is None:
            W, F = self.weld.unwelded(P, ctl.F, self.F_in)
            return W, F, None
        if self._refined[0] is not ctl.F:
            _, F2, got = on_input_vertices(P, ctl.F, ctl.lineage, self.F_in, self.weld.inverse)
            self._refined = (ctl.F, F2, got)
        _, F, origin = self._refined
        return P[origin.computed], F, origin

    def _answer(self, result: str) -> dict:
        from .filters import FilterResult, Layer
        ctl = self.ctl
        U = ctl.shown_positions()
        mesh = U is not self._shown[0] or ctl.F is not self._shown[1]
        values = ctl.colours()
        recolour = values is not self._coloured
        out = FilterResult()
        lineage = ctl.lineage                     # None: not refined, MeshLab's vertices
        shows = self.weld.inverse                 # the controller's vertex of each of MeshLab's
        if lineage is not None:
            shows = self._on_meshlab(U)[2].computed
        if self._layers:
            out.layers = [Layer(name, *self._on_meshlab(P)[:2]) for name, P in self._layers]
        if mesh:
            W, F, origin = self._on_meshlab(U)
            if lineage is None and len(W) == len(self._held):
                rows = np.flatnonzero(np.any(W != self._held, axis=1))
                out.moved = (rows, W[rows], len(W))
            else:
                out.mesh = (W, F)
                out.origin = origin if lineage is not None else on_input_vertices(
                    W, F, FaceLineage.identity(len(F)), self.F_in, np.arange(len(W)))[2]
            self._held = W
        if recolour:
            colours = region_rgba(values)
            out.vertex_colors = np.zeros((len(shows), 4), np.uint8) if colours is None \
                else colours[shows]
        layers, self._layers = len(self._layers), []
        if mesh or recolour or layers:
            Path(result).write_bytes(out.to_bytes())
        self._shown, self._coloured = (U, ctl.F), values
        messages, self.messages[:] = list(self.messages), []
        return {"ok": True, "mesh": mesh, "colours": recolour, "layers": layers,
                "status": ctl.status(),
                "messages": messages, "playing": bool(ctl.playback),
                "previews": ctl.previews,
                "strokes": [[kind, np.asarray(P, float).round(2).tolist()]
                            for kind, P in ctl.strokes_to_draw()]}


def _xy(ev) -> tuple:
    """The pixel (x, y) of a pointer event: two finite numbers after its name."""
    from .operations import is_number
    if len(ev) < 3 or not all(is_number(v) for v in ev[1:3]):
        raise SketchDeformError(f"edit request: the event {ev!r} needs x and y pixels "
                                f"(finite numbers)")
    return float(ev[1]), float(ev[2])


def _inset(start: dict, height: int) -> int:
    """``inset_bottom`` of a start: whole pixels, from 0 to a third of the view's height."""
    from .operations import is_number
    v = start.get("inset_bottom", 0)
    if not is_number(v) or not 0 <= v <= height / 3:
        raise SketchDeformError(f"edit request: inset_bottom must be a number of pixels from 0 "
                                f"to a third of the view's height ({height // 3}), got {v!r}")
    return int(round(v))


def _text(obj, key) -> str:
    v = obj.get(key) if isinstance(obj, dict) else None
    if not isinstance(v, str) or not v:
        raise SketchDeformError(f"edit request: {key} must be a path")
    return v


def meshlab_keys() -> list:
    """[key, text] of the tool's keys: the live window's that MeshLab leaves to the tool,
    then the tool's own (:data:`MESHLAB_KEYS`)."""
    from .keys import KEY_BINDINGS
    keys = [[k, text] for k, (_, text) in KEY_BINDINGS.items() if k not in _NOT_IN_MESHLAB]
    return keys + [[k, text] for k, text in MESHLAB_KEYS.items()]


def hello() -> dict:
    from ._version import __version__
    return {"sketchdeform": __version__, "protocol": EDIT_PROTOCOL, "keys": meshlab_keys(),
            "colours": {k: list(v) for k, v in STROKE_RGB8.items()}}


def serve(requests=None, replies=None) -> int:
    """The worker's loop: :data:`EDIT_PROTOCOL` on standard input and output until the
    input closes (MeshLab quit). Prints of the package or a library go to standard error."""
    from . import controller, sketch  # noqa: F401  (loaded before the first stroke)
    from .meshlab_worker import serve_lines
    state: dict = {"session": None}

    def handle(req: dict) -> dict:
        if "start" in req:
            state["session"] = EditSession(req["start"])
            return state["session"]._answer(os.devnull)
        if "stop" in req:
            state["session"] = None
            return {"ok": True}
        if state["session"] is None:
            raise SketchDeformError("edit request: no tool session; start one first")
        return state["session"].events(req, _text(req, "result"))
    return serve_lines(hello(), handle, "edit request", requests, replies)
