"""What a user sees in each recorded session: the bent part ends where the target stroke ends."""
import numpy as np
import pytest

from helpers import STROKES
from sketchdeform.meshio import load_mesh
from sketchdeform.polyline import point_at
from sketchdeform.session import read_session
from sketchdeform.sketch import (
    bend_target,
    sketch_bend_precomputation,
    sketch_bend_solve,
    target_of,
)

SESSIONS = sorted(STROKES.glob("*.strokes.json"))


def test_at_least_three_sessions():
    assert len(SESSIONS) >= 3


@pytest.mark.parametrize("path", SESSIONS, ids=lambda p: p.name.split(".")[0])
def test_bent_part_ends_where_the_target_ends(path):
    s = read_session(path)
    V, F = load_mesh(s.mesh_path())
    for op in (o for o in s.operations if o.type == "bend"):
        pre = sketch_bend_precomputation(V, F, op.camera, op.reference)
        U = sketch_bend_solve(pre, op.target, turning_offset=op.turning_offset)
        T = target_of(pre, op.target)
        end_px = op.camera.project(T[-1:])[0][0]
        assert np.allclose(end_px, op.target[-1], atol=1.0)
        idx, sv = pre.region.region, pre.s
        tip = idx[sv >= sv.max() - 0.02]
        # Where the part ends on the curves: their ends, or short of them for a reference run
        # past the surface (paper Fig. 14); the turning offsets' curve where there are some.
        T = bend_target(pre, op.target, turning_offset=op.turning_offset)
        target_end = op.camera.project(point_at(T, [sv.max()]))[0][0]
        tip_px = op.camera.project(U[tip].mean(axis=0)[None])[0][0]
        # Within the limb's own radius on screen of the stroke's end.
        radius_px = np.ptp(op.camera.project(V[tip])[0], axis=0).max()
        assert np.linalg.norm(tip_px - target_end) <= 0.75 * radius_px + 3.0
        # And before the bend the same vertices sat at the reference's end.
        tip0 = op.camera.project(V[tip].mean(axis=0)[None])[0][0]
        Cend = op.camera.project(point_at(pre.C, [sv.max()]))[0][0]
        assert np.linalg.norm(tip0 - Cend) <= 0.75 * radius_px + 3.0
        # Static vertices never move.
        st = pre.region.static
        assert U[st].tobytes() == V[st].tobytes()
        V = U


#: Sessions that may add intersecting or folded faces, and why.
DRAWN_INTO_ITSELF = {
    "cylinder_tremor_raw": "smoothing is off: the raw 3 px tremor is what it shows (paper Fig. 9)",
}


def _length(P):
    from sketchdeform.stroke import filtered_stroke
    return float(np.linalg.norm(np.diff(filtered_stroke(P), axis=0), axis=1).sum())


@pytest.mark.parametrize("path", SESSIONS, ids=lambda p: p.name.split(".")[0])
def test_no_face_passes_through_another_and_the_volume_keeps(path):
    """Beyond the paper, on every recorded session: no face passes through another and none
    folds onto its neighbour unless the input had it (or the strokes ask for it); a bend
    keeps the volume within 2 % plus its change of length (a target as long as the
    reference: 2 %), a twist within 2 %."""
    from sketchdeform.quality import quality
    from sketchdeform.sketch import replay
    s = read_session(path)
    V, F = load_mesh(s.mesh_path())
    U, FU = replay(V, F, s.operations)
    q = quality(V, F, U, FU)
    name = path.name.split(".")[0]
    if name not in DRAWN_INTO_ITSELF:
        assert (q.new_intersecting, q.new_folded) == (0, 0), q.to_dict()
    ops = [o for o in s.operations if o.type != "view"]
    if all(o.type == "bend" for o in ops):
        stretch = sum(abs(_length(o.target) / _length(o.reference) - 1) for o in ops)
        assert abs(q.volume_change) <= 0.02 + stretch, (q.to_dict(), stretch)
    elif all(o.type == "twist" for o in ops):
        assert abs(q.volume_change) <= 0.02, q.to_dict()


def test_a_bend_turns_at_a_joint_not_along_the_cut(monkeypatch):
    """The bunny's ear: its target leaves the start 25 degrees off the reference. Turning at
    once along the start cut (the paper's pivot, JOINT_PX = 0) creases the head against the
    ear (faces through faces, folds); over a 12 px joint nothing folds, and the static part
    and the far end still move as before (static bitwise, the tip the same way). The joint
    relaxation alone (``relaxation``) mends the paper's pivot too."""
    from sketchdeform import tolerances
    from sketchdeform.quality import quality
    from sketchdeform.sketch import apply_operation
    s = read_session(STROKES / "bunny_ear.strokes.json")
    V, F = load_mesh(s.mesh_path())
    op = s.operations[0]
    U, _, pre = apply_operation(V, F, op)
    monkeypatch.setattr(tolerances, "JOINT_PX", 0.0)
    R, _, _ = apply_operation(V, F, op)
    monkeypatch.setattr(tolerances, "RELAX_RINGS", ())
    P, _, _ = apply_operation(V, F, op)
    q, qp, qr = quality(V, F, U, F), quality(V, F, P, F), quality(V, F, R, F)
    assert qp.new_intersecting + qp.new_folded > 10, qp.to_dict()
    assert q.new_intersecting + q.new_folded == 0, q.to_dict()
    assert qr.new_intersecting + qr.new_folded == 0, qr.to_dict()
    st = pre.region.static
    assert U[st].tobytes() == V[st].tobytes() == P[st].tobytes()
    tip = pre.region.region[pre.s > 0.9]
    assert np.abs(U[tip] - P[tip]).max() < 0.02 * np.ptp(V, axis=0).max()


def test_each_finger_bend_moves_its_finger_and_nothing_else():
    """Paper Fig. 13 on the generated hand: each bend moves only the finger it was drawn along
    (the palm, the other fingers, the thumb and the arm stay bitwise)."""
    from sketchdeform.sketch import apply_operation
    s = read_session(STROKES / "hand_fingers.strokes.json")
    V, F = load_mesh(s.mesh_path())
    U = V
    for op, y in zip(s.operations, (-0.1, 0.1), strict=True):
        W, _, pre = apply_operation(U, F, op)
        moved = np.flatnonzero((W != U).any(axis=1))
        assert len(moved) > 100
        assert np.all(np.abs(V[moved, 1] - y) < 0.05) and np.all(V[moved, 0] > 0.27)
        U = W
