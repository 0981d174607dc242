"""Split vectorized work over the machine's cores (numpy releases the GIL in its loops)."""
from __future__ import annotations

import functools
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager

import numpy as np

_POOL = None
WORKERS = max(1, min(4, os.cpu_count() or 1))

#: Below this many rows a job runs in the calling thread: threads would cost more than they save.
MIN_ROWS = 16384

_LOCAL = threading.local()            # .inside: this thread runs one of the pool's jobs


def _pool() -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=WORKERS, thread_name_prefix="sketchdeform")
    return _POOL


def _submit(job):
    """Submit ``job`` to the pool, marked as inside it (a job that splits its own work runs
    that in its own thread, so no job waits on the pool it holds a worker of)."""
    def run():
        _LOCAL.inside = True
        try:
            return job()
        finally:
            _LOCAL.inside = False
    return _pool().submit(run)


def run_all(*jobs) -> list:
    """The results of the independent callables ``jobs``, in order: the first in the calling
    thread, the others on the pool at the same time (in turn with one worker, or inside a
    pool job). Each job must write nothing another reads."""
    if WORKERS <= 1 or len(jobs) <= 1 or getattr(_LOCAL, "inside", False):
        return [job() for job in jobs]
    futures = [_submit(job) for job in jobs[1:]]
    first = jobs[0]()
    return [first] + [f.result() for f in futures]


def for_chunks(fn, n: int, min_rows: int | None = None, also=()):
    """Call ``fn(slice)`` over up to ``WORKERS`` contiguous slices of ``range(n)`` and each
    callable in ``also``, in parallel when there is enough work; each call must write disjoint
    output. Results do not depend on the split (every kernel using this is elementwise)."""
    if min_rows is None:
        min_rows = MIN_ROWS                       # read at call time, like WORKERS
    k = min(WORKERS, max(1, n // min_rows)) if n else 0
    edges = np.linspace(0, n, k + 1).astype(int)
    jobs = [lambda sl=slice(a, b): fn(sl)
            for a, b in zip(edges[:-1], edges[1:], strict=True)] + list(also)
    if len(jobs) <= 1 or n < min_rows or getattr(_LOCAL, "inside", False):
        for job in jobs:
            job()
        return
    for f in [_submit(job) for job in jobs]:
        f.result()


_CONTROLLER = None


@contextmanager
def blas_threads():
    """BLAS pinned to ``tolerances.BLAS_THREADS`` threads while an operation runs: the
    kernels split their own work over the cores (``for_chunks``), and BLAS threads on top of
    that thrash when other processes load the machine (measured: a 100k bend's drag update,
    median under two busy processes, 555 ms with two OpenBLAS threads, 40 ms with one).
    threadpoolctl, when installed; a cached controller costs microseconds per use."""
    global _CONTROLLER
    from . import tolerances as tol
    n = tol.BLAS_THREADS
    if n is None:
        yield
        return
    if _CONTROLLER is None:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:                                   # pragma: no cover
            yield
            return
        _CONTROLLER = ThreadpoolController()
    with _CONTROLLER.limit(limits=n, user_api="blas"):
        yield


def pinned_blas(fn):
    """Run ``fn`` under :func:`blas_threads`."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with blas_threads():
            return fn(*args, **kwargs)
    return wrapper
