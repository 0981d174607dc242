"""Reliability at the edges (issue: no file of the user's lost, no wait without end): inputs
that are not regular files, sessions larger than a session can be, operation types that are
not names, and batches or single runs whose output is one of their inputs. Each ends with one
line on stderr and exit code 2, and changes no file."""
import hashlib
import json
import os
import shutil
import subprocess
import sys

import pytest

from helpers import STROKES
from sketchdeform.meshio import sample_mesh_dir


def run(*args, cwd=None, stdin=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "sketchdeform.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, stdin=stdin,
                          timeout=timeout)


def digest(p):
    return hashlib.sha256(open(p, "rb").read()).hexdigest()


def one_line_exit_2(r, *words):
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("sketchdeform: error")]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for w in words:
        assert w in lines[0], lines[0]


@pytest.mark.faults
def test_a_fifo_or_a_device_as_a_session_is_refused_not_waited_on(tmp_path):
    fifo = tmp_path / "x.strokes.json"
    os.mkfifo(fifo)
    one_line_exit_2(run("apply", fifo, "-o", tmp_path / "a.ply", timeout=60), "not a regular file")
    one_line_exit_2(run("apply", "/dev/zero", "-o", tmp_path / "b.ply", timeout=60),
                    "not a regular file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.strokes.json"]


@pytest.mark.faults
def test_a_fifo_in_a_batch_folder_is_its_row_the_others_are_written(tmp_path):
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    os.mkfifo(corpus / "x.strokes.json")
    shutil.copy(STROKES / "cow_leg.strokes.json", corpus)
    r = run("apply", corpus, "-o", tmp_path / "out", timeout=120)
    assert r.returncode == 2
    assert (tmp_path / "out" / "cow_leg.ply").is_file()
    assert "x " in r.stdout and "not a regular file" in r.stdout


@pytest.mark.faults
def test_endless_standard_input_is_cut_off_with_a_line(tmp_path):
    with open("/dev/zero", "rb") as zero:
        r = run("apply", "-", "-o", tmp_path / "a.ply", stdin=zero, cwd=tmp_path, timeout=120)
    one_line_exit_2(r, "standard input")
    assert list(tmp_path.iterdir()) == []


def test_an_operation_type_that_is_a_list_is_one_line(tmp_path):
    d = json.loads((STROKES / "cow_leg.strokes.json").read_text())
    d["operations"][0]["type"] = ["bend"]
    p = tmp_path / "t.strokes.json"
    p.write_text(json.dumps(d))
    one_line_exit_2(run("apply", p, "-o", tmp_path / "a.ply"), "operations[0].type")


@pytest.fixture
def leg(tmp_path):
    """A folder with leg.strokes.json and the mesh it names, leg.obj, beside it."""
    shutil.copy(sample_mesh_dir() / "cow.obj", tmp_path / "leg.obj")
    d = json.loads((STROKES / "cow_leg.strokes.json").read_text())
    d["mesh"] = "leg.obj"
    (tmp_path / "leg.strokes.json").write_text(json.dumps(d))
    shutil.copy(STROKES / "cow_neck_twist.strokes.json", tmp_path)
    return tmp_path


@pytest.mark.faults
def test_a_batch_never_writes_over_a_sessions_mesh(leg):
    before = {p.name: digest(p) for p in leg.iterdir()}
    r = run("apply", leg, "-o", leg, "--format", "obj")
    one_line_exit_2(r, "leg.obj", "input")
    assert {p.name: digest(p) for p in leg.iterdir()} == before      # nothing written at all


def test_no_run_writes_over_the_sample_pymeshlab_ships(tmp_path):
    cow = sample_mesh_dir() / "cow.obj"
    before = digest(cow)
    one_line_exit_2(run("apply", "cow_leg", "-o", cow), "input")
    assert digest(cow) == before


def _cylinder_case():
    import numpy as np

    from sketchdeform.builtin_meshes import cylinder
    from sketchdeform.camera import Camera
    V, F = cylinder(0.1, 1.0, 16, 9)
    cam = Camera.look_at(800, 800, [0, 0.5, 3], [0, 0.5, 0], [0, 1, 0], 30)
    ref = cam.project(np.linspace([0, 0.2, 0.1], [0, 0.9, 0.1], 20))[0]
    tgt = ref.copy()
    tgt[10:, 0] += np.linspace(0, 80, 10)
    return V, F, cam, ref, tgt


@pytest.mark.parametrize("how, words", [("offset", "from the origin"), ("scale", "scale the mesh")])
def test_magnitudes_double_precision_cannot_bend_are_refused(how, words):
    """A mesh 1e12 from the origin (1e12 of its sizes) bent to rounding noise, one scaled by
    1e30 overflowed the float32 kernels: both came back without a word."""
    from sketchdeform import api
    from sketchdeform.errors import MeshError
    V, F, cam, ref, tgt = _cylinder_case()
    W = V + 1e12 if how == "offset" else V * 1e30
    with pytest.raises(MeshError, match=words):
        api.bend(W, F, cam, ref, tgt)
    from sketchdeform.camera import Camera
    far = Camera.look_at(800, 800, [1e6, 1e6 + 0.5, 1e6 + 3], [1e6, 1e6 + 0.5, 1e6],
                         [0, 1, 0], 30)
    U = api.bend(V + 1e6, F, far, ref, tgt)       # a million sizes away still bends
    assert abs(U - (V + 1e6)).max() > 0.05


def test_a_single_triangle_is_one_clear_error_not_a_traceback():
    import numpy as np

    from sketchdeform import api
    from sketchdeform.camera import Camera
    from sketchdeform.errors import SketchDeformError
    cam = Camera.look_at(800, 800, [0.3, 0.3, 3], [0.3, 0.3, 0], [0, 1, 0], 30)
    ref = cam.project(np.linspace([0.1, 0.1, 0], [0.3, 0.6, 0], 20))[0]
    with pytest.raises(SketchDeformError):
        api.bend(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), np.array([[0, 1, 2]]), cam,
                 ref, ref + [40, 0])


@pytest.mark.faults
def test_ctrl_c_in_a_batch_says_how_many_were_written(tmp_path):
    """Ctrl-C in a --jobs batch said "nothing was written" after 6 of 8 outputs were: it says
    how many were, and that many are there."""
    import re
    import signal
    import time
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    for i in range(8):
        shutil.copy(STROKES / "cow_leg.strokes.json", corpus / f"s{i}.strokes.json")
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "sketchdeform.cli", "apply", str(corpus), "-o",
                          str(out), "--jobs", "2"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    t = time.time()
    while time.time() - t < 120 and not (out.is_dir() and len(list(out.glob("*.ply"))) >= 1):
        time.sleep(0.02)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    m = re.search(r"interrupted \((\d+) of 8 sessions were written", err)
    assert m, err
    assert int(m.group(1)) == len(list(out.glob("*.ply"))) >= 1


@pytest.mark.faults
def test_a_session_whose_name_leaves_the_output_folder_is_refused(tmp_path):
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    shutil.copy(STROKES / "cow_leg.strokes.json", corpus / "...strokes.json")
    shutil.copy(STROKES / "cow_neck_twist.strokes.json", corpus)
    one_line_exit_2(run("render", corpus, "-o", tmp_path / "out"), "rename the session")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["corpus"]


def test_live_never_writes_its_session_over_a_mesh(tmp_path):
    """``live scan.obj -o scan.obj`` replaced the mesh with session JSON on exit."""
    scan = tmp_path / "scan.obj"
    shutil.copy(sample_mesh_dir() / "cow.obj", scan)
    before = digest(scan)
    one_line_exit_2(run("live", scan, "-o", scan), "NAME.strokes.json")
    one_line_exit_2(run("live", "builtin:cow", "--mesh", scan, "-o", scan), "NAME.strokes.json")
    assert digest(scan) == before and sorted(p.name for p in tmp_path.iterdir()) == ["scan.obj"]


def _ply(fmt, faces, count="uchar", body=b""):
    head = (f"ply\nformat {fmt} 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
            f"property float z\nelement face {faces}\nproperty list {count} int "
            f"vertex_indices\nend_header\n").encode()
    import struct
    return head + struct.pack("<12f", 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0) + body


def _faces(*rows, count="B"):
    import struct
    return b"".join(struct.pack(f"<{count}{len(r)}i", len(r), *r) for r in rows)


@pytest.mark.parametrize("name,data,words", [
    # pymeshlab's OBJ reader segfaulted on a face line with leading spaces
    ("lead.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n  f 1 2 999999\n", ["face indices outside 1..3"]),
    # its PLY reader trusts a binary list's count: a huge one overflowed a buffer and aborted
    ("huge.ply", _ply("binary_little_endian", 1, "uint",
                      _faces([0, 1, 2], count="I").replace(b"\x03\x00\x00\x00",
                                                           b"\xff\xff\xff\x7f", 1)),
     ["lists 2147483647 corners"]),
    ("index.ply", _ply("binary_little_endian", 1, body=_faces([0, 1, 99])),
     ["corner indices outside 0..3"]),
    ("mixed.ply", _ply("binary_little_endian", 2, body=_faces([0, 1, 2], [0, 1, 3, -7])),
     ["corner indices outside 0..3"]),
    ("short.ply", _ply("binary_little_endian", 3, body=_faces([0, 1, 2])),
     ["shorter than its header says"]),
    # a reader's own refusal is one line too (pymeshlab's message has four)
    ("ascii.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float "
                  b"y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices"
                  b"\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n", ["Bad vertex index in face"]),
])
@pytest.mark.faults
def test_a_damaged_mesh_file_is_one_line_not_a_crash(tmp_path, name, data, words):
    mesh = tmp_path / name
    mesh.write_bytes(data)
    one_line_exit_2(run("apply", "cow_leg", "--mesh", mesh, "-o", tmp_path / "out.ply"), *words)
    assert not (tmp_path / "out.ply").exists()


def test_a_binary_ply_of_quads_and_triangles_still_loads(tmp_path):
    from sketchdeform.meshio import load_mesh
    mesh = tmp_path / "mixed.ply"
    mesh.write_bytes(_ply("binary_little_endian", 2, body=_faces([0, 1, 2], [1, 3, 2, 0])))
    V, F = load_mesh(str(mesh))
    assert V.shape == (4, 3) and len(F) == 3                # the quad in two triangles


def _file_size_limit(nbytes):
    def limit():                                 # write() fails with EFBIG past nbytes, as
        import resource  # on a full disk (no signal kills the run)
        import signal
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return limit


@pytest.mark.faults
@pytest.mark.parametrize("ext", [".dae", ".x3d", ".ply", ".off", ".wrl", ".3ds"])
def test_a_write_cut_short_keeps_the_old_file(tmp_path, ext):
    """A disk that fills up (here a file size limit) while a mesh is written: one line, exit
    2, the file that was there before unchanged, no temporary file left. pymeshlab's COLLADA
    and X3D writers report nothing and left a truncated file behind ('wrote ...', exit 0)."""
    out = tmp_path / f"bent{ext}"
    assert run("apply", "cow_leg", "-o", out).returncode == 0
    before = digest(out)
    r = subprocess.run([sys.executable, "-m", "sketchdeform.cli", "apply", "cow_leg", "-o",
                        str(out)], capture_output=True, text=True, timeout=120,
                       preexec_fn=_file_size_limit(20000))
    one_line_exit_2(r, str(out))
    assert digest(out) == before
    assert [p.name for p in tmp_path.iterdir()] == [out.name]


@pytest.mark.faults
def test_a_dask_address_that_never_answers_is_a_line_not_a_wait(tmp_path):
    """A port that accepts and says nothing (no Dask scheduler: Dask's client waited there
    forever, whatever its timeout) and a port nobody listens on: one line each, within the
    bound, no output folder made."""
    import socket
    import time
    pytest.importorskip("distributed")
    from sketchdeform import tolerances as tol
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    shutil.copy(STROKES / "cow_leg.strokes.json", corpus)
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(4)
        port = silent.getsockname()[1]
        t = time.monotonic()
        r = run("apply", corpus, "-o", tmp_path / "out", "--dask", f"tcp://127.0.0.1:{port}",
                timeout=60)
        took = time.monotonic() - t
    one_line_exit_2(r, "no Dask scheduler answered within")
    assert took < tol.DASK_CONNECT_SECONDS + 30
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        free = s.getsockname()[1]                # bound, not listening: refused
        one_line_exit_2(run("apply", corpus, "-o", tmp_path / "out", "--dask",
                            f"tcp://127.0.0.1:{free}", timeout=60), "cannot connect")
    assert not (tmp_path / "out").exists()


@pytest.mark.faults
@pytest.mark.parametrize("sig", ["SIGTERM", "SIGHUP"])
def test_a_signal_during_a_save_leaves_the_old_file_and_no_temporary(tmp_path, sig):
    """SIGTERM or SIGHUP (a closed terminal) while the result is being written: the file
    that was there stays as it was, no temporary file is left beside it, one line, and the
    exit status says which signal. The signal is sent when the temporary file appears."""
    import signal
    import time

    from sketchdeform.builtin_meshes import cylinder_with
    from sketchdeform.meshio import save_mesh
    V, F = cylinder_with(300_000)
    save_mesh(tmp_path / "big.ply", V, F)
    session = tmp_path / "s.strokes.json"
    session.write_text(json.dumps({
        "format": "sketchdeform-strokes", "version": 1, "mesh": "big.ply",
        "camera": {"width": 64, "height": 64, "eye": [0, 0, 3], "target": [0, 0, 0],
                   "up": [0, 1, 0], "fov_y": 40}, "operations": []}))
    out = tmp_path / "out.obj"
    out.write_text("the user's file\n")
    p = subprocess.Popen([sys.executable, "-m", "sketchdeform.cli", "apply", str(session),
                          "-o", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    t_end = time.time() + 120
    while time.time() < t_end and p.poll() is None:
        if any(q.name.startswith(".out.") for q in tmp_path.iterdir()):
            p.send_signal(getattr(signal, sig))
            break
        time.sleep(0.002)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 128 + getattr(signal, sig), (p.returncode, err)
    assert out.read_text() == "the user's file\n"
    assert sorted(q.name for q in tmp_path.iterdir()) == ["big.ply", "out.obj", "s.strokes.json"]
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"sketchdeform: stopped by {sig}"), err
