"""Smoothing of deformation parameters (paper 5.4)."""
import numpy as np
import pytest

from helpers import STROKES, diag, screen_distance
from sketchdeform.meshio import load_mesh
from sketchdeform.refinement import unique_edges
from sketchdeform.render import face_normals
from sketchdeform.session import read_session
from sketchdeform.sketch import sketch_bend_precomputation, sketch_bend_solve
from sketchdeform.smoothing import smoothing_precomputation, smoothing_solve
from sketchdeform.topology import vertex_adjacency


def mean_normal_angle(U, F, mask, reduce=np.mean):
    """Jaggedness: mean (or ``reduce``) angle in degrees between the normals of neighbouring
    faces whose vertices are all in ``mask``."""
    N = face_normals(U, F)
    _, slot = unique_edges(F)
    fid = np.repeat(np.arange(len(F)), 3)
    order = np.argsort(slot.ravel(), kind="stable")
    e, fid = slot.ravel()[order], fid[order]
    same = e[1:] == e[:-1]
    f1, f2 = fid[:-1][same], fid[1:][same]
    m = mask[F[f1]].all(axis=1) & mask[F[f2]].all(axis=1)
    c = np.clip((N[f1[m]] * N[f2[m]]).sum(axis=1), -1, 1)
    return float(reduce(np.degrees(np.arccos(c))))


@pytest.mark.parametrize("method", ["cg", "lu"])
def test_solvers_agree_and_keep_constants(cyl, method):
    V, F = cyl
    adj = vertex_adjacency(F, len(V))
    free = np.flatnonzero((V[:, 1] > 0.2) & (V[:, 1] < 0.8))
    data = smoothing_precomputation(V, adj, free, method=method)
    assert len(data.ring) > 0
    # a constant with the same constant on the ring is a fixed point
    c = smoothing_solve(data, np.full(len(free), 0.7), np.full(len(data.ring), 0.7))
    assert np.abs(c - 0.7).max() < 1e-5
    # zeros stay exactly zero (a target equal to the reference changes nothing)
    assert np.array_equal(smoothing_solve(data, np.zeros(len(free)), np.zeros(len(data.ring))),
                          np.zeros(len(free)))
    # noise is damped, and both solvers give the same answer
    rng = np.random.default_rng(0)
    u = rng.standard_normal(len(free))
    x = smoothing_solve(data, u, np.zeros(len(data.ring)))
    assert x.std() < 0.5 * u.std()
    other = smoothing_precomputation(V, adj, free, method="lu" if method == "cg" else "cg")
    assert np.abs(x - smoothing_solve(other, u, np.zeros(len(data.ring)))).max() < 1e-4


def test_inputs_are_not_modified(cyl):
    V, F = cyl
    V0 = V.copy()
    adj = vertex_adjacency(F, len(V))
    free = np.flatnonzero(V[:, 1] > 0.5)
    data = smoothing_precomputation(V, adj, free)
    u = np.linspace(0, 1, len(free))
    u0 = u.copy()
    smoothing_solve(data, u, np.zeros(len(data.ring)))
    assert np.array_equal(u, u0) and np.array_equal(V, V0)


def test_bad_options_are_named(cyl):
    V, F = cyl
    adj = vertex_adjacency(F, len(V))
    with pytest.raises(ValueError, match="ratio"):
        smoothing_precomputation(V, adj, np.arange(10), ratio=0)
    with pytest.raises(ValueError, match="method"):
        smoothing_precomputation(V, adj, np.arange(10), method="qr")


def tremor_case():
    s = read_session(STROKES / "cylinder_tremor_raw.strokes.json")
    V, F = load_mesh(s.mesh_path())
    return V, F, s.operations[0]


def clean_target(op):
    """The tremor session's target without the tremor: the quarter arc it was drawn from."""
    a = np.radians(np.linspace(180, 270, 90))
    return np.column_stack([472 + 172 * np.cos(a), 450 + 172 * np.sin(a)])


def test_smoothing_removes_tremor_and_leaves_a_clean_bend_alone():
    V, F, op = tremor_case()
    out = {}
    for smooth in (False, True):
        pre = sketch_bend_precomputation(V, F, op.camera, op.reference, smooth=smooth)
        reg = pre.region.labels == 1
        out[smooth] = (sketch_bend_solve(pre, clean_target(op)), sketch_bend_solve(pre, op.target),
                       reg)
    (clean0, noisy0, reg), (clean1, noisy1, _) = out[False], out[True]
    rest = mean_normal_angle(V, F, reg)
    j_clean0, j_noisy0 = mean_normal_angle(clean0, F, reg), mean_normal_angle(noisy0, F, reg)
    j_clean1, j_noisy1 = mean_normal_angle(clean1, F, reg), mean_normal_angle(noisy1, F, reg)
    assert j_noisy0 > 2.5 * j_clean0                   # the tremor shows without smoothing
    assert j_noisy1 < 1.5 * j_clean0                   # smoothing brings it near the clean bend
    assert abs(j_clean1 - j_clean0) < 0.1 * j_clean0   # and leaves a clean bend's surface alone
    assert j_clean0 > rest
    assert np.abs(clean1 - clean0).max() < 0.02 * diag(V)


def test_smoothed_twist_keeps_axis_distances(cow):
    from sketchdeform.sketch import sketch_axis_precomputation
    from sketchdeform.twist import twist_solve
    V, F = cow
    op = read_session(STROKES / "cow_neck_twist.strokes.json").operations[0]
    data = sketch_axis_precomputation(V, F, op.camera, op.reference, smooth=True).data
    U = twist_solve(data, np.radians(op.angle))
    r0 = np.linalg.norm(V[data.idx] - data.anchors, axis=1)
    r1 = np.linalg.norm(U[data.idx] - data.anchors, axis=1)
    assert np.abs(r1 - r0).max() <= 1e-12 * diag(V)
    static = data.region.labels == 0
    assert np.array_equal(U[static], V[static])
    assert np.array_equal(twist_solve(data, 0.0), V)


def tremor_residual(V, F, op):
    """The share of a tremor's excess jaggedness that smoothing leaves: (smoothed tremor -
    clean) / (raw tremor - clean), each the mean neighbour-normal angle in the region."""
    j = {}
    for smooth in (False, True):
        pre = sketch_bend_precomputation(V, F, op.camera, op.reference, smooth=smooth)
        reg = pre.region.labels == 1
        j[smooth] = (mean_normal_angle(sketch_bend_solve(pre, clean_target(op)), F, reg),
                     mean_normal_angle(sketch_bend_solve(pre, op.target), F, reg))
    return (j[True][1] - j[True][0]) / (j[False][1] - j[False][0])


@pytest.mark.parametrize("columns,rows", [(16, 33), (48, 97), (128, 257)],
                         ids=["530", "4.7k", "33k"])
def test_the_same_tremor_is_smoothed_alike_at_every_resolution(columns, rows):
    """Same strokes, one shape at three resolutions: smoothing leaves at most 20 % of the
    tremor's excess jaggedness (the curves are low-passed by a length in pixels, which no
    mesh resolution changes)."""
    from sketchdeform.builtin_meshes import cylinder
    _, _, op = tremor_case()
    V, F = cylinder(0.1, 1.0, columns, rows)
    assert tremor_residual(V, F, op) <= 0.20


def test_the_papers_smoothing_alone_is_kept_as_an_option(monkeypatch):
    """``tolerances.CURVE_SMOOTHING_PX = JOINT_PX = BEND_RADII = 0`` and no joint relaxation
    (``RELAX_RINGS = ()``): the paper's weights alone, whose reach is a few rings, so a finer
    mesh keeps more of the tremor (why the curves are low-passed too)."""
    from sketchdeform import tolerances
    from sketchdeform.builtin_meshes import cylinder
    _, _, op = tremor_case()
    coarse, fine = cylinder(0.1, 1.0, 16, 33), cylinder(0.1, 1.0, 128, 257)
    for k in ("CURVE_SMOOTHING_PX", "JOINT_PX", "BEND_RADII"):       # the paper's alone
        monkeypatch.setattr(tolerances, k, 0.0)
    monkeypatch.setattr(tolerances, "RELAX_RINGS", ())
    paper = tremor_residual(*coarse, op), tremor_residual(*fine, op)
    assert paper[1] > 2 * paper[0] and paper[1] > 0.3
    monkeypatch.undo()
    assert tremor_residual(*fine, op) < 0.5 * paper[1]


def test_the_drag_basis_is_exact_for_a_spline_through_its_nodes(cow):
    """The basis (``smoothing.drag_basis``) reproduces the exact smoothing of any field that
    is the cubic spline through its nodes, with any values at the rigid parts."""
    from scipy.interpolate import make_interp_spline

    from sketchdeform.smoothing import drag_basis
    V, F = cow
    op = read_session(STROKES / "cow_leg.strokes.json").operations[0]
    d = sketch_bend_precomputation(V, F, op.camera, op.reference).data
    basis = drag_basis(d, d.joint)
    assert basis is d.basis and drag_basis(d) is basis            # built once, kept
    rng = np.random.default_rng(3)
    vals, rig = rng.normal(size=len(basis.nodes)), rng.normal(size=len(d.s_rigid))
    f = make_interp_spline(basis.nodes, vals, k=3)(d.s)
    exact = f.copy()
    exact[d.free] = smoothing_solve(d.smoothing, f[d.free], d.ring(rig, f))
    got = basis.smoothed(f, np.concatenate([vals, rig]))
    assert np.abs(got - exact).max() <= 1e-5 * np.abs(exact).max()
    assert not np.allclose(exact, f)                         # the smoothing did something


def test_the_drag_basis_is_the_same_in_any_block_of_rows(cow, monkeypatch):
    """The basis's splines evaluated a few rows at a time (``smoothing._BASIS_ROWS``) give the
    same bits, through one factorization and through a CG solve per column, and so do the
    CG's columns taken out of the basis one or a few at a time (``_BASIS_GROUP``); the two
    solvers agree."""
    from sketchdeform import smoothing
    V, F = cow
    op = read_session(STROKES / "cow_leg.strokes.json").operations[0]
    d = sketch_bend_precomputation(V, F, op.camera, op.reference).data
    nodes = np.linspace(0.0, 1.0, 12)

    def basis():
        return smoothing.smoothing_basis(d.smoothing, d.ring, d.s, d.free, len(d.s_rigid),
                                         nodes).M
    got = {}
    lu_default, rows_default = smoothing._BASIS_LU_ROWS, smoothing._BASIS_ROWS
    assert 37 < len(d.free) < lu_default
    for lu_rows in (lu_default, 0):
        for rows in (rows_default, 37):
            monkeypatch.setattr(smoothing, "_BASIS_LU_ROWS", lu_rows)
            monkeypatch.setattr(smoothing, "_BASIS_ROWS", rows)
            got[lu_rows > 0, rows] = basis()
    lu, cg = got[True, rows_default], got[False, rows_default]
    assert np.array_equal(lu, got[True, 37]) and np.array_equal(cg, got[False, 37])
    monkeypatch.setattr(smoothing, "_BASIS_ROWS", rows_default)
    for group in (1, 5):                # the CG's columns taken out of M a few at a time
        monkeypatch.setattr(smoothing, "_BASIS_GROUP", group)
        assert np.array_equal(basis(), cg)
    assert np.abs(lu).max() > 1e-3 and np.abs(cg - lu).max() < 1e-4 * np.abs(lu).max()


def test_the_drag_basis_solves_to_its_own_tolerance(cow, monkeypatch):
    """The basis's CG solves (``_BASIS_LU_ROWS`` 0: a scan's region) stop at
    ``DRAG_BASIS_CG_RTOL``, in fewer steps than at the release's ``SMOOTHING_CG_RTOL``, and a
    drag through that basis is as close to the exact bend (solved at the release's
    tolerance) as through one solved to it, within a thousandth of a pixel."""
    from sketchdeform import smoothing
    from sketchdeform import tolerances as tol
    from sketchdeform.bend import bend_solve, drag_solve
    from sketchdeform.sketch import target_of
    V, F = cow
    op = read_session(STROKES / "cow_leg.strokes.json").operations[0]
    pre = sketch_bend_precomputation(V, F, op.camera, op.reference)
    T = target_of(pre, op.target)
    exact = bend_solve(pre.data, T)
    monkeypatch.setattr(smoothing, "_BASIS_LU_ROWS", 0)
    steps = []
    real = smoothing._product_into
    monkeypatch.setattr(smoothing, "_product_into",
                        lambda *a: steps.__setitem__(-1, steps[-1] + 1) or real(*a))
    assert tol.DRAG_BASIS_CG_RTOL > tol.SMOOTHING_CG_RTOL
    errors = []
    for rtol in (tol.SMOOTHING_CG_RTOL, tol.DRAG_BASIS_CG_RTOL):
        monkeypatch.setattr(tol, "DRAG_BASIS_CG_RTOL", rtol)
        pre.data.basis = None
        steps.append(0)
        smoothing.drag_basis(pre.data, pre.data.joint)
        errors.append(screen_distance(op.camera, exact, drag_solve(pre.data, T)))
    assert steps[1] < 0.8 * steps[0]
    assert 0 < errors[1] < 0.1 and abs(errors[1] - errors[0]) < 0.01 * errors[0] + 1e-3


def test_a_drag_previews_within_a_fraction_of_a_pixel(cow):
    """A live drag's bend and twist through the basis are within 0.1 px of the exact ones
    (which the release applies); static vertices stay bitwise, an identity target changes
    nothing, and without a basis the drag is the exact solve."""
    from sketchdeform.bend import bend_solve, drag_solve
    from sketchdeform.sketch import sketch_axis_precomputation, target_of
    from sketchdeform.smoothing import drag_basis
    from sketchdeform.twist import twist_solve
    V, F = cow
    op = read_session(STROKES / "cow_leg.strokes.json").operations[0]
    pre = sketch_bend_precomputation(V, F, op.camera, op.reference)
    T = target_of(pre, op.target)
    assert np.array_equal(drag_solve(pre.data, T), bend_solve(pre.data, T))   # no basis yet
    drag_basis(pre.data, pre.data.joint)
    exact, fast = bend_solve(pre.data, T), drag_solve(pre.data, T)
    static = pre.region.labels == 0
    assert np.array_equal(fast[static], V[static])
    assert 0 < screen_distance(op.camera, exact, fast) < 0.1
    assert screen_distance(op.camera, exact, V) > 20                      # the leg did move
    assert np.array_equal(drag_solve(pre.data, pre.C), V)         # the reference as target

    tw = read_session(STROKES / "cow_neck_twist.strokes.json").operations[0]
    data = sketch_axis_precomputation(V, F, tw.camera, tw.reference, smooth=True).data
    drag_basis(data)
    a = np.radians(tw.angle)
    exact, fast = twist_solve(data, a), twist_solve(data, a, drag=True)
    assert 0 < screen_distance(tw.camera, exact, fast) < 0.1
    assert screen_distance(tw.camera, exact, V) > 5
    assert np.array_equal(twist_solve(data, 0.0, drag=True), V)


def test_the_system_built_in_blocks_is_the_sparse_formula(cow, monkeypatch):
    """A = D + W_c - W_FF and B = W_FB, written block by block in CSR, are bitwise the
    arrays scipy's ``sp.diags(d + wc) - W`` gives, for any block size."""
    import scipy.sparse as sp

    import sketchdeform.smoothing as S
    V, F = cow
    adj = vertex_adjacency(F, len(V))
    free = np.sort(np.random.default_rng(2).choice(len(V), len(V) // 2, replace=False))
    one = S.smoothing_precomputation(V, adj, free)
    monkeypatch.setattr(S, "_BLOCK_ROWS", 97)
    monkeypatch.setattr(S, "_LONG_BLOCK", 89)
    got = S.smoothing_precomputation(V, adj, free)
    # The formula, from the edge weights 1 / |v_i - v_j|.
    rows = np.repeat(np.arange(len(free)), np.diff(adj.indptr)[free])
    cols = np.concatenate([adj.indices[adj.indptr[i]:adj.indptr[i + 1]] for i in free])
    w = 1.0 / np.linalg.norm(V[free[rows]] - V[cols], axis=1)
    d = np.bincount(rows, weights=w, minlength=len(free))
    local = np.full(len(V), -1)
    local[free] = np.arange(len(free))
    inside = local[cols] >= 0
    W = sp.csr_matrix((w[inside], (rows[inside], local[cols[inside]])),
                      shape=(len(free),) * 2)
    A = (sp.diags(d + d / 10.0, format="csr") - W).tocsr()
    for sm in (one, got):
        assert np.array_equal(sm.A.indptr, A.indptr) and np.array_equal(sm.A.indices, A.indices)
        assert np.allclose(sm.A.data, A.data, rtol=1e-15, atol=0)
        assert np.array_equal(sm.ring, np.unique(cols[~inside]))
    for k in ("indptr", "indices", "data"):
        assert np.array_equal(getattr(one.A, k), getattr(got.A, k))
        assert np.array_equal(getattr(one.B, k), getattr(got.B, k))


@pytest.mark.parametrize("split", [False, True])
def test_the_conjugate_gradient_is_scipys_bitwise(cow, monkeypatch, split):
    """``conjugate_gradient`` (work arrays made once; a large system's products and steps
    split by rows over the workers, its steps in blocks) takes scipy's ``cg`` steps exactly:
    the same x bitwise, for a warm and a zero start, a zero right-hand side, however the rows
    are split, and under the stroke's tolerance as under a tight one (many iterations)."""
    import scipy.sparse.linalg as spla

    import sketchdeform.parallel as P
    import sketchdeform.smoothing as S
    V, F = cow
    adj = vertex_adjacency(F, len(V))
    free = np.sort(np.random.default_rng(3).choice(len(V), 2 * len(V) // 3, replace=False))
    sm = smoothing_precomputation(V, adj, free, method="cg")
    if split:
        monkeypatch.setattr(S, "_PARALLEL_ROWS", 1)
        monkeypatch.setattr(S, "_CG_BLOCK", 97)
        monkeypatch.setattr(P, "WORKERS", 3)
    rng = np.random.default_rng(4)
    b = rng.normal(size=len(free))
    for x0 in (rng.normal(size=len(free)), np.zeros(len(free))):
        for rtol in (1e-6, 1e-13):
            want, info = spla.cg(sm.A, b, x0=x0.copy(), rtol=rtol, atol=0.0, M=sm.jacobi)
            got = S.conjugate_gradient(sm, b, x0, rtol)
            assert info == 0 and np.array_equal(got, want)
            assert not np.array_equal(got, x0)
    zero = np.zeros(len(free))
    assert np.array_equal(S.conjugate_gradient(sm, zero, b, 1e-6), zero)


def test_a_degenerate_face_on_the_free_vertices_gives_the_exact_system():
    """A face (i, i, j) used to put a self-loop into the adjacency; its row's last slot of the
    smoothing system was then never written (memory left as it was: NaN parameters and a
    crash in the matrix product, found by the property tests). Now the system is the one of
    the same faces without it, entry for entry."""
    from sketchdeform.builtin_meshes import cylinder
    from sketchdeform.smoothing import smoothing_precomputation
    from sketchdeform.topology import vertex_adjacency
    V, F = cylinder(0.1, 1.0, 8, 5)
    free = np.arange(8, 32)
    clean = smoothing_precomputation(V, vertex_adjacency(F, len(V)), free)
    dirty = np.vstack([F, [[free[3], free[3], free[4]]]])
    got = smoothing_precomputation(V, vertex_adjacency(dirty, len(V)), free)
    assert np.array_equal(got.A.toarray(), clean.A.toarray())
    assert np.array_equal(got.B.toarray(), clean.B.toarray())


def test_the_conjugate_gradient_resolves_every_row_where_a_few_weigh_far_more():
    """Two edges near the length floor make their rows weigh 1e9 times the others': scipy's
    test alone (the residual's norm) stops with the other rows unresolved; the row guard
    (``tolerances.SMOOTHING_CG_ROW_FACTOR``) holds every row of x within its bound of the
    exact solution, and a well-weighed system stops where scipy's does."""
    import scipy.sparse.linalg as spla

    from sketchdeform import smoothing, tolerances
    from sketchdeform.builtin_meshes import cylinder
    V, F = cylinder(0.1, 1.0, 48, 200)
    adj = vertex_adjacency(F, len(V))
    free = np.arange(48, len(V) - 48)
    well = smoothing_precomputation(V, adj, free, method="cg")
    W = V.copy()
    for i in (60, 5000):                            # a neighbour 1e-11 of the diagonal away
        j = adj.indices[adj.indptr[i]]
        W[i] = W[j] + 1e-11 * (W[i] - W[j]) / np.linalg.norm(W[i] - W[j])
    heavy = smoothing_precomputation(W, adj, free, method="cg")
    rng = np.random.default_rng(1)
    x_true = np.sin(np.linspace(0, 6, len(free))) + 0.1 * rng.normal(size=len(free))
    for sm, weighed in ((well, True), (heavy, False)):
        b = sm.A @ x_true
        x0 = np.zeros(len(free))
        exact = spla.spsolve(sm.A.tocsc(), b)
        scipy_x, _ = spla.cg(sm.A, b, x0=x0.copy(), rtol=1e-6, atol=0.0, M=sm.jacobi)
        got = smoothing.conjugate_gradient(sm, b, x0, 1e-6)
        bound = (1 + tolerances.SMOOTHING_RATIO) * tolerances.SMOOTHING_CG_ROW_FACTOR * 1e-6 * \
            np.abs(sm.jacobi.diagonal() * b).max()
        assert np.abs(got - exact).max() <= bound
        if weighed:
            assert np.array_equal(got, scipy_x)
        else:
            assert np.abs(scipy_x - exact).max() > 100 * bound      # scipy's stops early


def test_the_diagonal_from_the_boxes_gives_the_same_system(cow):
    """A stroke on a kept adjacency reads the edge floor's scale from the chunk boxes (no pass
    over the mesh): with two region edges shorter than the floor, the system is the one built
    from the vertices' own diagonal, entry for entry, and so is the stroke's."""
    from sketchdeform.spatial import boxes_of
    V, F = cow
    V = V.copy()
    op = read_session(STROKES / "cow_leg.strokes.json").operations[0]
    adj = vertex_adjacency(F, len(V))
    idx = sketch_bend_precomputation(V, F, op.camera, op.reference).data.idx
    for i in idx[[len(idx) // 3, len(idx) // 2]]:   # a neighbour 1e-14 of the diagonal away
        j = adj.indices[adj.indptr[i]]
        V[i] = V[j] + 1e-14 * (V[i] - V[j]) / np.linalg.norm(V[i] - V[j])
    boxes = boxes_of(V, F, adj)
    assert boxes.diagonal() == diag(V)
    want = smoothing_precomputation(V, adj, idx)
    got = smoothing_precomputation(V, adj, idx, diagonal=boxes.diagonal())
    assert np.array_equal(got.A.toarray(), want.A.toarray())
    assert np.array_equal(got.B.toarray(), want.B.toarray())
    # another scale changes the two short edges' rows: the system does read it
    far = smoothing_precomputation(V, adj, idx, diagonal=1e6 * boxes.diagonal())
    assert not np.array_equal(far.A.toarray(), want.A.toarray())
    kept = sketch_bend_precomputation(V, F, op.camera, op.reference, adjacency=adj).data
    alone = sketch_bend_precomputation(V, F, op.camera, op.reference).data
    assert np.array_equal(kept.s, alone.s)
    assert np.array_equal(kept.smoothing.A.toarray(), alone.smoothing.A.toarray())
