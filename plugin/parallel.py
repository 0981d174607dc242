"""Split vectorized work over the machine's cores (numpy releases the GIL in its loops)."""
from __future__ import annotations

import ctypes
import functools
import os
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager

import numpy as np

from . import tolerances as tol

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


class _Done:
    """A job's result, already there (what :func:`submit` gives where it runs the job)."""

    def __init__(self, value):
        self.value = value

    def result(self):
        return self.value


def submit(job):
    """``job`` started on the pool; its ``.result()`` waits for it. Where :func:`run_all`
    would run jobs in turn (one worker, or inside a pool job) it runs now."""
    if WORKERS <= 1 or getattr(_LOCAL, "inside", False):
        return _Done(job())
    return _submit(job)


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
_MALLOC_STATE: str | None = None       # None: not yet decided; "set" or "off"

#: glibc's mallopt parameters, and the largest mmap threshold it takes (64-bit).
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_MMAP_THRESHOLD_MAX = 32 << 20
_MALLOC_ENV = ("MALLOC_TRIM_THRESHOLD_", "MALLOC_MMAP_THRESHOLD_", "MALLOC_TOP_PAD_",
               "MALLOC_MMAP_MAX_", "GLIBC_TUNABLES")


def keep_freed_memory() -> bool:
    """Have glibc keep up to ``tolerances.KEEP_FREED_MB`` of freed memory in the process
    (once per process; True where it was set now or before). Blocks up to 32 MB come from
    the heap, not from fresh mappings, and the heap is trimmed only past that size: the
    arrays a stroke makes and drops reuse the same pages (measured: docs/SETTINGS.md). Both
    thresholds are set together:
    either alone turns off glibc's adaptive threshold and faults more than before."""
    global _MALLOC_STATE
    if _MALLOC_STATE is not None:
        return _MALLOC_STATE == "set"
    keep = tol.KEEP_FREED_MB                                  # read at call time
    _MALLOC_STATE = "off"
    if not keep or not sys.platform.startswith("linux") or \
            any(k in os.environ for k in _MALLOC_ENV):
        return False
    try:
        libc = ctypes.CDLL(None)
        if not hasattr(libc, "gnu_get_libc_version"):         # not glibc (musl)
            return False
        mallopt = libc.mallopt
    except (OSError, AttributeError):                          # pragma: no cover
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    trim = int(min(max(float(keep), 32.0), 2047.0) * (1 << 20))
    if mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_MAX) and mallopt(_M_TRIM_THRESHOLD, trim):
        _MALLOC_STATE = "set"
    return _MALLOC_STATE == "set"


@contextmanager
def blas_threads():
    """BLAS pinned to ``tolerances.BLAS_THREADS`` threads while an operation runs: the
    kernels split their own work over the cores (``for_chunks``), and BLAS threads on top of
    that thrash when other processes load the machine (measured: docs/SETTINGS.md).
    threadpoolctl, when installed; a cached controller costs microseconds per use. The first
    operation also sets :func:`keep_freed_memory`."""
    global _CONTROLLER
    if _MALLOC_STATE is None:
        keep_freed_memory()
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
