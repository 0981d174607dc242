"""What the real-GUI tests share (test_meshlab_gui.py: the filters' dialogs, the view, the live
window; test_meshlab_gui_tool.py: the Sketch Deform edit tool): the cow_leg session, results
compared to float rounding, waits, and strokes placed in MeshLab's view. Their fixtures
(``gui_setup``, ``gui``) are conftest.py's."""
import json
import time
from pathlib import Path

import numpy as np
import pymeshlab

import sketchdeform  # noqa: F401  (the filters, for the in-process result)
from helpers import STROKES
from sketchdeform.meshio import sample_mesh_dir

SESSION = STROKES / "cow_leg.strokes.json"


def session_parts():
    s = json.loads(SESSION.read_text())
    op = s["operations"][0]
    return op["reference"], op["target"], s["camera"]


def in_process(apply):
    """pymeshlab's double-precision result of ``apply(ms)`` on the cow."""
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(sample_mesh_dir() / "cow.obj"))
    apply(ms)
    return ms.current_mesh().vertex_matrix(), ms.current_mesh().face_matrix()


def exported(path):
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(path))
    return ms.current_mesh().vertex_matrix(), ms.current_mesh().face_matrix()


def assert_same_to_float(got, expect):
    (U, F), (E, G) = got, expect
    assert np.array_equal(F, G) and U.shape == E.shape
    diag = float(np.linalg.norm(np.ptp(E, axis=0)))
    assert np.abs(U - E).max() < 1e-6 * diag          # float rounding (measured 2e-8)


def wait(predicate, timeout=30.0):
    t_end = time.time() + timeout
    while time.time() < t_end:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    return predicate()


def running(pid):
    try:                                         # a zombie nobody reaped has ended too
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def silhouette(V, F, camera):
    """(h, w) bool: the pixels the mesh covers in ``camera`` (its faces filled)."""
    from PIL import Image, ImageDraw
    uv, _ = camera.project(V)
    img = Image.new("L", (camera.width, camera.height), 0)
    draw = ImageDraw.Draw(img)
    for f in F:
        draw.polygon([tuple(p) for p in uv[f]], fill=255)
    return np.asarray(img) > 0


def shown_mask(window_pixels, top, size):
    """(h, w) bool: what differs from the 3D view's background in a screenshot of MeshLab's
    window, the view's top-left corner at (0, ``top``): the background is a vertical gradient
    (each row's colour is that row's median, the mesh covering less than half of it); thin
    lines (the trackball's circle and axes, the view's border) opened away."""
    from scipy import ndimage
    w, h = size
    area = window_pixels[top:top + h, :w].astype(int)
    differs = np.abs(area - np.median(area, axis=1, keepdims=True)).max(axis=2) > 30
    return ndimage.binary_opening(differs, np.ones((3, 3)))


def view_match(window_pixels, mask):
    """The best overlap (IoU) of ``mask`` with what the view shows, over the view's possible
    places in the window (its top edge); the bottom fifth (MeshLab's info panel) left out.
    Returns (IoU, top)."""
    h, w = mask.shape
    keep = np.zeros_like(mask)
    keep[: int(0.8 * h)] = True
    best = (0.0, 0)
    for top in range(0, window_pixels.shape[0] - h + 1):
        seen = shown_mask(window_pixels, top, (w, h))
        iou = (seen & mask & keep).sum() / max(1, ((seen | mask) & keep).sum())
        best = max(best, (float(iou), top), key=lambda b: b[0])
    return best


def logged_views(gui):
    import re
    return re.findall(r"camera of the view: (\{.*\})", gui.read_log())


def camera_of(text):
    from sketchdeform.camera import Camera
    view = json.loads(text)
    return Camera(view["width"], view["height"], view["intrinsic"], view["extrinsic"])


def reference_in(cam, session=SESSION):
    """The first operation's reference of ``session`` (on the cow) as ``cam`` shows it: its
    points on the mesh, projected (a stroke over the same part in this view; a point on the
    part's far side lies over the part too)."""
    from sketchdeform.operations import parse_camera
    from sketchdeform.raycast import first_hits
    s = json.loads(Path(session).read_text())
    reference = np.asarray(s["operations"][0]["reference"], float)
    V, F = exported(sample_mesh_dir() / "cow.obj")
    c0 = parse_camera(s["camera"], "camera")
    t, face = first_hits(V, F, c0, reference)
    O, D = c0.rays(reference)
    X = (O + D * t[:, None])[face >= 0]
    ref, _ = cam.project(X)
    assert (ref.min(axis=0) > 0).all() and (ref.max(axis=0) < [cam.width, cam.height]).all()
    return ref


def leg_strokes_in(cam):
    """The front leg the cow_leg session's reference runs along, as ``cam`` shows it, and a
    target that swings it 35 degrees in the image."""
    ref = reference_in(cam)
    a = np.radians(35.0)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    tgt = ref[0] + (ref - ref[0]) @ rot.T
    return ref, tgt


def dense(P, step=3.0):
    """``P`` with a point every ``step`` pixels along it (a hand's drag sends many)."""
    P = np.asarray(P, float)
    t = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    s = np.linspace(0.0, t[-1], max(2, int(t[-1] / step) + 1))
    return np.column_stack([np.interp(s, t, P[:, 0]), np.interp(s, t, P[:, 1])])


def angle_between(E0, E1):
    """Degrees between two extrinsics' rotations."""
    R = np.asarray(E0)[:3, :3].T @ np.asarray(E1)[:3, :3]
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))
