"""The pymeshlab filters on a real MeshSet, in a pipeline beside pymeshlab's own."""
import numpy as np
import pymeshlab
import pytest

import sketchdeform
from conftest import STROKES
from sketchdeform.meshio import sample_mesh_dir
from sketchdeform.session import read_session
from sketchdeform.sketch import sketch_bend

SESSION = STROKES / "cow_leg.strokes.json"


def cow_set():
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(sample_mesh_dir() / "cow.obj"))
    return ms


def test_filters_are_bound():
    for name in ("apply_coord_sketch_bend", "compute_selection_sketch_region",
                 "apply_sketch_session"):
        assert callable(getattr(pymeshlab.MeshSet, name))
    assert issubclass(sketchdeform.SketchFilterError, pymeshlab.PyMeshLabException)


def test_pipeline(tmp_path):
    op = read_session(SESSION).operations[0]
    ms = cow_set()
    ms.meshing_remove_duplicate_vertices()                       # a built-in filter
    V0 = ms.current_mesh().vertex_matrix().copy()
    F0 = ms.current_mesh().face_matrix().copy()
    mid = ms.current_mesh_id()
    ms.apply_coord_sketch_bend(reference=op.reference, target=op.target,
                               camera=op.camera.to_dict())      # ours
    U = ms.current_mesh().vertex_matrix()
    assert ms.current_mesh_id() == mid and ms.mesh_number() == 1  # in place, same layer
    assert np.array_equal(U, sketch_bend(V0, F0, op.camera, op.reference, op.target))
    assert np.any(U != V0)
    ms.apply_coord_laplacian_smoothing(stepsmoothnum=1)         # another built-in
    out = tmp_path / "cow_bent.ply"
    ms.save_current_mesh(str(out))
    back = pymeshlab.MeshSet()
    back.load_new_mesh(str(out))
    assert back.current_mesh().vertex_number() == len(V0)
    assert back.current_mesh().face_number() == len(F0)


def test_region_selection_and_quality():
    op = read_session(SESSION).operations[0]
    ms = cow_set()
    V0 = ms.current_mesh().vertex_matrix().copy()
    ms.compute_selection_sketch_region(reference=op.reference, camera=op.camera)
    m = ms.current_mesh()
    assert np.array_equal(m.vertex_matrix(), V0)
    sel = m.vertex_selection_array()
    q = m.vertex_scalar_array()
    assert 50 < sel.sum() < 300
    assert m.selected_face_number() > 0
    assert np.all((q >= 0) & (q <= 1))
    assert q[sel].max() > 0.9 and q[sel].min() < 0.2           # smoothed s (paper 5.4)


def test_session_filter_matches_command_line_core():
    s = read_session(SESSION)
    ms = cow_set()
    V0 = ms.current_mesh().vertex_matrix().copy()
    F0 = ms.current_mesh().face_matrix().copy()
    ms.apply_sketch_session(str(SESSION))
    op = s.operations[0]
    assert np.array_equal(ms.current_mesh().vertex_matrix(),
                          sketch_bend(V0, F0, op.camera, op.reference, op.target))


@pytest.mark.parametrize("kwargs,pattern", [
    (dict(reference=[[10, 10], [20, 12], [30, 15]], target=[[10, 10], [30, 30]]),
     "reference: no point of the stroke hits the model"),
    (dict(reference=[[325, 418]], target=[[10, 10], [30, 30]]),
     "reference: a stroke needs at least two distinct points"),
    (dict(reference=[[325, 418], [320, 516]], target=[[325, 418], [325, 418]]),
     "target: a stroke needs at least two distinct points"),
])
def test_bad_input_leaves_the_mesh_untouched(kwargs, pattern):
    op = read_session(SESSION).operations[0]
    ms = cow_set()
    V0 = ms.current_mesh().vertex_matrix().copy()
    with pytest.raises(pymeshlab.PyMeshLabException, match=pattern):
        ms.apply_coord_sketch_bend(camera=op.camera, **kwargs)
    assert np.array_equal(ms.current_mesh().vertex_matrix(), V0)
    assert ms.mesh_number() == 1


def test_bad_camera_and_session(tmp_path):
    ms = cow_set()
    V0 = ms.current_mesh().vertex_matrix().copy()
    with pytest.raises(sketchdeform.SketchFilterError, match="camera"):
        ms.apply_coord_sketch_bend(reference=[[0, 0], [5, 5]], target=[[0, 0], [5, 5]],
                                   camera={"width": 10, "height": 10,
                                           "intrinsic": [[0, 0, 0], [0, 0, 0], [0, 0, 1]],
                                           "extrinsic": np.eye(4).tolist()})
    bad = tmp_path / "bad.strokes.json"
    bad.write_text('{"format": "sketchdeform-strokes", "version": 1}')
    with pytest.raises(sketchdeform.SketchFilterError, match="mesh: required"):
        ms.apply_sketch_session(str(bad))
    assert np.array_equal(ms.current_mesh().vertex_matrix(), V0)


def test_empty_meshset():
    with pytest.raises(sketchdeform.SketchFilterError, match="no mesh"):
        pymeshlab.MeshSet().apply_sketch_session(str(SESSION))


def test_bend_filter_takes_cut_lines():
    from sketchdeform.sketch import run_operations
    s = read_session(STROKES / "cow_leg_foot.strokes.json")
    op = s.operations[0]
    ms = cow_set()
    V0 = ms.current_mesh().vertex_matrix().copy()
    F0 = ms.current_mesh().face_matrix().copy()
    ms.apply_coord_sketch_bend(reference=op.reference, target=op.target, camera=op.camera,
                               partition=[p.tolist() for p in op.partition])
    U, _ = run_operations(V0, F0, s.operations)[-1]
    assert np.array_equal(ms.current_mesh().vertex_matrix(), U)
    with pytest.raises(sketchdeform.SketchFilterError,
                       match=r"partition\[0\]: a cut line is exactly two"):
        ms.apply_coord_sketch_bend(reference=op.reference, target=op.target, camera=op.camera,
                                   partition=[[[1, 2], [3, 4], [5, 6]]])
    assert np.array_equal(ms.current_mesh().vertex_matrix(), U)
