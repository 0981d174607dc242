"""Paper Fig. 12 on the Cyberware horse: reposed by sketches (the neck lowered, a front leg
lifted, a hind leg swung back), every step drawn in one side view.

    python docs/figure_horse.py [--horse ../shared/meshes/horse.ply] [--out docs/images]

The horse is not shipped (it comes from the Georgia Tech Large Geometric Models Archive, via
alecjacobson/common-3d-test-models; this repository's ``../shared/meshes`` has it): the
script makes ``horse_fig12.png`` (the strokes of every step on the input | the result) and
says where the mesh was read from; without the mesh it says so and stops.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from sketchdeform.camera import framing_camera
from sketchdeform.meshio import load_mesh
from sketchdeform.operations import Bend
from sketchdeform.quality import quality
from sketchdeform.render import render
from sketchdeform.sketch import replay
from sketchdeform.views import draw_strokes, save_png, side_by_side

ROOT = Path(__file__).resolve().parents[1]


def line(a, b, n=40):
    return np.linspace(np.asarray(a, float), np.asarray(b, float), n)


def rotated(P, degrees):
    """Screen points rotated about their first point (positive: clockwise on screen)."""
    a = np.radians(degrees)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return P[0] + (P - P[0]) @ R.T


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--horse", default=str(ROOT.parent / "shared" / "meshes" / "horse.ply"))
    p.add_argument("--out", default=str(ROOT / "docs" / "images"))
    a = p.parse_args(argv)
    if not Path(a.horse).is_file():
        sys.exit(f"no horse at {a.horse}: give --horse PATH (the Cyberware horse)")
    V, F = load_mesh(a.horse)
    cam = framing_camera(V, 800, 600, direction=(1.0, 0.35, 0.1), up=(0, 0, 1))

    def axis_stroke(mask, extend=0.15):
        """A stroke along a part (the vertices ``mask``): their projections' principal line,
        from the end nearer the body's centre, run a little past the far end."""
        P = cam.project(V[mask])[0]
        c = P.mean(axis=0)
        d = np.linalg.svd(P - c, full_matrices=False)[2][0]
        t = (P - c) @ d
        a, b = c + d * t.min(), c + d * t.max()
        body = cam.project(V.mean(axis=0)[None])[0][0]
        if np.linalg.norm(b - body) < np.linalg.norm(a - body):
            a, b = b, a
        return line(a, b + (b - a) * extend)

    x, y, z = V.T
    neck = axis_stroke((y > 0.045) & (z > 0.0) & (z < 0.06))
    leg = axis_stroke((x > 0) & (y > 0.02) & (z < -0.035))       # the near front leg
    hind = axis_stroke((x > 0) & (y < -0.03) & (z < -0.035))     # the near hind leg
    ops = [Bend(cam, reference=neck, target=rotated(neck, 40)),
           Bend(cam, reference=leg, target=rotated(leg, -50)),
           Bend(cam, reference=hind, target=rotated(hind, 30))]
    U, FU = replay(V, F, ops)
    img = render(V, F, cam)
    for op in ops:
        img = draw_strokes(img, op)
    out = Path(a.out) / "horse_fig12.png"
    save_png(side_by_side(img, render(U, FU, cam))[60:540], out)
    print(f"read {a.horse} ({len(V)} vertices); {quality(V, F, U, FU).to_dict()}; wrote {out}")


if __name__ == "__main__":
    main()
