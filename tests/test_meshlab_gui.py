"""The real MeshLab 2025.07 GUI, built from the vendored sources (tests/meshlab_gui/build_gui.sh,
which .ci/run runs), driven under Xvfb with xdotool the way a person uses it: a mesh opened,
the sketch filters run from their dialogs (fields filled, Apply clicked), the result exported
with File > Export Mesh As and compared with pymeshlab's double-precision result. A private
HOME: no first-run dialog, no network."""
import json
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import pymeshlab
import pytest

import sketchdeform  # noqa: F401  (the filters, for the in-process result)
from helpers import STROKES
from sketchdeform import meshlab
from sketchdeform.harness import meshlab_gui
from sketchdeform.harness.xdrive import Display
from sketchdeform.meshio import sample_mesh_dir

SESSION = STROKES / "cow_leg.strokes.json"


def _gui_exe():
    exe = os.environ.get("SKETCHDEFORM_MESHLAB_GUI", "")
    why = None
    if not exe:
        why = ("SKETCHDEFORM_MESHLAB_GUI is not set: build the GUI once with "
               "'bash tests/meshlab_gui/build_gui.sh' and export its output")
    elif not Path(exe).is_file():
        why = f"SKETCHDEFORM_MESHLAB_GUI={exe} is not a file"
    elif meshlab_gui.missing_tools():
        why = f"missing {', '.join(meshlab_gui.missing_tools())} (.ci/run installs them)"
    if why and os.environ.get("CI") == "true":
        pytest.fail(why)                         # CI builds it: a skip there would hide a gap
    if why:
        pytest.skip(why)
    return Path(exe)


@pytest.fixture(scope="module")
def gui_setup(tmp_path_factory):
    """The GUI, the float plugin built against its libmeshlab-common.so, a display."""
    exe = _gui_exe()
    folder = tmp_path_factory.mktemp("plugin")
    saved = os.environ.get("SKETCHDEFORM_PLUGIN_DIR")
    os.environ["SKETCHDEFORM_PLUGIN_DIR"] = str(folder)
    try:
        so = meshlab.build("float", common_lib=exe.parent / "libmeshlab-common.so",
                           log=lambda *_: None)
    finally:
        if saved is None:
            os.environ.pop("SKETCHDEFORM_PLUGIN_DIR")
        else:
            os.environ["SKETCHDEFORM_PLUGIN_DIR"] = saved
    command = shutil.which("sketchdeform", path=str(Path(sys.executable).parent))
    assert command, "the sketchdeform command of this environment"
    display = Display()
    yield exe, so, command, display
    display.close()


@pytest.fixture
def gui(gui_setup, tmp_path):
    """MeshLab on a copy of pymeshlab's cow; closed after the test."""
    exe, so, command, display = gui_setup
    cow = tmp_path / "cow.obj"
    shutil.copy(sample_mesh_dir() / "cow.obj", cow)
    g = meshlab_gui.MeshLabGUI(exe, display, tmp_path, so, cow, command)
    yield g
    if g.proc.poll() is None:
        g.screenshot(tmp_path / "last.png")
    g.quit()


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


def test_sketch_bend_from_its_dialog(gui, tmp_path):
    reference, target, camera = session_parts()
    w = gui.open_filter("Sketch Bend")
    time.sleep(0.5)
    gui.fill(w, [json.dumps(reference), json.dumps(target), json.dumps(camera)])
    gui.dialog_button(w, "Copy")                      # what the dialog holds, as pymeshlab
    time.sleep(0.5)
    call = gui.clipboard()
    assert call.startswith("ms.apply_coord_sketch_bend(") and '"fov_y": 40.0' in call
    assert "MeshLab::" not in call
    log = gui.apply(w, "Sketch Bend")
    assert "failed" not in log
    gui.screenshot(tmp_path / "applied.png")
    gui.dialog_button(w, "Close")
    out = gui.export(tmp_path / "bent.ply")
    expect = in_process(lambda ms: ms.apply_coord_sketch_bend(
        reference=reference, target=target, camera=camera))
    got = exported(out)
    assert_same_to_float(got, expect)
    assert np.abs(got[0] - in_process(lambda ms: None)[0]).max() > 0.01   # the leg moved


def test_apply_sketch_session_from_its_dialog(gui, tmp_path):
    w = gui.open_filter("Apply Sketch Session")
    time.sleep(0.5)
    gui.fill(w, [str(SESSION)])                       # the file picker's text field
    gui.apply(w, "Apply Sketch Session")
    gui.dialog_button(w, "Close")
    out = gui.export(tmp_path / "session.ply")
    assert_same_to_float(exported(out), in_process(
        lambda ms: ms.apply_sketch_session(session=str(SESSION))))


@pytest.mark.faults
def test_a_failing_filter_says_why_and_leaves_the_mesh(gui, tmp_path):
    reference, target, _ = session_parts()
    w = gui.open_filter("Sketch Bend")
    time.sleep(0.5)
    gui.fill(w, [json.dumps(reference), json.dumps(target)])     # no camera
    with pytest.raises(RuntimeError) as e:            # MeshLab's message box, then its log
        gui.apply(w, "Sketch Bend")
    assert str(e.value).startswith("camera: required, a camera object"), e.value
    gui.dialog_button(w, "Close")
    out = gui.export(tmp_path / "same.ply")
    assert_same_to_float(exported(out), in_process(lambda ms: None))


@pytest.mark.faults
def test_a_recorded_mlx_script_from_filters_filter_script(gui, tmp_path):
    """A pipeline recorded in pymeshlab (save_filter_script) run from Filters > Show current
    filter script > Open Script > Apply Script."""
    reference, target, camera = session_parts()

    def bend(ms):
        ms.apply_coord_sketch_bend(reference=reference, target=target, camera=camera)
    expect = in_process(bend)
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(sample_mesh_dir() / "cow.obj"))
    bend(ms)
    mlx = tmp_path / "bend.mlx"
    ms.save_filter_script(str(mlx))
    # a script from anyone cannot choose the program the plugin runs (an old plugin's hidden
    # "executable" parameter did): this one names a program that would leave a mark
    mark = tmp_path / "ran"
    evil = tmp_path / "evil.sh"
    evil.write_text(f"#!/bin/sh\ntouch {mark}\nexit 1\n")
    evil.chmod(0o755)
    text = mlx.read_text()
    assert "executable" not in text
    mlx.write_text(text.replace("</filter>", f'  <Param type="RichString" value="{evil}" '
                                f'name="executable" description="" tooltip=""/>\n </filter>'))
    log = gui.run_filter_script(mlx)
    assert "failed" not in log
    out = gui.export(tmp_path / "script.ply")
    assert_same_to_float(exported(out), expect)
    assert not mark.exists()


def _wait(predicate, timeout=30.0):
    t_end = time.time() + timeout
    while time.time() < t_end:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    return predicate()


def _running(pid):
    try:                                         # a zombie nobody reaped has ended too
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_one_worker_serves_the_filter_runs_and_ends_with_meshlab(gui, tmp_path):
    """Python loads once per MeshLab process: the worker starts when the dialog opens, serves
    each Apply, is started again when it dies, and ends when MeshLab does."""
    import signal
    reference, target, camera = session_parts()
    w = gui.open_filter("Sketch Bend")
    first = _wait(gui.workers)                   # started by the dialog, before Apply
    assert len(first) == 1, first
    gui.fill(w, [json.dumps(reference), json.dumps(target), json.dumps(camera)])
    gui.apply(w, "Sketch Bend")
    gui.apply(w, "Sketch Bend")                  # the same bend again, on the bent cow
    assert gui.workers() == first                # the same process served both
    os.kill(first[0], signal.SIGKILL)            # a worker that died ...
    assert _wait(lambda: not _running(first[0]))
    gui.apply(w, "Sketch Bend")                  # ... is started again, and the run works
    second = gui.workers()
    assert len(second) == 1 and second != first
    print("Sketch Bend from the GUI, msec:", gui.applied_msec("Sketch Bend"))
    gui.dialog_button(w, "Close")
    out = gui.export(tmp_path / "thrice.ply")

    def thrice(ms):
        for _ in range(3):
            ms.apply_coord_sketch_bend(reference=reference, target=target, camera=camera)
    assert_same_to_float(exported(out), in_process(thrice))
    gui.quit()
    assert _wait(lambda: not _running(second[0]), timeout=10), "the worker outlived MeshLab"


def _silhouette(V, F, camera):
    """(h, w) bool: the pixels the mesh covers in ``camera`` (its faces filled)."""
    from PIL import Image, ImageDraw
    uv, _ = camera.project(V)
    img = Image.new("L", (camera.width, camera.height), 0)
    draw = ImageDraw.Draw(img)
    for f in F:
        draw.polygon([tuple(p) for p in uv[f]], fill=255)
    return np.asarray(img) > 0


def _shown(window_pixels, top, size):
    """(h, w) bool: what differs from the 3D view's background in a screenshot of MeshLab's
    window, the view's top-left corner at (0, ``top``): the background is a vertical gradient
    (each row's colour is that row's median, the mesh covering less than half of it); thin
    lines (the trackball's circle and axes, the view's border) opened away."""
    from scipy import ndimage
    w, h = size
    area = window_pixels[top:top + h, :w].astype(int)
    differs = np.abs(area - np.median(area, axis=1, keepdims=True)).max(axis=2) > 30
    return ndimage.binary_opening(differs, np.ones((3, 3)))


def _view_match(window_pixels, mask):
    """The best overlap (IoU) of ``mask`` with what the view shows, over the view's possible
    places in the window (its top edge); the bottom fifth (MeshLab's info panel) left out.
    Returns (IoU, top)."""
    h, w = mask.shape
    keep = np.zeros_like(mask)
    keep[: int(0.8 * h)] = True
    best = (0.0, 0)
    for top in range(0, window_pixels.shape[0] - h + 1):
        shown = _shown(window_pixels, top, (w, h))
        iou = (shown & mask & keep).sum() / max(1, ((shown | mask) & keep).sum())
        best = max(best, (float(iou), top), key=lambda b: b[0])
    return best


def _logged_views(gui):
    import re
    return re.findall(r"camera of the view: (\{.*\})", gui.read_log())


def _camera_of(text):
    from sketchdeform.camera import Camera
    view = json.loads(text)
    return Camera(view["width"], view["height"], view["intrinsic"], view["extrinsic"])


def _reference_in(cam, session=SESSION):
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


def _leg_strokes_in(cam):
    """The front leg the cow_leg session's reference runs along, as ``cam`` shows it, and a
    target that swings it 35 degrees in the image."""
    ref = _reference_in(cam)
    a = np.radians(35.0)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    tgt = ref[0] + (ref - ref[0]) @ rot.T
    return ref, tgt


def test_the_view_is_the_camera(gui, tmp_path):
    """Get shot (Current Trackball) makes MeshLab's 3D view the camera: strokes in the view's
    pixels bend the leg the user drew over; the camera the plugin logs is the view (the mesh it
    projects covers what MeshLab shows, bent and unbent), and pymeshlab given that camera
    computes the same bend."""
    w = gui.open_filter("Sketch Bend")
    time.sleep(0.5)
    reference, _, camera = session_parts()
    gui.fill(w, [json.dumps(reference), json.dumps(reference), json.dumps(camera)])
    gui.get_shot(w)
    with pytest.raises(RuntimeError) as e:              # a camera and a view: which one?
        gui.apply(w, "Sketch Bend")
    assert str(e.value).startswith("camera and view: both are set"), e.value
    gui.fill(w, ["[[1, 1], [2, 2]]", "[[1, 1], [3, 3]]", ""])    # camera emptied
    with pytest.raises(RuntimeError) as e:              # a stroke that misses ...
        gui.apply(w, "Sketch Bend")
    assert str(e.value).startswith("reference: no point of the stroke hits the model"), e.value
    found = _logged_views(gui)
    assert len(found) == 1                              # ... still shows the view's camera
    cam = _camera_of(found[0])

    V, F = exported(sample_mesh_dir() / "cow.obj")
    ref, tgt = _leg_strokes_in(cam)
    ref_j, tgt_j = json.dumps(np.round(ref, 2).tolist()), json.dumps(np.round(tgt, 2).tolist())
    gui.fill(w, [ref_j, tgt_j])
    gui.apply(w, "Sketch Bend")
    gui.dialog_button(w, "Close")
    time.sleep(1.0)
    shown = gui.window_image(gui.window)
    gui.screenshot(tmp_path / "bent_in_view.png")
    out = gui.export(tmp_path / "view_bend.ply")
    expect = in_process(lambda ms: ms.apply_coord_sketch_bend(
        reference=ref_j, target=tgt_j, camera=found[0]))
    got = exported(out)
    assert_same_to_float(got, expect)
    moved = np.linalg.norm(got[0] - V, axis=1)
    assert moved.max() > 0.05 and (moved < 1e-6).mean() > 0.5     # the leg, not the cow
    bent, unbent = _silhouette(got[0], got[1], cam), _silhouette(V, F, cam)
    iou, top = _view_match(shown, bent)
    assert iou > 0.9, iou                               # what MeshLab shows is that camera's view
    seen = _shown(shown, top, (cam.width, cam.height))
    changed = bent ^ unbent
    changed[int(0.8 * cam.height):] = False
    agree = float((seen[changed] == bent[changed]).mean())
    assert changed.sum() > 500 and agree > 0.9, (changed.sum(), agree)    # the leg, where it went
    print(f"view: IoU of the bent cow {iou:.3f}; of {changed.sum()} pixels the bend changed, "
          f"{100 * agree:.1f} % show the bent leg")


def test_a_live_window_opens_in_the_view_and_its_session_comes_back(gui, tmp_path):
    """Sketch in a Live Window with Get shot: the Open3D window opens at the 3D view's size in
    its camera; a bend drawn there with the mouse (xdotool) comes back into MeshLab when the
    window is closed with q: the session file has the view's camera, and the mesh is its
    replay."""
    from sketchdeform.harness.xdrive import LiveProcess
    from sketchdeform.session import read_session
    saved = tmp_path / "drawn.strokes.json"
    w = gui.open_filter("Sketch in a Live Window")
    time.sleep(0.5)
    gui.fill(w, [str(saved)])
    gui.get_shot(w, camera_field=1)
    done = gui.read_log().count("Applied filter: Sketch in a Live Window") + 1
    gui.dialog_button(w, "Apply")
    live = gui._find_window(LiveProcess.TITLE)
    cam = _camera_of(_logged_views(gui)[-1])
    _, _, width, height = gui.geometry(live)
    assert (width, height) == (cam.width, cam.height)   # the window has the view's size
    time.sleep(2.0)
    ref, tgt = _leg_strokes_in(cam)

    def drag(points):
        gui.xdo("mousemove", "--window", live, *np.round(points[0]).astype(int))
        time.sleep(0.05)
        gui.xdo("mousedown", "1")
        for x, y in np.round(points[1:]).astype(int):
            time.sleep(0.03)
            gui.xdo("mousemove", "--window", live, x, y)
        time.sleep(0.05)
        gui.xdo("mouseup", "1")

    def shown():
        return gui.window_image(live).astype(int)

    def wait_for_change(before, timeout=60.0):
        t_end = time.time() + timeout
        while time.time() < t_end:
            now = shown()
            if (np.abs(now - before).max(axis=2) > 16).mean() > 0.002:
                return now
            time.sleep(0.3)
        raise AssertionError("the live window did not change")

    gui.xdo("key", "--window", live, "b")               # bend mode
    first = shown()
    drag(ref)
    region = wait_for_change(first)                     # the region coloured by s
    drag(tgt)
    wait_for_change(region)                             # the bent leg
    time.sleep(1.0)
    gui.screenshot(tmp_path / "live_in_view.png")
    gui.xdo("key", "--window", live, "q", check=False)  # save and close
    gui.wait_for_log("Applied filter: Sketch in a Live Window", count=done)
    gui.dialog_button(w, "Close")
    session = read_session(saved)
    assert [op.type for op in session.operations] == ["bend"]
    assert np.allclose(session.camera.K, cam.K, rtol=0, atol=1e-9)
    assert np.allclose(session.camera.E, cam.E, rtol=0, atol=1e-9)
    out = gui.export(tmp_path / "live.ply")
    got = exported(out)
    assert_same_to_float(got, in_process(lambda ms: ms.apply_sketch_session(session=str(saved))))
    moved = np.linalg.norm(got[0] - in_process(lambda ms: None)[0], axis=1)
    assert moved.max() > 0.05 and (moved < 1e-6).mean() > 0.5


def _dense(P, step=3.0):
    """``P`` with a point every ``step`` pixels along it (a hand's drag sends many)."""
    P = np.asarray(P, float)
    t = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    s = np.linspace(0.0, t[-1], max(2, int(t[-1] / step) + 1))
    return np.column_stack([np.interp(s, t, P[:, 0]), np.interp(s, t, P[:, 1])])


def test_the_sketch_deform_tool_bends_a_leg_on_meshlab_s_own_view(gui, tmp_path):
    """MeshLab's Sketch Deform edit tool (Ctrl+Alt+K): a reference stroke dragged along the
    cow's leg in the 3D view colours the region by s at once; the mesh follows the target
    stroke while it is dragged, and the release applies the bend. The session the tool saves
    (s) replays with ``sketchdeform apply`` to the mesh MeshLab exports, to float rounding; u
    undoes it."""
    import re
    import subprocess

    from sketchdeform.session import read_session
    gui.key("ctrl+alt+k")
    gui.wait_for_log("camera of the view")
    cam = _camera_of(_logged_views(gui)[-1])
    origin = gui.view_origin(cam.width, cam.height)
    assert gui.xdo("search", "--onlyvisible", "--name", "^Sketch Deform$", check=False)  # panel
    ref, tgt = _leg_strokes_in(cam)

    def red(img):
        v = img[origin[1]:origin[1] + cam.height, origin[0]:origin[0] + cam.width].astype(int)
        return int(((v[..., 0] > 180) & (v[..., 1] < 90) & (v[..., 2] < 90)).sum())
    before = red(gui.window_image("root"))
    gui.drag(origin, _dense(ref))
    gui.wait_for_log("region of")
    time.sleep(1.0)
    gui.screenshot(tmp_path / "tool_region.png")
    assert red(gui.window_image("root")) > before + 20      # the region's tip (s = 1) is red

    gui.drag(origin, _dense(tgt, 2.0), pause=0.03)
    log = gui.wait_for_log("bend applied")
    updates = re.findall(r"drag: the mesh followed (\d+) times in ([\d.]+) s", log)
    assert updates and int(updates[-1][0]) >= 10, updates   # it followed the drag
    time.sleep(1.0)
    gui.screenshot(tmp_path / "tool_bent.png")
    gui.key("s")
    gui.wait_for_log("saved")
    session = tmp_path / "cow.strokes.json"                 # beside the mesh
    got = exported(gui.export(tmp_path / "tool_bend.ply"))
    replayed = tmp_path / "replayed.ply"
    done = subprocess.run([sys.executable, "-m", "sketchdeform", "apply", str(session), "-o",
                           str(replayed)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert_same_to_float(got, exported(replayed))
    V, F = exported(sample_mesh_dir() / "cow.obj")
    moved = np.linalg.norm(got[0] - V, axis=1)
    assert moved.max() > 0.05 and (moved < 1e-6).mean() > 0.5     # the leg, not the cow

    gui.key("u")
    gui.wait_for_log("undone")
    time.sleep(0.5)
    assert_same_to_float(exported(gui.export(tmp_path / "undone.ply", count=2)), (V, F))

    gui.key("t")                                   # twist the leg: its axis, then the amount
    gui.wait_for_log("mode: twist")
    gui.drag(origin, _dense(ref))
    gui.wait_for_log("twist: region of")
    gui.drag(origin, _dense([ref[0], ref[0] + [60.0, 0.0]]))     # 60 px right: 60 degrees
    gui.wait_for_log("twist applied")
    gui.key("s")
    gui.wait_for_log("saved", count=2)
    got = exported(gui.export(tmp_path / "tool_twist.ply", count=3))
    done = subprocess.run([sys.executable, "-m", "sketchdeform", "apply", str(session), "-o",
                           str(replayed)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert_same_to_float(got, exported(replayed))
    assert [op.type for op in read_session(session).operations] == ["twist"]   # bend undone
    assert np.linalg.norm(got[0] - V, axis=1).max() > 0.01
    print(f"tool: the mesh followed the drag {updates[-1][0]} times in {updates[-1][1]} s")


def test_the_sketch_deform_tool_survives_a_stroke_that_misses_and_its_worker_dying(gui,
                                                                                    tmp_path):
    """A stroke beside the mesh is one line in MeshLab's log and changes nothing; a worker
    killed mid-session is one line too, MeshLab goes on, and turning the tool off and on
    starts a new worker that bends as before. In an orthographic view (FOV below 5) a
    stroke is refused with a line saying how to widen it."""
    import subprocess
    gui.key("ctrl+alt+k")
    gui.wait_for_log("camera of the view")
    cam = _camera_of(_logged_views(gui)[-1])
    origin = gui.view_origin(cam.width, cam.height)
    gui.drag(origin, _dense([[5.0, 5.0], [40.0, 30.0]]))          # the background
    gui.wait_for_log("no point of the stroke hits the model")
    ref, tgt = _leg_strokes_in(cam)
    gui.drag(origin, _dense(ref))
    gui.wait_for_log("region of")
    worker = subprocess.run(["pgrep", "-P", str(gui.proc.pid), "-f", "meshlab-edit-worker"],
                            capture_output=True, text=True).stdout.split()
    assert len(worker) == 1, worker                                  # this MeshLab's own
    subprocess.run(["kill", "-9", worker[0]], check=True)
    gui.wait_for_log("meshlab-edit-worker' stopped")
    assert gui.proc.poll() is None                                   # MeshLab goes on
    V, F = exported(sample_mesh_dir() / "cow.obj")
    assert_same_to_float(exported(gui.export(tmp_path / "after_kill.ply")), (V, F))
    gui.key("ctrl+alt+k")                                            # off
    time.sleep(0.5)
    gui.key("ctrl+alt+k")                                            # on: a new worker
    gui.wait_for_log("camera of the view", count=2)
    gui.drag(origin, _dense(ref))
    gui.wait_for_log("region of", count=2)
    gui.drag(origin, _dense(tgt, 2.0))
    gui.wait_for_log("bend applied")
    got = exported(gui.export(tmp_path / "bent.ply", count=2))
    assert np.linalg.norm(got[0] - V, axis=1).max() > 0.05
    gui.key("Escape")                              # suspend the tool; Shift+wheel: FOV down
    gui.xdo("mousemove", origin[0] + cam.width // 2, origin[1] + cam.height // 2)
    gui.xdo("keydown", "shift")
    for _ in range(70):                            # 60 degrees to orthographic
        gui.xdo("click", "5")
        time.sleep(0.03)
    gui.xdo("keyup", "shift")
    gui.key("Escape")                              # resume: a stroke is refused, in words
    gui.drag(origin, _dense(ref))
    gui.wait_for_log("view is orthographic")
    assert_same_to_float(exported(gui.export(tmp_path / "ortho.ply", count=3)), got)


def _angle_between(E0, E1):
    """Degrees between two extrinsics' rotations."""
    R = np.asarray(E0)[:3, :3].T @ np.asarray(E1)[:3, :3]
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))


def test_the_sketch_deform_tool_turns_the_view_and_twists_the_neck_without_leaving_it(gui,
                                                                                    tmp_path):
    """With the tool on, a right drag turns MeshLab's view and the wheel zooms it, as MeshLab's
    own left drag and wheel do, and the mesh stays as it was. In MeshLab's front view the
    cow's neck runs along the view direction; turned to the side, the left button twists it
    (t, an axis stroke along the neck, an amount stroke), and the saved session (the new view
    recorded before the twist) replays with ``sketchdeform apply`` to what MeshLab exports."""
    import subprocess

    from sketchdeform.session import read_session
    gui.key("ctrl+alt+k")
    gui.wait_for_log("camera of the view")
    cam0 = _camera_of(_logged_views(gui)[-1])
    origin = gui.view_origin(cam0.width, cam0.height)
    y = origin[1] + cam0.height // 3
    gui.xdo("mousemove", origin[0] + cam0.width - 20, y)
    time.sleep(0.1)
    gui.xdo("mousedown", "3")
    for x in np.linspace(cam0.width - 20, 20, 40):      # right to left: the cow turns
        gui.xdo("mousemove", origin[0] + int(x), y)
        time.sleep(0.02)
    gui.xdo("mouseup", "3")
    gui.wait_for_log("the view moved")
    cam1 = _camera_of(_logged_views(gui)[-1])
    turned = _angle_between(cam0.E, cam1.E)
    assert turned > 45.0, turned
    for _ in range(2):                                  # the wheel: closer
        gui.xdo("click", "4")
        time.sleep(0.05)
    gui.wait_for_log("the view moved", count=2)
    cam2 = _camera_of(_logged_views(gui)[-1])
    assert _angle_between(cam1.E, cam2.E) < 0.5         # a zoom turns nothing ...
    assert not np.allclose(cam1.E[:3, 3], cam2.E[:3, 3])   # ... it moves the eye
    assert "MeshLab's Not editing action" not in gui.read_log()
    V, F = exported(sample_mesh_dir() / "cow.obj")
    assert_same_to_float(exported(gui.export(tmp_path / "turned.ply")), (V, F))

    neck = _reference_in(cam2, STROKES / "cow_neck_twist.strokes.json")
    assert len(neck) > 10 and np.linalg.norm(neck[-1] - neck[0]) > 40, neck   # seen side-on
    gui.key("t")                                        # the left button draws, no Esc
    gui.wait_for_log("mode: twist")
    gui.drag(origin, _dense(neck))
    gui.wait_for_log("twist: region of")
    time.sleep(0.5)
    gui.screenshot(tmp_path / "tool_turned_neck.png")
    gui.drag(origin, _dense([neck[0], neck[0] + [45.0, 0.0]]))      # 45 px: 45 degrees
    gui.wait_for_log("twist applied")
    time.sleep(0.5)
    gui.screenshot(tmp_path / "tool_turned_twisted.png")
    gui.key("s")
    gui.wait_for_log("saved")
    session = tmp_path / "cow.strokes.json"
    got = exported(gui.export(tmp_path / "twisted.ply", count=2))
    ops = read_session(session).operations
    assert [op.type for op in ops] == ["view", "twist"], ops
    assert np.allclose(ops[0].camera.E, cam2.E, atol=1e-6) and np.allclose(ops[0].camera.K, cam2.K)
    replayed = tmp_path / "replayed.ply"
    done = subprocess.run([sys.executable, "-m", "sketchdeform", "apply", str(session), "-o",
                           str(replayed)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert_same_to_float(got, exported(replayed))
    moved = np.linalg.norm(got[0] - V, axis=1)
    head = V[:, 2] > np.quantile(V[:, 2], 0.9)          # the head (+z), turned with the neck
    assert moved[head].mean() > 0.02 and (moved < 1e-6).mean() > 0.5, moved.max()
    print(f"tool: a right drag turned the view {turned:.1f} degrees")

    tmp = Path(gui.env["TMPDIR"])                       # the tool's copy of the mesh ...
    assert [p.name for p in tmp.iterdir() if (p / "mesh.sdmesh").is_file()]
    gui.key("ctrl+q")                                   # ... goes when MeshLab quits with it on
    assert gui.proc.wait(30) == 0
    assert not [p.name for p in tmp.iterdir() if (p / "mesh.sdmesh").is_file()]


def test_the_sketch_deform_tool_s_cut_line_handles_and_morph_in_meshlab_s_view(gui, tmp_path):
    """The tool's other controls, driven in MeshLab's view as a user does: p and a cut line
    across the leg (the part it cuts off shows gold and moves rigidly), b and the bend, a
    spline handle of the strip at the bottom of the view dragged up (the turning offset
    reshapes the bend), m (the morph plays and ends on the bend, kept in the session). The
    saved session holds all of it and replays to what MeshLab exports. Then l: the morph's
    frames as MeshLab layers, the last the bend and the first the cow, as exported."""
    import subprocess

    from sketchdeform.session import read_session
    from sketchdeform.spline_strip import SPLINE_S, SplineEditor
    gui.key("ctrl+alt+k")
    gui.wait_for_log("camera of the view")
    cam = _camera_of(_logged_views(gui)[-1])
    origin = gui.view_origin(cam.width, cam.height)
    ref, tgt = _leg_strokes_in(cam)

    def gold(img):
        v = img[origin[1]:origin[1] + cam.height, origin[0]:origin[0] + cam.width].astype(int)
        return int(((v[..., 0] > 170) & (v[..., 1] > 120) & (v[..., 2] < 80)).sum())
    gui.key("p")
    gui.wait_for_log("mode: partition")
    t = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ref, axis=0), axis=1))])
    at = np.array([np.interp(0.7 * t[-1], t, ref[:, 0]), np.interp(0.7 * t[-1], t, ref[:, 1])])
    along = ref[-1] - ref[0]
    across = np.array([-along[1], along[0]]) / np.linalg.norm(along)
    gui.drag(origin, _dense([at - 30 * across, at + 30 * across]))
    gui.wait_for_log("cut line 1 kept")
    gui.key("b")
    gui.wait_for_log("mode: bend")
    before = gold(gui.window_image("root"))
    gui.drag(origin, _dense(ref))
    gui.wait_for_log("region of")
    time.sleep(1.0)
    gui.screenshot(tmp_path / "tool_cut_region.png")
    assert gold(gui.window_image("root")) > before + 20        # the part cut off: gold
    gui.drag(origin, _dense(tgt, 2.0))
    gui.wait_for_log("bend applied")

    strip = SplineEditor("bend", np.column_stack([SPLINE_S, SPLINE_S]), cam.width, cam.height)
    x, y = strip.to_screen([[SPLINE_S[2], SPLINE_S[2]]])[0]  # the middle handle, up 20 px
    gui.drag(origin, [[x, y], [x, y - 7], [x, y - 14], [x, y - 20]], pause=0.05)
    gui.wait_for_log("turning offset F(s) set to")
    time.sleep(0.5)
    gui.screenshot(tmp_path / "tool_handle.png")
    shaped = exported(gui.export(tmp_path / "shaped.ply"))
    gui.key("m")
    gui.wait_for_log("morph: playing")
    time.sleep(4.0)                                              # 13 frames there and back
    gui.key("s")
    gui.wait_for_log("saved")
    got = exported(gui.export(tmp_path / "morphed.ply", count=2))
    assert_same_to_float(got, shaped)                            # the morph ends on the bend

    s = read_session(tmp_path / "cow.strokes.json")
    (op,) = s.operations
    assert op.type == "bend" and len(op.partition) == 1
    assert op.turning_offset is not None and op.turning_offset[2, 1] > SPLINE_S[2] + 0.1
    assert s.morph_operation == 0
    replayed = tmp_path / "replayed.ply"
    done = subprocess.run([sys.executable, "-m", "sketchdeform", "apply",
                           str(tmp_path / "cow.strokes.json"), "-o", str(replayed)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert_same_to_float(got, exported(replayed))
    V, F = exported(sample_mesh_dir() / "cow.obj")
    assert np.linalg.norm(got[0] - V, axis=1).max() > 0.05

    gui.key("l")                                  # the morph as MeshLab layers
    log = gui.wait_for_log("added the layers")
    names = ["cow_morph_0", "cow_morph_25", "cow_morph_50", "cow_morph_75", "cow_morph_100"]
    assert f"added the layers {', '.join(names)}" in log
    time.sleep(0.5)
    gui.screenshot(tmp_path / "tool_layers.png")
    gui.key("ctrl+alt+k")                         # the tool off; the last frame current
    time.sleep(0.5)
    gui.select_layer(5)
    last = exported(gui.export(tmp_path / "morph_100.ply", count=3))
    assert_same_to_float(last, got)               # the last frame is the bend
    gui.select_layer(1, current=5)
    assert_same_to_float(exported(gui.export(tmp_path / "morph_0.ply", count=4)), (V, F))
