"""The real MeshLab 2025.07 GUI, built from the vendored sources (tests/meshlab_gui/build_gui.sh,
which .ci/run runs), driven under Xvfb with xdotool the way a person uses it: a mesh opened,
the sketch filters run from their dialogs (fields filled, Apply clicked), the result exported
with File > Export Mesh As and compared with pymeshlab's double-precision result; the view
read as a camera; a live window opened from it. A private HOME: no first-run dialog, no
network. The Sketch Deform edit tool's tests are test_meshlab_gui_tool.py's (a file of their
own, so that the two run on two workers)."""
import json
import os
import time

import numpy as np
import pymeshlab
import pytest

from gui_helpers import (
    SESSION,
    assert_same_to_float,
    camera_of,
    exported,
    in_process,
    leg_strokes_in,
    logged_views,
    running,
    session_parts,
    shown_mask,
    silhouette,
    view_match,
    wait,
)
from sketchdeform.meshio import sample_mesh_dir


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


def test_one_worker_serves_the_filter_runs_and_ends_with_meshlab(gui, tmp_path):
    """Python loads once per MeshLab process: the worker starts when the dialog opens, serves
    each Apply, is started again when it dies, and ends when MeshLab does."""
    import signal
    reference, target, camera = session_parts()
    w = gui.open_filter("Sketch Bend")
    first = wait(gui.workers)                   # started by the dialog, before Apply
    assert len(first) == 1, first
    gui.fill(w, [json.dumps(reference), json.dumps(target), json.dumps(camera)])
    gui.apply(w, "Sketch Bend")
    gui.apply(w, "Sketch Bend")                  # the same bend again, on the bent cow
    assert gui.workers() == first                # the same process served both
    os.kill(first[0], signal.SIGKILL)            # a worker that died ...
    assert wait(lambda: not running(first[0]))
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
    assert wait(lambda: not running(second[0]), timeout=10), "the worker outlived MeshLab"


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
    found = logged_views(gui)
    assert len(found) == 1                              # ... still shows the view's camera
    cam = camera_of(found[0])

    V, F = exported(sample_mesh_dir() / "cow.obj")
    ref, tgt = leg_strokes_in(cam)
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
    bent, unbent = silhouette(got[0], got[1], cam), silhouette(V, F, cam)
    iou, top = view_match(shown, bent)
    assert iou > 0.9, iou                               # what MeshLab shows is that camera's view
    seen = shown_mask(shown, top, (cam.width, cam.height))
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
    cam = camera_of(logged_views(gui)[-1])
    _, _, width, height = gui.geometry(live)
    assert (width, height) == (cam.width, cam.height)   # the window has the view's size
    time.sleep(2.0)
    ref, tgt = leg_strokes_in(cam)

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
