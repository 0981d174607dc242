import numpy as np
import pytest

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


@pytest.mark.parametrize("shape", ["line", "hairpin", "coil", "two_nodes", "far"])
def test_the_closest_point_is_the_exact_float64_one(shape):
    """Against every segment measured in float64: the parameter found is a closest point (a
    hairpin and a coil make points nearly as close to far parts of the curve, where the
    nearest-node window cannot prove itself and every segment is measured)."""
    from sketchdeform.polyline import point_at
    rng = np.random.default_rng(11)
    t = np.linspace(0, 1, 300)
    C = {"line": np.column_stack([t, 0 * t, 0 * t]),
         "hairpin": np.column_stack([np.sin(np.pi * t) * 0.3, np.cos(np.pi * t) * 0.02, 0 * t]),
         "coil": np.column_stack([np.cos(12 * t), np.sin(12 * t), 0.05 * t]),
         "two_nodes": np.array([[0, 0, 0], [1, 0.2, 0.0]]),
         "far": 1e6 + np.column_stack([t, np.sin(3 * t), 0 * t])}[shape]
    X = C.mean(axis=0) + rng.normal(size=(5000, 3)) * np.ptp(C, axis=0).max() * 0.4
    s = closest_point_parameters(X, C, chunk=512)
    # the exact distance to every segment
    A, D = C[:-1], np.diff(C, axis=0)
    best = np.full(len(X), np.inf)
    for k in range(len(D)):
        R = X - A[k]
        u = np.clip((R @ D[k]) / max(D[k] @ D[k], 1e-300), 0, 1)
        best = np.minimum(best, np.linalg.norm(R - u[:, None] * D[k], axis=1))
    got = np.linalg.norm(X - point_at(C, s), axis=1)
    assert np.all(got <= best + 1e-9 * (1 + np.abs(X).max()))
