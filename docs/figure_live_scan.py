"""The live window on a scan: the cow split to 5.0M vertices (10.0M triangles), drawn through
its stand-in (``topology.display_proxy``), in a real Open3D window under Xvfb driven by
xdotool (llvmpipe here).

    python docs/figure_live_scan.py [--out docs/images]

Writes ``live_scan_proxy.png``: the leg's region after the reference stroke, the leg
following the target stroke during the drag, the bent leg after the release. Needs Xvfb and
xdotool (``apt-get install xvfb xdotool``); it takes about a minute.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_live import dense, subdivided_cow  # noqa: E402

from sketchdeform.harness.xdrive import (  # noqa: E402
    LEG_REFERENCE,
    LEG_TARGET,
    Display,
    LiveProcess,
    start_session,
)


def main():
    from PIL import Image
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "images"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        mesh = subdivided_cow(tmp, 3, 5_000_000)
        d = Display()
        try:
            run = tmp / "run"
            run.mkdir()
            live = LiveProcess(d, run, start_session(run, str(mesh)), max_seconds=300)
            try:
                live.wait_for_log("keys:", timeout=120)
                live.key("b")
                live.drag(LEG_REFERENCE)
                live.wait_for_log("region of", timeout=120)
                live.wait_for_mesh_shots(1, timeout=120)
                live.drag(dense(LEG_TARGET, 60), pause=0.02)
                live.wait_for_log("bend applied", timeout=120)
                live.wait_for_mesh_shots(2, timeout=120)
                live.quit(120)
            finally:
                live.kill()
            shots = sorted(live.shots.iterdir())
        finally:
            d.close()
        drags = [p for p in shots if p.name.endswith("_drag.png")]
        meshes = [p for p in shots if p.name.endswith("_mesh.png")]
        panels = [meshes[0], drags[len(drags) // 2], meshes[-1]] if drags else \
            [meshes[0], meshes[-1]]
        ims = [Image.open(p).convert("RGB") for p in panels]
        ims = [im.resize((im.width * 3 // 4, im.height * 3 // 4), Image.LANCZOS) for im in ims]
        w, h = ims[0].size
        out = Image.new("RGB", (w * len(ims), h), "white")
        for i, im in enumerate(ims):
            out.paste(im, (i * w, 0))
        path = Path(args.out) / "live_scan_proxy.png"
        out.save(path, optimize=True)
        print(path, len(shots), "screenshots")


if __name__ == "__main__":
    main()
