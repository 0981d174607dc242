import numpy as np
import pytest

from helpers import STROKES
from sketchdeform import raycast
from sketchdeform.builtin_meshes import cylinder
from sketchdeform.camera import Camera
from sketchdeform.raycast import all_hits, candidate_faces, first_hit_point


def test_culling_keeps_every_face_a_ray_can_hit():
    V, F = cylinder(0.1, 1.0, 24, 33)
    cam = Camera.look_at(300, 300, [0.4, 0.5, 2.0], [0, 0.5, 0], [0, 1, 0], 40.0)
    rng = np.random.default_rng(3)
    P = rng.uniform([100, 60], [200, 240], size=(40, 2))
    f = set(candidate_faces(V, F, cam, P).tolist())
    X, _ = cam.project(V)
    lo, hi = X[F].min(axis=1) - 1, X[F].max(axis=1) + 1
    for q in P:
        need = np.flatnonzero(np.all((lo <= q) & (q <= hi), axis=1))
        assert set(need.tolist()) <= f
    assert len(f) < len(F)


def test_hits_are_float64_exact_on_a_cylinder():
    V, F = cylinder(0.1, 1.0, 64, 9)
    cam = Camera.look_at(300, 300, [0.0, 0.5, 3.0], [0, 0.5, 0], [0, 1, 0], 30.0)
    i, X = first_hit_point(V, F, cam, np.array([[150.0, 150.0], [150.0, 160.0]]))
    assert i == 0 and abs(X[2] - 0.1) < 1e-3              # the front of the tube, z ~ r
    (t, face, front), = all_hits(V, F, cam, np.array([[150.0, 150.0]]))
    assert list(front) == [True, False]         # enters, leaves; shared-edge repeats merged
    O, D = cam.rays(np.array([[150.0, 150.0]]))
    mid = O[0] + D[0] * t.mean()
    assert np.abs(mid[[0, 2]]).max() < 1e-12              # midpoint on the axis, float64 exact


def test_matches_brute_force_and_works_far_from_the_origin():
    """The culled float64 cast finds what testing every face finds, and a mesh translated by
    1e6 (float32 would lose the stroke) is hit at the translated points."""
    from sketchdeform.raycast import first_hits, intersections
    V, F = cylinder(0.1, 1.0, 24, 33)
    cam = Camera.look_at(300, 300, [0.4, 0.5, 2.0], [0, 0.5, 0], [0, 1, 0], 40.0)
    P = np.random.default_rng(5).uniform([120, 60], [180, 240], size=(30, 2))
    t, face = first_hits(V, F, cam, P)
    O, D = cam.rays(P)
    ray, f_all, t_all = intersections(V, F, np.arange(len(F)), O, D)
    for r in range(len(P)):
        mine = t_all[ray == r]
        assert (face[r] < 0) == (len(mine) == 0)
        if len(mine):
            assert t[r] == mine.min()
    shift = np.array([1e6, -1e6, 1e6])
    cam2 = Camera(cam.width, cam.height, cam.K, cam.E @ np.block(
        [[np.eye(3), -shift[:, None]], [np.zeros((1, 3)), np.ones((1, 1))]]))
    i, X = first_hit_point(V + shift, F, cam2, P[:5])
    i0, X0 = first_hit_point(V, F, cam, P[:5])
    assert i == i0 and np.abs(X - shift - X0).max() < 1e-6


@pytest.mark.parametrize("spec,session", [("builtin:cow", "cow_leg"),
                                          ("builtin:figure", "figure_repose"),
                                          ("builtin:hand", "hand_wrist")])
def test_each_ray_testing_only_the_faces_near_it_finds_the_same_hits(spec, session):
    """Several rays in one cast test each only the candidates whose box holds its own point
    (``ray_face_pairs``): the same hits, in the same order, with the same distances bitwise
    as testing every ray against every candidate."""
    from sketchdeform.meshio import load_mesh
    from sketchdeform.session import read_session
    from sketchdeform.stroke import filtered_stroke
    V, F = load_mesh(spec)
    op = [o for o in read_session(STROKES / f"{session}.strokes.json").operations
          if hasattr(o, "reference")][0]
    Q = filtered_stroke(op.reference)
    f = raycast.candidate_faces(V, F, op.camera, Q)
    O, D = op.camera.rays(Q)
    every = raycast.intersections(V, F, f, O, D)
    near = raycast.pair_intersections(V, F, f, O, D, *raycast.ray_face_pairs(V, F, op.camera,
                                                                              f, Q))
    assert len(every[0]) > 10
    for a, b in zip(every, near, strict=True):
        assert np.array_equal(a, b)
