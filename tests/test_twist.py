"""Twist (paper 5.2) and local scale (5.3) invariants on a straight capped cylinder."""
import dataclasses

import numpy as np
import pytest

from helpers import diag, screen_line
from sketchdeform.errors import StrokeError
from sketchdeform.operations import Twist
from sketchdeform.sketch import run_operation, sketch_axis_precomputation, twist_angle
from sketchdeform.spline import control_spline
from sketchdeform.twist import scale_solve, twist_solve


@pytest.fixture(scope="module")
def axis(cyl, front_camera):
    V, F = cyl
    ref = screen_line(front_camera, [0, 0.2, 0.1], [0, 0.8, 0.1], 40)
    return V, F, ref, sketch_axis_precomputation(V, F, front_camera, ref).data


def test_axis_is_inside(axis):
    V, F, ref, data = axis
    assert np.abs(data.curve[:, [0, 2]]).max() < 1e-6          # the cylinder's own axis x = z = 0
    assert len(data.rigid) > 0 and len(data.idx) > 0


def test_zero_twist_and_zero_speed_change_nothing(axis):
    V, F, ref, data = axis
    assert np.array_equal(twist_solve(data, 0.0), V)
    zero = control_spline([[0.0, 0.0], [1.0, 0.0]])
    assert np.array_equal(twist_solve(data, 1.3, speed=zero), V)


@pytest.mark.parametrize("theta", [0.7, -2.0, np.pi])
def test_twist_keeps_distances_to_the_axis(axis, theta):
    V, F, ref, data = axis
    U = twist_solve(data, theta)
    i = data.idx
    assert np.allclose(np.linalg.norm(U[i] - data.anchors, axis=1),
                       np.linalg.norm(V[i] - data.anchors, axis=1), atol=1e-12)
    st = data.region.static
    assert U[st].tobytes() == V[st].tobytes()


@pytest.mark.parametrize("theta", [0.7, -2.0])
def test_twisted_end_turns_by_exactly_theta_max(axis, theta):
    V, F, ref, data = axis
    U = twist_solve(data, theta)
    g = data.rigid
    # The rigid end turns about the +-y axis by theta: compare angles in the xz plane.
    a0 = np.arctan2(V[g, 2], V[g, 0])
    a1 = np.arctan2(U[g, 2], U[g, 0])
    r = np.hypot(V[g, 0], V[g, 2]) > 1e-6
    turn = np.angle(np.exp(1j * (a1 - a0)))[r]
    assert np.allclose(np.abs(turn), abs(theta), atol=1e-9)
    assert np.allclose(turn, turn[0], atol=1e-9)
    assert np.allclose(U[g, 1], V[g, 1], atol=1e-12)


def test_scale(axis):
    V, F, ref, data = axis
    assert np.array_equal(scale_solve(data, None), V)
    assert np.array_equal(scale_solve(data, control_spline([[0.0, 1.0], [1.0, 1.0]])), V)
    U = scale_solve(data, control_spline([[0.5, 2.0]]))
    i = data.idx
    assert np.allclose(U[i] - data.anchors, 2.0 * (V[i] - data.anchors), atol=1e-12)


def test_amount_stroke_sets_the_angle(front_camera):
    op = Twist(front_camera, reference=np.array([[0, 0], [1, 1.0]]),
               amount=np.array([[100.0, 50.0], [190.0, 50.0]]))
    assert np.isclose(np.degrees(twist_angle(op)), 90.0)
    op = dataclasses.replace(op, amount=op.amount[::-1])
    assert np.isclose(np.degrees(twist_angle(op)), -90.0)


def test_axis_node_with_one_hit_is_an_error(front_camera):
    # A single sheet: every ray enters and never leaves.
    V = np.array([[-1.0, -1, 0], [1, -1, 0], [1, 2, 0], [-1, 2, 0]])
    F = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32)
    ref = screen_line(front_camera, [0, 0.2, 0.0], [0, 0.8, 0.0], 10)
    op = Twist(front_camera, reference=ref, angle=30.0)
    V0 = V.copy()
    with pytest.raises(StrokeError, match=r"reference: node 0 of the twist axis has only one hit"):
        run_operation(V, F, op, "operations[0]")
    assert np.array_equal(V, V0)


def test_identity_turning_offset_changes_nothing(cow):
    from helpers import STROKES
    from sketchdeform.session import read_session
    from sketchdeform.sketch import sketch_bend_precomputation, sketch_bend_solve
    V, F = cow
    op = read_session(STROKES / "cow_leg.strokes.json").operations[0]
    pre = sketch_bend_precomputation(V, F, op.camera, op.reference)
    plain = sketch_bend_solve(pre, op.target)
    ident = sketch_bend_solve(pre, op.target, turning_offset=[[0.0, 0.0], [1.0, 1.0]])
    assert np.abs(ident - plain).max() <= 1e-12 * diag(V)


def test_a_head_turns_without_tearing_over_its_nose(monkeypatch):
    """A twist whose axis runs up a neck through a head with a nose (paper Fig. 1): the nose
    shifts the midpoints of the front and back hits forward, and a twist about that kinked
    axis tore the head (68 faces through faces at 60 degrees). With smoothing on, the axis's
    depths are low-passed along the stroke (``tolerances.AXIS_DEPTH_SMOOTHING``): nothing
    passes through anything, the nose turns aside, and the distances to the axis stay."""
    from sketchdeform import tolerances
    from sketchdeform.camera import Camera
    from sketchdeform.meshio import load_mesh
    from sketchdeform.operations import Twist
    from sketchdeform.quality import self_intersecting_faces
    from sketchdeform.sketch import apply_operation
    V, F = load_mesh("builtin:figure")
    cam = Camera.look_at(800, 600, [0.0, 0.0, 3.6], [0.0, -0.05, 0.0], [0, 1, 0], 40.0)
    axis = np.column_stack([np.full(30, 0.003), np.linspace(0.57, 0.79, 30), np.zeros(30)])
    op = Twist(cam, reference=cam.project(axis)[0], angle=60.0)
    U, _, axis_stroke = apply_operation(V, F, op)
    data = axis_stroke.data
    assert not np.any(self_intersecting_faces(U, F))
    nose = np.flatnonzero((V[:, 2] > 0.13) & (np.abs(V[:, 1] - 0.69) < 0.02))
    assert len(nose) and np.all(U[nose, 0] - V[nose, 0] > 0.05)          # turned aside
    r0 = np.linalg.norm(V[data.idx] - data.anchors, axis=1)
    r1 = np.linalg.norm(U[data.idx] - data.anchors, axis=1)
    assert np.abs(r1 - r0).max() <= 1e-12
    monkeypatch.setattr(tolerances, "AXIS_DEPTH_SMOOTHING", 0.0)          # the paper's axis
    torn = apply_operation(V, F, op)[0]
    assert np.sum(self_intersecting_faces(torn, F)) > 20


@pytest.mark.parametrize("profile, bound", [([[0.0, 1.5], [1.0, 1.5]], 0.5),
                                            ([[0.0, 1.0], [0.1, 1.8], [1.0, 1.8]], 0.75)])
def test_a_smoothed_scale_leaves_no_ridge_at_the_start(cyl, front_camera, profile, bound):
    """A profile that starts away from 1 (or jumps right after it) made a ridge where the
    region meets the static part: the steps of the radius there. Smoothed (paper 5.4) the
    radius grows over a few rings instead; the constant profile 1 stays bitwise."""
    V, F = cyl
    ref = screen_line(front_camera, [0, 0.2, 0.1], [0, 0.8, 0.1], 40)
    spline = control_spline(profile)
    steps = {}
    for smooth in (False, True):
        data = sketch_axis_precomputation(V, F, front_camera, ref, smooth=smooth).data
        U = scale_solve(data, spline)
        r = np.hypot(U[:, 0], U[:, 2])
        ys = np.unique(np.round(V[:, 1], 9))
        ring = np.array([r[np.isclose(V[:, 1], y)].max() for y in ys])
        steps[smooth] = np.abs(np.diff(ring)).max()
        one = scale_solve(data, control_spline([[0.0, 1.0], [1.0, 1.0]]))
        assert np.array_equal(one, V)
    assert steps[True] < bound * steps[False], steps     # measured: 0.45 and 0.66


def test_the_scale_smooth_key_reads_and_writes():
    from sketchdeform.camera import Camera
    from sketchdeform.operations import Scale
    cam = Camera.look_at(600, 600, [0.0, 0.5, 3.0], [0.0, 0.5, 0.0], [0.0, 1.0, 0.0], 30.0)
    o = {"type": "scale", "reference": [[300, 100], [300, 400]], "profile": [[0.5, 2.0]]}
    old = Scale.from_dict(o, "operations[0]", cam)
    assert old.smooth is False and "smooth" not in old.to_dict()          # as it always was
    new = Scale.from_dict({**o, "smooth": True}, "operations[0]", cam)
    assert new.smooth is True and new.to_dict()["smooth"] is True
    with pytest.raises(Exception, match="smooth"):
        Scale.from_dict({**o, "smooth": "yes"}, "operations[0]", cam)
