"""The live session's controller (no window): modes, undo/redo, save and replay."""
import numpy as np
import pytest

from helpers import STROKES, screen_distance
from sketchdeform.controller import LiveController, controller_from_session
from sketchdeform.session import read_session
from sketchdeform.sketch import run_operations


@pytest.fixture()
def leg():
    return read_session(STROKES / "cow_leg.strokes.json")


@pytest.fixture()
def ctl(cow, leg, tmp_path):
    V, F = cow
    msgs = []
    c = LiveController(V, F, "builtin:cow", leg.camera, tmp_path / "s.strokes.json",
                       log=msgs.append)
    c.msgs = msgs
    return c


def drag(c, P, button="left"):
    P = np.asarray(P, float)
    c.press(*P[0], button=button)
    for p in P[1:-1]:
        c.move(*p)
    c.release(*P[-1])


def replay(path, V, F):
    s = read_session(path)
    return run_operations(V, F, s.operations)[-1] if s.operations else (V, F)


def test_bend_mode_applies_what_a_replay_gives(ctl, cow, leg):
    V, F = cow
    op = leg.operations[0]
    ctl.key("b")
    drag(ctl, op.reference)
    assert ctl.pending is not None and ctl.colours() is not None
    from sketchdeform.colours import BASE, RIGID
    from sketchdeform.live import vertex_colours
    from sketchdeform.region_of_interest import RIGID as RIGID_LABEL
    labels = ctl.pending.pre.region.labels
    col = vertex_colours(ctl.colours(), len(V))          # what the window shows
    assert (labels == RIGID_LABEL).any() and np.all(col[labels == RIGID_LABEL] == RIGID)
    assert np.all(col[np.isnan(ctl.colours())] == BASE)
    assert np.array_equal(ctl.U, V)                       # the reference alone moves nothing
    assert any("region of" in m for m in ctl.msgs)
    drag(ctl, op.target)
    assert ctl.pending is None and len(ctl.steps) == 1
    assert not np.array_equal(ctl.U, V)
    path = ctl.save()
    U, F2 = replay(path, V, F)
    assert np.array_equal(U, ctl.U) and np.array_equal(F2, ctl.F)
    assert ctl.autosave_path.is_file()
    assert np.array_equal(replay(ctl.autosave_path, V, F)[0], ctl.U)


def test_twist_and_scale_modes(ctl, cow):
    V, F = cow
    neck = read_session(STROKES / "cow_neck_twist.strokes.json").operations[0].reference
    ctl.key("t")
    drag(ctl, neck)
    drag(ctl, [[300, 500], [340, 500], [360, 500]])       # 60 px to the right: 60 degrees
    assert ctl.steps[-1].ops[-1].type == "twist"
    twisted = ctl.U
    ctl.key("c")
    drag(ctl, neck)
    drag(ctl, [[300, 500], [330, 500]])                  # bulge 1.3
    assert ctl.steps[-1].ops[-1].type == "scale"
    assert not np.array_equal(ctl.U, twisted)
    U, _ = replay(ctl.save(), V, F)
    assert np.array_equal(U, ctl.U)


def test_navigation_moves_the_camera_not_the_mesh(ctl, cow, leg):
    V, F = cow
    cam0 = ctl.camera
    drag(ctl, [[400, 300], [420, 310], [450, 320]])       # navigate is the first mode: orbit
    assert not np.array_equal(ctl.camera.E, cam0.E)
    ctl.scroll(2)
    assert np.array_equal(ctl.U, V) and not ctl.steps


def test_a_bend_after_panning_records_its_view(ctl, cow, leg):
    V, F = cow
    drag(ctl, [[400, 300], [380, 300]], button="right")   # pan: the scene follows the cursor
    assert not np.array_equal(ctl.camera.E, leg.camera.E)
    op = leg.operations[0]
    ctl.key("b")
    drag(ctl, op.reference - [20, 0])
    drag(ctl, op.target - [20, 0])
    assert len(ctl.steps) == 1
    saved = read_session(ctl.save())
    assert [o.type for o in saved.operations] == ["view", "bend"]
    U, _ = replay(ctl.output, V, F)
    assert np.array_equal(U, ctl.U) and not np.array_equal(U, V)


def test_undo_redo(ctl, cow, leg):
    V, F = cow
    op = leg.operations[0]
    ctl.key("b")
    drag(ctl, op.reference)
    drag(ctl, op.target)
    bent = ctl.U
    ctl.key("u")
    assert np.array_equal(ctl.U, V) and not ctl.steps
    assert read_session(ctl.autosave_path).operations == []
    ctl.key("r")
    assert np.array_equal(ctl.U, bent) and len(ctl.steps) == 1
    ctl.key("u")
    drag(ctl, op.reference)                               # a new operation clears redo
    drag(ctl, [[325, 418], [300, 470], [280, 500]])
    assert not ctl.redo_steps
    ctl.key("r")
    assert any("nothing to redo" in m for m in ctl.msgs)
    ctl.key("u")
    ctl.key("u")
    assert any("nothing to undo" in m for m in ctl.msgs)


def test_save_load_round_trip(ctl, cow, leg, tmp_path):
    V, F = cow
    op = leg.operations[0]
    ctl.key("b")
    drag(ctl, op.reference)
    drag(ctl, op.target)
    drag(ctl, [[400, 300], [420, 320]]) if ctl.mode == "navigate" else None
    path = ctl.save()
    s = read_session(path)
    back = controller_from_session(s, V, F, tmp_path / "again.strokes.json", log=None)
    assert np.array_equal(back.U, ctl.U) and len(back.steps) == len(ctl.steps)
    back.key("u")
    assert np.array_equal(back.U, V)


def test_stroke_that_misses_changes_nothing(ctl, cow):
    V, _ = cow
    ctl.key("b")
    drag(ctl, [[10, 10], [40, 20], [80, 30]])             # sky
    assert ctl.pending is None and not ctl.steps and np.array_equal(ctl.U, V)
    assert any("no point of the stroke hits the model" in m and "nothing changed" in m
               for m in ctl.msgs)
    ctl.key("t")
    drag(ctl, [[10, 10], [40, 20]])
    assert not ctl.steps and any("misses the model" in m for m in ctl.msgs)


def test_partition_lines_are_recorded_for_the_next_bend(ctl, cow, leg):
    V, F = cow
    op = leg.operations[0]
    ctl.key("p")
    drag(ctl, [[290, 490], [300, 492], [360, 495]])
    assert len(ctl.cuts) == 1 and np.array_equal(ctl.cuts[0], [[290, 490], [360, 495]])
    ctl.key("b")
    drag(ctl, op.reference)
    drag(ctl, op.target)
    saved = read_session(ctl.save())
    assert len(saved.operations[-1].partition) == 1 and not ctl.cuts


def test_escape_cancels_and_help_prints_keys(ctl, leg):
    ctl.key("b")
    drag(ctl, leg.operations[0].reference)
    assert ctl.pending is not None
    ctl.key("escape")
    assert ctl.pending is None
    ctl.key("h")
    assert "undo" in ctl.msgs[-1] and "twist" in ctl.msgs[-1]
    assert ctl.key("q") is False


@pytest.mark.parametrize("basis", ["off", "now"])
def test_the_mesh_follows_the_target_stroke_and_the_release_is_the_replay(ctl, cow, leg, basis,
                                                                           monkeypatch):
    """Each frame's preview is the bend into the stroke drawn so far (the per-stroke
    precomputation's cheap update: exactly, or through the drag's smoothing basis within
    0.1 px), before the joint relaxation; the release applies the operation as a replay
    does, relaxed."""
    from sketchdeform import tolerances
    from sketchdeform.operations import Bend
    from sketchdeform.sketch import apply_operation
    V, F = cow
    op = leg.operations[0]
    ctl.drag_basis = basis
    ctl.key("b")
    drag(ctl, op.reference)
    T = np.asarray(op.target)
    ctl.press(*T[0])
    shown = []
    for k in range(2, len(T) + 1, max(1, len(T) // 6)):
        ctl.move(*T[k - 1])
        assert ctl.update_preview() and not ctl.update_preview()     # once per frame
        shown.append(ctl.shown_positions().copy())
        part = Bend(op.camera, reference=op.reference, target=np.array(ctl.stroke))
        with monkeypatch.context() as m:
            m.setattr(tolerances, "RELAX_RINGS", ())
            want = apply_operation(V, F, part)[0]
        if basis == "off":
            assert np.array_equal(shown[-1], want)
        else:
            assert screen_distance(op.camera, shown[-1], want) < 0.1
    assert len(shown) >= 3 and not np.array_equal(shown[0], shown[-1])
    assert ctl.pending.pre.drag_ready == (basis != "off")
    assert np.array_equal(ctl.U, V)                       # nothing applied during the drag
    ctl.release(*T[-1])
    assert ctl.preview is None and np.array_equal(ctl.shown_positions(), ctl.U)
    U, _ = replay(ctl.save(), V, F)
    assert np.array_equal(U, ctl.U)


def test_the_preview_runs_as_an_operation_with_blas_pinned(ctl, leg, monkeypatch):
    """A frame's preview is an operation (``parallel.blas_threads``): the drag's products run
    on one BLAS thread, as a stroke's do, and the caller's BLAS threads come back after."""
    from threadpoolctl import threadpool_info, threadpool_limits

    from sketchdeform.sketch import BendStroke

    def blas_now():
        return {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}
    seen = []
    real = BendStroke.drag

    def observed(*a, **k):
        seen.append(blas_now())
        return real(*a, **k)
    monkeypatch.setattr(BendStroke, "drag", observed)
    op = leg.operations[0]
    ctl.drag_basis = "now"          # (a background build pins BLAS for the process meanwhile)
    ctl.key("b")
    drag(ctl, op.reference)
    T = np.asarray(op.target)
    with threadpool_limits(limits=2, user_api="blas"):
        outer = blas_now()
        if outer == {1}:
            pytest.skip("BLAS runs on one thread here: nothing to pin")
        ctl.press(*T[0])
        ctl.move(*T[len(T) // 2])
        assert ctl.update_preview()
        assert blas_now() == outer
    assert seen == [{1}]


def test_spline_handles_reshape_the_last_operation_and_replay(ctl, cow, leg):
    """After a bend its turning-offset strip shows; dragging a handle previews, the release
    redoes the bend with the control points, which the session records; undo goes back."""
    V, F = cow
    op = leg.operations[0]
    ctl.key("b")
    drag(ctl, op.reference)
    drag(ctl, op.target)
    bent = ctl.U.copy()
    ed = ctl.spline
    assert ed is not None and ed.kind == "bend" and ed.field == "turning_offset"
    assert np.allclose(ed.points[:, 1], ed.points[:, 0])      # F(s) = s: no offset yet
    assert any(k == "handle" for k, _ in ctl.strokes_to_draw())
    x, y = ed.to_screen(ed.points)[2]
    ctl.press(x, y)
    assert ed.grabbed == 2 and ctl.stroke is None            # a handle, not a stroke
    ctl.move(x, y - 30)
    assert ctl.update_preview() and not np.array_equal(ctl.shown_positions(), bent)
    ctl.release(x, y - 30)
    assert len(ctl.steps) == 1 and not np.array_equal(ctl.U, bent)
    saved = read_session(ctl.save())
    to = saved.operations[0].turning_offset
    assert to is not None and to[2, 1] > 0.5 + 0.2
    U, _ = replay(ctl.autosave_path, V, F)
    assert np.array_equal(U, ctl.U)
    ctl.undo()
    assert np.array_equal(ctl.U, bent) and len(ctl.steps) == 1
    assert read_session(ctl.autosave_path).operations[0].turning_offset is None
    ctl.redo()
    assert np.array_equal(ctl.U, U)


def test_twist_and_scale_handles(cyl, tmp_path):
    from sketchdeform.camera import Camera
    V, F = cyl
    cam = Camera.look_at(600, 600, [0, 0.5, 3.0], [0, 0.5, 0], [0, 1, 0], 30.0)
    c = LiveController(V, F, "builtin:cylinder", cam, tmp_path / "t.strokes.json", log=None)
    axis = cam.project(np.linspace([0, 0.25, 0], [0, 0.85, 0], 20))[0]
    for mode, second, field in (("t", [[300, 300], [360, 300]], "speed"),
                                ("c", [[300, 300], [340, 300]], "profile")):
        c.key(mode)
        drag(c, axis)
        drag(c, second)
        ed = c.spline
        assert ed.field == field
        x, y = ed.to_screen(ed.points)[3]
        c.press(x, y)
        c.move(x, y - 20)
        assert c.update_preview()
        c.release(x, y - 20)
        op = read_session(c.save()).operations[-1]
        assert getattr(op, field) is not None
        U, _ = replay(c.output, V, F)
        assert np.array_equal(U, c.U)


def test_morph_playback_is_kept_in_the_session(ctl, cow, leg):
    V, F = cow
    op = leg.operations[0]
    ctl.key("m")
    assert "morph" in ctl.last_error                     # nothing to morph yet
    ctl.key("b")
    drag(ctl, op.reference)
    drag(ctl, op.target)
    ctl.key("m")
    frames = []
    while ctl.advance_playback():
        frames.append(ctl.shown_positions().copy())
    assert len(frames) >= 20 and np.array_equal(frames[0], V) is False
    assert np.allclose(frames[0], V, atol=1e-9 * np.ptp(V))        # there: from the input
    assert np.array_equal(frames[-1], ctl.U)                        # and back to the result
    s = read_session(ctl.save())
    assert s.morph_operation == 0 and list(s.morph_frames) == [0, 0.25, 0.5, 0.75, 1]


def test_status_line_says_mode_next_stroke_and_last_error(ctl, leg):
    assert ctl.status().startswith("navigate:")
    ctl.key("b")
    assert ctl.status() == "bend: draw the reference stroke"
    drag(ctl, [[5, 5], [6, 40], [8, 80]])                # misses the cow
    assert "last error: " in ctl.status() and "hits the model" in ctl.status()
    drag(ctl, leg.operations[0].reference)
    assert ctl.status() == "bend: draw the target stroke"
    ctl.key("f")
    assert "refined on release" in ctl.status() and "refine on" in ctl.status()


def test_an_autosave_that_cannot_be_written_is_a_message_not_the_end(ctl, cow, leg):
    """The autosave's place cannot be written (here a folder stands there): the bend is
    applied and kept, one message says so once, and q's save still works."""
    V, F = cow
    ctl.autosave_path.mkdir()
    op = leg.operations[0]
    ctl.key("b")
    drag(ctl, op.reference)
    drag(ctl, op.target)                                   # no exception out of the window
    assert len(ctl.steps) == 1 and not np.array_equal(ctl.U, V)
    said = [m for m in ctl.msgs if m.startswith("autosave: cannot write")]
    assert len(said) == 1 and "q still saves" in said[0]
    assert "autosave" in ctl.status()
    ctl.key("u")
    ctl.key("r")                                           # still failing: not said again
    assert len([m for m in ctl.msgs if m.startswith("autosave: cannot write")]) == 1
    path = ctl.save()
    assert np.array_equal(replay(path, V, F)[0], ctl.U)


def test_smoothing_can_be_turned_off_for_the_next_operations(ctl, cow, leg):
    """o turns the parameters' smoothing (paper 5.4) off: the next bend's preview, its
    release and its replay are the unsmoothed bend (smooth false in the session); o again
    turns it back on. A first stroke waiting is dropped (it was precomputed the other way)."""
    from sketchdeform.operations import Bend
    from sketchdeform.sketch import apply_operation
    V, F = cow
    op = leg.operations[0]
    ctl.key("b")
    drag(ctl, op.reference)
    ctl.key("o")
    assert ctl.pending is None and "smoothing off" in ctl.status()
    drag(ctl, op.reference)
    drag(ctl, op.target)
    s = read_session(ctl.save())
    assert [o.smooth for o in s.operations if o.type == "bend"] == [False]
    plain = apply_operation(V, F, Bend(op.camera, reference=op.reference, target=op.target,
                                       smooth=False))[0]
    assert np.array_equal(ctl.U, plain)
    assert not np.array_equal(plain, apply_operation(V, F, op)[0])    # smoothing matters here
    ctl.key("o")
    assert ctl.smooth and "smoothing off" not in ctl.status()


def test_the_history_undoes_redoes_and_a_new_step_clears_the_redo():
    """History alone: undo then redo gives the steps back; a spline edit's replacement is
    undone to the step it replaced; a new step (not a replayed view) clears what was undone;
    only the last step keeps its per-stroke state; the views before each step."""
    from sketchdeform.camera import Camera
    from sketchdeform.history import History, Step
    from sketchdeform.operations import View
    cams = [Camera.look_at(64, 48, [0, 0, k + 2.0], [0, 0, 0], [0, 1, 0], 30.0) for k in range(3)]
    U = np.zeros((3, 3))
    F = np.array([[0, 1, 2]])
    h = History()
    a = Step([View(cams[1])], U, F, pre="a")
    b = Step([View(cams[2])], U, F, pre="b")
    h.push(a)
    h.push(b)
    assert a.pre is None and b.pre == "b" and h.last is b
    assert h.view_before(0, cams[0]) is cams[0] and h.view_before(2, cams[0]) is cams[2]
    edit = Step(b.ops, U, F, replaced=b)
    h.replace_last(edit)
    assert h.steps == [a, edit] and h.undo() and h.steps == [a, b] and h.redo_steps == [edit]
    assert h.redo() and h.steps == [a, edit] and not h.redo()
    assert h.undo() and h.undo() and h.steps == [a] and len(h.redo_steps) == 2
    h.push(Step([View(cams[0])], U, F), clear_redo=False)       # a replayed view keeps them
    assert len(h.redo_steps) == 2
    h.push(Step([View(cams[0])], U, F))
    assert h.redo_steps == [] and len(h.operations()) == 3
    while h.undo():
        pass
    assert h.steps == [] and not h.undo()


def test_the_caches_warmed_up_ahead_give_the_same_bend_and_are_built_once(cow, leg, tmp_path,
                                                                        monkeypatch):
    """``warm_up`` builds the mesh's adjacency, face groups, pose boxes, components and cut
    patches on a thread (a window opening); a stroke made while it still runs waits for it:
    the adjacency is built once, not beside it, and the bend is the one a controller without
    it makes, bitwise (the drag basis off: its thread is the only other one)."""
    import threading
    import time

    from sketchdeform import tolerances as tol
    from sketchdeform import topology
    monkeypatch.setattr(tol, "PATCH_MIN_VERTICES", 100)
    V, F = cow
    op = leg.operations[0]
    built = []
    plain = topology.vertex_adjacency

    def slow(F, n):                       # the warm-up still running as the stroke comes
        built.append(threading.current_thread().name)
        time.sleep(0.3)
        return plain(F, n)
    monkeypatch.setattr(topology, "vertex_adjacency", slow)
    out = {}
    for warm in (False, True):
        built.clear()
        c = LiveController(V, F, "builtin:cow", leg.camera, tmp_path / f"{warm}.strokes.json",
                           log=lambda m: None)
        c.drag_basis = "off"
        c.key("b")
        if warm:
            c.warm_up()
            c.warm_up()                   # once per controller
            t0 = time.perf_counter()
            while not built and time.perf_counter() < t0 + 10:
                time.sleep(0.01)          # the stroke comes while the adjacency is built
        drag(c, op.reference)
        drag(c, op.target)
        assert len(c.steps) == 1
        out[warm] = c.U
        if warm:
            assert built == ["sketchdeform-warm-up"]
            work = c._adj().work
            assert work.face_groups is not None and work.patches is not None
            assert work.components is not None
    assert np.array_equal(out[True], out[False]) and not np.array_equal(out[True], V)


def test_a_closing_window_stops_the_warm_up_after_the_cache_in_progress(cow, tmp_path,
                                                                        monkeypatch):
    """``stop_warm_up`` (a window closing) waits for the cache being built and leaves the
    rest unbuilt: no thread is left working as the process ends."""
    import threading
    import time

    from sketchdeform import topology
    V, F = cow
    plain, building = topology.vertex_adjacency, threading.Event()

    def slow(F, n):
        building.set()
        time.sleep(0.3)
        return plain(F, n)
    monkeypatch.setattr(topology, "vertex_adjacency", slow)
    c = LiveController(V, F, "builtin:cow", None, tmp_path / "s.strokes.json",
                       log=lambda m: None)
    c.warm_up()
    assert building.wait(10)
    thread = c._warming
    c.stop_warm_up()
    assert thread is not None and not thread.is_alive()
    work = c._adjacency.of(c.F, len(c.U)).work     # built once, by the thread
    assert work.face_groups is None and work.components is None
