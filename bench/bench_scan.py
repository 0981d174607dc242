"""A real character at scan scale: a corpus edit on its mesh subdivided to millions of vertices.

    python bench/bench_scan.py [--vertices 5000000] [--repeat 2] [edit ...]

Each edit (``harness.corpus.EDITS``; default ``ogre_arm_raise``, ``armadillo_arm_out``) has
its mesh (from ``../shared/meshes``) split by MeshLab's midpoint subdivision (pymeshlab's
``meshing_surface_subdivision_midpoint``: every edge at its middle, so the surface and the
edit's strokes stay where they were) as many times as keeps it under 1.5 x ``--vertices``,
then run through the numpy API in a child process of its own (its peak resident memory is
its own): the per-mesh caches (adjacency, face groups, cut patches), one stroke with them,
the exact update a release solves (the joint relaxation included), the drag basis and a drag
through it. Min and median of ``--repeat`` runs (at least 5 for the updates). Edits whose
mesh is not there are skipped. The generated cylinder's rows are ``bench_bend.py``'s.
Nothing here gates a test.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))


def subdivided(V, F, vertices: int):
    """(V, F, times): midpoint subdivision while the next would stay under 1.5 x
    ``vertices``."""
    import numpy as np
    import pymeshlab
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=V, face_matrix=F))
    times = 0
    while 4 * ms.current_mesh().vertex_number() <= 1.5 * vertices:
        ms.meshing_surface_subdivision_midpoint(iterations=1,
                                                threshold=pymeshlab.PercentageValue(0.0))
        times += 1
    m = ms.current_mesh()
    return (np.ascontiguousarray(m.vertex_matrix(), dtype=np.float64),
            np.ascontiguousarray(m.face_matrix(), dtype=np.int32), times)


def child(name: str, vertices: int, repeat: int) -> dict:
    import numpy as np
    from bench_bend import peak_mb, times

    from harness.corpus import EDITS, mesh_of
    from sketchdeform.bend import bend_solve, drag_solve
    from sketchdeform.parallel import blas_threads
    from sketchdeform.sketch import sketch_bend_precomputation, target_of
    from sketchdeform.topology import vertex_adjacency
    e = next(e for e in EDITS if e.name == name)
    V0, F0 = mesh_of(e)
    V, F, k = subdivided(V0, F0, vertices)
    del V0, F0
    cam, ref, tgt = e.view.camera(), np.asarray(e.reference, float), np.asarray(e.target, float)
    out = {"edit": name, "vertices": len(V), "faces": len(F), "subdivisions": k,
           "mesh MB": (V.nbytes + F.nbytes) / 2**20}
    with blas_threads():
        out["caches"], adj = times(lambda: _caches(V, F, vertex_adjacency), 1)
        out["stroke"], pre = times(lambda: sketch_bend_precomputation(
            V, F, cam, ref, adjacency=adj), repeat)
        out["region"] = len(pre.region.region)
        T = target_of(pre, tgt)
        out["release"], _ = times(lambda: pre.solve(tgt), max(repeat, 2))
        out["update"], _ = times(lambda: bend_solve(pre.data, target_of(pre, tgt)),
                                 max(repeat, 5))
        out["basis"], _ = times(lambda: pre.prepare_drag(), 1)
        out["drag"], _ = times(lambda: drag_solve(pre.data, target_of(pre, tgt)),
                               max(repeat, 5))
        px = np.linalg.norm(cam.project(bend_solve(pre.data, T))[0]
                            - cam.project(drag_solve(pre.data, T))[0], axis=1)
        out["drag error px"] = float(px.max())
    out["peak MB"] = peak_mb()
    return out


def _caches(V, F, vertex_adjacency):
    adj = vertex_adjacency(F, len(V))
    adj.face_groups(V, F)
    adj.patches()
    return adj


def pair(v):
    return f"{v[0]:.2f} / {v[1]:.2f} s" if v[0] >= 1 else f"{v[0] * 1e3:.0f} / {v[1] * 1e3:.0f} ms"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("edits", nargs="*", default=["ogre_arm_raise", "armadillo_arm_out"])
    ap.add_argument("--vertices", type=int, default=5_000_000)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        print(json.dumps(child(a.child, a.vertices, a.repeat)))
        return
    from harness.corpus import EDITS
    rows = []
    for name in a.edits:
        e = next((e for e in EDITS if e.name == name), None)
        if e is None:
            raise SystemExit(f"no edit {name!r} in harness.corpus.EDITS")
        if not Path(e.path()).is_file():
            print(f"(skipped {name}: no {e.path()})")
            continue
        got = subprocess.run([sys.executable, __file__, "--child", name, "--vertices",
                              str(a.vertices), "--repeat", str(a.repeat)],
                             capture_output=True, text=True, cwd=ROOT)
        if got.returncode != 0:
            raise SystemExit(f"{name} failed:\n{got.stderr[-2000:]}")
        rows.append(json.loads(got.stdout.strip().splitlines()[-1]))
    print(f"min / median of {a.repeat} runs (updates: at least 5)\n")
    print("| edit | vertices (midpoint x) | region | per-mesh caches | per stroke | release "
          "(exact, relaxed) | update (exact) | basis build | drag (basis) | drag error | "
          "peak RSS (mesh's arrays) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['edit']} | {r['vertices'] / 1e6:.2f}M ({r['subdivisions']}) | "
              f"{r['region'] / 1e6:.2f}M | {pair(r['caches'])} | {pair(r['stroke'])} | "
              f"{pair(r['release'])} | {pair(r['update'])} | {pair(r['basis'])} | "
              f"{pair(r['drag'])} | {r['drag error px']:.3f} px | {r['peak MB']:.0f} MB "
              f"({r['mesh MB']:.0f} MB) |")


if __name__ == "__main__":
    main()
