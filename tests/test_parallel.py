"""The threaded path of parallel.for_chunks gives bitwise what one worker gives (every kernel
that uses it is elementwise), and tolerances are read at call time."""
import numpy as np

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
