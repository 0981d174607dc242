"""Smoothing-system solvers (paper 5.4) on generated capped cylinders.

    python bench/bench_smoothing.py [--sizes 10000 100000 1000000]

The free set is the middle 80 % of the cylinder's height (the region of a bend), the fixed
ring the rows above and below it. Timed per stroke (build, and for LU the factorization, plus
the one solve for s) and per update (the one solve for theta), for SuperLU (symmetric
ordering) reused across updates against Jacobi-preconditioned CG started from the
unsmoothed values; "break-even" is the number of updates per stroke above which LU wins.
Medians, inside the operation scope the kernels run in (``parallel.blas_threads``: BLAS
pinned, freed memory kept).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from sketchdeform.builtin_meshes import cylinder_with
from sketchdeform.parallel import blas_threads
from sketchdeform.smoothing import smoothing_precomputation, smoothing_solve
from sketchdeform.topology import vertex_adjacency


def med(fn, k):
    ts = []
    for _ in range(k):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="*", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    print("| region vertices | build | LU factor | LU solve | CG solve | LU per stroke | "
          "CG per stroke | break-even updates | max abs LU - CG |")
    print("|---|---|---|---|---|---|---|---|---|")
    with blas_threads():
        for n in a.sizes:
            row(n, a, rng)


def row(n, a, rng):
    """One table row: the cylinder of about ``n`` vertices."""
    V, F = cylinder_with(n)
    adj = vertex_adjacency(F, len(V))
    y = V[:, 1]
    lo, hi = np.quantile(y, [0.1, 0.9])
    free = np.flatnonzero((y > lo) & (y < hi))
    s = (y[free] - lo) / (hi - lo)
    u = np.sin(3 * s) + 0.05 * rng.standard_normal(len(free))   # a trembling theta
    tb, _ = med(lambda: smoothing_precomputation(V, adj, free, method="cg"), a.repeat)
    tf, lu = med(lambda: smoothing_precomputation(V, adj, free, method="lu"), 1)
    cg = smoothing_precomputation(V, adj, free, method="cg")
    ring = np.zeros(len(lu.ring))
    ts, x_lu = med(lambda: smoothing_solve(lu, u, ring), 5)
    tc, x_cg = med(lambda: smoothing_solve(cg, u, ring), 5)
    lu_stroke, cg_stroke = tf + ts, tb + tc
    even = (lu_stroke - cg_stroke) / max(tc - ts, 1e-12) if tc > ts else float("inf")
    print(f"| {len(free)} | {tb * 1e3:.0f} ms | {(tf - tb) * 1e3:.0f} ms | "
          f"{ts * 1e3:.1f} ms | {tc * 1e3:.1f} ms | {lu_stroke * 1e3:.0f} ms | "
          f"{cg_stroke * 1e3:.0f} ms | {even:.0f} | {np.abs(x_lu - x_cg).max():.1e} |")


if __name__ == "__main__":
    main()
