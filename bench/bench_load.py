"""Bend timings while other processes keep every core busy, beside the same runs idle.

    python bench/bench_load.py [--size 100000] [--strokes 30] [--drags 60] [--runs 3]
                               [--busy N] [--workers 1 2]

The case: the long stroke on the generated 100k cylinder (``bench_bend.case``), smoothing on,
the mesh's adjacency kept as a session keeps it. Each run is a child process of its own
that times ``--strokes`` strokes (``sketch_bend_precomputation``) and ``--drags`` basis drags
(``bend.drag_solve`` after ``smoothing.drag_basis``), first on an idle machine and then with
``--busy`` processes (default: one per core) spinning beside it; min, median and median / min
per run. Each of ``--workers`` (default 1 and ``parallel.WORKERS``, the default) is a row:
how the kernels' own split behaves when the cores are taken.

Nothing here gates a test.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

SPIN = "while True:\n    sum(range(10000))\n"           # a busy process: one core


def child(n, strokes, drags, workers):
    sys.path.insert(0, str(HERE))
    from bench_bend import case

    from sketchdeform import parallel
    from sketchdeform.bend import drag_solve
    from sketchdeform.sketch import sketch_bend_precomputation, target_of
    from sketchdeform.topology import vertex_adjacency
    parallel.WORKERS = workers
    V, F, cam, ref, tgt = case(n, "long")
    out = {}
    adj = vertex_adjacency(F, len(V))
    adj.face_groups(V, F)
    pre = sketch_bend_precomputation(V, F, cam, ref, adjacency=adj)
    with parallel.blas_threads():
        pre.prepare_drag()                 # kept on the stroke
    T = target_of(pre, tgt)

    def drag():                                 # one operation each, as the live window's
        with parallel.blas_threads():
            return drag_solve(pre.data, T)
    drag()
    for name, fn, k in (
            ("stroke", lambda: sketch_bend_precomputation(V, F, cam, ref, adjacency=adj),
             strokes),
            ("drag", drag, drags)):
        ts = []
        for _ in range(k):
            t = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t)
        out[name] = [float(np.min(ts)), float(np.median(ts))]
    return out


def fmt(v):
    return f"{v[0] * 1e3:.1f} / {v[1] * 1e3:.1f} ms" if v else "-"


def run_child(a, workers):
    r = subprocess.run([sys.executable, __file__, "--child", str(a.size), str(a.strokes),
                        str(a.drags), str(workers)], capture_output=True, text=True)
    if r.returncode != 0:
        print(f"  (child failed: {(r.stderr.strip().splitlines() or ['?'])[-1]})",
              file=sys.stderr)
        return None
    return json.loads(r.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=100_000)
    ap.add_argument("--strokes", type=int, default=30)
    ap.add_argument("--drags", type=int, default=60)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--busy", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--workers", type=int, nargs="*", default=None)
    ap.add_argument("--child", nargs=4, type=int, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        print(json.dumps(child(*a.child)))
        return
    from sketchdeform import parallel
    workers = a.workers or sorted({1, parallel.WORKERS})
    print(f"{os.cpu_count()} cores; the long stroke on the {a.size // 1000}k cylinder, "
          f"smoothing on; {a.strokes} strokes and {a.drags} basis drags per run, "
          f"{a.runs} runs; loaded: {a.busy} spinning processes beside it\n")
    rows = []
    for rnd in range(a.runs):
        for w in workers:
            idle = run_child(a, w)
            spin = [subprocess.Popen([sys.executable, "-c", SPIN]) for _ in range(a.busy)]
            try:
                time.sleep(0.5)                           # let the spinners take the cores
                busy = run_child(a, w)
            finally:
                for p in spin:
                    p.kill()
                for p in spin:
                    p.wait()
            rows.append((rnd + 1, w, idle, busy))
    print("| run | workers | what | idle min / median | loaded min / median "
          "| loaded median / min |")
    print("|---|---|---|---|---|---|")
    for rnd, w, idle, busy in rows:
        for what in ("stroke", "drag"):
            i = idle[what] if idle else None
            b = busy[what] if busy else None
            ratio = f"{b[1] / b[0]:.2f}x" if b else "-"
            print(f"| {rnd} | {w} | {what} | {fmt(i)} | {fmt(b)} | {ratio} |")


if __name__ == "__main__":
    main()
