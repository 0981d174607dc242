"""Nothing lost, nothing crashes (one test per class of hostile input): outputs survive every
failure, bad numbers are refused by name, untrusted mesh files are checked before pymeshlab
reads them, and no result holds a non-finite vertex."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from helpers import STROKES
from sketchdeform.builtin_meshes import cylinder_with
from sketchdeform.meshio import load_mesh, save_mesh

SESSION = STROKES / "cow_leg.strokes.json"


def run(*args, **kw):
    return subprocess.run([sys.executable, "-m", "sketchdeform", *map(str, args)],
                          capture_output=True, text=True, timeout=300, **kw)


def one_line_error(r, *words):
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    assert len(lines) == 1 and lines[0].startswith("sketchdeform: error:"), r.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


# -- outputs ---------------------------------------------------------------------------------

@pytest.mark.parametrize("name,words", [("report.docx", ["'.docx'", ".ply"]),
                                        ("cloud.xyz", ["point-cloud", "cannot hold faces"]),
                                        ("noext", ["no extension"])])
def test_output_format_refused_before_work_old_file_kept(tmp_path, name, words):
    out = tmp_path / name
    out.write_text("precious")
    r = run("apply", SESSION, "-o", out)
    one_line_error(r, *words)
    assert out.read_text() == "precious"


def test_output_equal_to_an_input_is_refused(tmp_path):
    s = tmp_path / "s.strokes.json"
    s.write_bytes(SESSION.read_bytes())
    one_line_error(run("apply", s, "-o", s), "that is an input")
    assert s.read_bytes() == SESSION.read_bytes()
    mesh = tmp_path / "cow.ply"
    save_mesh(mesh, *load_mesh("builtin:cow"))
    before = mesh.read_bytes()
    one_line_error(run("apply", s, "--mesh", mesh, "-o", mesh), "that is an input")
    assert mesh.read_bytes() == before


@pytest.mark.faults
def test_kill_during_the_save_leaves_the_old_output(tmp_path):
    """kill -9 while a large mesh is being written: OUT is the old file, not a truncated one
    (the write goes to a temporary file that is renamed over OUT only once complete)."""
    out = tmp_path / "out.obj"
    out.write_text("old content")
    p = start_big_save(tmp_path, out, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    assert p is not None, "the save finished before it could be interrupted"
    p.kill()
    p.wait()
    assert out.read_text() == "old content"


def test_written_files_hold_only_positions_and_faces(tmp_path):
    """Every written format reads back, in pymeshlab and in Open3D, to the same triangles."""
    import open3d as o3d
    V, F = load_mesh("builtin:cow")
    for ext in (".ply", ".obj", ".off", ".stl"):
        p = tmp_path / f"m{ext}"
        save_mesh(p, V, F)
        head = p.read_bytes()[:400]
        assert b"red" not in head and b"quality" not in head and b"NCOFF" not in head
        U, G = load_mesh(str(p))                          # pymeshlab (STL welded back)
        assert len(G) == len(F) and np.allclose(U[G], V[F], atol=1e-6), ext
        m = o3d.io.read_triangle_mesh(str(p))
        U3, G3 = np.asarray(m.vertices), np.asarray(m.triangles)
        assert len(G3) == len(F) and np.allclose(U3[G3], V[F], atol=1e-6), ext
    assert not [f for f in tmp_path.iterdir() if f.name.startswith(".")]   # no temp left


def test_ply_is_written_as_meshlab_writes_it(tmp_path):
    """The PLY writer (numpy, no MeshSet copies) gives MeshLab's own bytes after the header,
    and its positions read back bitwise."""
    import pymeshlab
    V, F = load_mesh("builtin:cow")
    ours, theirs = tmp_path / "ours.ply", tmp_path / "theirs.ply"
    save_mesh(ours, V, F)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=V, face_matrix=F.astype(np.int32)))
    ms.save_current_mesh(str(theirs), save_vertex_color=False, save_vertex_quality=False,
                         save_vertex_normal=False, save_vertex_radius=False,
                         save_face_color=False, save_face_quality=False,
                         save_wedge_color=False, save_wedge_texcoord=False,
                         save_wedge_normal=False)
    end = b"end_header\n"
    a, b = ours.read_bytes(), theirs.read_bytes()
    assert a[a.index(end):] == b[b.index(end):]
    U, G = load_mesh(str(ours))
    assert np.array_equal(U, V) and np.array_equal(G, F)


@pytest.mark.parametrize("name", ["cow", "bunny", "airplane"])
def test_the_plain_obj_reader_reads_what_pymeshlab_reads(name, tmp_path):
    """The builtin samples whose OBJ holds only ``v`` and triangle ``f`` lines are read
    without importing pymeshlab (0.2 s of a command), bitwise what pymeshlab reads; a file
    with anything else (normals, polygons, texture indices, a bad number) is left to it."""
    import pymeshlab

    from sketchdeform.builtin_meshes import SAMPLES
    from sketchdeform.meshio import plain_obj, sample_mesh_dir
    path = sample_mesh_dir() / SAMPLES[name]
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(path))
    m = ms.current_mesh()
    got = plain_obj(path)
    if name == "bunny":                                  # normals: pymeshlab reads it
        assert got is None
        return
    assert got is not None
    assert np.array_equal(got[0], m.vertex_matrix()) and np.array_equal(got[1], m.face_matrix())
    V, F = load_mesh(f"builtin:{name}")
    assert len(V) and np.isfinite(V).all()
    # in a fresh process: pymeshlab not imported by it, and its later import binds the filters
    code = (f"import sys, sketchdeform; from sketchdeform.meshio import load_mesh; "
            f"load_mesh('builtin:{name}'); assert 'pymeshlab' not in sys.modules; "
            f"import pymeshlab; assert hasattr(pymeshlab.MeshSet, 'apply_sketch_session')")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    for bad in ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 4\n",
                "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/2 3/3\n",
                "v 0 0 x\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
                "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
                "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -3\n"):
        (tmp_path / "t.obj").write_text(bad)
        assert plain_obj(tmp_path / "t.obj") is None


# -- bad numbers -----------------------------------------------------------------------------

def mutated(tmp_path, fn, text=None):
    d = json.loads(SESSION.read_text())
    fn(d)
    p = tmp_path / "bad.strokes.json"
    p.write_text(text if text is not None else json.dumps(d))
    return p


@pytest.mark.parametrize("case,fn,words", [
    ("huge target", lambda d: d["operations"][0].update(target=[[325, 418], [1e300, 1e300]]),
     ["operations[0].target: point 1", "far outside the 800 x 600 image"]),
    ("wild sample", lambda d: d["operations"][0]["reference"].insert(5, [-50000, -50000]),
     ["operations[0].reference: point 5"]),
    ("string eye", lambda d: d["camera"].update(eye=["2.2", -0.05, 0]), ["camera.eye"]),
    ("bool target", lambda d: d["camera"].update(target=[True, False, False]),
     ["camera.target"]),
    ("bool version", lambda d: d.update(version=True), ["version"]),
    ("bool smooth", lambda d: d["operations"][0].update(smooth=1), ["operations[0].smooth"]),
    ("huge width", lambda d: d["camera"].update(width=10 ** 400), ["camera.width"]),
    ("twist angle", lambda d: d["operations"].append(
        {"type": "twist", "reference": [[300, 300], [320, 320]], "angle": 1e308}),
     ["operations[1].angle", "beyond"]),
    ("non-finite spline", lambda d: d["operations"][0].update(
        turning_offset=[[0, 0], [0.5, 1e400 * 0 if False else 1e308 * 10]]),
     ["finite"]),
])
def test_bad_numbers_are_refused_by_name(tmp_path, case, fn, words):
    out = tmp_path / "out.ply"
    one_line_error(run("apply", mutated(tmp_path, fn), "-o", out), *words)
    assert not out.exists()


@pytest.mark.parametrize("text,words", [
    ("[" * 100000 + "]" * 100000, ["nested too deeply"]),
    ('{"format": "sketchdeform-strokes", "version": 1' + "0" * 5000 + "}", ["not a stroke"]),
])
@pytest.mark.faults
def test_hostile_json_is_one_line(tmp_path, text, words):
    one_line_error(run("apply", mutated(tmp_path, lambda d: None, text), "-o",
                       tmp_path / "o.ply"), *words)


def test_no_operation_hands_on_a_non_finite_vertex(cow):
    """A result with a NaN is an error naming the operation, never a mesh."""
    from sketchdeform.errors import SketchDeformError
    from sketchdeform.sketch import checked_result
    with pytest.raises(SketchDeformError, match="operations.3.: the deformation gives non"):
        checked_result(np.array([[0.0, np.nan, 0.0]]), "operations[3]")


# -- untrusted mesh files --------------------------------------------------------------------

TETRA_V = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
TETRA_F = "f 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n"


@pytest.mark.parametrize("name,text,words", [
    ("nan.obj", TETRA_V.replace("v 1 0 0", "v nan nan nan") + TETRA_F, ["NaN or infinite"]),
    ("abc.obj", TETRA_V.replace("v 1 0 0", "v abc def ghi") + TETRA_F, ["not numbers"]),
    ("range.obj", TETRA_V + TETRA_F + "f 1 2 999999\n", ["outside 1..4"]),
    ("zero.obj", TETRA_V + "f 0 1 2\n", ["outside 1..4"]),
    ("neg.off", "OFF\n-5 -3 0\n", ["negative"]),
    ("short.off", "OFF\n4 4 0\n0 0 0\n", ["data lines"]),
    ("range.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 9\n", ["outside 0..3"]),
    ("huge.ply", "ply\nformat ascii 1.0\nelement vertex 1000000000\nproperty float x\n"
                 "property float y\nproperty float z\nelement face 1\n"
                 "property list uchar int vertex_indices\nend_header\n0 0 0\n3 0 0 0\n",
     ["claims 1000000000 vertex"]),
])
@pytest.mark.faults
def test_untrusted_mesh_files_are_checked_before_the_importer(tmp_path, name, text, words):
    mesh = tmp_path / name
    mesh.write_text(text)
    out = tmp_path / "out.ply"
    r = run("apply", SESSION, "--mesh", mesh, "-o", out)
    one_line_error(r, name, *words)
    assert not out.exists()


def test_a_clean_tetrahedron_obj_still_loads(tmp_path):
    mesh = tmp_path / "t.obj"
    mesh.write_text(TETRA_V + TETRA_F)
    V, F = load_mesh(str(mesh))
    assert V.shape == (4, 3) and F.shape == (4, 3)


def identity_session(tmp_path):
    d = json.loads(SESSION.read_text())
    d["operations"] = []
    d.pop("morph", None)
    s = tmp_path / "identity.strokes.json"
    s.write_text(json.dumps(d))
    return s


def start_big_save(tmp_path, out, **kw):
    """``apply`` of a 400k-vertex mesh to ``out`` (an OBJ: a slow text write), returned once
    its temporary file has started to fill (or None if it finished first)."""
    big = tmp_path / "big.sdmesh"
    save_mesh(big, *cylinder_with(400_000))
    p = subprocess.Popen([sys.executable, "-m", "sketchdeform", "apply",
                          str(identity_session(tmp_path)), "--mesh", str(big), "-o", str(out)],
                         **kw)
    deadline = time.time() + 120
    while time.time() < deadline and p.poll() is None:
        tmp = [f for f in out.parent.iterdir() if f.name.startswith(f".{out.stem}.")]
        if tmp and tmp[0].stat().st_size > 0:
            return p
        time.sleep(0.005)
    return None if p.poll() is not None else p


def test_ctrl_c_is_one_line_and_exit_130(tmp_path):
    out = tmp_path / "out.obj"
    out.write_text("old content")
    p = start_big_save(tmp_path, out, stderr=subprocess.PIPE, text=True)
    assert p is not None, "the save finished before it could be interrupted"
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130 and "Traceback" not in err, err
    assert err.strip() == "sketchdeform: interrupted (nothing was written)"
    assert out.read_text() == "old content"
    assert not [f for f in tmp_path.iterdir() if f.name.startswith(".out.")]


def test_render_larger_than_a_gpu_draws_is_refused_first(tmp_path):
    d = json.loads(SESSION.read_text())
    d["camera"].update(width=20000, height=20000)
    s = tmp_path / "big.strokes.json"
    s.write_text(json.dumps(d))
    one_line_error(run("render", s, "-o", tmp_path / "r"), "camera.width", "at most 16384")
    assert not (tmp_path / "r").exists()


# -- memory bounds ---------------------------------------------------------------------------

def test_memory_stays_flat_in_the_number_of_operations(cow):
    """A long session: the replay keeps one mesh, the frames come one at a time, and the
    views keep a bounded number of renders."""
    from sketchdeform.frames import frame_count, iter_frames
    from sketchdeform.operations import Bend
    from sketchdeform.session import Session, read_session
    from sketchdeform.sketch import replay
    from sketchdeform.views import RENDER_CACHE
    s = read_session(SESSION)
    op = s.operations[0]
    ident = Bend(op.camera, op.reference, op.reference)         # a bend that moves nothing
    long = Session(s.mesh, s.camera, [ident] * 200)
    V, F = cow
    U, _ = replay(V, F, long.operations)
    assert np.array_equal(U, V)

    def rss_mb():
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2 ** 20
    marks = []
    for k, fr in enumerate(iter_frames(long, V, F)):
        assert fr.U.shape == V.shape
        if k in (20, 200):
            marks.append(rss_mb())
    assert frame_count(long) == k + 1 == 201
    assert marks[1] - marks[0] < 20, marks                    # MB: not 180 operations' worth
    from sketchdeform.meshio import load_session
    from sketchdeform.views import frame_views
    j, V, F = load_session(STROKES / "cylinder_letter_j.strokes.json")
    cache, renders = {}, 0
    for fr in iter_frames(j, V, F):
        renders += len(frame_views(fr, cache))
        assert len(cache) <= RENDER_CACHE
    assert renders > RENDER_CACHE                             # the bound was reached


def test_concurrent_session_writers_never_show_a_partial_file(tmp_path):
    """Two writers of one session (an autosave and a save, say) and a reader: every read is
    a whole session (unique temporary names, an atomic rename)."""
    import threading

    from sketchdeform.session import read_session, write_session
    s = read_session(SESSION)
    target = tmp_path / "live.autosave.strokes.json"
    write_session(s, target)
    errors = []

    def writer():
        for _ in range(150):
            try:
                write_session(s, target)
            except Exception as e:                   # noqa: BLE001 (collected, asserted)
                errors.append(e)
    threads = [threading.Thread(target=writer) for _ in range(2)]
    for t in threads:
        t.start()
    reads = 0
    while any(t.is_alive() for t in threads):
        read_session(target)
        reads += 1
    for t in threads:
        t.join()
    assert not errors and reads > 0
    assert not [f for f in tmp_path.iterdir() if f.suffix == ".tmp"]


# -- dirty meshes ----------------------------------------------------------------------------

def test_a_triangle_soup_bends_like_the_welded_mesh(tmp_path):
    """Each face its own three vertices (an exporter's soup): welded before deforming, so the
    bend is the clean mesh's bend, coincident copies stay together; the filter keeps the
    caller's vertices (every copy moves alike), and so does the command line."""
    import pymeshlab

    import sketchdeform  # noqa: F401  (the filters)
    from sketchdeform.session import read_session
    from sketchdeform.sketch import replay
    s = read_session(STROKES / "cylinder_s_curve.strokes.json")
    V, F = load_mesh(s.mesh)
    clean, _ = replay(V, F, s.operations)
    soup_V = V[F].reshape(-1, 3)
    soup_F = np.arange(len(soup_V), dtype=np.int32).reshape(-1, 3)
    mesh = tmp_path / "soup.sdmesh"
    save_mesh(mesh, soup_V, soup_F)
    out = tmp_path / "out.sdmesh"
    r = run("apply", STROKES / "cylinder_s_curve.strokes.json", "--mesh", mesh, "-o", out)
    assert r.returncode == 0 and "welded" in r.stderr, r.stderr
    from sketchdeform.filters import read_sdmesh
    U, G = read_sdmesh(out)
    from sketchdeform.topology import bbox_diagonal, weld
    w = weld(soup_V, soup_F)
    assert np.array_equal(G, soup_F) and len(U) == len(soup_V)   # the soup's own vertices
    assert w.merged == len(soup_V) - len(V)
    tol = 1e-9 * bbox_diagonal(V)                                # same mesh, numbered anew
    assert np.abs(U - clean[F].reshape(-1, 3)).max() < tol
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(soup_V, soup_F))
    ms.apply_sketch_session(session=STROKES / "cylinder_s_curve.strokes.json")
    Us = ms.current_mesh().vertex_matrix()
    assert len(Us) == len(soup_V)
    assert np.array_equal(Us, U)                                 # the CLI's, bitwise
