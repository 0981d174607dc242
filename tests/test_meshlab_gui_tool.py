"""MeshLab's Sketch Deform edit tool in the real MeshLab 2025.07 GUI (Ctrl+Alt+K), driven under
Xvfb with xdotool the way a person uses it: strokes dragged on MeshLab's own view, keys, the
view turned inside the tool, the session saved and replayed with ``sketchdeform apply`` to
MeshLab's export. The GUI's build and fixtures are conftest.py's; the filters' dialogs are
test_meshlab_gui.py's."""
import re
import sys
import time
from pathlib import Path

import numpy as np

from gui_helpers import (
    angle_between,
    assert_same_to_float,
    camera_of,
    dense,
    exported,
    leg_strokes_in,
    logged_views,
    reference_in,
)
from helpers import STROKES
from sketchdeform.meshio import sample_mesh_dir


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
    cam = camera_of(logged_views(gui)[-1])
    origin = gui.view_origin(cam.width, cam.height)
    assert gui.xdo("search", "--onlyvisible", "--name", "^Sketch Deform$", check=False)  # panel
    ref, tgt = leg_strokes_in(cam)

    def red(img):
        v = img[origin[1]:origin[1] + cam.height, origin[0]:origin[0] + cam.width].astype(int)
        return int(((v[..., 0] > 180) & (v[..., 1] < 90) & (v[..., 2] < 90)).sum())
    before = red(gui.window_image("root"))
    gui.drag(origin, dense(ref))
    gui.wait_for_log("region of")
    time.sleep(1.0)
    gui.screenshot(tmp_path / "tool_region.png")
    assert red(gui.window_image("root")) > before + 20      # the region's tip (s = 1) is red

    gui.drag(origin, dense(tgt, 2.0), pause=0.03)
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
    gui.drag(origin, dense(ref))
    gui.wait_for_log("twist: region of")
    gui.drag(origin, dense([ref[0], ref[0] + [60.0, 0.0]]))     # 60 px right: 60 degrees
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
    cam = camera_of(logged_views(gui)[-1])
    origin = gui.view_origin(cam.width, cam.height)
    gui.drag(origin, dense([[5.0, 5.0], [40.0, 30.0]]))          # the background
    gui.wait_for_log("no point of the stroke hits the model")
    ref, tgt = leg_strokes_in(cam)
    gui.drag(origin, dense(ref))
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
    gui.drag(origin, dense(ref))
    gui.wait_for_log("region of", count=2)
    gui.drag(origin, dense(tgt, 2.0))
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
    gui.drag(origin, dense(ref))
    gui.wait_for_log("view is orthographic")
    assert_same_to_float(exported(gui.export(tmp_path / "ortho.ply", count=3)), got)


def test_the_sketch_deform_tool_turns_the_view_and_twists_the_neck_without_leaving_it(gui,
                                                                                    tmp_path):
    """With the tool on, a right drag turns MeshLab's view, the wheel zooms it and a right
    double click centres it, as MeshLab's own left drag, wheel and double click do, and the
    mesh stays as it was. In MeshLab's front view the
    cow's neck runs along the view direction; turned to the side, the left button twists it
    (t, an axis stroke along the neck, an amount stroke), and the saved session (the new view
    recorded before the twist) replays with ``sketchdeform apply`` to what MeshLab exports."""
    import subprocess

    from sketchdeform.session import read_session
    gui.key("ctrl+alt+k")
    gui.wait_for_log("camera of the view")
    cam0 = camera_of(logged_views(gui)[-1])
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
    cam1 = camera_of(logged_views(gui)[-1])
    turned = angle_between(cam0.E, cam1.E)
    assert turned > 45.0, turned
    for _ in range(2):                                  # the wheel: closer
        gui.xdo("click", "4")
        time.sleep(0.05)
    gui.wait_for_log("the view moved", count=2)
    cam2 = camera_of(logged_views(gui)[-1])
    assert angle_between(cam1.E, cam2.E) < 0.5         # a zoom turns nothing ...
    assert not np.allclose(cam1.E[:3, 3], cam2.E[:3, 3])   # ... it moves the eye
    assert "MeshLab's Not editing action" not in gui.read_log()
    V, F = exported(sample_mesh_dir() / "cow.obj")
    assert_same_to_float(exported(gui.export(tmp_path / "turned.ply")), (V, F))

    # a right double click centres the view on the point under it (MeshLab's double click):
    # the middle of the neck, which then projects to the middle of the view
    neck = reference_in(cam2, STROKES / "cow_neck_twist.strokes.json")
    x, y = neck[len(neck) // 2]
    gui.xdo("mousemove", origin[0] + int(round(x)), origin[1] + int(round(y)))
    time.sleep(0.1)
    gui.xdo("click", "--repeat", "2", "--delay", "80", "3")
    picked = re.findall(r"Recentering on point \[(\S+) (\S+) (\S+)\]",
                        gui.wait_for_log("Recentering on point"))[-1]
    gui.wait_for_log("the view moved", count=3)
    cam3 = camera_of(logged_views(gui)[-1])
    at, _ = cam3.project(np.array([picked], float))
    assert np.linalg.norm(at[0] - [cam3.width / 2, cam3.height / 2]) < 4.0, at
    assert angle_between(cam2.E, cam3.E) < 0.5                   # centred, not turned
    assert_same_to_float(exported(gui.export(tmp_path / "centred.ply", count=2)), (V, F))

    neck = reference_in(cam3, STROKES / "cow_neck_twist.strokes.json")
    assert len(neck) > 10 and np.linalg.norm(neck[-1] - neck[0]) > 40, neck   # seen side-on
    gui.key("t")                                        # the left button draws, no Esc
    gui.wait_for_log("mode: twist")
    gui.drag(origin, dense(neck))
    gui.wait_for_log("twist: region of")
    time.sleep(0.5)
    gui.screenshot(tmp_path / "tool_turned_neck.png")
    gui.drag(origin, dense([neck[0], neck[0] + [45.0, 0.0]]))      # 45 px: 45 degrees
    gui.wait_for_log("twist applied")
    time.sleep(0.5)
    gui.screenshot(tmp_path / "tool_turned_twisted.png")
    gui.key("s")
    gui.wait_for_log("saved")
    session = tmp_path / "cow.strokes.json"
    got = exported(gui.export(tmp_path / "twisted.ply", count=3))
    ops = read_session(session).operations
    assert [op.type for op in ops] == ["view", "twist"], ops
    assert np.allclose(ops[0].camera.E, cam3.E, atol=1e-6) and np.allclose(ops[0].camera.K, cam3.K)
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
    assert gui.quit_by_key("ctrl+q") == 0               # ... goes when MeshLab quits with it on
    assert not [p.name for p in tmp.iterdir() if (p / "mesh.sdmesh").is_file()]


def handles(img, origin, cam):
    """The spline strip's handles where the view shows them: in the tool's "handle" colour,
    at the strip's five s across the view; their (x, y) in the view's pixels, left to right
    (y: the middle of what that colour covers in the handle's column)."""
    from sketchdeform.colours import STROKE_RGB8
    from sketchdeform.spline_strip import SPLINE_S, STRIP_MARGIN_PX
    v = img[origin[1]:origin[1] + cam.height, origin[0]:origin[0] + cam.width].astype(int)
    mask = np.abs(v[..., :3] - STROKE_RGB8["handle"]).max(axis=2) < 24
    out = []
    for s in SPLINE_S:
        x = STRIP_MARGIN_PX + s * (cam.width - 2 * STRIP_MARGIN_PX)
        rows = np.flatnonzero(mask[:, min(int(round(x)), cam.width - 1)])
        assert len(rows) > 0, f"no handle drawn at x = {x}"
        out.append((x, float(rows.mean())))
    return out


def test_the_sketch_deform_tool_s_cut_line_handles_and_morph_in_meshlab_s_view(gui, tmp_path):
    """The tool's other controls, driven in MeshLab's view as a user does: p and a cut line
    across the leg (the part it cuts off shows gold and moves rigidly), b and the bend, a
    spline handle of the strip at the bottom of the view dragged up (the turning offset
    reshapes the bend), m (the morph plays and ends on the bend, kept in the session). The
    saved session holds all of it and replays to what MeshLab exports. Then l: the morph's
    frames as MeshLab layers, the last the bend and the first the cow, as exported."""
    import subprocess

    from sketchdeform.session import read_session
    from sketchdeform.spline_strip import SPLINE_S, STRIP_BOTTOM_PX
    gui.key("ctrl+alt+k")
    gui.wait_for_log("camera of the view")
    cam = camera_of(logged_views(gui)[-1])
    origin = gui.view_origin(cam.width, cam.height)
    ref, tgt = leg_strokes_in(cam)

    def gold(img):
        v = img[origin[1]:origin[1] + cam.height, origin[0]:origin[0] + cam.width].astype(int)
        return int(((v[..., 0] > 170) & (v[..., 1] > 120) & (v[..., 2] < 80)).sum())
    gui.key("p")
    gui.wait_for_log("mode: partition")
    t = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ref, axis=0), axis=1))])
    at = np.array([np.interp(0.7 * t[-1], t, ref[:, 0]), np.interp(0.7 * t[-1], t, ref[:, 1])])
    along = ref[-1] - ref[0]
    across = np.array([-along[1], along[0]]) / np.linalg.norm(along)
    gui.drag(origin, dense([at - 30 * across, at + 30 * across]))
    gui.wait_for_log("cut line 1 kept")
    gui.key("b")
    gui.wait_for_log("mode: bend")
    before = gold(gui.window_image("root"))
    gui.drag(origin, dense(ref))
    gui.wait_for_log("region of")
    time.sleep(1.0)
    gui.screenshot(tmp_path / "tool_cut_region.png")
    assert gold(gui.window_image("root")) > before + 20        # the part cut off: gold
    gui.drag(origin, dense(tgt, 2.0))
    gui.wait_for_log("bend applied")

    time.sleep(0.5)
    x, y = handles(gui.window_image("root"), origin, cam)[2]  # the middle handle, up 20 px
    assert y < cam.height - STRIP_BOTTOM_PX - 72    # above MeshLab's info area (6 lines)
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
