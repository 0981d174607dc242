"""docs/images/meshlab_tool.gif: MeshLab's Sketch Deform edit tool on the cow, in the real
MeshLab GUI under Xvfb, driven by xdotool as a person would: the tool turned on (Ctrl+Alt+K),
a reference stroke along the front leg (the region shows coloured by s), a target stroke
dragged (the leg follows it), the release.

    export SKETCHDEFORM_MESHLAB_GUI=$(bash tests/meshlab_gui/build_gui.sh)
    python docs/figure_meshlab_tool.py
"""
from __future__ import annotations

import json
import os
import re
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
from bench_meshlab_tool import leg_strokes  # noqa: E402

from sketchdeform import meshlab  # noqa: E402
from sketchdeform.camera import Camera  # noqa: E402
from sketchdeform.harness import meshlab_gui  # noqa: E402
from sketchdeform.harness.xdrive import Display  # noqa: E402
from sketchdeform.meshio import load_mesh, sample_mesh_dir  # noqa: E402


def dense(P, step=3.0):
    P = np.asarray(P, float)
    t = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    s = np.linspace(0.0, t[-1], max(2, int(t[-1] / step) + 1))
    return np.column_stack([np.interp(s, t, P[:, 0]), np.interp(s, t, P[:, 1])])


def main():
    from PIL import Image
    exe = Path(os.environ["SKETCHDEFORM_MESHLAB_GUI"])
    command = shutil.which("sketchdeform", path=str(Path(sys.executable).parent))
    out = ROOT / "docs" / "images" / "meshlab_tool.gif"
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        os.environ["SKETCHDEFORM_PLUGIN_DIR"] = str(tmp / "plugin")
        so = meshlab.build("float", common_lib=exe.parent / "libmeshlab-common.so",
                           log=lambda *_: None)
        cow = tmp / "cow.obj"
        shutil.copy(sample_mesh_dir() / "cow.obj", cow)
        d = Display()
        g = meshlab_gui.MeshLabGUI(exe, d, tmp, so, cow, command)
        frames: list = []
        try:
            time.sleep(1.0)
            g.key("ctrl+alt+k")
            log = g.wait_for_log("bend: draw the reference")
            view = json.loads(re.findall(r"camera of the view: (\{.*\})", log)[-1])
            cam = Camera(view["width"], view["height"], view["intrinsic"], view["extrinsic"])
            ox, oy = g.view_origin(cam.width, cam.height)
            V, F = load_mesh(str(cow))
            ref, tgt = leg_strokes(cam, V, F)
            box = (ox + 40, oy + 80, ox + cam.width - 20, oy + int(0.8 * cam.height))

            def shot():
                g.screenshot(tmp / "s.png")
                with Image.open(tmp / "s.png") as im:
                    frames.append(im.convert("RGB").crop(box))
            stop = threading.Event()

            def film():
                while not stop.is_set():
                    shot()
            for _ in range(3):
                shot()
            t = threading.Thread(target=film)
            t.start()
            g.drag((ox, oy), dense(ref), pause=0.03)
            g.wait_for_log("region of")
            time.sleep(1.5)
            g.drag((ox, oy), dense(tgt, 2.0), pause=0.06)
            g.wait_for_log("bend applied")
            time.sleep(1.5)
            stop.set()
            t.join()
            for _ in range(4):
                shot()
        finally:
            g.quit()
            d.close()
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=120, loop=0,
                   optimize=True)
    print(f"{out}: {len(frames)} frames")


if __name__ == "__main__":
    main()
