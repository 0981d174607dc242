"""Many sessions at once: ``sketchdeform apply`` and ``render`` over a folder, a glob or a list,
serially, on local processes (``--jobs``) or on a Dask cluster (``--dask``, the ``[dask]``
extra: a LocalCluster by default, or a scheduler's address). Every session is one task that
reads its own files and writes its own outputs, so a task runs anywhere the files are (a
cluster's workers need the sessions, the meshes and the output folder on a shared file
system). A session that fails is one row of the table; it does not stop the rest.
"""
from __future__ import annotations

import glob
import logging
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from . import tolerances as tol
from .errors import SketchDeformError
from .files import write_text


@dataclass(frozen=True)
class BatchItem:
    """One session to run: its name (the output's stem), the session file, where its output
    goes, an optional mesh that replaces the session's, and the render's ``gif`` flag."""

    name: str
    session: str
    output: str
    mesh: str | None = None
    gif: bool = False


@dataclass
class BatchResult:
    """What one session did: ``status`` "ok" or "error", the seconds it took, the result's
    vertex and face counts (apply) or frame count (render), and the error's one line."""

    name: str
    status: str
    seconds: float
    output: str
    vertices: int = 0
    faces: int = 0
    frames: int = 0
    error: str = ""


def expand_sessions(args, packaged: dict) -> tuple[list, bool]:
    """Session paths from command-line arguments: files, packaged names, folders (their
    ``*.strokes.json``, sorted) and glob patterns.

    Returns
    -------
    paths : list of Path
    many : bool
        True when the arguments name a batch (several paths, a folder or a pattern), so the
        output is a folder.
    """
    paths, many = [], len(args) > 1
    for a in args:
        p = Path(a)
        if p.is_dir():
            found = sorted(p.glob("*.strokes.json"))
            if not found:
                raise SketchDeformError(f"{a}: a folder with no *.strokes.json sessions; give "
                                        f"session files, a folder of them or a pattern")
            paths += found
            many = True
        elif any(c in a for c in "*?[") and not p.exists():
            found = sorted(Path(m) for m in glob.glob(a))
            if not found:
                raise SketchDeformError(f"{a}: the pattern matches no file; check it (quote it "
                                        f"so that the shell does not expand it)")
            paths += found
            many = True
        elif not p.exists() and a in packaged:
            paths.append(packaged[a])
        else:
            paths.append(p)
    names = [session_name(p) for p in paths]
    for p, n in zip(paths, names, strict=True):
        if n in ("", ".", "..") or n.startswith("-"):
            raise SketchDeformError(f"{p}: its name would make the output {n!r}, outside the "
                                    f"output folder or not a name; rename the session "
                                    f"(NAME.strokes.json)")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise SketchDeformError(f"two sessions named {twice[0]} would write the same output; "
                                f"rename one, or run them apart")
    return paths, many


def session_name(path) -> str:
    """A session's name: the file name without ``.strokes.json`` (or ``.json``)."""
    n = Path(path).name
    for ext in (".strokes.json", ".json"):
        if n.endswith(ext):
            return n[: -len(ext)]
    return Path(n).stem


def _run(fn, item: BatchItem) -> BatchResult:
    """Run one task; its failure becomes its row (one line), never the batch's end."""
    t = time.perf_counter()
    try:
        out = fn(item)
        return BatchResult(item.name, "ok", time.perf_counter() - t, item.output, **out)
    except SketchDeformError as e:
        msg = str(e)
    except OSError as e:
        msg = f"{e.filename or ''}: {e.strerror or e}".lstrip(": ")
    except Exception as e:                       # noqa: BLE001 - a bug in one session
        msg = f"{type(e).__name__}: {e}"
    return BatchResult(item.name, "error", time.perf_counter() - t, item.output,
                       error=msg.splitlines()[0] if msg else "failed")


def apply_task(item: BatchItem) -> BatchResult:
    """``apply`` of one session (a top-level function, so processes and Dask can run it)."""
    return _run(_apply, item)


def render_task(item: BatchItem) -> BatchResult:
    """``render`` of one session."""
    return _run(_render, item)


def _apply(item: BatchItem) -> dict:
    from .meshio import read_session_mesh, save_result
    from .sketch import replay_mesh
    session, mesh = read_session_mesh(item.session, item.mesh)
    r = replay_mesh(mesh.V, mesh.F, session.operations)
    save_result(item.output, mesh, r.U, r.F, r.origin)
    return {"vertices": len(r.U), "faces": len(r.F)}


def _render(item: BatchItem) -> dict:
    from .frames import iter_frames
    from .meshio import load_session
    from .views import frame_views, save_gif, save_png
    session, V, F = load_session(item.session, item.mesh)
    if item.gif and session.morph_operation is None:
        raise SketchDeformError("--gif: the session has no 'morph'")
    out = Path(item.output)
    out.mkdir(parents=True, exist_ok=True)
    n, morph = 0, []
    cache: dict = {}
    for fr in iter_frames(session, V, F):
        views = frame_views(fr, cache)
        for name, img in views.items():
            save_png(img, out / f"{name}.png")
        if fr.name.startswith("morph"):
            morph.append(views[fr.name])
        n += 1
    if item.gif:
        save_gif(morph, out / "morph.gif")
    return {"frames": n}


def run_batch(task, items, jobs=1, dask=None, progress=None) -> list:
    """Run ``task`` (:func:`apply_task` or :func:`render_task`) over ``items``.

    Parameters
    ----------
    jobs : int
        Local processes (1: in this process). With ``dask``, the LocalCluster's workers.
    dask : str, optional
        "local" for a LocalCluster of ``jobs`` single-threaded worker processes, or a Dask
        scheduler's address (``tcp://host:8786``).
    progress : callable, optional
        ``progress(done, total, result)`` as each session finishes.

    Returns
    -------
    results : list of BatchResult, in the order of ``items``.

    A remote scheduler is probed first (:func:`probe_scheduler`); only then are the items'
    output folders made, so a batch that cannot start leaves nothing behind.
    """
    items = list(items)
    out: dict = {}
    if dask and dask != "local":
        probe_scheduler(dask)
    for folder in sorted({str(Path(it.output).parent) for it in items}):
        Path(folder).mkdir(parents=True, exist_ok=True)

    def done(i, r):
        out[i] = r
        if progress is not None:
            progress(len(out), len(items), r)
    if dask:
        _on_dask(task, items, jobs, dask, done)
    elif jobs <= 1 or len(items) <= 1:
        for i, it in enumerate(items):
            done(i, task(it))
    else:
        _on_processes(task, items, jobs, done)
    return [out[i] for i in range(len(items))]


def _on_processes(task, items, jobs, done):
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool
    ctx = multiprocessing.get_context("spawn")        # no forked pymeshlab / Qt state
    reported: set = set()

    def report(f, i):
        try:
            r = f.result()
        except BrokenProcessPool:
            r = BatchResult(items[i].name, "error", 0.0, items[i].output,
                            error="its worker process died (out of memory?)")
        reported.add(i)
        done(i, r)
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(items)), mp_context=ctx)
    futures: dict = {}
    try:
        futures = {pool.submit(task, it): i for i, it in enumerate(items)}
        for f in as_completed(futures):
            report(f, futures[f])
    except KeyboardInterrupt:
        # Ctrl-C: the sessions not started are not, the running ones finish (their writes are
        # atomic) and are reported, so the caller can say what was written
        for f in futures:
            f.cancel()
        for f, i in futures.items():
            if i not in reported and not f.cancelled():
                try:
                    report(f, i)
                except BaseException:            # noqa: BLE001 - a worker Ctrl-C hit too
                    pass
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _worker_imports(distributed):
    """A worker plugin that imports pymeshlab and sketchdeform on each worker's event-loop
    (main) thread before any task runs: a process that first imports them in a thread (a
    worker's task thread) may abort at exit with glibc's ``malloc_consolidate(): unaligned
    fastbin chunk detected`` (README: Troubleshooting); imported on the main thread first,
    never (0 of 24 runs)."""
    class SketchdeformImports(distributed.WorkerPlugin):    # type: ignore[name-defined]
        name = "sketchdeform-imports"

        def setup(self, worker):
            import pymeshlab  # noqa: F401

            import sketchdeform  # noqa: F401
    return SketchdeformImports()


def probe_scheduler(address: str, seconds: float | None = None) -> None:
    """A ``tcp://`` scheduler must accept a connection and send its handshake within
    ``seconds`` (``tolerances.DASK_CONNECT_SECONDS``): a port that accepts and never answers
    (or an HTTP server there, which waits for a request) would hang Dask's client forever.
    Other schemes (tls://, ...) are left to Dask."""
    import socket
    seconds = tol.DASK_CONNECT_SECONDS if seconds is None else seconds
    rest = address[len("tcp://"):] if address.startswith("tcp://") else \
        address if "://" not in address else None
    if rest is None:
        return
    host, _, port = rest.rpartition(":")
    host = host.strip("[]")
    if not host or not port.isdigit():
        raise SketchDeformError(f"--dask {address}: give the scheduler as tcp://HOST:PORT "
                                f"(or 'local')")
    try:
        with socket.create_connection((host, int(port)), timeout=seconds) as s:
            s.settimeout(seconds)
            if not s.recv(1):
                raise SketchDeformError(f"--dask {address}: the server closed the connection "
                                        f"at once; is a Dask scheduler listening there?")
    except socket.timeout:
        raise SketchDeformError(f"--dask {address}: no Dask scheduler answered within "
                                f"{seconds:g} s (the port accepts but says nothing: another "
                                f"kind of server?); check the address") from None
    except OSError as e:
        raise SketchDeformError(f"--dask {address}: cannot connect ({e.strerror or e}); is the "
                                f"scheduler running there?") from None


def _on_dask(task, items, jobs, address, done):
    from .optional import require
    distributed = require("distributed", "--dask")
    if address == "local":
        cluster = distributed.LocalCluster(n_workers=max(1, jobs), threads_per_worker=1,
                                           processes=True, dashboard_address=None)
        client = distributed.Client(cluster)
    else:                                    # run_batch has probed it
        cluster, client = None, distributed.Client(address,
                                                   timeout=tol.DASK_CONNECT_SECONDS)
    try:
        client.register_plugin(_worker_imports(distributed))
        futures = client.map(task, items, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for f in distributed.as_completed(futures):
            i = index[f.key]
            try:
                r = f.result()
            except Exception as e:                   # noqa: BLE001 - a lost worker
                r = BatchResult(items[i].name, "error", 0.0, items[i].output,
                                error=f"on the cluster: {type(e).__name__}: {e}")
            done(i, r)
    finally:
        undo = quiet_dask_teardown(client if cluster is not None else None)
        try:
            client.close()
            if cluster is not None:
                cluster.close()
        finally:
            undo()


class _TeardownFilter(logging.Filter):
    """Lets through only Dask's CRITICAL records."""

    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= logging.CRITICAL


def _quiet_dask_handlers():
    """Puts a teardown filter on the handlers of the ``distributed`` logger (Dask's one
    stderr handler; the loggers below it propagate to it) and gives back its undo."""
    f = _TeardownFilter()
    handlers = list(logging.getLogger("distributed").handlers)
    for h in handlers:
        h.addFilter(f)

    def undo():
        for h in handlers:
            h.removeFilter(f)
    return undo


def _quiet_worker() -> None:
    """Run on each worker of our own LocalCluster once every result is in: it is closing."""
    _quiet_dask_handlers()


def quiet_dask_teardown(client=None):
    """Once every result is in, what Dask logs while it shuts down is its own shutdown race,
    never the batch's: a worker whose heartbeat was in flight when the scheduler closed logs
    ``Failed to communicate with scheduler during heartbeat`` and a traceback (seen once in CI
    on a loaded machine, the table all ok). The results' errors are in the table already, so
    below CRITICAL Dask's records are dropped: in this process (scheduler, nannies, client)
    until the given undo is called, and on ``client``'s workers (only those of a LocalCluster we
    started; a scheduler's address is someone else's cluster, left alone) for the rest of their
    short lives."""
    if client is not None:
        try:
            client.run(_quiet_worker, on_error="ignore")
        except Exception:                        # noqa: BLE001 - a worker already gone
            pass
    return _quiet_dask_handlers()


def table(results, seconds, how) -> str:
    """The per-session result table and a last line of counts."""
    w = max([len(r.name) for r in results] + [7])
    lines = [f"{'session':{w}s}  status  {'vertices':>8s}  {'frames':>6s}  {'seconds':>7s}  "
             f"output / error"]
    for r in results:
        lines.append(f"{r.name:{w}s}  {r.status:6s}  {r.vertices or '':>8}  {r.frames or '':>6}"
                     f"  {r.seconds:7.2f}  {r.output if r.status == 'ok' else r.error}")
    bad = sum(r.status != "ok" for r in results)
    lines.append(f"{len(results) - bad} ok, {bad} failed in {seconds:.1f} s ({how})")
    return "\n".join(lines)


def write_summary(path, results, seconds, how):
    """``batch.json`` beside the outputs: the table as data."""
    import json
    data = {"how": how, "seconds": seconds, "ok": sum(r.status == "ok" for r in results),
            "failed": sum(r.status != "ok" for r in results),
            "sessions": [asdict(r) for r in results]}
    write_text(path, json.dumps(data, indent=1) + "\n")


def default_jobs() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
               else os.cpu_count() or 1)
