"""Batches: N sessions (the packaged ones, cycled) applied serially, on local processes and on
a Dask LocalCluster, as ``sketchdeform apply FOLDER -o OUT [--jobs J | --dask]`` runs them.

    python bench/bench_batch.py [--sessions 200] [--jobs 2]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from sketchdeform.batch import BatchItem, apply_task, run_batch
from sketchdeform.cli import packaged_sessions


def corpus(folder: Path, n: int) -> list:
    src = list(packaged_sessions().values())
    items = []
    for i in range(n):
        s = src[i % len(src)]
        p = folder / f"s{i:04d}_{s.name}"
        p.write_text(s.read_text())
        items.append(BatchItem(p.name.split(".")[0], str(p), str(folder / f"out{i:04d}.ply")))
    return items


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", type=int, default=200)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as d:
        items = corpus(Path(d), a.sessions)
        runs = [("serial (in this process)", dict(jobs=1)),
                (f"{a.jobs} local processes", dict(jobs=a.jobs))]
        try:
            import distributed  # noqa: F401
            runs.append((f"Dask LocalCluster, {a.jobs} workers", dict(jobs=a.jobs, dask="local")))
        except ImportError:
            print("(distributed not installed: no Dask row)")
        for name, kw in runs:
            t = time.perf_counter()
            res = run_batch(apply_task, items, **kw)
            wall = time.perf_counter() - t
            ok = sum(r.status == "ok" for r in res)
            work = sum(r.seconds for r in res)
            rows.append((name, wall, ok, work))
    print(f"\n{a.sessions} sessions (the {len(packaged_sessions())} packaged ones, cycled)\n")
    print("| how | wall | sessions ok | sum of per-session times | speed-up |")
    print("|---|---|---|---|---|")
    for name, wall, ok, work in rows:
        print(f"| {name} | {wall:.1f} s | {ok} | {work:.1f} s | {rows[0][1] / wall:.2f}x |")


if __name__ == "__main__":
    main()
