"""The worker behind MeshLab's Sketch Deform edit tool (``sketchdeform meshlab-edit-worker``),
spoken to over its line protocol as the tool speaks to it: a mesh handed over, pointer events
in pixels of the view, answers with the shown positions and the region's colours in a result
file. The real tool in the real GUI is tests/test_meshlab_gui_tool.py's."""
import io
import json

import numpy as np
import pytest

from helpers import STROKES
from sketchdeform.filters import FilterResult
from sketchdeform.meshio import write_sdmesh
from sketchdeform.meshlab_edit import EDIT_PROTOCOL, region_rgba, serve
from sketchdeform.operations import Bend
from sketchdeform.session import read_session
from sketchdeform.sketch import apply_operation, replay
from sketchdeform.spline_strip import STRIP_BOTTOM_PX


class Worker:
    """The worker's loop fed one request at a time (as the tool does: one in flight), each
    answer's positions applied to ``shown`` as the tool applies them to MeshLab's mesh."""

    def __init__(self, folder, V):
        self.folder = folder
        self.result = folder / "result.sdres"
        self.V = V

    def ask(self, *requests):
        out = io.StringIO()
        self.shown = self.V.copy()

        def feed():
            for r in requests:
                yield json.dumps(r) + "\n"
                last = json.loads(out.getvalue().splitlines()[-1])   # its answer
                if last.get("mesh"):
                    self.take(self.read())
        serve(requests=feed(), replies=out)
        lines = [json.loads(line) for line in out.getvalue().splitlines()]
        assert lines[0]["protocol"] == EDIT_PROTOCOL
        return lines[1:]

    def start(self, F, camera, file="", session="s.strokes.json"):
        """The tool's start request on (``self.V``, ``F``) seen by ``camera`` (a dict)."""
        write_sdmesh(self.folder / "cow.sdmesh", self.V, F)
        self.camera = camera
        return {"start": {"mesh": str(self.folder / "cow.sdmesh"), "file": file,
                          "session": str(self.folder / session), "camera": camera}}

    def ev(self, events, camera=None):
        """An events request, in the start's camera unless another is given."""
        return {"events": events, "camera": camera or self.camera, "result": str(self.result)}

    def take(self, r: FilterResult):
        if r.moved is not None:
            idx, P, n = r.moved
            assert n == len(self.shown)
            self.shown[idx] = P
        else:
            self.shown = r.mesh[0].copy()

    def read(self) -> FilterResult:
        return FilterResult.from_bytes(self.result.read_bytes())


def stroke_events(P, step=1):
    P = np.asarray(P, float)
    ev = [["press", *P[0], "left"]]
    ev += [["move", *p] for p in P[1:-1:step]]
    return ev + [["release", *P[-1]]]


@pytest.fixture
def leg():
    return read_session(STROKES / "cow_leg.strokes.json").operations[0]


def test_a_bend_drawn_over_the_protocol_is_what_its_saved_session_replays(cow, leg, tmp_path):
    V, F = cow
    w = Worker(tmp_path, V)
    write_sdmesh(tmp_path / "cow.sdmesh", V, F)
    cam = leg.camera.to_dict()
    session = tmp_path / "cow.strokes.json"
    start = {"start": {"mesh": str(tmp_path / "cow.sdmesh"), "file": str(tmp_path / "cow.obj"),
                       "session": str(session), "camera": cam}}
    ref = {"events": stroke_events(leg.reference), "camera": cam, "result": str(w.result)}
    T = np.asarray(leg.target, float)
    half = {"events": stroke_events(T)[:-1][:len(T) // 2], "camera": cam,
            "result": str(w.result)}
    rest = {"events": [["move", *p] for p in T[len(T) // 2:]] + [["release", *T[-1]]],
            "camera": cam, "result": str(w.result)}
    save = {"events": [["key", "s"]], "camera": cam, "result": str(w.result)}
    a = w.ask(start, ref)
    assert a[0]["ok"] and a[0]["status"].startswith("bend: draw the reference")
    assert a[1]["colours"] and not a[1]["mesh"]
    assert any("region of" in m for m in a[1]["messages"])
    assert [k for k, _ in a[1]["strokes"]] == ["reference"]
    col = w.read().vertex_colors
    assert col.shape == (len(V), 4) and 0 < (col[:, 3] > 0).sum() < len(V)

    b = w.ask(start, ref, half)[2]                 # mid-drag: the mesh follows the target
    assert b["mesh"] and b["previews"] == 1
    moved = w.read().moved
    assert 0 < len(moved[0]) < len(V) and np.abs(w.shown - V).max() > 0   # the leg's rows
    assert [k for k, _ in b["strokes"]] == ["reference", "target"]

    c = w.ask(start, ref, half, rest, save)
    assert c[3]["mesh"] and c[3]["colours"]        # applied; the region is no longer shown
    assert not c[4]["mesh"]                        # saving changes nothing shown
    want = apply_operation(V, F, Bend(leg.camera, reference=leg.reference, target=T))[0]
    assert np.array_equal(w.shown, want)           # the release is the replay's operation
    assert any("saved" in m for m in c[4]["messages"])
    s = read_session(session)
    got, _ = replay(V, F, s.operations)
    assert np.array_equal(got, want)
    assert s.mesh == "cow.obj"


def test_undo_a_moved_view_and_bad_requests(cow, leg, tmp_path):
    V, F = cow
    w = Worker(tmp_path, V)
    cam = leg.camera.to_dict()
    start, ev = w.start(F, cam), w.ev
    bend = [ev(stroke_events(leg.reference)), ev(stroke_events(leg.target))]
    r = w.ask(start, *bend, ev([["key", "u"]]))
    assert r[2]["mesh"] and r[3]["mesh"]
    assert np.array_equal(w.shown, V)                            # undone: the mesh again
    E = np.array(cam["extrinsic"], float)
    E[0, 3] += 0.05                                # the view slid sideways
    moved = dict(cam, extrinsic=E.tolist())
    r = w.ask(start, bend[0], ev(stroke_events(leg.target), moved))   # a first stroke, then
    assert any("view moved" in m for m in r[2]["messages"]) and not r[2]["mesh"]   # moves
    r = w.ask({"events": [], "result": str(w.result)})
    assert "start one first" in r[0]["error"]
    r = w.ask(start, ev([["wiggle", 1, 2]]), ev([["press"]]), ev([["move", 1, "x"]]),
              ev([["key", 3]]))
    assert "unknown event" in r[1]["error"] and "unknown event" in r[4]["error"]
    assert "needs x and y" in r[2]["error"] and "needs x and y" in r[3]["error"]
    r = w.ask(start, ev([["key", "q"]]))
    assert "not in MeshLab" in r[1]["messages"][0]
    r = w.ask({"start": {"mesh": str(tmp_path / "missing.sdmesh"), "camera": cam}})
    assert "error" in r[0]


def test_region_colours():
    c = region_rgba(np.array([np.nan, 0.0, 1.0, np.inf]))
    assert c[:, 3].tolist() == [0, 255, 255, 255]
    assert c[1, 2] > c[1, 0] and c[2, 0] > c[2, 2]               # blue at 0, red at 1
    assert region_rgba(None) is None


def test_the_result_file_reads_back_what_was_written():
    """``FilterResult.from_bytes`` reads every record ``to_bytes`` writes (the plugin's reader
    reads the same records; the real-GUI tests read them there)."""
    from sketchdeform.filters import Layer
    from sketchdeform.refinement import FaceLineage, InputOrigin
    rng = np.random.default_rng(0)
    V, F = rng.random((5, 3)), np.array([[0, 1, 2], [2, 3, 4]], np.int32)
    origin = InputOrigin(4, np.array([[0, 1, 2]]), np.array([[0.5, 0.5, 0]]),
                         FaceLineage(np.array([0, 0]), rng.random((2, 3, 3))))
    r = FilterResult(mesh=(V, F), quality=rng.random(5), origin=origin,
                     vertex_selection=np.array([1, 0, 1, 0, 1], bool),
                     face_selection=np.array([0, 1], bool),
                     vertex_colors=rng.integers(0, 256, (5, 4)).astype(np.uint8),
                     moved=(np.array([1, 3]), rng.random((2, 3)), 5),
                     layers=[Layer("morph_0.500", V + 1, F)], log=["one", "two é"])
    b = FilterResult.from_bytes(r.to_bytes())
    assert np.array_equal(b.mesh[0], V) and np.array_equal(b.mesh[1], F)
    assert np.array_equal(b.quality, r.quality)
    assert np.array_equal(b.vertex_selection, r.vertex_selection)
    assert np.array_equal(b.face_selection, r.face_selection)
    assert np.array_equal(b.vertex_colors, r.vertex_colors)
    assert np.array_equal(b.moved[0], [1, 3]) and np.array_equal(b.moved[1], r.moved[1])
    assert b.moved[2] == 5
    assert b.layers[0].name == "morph_0.500" and np.array_equal(b.layers[0].V, V + 1)
    assert b.log == r.log
    assert b.origin.n_input == 4 and np.array_equal(b.origin.vertex_from, [[0, 1, 2]])
    assert np.array_equal(b.origin.vertex_weights, origin.vertex_weights)
    assert np.array_equal(b.origin.lineage.parent, [0, 0])
    assert np.array_equal(b.origin.lineage.weights, origin.lineage.weights)
    with pytest.raises(Exception, match="cut short"):
        FilterResult.from_bytes(r.to_bytes()[:-3])


def test_the_morph_plays_a_frame_an_answer_and_ends_on_the_bend(cow, leg, tmp_path):
    """m after a bend: each answer brings the next in-between (``playing`` until the last),
    the way the tool asks for them, and the playback ends on the bend."""
    V, F = cow
    w = Worker(tmp_path, V)
    start, ev = w.start(F, leg.camera.to_dict()), w.ev
    bend = [ev(stroke_events(leg.reference)), ev(stroke_events(leg.target))]
    r = w.ask(start, *bend, ev([["key", "m"]]), *[ev([]) for _ in range(40)])
    bent = apply_operation(V, F, Bend(leg.camera, reference=leg.reference,
                                      target=leg.target))[0]
    playing = [a["playing"] for a in r[3:]]
    assert playing[0] and not playing[-1]
    assert sum(playing) >= 20 and all(a["mesh"] for a in r[3:3 + sum(playing)])
    assert np.array_equal(w.shown, bent)


def test_l_sends_the_last_bend_s_morph_as_layers_on_meshlab_s_vertices(cow, leg, tmp_path):
    """l (the tool's own key): the last bend's morph frames 0, 0.25 .. 1 come back as layers
    on MeshLab's vertices and faces, frame 0 the mesh before the bend
    and 1 the bend, what the morph filter makes; the session keeps the morph. Before a bend,
    l is one line and sends nothing."""
    from sketchdeform.filters import run_filter
    V, F = cow
    w = Worker(tmp_path, V)
    start, ev = w.start(F, leg.camera.to_dict()), w.ev
    early = w.ask(start, ev([["key", "l"]]))[1]
    assert early["layers"] == 0 and any("bend first" in m for m in early["messages"])
    keys = w.ask(start, ev([["key", "h"]]))[1]["messages"][0]     # the tool's key map
    assert "l the last bend's morph as layers" in keys and "q quit" not in keys
    bend = [ev(stroke_events(leg.reference)), ev(stroke_events(leg.target))]
    r = w.ask(start, *bend, ev([["key", "l"]]), ev([["key", "s"]]))
    assert r[3]["layers"] == 5 and not r[3]["mesh"]
    layers = w.read().layers
    assert [ly.name for ly in layers] == ["morph_0", "morph_25", "morph_50", "morph_75",
                                          "morph_100"]
    bent = apply_operation(V, F, Bend(leg.camera, reference=leg.reference,
                                      target=leg.target))[0]
    assert all(ly.V.shape == V.shape and np.array_equal(ly.F, F) for ly in layers)
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    assert np.abs(layers[0].V - V).max() < 1e-12 * diag           # measured 1e-16
    assert np.abs(layers[-1].V - bent).max() < 1e-12 * diag
    assert np.array_equal(w.shown, bent)                  # the mesh shown stays the bend
    filt = run_filter("generate_sketch_morph_frames", {
        "reference": json.dumps(np.asarray(leg.reference).tolist()),
        "target": json.dumps(np.asarray(leg.target).tolist()),
        "camera": json.dumps(leg.camera.to_dict()),
        "frames": json.dumps([0.0, 0.25, 0.5, 0.75, 1.0])}, V, F).layers
    assert [ly.name for ly in filt] == [ly.name for ly in layers]
    for a, b in zip(filt, layers, strict=True):
        assert np.array_equal(a.V, b.V)                   # the morph filter's, bitwise
    s = read_session(tmp_path / "s.strokes.json")
    assert s.morph_operation == 0 and list(s.morph_frames) == [0.0, 0.25, 0.5, 0.75, 1.0]


def test_a_refined_bend_comes_back_on_meshlab_s_vertices_with_its_origin(leg, tmp_path):
    """The cow as MeshLab holds it (2904 vertices: one pinched seam the worker welds), a bend
    refined (f): the answer is on MeshLab's vertices, the new ones after them, equal to what
    ``sketchdeform apply`` writes, and says where they lie (what MeshLab carries the colours
    and texture coordinates over with); undone, the mesh is MeshLab's vertices again. The
    answer used to stay welded, so MeshLab's attributes after the seam moved onto the wrong
    vertices."""
    from sketchdeform.meshio import read_mesh
    from sketchdeform.sketch import replay_mesh
    m = read_mesh("builtin:cow")
    V, F = m.V, m.F
    assert len(V) == 2904
    w = Worker(tmp_path, V)
    start = w.start(F, leg.camera.to_dict())
    refine = w.ev([["key", "f"]])
    bend = [w.ev(stroke_events(leg.reference)), w.ev(stroke_events(leg.target))]
    a = w.ask(start, refine, *bend)
    assert a[-1]["mesh"]
    r = w.read()
    op = Bend(leg.camera, leg.reference, leg.target, refine=True)
    expect = replay_mesh(V, F, [op])
    assert len(r.mesh[0]) > len(V) and np.array_equal(r.mesh[1], expect.F)
    assert np.array_equal(r.mesh[0], expect.U)
    assert r.origin is not None and r.origin.n_input == len(V)
    assert np.array_equal(r.origin.vertex_from, expect.origin.vertex_from)
    undo = w.ev([["key", "u"]])
    b = w.ask(start, refine, *bend, undo)
    assert b[-1]["mesh"]
    u = w.read()
    assert np.array_equal(u.mesh[0], V) and np.array_equal(u.mesh[1], F)
    assert u.origin is not None and u.origin.n_input == len(V) and len(u.origin.vertex_from) == 0


def test_the_spline_strip_stays_above_meshlab_s_info_area(cow, leg, tmp_path):
    """The tool sends the height of MeshLab's info area (``inset_bottom``); after a bend the
    strip's frame ends that much higher than the live window's, and its handles still take a
    drag there. A height that is not pixels of the view is refused in one line."""
    V, F = cow
    w = Worker(tmp_path, V)
    cam = leg.camera.to_dict()
    plain_start = w.start(F, cam)
    bend = [w.ev(stroke_events(leg.reference)), w.ev(stroke_events(leg.target))]

    def frame_bottom(answer):
        frames = [np.asarray(P) for kind, P in answer["strokes"] if kind == "ui"]
        return max(P[:, 1].max() for P in frames)
    plain = w.ask(plain_start, *bend)[-1]
    start = w.start(F, cam)
    start["start"]["inset_bottom"] = 94
    inset = w.ask(start, *bend)[-1]
    assert frame_bottom(plain) == cam["height"] - STRIP_BOTTOM_PX
    assert frame_bottom(inset) == cam["height"] - STRIP_BOTTOM_PX - 94
    handles = [np.asarray(P) for kind, P in inset["strokes"] if kind == "handle"]
    x, y = handles[2].mean(axis=0)                         # the middle handle, dragged up
    r = w.ask(start, *bend, w.ev([["press", x, y, "left"], ["move", x, y - 20],
                                  ["release", x, y - 20]]))
    assert r[-1]["mesh"] and any("turning offset" in m for m in r[-1]["messages"])
    for bad in (-1, "94", cam["height"]):
        start["start"]["inset_bottom"] = bad
        assert "inset_bottom must be" in w.ask(start)[0]["error"]
