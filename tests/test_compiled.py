"""The compiled kernels (``sketchdeform.compiled``) against their numpy references, bitwise,
and the fallback where the library is missing."""
import os
import warnings

import numpy as np
import pytest

from sketchdeform import compiled, topology
from sketchdeform.builtin_meshes import cylinder_with

LOADED = compiled.library() is not None
needs_kernels = pytest.mark.skipif(not LOADED and os.environ.get("CI") != "true",
                                   reason="the compiled kernels are not built here")


def _same_adjacency(a, b):
    return (a.n == b.n and np.array_equal(a.indptr, b.indptr) and a.indptr.dtype == b.indptr.dtype
            and np.array_equal(a.indices, b.indices) and a.indices.dtype == b.indices.dtype)


@needs_kernels
def test_the_kernels_are_built_with_the_package():
    """Where the package was built (CI: always), the kernels load and are this version."""
    lib = compiled.library()
    assert lib is not None and lib.sd_kernels_version() == compiled.VERSION


@needs_kernels
def test_the_adjacency_kernel_gives_the_numpy_arrays():
    """A generated mesh, random faces with repeats, flips and degenerate sides, unused
    vertices, int64 faces: the same CSR arrays, dtypes too."""
    rng = np.random.default_rng(5)
    V, F = cylinder_with(20_000)
    cases = [(F, len(V))]
    for n in (3, 10, 200):
        R = rng.integers(0, n, (3 * n, 3))
        cases += [(R, n + 4), (R.astype(np.int32), n)]
    cases.append((np.array([[0, 0, 1], [2, 3, 3], [1, 1, 1]]), 5))
    for faces, n in cases:
        assert compiled.vertex_adjacency_arrays(faces, n) is not None
        assert _same_adjacency(topology.vertex_adjacency(faces, n),
                               topology.vertex_adjacency_numpy(faces, n))


@needs_kernels
def test_a_face_index_out_of_range_is_left_to_the_numpy_path():
    """The kernel writes nothing out of bounds and hands the faces back (None): numpy's path
    then fails as it always did, an int64 index past int32 included (no wrap into range)."""
    for bad in ([[0, 1, 7]], [[0, 1, -1]], [[0, 1, 2**32 + 1]]):
        assert compiled.vertex_adjacency_arrays(np.array(bad, dtype=np.int64), 4) is None
    with pytest.raises(ValueError):
        topology.vertex_adjacency(np.array([[0, 1, 7]]), 4)


@needs_kernels
def test_the_radix_sort_is_numpys_stable_argsort():
    """Random keys of every width, many ties, sorted and reversed runs: the same order."""
    rng = np.random.default_rng(9)
    for n in (2, 3, 17, 1000, 70_000):
        for hi in (2, 256, 2**20, 2**40, 2**63 - 1):
            k = rng.integers(0, hi, n, dtype=np.int64)
            for keys in (k, np.sort(k), np.sort(k)[::-1], k.astype(np.uint64)):
                assert np.array_equal(compiled.stable_argsort(keys),
                                      np.argsort(keys, kind="stable"))
    small = rng.integers(0, 50, 5000).astype(np.int32)
    assert np.array_equal(compiled.stable_argsort(small), np.argsort(small, kind="stable"))
    negative = np.array([3, -1, 2, -1, 0])                   # numpy's own
    assert np.array_equal(compiled.stable_argsort(negative),
                          np.argsort(negative, kind="stable"))


def test_without_the_library_numpy_runs_and_one_warning_says_so(monkeypatch, tmp_path):
    """A library that is not there: one RuntimeWarning naming the fix, then numpy's results
    (the same as the kernels'), and no further warning; ``numpy`` turns them off quietly."""
    V, F = cylinder_with(3000)
    want = topology.vertex_adjacency_numpy(F, len(V))
    monkeypatch.setenv("SKETCHDEFORM_KERNELS", str(tmp_path / "missing.so"))
    with pytest.warns(RuntimeWarning, match="build-plugin"):
        got = topology.vertex_adjacency(F, len(V))
    assert _same_adjacency(got, want)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        topology.vertex_adjacency(F, len(V))
        assert topology.weld(V, F).merged == 0
        monkeypatch.setenv("SKETCHDEFORM_KERNELS", "numpy")
        assert compiled.library() is None
        assert _same_adjacency(topology.vertex_adjacency(F, len(V)), want)
    monkeypatch.delenv("SKETCHDEFORM_KERNELS")
    assert (compiled.library() is not None) == LOADED


@needs_kernels
def test_the_components_kernel_gives_scipys_labels():
    """Random symmetric graphs (isolated nodes, self-loops, repeated arcs), a mesh's
    adjacency, one node, int32 and int64 indices: scipy's labels and dtype, bitwise."""
    import scipy.sparse as sp
    rng = np.random.default_rng(7)
    V, F = cylinder_with(20_000)
    adj = topology.vertex_adjacency(F, len(V))
    graphs = [(adj.indptr, adj.indices, adj.n)]
    for n in (1, 2, 17, 300, 5000):
        m = int(rng.integers(0, 2 * n + 1))
        a, b = rng.integers(0, n, m), rng.integers(0, n, m)
        a, b = np.r_[a, b, 0], np.r_[b, a, 0]                      # a self-loop
        G = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)).tocsr()
        graphs.append((G.indptr.astype(np.int64), G.indices, n))
    for indptr, indices, n in graphs:
        for it in (np.int32, np.int64):
            ind = indices.astype(it)
            got = topology._components(indptr, ind, n)
            want = topology._components_scipy(indptr, ind, n)
            assert np.array_equal(got, want) and got.dtype == want.dtype
    assert int(topology._components(adj.indptr, adj.indices, adj.n).max()) == 0   # one piece


@needs_kernels
def test_the_smoothing_rows_kernel_gives_numpys_system(monkeypatch):
    """A band of a cylinder, a region of scattered vertices (rings everywhere), one vertex, a
    tiny edge under the floor: the system's A, B, ring and weights bitwise numpy's."""
    from sketchdeform.smoothing import smoothing_precomputation
    V, F = cylinder_with(30_000)
    V = V.copy()
    V[1] = V[0] + 1e-12                                          # under the edge floor
    adj = topology.vertex_adjacency(F, len(V))
    rng = np.random.default_rng(4)
    band = np.flatnonzero((V[:, 1] > 0.2) & (V[:, 1] < 0.7))
    scattered = np.unique(rng.integers(0, len(V), 4000))
    for free in (band, scattered, np.array([0]), np.arange(len(V))):
        for method in ("cg", "lu"):
            if method == "lu" and len(free) > 5000:
                continue
            got = smoothing_precomputation(V, adj, free, method=method)
            monkeypatch.setenv("SKETCHDEFORM_KERNELS", "numpy")
            want = smoothing_precomputation(V, adj, free, method=method)
            monkeypatch.delenv("SKETCHDEFORM_KERNELS")
            for M, W in ((got.A, want.A), (got.B, want.B)):
                assert M.shape == W.shape
                for k in ("data", "indices", "indptr"):
                    assert np.array_equal(getattr(M, k), getattr(W, k))
                    assert getattr(M, k).dtype == getattr(W, k).dtype
            assert np.array_equal(got.wc, want.wc) and np.array_equal(got.ring, want.ring)


@needs_kernels
def test_the_bend_drag_kernel_gives_numpys_positions(monkeypatch):
    """A bend's live drag on a cylinder, smoothing through the basis and off, several targets
    (the reference among them): the compiled region rows give numpy's positions bitwise."""
    from sketchdeform import parallel
    from sketchdeform.bend import drag_solve
    from sketchdeform.camera import Camera
    from sketchdeform.sketch import sketch_bend_precomputation, target_of
    V, F = cylinder_with(20_000)
    cam = Camera.look_at(800, 800, [0, 0.5, 3.0], [0, 0.5, 0], [0, 1, 0], 30.0)
    ref = cam.project(np.linspace([0, 0.1, 0.1], [0, 0.8, 0.1], 60))[0]
    adj = topology.vertex_adjacency(F, len(V))
    for smooth in (True, False):
        pre = sketch_bend_precomputation(V, F, cam, ref, adjacency=adj, smooth=smooth)
        if smooth:
            with parallel.blas_threads():
                pre.prepare_drag()
        for bend in (0.0, 0.4, 1.2):
            a = np.linspace(0, bend, len(ref))
            tgt = ref[0] + np.column_stack([np.cumsum(np.sin(a)), -np.cumsum(np.cos(a))]) * \
                (np.linalg.norm(ref[-1] - ref[0]) / len(ref))
            T = target_of(pre, ref if bend == 0 else tgt)
            got = drag_solve(pre.data, T)
            monkeypatch.setenv("SKETCHDEFORM_KERNELS", "numpy")
            want = drag_solve(pre.data, T)
            monkeypatch.delenv("SKETCHDEFORM_KERNELS")
            assert np.array_equal(got, want), (smooth, bend)
            assert bend > 0 or np.array_equal(got, pre.data.V)


@needs_kernels
def test_the_pair_dots_kernel_gives_the_numpy_dots_and_folds():
    """The joint relaxation's fold test (``relaxation.pair_dots``, ``folded_pairs``): a
    cylinder's pairs under noise, degenerate faces (zero normals) among them, int32 and
    int64 faces: the same bits, the same folded pairs."""
    from sketchdeform import relaxation
    rng = np.random.default_rng(2)
    V, F = cylinder_with(20_000)
    F = np.vstack([F, [[0, 0, 1], [5, 5, 5]]])
    for dtype in (np.int32, np.int64):
        Fd = np.ascontiguousarray(F, dtype=dtype)
        rel = relaxation.relaxation_precomputation(V, Fd, np.ones(len(V), bool))
        fa = np.concatenate([rel.fa, [len(rel.faces) - 1]])
        fb = np.concatenate([rel.fb, [0]])
        U = V + rng.normal(scale=0.02, size=V.shape)
        got = compiled.pair_dots(U, Fd, rel.faces, fa, fb)
        assert got is not None
        assert np.array_equal(got, relaxation.pair_dots_numpy(U, Fd, rel.faces, fa, fb))
        folded = relaxation.folded_pairs(rel, U)
        assert len(folded) and np.array_equal(folded, np.flatnonzero(relaxation.folds(rel, U)))


@needs_kernels
def test_the_region_faces_kernel_gives_the_numpy_faces_and_pairs():
    """A cylinder with part of it movable, all of it, random faces with edges of three faces
    and more and degenerate sides, int32 and int64: the same faces and pairs, in order."""
    from sketchdeform import relaxation
    rng = np.random.default_rng(4)
    V, F = cylinder_with(20_000)
    cases = [(F, len(V), V[:, 1] > 0.5), (F, len(V), np.ones(len(V), bool))]
    for n in (3, 12, 300):
        cases.append((rng.integers(0, n, (4 * n, 3)), n, rng.random(n) < 0.3))
    for faces_of, n, movable in cases:
        for dtype in (np.int32, np.int64):
            Fd = np.ascontiguousarray(faces_of, dtype=dtype)
            got = compiled.region_faces(Fd, n, movable)
            want = relaxation.region_faces_numpy(Fd, n, movable)
            assert got is not None and len(want[1])
            assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))


@needs_kernels
def test_the_crossing_kernel_gives_the_numpy_booleans():
    """The joint relaxation's crossing test (``quality.faces_crossing``): a cylinder under
    noise from slight (a few faces through faces) to heavy, random sets of faces that
    share faces and vertices, the whole mesh against itself (``self_intersecting_faces``),
    int32, int64 and Fortran-order faces, a long fan of cap faces among them: the same
    booleans as numpy's."""
    from sketchdeform import quality
    rng = np.random.default_rng(3)
    V, F = cylinder_with(20_000)
    every = np.arange(len(F))
    for scale in (0.002, 0.01, 0.04):
        U = V + rng.normal(scale=scale, size=V.shape)
        a = rng.choice(len(F), 3000, replace=False)
        b = np.concatenate([rng.choice(len(F), 8000, replace=False), a[:500]])
        for Fd in (F.astype(np.int32), F.astype(np.int64), np.asfortranarray(F)):
            got = compiled.faces_crossing(U, Fd, a, b)
            want = quality.faces_crossing_numpy(U, Fd, a, b)
            assert got is not None and got.dtype == bool
            assert np.array_equal(got, want) and want.any()
            assert scale > 0.03 or not want.all()
        if scale < 0.005:                    # (more noise: numpy's pairs of every face)
            assert np.array_equal(compiled.faces_crossing(U, F, every, every),
                                  quality.self_intersecting_faces(U, F))
    U[F[a[0], 0]] = np.nan                   # not finite: numpy's path answers
    assert compiled.faces_crossing(U, F, a, b) is None


@needs_kernels
def test_the_near_faces_kernel_gives_the_numpy_faces():
    """Faces whose boxes overlap a box (``relaxation.faces_near``): boxes inside the mesh,
    round all of it, outside it, one touching a face's box at a point; int32 and int64."""
    from sketchdeform import relaxation
    rng = np.random.default_rng(6)
    V, F = cylinder_with(20_000)
    U = V + rng.normal(scale=0.01, size=V.shape)
    corner = U[F[7]].max(axis=0)
    boxes = [(U.min(0) + 0.3 * (U.max(0) - U.min(0)), U.min(0) + 0.5 * (U.max(0) - U.min(0))),
             (U.min(0) - 1, U.max(0) + 1), (U.max(0) + 1, U.max(0) + 2), (corner, corner + 1)]
    for lo, hi in boxes:
        for Fd in (F.astype(np.int32), F.astype(np.int64)):
            got = compiled.faces_near(U, Fd, lo, hi)
            assert got is not None
            assert np.array_equal(got, relaxation.faces_near_numpy(U, Fd, lo, hi))
    assert 7 in compiled.faces_near(U, F, corner, corner + 1)


def _grid_graph(rng, w, h, big):
    """A w x h grid's arcs both ways with random capacities (some zero, some one way only),
    its left column tied to a source and its right one to a sink by ``big`` arcs."""
    import scipy.sparse as sp
    idx = np.arange(w * h).reshape(h, w)
    i = np.concatenate([idx[:, :-1].ravel(), idx[:-1, :].ravel()])
    j = np.concatenate([idx[:, 1:].ravel(), idx[1:, :].ravel()])
    c1 = rng.integers(0, 50, len(i))
    c2 = np.where(rng.random(len(i)) < 0.1, 0, rng.integers(0, 50, len(i)))
    S, T = w * h, w * h + 1
    rows = np.concatenate([i, j, np.full(h, S), idx[:, -1]])
    cols = np.concatenate([j, i, idx[:, 0], np.full(h, T)])
    caps = np.concatenate([c1, c2, np.full(2 * h, big)])
    return sp.csr_matrix((caps.astype(np.int32), (rows, cols)), shape=(w * h + 2,) * 2), S, T


@needs_kernels
def test_the_min_cut_kernel_gives_scipys_source_side():
    """Boykov and Kolmogorov's flow against scipy's Dinic: grids with one-way, zero and
    int32-maximum terminal arcs, random sparse graphs (repeated entries, self loops, no path
    at all, a sink tied to every node), and the fuzzy cut's band graph on a bent tube: the
    same set of nodes the source reaches in the residual graph (one set for every maximum
    flow)."""
    import scipy.sparse as sp

    from sketchdeform import cuts
    rng = np.random.default_rng(8)
    cases = [_grid_graph(rng, w, h, big) for w, h, big in
             ((2, 1, 5), (7, 5, 2**31 - 1), (40, 30, 2**31 - 1), (120, 60, 200))]
    for n, m in ((6, 4), (50, 200), (300, 900), (2000, 4000)):
        r, c = rng.integers(0, n, m), rng.integers(0, n, m)
        cap = rng.integers(0, 20, m).astype(np.int32)
        cases.append((sp.csr_matrix((cap, (r, c)), shape=(n, n)), 0, n - 1))
    n = 500
    r = np.concatenate([rng.integers(0, n, 2000), np.arange(n)])
    c = np.concatenate([rng.integers(0, n, 2000), np.full(n, n - 1)])
    cases.append((sp.csr_matrix((np.ones(len(r), np.int32), (r, c)), shape=(n, n)), 3, n - 1))
    sizes = []
    for C, S, T in cases:
        got = compiled.min_cut_source(C, S, T)
        want = cuts.min_cut_source_scipy(C, S, T)
        assert got is not None and got.dtype == bool and got.shape == (C.shape[0],)
        assert np.array_equal(got, want)
        sizes.append(int(want.sum()))
    assert min(sizes) == 1 and max(sizes) > 100       # a cut at the source and deep ones
    assert compiled.min_cut_source(C, S, S) is None   # a source that is the sink: refused


@needs_kernels
def test_the_fuzzy_cut_is_the_same_with_and_without_the_min_cut_kernel(monkeypatch):
    """The band graphs a fuzzy cut builds (a tube cut by tilted planes, a rough tube): the
    same cut, edge for edge, with the kernel as with scipy's flow."""
    from sketchdeform import cuts
    from sketchdeform.builtin_meshes import cylinder
    V, F = cylinder(0.1, 1.0, 64, 129)
    rough = V + np.random.default_rng(2).normal(scale=0.004, size=V.shape)
    graphs = []
    real = cuts.min_cut_source
    monkeypatch.setattr(cuts, "min_cut_source",
                        lambda C, s, t: graphs.append((C.copy(), s, t)) or real(C, s, t))
    for X in (V, rough):
        for tilt in (10, 25, 40):
            a = np.radians(tilt)
            n = np.array([0.0, np.cos(a), np.sin(a)])
            p = np.array([0.0, 0.5, 0.0])
            loops = cuts.plane_loops(X, F, p, n)
            lab = loops.nearest(p)
            fast = cuts.fuzzy_cut(X, F, loops, lab, p, n, 0.06)
            monkeypatch.setenv("SKETCHDEFORM_KERNELS", "numpy")
            ref = cuts.fuzzy_cut(X, F, loops, lab, p, n, 0.06)
            monkeypatch.delenv("SKETCHDEFORM_KERNELS")
            assert np.array_equal(fast.edges, ref.edges) and len(ref.edges)
    assert len(graphs) == 12 and min(C.shape[0] for C, _, _ in graphs) > 100
    for C, s, t in graphs:
        assert np.array_equal(compiled.min_cut_source(C, s, t), cuts.min_cut_source_scipy(C, s, t))


def _arc_rows(i, j, e):
    """The arcs (i, j, e) as sorted rows: a set, whatever their order."""
    rows = np.column_stack([i, j, np.asarray(e).reshape(-1, 2)]).astype(np.int64)
    return rows[np.lexsort(rows.T[::-1])]


@needs_kernels
def test_the_band_graph_kernel_gives_the_numpy_band_arcs_border_and_ring():
    """The fuzzy cut's band graph (``cuts.band_graph_numpy``): a ring of a cylinder with its
    loop's faces as seeds, the same with holes in the candidates (pieces not joined to the
    seeds left out), random faces with sides of three faces and more and degenerate sides,
    int32 and int64: the same band, border sides, other faces and ring, in order, and the
    same arcs (as a set: the kernel gives them in its own order)."""
    from sketchdeform import cuts
    rng = np.random.default_rng(9)
    V, F = cylinder_with(20_000)
    y = V[F].mean(axis=1)[:, 1]
    local = np.flatnonzero(np.abs(y - 0.5) < 0.08)
    slab = np.flatnonzero(np.abs(y - 0.5) < 0.05)
    seeds_of = np.flatnonzero(np.abs(y[slab] - 0.5) < 0.004)
    holed = np.sort(rng.choice(slab, len(slab) // 2, replace=False))
    cases = [(F, len(V), slab, seeds_of, local),
             (F, len(V), holed, np.arange(0, len(holed), 97), local)]
    for n in (4, 30, 400):
        Fr = rng.integers(0, n, (6 * n, 3))
        cand = np.sort(rng.choice(len(Fr), 3 * n, replace=False))
        cases.append((Fr, n, cand, rng.choice(len(cand), 2, replace=False),
                      np.arange(len(Fr))))
    sizes = []
    for faces_of, n, cand, seeds, loc in cases:
        for dtype in (np.int32, np.int64):
            Fd = np.ascontiguousarray(faces_of, dtype=dtype)
            got = compiled.band_graph(Fd, n, cand, seeds, loc)
            want = cuts.band_graph_numpy(Fd, n, cand, seeds, loc)
            assert got is not None
            band, i, j, e, bf, other, ring = got
            wband, wi, wj, we, wbf, wother, wring = want
            for g, w in ((band, wband), (bf, wbf), (other, wother), (ring, wring)):
                assert np.array_equal(g, w)
            assert np.array_equal(_arc_rows(i, j, e), _arc_rows(wi, wj, we))
            sizes.append((len(wband), len(cand), int((wother >= 0).sum())))
    assert sizes[0][0] == sizes[0][1] and sizes[0][2] > 100          # the whole ring, bordered
    assert 0 < sizes[2][0] < sizes[2][1]                              # pieces left out


@needs_kernels
def test_the_patch_components_kernel_gives_the_numpy_labels():
    """The pieces a stroke's cuts leave, through the patches (``topology.
    _components_of_patches_numpy``): a cylinder cut round by a plane's crossing edges (two
    pieces) and at random (pairs that are no edges, repeats, both directions, none at all),
    patches of 5 and 64 vertices, the arrays as int32 and as int64: the same labels."""
    from sketchdeform.spatial import morton_order
    rng = np.random.default_rng(10)
    V, F = cylinder_with(20_000)
    adj = topology.vertex_adjacency(F, len(V))
    rows = np.repeat(np.arange(adj.n), np.diff(adj.indptr))
    up = V[:, 1] > 0.5
    ring = np.flatnonzero(up[rows] != up[adj.indices])
    cuts = [np.column_stack([rows[ring], adj.indices[ring]]), np.zeros((0, 2), np.int64)]
    for p in (0.01, 0.3):
        pick = rng.random(len(rows)) < p
        E = np.column_stack([rows[pick], adj.indices[pick]])
        cuts.append(np.vstack([E, E[::-1, ::-1], rng.integers(0, adj.n, (5, 2))]))
    counts = []
    for size in (5, 64):
        pt = topology.vertex_patches(adj, morton_order(V), size)
        for E in cuts:
            want = topology._components_of_patches_numpy(adj, pt, E)
            for it in (np.int32, np.int64):
                got = compiled.patch_components(
                    adj.indptr, adj.indices.astype(it), pt.of.astype(it),
                    pt.members.astype(it), pt.position.astype(it), pt.start,
                    pt.edges.astype(it), E)
                assert got is not None and got.dtype == want.dtype
                assert np.array_equal(got, want)
            counts.append(int(want.max()) + 1)
    assert counts[0] == 2 and counts[1] == 1 and max(counts) > 100
