"""The command line: real subprocesses, real files."""
import json
import subprocess
import sys

import numpy as np
import pytest

from helpers import STROKES
from sketchdeform.meshio import load_mesh
from sketchdeform.session import read_session
from sketchdeform.sketch import run_operations


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "sketchdeform.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


def test_apply_writes_the_result(tmp_path):
    out = tmp_path / "bent.ply"
    r = run("apply", STROKES / "cow_leg.strokes.json", "-o", out)
    assert r.returncode == 0, r.stderr
    assert "wrote" in r.stderr and out.is_file() and r.stdout == ""     # messages: stderr
    U, F = load_mesh(str(out))
    V, F0 = load_mesh("builtin:cow")
    expect, _ = run_operations(V, F0, read_session(STROKES / "cow_leg.strokes.json").operations)[-1]
    assert np.array_equal(F, F0) and np.allclose(U, expect, atol=1e-12)


def test_apply_with_mesh_override(tmp_path):
    mesh = tmp_path / "cow.obj"
    V, F = load_mesh("builtin:cow")
    from sketchdeform.meshio import save_mesh
    save_mesh(mesh, V, F)
    r = run("apply", STROKES / "cow_leg.strokes.json", "-o", tmp_path / "o.off", "--mesh", mesh)
    assert r.returncode == 0, r.stderr and (tmp_path / "o.off").is_file()


def bad_sessions(tmp_path):
    good = json.loads((STROKES / "cow_leg.strokes.json").read_text())
    cases = {}

    def case(name, fn):
        d = json.loads(json.dumps(good))
        fn(d)
        cases[name] = d

    case("miss", lambda d: d["operations"][0].update(reference=[[5, 5], [40, 8], [80, 12]]))
    case("short", lambda d: d["operations"][0].update(reference=[[5, 5]]))
    case("camera", lambda d: d["camera"].update(fov_y=0))
    case("spline", lambda d: d["operations"][0].update(turning_offset=[[0.5, 0], [0.2, 1]]))
    case("type", lambda d: d["operations"].append({"type": "explode"}))
    case("morph", lambda d: d.update(morph={"operation": 3, "frames": [0.5]}))
    case("mesh", lambda d: d.update(mesh="builtin:teapot"))
    case("file", lambda d: d.update(mesh="nowhere.ply"))
    paths = {}
    for k, d in cases.items():
        p = tmp_path / f"{k}.strokes.json"
        p.write_text(json.dumps(d))
        paths[k] = p
    nan = tmp_path / "nan.strokes.json"
    nan.write_text(json.dumps(good).replace("40.0", "NaN", 1))
    paths["nan"] = nan
    return paths


KEYS = {"miss": "operations[0].reference: no point of the stroke hits the model",
        "short": "operations[0].reference", "camera": "camera", "spline": "turning_offset",
        "type": "operations[1].type", "morph": "morph.operation",
        "mesh": "unknown builtin 'teapot'",
        "file": "nowhere.ply", "nan": "NaN"}


@pytest.mark.parametrize("case", sorted(KEYS))
def test_bad_input_exit_2_one_line_no_output(case, tmp_path):
    p = bad_sessions(tmp_path)[case]
    out = tmp_path / "out.ply"
    r = run("apply", p, "-o", out)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("sketchdeform: error:"), r.stderr
    assert KEYS[case] in lines[0]
    assert "Traceback" not in r.stderr
    assert not out.exists()


def test_demo(tmp_path):
    r = run("demo", "-o", tmp_path / "demo")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "demo" / "cow_bent.ply").is_file()
    assert (tmp_path / "demo" / "cow_input.ply").is_file()
    assert (tmp_path / "demo" / "cow_before_after.png").is_file()
    U, _ = load_mesh(str(tmp_path / "demo" / "cow_bent.ply"))
    V, _ = load_mesh(str(tmp_path / "demo" / "cow_input.ply"))
    assert 50 < np.sum(np.any(np.abs(U - V) > 1e-9, axis=1)) < 400


def test_render_with_gif(tmp_path):
    out = tmp_path / "r"
    r = run("render", STROKES / "cylinder_letter_j.strokes.json", "-o", out, "--gif")
    assert r.returncode == 0, r.stderr
    assert "rendering" in r.stderr and "[1/" in r.stderr
    for name in ("input.png", "op0_bend.png", "op0_bend_before_after.png", "op0_bend_region.png",
                 "morph0_0.500.png", "morph.gif"):
        assert (out / name).is_file(), name
    from PIL import Image
    assert Image.open(out / "morph.gif").n_frames >= 3


def test_render_gif_without_morph(tmp_path):
    r = run("render", STROKES / "bunny_ear.strokes.json", "-o", tmp_path / "r", "--gif")
    assert r.returncode == 2 and "morph" in r.stderr
    assert not (tmp_path / "r").exists()                 # refused before anything is written


def test_version_sessions_names_and_stdin(tmp_path):
    from sketchdeform import __version__
    r = run("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"sketchdeform {__version__}"
    r = run("sessions")
    names = [line.split()[0] for line in r.stdout.splitlines()]
    assert r.returncode == 0 and "cow_leg" in names and len(names) == len(
        list(STROKES.glob("*.strokes.json")))
    a, b = tmp_path / "a.ply", tmp_path / "b.ply"
    assert run("apply", "cow_leg", "-o", a).returncode == 0              # a packaged name
    r = subprocess.run([sys.executable, "-m", "sketchdeform", "apply", "-", "-o", str(b)],
                       input=(STROKES / "cow_leg.strokes.json").read_text(), text=True,
                       capture_output=True, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr
    assert a.read_bytes() == b.read_bytes()
    assert not list(tmp_path.glob("*.strokes.json"))                    # stdin's copy removed
    h = run("live", "--help")
    assert "keys:" in h.stdout and "u/z undo" in h.stdout and "builtin:cow" in h.stdout


def test_unwritable_output_is_a_clear_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = run("demo", "-o", blocker / "sub")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.startswith("sketchdeform: error:") and "file" in r.stderr


def test_live_without_a_display_says_how_to_run_it(tmp_path):
    import os
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run([sys.executable, "-m", "sketchdeform.cli", "live", "builtin:cow", "-o",
                        str(tmp_path / "s.strokes.json")], capture_output=True, text=True,
                       env=env, timeout=120)
    assert r.returncode == 2
    assert "no display" in r.stderr and "xvfb-run" in r.stderr
    assert not (tmp_path / "s.strokes.json").exists()


@pytest.mark.parametrize("fmt", ["ply", "obj", "off", "stl"])
def test_apply_to_standard_output(tmp_path, fmt):
    """``-o -``: the mesh on standard output, byte for byte what ``-o FILE`` writes but for the
    name a format records; the messages on standard error; a bad --format is one line."""
    f = tmp_path / f"f.{fmt}"
    assert run("apply", "cow_leg", "-o", f).returncode == 0
    r = subprocess.run([sys.executable, "-m", "sketchdeform", "apply", "cow_leg", "-o", "-",
                        "--format", fmt], capture_output=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert b"wrote " + fmt.encode() + b" to standard output" in r.stderr
    s = tmp_path / f"s.{fmt}"
    s.write_bytes(r.stdout)
    (A, FA), (B, FB) = load_mesh(str(f)), load_mesh(str(s))
    assert np.array_equal(A, B) and np.array_equal(FA, FB)
    if fmt in ("ply", "off", "stl"):
        assert r.stdout == f.read_bytes()
    assert sorted(tmp_path.iterdir()) == sorted([f, s])             # no temporary left
    r = run("apply", "cow_leg", "-o", "-", "--format", "xyz")
    assert r.returncode == 2 and r.stdout == "" and "--format xyz: not a mesh format" in r.stderr


BATCH = ["cow_leg", "cylinder_coarse_bend", "cylinder_letter_j"]


def _corpus(folder):
    c = folder / "corpus"
    c.mkdir()
    for n in BATCH:
        (c / f"{n}.strokes.json").write_text((STROKES / f"{n}.strokes.json").read_text())
    (c / "broken.strokes.json").write_text('{"format": "sketchdeform-strokes", "version": 7}')
    return c


@pytest.mark.parametrize("how", [[], ["--jobs", "2"], ["--dask", "--jobs", "2"]],
                         ids=["serial", "processes", "dask"])
def test_apply_a_batch(tmp_path, how):
    """A folder of sessions: each result as the single-session apply writes it, byte for
    byte, however it runs; the broken session is one row of the table and exit code 2, and
    the others are written all the same."""
    if "--dask" in how:
        pytest.importorskip("distributed")
    corpus = _corpus(tmp_path)
    r = run("apply", corpus, "-o", tmp_path / "out", *how, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "3 of 4 sessions" not in r.stderr and "1 of 4 sessions failed" in r.stderr
    rows = {line.split()[0]: line.split()[1] for line in r.stdout.splitlines()
            if line.split() and line.split()[0] in BATCH + ["broken"]}
    assert rows == {**{n: "ok" for n in BATCH}, "broken": "error"}, r.stdout
    assert "version: must be 1" in r.stdout or "version" in r.stdout
    summary = json.loads((tmp_path / "out" / "batch.json").read_text())
    assert (summary["ok"], summary["failed"]) == (3, 1)
    for bad in ("malloc", "corrupt", "signal 6", "Traceback"):    # workers end cleanly
        assert bad not in r.stderr, r.stderr[-2000:]
    for n in BATCH:
        one = tmp_path / f"{n}.ply"
        assert run("apply", STROKES / f"{n}.strokes.json", "-o", one).returncode == 0
        assert (tmp_path / "out" / f"{n}.ply").read_bytes() == one.read_bytes()


def test_render_a_batch_and_batch_errors(tmp_path):
    corpus = _corpus(tmp_path)
    (corpus / "broken.strokes.json").unlink()
    r = run("render", str(corpus / "cyl*.strokes.json"), "-o", tmp_path / "frames", "--gif",
            cwd=tmp_path)
    assert r.returncode == 2 and "cylinder_coarse_bend" in r.stdout       # no morph: its row
    assert (tmp_path / "frames" / "cylinder_letter_j" / "morph.gif").is_file()
    assert not (tmp_path / "frames" / "cow_leg").exists()                # not in the pattern
    for args, msg in [
        ((corpus, "-o", STROKES / "cow_leg.strokes.json"), "a batch writes into a folder"),
        ((str(tmp_path / "nothing*.json"), "-o", tmp_path / "x"), "the pattern matches no file"),
        ((corpus, STROKES / "cow_leg.strokes.json", "-o", tmp_path / "y"),
         "two sessions named cow_leg"),
        ((corpus, "-o", tmp_path / "z", "--jobs", "-1"), "--jobs -1"),
    ]:
        r = run("apply", *args, cwd=tmp_path)
        assert r.returncode == 2 and msg in r.stderr, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


QUIET_TEARDOWN = """
import logging, distributed
from sketchdeform.batch import quiet_dask_teardown
def log(msg):
    logging.getLogger("distributed.worker").error(msg)
    logging.getLogger("distributed.worker").critical(msg + "-critical")
with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                              dashboard_address=None) as c, distributed.Client(c) as cl:
    cl.run(log, "worker-before")
    undo = quiet_dask_teardown(cl)
    cl.run(log, "worker-after")
    log("here-quiet")
    undo()
    log("here-restored")
"""


def test_a_dask_batch_teardown_drops_only_dasks_shutdown_noise(tmp_path):
    """Once a batch's results are in, Dask's records below CRITICAL are dropped on our
    LocalCluster's workers and in this process (a worker's heartbeat in flight when the
    scheduler closes logs a traceback: the race CI met once), until the undo here; before
    the teardown, and after the undo, they show as ever."""
    pytest.importorskip("distributed")
    r = subprocess.run([sys.executable, "-c", QUIET_TEARDOWN], capture_output=True, text=True,
                       timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for shown in ("worker-before", "worker-before-critical", "worker-after-critical",
                  "here-quiet-critical", "here-restored"):
        assert shown in r.stderr, (shown, r.stderr)
    for dropped in ("worker-after\n", "here-quiet\n"):
        assert dropped not in r.stderr, (dropped, r.stderr)


def test_apply_a_batch_on_a_dask_scheduler(tmp_path):
    """--dask ADDRESS: the sessions run on a cluster that is already up (here a LocalCluster
    this test starts), with the same outputs."""
    distributed = pytest.importorskip("distributed")
    corpus = _corpus(tmp_path)
    (corpus / "broken.strokes.json").unlink()
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        r = run("apply", corpus, "-o", tmp_path / "out", "--dask", cluster.scheduler_address,
                cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "3 ok, 0 failed" in r.stdout and f"Dask at {cluster.scheduler_address}" in r.stdout
    one = tmp_path / "one.ply"
    assert run("apply", STROKES / "cow_leg.strokes.json", "-o", one).returncode == 0
    assert (tmp_path / "out" / "cow_leg.ply").read_bytes() == one.read_bytes()

