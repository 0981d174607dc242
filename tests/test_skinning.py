import numpy as np

from sketchdeform.polyline import arc_length_parameters, point_at
from sketchdeform.skinning import closest_point_parameters


def brute(X, C, n=20001):
    s = np.linspace(0, 1, n)
    P = point_at(C, s)
    d = np.linalg.norm(X[:, None, :] - P[None], axis=2)
    return s[np.argmin(d, axis=1)], d.min(axis=1)


def test_matches_dense_sampling():
    rng = np.random.default_rng(1)
    C = np.cumsum(rng.normal(size=(12, 3)), axis=0)
    X = rng.normal(size=(300, 3)) * 3 + C.mean(axis=0)
    s = closest_point_parameters(X, C, chunk=37)          # several chunks
    sb, db = brute(X, C)
    d = np.linalg.norm(X - point_at(C, s), axis=1)
    assert np.all(d <= db + 1e-9)                         # at least as close as dense samples
    assert np.all((s >= 0) & (s <= 1))


def test_closest_point_not_just_nodes():
    C = np.array([[0.0, 0, 0], [10.0, 0, 0]])
    s = closest_point_parameters(np.array([[2.5, 1.0, 0.0], [7.5, -3.0, 1.0]]), C)
    assert np.allclose(s, [0.25, 0.75])


def test_s_is_monotone_along_the_curve():
    t = np.linspace(0, 1, 30)
    C = np.column_stack([np.cos(3 * t), np.sin(3 * t), t])
    q = np.linspace(0, 1, 500)
    X = point_at(C, q) + 1e-3 * np.array([0.0, 0.0, 1.0])
    s = closest_point_parameters(X, C)
    assert np.all(np.diff(s) >= -1e-12)
    assert np.allclose(s, q, atol=2e-3)


def test_arc_length_parameters():
    C = np.array([[0.0, 0], [3, 0], [3, 1]])
    assert np.allclose(arc_length_parameters(C), [0, 0.75, 1.0])
