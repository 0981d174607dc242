"""pymeshlab and sketchdeform off the main thread, and on Dask workers (issue: installs like a
real package). What was found (Python 3.11 here): a process that first imports pymeshlab and
scipy.sparse in a thread aborts at exit with glibc's ``malloc_consolidate(): unaligned fastbin
chunk detected`` (5 of 5 runs; no sketchdeform involved: ``import pymeshlab; import
scipy.sparse`` in a thread is enough; ``os._exit`` after it: 0 of 5, so it is in the exit's
destructors). numpy imported on the main thread first makes it rare (1 to 3 of 12 with the
filters run in the thread), pymeshlab and sketchdeform imported there first removes it (0 of
24). The README's Troubleshooting says so; Dask batches import both on each worker's main
thread first (``batch._worker_imports``). Where the plugin is loaded off the main thread, the
process now ends at exit before those destructors (``sketchdeform_skip_exit_destructors``).
These tests hold both patterns and a real ``dask worker`` to a clean exit with nothing on
stderr."""
import socket
import subprocess
import sys
import time

import pytest

from helpers import STROKES

THREADED = """
import pymeshlab, sketchdeform     # on the main thread first (README: Troubleshooting)
import threading

def work():
    import pymeshlab
    import sketchdeform
    from sketchdeform.session import read_session
    s = read_session({session!r})
    op = s.operations[0]
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(sketchdeform.meshio_sample("cow")))
    ms.meshing_remove_duplicate_vertices()
    ms.apply_coord_sketch_bend(reference=op.reference, target=op.target, camera=s.camera)
    print(ms.current_mesh().vertex_number())

t = threading.Thread(target=work)
t.start()
t.join()
"""


def test_filters_in_a_thread_after_numpy_on_the_main_thread_exit_cleanly():
    code = THREADED.format(session=str(STROKES / "cow_leg.strokes.json")).replace(
        'sketchdeform.meshio_sample("cow")',
        '__import__("sketchdeform.meshio").meshio.sample_mesh_dir() / "cow.obj"')
    for _ in range(6):
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=300)
        assert r.returncode == 0, r.stderr[-2000:]
        assert r.stdout.strip() == "2903" and r.stderr == "", r.stderr[-2000:]


ONLY_IN_A_THREAD = """
import ctypes, sys, threading

def work():
    import pymeshlab, sketchdeform       # nothing imported on the main thread first
    import scipy.sparse
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh({cow!r})
    ms.meshing_remove_duplicate_vertices()
    print(ms.current_mesh().vertex_number(), flush=True)
    ctypes.CDLL(None).printf(b"C stream ")  # left in the C library's buffer

t = threading.Thread(target=work)
t.start()
t.join()
sys.exit({status})
"""


def test_pymeshlab_and_sketchdeform_imported_only_in_a_thread_exit_cleanly():
    """Imported only inside a thread, the process used to abort at exit now and then (4 of
    80 runs here, in MeshLab's plugin manager's destructor); the plugin now ends the process
    before those destructors, keeping the exit status and what the C library buffered."""
    from sketchdeform.meshio import sample_mesh_dir
    for k in range(20):
        code = ONLY_IN_A_THREAD.format(cow=str(sample_mesh_dir() / "cow.obj"), status=k % 3)
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=300)
        assert r.returncode == k % 3, r.stderr[-2000:]
        assert r.stderr == "", r.stderr[-2000:]
        assert sorted(r.stdout.split("\n")) == sorted(["2903", "C stream "]), r.stdout


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_dask_worker_stopped_after_a_batch_logs_no_crash(tmp_path):
    """A real ``dask worker`` (with its nanny) runs a batch, then is stopped with SIGTERM as a
    scheduler's shutdown does: it ends with status 0 and its log has no crash."""
    pytest.importorskip("distributed")
    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "distributed.cli."]
    sched = subprocess.Popen([dask[0], "-m", "distributed.cli.dask_scheduler", "--host",
                              "127.0.0.1", "--port", str(port), "--no-dashboard"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = open(tmp_path / "worker.log", "w")
    worker = None
    try:
        time.sleep(2)
        worker = subprocess.Popen([dask[0], "-m", "distributed.cli.dask_worker", addr,
                                   "--nthreads", "1", "--no-dashboard"],
                                  stdout=log, stderr=subprocess.STDOUT)
        corpus = tmp_path / "corpus"
        corpus.mkdir()
        for n in ("cow_leg", "cow_neck_twist"):
            (corpus / f"{n}.strokes.json").write_bytes((STROKES / f"{n}.strokes.json")
                                                       .read_bytes())
        r = subprocess.run([sys.executable, "-m", "sketchdeform.cli", "apply", str(corpus),
                            "-o", str(tmp_path / "out"), "--dask", addr],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0 and "2 ok, 0 failed" in r.stdout, r.stderr
        worker.terminate()
        assert worker.wait(timeout=60) == 0
    finally:
        if worker is not None and worker.poll() is None:
            worker.kill()
        sched.terminate()
        sched.wait(timeout=60)
        log.close()
    text = (tmp_path / "worker.log").read_text()
    for bad in ("malloc", "corrupt", "signal 6", "Traceback", "killed"):
        assert bad not in text, text[-3000:]
