import numpy as np
import pytest

from sketchdeform.errors import StrokeError
from sketchdeform.stroke import filtered_stroke


def test_end_points_kept_and_segments_merged():
    rng = np.random.default_rng(0)
    P = np.cumsum(rng.uniform(0.5, 2.0, size=(200, 2)), axis=0)
    Q = filtered_stroke(P)
    assert np.allclose(Q[0], P[0]) and np.allclose(Q[-1], P[-1])
    seg = np.linalg.norm(np.diff(Q, axis=0), axis=1)
    assert np.all(seg[:-1] >= 5.0)          # only the folded tail may be shorter... it is not:
    assert seg[-1] > 0


def test_averaging_smooths_jitter():
    x = np.arange(0, 300, 2.0)
    y = 100 + 3.0 * (-1.0) ** np.arange(len(x))       # +-3 px zig-zag tremor
    Q = filtered_stroke(np.column_stack([x, y]), merge_px=0.0)
    assert np.abs(Q[1:-1, 1] - 100).max() < 1.01        # averaging of 3 samples: +-1 px


def test_repeated_samples_dropped():
    P = [[0, 0], [0, 0], [0, 0], [10, 0], [10, 0], [20, 0]]
    Q = filtered_stroke(P)
    assert len(Q) >= 2 and np.allclose(Q[-1], [20, 0])


@pytest.mark.parametrize("P", [[[5, 5]], [[5, 5], [5, 5], [5, 5]], []])
def test_too_few_distinct_points(P):
    with pytest.raises(StrokeError, match="at least two distinct points"):
        filtered_stroke(np.array(P, float).reshape(-1, 2))


def test_non_finite():
    with pytest.raises(StrokeError, match="NaN or infinite"):
        filtered_stroke([[0, 0], [np.nan, 3]])


def test_input_not_modified():
    P = np.array([[0.0, 0.0], [3.0, 4.0], [9.0, 4.0], [20.0, 8.0]])
    P0 = P.copy()
    filtered_stroke(P)
    assert np.array_equal(P, P0)


def test_merge_walk_is_the_point_by_point_walk():
    """The vectorized merge walk keeps exactly the points a walk sample by sample keeps
    (dense and sparse strokes, runs longer than its look-ahead, merge_px 0)."""
    from sketchdeform.stroke import _merge_walk

    def walk(A, merge_px):
        kept, last = [0], A[0]
        for j in range(1, len(A)):
            if np.hypot(*(A[j] - last)) >= merge_px:
                kept.append(j)
                last = A[j]
        return kept
    rng = np.random.default_rng(0)
    for _ in range(400):
        k = int(rng.integers(1, 200))
        A = np.cumsum(rng.normal(size=(k, 2)) * rng.choice([0.02, 0.5, 2.0, 6.0]), axis=0)
        m = float(rng.choice([0.0, 1.0, 5.0, 20.0]))
        assert _merge_walk(A, m) == walk(A, m)


# One rule for "a usable stroke": the session's records (every face's validator) and the
# stroke filter below them refuse the same strokes with the same words.
@pytest.mark.parametrize("P, words", [
    ([[5, 5], [5 + 1e-10, 5]], "at least two distinct points"),
    ([[0, 0], [10, 0], [10, 10], [0, 0]], "ends where it starts"),
    ([[0, 0], [10, 0], [1e-10, 0]], "ends where it starts"),
])
def test_the_records_and_the_filter_refuse_the_same_strokes(P, words):
    from sketchdeform.camera import Camera
    from sketchdeform.errors import SessionError
    from sketchdeform.operations import operation_from_dict
    with pytest.raises(StrokeError, match=f"^reference: .*{words}") as filtered:
        filtered_stroke(np.array(P, float), name="reference")
    cam = Camera.look_at(800, 600, (0, 0, 3), (0, 0, 0), (0, 1, 0), 40)
    with pytest.raises(SessionError, match=f"^operations\\[0\\]\\.reference: .*{words}") as rec:
        operation_from_dict({"type": "scale", "reference": P}, "operations[0]", cam)
    assert str(rec.value) == f"operations[0].{filtered.value}"


def test_an_open_stroke_whose_ends_are_near_is_kept():
    Q = filtered_stroke([[0, 0], [10, 0], [10, 10], [0, 1e-3]], merge_px=0.0)
    assert len(Q) >= 2 and np.allclose(Q[-1], [0, 1e-3], rtol=0, atol=1e-12)
