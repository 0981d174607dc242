"""An artist's character: the ogre's head tilted, its eyes, teeth and gums (components of their
own) turning with it.

    python docs/figure_ogre.py [--ogre ../shared/meshes/ogre.obj] [--out docs/images]

The ogre is not shipped (Kiaran Ritchie's, via alecjacobson/common-3d-test-models; this
repository's ``../shared/meshes`` has it). The script makes ``ogre_head_tilt.png``: the region
(static grey, the moving part blue, rigid parts gold) with the strokes | the tilt with every
other component left where it was (``ATTACH_REACH = 0``, what the tool did before) | the tilt
as it is now. The faces are shown close up; without the mesh it says so and stops.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from sketchdeform import api
from sketchdeform import tolerances as tol
from sketchdeform.camera import Camera
from sketchdeform.meshio import load_mesh
from sketchdeform.operations import Bend
from sketchdeform.render import render
from sketchdeform.views import draw_strokes, save_png, side_by_side

ROOT = Path(__file__).resolve().parents[1]
CAMERA = Camera.look_at(800, 600, [0, 25, 40], [0, 25, 0], [0, 1, 0], 30)
REFERENCE = np.linspace([400, 310], [400, 110], 24)
TARGET = np.array([[400, 310], [430, 210], [490, 140]], float)
CROP = (slice(80, 330), slice(270, 530))          # rows, columns: the head


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ogre", default=str(ROOT.parent / "shared" / "meshes" / "ogre.obj"))
    p.add_argument("--out", default=str(ROOT / "docs" / "images"))
    a = p.parse_args(argv)
    if not Path(a.ogre).is_file():
        sys.exit(f"no ogre at {a.ogre}: give --ogre PATH")
    V, F = load_mesh(a.ogre)
    region = api.region(V, F, CAMERA, REFERENCE)
    colours = np.full((len(V), 3), 0.78)
    colours[region.labels == 1] = (0.25, 0.45, 0.95)
    colours[region.labels == 2] = (0.95, 0.72, 0.15)
    op = Bend(CAMERA, REFERENCE, TARGET)
    shown = draw_strokes(render(V, F, CAMERA, vertex_colors=colours), op)
    saved = tol.ATTACH_REACH
    try:
        tol.ATTACH_REACH = 0.0
        before = api.bend(V, F, CAMERA, REFERENCE, TARGET)
    finally:
        tol.ATTACH_REACH = saved
    now = api.bend(V, F, CAMERA, REFERENCE, TARGET)
    images = [np.asarray(im)[CROP] for im in (shown, render(before, F, CAMERA),
                                               render(now, F, CAMERA))]
    out = Path(a.out) / "ogre_head_tilt.png"
    save_png(side_by_side(*images), out)
    print(f"{out} (from {a.ogre})")


if __name__ == "__main__":
    main()
