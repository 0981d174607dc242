"""The joint relaxation (``relaxation``): where a bend folds faces at a joint, the patches round
the folds are relaxed where that mends them, and nothing else changes. The edits are the
corpus's on the pymeshlab samples (the bunny's ear, the cow's neck), which every machine has."""
import numpy as np
import pytest

from harness.corpus import EDITS, available, mesh_of
from sketchdeform import relaxation, tolerances
from sketchdeform.bend import bend_solve
from sketchdeform.quality import (
    _edge_pairs,
    faces_crossing,
    folds_added,
    self_intersecting_faces,
)
from sketchdeform.region_of_interest import REGION, RIGID, STATIC
from sketchdeform.sketch import sketch_bend_precomputation


def edit(name):
    e = next(e for e in EDITS if e.name == name)
    V, F = mesh_of(e)
    pre = sketch_bend_precomputation(V, F, e.view.camera(), np.asarray(e.reference, float))
    return V, np.asarray(F), pre, np.asarray(e.target, float)


def bad(V, F, U):
    """(faces through faces added, folds added)."""
    return (int((self_intersecting_faces(U, F) & ~self_intersecting_faces(V, F)).sum()),
            int(folds_added(V, U, F).sum()))


@pytest.mark.parametrize("name", ["bunny_ear_droop", "cow_neck_lower"])
def test_a_joint_that_folds_is_mended_and_nothing_else_moves(name):
    V, F, pre, target = edit(name)
    raw = pre.drag(target)                        # no basis: the bend before relaxation
    U = pre.solve(target)
    before, after = bad(V, F, raw), bad(V, F, U)
    assert before[1] > 0, "the case no longer folds: pick another joint"
    assert after == (0, 0), (before, after)
    labels = pre.region.labels
    assert np.array_equal(U[labels == STATIC], V[labels == STATIC])        # bitwise
    assert np.array_equal(U[labels == RIGID], raw[labels == RIGID])        # exact
    changed = np.flatnonzero((U != raw).any(axis=1))
    assert len(changed) and (labels[changed] == REGION).all()
    # The tip still lands where it did (the patches are at the joint).
    tip = pre.s > 0.95
    assert np.abs(U[pre.region.region[tip]] - raw[pre.region.region[tip]]).max() < 1e-9


def test_relaxation_is_off_without_smoothing_or_rings(monkeypatch):
    V, F, pre, target = edit("bunny_ear_droop")
    raw = sketch_bend_precomputation(V, F, pre.camera, _reference("bunny_ear_droop"),
                                     smooth=False)
    assert not raw.smoothed
    assert np.array_equal(raw.solve(target), bend_solve(raw.data, raw.target_curve(target)))
    monkeypatch.setattr(tolerances, "RELAX_RINGS", ())
    assert np.array_equal(pre.solve(target), bend_solve(pre.data, pre.target_curve(target)))


def _reference(name):
    return np.asarray(next(e for e in EDITS if e.name == name).reference, float)


def test_a_bend_that_folds_nothing_is_returned_as_it_is():
    V, F, pre, target = edit("cow_neck_lower")
    rel = relaxation.relaxation_precomputation(V, F, pre.region.labels == REGION)
    assert relaxation.relaxed(rel, V) is V                                  # identity
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    W = V @ R.T + 0.25                                                      # a rigid motion
    assert relaxation.relaxed(rel, W) is W


def test_the_morphs_last_frame_is_the_relaxed_bend():
    V, F, pre, target = edit("bunny_ear_droop")
    last = pre.morph(target, [0.0, 1.0])
    U = pre.solve(target)
    assert np.abs(last[1] - U).max() < 1e-12           # the morph's end is the bend to rounding
    assert bad(V, F, last[1]) == bad(V, F, U) == (0, 0)
    assert np.abs(last[0] - V).max() < 1e-12


def test_the_pairs_and_the_crossings_are_the_quality_numbers():
    V, F, pre, target = edit("cow_neck_lower")
    U = pre.drag(target)
    faces, fa, fb = relaxation.region_faces(F, len(V), np.ones(len(V), bool))
    assert np.array_equal(faces, np.arange(len(F)))
    ref = _edge_pairs(F, len(V))
    assert sorted(zip(np.minimum(fa, fb), np.maximum(fa, fb), strict=True)) == \
        sorted(zip(np.minimum(*ref), np.maximum(*ref), strict=True))
    rel = relaxation.relaxation_precomputation(V, F, np.ones(len(V), bool))
    got = np.zeros(len(F), bool)
    hit = relaxation.folds(rel, U)
    got[rel.faces[rel.fa[hit]]] = got[rel.faces[rel.fb[hit]]] = True
    assert np.array_equal(got, folds_added(V, U, F))
    assert np.array_equal(faces_crossing(U, F, faces, faces), self_intersecting_faces(U, F))


def test_the_relaxation_is_the_same_without_the_kernels(monkeypatch):
    """The relaxed bend of a joint that folds, by the compiled kernels and by numpy alone
    (``SKETCHDEFORM_KERNELS=numpy``): the same bits."""
    V, F, pre, target = edit("cow_neck_lower")
    raw = pre.drag(target)
    rel = relaxation.relaxation_precomputation(V, F, pre.region.labels == REGION)
    fast = relaxation.relaxed(rel, raw)
    monkeypatch.setenv("SKETCHDEFORM_KERNELS", "numpy")
    slow = relaxation.relaxed(rel, raw)
    assert fast is not raw and np.abs(fast - raw).max() > 1e-6
    assert np.array_equal(fast, slow)


@pytest.mark.parametrize("name", ["cow_neck_lower", "bunny_ear_droop"])
def test_the_relaxation_is_the_same_with_the_face_groups(name, monkeypatch):
    """With the mesh's face groups (the stroke's, and groups of 16 vertices: many chunks
    near each patch) the faces a patch can run into are found among the groups near it:
    the same faces at every patch tried, the same bits in the end."""
    from sketchdeform.spatial import face_groups, mesh_boxes
    from sketchdeform.topology import vertex_adjacency
    e = next(e for e in EDITS if e.name == name)
    V, F = mesh_of(e)
    F = np.asarray(F)
    pre = sketch_bend_precomputation(V, F, e.view.camera(), np.asarray(e.reference, float),
                                     adjacency=vertex_adjacency(F, len(V)))
    target = np.asarray(e.target, float)
    raw = pre.drag(target)
    movable = pre.region.labels == REGION
    assert not len(pre.region.attached) and pre.boxes is not None
    plain = relaxation.relaxed(relaxation.relaxation_precomputation(V, F, movable), raw)
    assert np.array_equal(pre.solve(target), plain) and np.abs(plain - raw).max() > 1e-6
    seen = []
    real = relaxation._near

    def near(rel, W, boxes, P):
        got = real(rel, W, boxes, P)
        want = real(rel, W, None, P)
        seen.append(boxes is not None and np.array_equal(got, want) and len(got) < len(F))
        return got
    monkeypatch.setattr(relaxation, "_near", near)
    for boxes in (pre.boxes, mesh_boxes(V, face_groups(V, F, chunk=16))):
        rel = relaxation.relaxation_precomputation(V, F, movable, boxes)
        assert np.array_equal(relaxation.relaxed(rel, raw), plain)
    assert len(seen) >= 2 and all(seen)


def _polish_only(monkeypatch):
    """The relaxation with its patches off: what is left of a fold goes to the polish."""
    monkeypatch.setattr(relaxation, "_mend", lambda rel, W, bad, boxes: boxes)


def test_the_polish_mends_a_joint_the_patches_leave_and_moves_only_the_skin(monkeypatch):
    V, F, pre, target = edit("cow_neck_lower")
    raw = pre.drag(target)
    labels = pre.region.labels
    region = pre.region.region
    tip = region[pre.s > 0.9]
    rel = relaxation.relaxation_precomputation(V, F, labels == REGION, held=tip)
    _polish_only(monkeypatch)
    U = relaxation.relaxed(rel, raw)
    assert bad(V, F, raw) == (3, 4) and bad(V, F, U) == (0, 0)
    assert np.array_equal(U[labels == STATIC], V[labels == STATIC])        # bitwise
    assert np.array_equal(U[labels == RIGID], raw[labels == RIGID])        # exact
    assert np.array_equal(U[tip], raw[tip])                                # held
    changed = np.flatnonzero((U != raw).any(axis=1))
    assert len(changed) > 100 and (labels[changed] == REGION).all()
    monkeypatch.setattr(tolerances, "RELAX_POLISH", 0)                     # off
    assert relaxation.relaxed(rel, raw) is not raw
    assert np.array_equal(relaxation.relaxed(rel, raw), raw)


def test_a_polish_that_adds_faces_through_faces_is_refused(monkeypatch):
    V, F, pre, target = edit("bunny_ear_droop")
    raw = pre.drag(target)
    rel = relaxation.relaxation_precomputation(*pre.relaxation_inputs())
    free, X = relaxation.polished(rel, raw, tolerances.RELAX_POLISH)
    W = raw.copy()
    W[free] = X
    assert bad(V, F, W)[0] > bad(V, F, raw)[0]       # it would push the ear into the head
    _polish_only(monkeypatch)
    assert np.array_equal(relaxation.relaxed(rel, raw), raw)


def test_the_polish_keeps_a_rest_pose_and_a_rigid_motion():
    """As rigid as possible: the input and a rigid motion of it are where it stops (to
    rounding), whatever it is given to hold."""
    V, F, pre, _ = edit("cow_neck_lower")
    rel = relaxation.relaxation_precomputation(*pre.relaxation_inputs())
    free, X = relaxation.polished(rel, V, 10)
    scale = np.ptp(V, axis=0).max()
    assert len(free) == (pre.region.labels == REGION).sum()
    assert np.abs(X - V[free]).max() < 1e-12 * scale
    c, s = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ \
        np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])
    W = V @ R.T + np.array([0.3, -2.0, 5.0]) * scale
    free, X = relaxation.polished(rel, W, 10)
    assert np.abs(X - W[free]).max() < 1e-9 * scale


def test_a_piece_of_skin_that_touches_nothing_held_stays_where_the_bend_put_it():
    """A separate component all of whose vertices may move (alone, its system would be
    singular): the polish leaves it where the bend put it and polishes the rest."""
    V, F, pre, target = edit("cow_neck_lower")
    n = len(V)
    V2 = np.vstack([V, V + [10.0 * np.ptp(V, axis=0).max(), 0.0, 0.0]])
    F2 = np.vstack([F, F + n])
    movable = np.concatenate([pre.region.labels == REGION, np.ones(n, bool)])
    raw = pre.drag(target)
    W = np.vstack([raw, V2[n:] + 0.01])
    rel = relaxation.relaxation_precomputation(V2, F2, movable)
    free, X = relaxation.polished(rel, W, 3)
    assert np.array_equal(free, np.flatnonzero(pre.region.labels == REGION))
    assert np.isfinite(X).all()
    rel = relaxation.relaxation_precomputation(V2, F2, np.ones(2 * n, bool))   # all float
    assert relaxation.polished(rel, W, 3) is None


def test_the_turns_are_the_bends_without_the_joints_ramp():
    from sketchdeform.bend import rotation_field
    V, F, pre, target = edit("cow_neck_lower")
    T = pre.target_curve(target)
    turns = pre.turns(T)
    labels = pre.region.labels
    every = np.arange(len(V))
    th = turns.at(every)
    assert (th[labels == STATIC] == 0).all()
    rigid = labels == RIGID
    assert rigid.any() and np.allclose(th[rigid], th[rigid][0])
    unramped = rotation_field(pre.data, T, ramp=False)
    assert np.array_equal(th[pre.region.region], unramped(pre.s))
    assert pre.data.joint > 0 and not np.allclose(rotation_field(pre.data, T)(pre.s),
                                                   th[pre.region.region])
    assert np.array_equal(pre.turns(T, 0.5).at(every), 0.5 * th)
    # the identity target turns nothing, and the polish from the input stays there
    rest = pre.turns(pre.C)
    assert np.abs(rest.at(every)).max() < 1e-12
    rel = relaxation.relaxation_precomputation(*pre.relaxation_inputs())
    free, X = relaxation.polished(rel, V, 10, rest)
    assert np.abs(X - V[free]).max() < 1e-12 * np.ptp(V, axis=0).max()


@pytest.mark.skipif(not available(next(e for e in EDITS if e.name == "armadillo_arm_lower")),
                    reason="../shared/meshes/armadillo.obj is not here")
def test_a_forearm_sheared_along_its_length_turns_back_whole(monkeypatch):
    """The armadillo's forearm lowered from above its head: the joint's ramp spans the whole
    forearm, so each section turns less than the curve it hangs on and the forearm flattens.
    The polish started from the bend's turns takes most of that out; started from the
    rotations that fit the sheared forearm, far less."""
    V, F, pre, target = edit("armadillo_arm_lower")
    T = pre.target_curve(target)
    raw = bend_solve(pre.data, T)
    U = pre.solve(target)
    assert bad(V, F, raw)[0] > 300
    got = bad(V, F, U)
    assert got[0] < 150 and got[1] < 30, got
    labels = pre.region.labels
    assert np.array_equal(U[labels == STATIC], V[labels == STATIC])
    assert np.array_equal(U[labels == RIGID], raw[labels == RIGID])
    rel = relaxation.relaxation_precomputation(*pre.relaxation_inputs())
    fit = relaxation.relaxed(rel, raw)                 # no turns: the fitted start only
    assert bad(V, F, fit)[0] > got[0] + 50


def test_a_region_too_large_to_polish_keeps_the_patches_alone(monkeypatch):
    V, F, pre, target = edit("cow_neck_lower")
    raw = pre.drag(target)
    movable = pre.region.labels == REGION
    monkeypatch.setattr(tolerances, "RELAX_POLISH_VERTICES", int(movable.sum()) - 1)
    rel = relaxation.relaxation_precomputation(V, F, movable)
    assert relaxation.polished(rel, raw, 3) is None
    _polish_only(monkeypatch)
    assert np.array_equal(relaxation.relaxed(rel, raw), raw)


def test_a_piece_on_the_skin_follows_the_polish_rigidly():
    """An eye tied to the skin: where the polish moves that skin rigidly (here from the
    input), the eye takes the same motion (to rounding); a piece tied to skin the polish
    does not move is left out."""
    V, F, pre, target = edit("cow_neck_lower")
    n = len(V)
    region = pre.region.region
    static = np.flatnonzero(pre.region.labels == STATIC)
    eye = V[region[:6]] + [0.0, 0.0, 0.01]          # two small pieces near the skin ...
    far = V[static[:6]] + [0.0, 0.0, 0.01]          # ... one on the static part
    V2 = np.vstack([V, eye, far])
    F2 = np.vstack([F, [[n, n + 1, n + 2], [n + 3, n + 4, n + 5]],
                    [[n + 6, n + 7, n + 8], [n + 9, n + 10, n + 11]]])
    attached = np.arange(n, n + 12)
    starts = np.array([0, 6, 12])
    bind = np.column_stack([attached, np.concatenate([region[:6], static[:6]])])
    movable = np.concatenate([pre.region.labels == REGION, np.zeros(12, bool)])
    rel = relaxation.relaxation_precomputation(V2, F2, movable,
                                               attached=(attached, starts, bind))
    W = V2
    free = np.flatnonzero(movable)
    c, s = np.cos(0.4), np.sin(0.4)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    X = W[free] @ R.T + [0.1, 0.2, -0.3]
    moved, Y = relaxation._followed(rel, W, free, X)
    assert np.array_equal(moved[:len(free)], free) and np.array_equal(Y[:len(free)], X)
    assert np.array_equal(moved[len(free):], attached[:6])          # the far piece stays
    assert np.abs(Y[len(free):] - (eye @ R.T + [0.1, 0.2, -0.3])).max() < 1e-12
