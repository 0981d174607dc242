"""The threaded path of parallel.for_chunks gives bitwise what one worker gives (every kernel
that uses it is elementwise), and tolerances are read at call time."""
import numpy as np
import pytest

from helpers import STROKES
from sketchdeform import parallel
from sketchdeform import tolerances as tol
from sketchdeform.meshio import load_session
from sketchdeform.sketch import run_operations
from sketchdeform.stroke import filtered_stroke


def replay_all():
    """Bend, twist and scale sessions (skinning, bend and twist updates use for_chunks)."""
    out = []
    for name in ("cow_leg", "cow_neck_twist", "cylinder_inflate"):
        s, V, F = load_session(STROKES / f"{name}.strokes.json")
        out.append(run_operations(V, F, s.operations)[-1][0])
    return out


def test_threaded_chunks_equal_one_worker(monkeypatch):
    calls = []
    real = parallel.ThreadPoolExecutor

    class Counting(real):
        def submit(self, fn, *a, **k):
            calls.append(1)
            return super().submit(fn, *a, **k)
    monkeypatch.setattr(parallel, "ThreadPoolExecutor", Counting)
    monkeypatch.setattr(parallel, "_POOL", None)
    monkeypatch.setattr(parallel, "WORKERS", 1)
    one = replay_all()
    assert not calls                                      # one worker: no thread at all
    monkeypatch.setattr(parallel, "WORKERS", 4)
    monkeypatch.setattr(parallel, "MIN_ROWS", 64)         # the cow's regions now split
    many = replay_all()
    assert calls                                          # the threaded path ran
    for a, b in zip(one, many, strict=True):
        assert np.array_equal(a, b)


def test_tolerances_are_read_at_call_time(monkeypatch):
    P = np.column_stack([np.linspace(0, 100, 101), np.zeros(101)])
    n0 = len(filtered_stroke(P))
    monkeypatch.setattr(tol, "MERGE_PX", 20.0)
    assert len(filtered_stroke(P)) < n0


def test_blas_is_pinned_while_an_operation_runs(monkeypatch):
    """One BLAS thread inside an operation (the kernels use the cores themselves), the
    caller's setting restored after; BLAS_THREADS = None leaves BLAS alone."""
    from threadpoolctl import threadpool_info

    def blas_threads_now():
        return {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}
    before = blas_threads_now()
    with parallel.blas_threads():
        assert blas_threads_now() == {1}
    assert blas_threads_now() == before
    monkeypatch.setattr(tol, "BLAS_THREADS", None)
    with parallel.blas_threads():
        assert blas_threads_now() == before


def test_run_all_keeps_order_and_nests_without_waiting_on_itself(monkeypatch):
    """Independent jobs come back in order; a job that splits its own work (for_chunks, or
    run_all again) runs that in its own thread instead of waiting on the pool it holds a
    worker of (two workers, four nested jobs: no deadlock)."""
    import threading
    monkeypatch.setattr(parallel, "WORKERS", 2)
    monkeypatch.setattr(parallel, "_POOL", None)
    monkeypatch.setattr(parallel, "MIN_ROWS", 4)
    out = np.zeros((4, 64))

    def nested(k):
        def job():
            parallel.for_chunks(lambda sl: out[k].__setitem__(sl, k), 64)
            return parallel.run_all(lambda: k, lambda: threading.current_thread().name)
        return job
    res = parallel.run_all(*(nested(k) for k in range(4)))
    assert [r[0] for r in res] == [0, 1, 2, 3]
    assert any(r[1].startswith("sketchdeform") for r in res)   # some ran on the pool
    assert np.array_equal(out, np.repeat(np.arange(4.0)[:, None], 64, axis=1))
    monkeypatch.setattr(parallel, "WORKERS", 1)
    assert parallel.run_all(lambda: 1, lambda: 2) == [1, 2]


def test_submit_runs_a_job_on_the_pool_or_at_once(monkeypatch):
    """A job submitted from outside the pool runs on a worker; one submitted inside a pool
    job runs at once in that job's thread (no job waits on the pool it holds a worker of),
    and with one worker every job runs at once, in the caller's thread; an error comes back
    from ``result``."""
    import threading
    monkeypatch.setattr(parallel, "WORKERS", 2)
    monkeypatch.setattr(parallel, "_POOL", None)

    def name():
        return threading.current_thread().name
    assert parallel.submit(name).result().startswith("sketchdeform")
    outer, inner = parallel.submit(lambda: (name(), parallel.submit(name).result())).result()
    assert outer == inner and outer.startswith("sketchdeform")
    with pytest.raises(ZeroDivisionError):
        parallel.submit(lambda: 1 / 0).result()
    monkeypatch.setattr(parallel, "WORKERS", 1)
    assert parallel.submit(name).result() == name()


_FAULTS = r"""
import resource, sys
import numpy as np
from sketchdeform import parallel
from sketchdeform import tolerances as tol
tol.KEEP_FREED_MB = float(sys.argv[1])
with parallel.blas_threads():          # the first operation sets the allocator's policy
    set_now = parallel.keep_freed_memory()
def round_():                          # a stroke's pattern: many blocks made, then dropped
    a = [np.ones(1 << 20) for _ in range(12)]   # 12 blocks of 8 MB
    del a
faults = []
for _ in range(4):
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    round_()
    faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
print(set_now, min(faults[1:]))
"""


def _glibc():
    import ctypes
    import sys
    if not sys.platform.startswith("linux"):
        return False
    try:
        return hasattr(ctypes.CDLL(None), "gnu_get_libc_version")
    except OSError:
        return False


def test_freed_memory_is_kept_for_the_next_arrays(tmp_path):
    """The first operation has glibc keep freed blocks, so the arrays a stroke makes and
    drops reuse the same pages: with it, the blocks of a repeated round come from pages
    already there; without it (0, or a process that tunes malloc itself) every round maps
    fresh ones (glibc's adaptive threshold keeps some: 6000 of 24k pages here)."""
    import os
    import subprocess
    import sys
    if not _glibc():
        import pytest
        pytest.skip("glibc's allocator only")
    script = tmp_path / "faults.py"
    script.write_text(_FAULTS)
    env = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_")}
    env.pop("GLIBC_TUNABLES", None)

    def run(keep, **extra):
        out = subprocess.run([sys.executable, str(script), str(keep)], capture_output=True,
                             text=True, env={**env, **extra}, check=True).stdout.split()
        return out[0] == "True", int(out[1])

    kept, faults = run(256)
    assert kept and faults < 1000                       # a block is 2048 pages
    off, faults_off = run(0)
    assert not off and faults_off >= 2048
    tuned, faults_tuned = run(256, MALLOC_TOP_PAD_="0")   # the environment's own choice
    assert not tuned and faults_tuned >= 2048
