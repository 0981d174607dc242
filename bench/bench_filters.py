"""The MeshLab filters' cost over the kernel: one bend of the cow (the recorded cow_leg
strokes) as the kernel alone, as a bound MeshSet method and through apply_filter (both run
in-process through the compiled plugin), and as the MeshLab GUI runs it (the plugin alone,
computing through its long-lived `sketchdeform meshlab-worker`: the first call, which starts
it, and the later ones); plus 1000 calls on one MeshSet.

    python bench/bench_filters.py
"""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pymeshlab

import sketchdeform  # noqa: F401  (loads the plugin)
from sketchdeform import meshlab
from sketchdeform.meshio import sample_mesh_dir
from sketchdeform.session import read_session
from sketchdeform.sketch import run_operations

ROOT = Path(__file__).resolve().parents[1]
COW = str(sample_mesh_dir() / "cow.obj")


def timed(fn, n=15):
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts), float(np.median(ts))


def main():
    s = read_session(ROOT / "strokes" / "cow_leg.strokes.json")
    op = s.operations[0]
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(COW)
    V, F = ms.current_mesh().vertex_matrix(), ms.current_mesh().face_matrix()
    ref, tgt = json.dumps(op.reference.tolist()), json.dumps(op.target.tolist())
    cam = json.dumps(op.camera.to_dict())
    rows = [("kernel (run_operations)", timed(lambda: run_operations(V, F, s.operations))),
            ("MeshSet method", timed(lambda: ms.apply_coord_sketch_bend(
                reference=op.reference, target=op.reference, camera=op.camera))),
            ("apply_filter", timed(lambda: ms.apply_filter(
                "apply_coord_sketch_bend", reference=ref, target=ref, camera=cam)))]
    # the plugin alone (no handler, as in MeshLab's GUI): its first call starts the
    # `sketchdeform meshlab-worker` (Python and the package load), the next ones reuse it
    code = ("import sys, time, pymeshlab; pymeshlab.load_plugin(sys.argv[1]); "
            "ms = pymeshlab.MeshSet(); ms.load_new_mesh(sys.argv[2])\n"
            "for _ in range(8):\n"
            "    t = time.perf_counter(); ms.apply_filter('apply_coord_sketch_bend', "
            "reference=sys.argv[3], target=sys.argv[4], camera=sys.argv[5]); "
            "print(time.perf_counter() - t)")
    env = dict(os.environ, SKETCHDEFORM_EXE=str(Path(sys.executable).with_name("sketchdeform")))
    so = str(meshlab.loaded_plugin() or meshlab.plugin_path())
    ext = [float(t) for t in subprocess.run(
        [sys.executable, "-c", code, so, COW, ref, tgt, cam], capture_output=True, text=True,
        env=env, check=True).stdout.split()]
    rows.append(("GUI path, first call (starts the worker)", (ext[0], ext[0])))
    rows.append(("GUI path, later calls (the worker)", (min(ext[1:]), float(np.median(ext[1:])))))
    base = rows[0][1][0]
    print(f"cow, {len(V)} vertices, one bend (identity target for the in-process calls)\n")
    print("| path | min | median | over the kernel (min) |\n|---|---|---|---|")
    for name, (lo, med) in rows:
        print(f"| {name} | {lo * 1e3:.1f} ms | {med * 1e3:.1f} ms | {(lo - base) * 1e3:+.1f} ms |")
    ts = []
    for _ in range(1000):
        t = time.perf_counter()
        ms.apply_filter("compute_selection_sketch_region", reference=ref, camera=cam)
        ts.append(time.perf_counter() - t)
    print(f"\n1000 region calls on one MeshSet: median {1e3 * np.median(ts[:100]):.2f} ms "
          f"(calls 1-100), {1e3 * np.median(ts[-100:]):.2f} ms (901-1000)")


if __name__ == "__main__":
    main()
