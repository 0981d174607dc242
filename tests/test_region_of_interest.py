import numpy as np
import pytest

from helpers import STROKES
from sketchdeform.builtin_meshes import cylinder
from sketchdeform.cuts import plane_loops
from sketchdeform.region_of_interest import REGION, RIGID, STATIC, region_of_interest


def test_cylinder_parts(cyl):
    V, F = cyl
    C = np.array([[0.0, 0.3, 0.1], [0.0, 0.5, 0.1], [0.0, 0.7, 0.1]])
    r = region_of_interest(V, F, C)
    y = V[:, 1]
    # Static below the start cut, rigid above the end cut, region between; only the
    # vertices next to the cuts (one ring spacing) can go either way.
    h = 1.0 / 64 + 1e-12
    assert np.all(r.labels[y < 0.3 - h] == STATIC)
    assert np.all(r.labels[y > 0.7 + h] == RIGID)
    assert np.all(r.labels[(y > 0.3 + h) & (y < 0.7 - h)] == REGION)
    assert np.allclose(r.virtual_vertex[[0, 2]], 0, atol=1e-9)
    assert abs(r.virtual_vertex[1] - 0.7) < h


def test_sides_follow_stroke_direction(cyl):
    V, F = cyl
    C = np.array([[0.0, 0.7, 0.1], [0.0, 0.5, 0.1], [0.0, 0.3, 0.1]])   # drawn downwards
    r = region_of_interest(V, F, C)
    y = V[:, 1]
    assert np.all(r.labels[y > 0.72] == STATIC) and np.all(r.labels[y < 0.28] == RIGID)


def test_end_plane_meeting_nothing_means_no_rigid_part(cyl):
    V, F = cyl
    C = np.array([[0.0, 0.3, 0.1], [0.0, 0.8, 0.1], [0.0, 1.2, 0.1]])
    r = region_of_interest(V, F, C)
    assert r.virtual_vertex is None and not np.any(r.labels == RIGID)
    assert np.all(r.labels[V[:, 1] > 0.32] == REGION)


def test_nearest_loop_wins_and_other_limbs_stay_static():
    # Two legs side by side: both planes cut both legs; only the stroke's leg deforms.
    V1, F1 = cylinder(0.1, 1.0, 24, 33)
    V2 = V1 + [0.5, 0.0, 0.0]
    V = np.vstack([V1, V2])
    F = np.vstack([F1, F1 + len(V1)])
    C = np.array([[0.5, 0.2, 0.1], [0.5, 0.8, 0.1]])
    r = region_of_interest(V, F, C)
    assert plane_loops(V, F, C[0], [0, 1, 0]).count == 2
    assert np.all(r.labels[: len(V1)] == STATIC)
    assert np.any(r.labels[len(V1):] == REGION) and np.any(r.labels[len(V1):] == RIGID)


def test_leg_from_the_body():
    # A body (wide cylinder lying along x) with two legs hanging from it; the start cut at
    # the leg top slices only legs; a stroke down the left leg deforms it and nothing else.
    body_V, body_F = cylinder(0.3, 2.0, 40, 41)
    body_V = body_V[:, [1, 0, 2]] + [-1.0, 1.0, 0.0]          # along x, at height 1
    legs = []
    for x in (-0.6, 0.6):
        lv, lf = cylinder(0.1, 0.9, 24, 37, caps=True)
        legs.append((lv + [x, 0.0, 0.0], lf))
    # Legs only touch the body (separate components): the body must not move either way.
    V = np.vstack([body_V] + [l[0] for l in legs])
    F = np.vstack([body_F, legs[0][1] + len(body_V), legs[1][1] + len(body_V) + len(legs[0][0])])
    C = np.array([[-0.6, 0.6, 0.1], [-0.6, 0.3, 0.1], [-0.6, 0.05, 0.1]])
    r = region_of_interest(V, F, C)
    nb, nl = len(body_V), len(legs[0][0])
    assert np.all(r.labels[:nb] == STATIC)
    assert np.all(r.labels[nb + nl:] == STATIC)
    assert np.all(r.labels[nb:nb + nl][legs[0][0][:, 1] < 0.55] != STATIC)


def test_torus_tube_cut_by_all_loops_of_its_planes():
    # Genus 1 (paper 4.2): each end plane meets the ring twice; one loop alone does not
    # separate, so the plane's other loop joins the cut. Static: the start side's half,
    # region: the slab between the planes (both arms), rigid: the end side's half.
    import pymeshlab
    ms = pymeshlab.MeshSet()
    ms.create_torus(hradius=1.0, vradius=0.3, hsubdiv=48, vsubdiv=16)
    V, F = ms.current_mesh().vertex_matrix(), ms.current_mesh().face_matrix()
    C = np.array([[0.0, 1.0, 0.0], [0.2, 1.0, 0.0]])
    r = region_of_interest(V, F, C)
    x = V[:, 0]
    assert np.all(r.labels[x < -1e-9] == STATIC)
    assert np.all(r.labels[(x > 1e-9) & (x < 0.2 - 1e-9)] == REGION)
    assert np.all(r.labels[x > 0.2 + 1e-9] == RIGID)


def test_input_not_modified(cyl):
    V, F = cyl
    V0, F0 = V.copy(), F.copy()
    region_of_interest(V, F, np.array([[0.0, 0.3, 0.1], [0.0, 0.7, 0.1]]))
    assert np.array_equal(V, V0) and np.array_equal(F, F0)


@pytest.mark.parametrize("offset,start,end", [(0.0, 0.45, 1.25), (0.04, 0.45, 1.25),
                                              (0.0, 0.5, 1.6)],
                         ids=["along the skeleton", "off to one side", "beyond the edge"])
def test_fig14_references_on_a_raised_arm_move_the_forearm_only(offset, start, end):
    """Paper Fig. 14 on a figure whose right arm is raised 20 degrees (builtin:figure): a
    reference from near the elbow along the forearm, beside it, or run past the hand into
    empty space; the start plane also meets the hip and the leg below. The forearm bends, the
    static part is what lies behind the start cut, and nothing else moves."""
    from sketchdeform.meshio import load_mesh
    from sketchdeform.operations import Bend, parse_camera
    from sketchdeform.sketch import apply_operation
    V, F = load_mesh("builtin:figure")
    cam = parse_camera({"width": 800, "height": 600, "eye": [0.0, 0.0, 3.6],
                        "target": [0.0, -0.05, 0.0], "up": [0, 1, 0], "fov_y": 40})
    c, s = np.cos(np.radians(20)), np.sin(np.radians(20))
    t = np.linspace(start, end, 40)
    X = np.column_stack([t * c - offset * s, 0.38 + t * s + offset * c, np.full(40, 0.06)])
    ref = cam.project(X)[0]
    a = np.radians(-60)
    tgt = ref[0] + (ref - ref[0]) @ np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
    U, _, pre = apply_operation(V, F, Bend(cam, reference=ref, target=tgt))
    along = V[:, 0] * c + (V[:, 1] - 0.38) * s            # distance along the raised arm
    on_arm = (np.abs(-V[:, 0] * s + (V[:, 1] - 0.38) * c) < 0.07) & (V[:, 0] > 0.2)
    moved = (U != V).any(axis=1)
    assert moved.sum() > 300
    assert np.all(on_arm[moved]) and np.all(along[moved] > start - 0.1)
    behind = ~on_arm | (along < start - 0.1)
    assert np.all(pre.region.labels[behind] == STATIC)
    assert np.array_equal(U[behind], V[behind])


def test_an_end_plane_that_meets_only_a_far_part_cuts_nothing():
    """Paper Fig. 14, beyond the edge, on the reposed figure (strokes/figure_repose, step 6):
    the left arm hangs down at 50 degrees and the forearm's reference runs past the hand, so
    the plane at its end meets nothing of the arm but crosses the legs far below. That far
    loop is no cut (it lies farther from the curve than the limb's loops do): the forearm
    bends, and nothing but the left arm moves."""
    from sketchdeform.meshio import load_mesh
    from sketchdeform.session import read_session
    from sketchdeform.sketch import apply_operation, run_operations
    s = read_session(STROKES / "figure_repose.strokes.json")
    V0, F = load_mesh(s.mesh)
    V = run_operations(V0, F, s.operations[:5])[-1][0]
    U, _, pre = apply_operation(V, F, s.operations[5])
    moved = np.linalg.norm(U - V, axis=1) > 0
    arm = (V0[:, 0] < -0.3) & (np.abs(V0[:, 1] - 0.38) < 0.07)
    assert moved.sum() > 100 and np.all(arm[moved])
    assert len(pre.region.end_faces) == 0 and len(pre.region.rigid) == 0


def test_a_stroke_from_the_body_down_the_far_leg_bends_the_far_leg():
    """Seen from the side, a stroke that starts on the near side of the body and runs down
    the far leg (below the body nothing hides it) bends the far leg alone. Its first hit is
    on the body's near side: the paper's sketch plane through it put the curve at the near
    legs' depth, and a near leg moved instead. The plane now passes through the far leg,
    which the stroke lies over for longer, past the jump in depth."""
    from sketchdeform import api
    from sketchdeform import tolerances as tol
    from sketchdeform.camera import Camera
    from sketchdeform.meshio import load_mesh
    V, F = load_mesh("builtin:quadruped")
    cam = Camera.look_at(800, 600, [0, -0.3, 4.0], [0, -0.3, 0], [0, 1, 0], 40)
    uv, _ = cam.project(np.array([[0.3, -0.12, 0.3], [0.3, -0.5, 0.0], [0.3, -0.85, 0.0]]))
    ref = uv.round().tolist()
    tgt = [ref[0], [ref[1][0] + 40, ref[1][1] - 10], [ref[2][0] + 110, ref[2][1] - 40]]
    far = (np.abs(V[:, 0] - 0.3) < 0.1) & (V[:, 2] < -0.05) & (V[:, 1] < -0.4)
    near = (V[:, 2] > 0.05) & (V[:, 1] < -0.35)
    other_far = (np.abs(V[:, 0] + 0.3) < 0.1) & (V[:, 2] < -0.05) & (V[:, 1] < -0.4)
    U = api.bend(V, F, cam, ref, tgt)
    moved = np.any(U != V, axis=1)
    assert moved[far].all()
    assert not moved[near].any() and not moved[other_far].any()
    # the paper's plane (no depth jump taken) bends a near leg: what this guards against
    old = tol.DEPTH_JUMP_SLOPE
    tol.DEPTH_JUMP_SLOPE = float("inf")
    try:
        P = api.bend(V, F, cam, ref, tgt)
    finally:
        tol.DEPTH_JUMP_SLOPE = old
    assert np.any(P[near] != V[near]) and np.all(P[far] == V[far])
