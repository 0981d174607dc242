"""Bend timings: full bend (stroke to mesh) and drag update, beside Open3D's ARAP.

    python bench/bench_bend.py [--sizes 10000 100000 1000000] [--no-arap] [--repeat 5]

"full bend (cold)" is what one filter call pays (mesh adjacency included); "per stroke" is what
a live session or a session replay pays for each new stroke, the vertex adjacency being kept per
mesh. Each row: a generated capped cylinder (or the cow) viewed from the front, a straight reference
stroke up its middle and a target curving 90 degrees. Open3D's deform_as_rigid_as_possible gets
the same static vertices (fixed) and the rigid part (handle, moved to where our bend put it),
max_iter 10. Medians of --repeat runs; the ray-cast scene is built per stroke (culled, see
sketchdeform.raycast). Nothing here gates a test.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from sketchdeform.bend import bend_solve
from sketchdeform.builtin_meshes import cylinder_with
from sketchdeform.camera import Camera
from sketchdeform.meshio import load_mesh
from sketchdeform.region_of_interest import region_of_interest
from sketchdeform.sketch import (
    band_width,
    lift_reference,
    sketch_bend_precomputation,
    sketch_bend_solve,
    target_of,
)
from sketchdeform.topology import vertex_adjacency


def median_time(fn, repeat):
    ts = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), out


def cylinder_case(n):
    V, F = cylinder_with(n)
    cam = Camera.look_at(800, 800, [0, 0.5, 3.0], [0, 0.5, 0], [0, 1, 0], 30.0)
    ref = cam.project(np.linspace([0, 0.1, 0.1], [0, 0.8, 0.1], 120))[0]
    a = np.linspace(0, np.pi / 2, 120)
    r = np.linalg.norm(ref[-1] - ref[0]) / (np.pi / 2)
    tgt = ref[0] + np.column_stack([r * (1 - np.cos(a)), -r * np.sin(a)])
    return f"cylinder {len(V) // 1000}k", V, F, cam, ref, tgt


def cow_case():
    from pathlib import Path

    from sketchdeform.session import read_session
    s = read_session(Path(__file__).parents[1] / "strokes" / "cow_leg.strokes.json")
    V, F = load_mesh(s.mesh)
    op = s.operations[0]
    return "cow 2.9k", V, F, op.camera, op.reference, op.target


def arap(V, F, static, handle, U_handle):
    import open3d as o3d
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(V), o3d.utility.Vector3iVector(F))
    ids = np.concatenate([static, handle]).astype(np.int32)
    pos = np.vstack([V[static], U_handle])
    t = time.perf_counter()
    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        mesh.deform_as_rigid_as_possible(o3d.utility.IntVector(ids),
                                         o3d.utility.Vector3dVector(pos), max_iter=10)
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="*", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--no-arap", action="store_true")
    ap.add_argument("--arap-max", type=int, default=100_000,
                    help="skip ARAP above this many vertices (79 s at 1M in notes/MEASURED.md)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-smooth", action="store_true",
                    help="bend without smoothing (paper 5.4; sessions smooth by default)")
    a = ap.parse_args()
    sm = not a.no_smooth
    cases = [cow_case()] + [cylinder_case(n) for n in a.sizes]
    rows = []
    for name, V, F, cam, ref, tgt in cases:
        rep = a.repeat if len(V) < 500_000 else max(1, a.repeat // 2)
        t_full, U = median_time(lambda: sketch_bend_solve(
            sketch_bend_precomputation(V, F, cam, ref, smooth=sm), tgt), rep)
        t_adj, adj = median_time(lambda: vertex_adjacency(F, len(V)), rep)
        t_stroke, _ = median_time(lambda: sketch_bend_solve(
            sketch_bend_precomputation(V, F, cam, ref, adjacency=adj, smooth=sm), tgt), rep)
        pre = sketch_bend_precomputation(V, F, cam, ref, adjacency=adj, smooth=sm)
        t_lift, (_, C, _) = median_time(lambda: lift_reference(V, F, cam, ref), rep)
        w = band_width(cam, C[0])                       # fuzzy cuts, as a stroke has them
        t_region, _ = median_time(lambda: region_of_interest(V, F, C, adj, w), rep)
        T = target_of(pre, tgt)
        t_upd, _ = median_time(lambda: bend_solve(pre.data, T), max(rep, 20))
        t_updf, _ = median_time(lambda: sketch_bend_solve(pre, tgt), max(rep, 20))
        t_arap = np.nan
        if not a.no_arap and len(V) <= a.arap_max:
            t_arap = arap(V, F, pre.region.static, pre.region.rigid, U[pre.region.rigid])
        rows.append((name, len(V), len(pre.region.region), t_full, t_adj, t_stroke, t_lift,
                     t_region, t_upd, t_updf, t_arap))
    hdr = ("mesh", "vertices", "region", "full bend (cold)", "adjacency (per mesh)",
           "full bend (per stroke)", "curve+raycast", "region find (fuzzy cuts)", "update",
           "update+filter", "Open3D ARAP", "ARAP / full (cold)")
    print(f"smoothing (paper 5.4): {'on' if sm else 'off'}")
    print("| " + " | ".join(hdr) + " |")
    print("|" + "---|" * len(hdr))
    for r in rows:
        name, n, nr, tf, tad, ts, tl, tr, tu, tuf, ta = r
        ratio = f"{ta / tf:.0f}x" if np.isfinite(ta) else "-"
        arap_s = f"{ta * 1e3:.0f} ms" if np.isfinite(ta) else "skipped"
        print(f"| {name} | {n} | {nr} | {tf * 1e3:.1f} ms | {tad * 1e3:.1f} ms | "
              f"{ts * 1e3:.1f} ms | {tl * 1e3:.1f} ms | "
              f"{tr * 1e3:.1f} ms ({100 * tr / ts:.0f} %) | "
              f"{tu * 1e3:.2f} ms | "
              f"{tuf * 1e3:.2f} ms | {arap_s} | {ratio} |")


if __name__ == "__main__":
    main()
