"""Live-window timings (issue 7): frame time and stroke-release-to-result latency in a real
Open3D window under Xvfb (llvmpipe here), driven by xdotool, on the cow (5.8k triangles) and
the cow Loop-subdivided twice (93k triangles), and with ``--scan`` the latter split by
MeshLab's midpoint subdivision to 3.0M vertices (5.9M triangles: three times every edge) and
to 5.0M (10.0M triangles: then once more its longest edges), drawn through the window's
stand-in of at most ``tolerances.LIVE_DISPLAY_FACES`` triangles.

    python bench/bench_live.py [--scan]

Frame time: the time between loop steps while the window is idle and while a stroke is drawn
(every step asks Open3D for a frame). Drag updates per second: while the target stroke is
dragged, how many times a second the bent mesh reached the screen (the mesh follows the
stroke: one cheap update per frame). Latency: from a stroke's mouse release to the end of the
frame that shows its result (the region after the reference stroke, the bent mesh after the
target stroke); "compute" is the controller's part of the second (ray casts, region,
skinning, smoothing, solve).
"""
from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from sketchdeform.harness.xdrive import (  # noqa: E402
    LEG_REFERENCE,
    LEG_TARGET,
    Display,
    LiveProcess,
    missing_tools,
    start_session,
)


def subdivided_cow(folder, midpoint=0, vertices=0) -> Path:
    """The cow Loop-subdivided twice, then ``midpoint`` times split at every edge's middle,
    then (``vertices``) once more at the middle of its edges longer than the length that
    leaves about that many vertices."""
    import pymeshlab

    from sketchdeform.meshio import load_mesh, save_mesh
    V, F = load_mesh("builtin:cow")
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(V, F.astype(np.int32)))
    ms.meshing_surface_subdivision_loop(iterations=2, threshold=pymeshlab.PercentageValue(0))
    if midpoint:
        ms.meshing_surface_subdivision_midpoint(iterations=midpoint,
                                                threshold=pymeshlab.PercentageValue(0))
    m = ms.current_mesh()
    if vertices > m.vertex_number():
        V, F = m.vertex_matrix(), m.face_matrix()
        E = np.unique(np.sort(np.r_[F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]], axis=1), axis=0)
        length = np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1)
        share = min(1.0, (vertices - len(V)) / len(E))
        del F, E
        ms.meshing_surface_subdivision_midpoint(
            iterations=1, threshold=pymeshlab.PureValue(float(np.quantile(length, 1 - share))))
        m = ms.current_mesh()
    path = Path(folder) / f"cow_loop2_mid{midpoint}_{vertices}.ply"
    save_mesh(path, m.vertex_matrix(), m.face_matrix())
    return path


def dense(P, n=120):
    """``P`` resampled to ``n`` points along its length (a drag with many mouse moves)."""
    P = np.asarray(P, float)
    t = np.r_[0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))]
    u = np.linspace(0, t[-1], n)
    return [(int(round(x)), int(round(y))) for x, y in
            zip(np.interp(u, t, P[:, 0]), np.interp(u, t, P[:, 1]), strict=True)]


def one(display, folder, mesh, pause=0.0):
    """A bend drawn in a window with no screenshots (they would cost frames): the target is
    dragged with moves faster than frames, so the window's update rate is what it can do.
    ``pause``: seconds between the window's first frame and the reference stroke (a user
    looking at the mesh first; the window builds the mesh's caches meanwhile)."""
    folder.mkdir()
    live = LiveProcess(display, folder, start_session(folder, mesh), max_seconds=300,
                       screenshots=False)
    try:
        live.wait_for_log("keys:", timeout=120)
        time.sleep(pause)
        live.key("b")
        live.drag(LEG_REFERENCE)
        live.wait_for_log("region of", timeout=120)
        live.drag(dense(LEG_TARGET, 60), pause=0.02)
        live.wait_for_log("bend applied", timeout=120)
        live.quit(120)
    finally:
        live.kill()
    return json.loads(live.stats.read_text())


def main():
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scan", action="store_true",
                    help="add the cow split to 3.0M and 5.0M vertices (a few minutes)")
    ap.add_argument("--pause", type=float, default=0.0,
                    help="seconds between the window's first frame and the first stroke "
                         "(default 0: drawn at once)")
    args = ap.parse_args()
    miss = missing_tools()
    if miss:
        sys.exit(f"bench_live needs {', '.join(miss)} (apt-get install xvfb xdotool)")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        d = Display()
        try:
            rows = [one(d, tmp / "cow", "builtin:cow", args.pause),
                    one(d, tmp / "cow100k", str(subdivided_cow(tmp)), args.pause)]
            if args.scan:
                rows.append(one(d, tmp / "cow3m", str(subdivided_cow(tmp, 3)), args.pause))
                rows.append(one(d, tmp / "cow5m", str(subdivided_cow(tmp, 3, 5_000_000)),
                                args.pause))
        finally:
            d.close()
    print("| triangles (drawn) | frame median | frame p90 | drag updates per second | "
          "reference release -> region shown | target release -> bend shown | "
          "of which compute |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        lat = r["release_to_result_ms"] + [float("nan")] * 2
        comp = (r["compute_ms"] or [float("nan")])[0]
        print(f"| {r['triangles']} ({r['drawn_triangles']}) | {r['frame_ms_median']:.1f} ms "
              f"| {r['frame_ms_p90']:.1f} ms "
              f"| {r['drag_updates_per_s']:.1f} ({r['drag_updates']} updates) "
              f"| {lat[0]:.0f} ms | {lat[1]:.0f} ms | {comp:.0f} ms |")


if __name__ == "__main__":
    main()
