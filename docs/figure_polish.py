"""Joints the patches leave folded, before and after the polish (``relaxation.polished``).

    python docs/figure_polish.py [--out docs/images] [NAME ...]

Writes ``joints_polished.png``: one row per edit, close up as in ``figure_joints.py``: the
input | the bend as eq. 6 and the smoothing give it | the bend relaxed by the patches alone
(``tolerances.RELAX_POLISH = 0``) | relaxed and polished (the default). Faces folded onto a
neighbour are red, faces through faces orange. Edits whose mesh is not here
(``../shared/meshes``) are left out.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from figure_corpus import corpus_figure  # noqa: E402
from figure_joints import close_up, colours  # noqa: E402

from harness.corpus import mesh_of  # noqa: E402
from sketchdeform import relaxation, tolerances  # noqa: E402
from sketchdeform.bend import bend_solve  # noqa: E402
from sketchdeform.render import render  # noqa: E402
from sketchdeform.sketch import sketch_bend_precomputation  # noqa: E402
from sketchdeform.views import side_by_side  # noqa: E402

DEFAULT = ("armadillo_arm_lower", "ogre_arm_lower", "beast_arm_raise")


def _row(e):
    V, F = mesh_of(e)
    F = np.asarray(F)
    cam = e.view.camera()
    pre = sketch_bend_precomputation(V, F, cam, np.asarray(e.reference, float))
    T = pre.target_curve(np.asarray(e.target, float))
    raw = bend_solve(pre.data, T)
    rel = relaxation.relaxation_precomputation(*pre.relaxation_inputs())
    polish, tolerances.RELAX_POLISH = tolerances.RELAX_POLISH, 0
    try:
        patches = relaxation.relaxed(rel, raw)
    finally:
        tolerances.RELAX_POLISH = polish
    U = relaxation.relaxed(rel, raw, pre.turns(T))
    moved = np.flatnonzero((U != raw).any(axis=1))
    near = close_up(cam, U[moved].mean(axis=0) if len(moved) else U.mean(axis=0), 3.0)
    print(f"{e.name}: {len(moved)} vertices moved")
    return side_by_side(*(render(X, F, near, face_colors=colours(V, F, X))
                          for X in (V, raw, patches, U)))


def main(argv=None):
    corpus_figure(argv, __doc__, DEFAULT, "joints_polished.png", _row)


if __name__ == "__main__":
    main()
