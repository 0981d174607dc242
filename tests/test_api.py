"""The numpy API: one-call functions and precompute/update pairs give what a session replay
gives, bitwise; the invariants hold through it; dict cameras work."""
import numpy as np
import pytest

import sketchdeform
from helpers import STROKES, screen_distance
from sketchdeform import api
from sketchdeform.errors import SketchDeformError
from sketchdeform.meshio import load_session
from sketchdeform.region_of_interest import REGION, STATIC
from sketchdeform.sketch import replay


def test_one_call_functions_equal_the_replay():
    s, V, F = load_session(STROKES / "cow_leg.strokes.json")
    op = s.operations[0]
    U = sketchdeform.sketch_bend(V, F, op.camera.to_dict(), op.reference, op.target)
    assert np.array_equal(U, replay(V, F, s.operations)[0])
    pre = sketchdeform.sketch_bend_precomputation(V, F, op.camera, op.reference)
    assert np.array_equal(sketchdeform.sketch_bend_update(pre, op.target), U)
    assert np.array_equal(sketchdeform.sketch_bend_update(pre, op.reference), V)   # identity
    r = sketchdeform.sketch_region(V, F, op.camera, op.reference)
    moved = np.any(U != V, axis=1)
    assert not moved[r.labels == STATIC].any() and moved[r.labels == REGION].any()
    assert np.all((r.s >= 0) & (r.s <= 1))
    frames = sketchdeform.sketch_morph(V, F, op.camera, op.reference, op.target, [0, 1])
    assert np.allclose(frames[0], V, atol=1e-9) and np.allclose(frames[1], U, atol=1e-9)


def test_twist_and_scale_pairs():
    s, V, F = load_session(STROKES / "cow_neck_twist.strokes.json")
    op = s.operations[-1]
    U = api.twist(V, F, op.camera, op.reference, angle=op.angle, amount=op.amount)
    assert np.array_equal(U, replay(V, F, s.operations)[0])
    pre = api.axis_precomputation(V, F, op.camera, op.reference)
    assert np.array_equal(api.twist_update(pre, 0.0), V)
    assert np.array_equal(api.scale_update(pre, [[0.0, 1.0], [1.0, 1.0]]), V)
    with pytest.raises(SketchDeformError, match="angle: a twist needs exactly one"):
        api.twist(V, F, op.camera, op.reference)


def test_bend_refined_returns_new_faces():
    s, V, F = load_session(STROKES / "cylinder_coarse_refine.strokes.json")
    op = s.operations[0]
    U, F2 = api.bend_refined(V, F, op.camera, op.reference, op.target)
    W, G = replay(V, F, s.operations)
    assert np.array_equal(U, W) and np.array_equal(F2, G) and len(F2) > len(F)


def test_the_docstring_example_runs():
    import doctest
    assert doctest.testmod(api).failed == 0


def test_mesh_objects_in_place_of_arrays():
    """An Open3D TriangleMesh (legacy and tensor), a pymeshlab.Mesh or a trimesh.Trimesh
    (F=None) gives the arrays' result, as a mesh of the caller's type with its attributes."""
    import open3d as o3d
    import pymeshlab
    import trimesh
    s, V, F = load_session(STROKES / "cow_leg.strokes.json")
    op = s.operations[0]
    U = api.bend(V, F, op.camera, op.reference, op.target)
    assert isinstance(U, np.ndarray)
    colours = (V - V.min(0)) / np.ptp(V, axis=0)

    m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(V), o3d.utility.Vector3iVector(F))
    m.vertex_colors = o3d.utility.Vector3dVector(colours)
    m.compute_vertex_normals()
    out = api.bend(m, None, op.camera, op.reference, op.target)
    assert isinstance(out, o3d.geometry.TriangleMesh) and out is not m
    assert np.array_equal(np.asarray(out.vertices), U)
    assert np.array_equal(np.asarray(out.vertex_colors), colours)
    assert np.array_equal(np.asarray(m.vertices), V)                  # the input untouched
    moved = np.any(U != V, axis=1)
    assert not np.allclose(np.asarray(out.vertex_normals)[moved],
                           np.asarray(m.vertex_normals)[moved])        # normals recomputed

    t = o3d.t.geometry.TriangleMesh.from_legacy(m, vertex_dtype=o3d.core.float64)
    out = api.bend(t, None, op.camera, op.reference, op.target)
    assert isinstance(out, o3d.t.geometry.TriangleMesh)
    assert np.array_equal(out.vertex.positions.numpy(), U)
    assert np.allclose(out.vertex.colors.numpy(), colours)

    pm = pymeshlab.Mesh(V, F, v_color_matrix=np.column_stack([colours, np.ones(len(V))]))
    out = api.bend(pm, None, op.camera, op.reference, op.target)
    assert isinstance(out, pymeshlab.Mesh)
    assert np.array_equal(out.vertex_matrix(), U)
    assert np.array_equal(out.vertex_color_matrix(), pm.vertex_color_matrix())

    tm = trimesh.Trimesh(V, F, process=False)     # its .triangles is (m, 3, 3): .faces first
    out = api.bend(tm, None, op.camera, op.reference, op.target)
    assert isinstance(out, trimesh.Trimesh) and np.array_equal(out.vertices, U)
    assert np.array_equal(tm.vertices, V)
    with pytest.raises(SketchDeformError, match="give .V, F. arrays"):
        api.bend(object(), None, op.camera, op.reference, op.target)


def test_drag_updates_preview_within_a_fraction_of_a_pixel():
    """``drag=True`` previews through the stroke's smoothing basis: within 0.1 px of the exact
    update (bend and twist), the basis built once; without smoothing within 0.001 px."""
    s, V, F = load_session(STROKES / "cow_leg.strokes.json")
    op = s.operations[0]
    cam = op.camera
    pre = api.bend_precomputation(V, F, cam, op.reference)
    exact = api.bend_update(pre, op.target)
    fast = api.bend_update(pre, op.target, drag=True)
    basis = pre.data.basis
    assert basis is not None and api.bend_update(pre, op.target, drag=True) is not None
    assert pre.data.basis is basis                                     # built once
    assert 0 < screen_distance(cam, exact, fast) < 0.1
    # without smoothing the preview has the exact angles, its cosines and sines in float32
    raw = api.bend_precomputation(V, F, cam, op.reference, smooth=False)
    exact_raw, fast_raw = api.bend_update(raw, op.target), api.bend_update(raw, op.target,
                                                                            drag=True)
    assert screen_distance(cam, exact_raw, fast_raw) < 1e-3
    static = raw.region.static
    assert np.array_equal(fast_raw[static], V[static])                  # static: bitwise
    assert np.array_equal(api.bend_update(raw, op.reference, drag=True), V)   # identity
    tw = load_session(STROKES / "cow_neck_twist.strokes.json")[0].operations[0]
    ax = api.axis_precomputation(V, F, tw.camera, tw.reference)
    a, b = api.twist_update(ax, tw.angle), api.twist_update(ax, tw.angle, drag=True)
    assert 0 < screen_distance(tw.camera, a, b) < 0.1
    ax0 = api.axis_precomputation(V, F, tw.camera, tw.reference, smooth=False)
    a, b = api.twist_update(ax0, tw.angle), api.twist_update(ax0, tw.angle, drag=True)
    assert 0 < screen_distance(tw.camera, a, b) < 1e-3                # float32 cosines only
    assert np.array_equal(api.twist_update(ax0, 0.0, drag=True), V)    # identity: bitwise


def test_every_camera_form_the_filters_take(tmp_path):
    """A Camera, a dict, Open3D PinholeCameraParameters and a camera JSON file give the same
    bend; anything else is one line naming the forms."""
    import json

    import open3d as o3d

    from sketchdeform.camera import to_open3d
    s, V, F = load_session(STROKES / "cow_leg.strokes.json")
    op = s.operations[0]
    U = api.bend(V, F, op.camera, op.reference, op.target)
    d = op.camera.to_dict()
    path = tmp_path / "camera.json"
    path.write_text(json.dumps(d))
    w, h, fx, fy, cx, cy, E = to_open3d(op.camera)
    p = o3d.camera.PinholeCameraParameters()
    p.intrinsic = o3d.camera.PinholeCameraIntrinsic(w, h, fx, fy, cx, cy)
    p.extrinsic = E
    for cam in (d, str(path), path, p):
        got = api.bend(V, F, cam, op.reference, op.target)
        assert np.abs(got - U).max() < 1e-9, type(cam)
    with pytest.raises(SketchDeformError, match="camera: got a list; give a sketchdeform.Camera"):
        api.bend(V, F, [1, 2], op.reference, op.target)
