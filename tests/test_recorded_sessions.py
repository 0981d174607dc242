"""What a user sees in each recorded session: the bent part ends where the target stroke ends."""
import numpy as np
import pytest

from helpers import STROKES
from sketchdeform.meshio import load_mesh
from sketchdeform.session import read_session
from sketchdeform.sketch import (
    offset_target,
    sketch_bend_precomputation,
    sketch_bend_solve,
    target_of,
)
from sketchdeform.spline import control_spline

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
        if op.turning_offset is not None:   # the offset curve ends elsewhere: that is the end
            T = offset_target(T, pre.plane, control_spline(op.turning_offset))
            end_px = op.camera.project(T[-1:])[0][0]
        target_end = end_px
        idx, sv = pre.region.region, pre.s
        tip = idx[sv >= sv.max() - 0.02]
        tip_px = op.camera.project(U[tip].mean(axis=0)[None])[0][0]
        # Within the limb's own radius on screen of the stroke's end.
        radius_px = np.ptp(op.camera.project(V[tip])[0], axis=0).max()
        assert np.linalg.norm(tip_px - target_end) <= 0.75 * radius_px + 3.0
        # And before the bend the same vertices sat at the reference's end.
        tip0 = op.camera.project(V[tip].mean(axis=0)[None])[0][0]
        Cend = op.camera.project(pre.C[-1:])[0][0]
        assert np.linalg.norm(tip0 - Cend) <= 0.75 * radius_px + 3.0
        # Static vertices never move.
        st = pre.region.static
        assert U[st].tobytes() == V[st].tobytes()
        V = U
