"""Adaptive refinement (paper 5.5)."""
import numpy as np
import pymeshlab
from test_smoothing import mean_normal_angle

from helpers import STROKES
from sketchdeform.meshio import load_mesh
from sketchdeform.refinement import refined_mesh
from sketchdeform.session import read_session
from sketchdeform.sketch import (
    bend_target,
    refined_bend,
    run_operations,
    sketch_bend_precomputation,
)
from sketchdeform.topology import unique_edges


def topology(F, n):
    """(min and max faces per edge, every directed edge once, Euler characteristic, boundary
    edges)."""
    E, slot = unique_edges(F)
    per_edge = np.bincount(slot.ravel(), minlength=len(E))
    a, b = F.ravel(), F[:, [1, 2, 0]].ravel()
    key = a.astype(np.int64) * n + b
    used = np.unique(F)
    return (per_edge.min(), per_edge.max(), len(np.unique(key)) == len(key),
            len(used) - len(E) + len(F), int((per_edge == 1).sum()))


def boundary_loops(F):
    E, slot = unique_edges(F)
    per_edge = np.bincount(slot.ravel(), minlength=len(E))
    B = E[per_edge == 1]
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components
    n = int(F.max()) + 1
    G = sp.coo_matrix((np.ones(len(B)), (B[:, 0], B[:, 1])), shape=(n, n))
    lab = connected_components(G, directed=False)[1]
    return len(np.unique(lab[np.unique(B)]))


def strip(nx=8, ny=3):
    """An open grid strip in the xy-plane (one boundary loop)."""
    x, y = np.meshgrid(np.linspace(0, 1, nx), np.linspace(0, 0.3, ny))
    V = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    i = np.arange(nx - 1)[None, :] + nx * np.arange(ny - 1)[:, None]
    i = i.ravel()
    F = np.vstack([np.column_stack([i, i + 1, i + nx + 1]),
                   np.column_stack([i, i + nx + 1, i + nx])])
    return V, F


def roll(X, Q):
    """Roll the strip around a cylinder of radius 0.2 (a bend at every x), Q unused."""
    a = X[:, 0] / 0.2 * 0.8
    return np.column_stack([0.2 * np.sin(a), X[:, 1], 0.2 * (1 - np.cos(a))])


def test_strip_refines_where_it_bends_keeps_boundary_and_inputs():
    V, F = strip()
    U = roll(V, None)
    P = V[:, :1].copy()
    region = V[:, 0] < 0.6                       # the far part may not split
    V0, F0 = V.copy(), F.copy()
    r = refined_mesh(V, F, U, P, region, roll)
    assert np.array_equal(V, V0) and np.array_equal(F, F0)
    assert len(r.F) > len(F)
    assert np.array_equal(r.U[:len(V)], U) and np.array_equal(r.V[:len(V)], V)
    new = np.arange(len(V), len(r.V))
    assert np.allclose(r.U[new], roll(r.V[new], None), atol=1e-12)   # deformed like the rest
    assert np.all(r.V[new, 0] < 0.6)             # every new vertex inside the region
    mn, mx, oriented, chi, _ = topology(r.F, len(r.V))
    assert (mn, mx, oriented) == (1, 2, True)
    assert chi == topology(F, len(V))[3] == 1
    assert boundary_loops(r.F) == boundary_loops(F) == 1
    # faces away from the region are untouched
    far = ~region[F].any(axis=1)
    kept = {tuple(f) for f in r.F.tolist()}
    assert all(tuple(f) in kept for f in F[far].tolist())


def test_flat_map_refines_nothing():
    V, F = strip()
    r = refined_mesh(V, F, V, V[:, :1], np.ones(len(V), bool), lambda X, Q: X)
    assert r.rounds == 0 and np.array_equal(r.F, F)


def test_stretch_splits_until_back_to_the_mesh_resolution():
    V, F = strip()
    def stretch(X, Q):                                        # x stretched 3 times
        return X * np.array([3.0, 1.0, 1.0])
    r = refined_mesh(V, F, stretch(V, None), V[:, :1], np.ones(len(V), bool), stretch)
    E, _ = unique_edges(r.F)
    dx = np.abs(r.U[E[:, 0], 0] - r.U[E[:, 1], 0])
    h = 1 / 7                                                      # the strip's x spacing
    assert dx.max() <= 1.5 * h + 1e-12
    assert topology(r.F, len(r.V))[:3] == (1, 2, True)


def coarse_case():
    s = read_session(STROKES / "cylinder_coarse_refine.strokes.json")
    V, F = load_mesh(s.mesh_path())
    return V, F, s.operations[0]


def test_coarse_cylinder_u_bend():
    V, F, op = coarse_case()
    pre = sketch_bend_precomputation(V, F, op.camera, op.reference)
    T = bend_target(pre, op.target)
    U, r = refined_bend(pre, F, T)
    reg = pre.region.labels == 1
    added = len(r.F) - len(F)
    assert added > 100
    mn, mx, oriented, chi, nb = topology(r.F, len(r.V))
    assert (mn, mx, oriented, nb) == (2, 2, True, 0) and chi == 2     # closed, genus 0
    # the region's surface is smoother: the largest and the mean angle between the normals of
    # neighbouring faces drop
    U0 = r.U[:len(V)]
    for reduce, factor in ((np.max, 0.8), (np.mean, 0.6)):
        before = mean_normal_angle(U0, F, reg, reduce)
        after = mean_normal_angle(r.U, r.F, r.region, reduce)
        assert after < factor * before, (reduce.__name__, before, after)
    # static and rigid vertices did not move and got no new neighbours' faces
    out = ~reg
    assert np.array_equal(r.U[:len(V)][out], U0[out])
    far = ~reg[F].any(axis=1)
    kept = {tuple(f) for f in r.F.tolist()}
    assert all(tuple(f) in kept for f in F[far].tolist())


def test_refine_through_sessions_and_filter():
    V, F, op = coarse_case()
    s = read_session(STROKES / "cylinder_coarse_refine.strokes.json")
    U, F2 = run_operations(V, F, s.operations)[-1]
    assert len(F2) > len(F) and len(U) > len(V)
    import sketchdeform  # noqa: F401  (binds the filters)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(V, F.astype(np.int32)), "coarse")
    ms.apply_coord_sketch_bend(reference=op.reference, target=op.target,
                               camera=op.camera.to_dict(), refine=True)
    m = ms.current_mesh()
    assert m.label() == "coarse" and ms.mesh_number() == 1
    assert np.array_equal(m.face_matrix(), F2)
    assert np.allclose(m.vertex_matrix(), U, atol=1e-12)


def test_a_wild_refined_bend_stays_bounded(monkeypatch):
    """A target far longer than the reference would double the faces round after round:
    refinement stops at REFINE_MAX_GROWTH times the faces (here 2: this bend wants 5.4),
    and the mesh stays manifold."""
    from sketchdeform import tolerances as tol
    from sketchdeform.operations import Bend
    from sketchdeform.sketch import apply_operation
    from sketchdeform.topology import unique_edges
    V, F, op = coarse_case()
    T = op.reference[0] + (op.reference - op.reference[0]) * 3.0
    monkeypatch.setattr(tol, "REFINE_MAX_GROWTH", 2)
    U, F2, _ = apply_operation(V, F, Bend(op.camera, op.reference, T, refine=True), "")
    assert len(F) < len(F2) <= tol.REFINE_MAX_GROWTH * len(F)
    _, slot = unique_edges(F2)
    assert np.all(np.bincount(slot.ravel()) <= 2) and np.isfinite(U).all()


def test_lineage_puts_every_corner_where_it_lies_in_its_input_face():
    """Each refined face's corners, as weights over its parent face's corners, give the rest
    positions the refinement made (to rounding: the weights are halves of halves, exact)."""
    V, F = strip()
    U = roll(V, None)
    r = refined_mesh(V, F, U, V[:, :1].copy(), V[:, 0] < 0.6, roll)
    lin = r.lineage
    assert len(lin.parent) == len(r.F) and lin.weights.shape == (len(r.F), 3, 3)
    X = np.einsum("fcj,fjk->fck", lin.weights, V[F[lin.parent]])
    assert np.allclose(X, r.V[r.F], rtol=0, atol=1e-15)
    assert np.array_equal(lin.weights.sum(axis=2), np.ones((len(r.F), 3)))
    assert (lin.weights >= 0).all()
    assert not lin.unchanged
    flat = refined_mesh(V, F, V, V[:, :1], np.ones(len(V), bool), lambda X, Q: X)
    assert flat.lineage.unchanged


def test_two_refinements_compose_back_to_the_first_input():
    V, F = strip()
    def stretch(X, Q):
        return X * np.array([3.0, 1.0, 1.0])
    r1 = refined_mesh(V, F, roll(V, None), V[:, :1], V[:, 0] < 0.6, roll)
    r2 = refined_mesh(r1.V, r1.F, stretch(r1.V, None), r1.V[:, :1], np.ones(len(r1.V), bool),
                      stretch)
    lin = r1.lineage.then(r2.lineage)
    X = np.einsum("fcj,fjk->fck", lin.weights, V[F[lin.parent]])
    assert np.allclose(X, r2.V[r2.F], rtol=0, atol=1e-15)


def test_a_split_seam_gets_a_new_vertex_per_side():
    """Two triangles whose shared edge is a seam (each side has its own copies of its ends):
    the midpoint of that edge becomes two vertices, one per side, at the same place; the
    input's vertices keep their count and order and each face its own side's copies."""
    from sketchdeform.refinement import on_input_vertices
    from sketchdeform.topology import weld
    V_in = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0], [0, 1, 0.0]])
    F_in = np.array([[0, 1, 2], [3, 5, 4]])          # 4, 5: the seam's copies of 1, 2
    w = weld(V_in, F_in)
    assert w.merged == 2
    def stretch(X, Q):
        return X * 3.0
    r = refined_mesh(w.V, w.F, stretch(w.V, None), w.V[:, :1], np.ones(len(w.V), bool),
                     stretch, max_rounds=1)
    U2, F2, origin = on_input_vertices(r.U, r.F, r.lineage, F_in, w.inverse)
    assert len(r.V) == 5                             # one split: the diagonal
    assert len(U2) == 6 + 2 and np.array_equal(U2[:6], stretch(V_in, None))
    assert np.array_equal(U2[6], U2[7]) and np.array_equal(U2[6], [1.5, 1.5, 0])
    side0 = {int(v) for f in np.flatnonzero(origin.lineage.parent == 0) for v in F2[f]}
    side1 = {int(v) for f in np.flatnonzero(origin.lineage.parent == 1) for v in F2[f]}
    assert side0 & side1 == set() and {0, 1, 2} <= side0 and {3, 4, 5} <= side1
    support = sorted(tuple(sorted(int(v) for v, w in zip(vs, ws, strict=True) if w > 0))
                     for vs, ws in zip(origin.vertex_from, origin.vertex_weights, strict=True))
    assert support == [(1, 2), (4, 5)]
    colours = np.arange(6.0)                          # per input vertex
    assert sorted(origin.vertex_values(colours)[6:].tolist()) == [1.5, 4.5]


def test_an_unwelded_refinement_is_its_own_input_numbering():
    """Without a seam, putting the result back on the input's vertices changes nothing."""
    from sketchdeform.refinement import on_input_vertices
    V, F, op = coarse_case()
    pre = sketch_bend_precomputation(V, F, op.camera, op.reference)
    r = pre.refined(F, op.target)
    U2, F2, origin = on_input_vertices(r.U, r.F, r.lineage, F, np.arange(len(V)))
    assert np.array_equal(U2, r.U) and np.array_equal(F2, r.F)
    assert np.allclose(origin.vertex_values(V), r.V, rtol=0, atol=1e-15)
