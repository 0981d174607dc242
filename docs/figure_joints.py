"""Joints before and after the relaxation (``relaxation``): corpus edits seen close up.

    python docs/figure_joints.py [--out docs/images] [NAME ...]

Writes ``joints_relaxed.png``: one row per edit, the joint of the input | the bend as eq. 6
and the smoothing give it | the bend with its joint relaxed. Faces folded onto a neighbour
(a crease sharper than 60 degrees the input did not have) are red, faces through faces
orange. Edits whose mesh is not here (``../shared/meshes``) are left out.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from figure_corpus import corpus_figure  # noqa: E402

from harness.corpus import mesh_of  # noqa: E402
from sketchdeform.camera import Camera  # noqa: E402
from sketchdeform.quality import folds_added, self_intersecting_faces  # noqa: E402
from sketchdeform.render import render  # noqa: E402
from sketchdeform.sketch import sketch_bend_precomputation  # noqa: E402
from sketchdeform.views import side_by_side  # noqa: E402

DEFAULT = ("bunny_ear_droop", "cow_neck_lower", "horse_neck_raise", "beast_forearm_up",
           "ogre_arm_raise")


def colours(V, F, U):
    """Grey, red where a fold was added, orange where a face now passes through another."""
    c = np.full((len(F), 3), 0.72)
    cross = self_intersecting_faces(U, F) & ~self_intersecting_faces(V, F)
    c[cross] = (1.0, 0.55, 0.1)
    c[folds_added(V, U, F)] = (0.9, 0.1, 0.1)
    return c


def close_up(cam: Camera, point, zoom=5.0) -> Camera:
    """``cam`` moved towards ``point`` (the joint), ``zoom`` times closer, looking at it."""
    eye = point + (cam.eye - point) / zoom
    return Camera.look_at(cam.width, cam.height, eye, point, -cam.down, 40.0)


def _row(e):
    V, F = mesh_of(e)
    F = np.asarray(F)
    cam = e.view.camera()
    pre = sketch_bend_precomputation(V, F, cam, np.asarray(e.reference, float))
    target = np.asarray(e.target, float)
    raw, U = pre.drag(target), pre.solve(target)            # no basis: drag is unrelaxed
    moved = np.flatnonzero((U != raw).any(axis=1))
    # the joint: the vertices relaxed, else the region's first twentieth along the curve
    where = moved if len(moved) else \
        pre.region.region[np.argsort(pre.s, kind="stable")[:max(1, len(pre.s) // 20)]]
    near = close_up(cam, U[where].mean(axis=0))
    print(f"{e.name}: {len(moved)} vertices relaxed")
    return side_by_side(*(render(X, F, near, face_colors=colours(V, F, X)) for X in (V, raw, U)))


def main(argv=None):
    corpus_figure(argv, __doc__, DEFAULT, "joints_relaxed.png", _row)


if __name__ == "__main__":
    main()
