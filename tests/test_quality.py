"""The quality numbers the harness reports: faces through faces, folds, volume."""
import numpy as np

from helpers import rotation_about
from sketchdeform.builtin_meshes import cylinder
from sketchdeform.quality import (
    folded_faces,
    folds_added,
    quality,
    self_intersecting_faces,
    volume,
)


def test_two_overlapping_tubes_intersect_and_a_rotated_one_does_not():
    V, F = cylinder(0.1, 1.0, 16, 9)
    assert not self_intersecting_faces(V, F).any()
    R = rotation_about([0.3, 0.5, 0.8], 0.83)
    assert not self_intersecting_faces(V @ R.T, F).any()       # flat caps: no false positives
    W = np.vstack([V, V + [0.05, 0, 0]])
    G = np.vstack([F, F + len(V)])
    hit = self_intersecting_faces(W, G)
    assert hit[:len(F)].any() and hit[len(F):].any()
    far = np.vstack([V, V + [1.0, 0, 0]])
    assert not self_intersecting_faces(far, G).any()


def test_a_fold_and_the_volume():
    V, F = cylinder(0.1, 1.0, 16, 9)
    assert not folded_faces(V, F).any()
    U = V.copy()
    top = np.argmax(V[:, 1] - 10 * np.abs(V[:, 0]) - 10 * np.abs(V[:, 2]))    # the cap centre
    U[top] -= [0, 0.5, 0]                                      # pushed through the tube
    assert folded_faces(U, F).sum() >= 16
    assert np.isclose(volume(V, F), np.pi * 0.1 ** 2, rtol=0.03)
    q = quality(V, F, U, F)
    assert q.new_folded >= 16 and q.volume_change < 0
    assert set(q.to_dict()) == {"intersecting faces", "folded faces", "volume"}


def test_folds_added_count_new_folds_not_a_rigidly_moved_crease():
    """A crease already sharper than the threshold, moved rigidly, adds no fold; the cap
    pushed through adds its faces."""
    V = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, 0.05, 0.001]], float)
    F = np.array([[0, 1, 2], [1, 0, 3]])                      # the second folded back flat
    assert folded_faces(V, F).all()
    R = rotation_about([0.3, 0.5, 0.8], 0.83)
    assert not folds_added(V, V @ R.T + 1e3, F).any()
    W, G = cylinder(0.1, 1.0, 16, 9)
    U = W.copy()
    top = np.argmax(W[:, 1] - 10 * np.abs(W[:, 0]) - 10 * np.abs(W[:, 2]))
    U[top] -= [0, 0.5, 0]
    assert folds_added(W, U, G).sum() == folded_faces(U, G).sum() >= 16


def test_overlapping_boxes_finds_every_overlapping_pair_once():
    """The sweep's pairs are exactly the pairs of overlapping boxes (every pair tested), each
    once: random boxes of mixed sizes, flat ones, boxes sharing an end, one set empty."""
    from sketchdeform.quality import overlapping_boxes
    rng = np.random.default_rng(7)
    for trial in range(60):
        na, nb = (int(k) for k in rng.integers(0, 80, 2))
        lo_a, lo_b = rng.random((na, 3)), rng.random((nb, 3))
        hi_a = lo_a + rng.random((na, 3)) * rng.choice([0.0, 0.02, 0.3, 1.0])
        hi_b = lo_b + rng.random((nb, 3)) * 0.2
        if na and nb and trial % 3 == 0:
            lo_b[0], hi_b[0] = lo_a[0], hi_a[0]                 # the same box
            lo_b[-1, 1] = hi_a[-1, 1]                            # touching on one axis
        i, j = overlapping_boxes(lo_a, hi_a, lo_b, hi_b)
        every = np.all((lo_a[:, None] <= hi_b[None]) & (lo_b[None] <= hi_a[:, None]), axis=2)
        got = list(zip(i.tolist(), j.tolist(), strict=True))
        assert len(got) == len(set(got))
        assert set(got) == set(zip(*(k.tolist() for k in np.nonzero(every)), strict=True))
