"""The live sketching window: Open3D's legacy ``VisualizerWithKeyCallback`` driven by a
``controller.LiveController``.

This module only forwards events and draws: mouse and key callbacks go to the controller, and
an own ``poll_events`` / ``update_renderer`` loop shows its mesh (region coloured by s while a
first stroke waits), its strokes (reference blue, target red, cut lines green, drawn while they
are drawn) and its camera. (Open3D's newer Filament GUI needs Vulkan and ran at about 0.5
frames per second at 100k triangles on llvmpipe.) Registering mouse callbacks turns Open3D's
own navigation off; the controller provides orbit, pan and zoom.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from . import tolerances as tol
from .colours import STROKE, region_colours
from .errors import SketchDeformError
from .keys import KEY_BINDINGS
from .topology import DisplayProxy, display_proxy, has_boundary

#: Sleep of an idle loop turn (nothing to draw), seconds.
IDLE_SLEEP_S = 0.002
#: The least time between two morph frames played in the window, and the status text's
#: height, in pixels.
PLAYBACK_FRAME_S = 1 / 15
STATUS_PX = 16.0

# GLFW codes
_ESCAPE = 256
_SHIFT = 1


class LiveError(SketchDeformError):
    """The live window cannot start (no display, no OpenGL)."""


def check_display():
    """Refuse to start without a display that answers: Open3D would otherwise fall back to an
    invisible offscreen context (or wait forever on a display with no X server behind it)."""
    name = os.environ.get("DISPLAY")
    if not (name or os.environ.get("WAYLAND_DISPLAY")):
        raise LiveError("no display: run it in a desktop session, or headless under Xvfb: "
                        "xvfb-run -a sketchdeform live ...")
    if name:
        import ctypes
        import ctypes.util
        lib = ctypes.util.find_library("X11")
        if lib is None:
            return                                      # cannot ask; Open3D will say
        x11 = ctypes.CDLL(lib)
        x11.XOpenDisplay.restype = ctypes.c_void_p
        x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
        x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
        d = x11.XOpenDisplay(name.encode())
        if not d:
            raise LiveError(f"the display {name!r} does not answer (no X server there); "
                            f"check DISPLAY, or run headless: xvfb-run -a sketchdeform live ...")
        x11.XCloseDisplay(d)


class _Terminated(Exception):
    pass


def _terminate(signum, frame):
    raise _Terminated()


def _open3d():
    from .optional import require
    return require("open3d", "the live window")


#: The window's colours of a region (``colours.region_colours``).
vertex_colours = region_colours


class LiveWindow:
    """An Open3D window showing a controller.

    Parameters
    ----------
    controller : LiveController
    screenshots : path, optional
        Folder for a PNG of the window at start and after every change of the mesh.
    title : str
    display_faces : int, optional
        The most triangles drawn (``tolerances.LIVE_DISPLAY_FACES`` by default): a bigger
        mesh is drawn through a stand-in (``topology.display_proxy``), made again when the
        mesh's faces change (a refinement). Picking, regions and results use the whole mesh.
    """

    def __init__(self, controller, screenshots=None, title="sketchdeform live",
                 display_faces=None):
        check_display()
        o3d = _open3d()
        self.o3d = o3d
        self.c = controller
        self.shots = Path(screenshots) if screenshots else None
        if self.shots:
            self.shots.mkdir(parents=True, exist_ok=True)
        self.vis = o3d.visualization.VisualizerWithKeyCallback()
        if not self.vis.create_window(title, controller.width, controller.height, 0, 0):
            raise LiveError("cannot open a window: no display or no OpenGL; run it in a desktop "
                            "session, or headless under Xvfb: xvfb-run -a sketchdeform live ...")
        self.mesh = o3d.geometry.TriangleMesh()
        self._mesh_key = None
        self.display_faces = int(tol.LIVE_DISPLAY_FACES if display_faces is None
                                 else display_faces)
        self._proxy: tuple | None = None                # (the faces it stands for, proxy)
        self._set_mesh()
        self.vis.add_geometry(self.mesh)
        self.lines = o3d.geometry.LineSet()
        self.vis.add_geometry(self.lines, reset_bounding_box=False)
        self.text = o3d.geometry.TriangleMesh()      # the status line, in front of the view
        self.vis.add_geometry(self.text, reset_bounding_box=False)
        self._text_key = None
        self._last_playback = 0.0
        opt = self.vis.get_render_option()
        # back faces cost ~40 % of a frame on llvmpipe; only open meshes show them
        opt.mesh_show_back_face = has_boundary(controller.F)
        opt.line_width = 2.0
        self.running = True
        self.cursor = (0.0, 0.0)
        self.frame_times: list[float] = []
        self.latencies: list[float] = []
        self._released = None
        self._changed: tuple | None = None
        self.drag_frames: list[float] = []            # when each drag update reached the screen
        self._render_asked = False
        self._shown_version = controller.version
        self._shown_camera = None
        self._stroke_key = None
        self._n_shots = 0
        self._register()
        self._sync_camera()

    # -- events -------------------------------------------------------------------------
    def _register(self):
        v = self.vis
        v.register_mouse_move_callback(self._on_move)
        v.register_mouse_button_callback(self._on_button)
        v.register_mouse_scroll_callback(self._on_scroll)
        for key in KEY_BINDINGS:
            code = _ESCAPE if key == "escape" else ord(key.upper())     # GLFW key codes
            v.register_key_callback(code, self._key_handler(key))

    def _key_handler(self, name):
        def cb(vis):
            if not self.c.key(name):
                self.running = False
            return False
        return cb

    def _on_move(self, vis, x, y):
        self.cursor = (x, y)
        self.c.move(x, y)
        return False

    def _on_button(self, vis, button, action, mods):
        x, y = self.cursor
        if action == 1:
            right = button == 1 or (button == 0 and mods & _SHIFT)
            self.c.press(x, y, "right" if right else "left")
        elif action == 0:
            self._released = time.perf_counter()
            self.c.release(x, y)
        return False

    def _on_scroll(self, vis, x, y):
        self.c.scroll(y)
        return False

    # -- drawing ------------------------------------------------------------------------
    def _set_mesh(self):
        """Hand the controller's shown positions to Open3D; faces and colours only when they
        changed (a drag changes positions alone)."""
        o3d = self.o3d
        c = self.c
        U = c.shown_positions()
        proxy = self.proxy()
        n = len(U)
        if proxy is not None:
            U = U[proxy.vertices]
        self.mesh.vertices = o3d.utility.Vector3dVector(np.ascontiguousarray(U))
        key = (id(c.F), n, id(c.colours()))
        if key != self._mesh_key:
            faces = c.F if proxy is None else proxy.triangles()
            colours = vertex_colours(c.colours(), n)
            self.mesh.triangles = o3d.utility.Vector3iVector(
                np.ascontiguousarray(faces, dtype=np.int32))
            self.mesh.vertex_colors = o3d.utility.Vector3dVector(
                colours if proxy is None else colours[proxy.vertices])
            self._mesh_key = key
        self.mesh.compute_vertex_normals()

    def proxy(self) -> DisplayProxy | None:
        """The stand-in the window draws the controller's mesh through (kept while its faces
        are the same array), or None where the mesh has at most ``display_faces`` faces."""
        F = self.c.F
        if len(F) <= self.display_faces:
            return None
        if self._proxy is None or self._proxy[0] is not F:
            self._proxy = (F, display_proxy(self.c.U, F, self.display_faces))
        return self._proxy[1]

    def _sync_status(self):
        """The status line (mode, next stroke, last error) as text in the view's top-left
        corner: a flat text mesh (Open3D's create_text) placed through the camera's rays."""
        text = self.c.status()
        key = (text, id(self.c.camera))
        if key == self._text_key:
            return False
        self._text_key = key
        o3d = self.o3d
        try:
            t = o3d.t.geometry.TriangleMesh.create_text(text, depth=0.0).to_legacy()
        except (AttributeError, RuntimeError):       # an Open3D without text meshes
            return False
        P = np.asarray(t.vertices)
        T = np.asarray(t.triangles)
        if not len(P):
            self.text.clear()
            self.vis.update_geometry(self.text)
            return True
        cam = self.c.camera
        px = 8.0 + P[:, 0] * STATUS_PX / 14.0
        py = 6.0 + (14.0 - P[:, 1]) * STATUS_PX / 14.0
        depth = 0.5 * float(np.linalg.norm(self.c.nav.target - self.c.nav.eye))
        O, D = cam.rays(np.column_stack([px, py]))
        X = O + D * (depth / (D @ cam.forward))[:, None]
        self.text.vertices = o3d.utility.Vector3dVector(X)
        self.text.triangles = o3d.utility.Vector3iVector(
            np.ascontiguousarray(T[:, ::-1], dtype=np.int32))        # y flipped: facing us
        self.text.vertex_colors = o3d.utility.Vector3dVector(
            np.tile(STROKE["text"], (len(X), 1)))
        self.text.compute_vertex_normals()
        self.vis.update_geometry(self.text)
        return True

    def _sync_camera(self):
        cam = self.c.camera
        if self._shown_camera is cam:
            return False
        o3d = self.o3d
        from .camera import to_open3d
        p = o3d.camera.PinholeCameraParameters()
        w, h, fx, fy, cx, cy, E = to_open3d(cam)
        p.intrinsic = o3d.camera.PinholeCameraIntrinsic(w, h, fx, fy, cx, cy)
        p.extrinsic = E
        self.vis.get_view_control().convert_from_pinhole_camera_parameters(p, True)
        self._shown_camera = cam
        self._stroke_key = None                               # strokes are placed per view
        return True

    def _sync_strokes(self):
        strokes = self.c.strokes_to_draw()
        key = tuple((k, np.asarray(P, np.float64).tobytes()) for k, P in strokes)
        if key == self._stroke_key:
            return False
        self._stroke_key = key
        cam = self.c.camera
        pts, seg, col = [], [], []
        base = 0
        depth = 0.5 * float(np.linalg.norm(self.c.nav.target - self.c.nav.eye))
        for kind, P in strokes:
            P = np.asarray(P, dtype=np.float64)
            if len(P) < 2:
                continue
            O, D = cam.rays(P)
            pts.append(O + D * (depth / (D @ cam.forward))[:, None])
            i = np.arange(len(P) - 1) + base
            seg.append(np.column_stack([i, i + 1]))
            col.append(np.tile(STROKE[kind], (len(P) - 1, 1)))
            base += len(P)
        o3d = self.o3d
        if pts:
            self.lines.points = o3d.utility.Vector3dVector(np.vstack(pts))
            self.lines.lines = o3d.utility.Vector2iVector(np.vstack(seg).astype(np.int32))
            self.lines.colors = o3d.utility.Vector3dVector(np.vstack(col))
        else:
            self.lines.clear()
        self.vis.update_geometry(self.lines)
        return True

    def screenshot(self, name):
        if self.shots is None:
            return None
        path = self.shots / f"{self._n_shots:02d}_{name}.png"
        self.vis.capture_screen_image(str(path), True)
        self._n_shots += 1
        return path

    def step(self) -> bool:
        """One turn of the loop: events, and a frame when one was asked for (Open3D draws
        inside ``poll_events``), then whatever changed; False once closed. Frames are drawn
        only when something changed (mesh, colours, camera, strokes), and a drawn frame's
        ``poll_events`` is what ``frame_times`` records."""
        t0 = time.perf_counter()
        alive = self.vis.poll_events()
        now = time.perf_counter()
        if self._render_asked:
            self.frame_times.append(now - t0)
            self._render_asked = False
            if self._changed is not None:             # the changed mesh is now on screen
                kind, since = self._changed
                self._changed = None
                if kind == "drag":
                    self.drag_frames.append(now)
                else:
                    self.latencies.append(now - since)
                self.screenshot("drag" if kind == "drag" else "mesh")
        if not alive or not self.running:
            return False
        need = False
        if self.c.playback:
            moved = now - self._last_playback >= PLAYBACK_FRAME_S
            if moved:
                self._last_playback = now
                self.c.advance_playback()
        else:
            moved = self.c.update_preview()          # the mesh follows the drag, once a frame
        if self.c.version != self._shown_version:
            self._set_mesh()
            self.vis.update_geometry(self.mesh)
            self._shown_version = self.c.version
            if self._released is not None:
                self._changed = ("release", self._released)
            else:
                self._changed = ("drag" if moved else "change", now)
            self._released = None
            need = True
        need |= self._sync_camera()
        need |= self._sync_strokes()
        need |= self._sync_status()
        if need:
            self.vis.update_renderer()
            self._render_asked = True
        else:
            time.sleep(IDLE_SLEEP_S)
        return True

    def run(self, max_seconds=None):
        self.c.say(_short_key_map() + " (h: the full key map)")
        self._sync_status()
        self.vis.poll_events()
        self.vis.update_renderer()
        self.c.warm_up()              # the mesh's caches, while the user looks at the mesh
        self.screenshot("start")
        t_end = None if max_seconds is None else time.perf_counter() + max_seconds
        while self.step():
            if t_end is not None and time.perf_counter() > t_end:
                break

    def shown_vertices(self) -> np.ndarray:
        """(n, 3) vertex positions of the mesh in the window, as Open3D holds them (the
        stand-in's, ``proxy().vertices`` of the mesh's, where it draws one)."""
        return np.asarray(self.mesh.vertices).copy()

    def stats(self) -> dict:
        ft = np.asarray(self.frame_times[1:] or [np.nan]) * 1e3      # the first includes setup
        proxy = self.proxy()
        return {"triangles": int(len(self.c.F)),
                "drawn_triangles": int(len(self.c.F) if proxy is None else
                                       len(proxy.faces) + len(proxy.two_sided)),
                "frames": len(self.frame_times),
                "frame_ms_median": float(np.median(ft)),
                "frame_ms_p90": float(np.quantile(ft, 0.9)),
                "release_to_result_ms": [1e3 * t for t in self.latencies],
                "compute_ms": [1e3 * t for t in self.c.latencies],
                "drag_updates": len(self.drag_frames),
                "drag_updates_per_s": drag_rate(self.drag_frames)}

    def close(self):
        self.c.stop_warm_up()         # no thread left inside numpy as the process ends
        self.vis.destroy_window()


def drag_rate(times, gap=0.5) -> float:
    """Median updates per second over the drags in ``times`` (screen times of drag updates;
    a pause longer than ``gap`` seconds starts another drag); nan without a drag."""
    t = np.asarray(times, float)
    if len(t) < 2:
        return float("nan")
    cut = np.flatnonzero(np.diff(t) > gap) + 1
    rates = [(len(d) - 1) / (d[-1] - d[0]) for d in np.split(t, cut) if len(d) > 2]
    return float(np.median(rates)) if rates else float("nan")


def _short_key_map():
    """The first key of each action, from the controller's one table."""
    first: dict = {}
    for key, (action, _) in KEY_BINDINGS.items():
        if action not in ("help", "cancel", "toggle_refine", "toggle_smooth"):
            first.setdefault(action, key)
    return "keys: " + ", ".join(f"{k} {a.replace('partition', 'cut lines')}"
                                for a, k in first.items())


def run_live(controller, screenshots=None, dump=None, stats=None, max_seconds=None,
             display_faces=None):
    """Open the window, run until it closes or ``q``, then save the session (and, when asked,
    write the shown vertices as .npy and the timings as JSON). ``display_faces``: the most
    triangles drawn (:class:`LiveWindow`)."""
    w = LiveWindow(controller, screenshots, display_faces=display_faces)
    import signal
    import threading
    main = threading.current_thread() is threading.main_thread()
    # SIGTERM (a kill, a scheduler) and SIGHUP (its terminal closed) save like q does
    previous = {s: signal.signal(s, _terminate) for s in (signal.SIGTERM, signal.SIGHUP)} \
        if main else {}
    _save_when_the_display_goes(controller)
    try:
        try:
            w.run(max_seconds)
        except (_Terminated, KeyboardInterrupt):     # closing is closing: the session is saved
            controller.say("interrupted: saving the session")
        controller.save()
        if dump:
            np.save(dump, w.shown_vertices())
        if stats:
            Path(stats).write_text(json.dumps(w.stats(), indent=1) + "\n")
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        w.close()
    return w


_XIO_HANDLER: list = []          # the ctypes callback must outlive the window


def _save_when_the_display_goes(controller) -> None:
    """When the X server goes away (it crashed, the session ended, ssh dropped), Xlib's I/O
    error handler ends the process before Python runs again: one of ours saves the session
    first (Xlib exits when the handler returns). Nothing happens where libX11 is not there."""
    import ctypes
    import ctypes.util
    name = ctypes.util.find_library("X11")
    if name is None:
        return
    try:
        x11 = ctypes.CDLL(name)
    except OSError:
        return
    handler_type = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p)

    def gone(_display):
        try:
            controller.say("the display went away: saving the session")
            controller.save()
        except BaseException as e:                     # noqa: BLE001  (exiting regardless)
            print(f"sketchdeform: error: the display went away and the session could not be "
                  f"saved ({e}); the autosave {controller.autosave_path} has the last "
                  f"operation", file=sys.stderr)
        sys.stderr.flush()
        os._exit(1)
    cb = handler_type(gone)
    x11.XSetIOErrorHandler.argtypes = [handler_type]
    x11.XSetIOErrorHandler(cb)
    _XIO_HANDLER[:] = [cb]
