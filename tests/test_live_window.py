"""End to end in a real Open3D window under Xvfb, driven by xdotool: a bend drawn on the
cow's leg, saved, replayed by ``sketchdeform apply`` to exactly the vertices the window
showed."""
import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from sketchdeform.harness.xdrive import (
    Display,
    LiveProcess,
    missing_tools,
    start_session,
)
from sketchdeform.meshio import load_mesh
from sketchdeform.session import read_session

MISSING = missing_tools()
pytestmark = pytest.mark.skipif(
    bool(MISSING), reason=f"window test needs {', '.join(MISSING)} "
                          f"(apt-get install xvfb xdotool; .ci/run installs them)")


@pytest.fixture()
def display():
    d = Display()
    yield d
    d.close()


def test_drawn_bend_replays_to_the_shown_vertices(display, tmp_path):
    live = LiveProcess(display, tmp_path, start_session(tmp_path))
    try:
        live.draw_leg_bend()          # first frame, region coloured by s, the bent mesh
        shots = live.wait_for_shots(3)
        live.wait_for_mesh_shots(2)   # the bent mesh on screen
        rc = live.quit()
    finally:
        live.kill()
    log = live.read_log()
    assert rc == 0, log
    assert "bend applied" in log
    session = read_session(live.out)
    assert [op.type for op in session.operations] == ["bend"]
    shown = np.load(live.shown)
    V, F = load_mesh("builtin:cow")
    assert shown.shape == V.shape and not np.array_equal(shown, V)
    out = tmp_path / "replayed.ply"
    r = subprocess.run([sys.executable, "-m", "sketchdeform.cli", "apply", str(live.out), "-o",
                        str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    U, F2 = load_mesh(str(out))
    assert np.array_equal(F2, F)
    assert np.array_equal(U, shown)                  # exactly what the window showed
    # the window's picture changed with the drag
    before = np.asarray(Image.open(shots[0]).convert("RGB"), dtype=np.int16)
    after = np.asarray(Image.open(sorted(live.shots.glob("*_mesh.png"))[-1]).convert("RGB"),
                       dtype=np.int16)
    changed = (np.abs(before - after).max(axis=2) > 16).mean()
    assert changed > 0.002, changed
    region = np.asarray(Image.open(shots[1]).convert("RGB"), dtype=np.int16)
    assert ((region[..., 0] > 180) & (region[..., 1] < 90)).sum() > 50   # red end of the ramp
    assert (tmp_path / "out.autosave.strokes.json").is_file()


def test_stroke_that_misses_says_so_and_changes_nothing(display, tmp_path):
    live = LiveProcess(display, tmp_path, start_session(tmp_path))
    try:
        live.wait_for_shots(1)
        live.key("b")
        live.drag([(20, 20), (60, 30), (100, 40)])   # the sky
        live.key("s")
        rc = live.quit()
    finally:
        live.kill()
    log = live.read_log()
    assert rc == 0, log
    assert "no point of the stroke hits the model" in log
    assert read_session(live.out).operations == []
    V, _ = load_mesh("builtin:cow")
    assert np.array_equal(np.load(live.shown), V)


def test_a_display_with_no_server_and_a_huge_size_are_one_line(tmp_path):
    import os
    env = dict(os.environ, DISPLAY=":4321")              # nothing listens there
    r = subprocess.run([sys.executable, "-m", "sketchdeform", "live", "builtin:cow", "-o",
                        str(tmp_path / "s.strokes.json")], capture_output=True, text=True,
                       env=env, timeout=120)
    assert r.returncode == 2 and "does not answer" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    r = subprocess.run([sys.executable, "-m", "sketchdeform", "live", "builtin:cow",
                        "--size", "100000", "100000"], capture_output=True, text=True,
                       env=env, timeout=120)
    assert r.returncode == 2 and "--size" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.faults
@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP"])     # a kill; its terminal closed
def test_a_signal_saves_the_session(display, tmp_path, signame):
    import signal
    live = LiveProcess(display, tmp_path, start_session(tmp_path))
    try:
        live.draw_leg_bend()
        live.proc.send_signal(getattr(signal, signame))
        assert live.proc.wait(60) == 0, live.read_log()
    finally:
        live.kill()
    s = read_session(live.out)
    assert [o.type for o in s.operations][-1] == "bend"


@pytest.mark.faults
def test_the_display_going_away_saves_the_session(tmp_path):
    """The X server ends under the window (it crashed, the desktop session ended): Xlib
    would end the process at once; the window saves the session first."""
    own = Display()
    try:
        live = LiveProcess(own, tmp_path, start_session(tmp_path))
        try:
            live.draw_leg_bend()
            own.proc.kill()                                 # the X server is gone
            own.proc.wait(10)
            live.proc.wait(60)
        finally:
            live.kill()
    finally:
        own.close()
    log = live.read_log()
    assert "the display went away: saving the session" in log, log
    assert [o.type for o in read_session(live.out).operations][-1] == "bend"


def test_live_starts_in_an_open3d_view(display, tmp_path):
    """``live --camera`` with the view JSON Open3D copies (no window size in it: --size gives
    it): the window opens in that view, and the session records it as its camera."""
    import json

    from test_camera import VIEW

    from sketchdeform.operations import parse_camera
    view = tmp_path / "view.json"
    view.write_text(json.dumps({"class_name": "ViewTrajectory", "trajectory": [VIEW]}))
    out = tmp_path / "v.strokes.json"
    r = subprocess.run([sys.executable, "-m", "sketchdeform", "live", "builtin:cow", "--camera",
                        str(view), "--size", "640", "480", "-o", str(out), "--max-seconds",
                        "2"], capture_output=True, text=True, env=display.env(tmp_path),
                       timeout=120)
    assert r.returncode == 0, r.stderr
    cam, want = read_session(out).camera, parse_camera(VIEW, size=(640, 480))
    assert np.allclose(cam.K, want.K, rtol=0, atol=1e-9)
    assert np.allclose(cam.E, want.E, rtol=0, atol=1e-12)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(VIEW | {"zoom": -1}))
    r = subprocess.run([sys.executable, "-m", "sketchdeform", "live", "builtin:cow", "--camera",
                        str(bad), "-o", str(tmp_path / "w.strokes.json")], capture_output=True,
                       text=True, env=display.env(tmp_path), timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "--camera: zoom must be a positive number" in r.stderr
    assert not (tmp_path / "w.strokes.json").exists()


def test_the_mesh_follows_the_drag_and_the_last_frame_is_the_replay(display, tmp_path):
    """A target stroke dragged slowly: the window shows the mesh following it (drag frames
    that differ from each other), and what it shows at the end is what ``apply`` replays; a
    spline handle dragged after the bend reshapes it, and the session records it."""
    live = LiveProcess(display, tmp_path, start_session(tmp_path))
    try:
        live.draw_leg_bend(pause=0.08)
        live.wait_for_mesh_shots(2)
        live.drag([(400, 550), (400, 540), (400, 530), (400, 520)], pause=0.08)  # s = 0.5
        live.wait_for_mesh_shots(3)
        rc = live.quit()
    finally:
        live.kill()
    log = live.read_log()
    assert rc == 0, log
    drags = sorted(live.shots.glob("*_drag.png"))
    assert len(drags) >= 3, (sorted(p.name for p in live.shots.iterdir()), log)
    imgs = [np.asarray(Image.open(p).convert("RGB"), dtype=np.int16) for p in drags]
    differ = [(np.abs(a - b).max(axis=2) > 16).mean() for a, b in zip(imgs[:-1], imgs[1:],
                                                                      strict=True)]
    assert sum(d > 1e-4 for d in differ) >= 2, differ          # it moved while dragged
    stats = json.loads(live.stats.read_text())
    assert stats["drag_updates"] >= 3
    session = read_session(live.out)
    assert "turning offset F(s) set to" in log
    assert session.operations[-1].turning_offset is not None
    out = tmp_path / "replayed.ply"
    r = subprocess.run([sys.executable, "-m", "sketchdeform.cli", "apply", str(live.out), "-o",
                        str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    U, _ = load_mesh(str(out))
    assert np.array_equal(U, np.load(live.shown))
    first = np.asarray(Image.open(sorted(live.shots.glob("*.png"))[0]).convert("RGB"))
    assert (first[4:24, 4:300].max(axis=2) < 80).sum() > 100        # the status line's text


def test_a_mesh_over_the_display_budget_is_drawn_through_a_stand_in(display, tmp_path):
    """``--display-faces``: the cow (5.8k triangles) drawn through a stand-in of at most 1500
    (what a scan gets by default): the window draws the stand-in's faces over some of the
    mesh's vertices, the bend is made on the whole mesh, and what the window shows is the
    replay's positions at those vertices, bitwise."""
    from sketchdeform.topology import display_proxy
    live = LiveProcess(display, tmp_path, start_session(tmp_path), extra=["--display-faces",
                                                                          1500])
    try:
        live.draw_leg_bend()
        live.wait_for_mesh_shots(2)
        rc = live.quit()
    finally:
        live.kill()
    log = live.read_log()
    assert rc == 0 and "bend applied" in log, log
    stats = json.loads(live.stats.read_text())
    V, F = load_mesh("builtin:cow")
    assert stats["triangles"] == len(F) and 500 < stats["drawn_triangles"] <= 1500
    proxy = display_proxy(V, F, 1500)
    assert len(proxy.triangles()) == stats["drawn_triangles"]
    out = tmp_path / "replayed.ply"
    r = subprocess.run([sys.executable, "-m", "sketchdeform.cli", "apply", str(live.out), "-o",
                        str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    U, _ = load_mesh(str(out))
    shown = np.load(live.shown)
    assert not np.array_equal(U, V)
    assert np.array_equal(shown, U[proxy.vertices])     # the stand-in of the bent mesh
    shot = np.asarray(Image.open(sorted(live.shots.glob("*_mesh.png"))[-1]).convert("RGB"))
    assert (shot.max(axis=2) < 235).mean() > 0.05          # the mesh is drawn, not blank
