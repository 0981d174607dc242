"""Artist edits on real characters (``harness.corpus``): the part drawn over moves, the other
limbs, the torso and the head stay bitwise, every output is finite and keeps the input's
vertices. The meshes of ``../shared/meshes`` are only beside a developer's checkout (those
edits skip elsewhere); the pymeshlab samples are everywhere. The quality numbers beside
Open3D's ARAP are ``bench/bench_corpus.py``'s (docs/QUALITY.md)."""
import numpy as np
import pytest

from harness.corpus import EDITS, available, evaluate, mesh_of
from sketchdeform.camera import Camera
from sketchdeform.cuts import plane_loops
from sketchdeform.region_of_interest import limb_loop


@pytest.mark.parametrize("edit", [pytest.param(e, marks=pytest.mark.xfail(
    strict=True, reason=e.known)) if e.known else e for e in EDITS], ids=[e.name for e in EDITS])
def test_an_edit_moves_the_part_drawn_over_and_nothing_else(edit):
    if not available(edit):
        pytest.skip(f"{edit.path()} not present (../shared is only beside a developer's "
                    f"checkout)")
    V, F = mesh_of(edit)
    U, _, _, d = evaluate(edit, measure=False)
    assert U.shape == V.shape and np.isfinite(U).all()
    assert (d["stay"] >= 0).all() and (d["move"] >= 0).all(), "a check point misses the mesh"
    assert all(d["stayed"]), f"{edit.what}: a point off the part moved: {d['stay']}"
    assert all(d["moved"]), f"{edit.what}: the part did not move: {d['move']}"


def test_the_corpus_has_25_edits_on_characters():
    assert len(EDITS) >= 25
    assert len({e.name for e in EDITS}) == len(EDITS)
    assert {1, 2, 3, 4} <= {c for e in EDITS for c in e.classes}


def ring(r, x0, z0, n=24, y=(-1.0, 1.0), rings=9):
    """An open tube of radius r along y, centred at (x0, z0)."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ys = np.linspace(*y, rings)
    V = np.array([[x0 + r * np.cos(t), yy, z0 + r * np.sin(t)] for yy in ys for t in a])
    F = []
    for i in range(rings - 1):
        for j in range(n):
            a0, a1 = i * n + j, i * n + (j + 1) % n
            F += [[a0, a1, a1 + n], [a0, a1 + n, a0 + n]]
    return V, np.asarray(F)


def two(big, small):
    (V1, F1), (V2, F2) = big, small
    return np.vstack([V1, V2]), np.vstack([F1, F2 + len(V1)])


def test_the_loop_seen_first_is_the_limb_not_a_nostril_beside_the_curve():
    """A head (r = 1) with a nostril (r = 0.1) just inside its front: the curve runs down the
    front of the head, nearer the nostril's loop than the head's. Seen from the front the
    head's outline comes first and holds the nostril: it is the cut."""
    V, F = two(ring(1.0, 0, 0), ring(0.1, 0, 0.85))
    p, n = np.array([0.05, 0, 0.96]), np.array([0, 1.0, 0])
    cam = Camera.look_at(800, 600, [0.05, 0, 5.0], p, [0, 1, 0], 30)
    loops = plane_loops(V, F, p, n)
    assert loops.count == 2
    near = loops.nearest(p)
    assert loops.loop_size(near) < 0.2                       # the nostril is nearest
    chosen = limb_loop(loops, p, n, cam)
    assert loops.loop_size(chosen) > 0.9                     # the head is cut
    assert limb_loop(loops, p, n) == near                    # without the eye: as before


def test_a_stroke_beside_a_limb_keeps_the_limb_not_the_body_behind():
    """An arm (r = 0.1) in front of a torso (r = 1): the curve runs a little beside the arm,
    where the line of sight misses it and meets the torso behind. The arm is still cut."""
    V, F = two(ring(1.0, 0, 0), ring(0.1, 0, 1.5))
    p, n = np.array([0.13, 0, 1.6]), np.array([0, 1.0, 0])
    cam = Camera.look_at(800, 600, [0.13, 0, 6.0], p, [0, 1, 0], 30)
    loops = plane_loops(V, F, p, n)
    assert loops.loop_size(loops.seen_first(cam.eye, p, n)) > 0.9    # the sight line: torso
    assert loops.loop_size(limb_loop(loops, p, n, cam)) < 0.2         # the cut: the arm

