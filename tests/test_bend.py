"""Invariants of the bend (paper 5.1), on a generated cylinder and on the cow."""

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from helpers import STROKES, diag, rotation_about, screen_line
from sketchdeform.bend import (
    SketchPlane,
    bend_precomputation,
    bend_solve,
    blended_direction,
    total_turning_angle,
    turning_angles,
)
from sketchdeform.polyline import point_at
from sketchdeform.region_of_interest import region_of_interest
from sketchdeform.session import read_session
from sketchdeform.sketch import sketch_bend_precomputation, sketch_bend_solve, target_of


def cow_leg():
    return read_session(STROKES / "cow_leg.strokes.json").operations[0]


def stroke_case(mesh, request, front_camera):
    """(V, F, camera, reference stroke): the cow's recorded leg stroke, or a straight stroke
    up the cylinder."""
    V, F = request.getfixturevalue(mesh)
    if mesh == "cow":
        op = cow_leg()
        return V, F, op.camera, op.reference
    return V, F, front_camera, screen_line(front_camera, [0, 0.2, 0.1], [0, 0.8, 0.1])


def rotate_screen(P, angle):
    P = np.asarray(P, float)
    c, s = np.cos(angle), np.sin(angle)
    return P[0] + (P - P[0]) @ np.array([[c, s], [-s, c]])


def test_turning_angles():
    C2 = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])       # two left... quarter turns
    assert np.allclose(turning_angles(C2), [np.pi / 2, np.pi / 2])
    assert np.isclose(total_turning_angle(C2), np.pi)
    a = blended_direction(C2, np.array([0.0, 1 / 6, 1 / 3, 0.5, 1.0]))
    assert np.allclose(a, [0, 0, np.pi / 4, np.pi / 2, np.pi])  # blended between midpoints


@pytest.mark.parametrize("mesh", ["cyl", "cow"])
def test_target_equal_to_reference_changes_nothing(mesh, request, front_camera):
    V, F, cam, ref = stroke_case(mesh, request, front_camera)
    pre = sketch_bend_precomputation(V, F, cam, ref)
    U = sketch_bend_solve(pre, ref)
    assert len(pre.region.region) > 0
    assert np.array_equal(U, V)


@pytest.mark.parametrize("angle", [0.3, -1.1, 2.5, np.pi])
@pytest.mark.parametrize("mesh", ["cyl", "cow"])
def test_rotated_target_rotates_region_and_rigid_part(mesh, angle, request, front_camera):
    V, F, cam, ref = stroke_case(mesh, request, front_camera)
    pre = sketch_bend_precomputation(V, F, cam, ref, smooth=False)
    tgt = rotate_screen(ref, angle)
    U = sketch_bend_solve(pre, tgt)
    assert len(target_of(pre, tgt)) == len(pre.C)           # same filtering of both strokes
    Rm = rotation_about(cam.forward, angle)                  # screen +angle: right -> down
    moved = np.concatenate([pre.region.region, pre.region.rigid])
    assert len(pre.region.rigid) > 0
    expect = (V[moved] - pre.C[0]) @ Rm.T + pre.C[0]
    assert np.abs(U[moved] - expect).max() <= 1e-9 * diag(V)
    st = pre.region.static
    assert U[st].tobytes() == V[st].tobytes()                # static: bitwise


def test_rigid_part_keeps_pairwise_distances(cow):
    V, F = cow
    op = cow_leg()
    pre = sketch_bend_precomputation(V, F, op.camera, op.reference)
    U = sketch_bend_solve(pre, op.target)
    g = pre.region.rigid
    assert len(g) > 3
    assert np.abs(pdist(U[g]) - pdist(V[g])).max() <= 1e-12 * diag(V)
    assert not np.allclose(U[g], V[g])                      # and it did move


def test_points_on_the_reference_map_onto_the_target(cyl):
    V, F = cyl
    C = np.array([[0.0, 0.2, 0.1], [0.0, 0.5, 0.1], [0.0, 0.8, 0.1]])
    plane = SketchPlane(C[0], np.array([1.0, 0, 0]), np.array([0, -1.0, 0]), np.array([0, 0, -1.0]))
    region = region_of_interest(V, F, C)
    q = np.linspace(0, 1, 101)
    X = point_at(C, q)
    T = np.array([[0.0, 0.2, 0.1], [0.1, 0.45, 0.1], [0.35, 0.6, 0.1], [0.5, 0.62, 0.1]])
    # Put the curve's own points in as extra "vertices" of the region.
    Vx = np.vstack([V, X])
    labels = np.concatenate([region.labels, np.ones(len(X), np.int8)])
    region.labels = labels
    data = bend_precomputation(Vx, C, plane, region)
    U = bend_solve(data, T)
    assert np.abs(U[len(V):] - point_at(T, q)).max() < 1e-12


def test_region_is_the_leg_only(cow):
    V, F = cow
    op = cow_leg()
    pre = sketch_bend_precomputation(V, F, op.camera, op.reference)
    U = sketch_bend_solve(pre, op.target)
    moved = np.flatnonzero(np.any(U != V, axis=1))
    # The near front leg: x > 0, z > 0 (head side), below the belly.
    P = V[moved]
    assert np.all(P[:, 0] > 0.05) and np.all(P[:, 2] > 0.05) and np.all(P[:, 1] < -0.25)
    assert set(moved) == set(pre.region.region) | set(pre.region.rigid)


@pytest.mark.parametrize("y0", [-0.28, -0.2, -0.1])
def test_a_stroke_from_the_armpit_drags_no_body(cow, y0):
    """A stroke begun high up at the armpit or above: the plane at its start then slices the
    body; only the leg moves, nothing of the other legs or the body."""
    V, F = cow
    op = cow_leg()
    cam = op.camera
    ref = screen_line(cam, [0.16, y0, 0.2], [0.16, -0.58, 0.2])
    pre = sketch_bend_precomputation(V, F, cam, ref)
    tgt = rotate_screen(ref, 0.6)
    U = sketch_bend_solve(pre, tgt)
    moved = np.any(U != V, axis=1)
    assert 50 < moved.sum() < 200
    P = V[moved]
    assert np.all(P[:, 0] > 0.0) and np.all(P[:, 2] > 0.05)  # this leg's side and end
    assert np.all(P[:, 1] < -0.2)                            # nothing of the back


def test_reversed_stroke_keeps_the_foot_static(cow):
    """Drawn from the hoof up: the start side (the hoof end) is static, the end side rigid."""
    V, F = cow
    op = cow_leg()
    ref = op.reference[::-1]
    pre = sketch_bend_precomputation(V, F, op.camera, ref)
    st = pre.region.static
    hoof = np.flatnonzero(V[:, 1] < -0.595)   # below the start cut's fuzzy band (5 px)
    near = hoof[(V[hoof, 0] > 0) & (V[hoof, 2] > 0)]
    assert len(near) and np.all(np.isin(near, st))
    assert len(pre.region.rigid) > len(V) // 2                # the body moves rigidly


def test_inputs_not_modified(cyl, front_camera):
    V, F = cyl
    V0 = V.copy()
    ref = screen_line(front_camera, [0, 0.2, 0.1], [0, 0.8, 0.1])
    r0 = ref.copy()
    pre = sketch_bend_precomputation(V, F, front_camera, ref)
    sketch_bend_solve(pre, rotate_screen(ref, 0.5))
    assert np.array_equal(V, V0) and np.array_equal(ref, r0)


@pytest.mark.parametrize("angle", [0.3, -1.1, 2.5])
@pytest.mark.parametrize("mesh", ["cyl", "cow"])
def test_smoothed_rotation_keeps_rigid_part_exact_and_blends_the_start(mesh, angle, request,
                                                                       front_camera):
    """With smoothing (5.4) the region blends into the static part, so a rotation about the
    start no longer moves the whole region rigidly; the rigid part still moves by exactly the
    rotation and the static part not at all."""
    V, F, cam, ref = stroke_case(mesh, request, front_camera)
    pre = sketch_bend_precomputation(V, F, cam, ref, smooth=True)
    U = sketch_bend_solve(pre, rotate_screen(ref, angle))
    Rm = rotation_about(cam.forward, angle)
    rig, reg = pre.region.rigid, pre.region.region
    assert np.abs(U[rig] - ((V[rig] - pre.C[0]) @ Rm.T + pre.C[0])).max() <= 1e-9 * diag(V)
    static = pre.region.labels == 0
    assert np.array_equal(U[static], V[static])
    full = (V[reg] - pre.C[0]) @ Rm.T + pre.C[0]
    dev = np.linalg.norm(U[reg] - full, axis=1)
    assert dev.max() > 1e-3 * diag(V)                        # blended, not rigid
    # the blend is smooth: it is largest next to the static part, where s is small
    s = pre.s
    assert dev[s < np.quantile(s, 0.2)].mean() > dev[s > np.quantile(s, 0.8)].mean()


def _sampled(*parts, step=3.0):
    """Screen points about ``step`` px apart along segments ("line", a, b) and arcs ("arc",
    cx, cy, r, degrees from, degrees to), whole pixels, as a mouse gives them."""
    out = []
    for p in parts:
        if p[0] == "line":
            a, b = np.asarray(p[1], float), np.asarray(p[2], float)
            n = max(2, int(np.linalg.norm(b - a) / step))
            out.append(np.linspace(a, b, n))
        else:
            _, cx, cy, r, a0, a1 = p
            a = np.radians(np.linspace(a0, a1, max(2, int(np.radians(abs(a1 - a0)) * r / step))))
            out.append(np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)]))
    return np.round(np.vstack(out))


@pytest.mark.parametrize("letter", ["U", "L"])
def test_a_bend_tighter_than_the_part_does_not_pass_through_itself(monkeypatch, letter):
    """A cylinder (radius 37 px on screen) bent into a U of 30 px or an L with a 20 px corner:
    drawn as is, the inner side passes through itself; with the bend held to 1.2 part radii
    (tolerances.BEND_RADII) it does not, and the letter stays where it was drawn (its turn
    only wider). The polish after the joint's patches is off: on the L it alone mends what
    the corner drawn as is passes through itself (the U it does not)."""
    from sketchdeform import tolerances
    from sketchdeform.meshio import load_mesh
    from sketchdeform.operations import Bend, parse_camera
    from sketchdeform.quality import quality
    from sketchdeform.sketch import apply_operation
    cam = parse_camera({"width": 600, "height": 600, "eye": [0, 0.5, 3], "target": [0, 0.5, 0],
                        "up": [0, 1, 0], "fov_y": 30})
    V, F = load_mesh("builtin:cylinder")
    ref = _sampled(("line", (300, 128), (300, 470)))
    if letter == "U":      # down 124, a half circle of 30 px, up 124: as long as the reference
        tgt = _sampled(("line", (300, 128), (300, 252)), ("arc", 330, 252, 30, 180, 0),
                       ("line", (360, 252), (360, 128)))
    else:                  # down 200, a quarter circle of 20 px, right 111
        tgt = _sampled(("line", (300, 128), (300, 328)), ("arc", 320, 328, 20, 180, 90),
                       ("line", (320, 348), (431, 348)))
    op = Bend(cam, reference=ref, target=tgt)
    monkeypatch.setattr(tolerances, "RELAX_POLISH", 0)
    U = apply_operation(V, F, op)[0]
    monkeypatch.setattr(tolerances, "BEND_RADII", 0.0)
    raw = apply_operation(V, F, op)[0]
    assert quality(V, F, raw, F).new_intersecting > 20
    assert quality(V, F, U, F).new_intersecting == 0
    assert np.abs(U.mean(axis=0) - raw.mean(axis=0)).max() < 0.06      # a wider turn, same place


@pytest.mark.parametrize("smooth", [False, True])
def test_a_drag_is_the_same_however_its_rows_are_split(smooth, monkeypatch):
    """A live drag (``drag_solve``) splits the region's rows and the rigid parts' rows over
    the workers, in shares that straddle the parts; the result does not depend on the split
    (bitwise), the five rigid parts of the quadruped's back bend each keep all distances,
    static rows stay bitwise, and it is within 0.001 px of the exact update with its angles
    (its cosines and sines are float32; with smoothing, theta comes through the basis)."""
    from helpers import screen_distance
    from sketchdeform import parallel
    from sketchdeform.bend import drag_solve
    from sketchdeform.meshio import load_session
    from sketchdeform.smoothing import drag_basis
    s, V, F = load_session(STROKES / "quadruped_back.strokes.json")
    op = s.operations[0]
    pre = sketch_bend_precomputation(V, F, op.camera, op.reference, partition=op.partition,
                                     smooth=smooth)
    if smooth:
        drag_basis(pre.data, pre.data.joint)
    T = target_of(pre, op.target)
    r = pre.region
    assert len(r.rigid_parts) == 5
    monkeypatch.setattr(parallel, "WORKERS", 1)
    one = drag_solve(pre.data, T)
    monkeypatch.setattr(parallel, "WORKERS", 3)
    monkeypatch.setattr(parallel, "MIN_ROWS", 1)
    split = drag_solve(pre.data, T)
    assert np.array_equal(one, split)
    for idx in r.rigid_parts:
        assert np.abs(pdist(split[idx]) - pdist(V[idx])).max() <= 1e-9 * diag(V)
    st = r.labels == 0
    assert st.any() and np.array_equal(split[st], V[st])
    angles = None                       # the angles it has, in float64 (its basis's, smoothed)
    if smooth:
        from sketchdeform.bend import _rigid_angles, rotation_field
        theta, b = rotation_field(pre.data, T), pre.data.basis
        p = np.concatenate([theta(b.nodes), _rigid_angles(pre.data, theta)])
        angles = b.smoothed(theta(pre.data.s, pre.data.a_ref), p)
    assert 0 < screen_distance(op.camera, bend_solve(pre.data, T, angles=angles), split) < 1e-3
    assert np.array_equal(drag_solve(pre.data, pre.C), V)          # the reference as target


def test_the_exact_update_is_the_same_in_any_block_of_rows(monkeypatch):
    """The exact update moves each core's rows in blocks (``bend._POSITION_ROWS``): blocks of
    a few rows, over three workers, give the positions of one block over one worker,
    bitwise; a replay, which lets the stroke go before its joint relaxation is built
    (``apply_operation_traced(keep=False)``), gives the same positions as the kept stroke."""
    from sketchdeform import bend, parallel
    from sketchdeform.meshio import load_session
    from sketchdeform.sketch import apply_operation_traced
    s, V, F = load_session(STROKES / "quadruped_back.strokes.json")
    op = s.operations[0]
    pre = sketch_bend_precomputation(V, F, op.camera, op.reference, partition=op.partition)
    T = target_of(pre, op.target)
    monkeypatch.setattr(parallel, "WORKERS", 1)
    monkeypatch.setattr(bend, "_POSITION_ROWS", 1 << 30)
    whole = bend_solve(pre.data, T)
    monkeypatch.setattr(parallel, "WORKERS", 3)
    monkeypatch.setattr(parallel, "MIN_ROWS", 1)
    monkeypatch.setattr(bend, "_POSITION_ROWS", 7)
    assert len(pre.region.region) > 3 * 7
    assert np.array_equal(bend_solve(pre.data, T), whole)
    monkeypatch.undo()
    kept, F1, stroke, _ = apply_operation_traced(V, F, op)
    once, F2, none, _ = apply_operation_traced(V, F, op, keep=False)
    assert stroke is not None and none is None and F1 is F2
    assert np.array_equal(once, kept) and not np.array_equal(once, V)
