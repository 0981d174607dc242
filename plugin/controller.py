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
moves rigidly, paper 4.2.1). Refinement of bends on / off (f), smoothing of the parameters
on / off (o, paper 5.4; on by default), play the last bend's morph
and keep it in the session (m, paper 6.1), undo (u or z), redo (r or y), save (s), cancel the
stroke in progress (Esc), key map (h), quit (q).

While a second stroke is drawn the mesh follows it (``preview``: the per-stroke
precomputation's cheap update, at most once per frame; with smoothing through a basis built
in the background after the first stroke, ``smoothing.drag_basis``, within a fraction of a
pixel of the exact result); the release applies the operation through the replay's code
path. After an operation its spline controls (paper 5.3: a bend's turning offsets, a twist's
speed, a scale's profile) show as a strip of handles at the bottom of the view
(:class:`SplineEditor`); dragging one reshapes the last operation live, and the release
records the control points in the session."""
from __future__ import annotations

import os
import threading
import time
import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import tolerances as tol
from .camera import Camera, framing_camera
from .errors import SketchDeformError
from .history import History, Step
from .keys import KEY_BINDINGS, KEY_MAP, key_map  # noqa: F401 (re-exported)
from .navigation import ORBIT_RAD_PER_PX, ZOOM_PER_STEP, Navigation  # noqa: F401 (re-exported)
from .operations import Bend, Scale, Twist, View
from .parallel import blas_threads
from .refinement import then
from .region_of_interest import REGION, RIGID
from .session import MORPH_FRAMES, Session, write_session
from .sketch import (
    apply_operation_traced,
    sketch_axis_precomputation,
    sketch_bend_precomputation,
)
from .spatial import boxes_of
from .spline_strip import SPLINE_S, SPLINES, STRIP_BOTTOM_PX, SplineEditor
from .topology import AdjacencyCache

MODES = ("navigate", "bend", "twist", "scale", "partition")




@dataclass
class Pending:
    """A first stroke (reference or axis) waiting for its second stroke."""

    type: str
    reference: np.ndarray
    camera: Camera
    pre: Any                        # BendStroke or AxisStroke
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
        centre = 0.5 * (self.V0.min(axis=0) + self.V0.max(axis=0)) if len(self.V0) else None
        self.nav = Navigation(cam, centre)
        self.output = Path(output)
        self.log = log
        self.mode = "navigate"
        self.history = History()
        self.cuts: list = []
        self.stroke: list | None = None
        self.button = "left"
        self.pending: Pending | None = None
        self._autosave_failed = False
        self.messages: list[str] = []
        self.version = 0                 # bumps whenever the mesh or its colours change
        self.latencies: list[float] = []  # seconds from a second stroke's release to its mesh
        self._adjacency = AdjacencyCache()
        self._warming: threading.Thread | None = None     # warm_up's thread, once started
        self._warm_stop = threading.Event()
        self._last_view = cam
        self.refine = False              # refine the next bends (key f)
        self.smooth = True               # smooth the next operations' parameters (key o)
        self.preview: np.ndarray | None = None    # positions following the stroke in progress
        self._preview_asked = False
        self.previews = 0                # drag updates computed (bench_live counts them)
        self.spline: SplineEditor | None = None
        self.strip_bottom = STRIP_BOTTOM_PX  # the strip's pixels above the view's bottom edge
        self.playback: list = []         # morph frames still to show
        self.morph: tuple | None = None  # (operation index, fractions) kept in the session
        self.last_error = ""
        #: How previews get the drag's smoothing basis: "background" (a thread after each
        #: first stroke and applied operation; the preview solves exactly until it is
        #: there), "now" (built before the stroke returns) or "off" (always solve).
        self.drag_basis = "background"
        self._basis_for: list = []       # weak refs: regions whose basis is built or building

    # -- the undo history (history.History) ----------------------------------------------
    @property
    def steps(self) -> list[Step]:
        """The steps done, the last one's mesh shown."""
        return self.history.steps

    @property
    def redo_steps(self) -> list[Step]:
        """The steps undone, the next to redo last."""
        return self.history.redo_steps

    # -- camera (the view and its navigation: navigation.Navigation) ---------------------
    @property
    def camera(self) -> Camera:
        """The current view."""
        return self.nav.camera

    @property
    def width(self) -> int:
        return self.nav.width

    @property
    def height(self) -> int:
        return self.nav.height

    def set_view(self, cam: Camera):
        """Take the view ``cam`` (a host that navigates itself, MeshLab's edit tool, hands
        over its view before a stroke); the next operation records it."""
        self.nav.take(cam)

    def orbit(self, dx, dy):
        """Turn the view about its target by a drag of (dx, dy) pixels."""
        self.nav.orbit(dx, dy)

    def pan(self, dx, dy):
        """Slide the view by a drag of (dx, dy) pixels (the point under the cursor follows)."""
        self.nav.pan(dx, dy)

    def zoom(self, steps):
        """Move towards the target (positive steps) or away from it."""
        self.nav.zoom(steps)

    # -- messages -----------------------------------------------------------------------
    def say(self, text: str):
        self.messages.append(text)
        if self.log is not None:
            self.log(text)

    def status(self) -> str:
        """The status line: the mode, what the next stroke is, and the last error."""
        if self.playback:
            what = "playing the morph"
        elif self.mode == "navigate":
            what = "drag to orbit, right-drag to pan, scroll to zoom"
        elif self.mode == "partition":
            what = f"draw cut lines for the next bend ({len(self.cuts)} so far)"
        elif self.pending is None:
            what = {"bend": "draw the reference stroke", "twist": "draw the twist axis",
                    "scale": "draw the axis to scale"}[self.mode]
        else:
            what = {"bend": "draw the target stroke", "twist": "draw the amount stroke",
                    "scale": "drag sideways (right inflates)"}[self.pending.type]
            if self.pending.type == "bend" and self.refine:
                what += " (the drag shows it unrefined; refined on release)"
        line = f"{self.mode}: {what}"
        if self.spline is not None:
            line += f" | drag the handles: {self.spline.label}"
        if self.refine:
            line += " | refine on"
        if not self.smooth:
            line += " | smoothing off"
        if self.last_error:
            line += f" | last error: {self.last_error}"
        return line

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

    def toggle_smooth(self):
        """Smoothing of the next operations' parameters (paper 5.4) on or off; a first stroke
        waiting is dropped (its precomputation was made the other way)."""
        self.cancel(quiet=True)
        self.smooth = not self.smooth
        self.say(f"smoothing of the parameters (paper 5.4) {'on' if self.smooth else 'off'} "
                 f"for the next operations")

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
        if button == "left" and self.spline is not None and self.pending is None:
            i = self.spline.pick(float(x), float(y))
            if i is not None:                         # a spline handle, in any mode
                self.spline.grabbed = i
                self.stroke = None
                return
        self.stroke = [[float(x), float(y)]]

    def move(self, x, y):
        if self.spline is not None and self.spline.grabbed is not None:
            self.spline.drag(float(y))
            self._preview_asked = True
            return
        if self.stroke is None:
            return
        if self.pending is not None and self.button == "left" and self.mode != "navigate":
            self._preview_asked = True                 # the mesh follows (once per frame)
        if self.mode == "navigate" or self.button == "right":
            px, py = self.stroke[-1]
            dx, dy = float(x) - px, float(y) - py
            if self.button == "left":
                self.orbit(dx, dy)
            else:
                self.pan(dx, dy)
        self.stroke.append([float(x), float(y)])

    def release(self, x, y):
        if self.spline is not None and self.spline.grabbed is not None:
            self.spline.drag(float(y))
            self.spline.grabbed = None
            self._preview_asked = False
            self.preview = None
            self._edit_spline()
            return
        if self.stroke is None:
            return
        self.move(x, y)
        P = np.asarray(self.stroke, dtype=np.float64)
        self.stroke = None
        self._preview_asked = False
        self.preview = None
        if self.mode == "navigate" or self.button == "right":
            return
        self.stroke_done(P)

    def scroll(self, dy):
        self.zoom(dy)

    # -- strokes ------------------------------------------------------------------------
    def update_preview(self) -> bool:
        """Recompute the positions that follow the stroke (or the spline handle) being
        dragged, when a move asked for it since the last call (a window calls this once per
        frame). A stroke too short to say anything yet keeps the last preview; True when the
        preview changed. It runs as an operation does (``parallel.blas_threads``): the basis
        drag's products in each worker on one BLAS thread (measured: docs/SETTINGS.md)."""
        if not self._preview_asked:
            return False
        self._preview_asked = False
        try:
            with blas_threads():        # as an operation: BLAS pinned
                U = self._spline_preview() if self.spline is not None and \
                    self.spline.grabbed is not None else self._stroke_preview()
        except (SketchDeformError, ValueError, np.linalg.LinAlgError):
            return False
        if U is None or not np.all(np.isfinite(U)):
            return False
        self.preview = U
        self.previews += 1
        self.version += 1
        return True

    def _start_drag_basis(self, pre):
        """Build the smoothing basis a drag of ``pre`` (a ``BendStroke`` or ``AxisStroke``)
        previews through, as ``self.drag_basis`` says."""
        if self.drag_basis == "off" or not pre.smoothed or \
                any(ref() is pre for ref in self._basis_for):
            return
        # weak: a stroke the session has dropped (and its basis) is not kept alive here
        self._basis_for = [r for r in self._basis_for if r() is not None] + [weakref.ref(pre)]

        def build():
            try:
                with blas_threads():
                    pre.prepare_drag()
            except Exception:            # noqa: BLE001 (the preview then solves exactly)
                pass
        if self.drag_basis == "now":
            build()
        else:
            threading.Thread(target=build, name="sketchdeform-drag-basis", daemon=True).start()

    def _stroke_preview(self):
        p = self.pending
        if p is None or self.stroke is None or len(self.stroke) < 2:
            return None
        P = np.asarray(self.stroke, dtype=np.float64)
        if np.linalg.norm(P[-1] - P[0]) < 2.0:
            return None
        from .sketch import twist_angle
        if p.type == "bend":
            return p.pre.drag(P)
        if p.type == "twist":
            return p.pre.twist(twist_angle(Twist(p.camera, reference=p.reference, amount=P)),
                               drag=True)
        return p.pre.scale(_bulge_profile(P))

    def _spline_preview(self):
        st = self.steps[-1] if self.steps else None
        if st is None or st.pre is None or self.spline is None:
            return None
        from .sketch import twist_angle
        op, pts = st.ops[-1], self.spline.points
        self._start_drag_basis(st.pre)              # the first handle drag of this step
        if op.type == "bend":
            return st.pre.drag(op.target, pts)
        if op.type == "twist":
            return st.pre.twist(twist_angle(op), pts, drag=True, name=self.spline.field)
        return st.pre.scale(pts, self.spline.field)

    def shown_positions(self) -> np.ndarray:
        """What a window shows: the preview while one is dragged, else the mesh."""
        if self.preview is not None and len(self.preview) == len(self.U):
            return self.preview
        return self.U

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
            self.error(f"{e} (nothing changed)")

    def error(self, text: str):
        self.last_error = text
        self.say(text)
        self.version += 1

    def _adj(self):
        return self._adjacency_of(self.F, len(self.U))

    def _adjacency_of(self, F, n: int):
        """The kept adjacency of the mesh (``F``, ``n`` vertices), once :meth:`warm_up`'s
        thread has finished the cache it is building (it stops there: never one built twice
        beside it)."""
        self.stop_warm_up()
        return self._adjacency.of(F, n)

    def stop_warm_up(self):
        """Stop :meth:`warm_up`'s thread after the cache it is building, and wait for it (a
        stroke about to use the caches; a window closing)."""
        t = self._warming
        if t is not None and t.is_alive() and t is not threading.current_thread():
            self._warm_stop.set()
            t.join()

    def warm_up(self):
        """Build the mesh's per-mesh caches on a background thread, as the window opens: the
        vertex adjacency, its face groups, the chunk boxes at this pose, the components and,
        from ``tolerances.PATCH_MIN_VERTICES`` vertices on, the cut patches (what the first
        strokes on a mesh build as they go otherwise). Once per controller. A stroke that
        comes first stops it after the cache in progress and builds what it needs itself
        (resuming it then, beside the next drag, made that drag's updates up to ten times
        slower on two cores). The same results with it or without it. On the cow split to
        5.0M vertices, the first reference stroke's release took 4.6 s without it and 0.4 s
        once it was done (about 5 s of one core, while the user looks at the mesh;
        docs/SPEED.md)."""
        if self._warming is not None:
            return
        U, F, stop = self.U, self.F, self._warm_stop

        def adjacency():
            return self._adjacency.of(F, len(U))
        steps = [adjacency, lambda: adjacency().face_groups(U, F),
                 lambda: boxes_of(U, F, adjacency()), lambda: adjacency().components()]
        if len(U) >= max(1, tol.PATCH_MIN_VERTICES):
            steps.append(lambda: adjacency().patches())

        def build():
            try:                     # a lower priority than the window's thread, where allowed
                os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 10)
            except (AttributeError, OSError):
                pass
            try:
                with blas_threads():
                    for step in steps:
                        if stop.is_set():
                            return
                        step()
            except Exception:            # noqa: BLE001 (the strokes then build what is missing)
                pass
        self._warming = threading.Thread(target=build, name="sketchdeform-warm-up",
                                         daemon=True)
        self._warming.start()

    def _first_stroke(self, P):
        cam = self.nav.camera
        if self.mode == "bend":             # with the cut lines: the drag shows the real bend
            pre = sketch_bend_precomputation(self.U, self.F, cam, P, "reference", self._adj(),
                                             smooth=self.smooth, partition=tuple(self.cuts))
            idx, s = pre.region.region, pre.s
        else:                    # a twist smooths its angle, a scale its F, as their ops do
            pre = sketch_axis_precomputation(self.U, self.F, cam, P, "reference", self._adj(),
                                             smooth=self.smooth)
            idx, s = pre.idx, pre.s
        col = np.full(len(self.U), np.nan)
        col[pre.region.labels == RIGID] = np.inf
        col[idx] = s
        self.pending = Pending(self.mode, P, cam, pre, col)
        self._start_drag_basis(pre)
        self.last_error = ""
        self.version += 1
        n = int((pre.region.labels == REGION).sum())
        second = {"bend": "now draw the target stroke",
                  "twist": "now draw the amount stroke (one degree per pixel, rightwards positive)",
                  "scale": "now drag sideways: right inflates, left shrinks"}[self.mode]
        self.say(f"{self.mode}: region of {n} vertices; {second}")

    def _second_stroke(self, P):
        p = self.pending
        assert p is not None                     # called only with a first stroke pending
        t0 = time.perf_counter()
        op: Bend | Twist | Scale
        if p.type == "bend":
            op = Bend(p.camera, reference=p.reference, target=P, partition=tuple(self.cuts),
                      smooth=self.smooth, refine=self.refine)
        elif p.type == "twist":
            op = Twist(p.camera, reference=p.reference, amount=P, smooth=self.smooth)
        else:
            op = Scale(p.camera, reference=p.reference, profile=_bulge_profile(P),
                       smooth=self.smooth)
        self._apply(op)
        self.latencies.append(time.perf_counter() - t0)
        self.pending = None
        if p.type == "bend":
            self.cuts = []

    # -- operations, undo, redo ---------------------------------------------------------
    def _apply(self, op):
        key = f"operations[{len(self.session_operations())}]"
        U, F, pre, step = apply_operation_traced(self.U, self.F, op, key, self._adj())
        ops = []
        if not _same_camera(op.camera, self._last_view):
            ops.append(View(op.camera))
        ops.append(op)
        self._push(Step(ops, U, F, pre, lineage=then(self.lineage, step)))
        self._last_view = op.camera
        self._show(U, F)
        self.last_error = ""
        self.say(f"{op.type} applied ({len(self.steps)} operation(s); u undoes; drag the "
                 f"handles below to adjust its {SPLINES[op.type][1]})")
        self.autosave()

    def _push(self, step: Step, clear_redo: bool = True):
        """Append a step (``History.push``) and show its spline strip."""
        self.history.push(step, clear_redo)
        self._sync_spline()

    def _sync_spline(self):
        """The spline strip of the last operation (none after a view or with no steps)."""
        st = self.steps[-1] if self.steps else None
        op = st.ops[-1] if st is not None else None
        if st is None or st.pre is None or op is None or isinstance(op, View) or \
                op.type not in SPLINES:
            self.spline = None
            return
        field, _, _, default = SPLINES[op.type]
        s = np.array(SPLINE_S)
        have = getattr(op, field)
        if have is not None:
            from .spline import control_spline
            f = control_spline(have, name=field)(s)
        else:
            f = default(s)
        self.spline = SplineEditor(op.type, np.column_stack([s, f]), self.width, self.height,
                                   bottom=self.strip_bottom)

    def _edit_spline(self):
        """A spline handle released: the last operation redone with the new control points
        (through the replay's code path), as one undoable step that replaces it."""
        import dataclasses
        ed, st = self.spline, self.steps[-1]
        if ed is None or not ed.changed:
            return
        op = dataclasses.replace(st.ops[-1], **{ed.field: ed.points.copy()})
        before = self.steps[-2] if len(self.steps) > 1 else None
        V, F = (before.U, before.F) if before is not None else (self.V0, self.F0)
        key = f"operations[{len(self.session_operations()) - 1}]"
        try:
            U, F2, pre, step = apply_operation_traced(V, F, op, key,
                                                      self._adjacency_of(F, len(V)))
        except SketchDeformError as e:
            self._sync_spline()
            self.version += 1
            self.error(f"{e} (the spline was not changed)")
            return
        self.history.replace_last(Step(st.ops[:-1] + [op], U, F2, pre, replaced=st,
                                       lineage=then(before.lineage if before is not None
                                                    else None, step)))
        self._show(U, F2)
        self._sync_spline()
        self.say(f"{op.type}: {ed.label} set to "
                 f"{', '.join(f'{v:.2f}' for v in ed.points[:, 1])} (u undoes)")
        self.autosave()

    def morph_frames(self, fractions) -> list | None:
        """The last bend's in-between frames (paper 6.1) at ``fractions`` (one (n, 3) array
        each, 0 the mesh before it, 1 the bend), the morph kept in the session (``morph``:
        that operation, frames ``session.MORPH_FRAMES``); None, said, where the last operation
        is no bend or a refined one."""
        st = self.steps[-1] if self.steps else None
        op = st.ops[-1] if st is not None else None
        if st is None or st.pre is None or op is None or getattr(op, "type", None) != "bend" \
                or op.refine:
            self.error("morph: the last operation is no bend (or a refined one); bend first")
            return None
        frames = st.pre.morph(op.target, np.asarray(fractions, float), op.turning_offset)
        self.morph = (len(self.session_operations()) - 1, MORPH_FRAMES)
        self.autosave()
        return frames

    def play_morph(self):
        """Show the last bend's in-between frames (paper 6.1), there and back, and keep the
        morph in the session (:meth:`morph_frames`)."""
        frames = self.morph_frames(np.linspace(0.0, 1.0, 13))
        if frames is None:
            return
        self.playback = frames + frames[-2::-1] + [self.steps[-1].U]
        self.say("morph: playing the in-betweens of the last bend; kept in the session "
                 "(sketchdeform render --gif draws it)")

    def advance_playback(self) -> bool:
        """Show the next morph frame (a window calls this once per frame); False when none."""
        if not self.playback:
            return False
        self.preview = self.playback.pop(0)
        if not self.playback:
            self.preview = None
        self.version += 1
        return True

    @property
    def lineage(self):
        """Where the faces shown lie in the input's (``refinement.FaceLineage``; None while
        they are the input's)."""
        return self.steps[-1].lineage if self.steps else None

    def _show(self, U, F):
        self.U, self.F = U, F
        self.version += 1

    def apply_operation(self, op):
        """Apply a session operation (as read from a file) as one undoable step."""
        if isinstance(op, View):
            self._last_view = op.camera
            self._push(Step([op], self.U, self.F, lineage=self.lineage), clear_redo=False)
            self.nav.take(op.camera)
            return
        self._apply(op)

    def undo(self):
        if not self.steps:
            self.say("nothing to undo")
            return
        self.cancel(quiet=True)
        self.history.undo()                            # a spline edit: back to before it
        self._drop_morph()
        self._sync_spline()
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
        self.history.redo()
        step = self.steps[-1]
        self._sync_spline()
        self._last_view = self._view_before(len(self.steps))
        self._show(step.U, step.F)
        self.say(f"redone ({len(self.steps)} operation(s))")
        self.autosave()

    def _drop_morph(self):
        if self.morph is not None and self.morph[0] >= len(self.session_operations()):
            self.morph = None

    def _view_before(self, k):
        return self.history.view_before(k, self.first_camera)

    # -- session ------------------------------------------------------------------------
    def session_operations(self) -> list:
        return self.history.operations()

    def session(self, path=None) -> Session:
        """The operations so far as a stroke session (``mesh`` relative to ``path``'s folder
        when it is a file)."""
        mesh = self.mesh
        if not mesh.startswith("builtin:") and path is not None:
            mesh = os.path.relpath(Path(mesh).resolve(), Path(path).resolve().parent)
        ops = self.session_operations()
        morph = self.morph if self.morph is not None and self.morph[0] < len(ops) else None
        return Session(mesh, self.first_camera, ops,
                       None if morph is None else morph[0],
                       None if morph is None else np.array(morph[1]))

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
        """Write the autosave beside the output. A failure (a full disk, a folder made
        read-only) is a message, said once until it works again: the window and what was
        drawn stay, and the session is still saved on closing (where it can be)."""
        try:
            write_session(self.session(self.autosave_path), self.autosave_path)
        except (OSError, SketchDeformError) as e:
            if not self._autosave_failed:
                why = getattr(e, "strerror", None) or e
                self.error(f"autosave: cannot write {self.autosave_path} ({why}); drawing "
                           f"goes on, and q still saves {self.output}")
            self._autosave_failed = True
        else:
            self._autosave_failed = False

    # -- what a window draws ------------------------------------------------------------
    def colours(self):
        """(n,) region colour values while a first stroke waits (s on the region, inf on the
        rigid parts, nan elsewhere), else None."""
        return None if self.pending is None else self.pending.s

    def strokes_to_draw(self) -> list:
        """(kind, (k, 2) points) of the strokes to draw over the mesh: the stroke in progress,
        the waiting first stroke, the cut lines and the spline strip ("ui", "handle")."""
        out = [] if self.spline is None or self.pending is not None else \
            self.spline.polylines()
        if self.pending is not None:
            out.append(("reference", self.pending.reference))
        for c in self.cuts:
            out.append(("cut", c))
        if self.stroke is not None and self.mode != "navigate" and self.button == "left":
            kind = "cut" if self.mode == "partition" else (
                "reference" if self.pending is None else "target")
            out.append((kind, np.asarray(self.stroke)))
        return out


def _bulge_profile(P) -> np.ndarray:
    """A scale's profile from its sideways drag: F = 1 at the ends, 1 + 1 % per pixel right
    at the middle."""
    bulge = 1.0 + 0.01 * float(P[-1, 0] - P[0, 0])
    if bulge <= 0:
        raise SketchDeformError("scale: the drag shrinks the part to nothing; drag less far "
                                "to the left")
    return np.array([[0.0, 1.0], [0.5, bulge], [1.0, 1.0]])


def _same_camera(a: Camera, b: Camera) -> bool:
    return (a.width == b.width and a.height == b.height and np.array_equal(a.K, b.K)
            and np.array_equal(a.E, b.E))


def controller_from_session(session, V, F, output, log=print) -> LiveController:
    """A controller that starts from a session's operations (each one undoable step)."""
    c = LiveController(V, F, session.mesh, session.camera, output, log)
    for op in session.operations:
        c.apply_operation(op)
    c.redo_steps.clear()
    if session.morph_operation is not None:
        c.morph = (session.morph_operation, tuple(float(a) for a in session.morph_frames))
    return c
