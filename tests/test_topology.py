import numpy as np

from sketchdeform.builtin_meshes import cylinder
from sketchdeform.topology import components_without_edges, vertex_adjacency


def test_adjacency_is_the_edge_set():
    V, F = cylinder(0.1, 1.0, 8, 5)
    adj = vertex_adjacency(F, len(V))
    E = {tuple(sorted(e)) for f in F for e in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))}
    got = {(int(r), int(c)) for r, c in zip(adj.rows, adj.indices, strict=True) if r < c}
    assert got == E
    assert np.all(np.diff(adj.keys) > 0)


def test_adjacency_of_dirty_faces_is_the_edge_set():
    """Repeated and flipped faces, an edge with three faces, an unused vertex, int64 or int32
    faces, no faces: each row holds its neighbours once, sorted."""
    F = np.array([[0, 1, 2], [0, 1, 2], [0, 2, 1], [1, 2, 3], [1, 2, 4], [4, 5, 1]])
    for faces in (F, F.astype(np.int32)):
        adj = vertex_adjacency(faces, 7)
        E = {(int(a), int(b)) for f in F for a in f for b in f if a != b}
        got = {(int(r), int(c)) for r, c in zip(adj.rows, adj.indices, strict=True)}
        assert got == E and np.all(np.diff(adj.keys) > 0)
        assert adj.indptr.dtype == np.int64 and adj.indptr[-1] == len(adj.indices)
        assert adj.indptr[6] == adj.indptr[7]                      # vertex 6: no neighbours
    empty = vertex_adjacency(np.zeros((0, 3), dtype=np.int32), 3)
    assert np.array_equal(empty.indptr, [0, 0, 0, 0]) and len(empty.indices) == 0


def test_cutting_a_ring_of_edges_splits_the_cylinder():
    V, F = cylinder(0.1, 1.0, 8, 5, caps=False)
    adj = vertex_adjacency(F, len(V))
    assert len(np.unique(components_without_edges(adj, np.zeros((0, 2))))) == 1
    # Every edge between ring 1 and ring 2.
    ring = np.floor(V[:, 1] * 4 + 1e-9).astype(int)
    E = np.array([[a, b] for a in range(len(V)) for b in range(len(V))
                  if ring[a] == 1 and ring[b] == 2])
    lab = components_without_edges(adj, E)          # pairs that are not edges are ignored
    assert len(np.unique(lab)) == 2
    assert len(np.unique(lab[ring <= 1])) == 1 and len(np.unique(lab[ring >= 2])) == 1
    assert lab[0] != lab[-1]


def test_edges_faces_boundary_normals_diagonal():
    from sketchdeform.topology import (
        bbox_diagonal,
        edge_faces,
        face_normals,
        face_sides,
        has_boundary,
        unique_edges,
    )
    V, F = cylinder(0.1, 1.0, 8, 5)                 # closed (capped)
    E, slot = unique_edges(F)
    lo, hi = face_sides(F)
    assert np.array_equal(E[slot.ravel()], np.column_stack([lo, hi]))
    assert len(E) == len({tuple(e) for e in E.tolist()})
    assert not has_boundary(F) and has_boundary(F[1:])
    fa, fb = edge_faces(F, np.arange(len(F)), E, len(V))
    assert (fa >= 0).all() and (fb >= 0).all() and (fa != fb).all()   # two faces per edge
    for k in (0, len(E) // 2):
        for f in (fa[k], fb[k]):
            assert set(E[k]) <= set(F[f])
    N = face_normals(V, F)
    assert np.allclose(np.linalg.norm(N, axis=1), 1.0)
    c = V[F].mean(axis=1)
    assert (np.einsum("ij,ij->i", N, c - V.mean(axis=0)) > 0).all()   # outward
    assert np.array_equal(face_normals(V, np.array([[0, 0, 1]])), np.zeros((1, 3)))
    assert np.isclose(bbox_diagonal(V), np.sqrt(0.2 ** 2 * 2 + 1.0))


def test_find_gives_each_pairs_entry_or_minus_one():
    V, F = cylinder(0.1, 1.0, 8, 5)
    adj = vertex_adjacency(F, len(V))
    rng = np.random.default_rng(1)
    a, b = rng.integers(0, len(V), 500), rng.integers(0, len(V), 500)
    a[:100], b[:100] = adj.rows[:100], adj.indices[:100]          # some real edges
    pos = adj.find(a, b)
    edge = pos >= 0
    assert edge[:100].all() and np.array_equal(pos[:100], np.arange(100))
    assert np.array_equal(adj.rows[pos[edge]], a[edge])
    assert np.array_equal(adj.indices[pos[edge]], b[edge])
    keys = set(adj.keys.tolist())
    assert all((int(x) * len(V) + int(y) in keys) == e for x, y, e in zip(a, b, edge, strict=True))
    assert len(adj.find([], [])) == 0


def test_bounds_are_the_per_coordinate_extremes():
    """Blocked (long arrays, with a tail) or per column (short, strided): the same values."""
    from sketchdeform.topology import bounds
    rng = np.random.default_rng(3)
    for n in (1, 7, 4095, 4096, 5000, 100003):
        for V in (rng.normal(size=(n, 3)), rng.normal(size=(n, 2)),
                  rng.normal(size=(n, 4))[:, 1:]):
            lo, hi = bounds(V)
            assert np.array_equal(lo, [V[:, k].min() for k in range(V.shape[1])])
            assert np.array_equal(hi, [V[:, k].max() for k in range(V.shape[1])])
