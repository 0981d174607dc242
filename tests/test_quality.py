"""The quality numbers the harness reports: faces through faces, folds, volume."""
import numpy as np

from helpers import rotation_about
from sketchdeform.builtin_meshes import cylinder
from sketchdeform.quality import folded_faces, quality, self_intersecting_faces, volume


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
