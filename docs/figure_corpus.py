"""Artist edits of the corpus (``harness.corpus``), before (with the strokes) and after.

    python docs/figure_corpus.py [--out docs/images] [NAME ...]

Writes ``corpus_edits.png``: one row per edit, the mesh with the reference (blue) and target
(red) strokes | the result. Edits whose mesh is not here (``../shared/meshes``) are left out.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from harness.corpus import EDITS, available, evaluate, mesh_of  # noqa: E402
from sketchdeform.operations import Bend  # noqa: E402
from sketchdeform.render import render  # noqa: E402
from sketchdeform.views import draw_strokes, save_png, side_by_side  # noqa: E402

DEFAULT = ("ogre_head_tilt", "ogre_arm_raise", "armadillo_arm_lower", "horse_neck_raise",
           "beast_arm_curl")


def corpus_figure(argv, doc, default, filename, row):
    """The figures' one main: the edits named on the command line (else ``default``), each
    whose mesh is here made into a row of pictures by ``row(edit)``, stacked at half size
    into ``--out``/``filename``."""
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("names", nargs="*", default=list(default))
    p.add_argument("--out", default=str(ROOT / "docs" / "images"))
    a = p.parse_args(argv)
    rows = []
    for name in a.names:
        e = next(x for x in EDITS if x.name == name)
        if not available(e):
            print(f"{name}: {e.path()} not here, left out")
            continue
        rows.append(np.asarray(row(e))[::2, ::2])             # half size
    if not rows:
        sys.exit("no edit's mesh is here")
    out = Path(a.out) / filename
    save_png(np.vstack(rows), out)
    print(out)


def _row(e):
    V, F = mesh_of(e)
    cam = e.view.camera()
    U, _, _, _ = evaluate(e, measure=False)
    op = Bend(cam, np.asarray(e.reference, float), np.asarray(e.target, float))
    return side_by_side(draw_strokes(render(V, F, cam), op), render(U, F, cam))


def main(argv=None):
    corpus_figure(argv, __doc__, DEFAULT, "corpus_edits.png", _row)


if __name__ == "__main__":
    main()
