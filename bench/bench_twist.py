"""Twist and scale timings (paper 5.2, 5.3) on generated capped cylinders.

    python bench/bench_twist.py [--sizes 100000 1000000] [--repeat 3]

Full = stroke to mesh (axis ray casts, region, skinning, solve), cold (as one filter call) and
per stroke (the mesh's vertex adjacency kept, as a session replay or live session does);
update = solve only.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from sketchdeform.builtin_meshes import cylinder_with
from sketchdeform.camera import Camera
from sketchdeform.sketch import sketch_axis_precomputation
from sketchdeform.topology import vertex_adjacency


def med(fn, k):
    ts = []
    for _ in range(k):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="*", default=[100_000, 1_000_000])
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    cam = Camera.look_at(800, 800, [0, 0.5, 3.0], [0, 0.5, 0], [0, 1, 0], 30.0)
    ref = cam.project(np.linspace([0, 0.1, 0.1], [0, 0.8, 0.1], 120))[0]
    prof = [[0.0, 1.0], [0.5, 1.6], [1.0, 1.0]]
    print("| vertices | twist full (cold) | twist full (per stroke) | twist update | "
          "scale full (cold) | scale full (per stroke) | scale update |")
    print("|---|---|---|---|---|---|---|")
    for n in a.sizes:
        V, F = cylinder_with(n)
        axis = sketch_axis_precomputation(V, F, cam, ref)
        adj = vertex_adjacency(F, len(V))
        tf = med(lambda: sketch_axis_precomputation(V, F, cam, ref).twist(1.0), a.repeat)
        tp = med(lambda: sketch_axis_precomputation(V, F, cam, ref, adjacency=adj).twist(1.0),
                 a.repeat)
        tu = med(lambda: axis.twist(1.0), 10)
        sf = med(lambda: sketch_axis_precomputation(V, F, cam, ref).scale(prof), a.repeat)
        sp = med(lambda: sketch_axis_precomputation(V, F, cam, ref, adjacency=adj).scale(prof),
                 a.repeat)
        su = med(lambda: axis.scale(prof), 10)
        print(f"| {len(V)} | {tf * 1e3:.0f} ms | {tp * 1e3:.0f} ms | {tu * 1e3:.1f} ms | "
              f"{sf * 1e3:.0f} ms | {sp * 1e3:.0f} ms | {su * 1e3:.1f} ms |")


if __name__ == "__main__":
    main()
