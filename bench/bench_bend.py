"""Bend timings with the defaults on, beside Open3D's ARAP and libigl's biharmonic deformation.

    python bench/bench_bend.py [--sizes 10000 100000 300000 1000000] [--repeat 5]
                               [--peers-max 300000] [--no-peers] [--no-command]

Every case runs in a child process of its own (so its peak resident memory is its own):
a generated capped cylinder (``builtin_meshes.cylinder_with``) seen from the front, and

- a **long** stroke up 70 % of it (the region is about 70 % of the mesh), or
- a **short** one over its last 7 % (a finger of a big scan: a small region on a big mesh),

each bent by a target curling 90 degrees, smoothing on (as sessions have it) and off. Rows:
"per stroke" is what each new stroke pays in a replay or a live session (the mesh's vertex
adjacency, the spatial grouping of its faces and, from 200k vertices, the patches its cut
pieces are found on kept per mesh; the faces' boxes, per pose, paid by every stroke),
"cold" one filter call (the adjacency and face groups included; it finds the pieces on
the whole mesh's graph, as a first stroke does), the phases of the stroke, "update" the
exact drag update (target stroke to positions: what a release and a replay solve), "drag"
the live window's update through the per-stroke smoothing basis (``smoothing.drag_basis``,
built in the background after the first stroke; its build time is given too). Min and
median of ``--repeat`` runs (at least 20 for the updates). "peak RSS" is the child's peak
before the cold call and the phases are timed: the mesh, its caches, one stroke, its basis
and drag (a session's; each timed call's result is let go before the next).

Peers get the same problem (the long stroke's static vertices fixed, its rigid part moved to
where our bend put it): Open3D ``deform_as_rigid_as_possible`` with 10 iterations (it factors
on every call) and libigl's biharmonic deformation (``harmonic_integrated_from_laplacian_and_mass``
with k = 2, ``min_quad_with_fixed_precompute`` once, ``min_quad_with_fixed_solve`` per drag),
skipped above ``--peers-max`` vertices (see ../shared/notes for 1M: 79 s and 200 s) or where
libigl is not installed (``pip install libigl``). Then the whole command: ``sketchdeform apply``
on the cow and on each cylinder (time and peak memory) beside ``python -c pass``.

Nothing here gates a test.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def times(fn, repeat):
    """(min, median) seconds of ``repeat`` calls, and the last result (each call's result is
    let go before the next: one alive at a time, as in a session)."""
    ts, out = [], None
    for _ in range(repeat):
        out = None
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return (float(np.min(ts)), float(np.median(ts))), out


def case(n, stroke):
    """Mesh, camera, reference and target of a case."""
    from sketchdeform.builtin_meshes import cylinder_with
    from sketchdeform.camera import Camera
    V, F = cylinder_with(n)
    cam = Camera.look_at(800, 800, [0, 0.5, 3.0], [0, 0.5, 0], [0, 1, 0], 30.0)
    y0, y1 = (0.1, 0.8) if stroke == "long" else (0.925, 0.995)
    ref = cam.project(np.linspace([0, y0, 0.1], [0, y1, 0.1], 120))[0]
    a = np.linspace(0, np.pi / 2, 120)
    r = np.linalg.norm(ref[-1] - ref[0]) / (np.pi / 2)
    tgt = ref[0] + np.column_stack([r * (1 - np.cos(a)), -r * np.sin(a)])
    return V, F, cam, ref, tgt


def peak_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def child_ours(n, stroke, smooth, repeat):
    from sketchdeform import tolerances as tol
    from sketchdeform.bend import bend_precomputation, bend_solve, drag_solve
    from sketchdeform.parallel import blas_threads
    from sketchdeform.polyline import length, smoothed_curve
    from sketchdeform.region_of_interest import region_of_interest
    from sketchdeform.sketch import (
        band_width,
        curve_sigma,
        lift_reference,
        pixel_size,
        sketch_bend_precomputation,
        sketch_bend_solve,
        target_of,
    )
    from sketchdeform.spatial import face_groups, mesh_boxes
    from sketchdeform.topology import vertex_adjacency, vertex_patches
    V, F, cam, ref, tgt = case(n, stroke)
    big = n >= 500_000
    rep = max(2, repeat // 2) if big else repeat
    out = {"vertices": len(V)}
    with blas_threads():
        out["adjacency"], adj = times(lambda: vertex_adjacency(F, len(V)), rep)
        out["face groups"] = times(lambda: face_groups(V, F), rep)[0]
        groups = adj.face_groups(V, F)                         # kept with it, per mesh
        if len(V) >= tol.PATCH_MIN_VERTICES:     # a big mesh's cut patches: per mesh too
            out["patches"] = times(              # (built at its second stroke)
                lambda: vertex_patches(adj, groups.order), rep)[0]
            adj.patches()
        out["stroke"], pre = times(lambda: sketch_bend_precomputation(
            V, F, cam, ref, adjacency=adj, smooth=smooth), rep)
        out["region"] = len(pre.region.region)
        T = target_of(pre, tgt)
        k = max(repeat, 5 if big else 20)
        out["update"] = times(lambda: bend_solve(pre.data, target_of(pre, tgt)), k)[0]
        if smooth:
            out["basis build"] = times(lambda: pre.prepare_drag(), 1)[0]
            out["drag"] = times(lambda: drag_solve(pre.data, target_of(pre, tgt)), k)[0]
        # the peak of what a session holds: the mesh's caches, one stroke, its basis and a
        # drag's positions (the timed results are not kept)
        out["peak MB"] = peak_mb()
        if smooth:
            exact, fast = bend_solve(pre.data, T), drag_solve(pre.data, T)
            px = np.linalg.norm(cam.project(exact)[0] - cam.project(fast)[0], axis=1)
            out["drag error px"] = float(px.max())
            del exact, fast
        # a one-shot filter call after it (its memory would raise the session's peak)
        out["cold"], _ = times(lambda: sketch_bend_solve(
            sketch_bend_precomputation(V, F, cam, ref, smooth=smooth), tgt), rep)
        # phases, as sketch_bend_precomputation runs them
        out["boxes"], boxes = times(lambda: mesh_boxes(V, groups), rep)
        out["lift"], (_, C, plane) = times(lambda: lift_reference(V, F, cam, ref,
                                                                  boxes=boxes), rep)
        if smooth:
            C = smoothed_curve(C, curve_sigma(cam, plane.origin))
        out["find region"], region = times(lambda: region_of_interest(
            V, F, C, adj, band_width(cam, C[0]), boxes=boxes), rep)
        joint = tol.JOINT_PX * pixel_size(cam, plane.origin) / length(C) if smooth else 0.0
        out["skin+smoothing"], _ = times(lambda: bend_precomputation(
            V, C, plane, region, adj, smooth, joint), rep)
    return out


def child_peer(n, which, repeat):
    from sketchdeform.sketch import sketch_bend_precomputation, sketch_bend_solve
    V, F, cam, ref, tgt = case(n, "long")
    pre = sketch_bend_precomputation(V, F, cam, ref)
    U = sketch_bend_solve(pre, tgt)
    static, handle = pre.region.static, pre.region.rigid
    rep = max(1, repeat // 2) if n > 100_000 else repeat
    out = {"vertices": len(V)}
    if which == "arap":
        import open3d as o3d
        mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(V),
                                         o3d.utility.Vector3iVector(F))
        ids = o3d.utility.IntVector(np.concatenate([static, handle]).astype(np.int32))
        pos = o3d.utility.Vector3dVector(np.vstack([V[static], U[handle]]))

        def run():
            with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
                return mesh.deform_as_rigid_as_possible(ids, pos, max_iter=10)
        out["arap"], _ = times(run, rep)
    else:
        import igl
        Fi = np.ascontiguousarray(F, dtype=np.int64)
        known = np.concatenate([static, handle]).astype(np.int64)
        Y = np.vstack([np.zeros((len(static), 3)), U[handle] - V[handle]])

        def precompute():
            L = igl.cotmatrix(V, Fi)
            M = igl.massmatrix(V, Fi, igl.MASSMATRIX_TYPE_VORONOI)
            Q = igl.harmonic_integrated_from_laplacian_and_mass(L, M, 2)
            data = igl.min_quad_with_fixed_data()
            igl.min_quad_with_fixed_precompute(Q, known, pd=True, data=data)
            return data
        out["biharmonic precompute"], data = times(precompute, max(1, rep // 2))
        B = np.zeros((len(V), 3))
        out["biharmonic solve"], _ = times(
            lambda: igl.min_quad_with_fixed_solve(data, B, Y), max(rep, 5))
    out["peak MB"] = peak_mb()
    return out


def run_child(args) -> dict | None:
    r = subprocess.run([sys.executable, __file__, "--child", *map(str, args)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        tail = (r.stderr.strip().splitlines() or ["?"])[-1]
        print(f"  ({' '.join(map(str, args))}: {tail})", file=sys.stderr)
        return None
    return json.loads(r.stdout.strip().splitlines()[-1])


def command_times(repeat):
    """Whole-command times (min, median) and peak memory of ``sketchdeform apply`` runs."""
    exe = Path(sys.executable).with_name("sketchdeform")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        def timed(cmd):
            ts, peak = [], 0.0
            for _ in range(repeat):
                t = time.perf_counter()
                r = subprocess.run(["/usr/bin/time", "-f", "%M", *cmd], capture_output=True,
                                   text=True) if Path("/usr/bin/time").exists() else \
                    subprocess.run(cmd, capture_output=True, text=True)
                ts.append(time.perf_counter() - t)
                if r.returncode != 0:
                    return None
                last = r.stderr.strip().splitlines()[-1:] or ["0"]
                peak = max(peak, float(last[0]) / 1024 if last[0].isdigit() else 0.0)
            return float(np.min(ts)), float(np.median(ts)), peak
        rows.append(("python -c pass", timed([sys.executable, "-c", "pass"])))
        rows.append(("sketchdeform --help", timed([str(exe), "--help"])))
        out = Path(tmp) / "out.ply"
        rows.append(("sketchdeform apply strokes/cow_leg (2.9k)", timed(
            [str(exe), "apply", str(ROOT / "strokes" / "cow_leg.strokes.json"), "-o", str(out)])))
        return rows


def command_sizes(sizes, repeat):
    """``sketchdeform apply`` of the long smoothed bend on each cylinder, from a PLY file."""
    from sketchdeform.meshio import save_mesh
    from sketchdeform.operations import Bend
    from sketchdeform.session import Session, write_session
    exe = Path(sys.executable).with_name("sketchdeform")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            V, F, cam, ref, tgt = case(n, "long")
            mesh = Path(tmp) / f"cyl{n}.ply"
            save_mesh(mesh, V, F)
            s = Path(tmp) / f"cyl{n}.strokes.json"
            write_session(Session(mesh=str(mesh), camera=cam,
                                  operations=[Bend(cam, reference=ref, target=tgt)]), s)
            del V, F
            ts, peak = [], 0.0
            for _ in range(max(1, repeat // 2) if n > 100_000 else repeat):
                t = time.perf_counter()
                r = subprocess.run(["/usr/bin/time", "-f", "%M", str(exe), "apply", str(s),
                                    "-o", str(Path(tmp) / "out.ply")],
                                   capture_output=True, text=True)
                ts.append(time.perf_counter() - t)
                peak = max(peak, float(r.stderr.strip().splitlines()[-1]) / 1024)
            rows.append((n, float(np.min(ts)), float(np.median(ts)), peak))
            mesh.unlink()
    return rows


def ms(t):
    return f"{t * 1e3:.1f}" if t < 0.1 else f"{t * 1e3:.0f}"


def pair(v):
    """'min / median' of a (min, median) pair, in ms or s."""
    if v is None:
        return "-"
    lo, med = v
    if med >= 10:
        return f"{lo:.1f} / {med:.1f} s"
    return f"{ms(lo)} / {ms(med)} ms"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="*",
                    default=[10_000, 100_000, 300_000, 1_000_000])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--peers-max", type=int, default=300_000)
    ap.add_argument("--no-peers", action="store_true")
    ap.add_argument("--no-command", action="store_true")
    ap.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        kind, n = a.child[0], int(a.child[1])
        out = child_ours(n, a.child[2], a.child[3] == "on", a.repeat) if kind == "ours" \
            else child_peer(n, kind, a.repeat)
        print(json.dumps(out))
        return
    print(f"{os.cpu_count()} cores; min / median of {a.repeat} runs (updates: at least 20); "
          f"each case in its own process\n")
    ours = {}
    for n in a.sizes:
        for stroke in ("long", "short"):
            for sm in ("on", "off"):
                ours[n, stroke, sm] = run_child(["ours", n, stroke, sm, "--repeat", a.repeat])
    peers = {}
    if not a.no_peers:
        for n in a.sizes:
            if n <= a.peers_max:
                for which in ("arap", "igl"):
                    peers[n, which] = run_child([which, n, "--repeat", a.repeat])

    hdr = ["mesh", "stroke", "region", "per stroke", "cold", "update (exact)",
           "drag (basis)", "basis build", "drag error", "peak RSS"]
    print("### sketchdeform bend, smoothing on (off)\n")
    print("| " + " | ".join(hdr) + " |")
    print("|" + "---|" * len(hdr))
    for (n, stroke, sm), r in ours.items():
        if sm != "on" or r is None:
            continue
        off = ours.get((n, stroke, "off")) or {}
        br = r.get("basis build")
        print(f"| cylinder {r['vertices'] // 1000}k | {stroke} | {r['region'] / 1000:.3g}k | "
              f"{pair(r['stroke'])} ({ms(off['stroke'][0]) if off else '-'}) | "
              f"{pair(r['cold'])} | {pair(r['update'])} "
              f"({ms(off['update'][0]) if off else '-'}) | {pair(r.get('drag'))} | "
              f"{ms(br[0]) + ' ms' if br else '-'} | {r.get('drag error px', 0):.3f} px | "
              f"{r['peak MB']:.0f} MB |")
    print("\n### phases of a stroke (min, smoothing on)\n")
    print("| mesh | stroke | adjacency + face groups (+ cut patches) (per mesh) "
          "| face boxes (per pose) "
          "| curve + ray cast | region (fuzzy cuts) | skinning + smoothing system |")
    print("|---|---|---|---|---|---|---|")
    for (_n, stroke, sm), r in ours.items():
        if sm == "on" and r is not None:
            patches = f" + {ms(r['patches'][0])}" if "patches" in r else ""
            print(f"| {r['vertices'] // 1000}k | {stroke} | {ms(r['adjacency'][0])} + "
                  f"{ms(r['face groups'][0])}{patches} ms | {ms(r['boxes'][0])} ms | "
                  f"{ms(r['lift'][0])} ms | {ms(r['find region'][0])} ms | "
                  f"{ms(r['skin+smoothing'][0])} ms |")
    if peers:
        print("\n### peers on the long stroke's problem (ratios against our smoothed bend)\n")
        print("| mesh | Open3D ARAP, 10 it. | / our per stroke | libigl biharmonic precompute "
              "| / our per stroke | biharmonic solve per drag | / our drag |")
        print("|---|---|---|---|---|---|---|")
        for n in a.sizes:
            if n > a.peers_max:
                print(f"| {n // 1000}k | skipped (> --peers-max) | | skipped | | | |")
                continue
            o = ours.get((n, "long", "on")) or {}
            ar, ig = peers.get((n, "arap")), peers.get((n, "igl"))
            st, dr = o.get("stroke", (np.nan,))[0], o.get("drag", (np.nan,))[0]
            arap = pair(ar["arap"]) if ar else "-"
            r_arap = f"{ar['arap'][0] / st:.0f}x" if ar else "-"
            if ig:
                bp, bs = ig["biharmonic precompute"], ig["biharmonic solve"]
                bi = (f"{pair(bp)} | {bp[0] / st:.0f}x | {pair(bs)} | {bs[0] / dr:.1f}x")
            else:
                bi = "not installed (pip install libigl) | | |"
            print(f"| {n // 1000}k | {arap} | {r_arap} | {bi} |")
    if not a.no_command:
        print("\n### the whole command\n")
        print("| command | min / median | peak RSS |")
        print("|---|---|---|")
        for name, v in command_times(a.repeat):
            if v is not None:
                print(f"| `{name}` | {ms(v[0])} / {ms(v[1])} ms | {v[2]:.0f} MB |")
        for n, lo, med, peak in command_sizes(a.sizes, a.repeat):
            print(f"| `sketchdeform apply` long bend, cylinder {n // 1000}k (PLY in and out) | "
                  f"{ms(lo)} / {ms(med)} ms | {peak:.0f} MB |")


if __name__ == "__main__":
    main()
