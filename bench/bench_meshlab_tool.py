"""MeshLab's Sketch Deform edit tool (issue 33) in the real MeshLab GUI under Xvfb (llvmpipe
here), driven by xdotool: how often the mesh follows a target stroke dragged over MeshLab's
3D view, on the cow (2.9k vertices) and the cow subdivided to 100k vertices (``--vertices``);
beside it, the same bend in the Open3D live window (bench_live), the peer on the same machine
in the same run.

    export SKETCHDEFORM_MESHLAB_GUI=$(bash tests/meshlab_gui/build_gui.sh)
    python bench/bench_meshlab_tool.py

"Updates a second" is what the tool's worker reports after the drag: the previews it sent
back over the drag's duration (one per batch of pointer events; the moves that arrive while
one is computed go in the next batch). The drag sends a move every ``--pause`` seconds
(plus xdotool's own few ms), faster than the updates, so the rate is what the tool can do.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_live import dense, one  # noqa: E402

from sketchdeform import meshlab  # noqa: E402
from sketchdeform.camera import Camera  # noqa: E402
from sketchdeform.harness import meshlab_gui  # noqa: E402
from sketchdeform.harness.xdrive import Display  # noqa: E402
from sketchdeform.meshio import load_mesh, sample_mesh_dir, save_mesh  # noqa: E402
from sketchdeform.raycast import first_hits  # noqa: E402
from sketchdeform.session import read_session  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def subdivided_cow(folder, vertices) -> Path:
    """The cow Loop-subdivided until it has at least ``vertices``, then simplified to about
    that many (quadric edge collapse); the cow itself for 0."""
    import pymeshlab
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(sample_mesh_dir() / "cow.obj"))
    while ms.current_mesh().vertex_number() < vertices:
        ms.meshing_surface_subdivision_loop(iterations=1, threshold=pymeshlab.PercentageValue(0))
    if vertices and ms.current_mesh().vertex_number() > 1.05 * vertices:
        ms.meshing_decimation_quadric_edge_collapse(targetfacenum=2 * vertices)
    m = ms.current_mesh()
    path = Path(folder) / f"cow_{m.vertex_number()}.ply"
    save_mesh(path, m.vertex_matrix(), m.face_matrix())
    return path


def leg_strokes(cam, V, F):
    """The front leg the cow_leg session's reference runs along, in pixels of ``cam``, and a
    target that swings it 40 degrees."""
    op = read_session(ROOT / "strokes" / "cow_leg.strokes.json").operations[0]
    t, face = first_hits(V, F, op.camera, op.reference)
    O, D = op.camera.rays(op.reference)
    ref, _ = cam.project((O + D * t[:, None])[face >= 0])
    a = np.radians(40.0)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return ref, ref[0] + (ref - ref[0]) @ rot.T


def tool(exe, so, command, display, folder, mesh, pause):
    folder.mkdir()
    g = meshlab_gui.MeshLabGUI(exe, display, folder, so, mesh, command)
    try:
        time.sleep(1.0)
        t0 = time.perf_counter()
        g.key("ctrl+alt+k")
        log = g.wait_for_log("bend: draw the reference", timeout=180)
        start = time.perf_counter() - t0
        view = json.loads(re.findall(r"camera of the view: (\{.*\})", log)[-1])
        cam = Camera(view["width"], view["height"], view["intrinsic"], view["extrinsic"])
        origin = g.view_origin(cam.width, cam.height)
        V, F = load_mesh(str(mesh))
        ref, tgt = leg_strokes(cam, V, F)
        t0 = time.perf_counter()
        g.drag(origin, dense(ref, 30), pause=pause)
        g.wait_for_log("region of", timeout=180)
        region = time.perf_counter() - t0
        time.sleep(2.0)                             # the drag basis builds meanwhile
        g.drag(origin, dense(tgt, 150), pause=pause)
        log = g.wait_for_log("bend applied", timeout=180)
        n, secs, worker = re.findall(r"drag: the mesh followed (\d+) times in ([\d.]+) s "
                                     r".*the worker (\d+) ms an update", log)[-1]
        return {"vertices": len(V), "start_s": start, "region_s": region,
                "updates": int(n), "drag_s": float(secs), "worker_ms": float(worker)}
    finally:
        g.quit()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pause", type=float, default=0.005, help="seconds between moves")
    ap.add_argument("--vertices", type=int, nargs="*", default=[0, 100_000],
                    help="meshes: the cow subdivided to about this many vertices (0: the cow)")
    ap.add_argument("--no-peer", action="store_true", help="skip the Open3D live window")
    ap.add_argument("--repeat", type=int, default=1, help="drags in the tool per mesh (a fresh "
                    "MeshLab each); the table gives the min and median rate")
    a = ap.parse_args()
    exe = os.environ.get("SKETCHDEFORM_MESHLAB_GUI")
    if not exe:
        sys.exit("set SKETCHDEFORM_MESHLAB_GUI to the MeshLab GUI "
                 "(bash tests/meshlab_gui/build_gui.sh prints it)")
    exe = Path(exe)
    command = shutil.which("sketchdeform", path=str(Path(sys.executable).parent))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        os.environ["SKETCHDEFORM_PLUGIN_DIR"] = str(tmp / "plugin")
        so = meshlab.build("float", common_lib=exe.parent / "libmeshlab-common.so",
                           log=lambda *_: None)
        d = Display()
        try:
            for it in a.vertices:
                mesh = subdivided_cow(tmp, it)
                runs = [tool(exe, so, command, d, tmp / f"tool{it}_{k}", mesh, a.pause)
                        for k in range(a.repeat)]
                r = dict(runs[0], runs=runs)
                if not a.no_peer:
                    live = one(d, tmp / f"live{it}", str(mesh))
                    r["live_updates_per_s"] = live["drag_updates_per_s"]
                rows.append(r)
        finally:
            d.close()
    print("| vertices | tool on (worker start) | reference -> region | drag updates a second "
          "(MeshLab tool; min / median of the runs) | the worker's ms an update (median) | "
          "drag updates a second (Open3D live window) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        peer = r.get("live_updates_per_s")
        rates = [x["updates"] / x["drag_s"] for x in r["runs"]]
        rate = (f"{rates[0]:.1f} ({r['updates']} in {r['drag_s']:.1f} s)" if len(rates) == 1
                else f"{min(rates):.1f} / {float(np.median(rates)):.1f} ({len(rates)} runs)")
        worker = float(np.median([x["worker_ms"] for x in r["runs"]]))
        print(f"| {r['vertices']} | {r['start_s']:.1f} s | {r['region_s']:.2f} s | {rate} | "
              f"{worker:.0f} | {'-' if peer is None else f'{peer:.1f}'} |")


if __name__ == "__main__":
    main()
