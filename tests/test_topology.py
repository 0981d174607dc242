import numpy as np

from sketchdeform import tolerances as tol
from sketchdeform import topology
from sketchdeform.builtin_meshes import cylinder
from sketchdeform.spatial import morton_order
from sketchdeform.topology import (
    components_without_edges,
    vertex_adjacency,
    vertex_patches,
    weld,
    weld_exact,
)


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
    degenerate = vertex_adjacency(np.array([[0, 0, 1], [2, 3, 3]]), 4)   # (i, i) is no edge
    got = {(int(r), int(c)) for r, c in zip(degenerate.rows, degenerate.indices, strict=True)}
    assert got == {(0, 1), (1, 0), (2, 3), (3, 2)}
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


def _whole_graph_components(F, n, E):
    """The components of the whole mesh's graph (the patches never asked for)."""
    return components_without_edges(vertex_adjacency(F, n), E)


def test_patches_are_connected_runs_of_the_order():
    V, F = cylinder(0.1, 1.0, 16, 20)
    adj = vertex_adjacency(F, len(V))
    for order in (None, morton_order(V), np.random.default_rng(0).permutation(len(V))):
        pt = vertex_patches(adj, order, size=13)
        cell = np.empty(len(V), dtype=np.int64)
        cell[np.arange(len(V)) if order is None else order] = np.arange(len(V)) // 13
        assert np.all(np.bincount(pt.of) > 0) and len(pt.start) == pt.count + 1
        assert np.array_equal(pt.members[pt.position], np.arange(len(V)))
        for k in range(pt.count):
            m = pt.members[pt.start[k]:pt.start[k + 1]]
            assert np.all(np.diff(m) > 0) and np.all(pt.of[m] == k)
            assert len(np.unique(cell[m])) == 1               # within one run of the order
            # connected through its own edges
            sub = {int(v) for v in m}
            seen, todo = {int(m[0])}, [int(m[0])]
            while todo:
                v = todo.pop()
                for w in adj.indices[adj.indptr[v]:adj.indptr[v + 1]]:
                    if int(w) in sub and int(w) not in seen:
                        seen.add(int(w))
                        todo.append(int(w))
            assert seen == sub
        rows = np.repeat(np.arange(len(V)), np.diff(adj.indptr))
        a, b = pt.of[rows], pt.of[adj.indices]
        want = np.unique(np.column_stack([a, b])[a < b], axis=0)
        assert np.array_equal(pt.edges, want)


def test_pieces_through_patches_are_the_whole_graphs(monkeypatch):
    """The same labels, bitwise, as the whole mesh's graph: random cuts (pairs that are no
    edges, repeats, both directions, vertices cut off alone), on a mesh of two pieces with
    an unused vertex, patches in the stored, a spatial and a random order, small and large."""
    V1, F1 = cylinder(0.1, 1.0, 12, 30)
    V2, F2 = cylinder(0.1, 1.0, 7, 9)
    n1 = len(V1)
    F = np.vstack([F1, F2 + n1 + 1])                  # vertex n1 is in no face
    n = n1 + 1 + len(V2)
    V = np.vstack([V1, [[5.0, 5.0, 5.0]], V2 + 1.0])
    adj0 = vertex_adjacency(F, n)
    rows = np.repeat(np.arange(n), np.diff(adj0.indptr))
    rng = np.random.default_rng(3)
    monkeypatch.setattr(tol, "PATCH_MIN_VERTICES", 0)
    for order in (None, morton_order(V), rng.permutation(n)):
        for size in (1, 5, 64, 10 ** 6):
            adj = vertex_adjacency(F, n)
            adj.work.patches = vertex_patches(adj, order, size)
            for _ in range(6):
                pick = rng.random(len(rows)) < rng.choice([0.02, 0.2, 0.6])
                E = np.column_stack([rows[pick], adj0.indices[pick]])
                E = np.vstack([E, E[::-1, ::-1], rng.integers(0, n, (5, 2)), [[n1, n1]]])
                v = rng.integers(0, n)                      # a vertex cut off alone
                ring = adj0.indices[adj0.indptr[v]:adj0.indptr[v + 1]]
                E = np.vstack([E, np.column_stack([np.full(len(ring), v), ring])])
                got = components_without_edges(adj, E)
                want = _whole_graph_components(F, n, E)
                assert got.dtype == want.dtype and np.array_equal(got, want)
            assert np.array_equal(components_without_edges(adj, np.zeros((0, 2))),
                                  _whole_graph_components(F, n, np.zeros((0, 2))))


def test_patches_come_with_a_big_meshs_second_cut(monkeypatch):
    V, F = cylinder(0.1, 1.0, 12, 30)
    adj = vertex_adjacency(F, len(V))
    monkeypatch.setattr(tol, "PATCH_MIN_VERTICES", len(V) + 1)     # read at call time
    for _ in range(3):
        components_without_edges(adj, np.zeros((0, 2)))
        assert adj.patches_for_cuts() is None
    monkeypatch.setattr(tol, "PATCH_MIN_VERTICES", len(V))
    adj = vertex_adjacency(F, len(V))
    adj.face_groups(V, F)
    assert adj.patches_for_cuts() is None                          # the first stroke: none
    kept = adj.patches_for_cuts()                                  # the second builds them
    assert kept is not None and adj.patches_for_cuts() is kept and adj.patches() is kept
    assert np.array_equal(kept.of, vertex_patches(adj, adj.face_groups(V, F).order).of)
    small = vertex_adjacency(F, len(V))                  # asked for: built whatever the size
    monkeypatch.setattr(tol, "PATCH_MIN_VERTICES", len(V) + 1)
    assert small.patches() is small.patches() and small.patches_for_cuts() is small.patches()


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


def _same_weld(a, b):
    return (a.merged == b.merged and np.array_equal(a.V, b.V) and np.array_equal(a.F, b.F)
            and a.F.dtype == b.F.dtype and np.array_equal(a.inverse, b.inverse))


def test_the_hashed_weld_is_the_sort_of_whole_rows(monkeypatch):
    """Random small grids of repeated positions (signed zeros among them), a seam on a real
    cylinder, a triangle soup, nothing to weld: the hashed weld gives the reference's result
    exactly; so it does when its keys collide for positions that differ (keys of x alone)."""
    rng = np.random.default_rng(7)
    cases = []
    for _ in range(150):
        n = int(rng.integers(1, 60))
        P = rng.integers(0, 4, (n, 3)).astype(np.float64) * rng.choice([1.0, -1.0], (n, 3))
        cases.append((P, rng.integers(0, n, (max(1, n // 2), 3)).astype(np.int32)))
    V, F = cylinder(0.1, 1.0, 16, 9)
    cases.append((V, F))                                        # nothing to weld
    cases.append((V[F].reshape(-1, 3), np.arange(3 * len(F)).reshape(-1, 3)))   # a soup
    seam = np.concatenate([V, V[:16]])                         # the bottom ring twice
    cases.append((seam, np.where(F < 16, F + len(V), F)[: len(F) // 2]))
    line = np.column_stack([np.arange(40.0), np.zeros(40), np.zeros(40)])
    tied = np.concatenate([line, line[[3, 9, 9]] + [0, 1, 0], line[[5, 30, 5]]])  # x shared
    cases.append((tied, rng.integers(0, len(tied), (30, 3))))
    for hashing in (topology.WELD_HASH, (1, 0, 0)):
        monkeypatch.setattr(topology, "WELD_HASH", hashing)
        for P, Fp in cases:
            assert _same_weld(weld(P, Fp), weld_exact(P, Fp))
    assert weld(seam, F).merged == 16


def test_the_display_proxy_stands_in_for_a_mesh_with_fewer_faces():
    """``display_proxy``: at most the faces asked, over some of the mesh's own vertices
    (increasing), no degenerate or repeated face, faces turned as the mesh's (the cow's
    outward normals stay outward), the whole surface covered (the stand-in's box is the
    mesh's up to a cell); a mesh within the budget is its own stand-in."""
    from sketchdeform.meshio import load_mesh
    from sketchdeform.topology import display_proxy, face_normals
    V, F = load_mesh("builtin:cow")
    own = display_proxy(V, F, len(F))
    assert np.array_equal(own.vertices, np.arange(len(V))) and np.array_equal(own.faces, F)
    for budget in (300, 1500, 4000):
        p = display_proxy(V, F, budget)
        assert 0.3 * budget < len(p.faces) <= budget
        assert np.all(np.diff(p.vertices) > 0) and p.vertices.dtype == np.int64
        G = p.faces
        assert G.min() >= 0 and G.max() < len(p.vertices)
        assert np.all((G[:, 0] != G[:, 1]) & (G[:, 1] != G[:, 2]) & (G[:, 0] != G[:, 2]))
        assert len(np.unique(np.sort(G, axis=1), axis=0)) == len(G)
        X = V[p.vertices]
        centre = V.mean(axis=0)
        N = face_normals(X, G)
        out = ((X[G].mean(axis=1) - centre) * N).sum(axis=1) > 0
        assert out.mean() > 0.75                         # mostly outward, as the cow's
        lo, hi = X[np.unique(G)].min(axis=0), X[np.unique(G)].max(axis=0)
        assert np.all(lo <= V.min(axis=0) + 1.5 * p.cell)
        assert np.all(hi >= V.max(axis=0) - 1.5 * p.cell)


#: Four framing directions (and ups) the stand-in's renders are checked from.
FOUR_SIDES = [((0, 0, 1), (0, 1, 0)), ((1, 0, 0), (0, 1, 0)), ((0, 1, 0), (0, 0, 1)),
              ((0, 0, -1), (0, 1, 0))]
RED = (1.0, 0.0, 0.0, 1.0)


def bare(im):
    """Where a render shows its red background."""
    return (im[..., 0] == 255) & (im[..., 1] == 0) & (im[..., 2] == 0)


def test_the_display_proxy_keeps_no_turned_face_and_covers_the_picture():
    """Each cell is drawn as its vertex nearest the mean of the cell's vertices; no kept face
    turns against the mesh's faces it stands for (the sum of their area vectors, worked out
    here face by face) or has no area; and leaving those out makes no hole: the stand-in,
    rendered from four sides, covers the mesh's own picture (less an 8 px band at the
    outline, where a coarser shape may differ)."""
    from scipy.ndimage import binary_erosion

    from sketchdeform.camera import framing_camera
    from sketchdeform.meshio import load_mesh
    from sketchdeform.render import render
    from sketchdeform.spatial import bounds
    from sketchdeform.topology import display_proxy
    V, F = load_mesh("builtin:cow")
    p = display_proxy(V, F, 4000)
    X, G = V[p.vertices], p.faces.astype(np.int64)
    q = ((V - bounds(V)[0]) / p.cell).astype(np.int64)
    cells = {}
    for i, c in enumerate(map(tuple, q)):
        cells.setdefault(c, []).append(i)
    assert len(cells) == len(p.vertices)
    label = np.empty(len(V), dtype=np.int64)
    for members in cells.values():
        m = np.array(members)
        far = ((V[m] - V[m].mean(axis=0)) ** 2).sum(axis=1)
        kept = np.intersect1d(m, p.vertices)
        assert len(kept) == 1 and far[m == kept[0]][0] <= far.min()
        label[m] = np.searchsorted(p.vertices, kept[0])
    turn = {}
    for a, b, c in G:
        turn[(a, b, c)] = turn[(b, c, a)] = turn[(c, a, b)] = [np.zeros(3)]
    for f in F:
        a, b, c = label[f]
        n = np.cross(V[f[1]] - V[f[0]], V[f[2]] - V[f[0]])
        if (a, b, c) in turn:
            turn[(a, b, c)][0] += n
        elif (a, c, b) in turn:
            turn[(a, c, b)][0] -= n
    drawn = np.cross(X[G[:, 1]] - X[G[:, 0]], X[G[:, 2]] - X[G[:, 0]])
    stood = np.array([turn[tuple(g)][0] for g in G])
    assert np.all((drawn * stood).sum(axis=1) > 0)
    for d, up in FOUR_SIDES:
        cam = framing_camera(V, 800, 600, direction=d, up=up)
        inside = binary_erosion(~bare(render(V, F, cam, background=RED)), iterations=8)
        assert inside.sum() > 10_000
        assert not np.any(bare(render(X, G, cam, background=RED)) & inside), d


def test_the_display_proxy_draws_both_sides_of_faces_turned_from_the_surface():
    """``two_sided``: exactly the stand-in's faces whose normal points away from the mesh's
    own area-weighted vertex normals summed at their corners (worked out here from every
    face), and drawing them from both sides (``triangles()``) leaves, with back faces culled
    as the live window draws a closed mesh, less than half the see-through pixels inside the
    mesh's picture that the faces alone leave (the cow Loop-split twice, 93k faces, in a
    stand-in of 20k, from four sides)."""
    import pymeshlab
    from scipy.ndimage import binary_erosion

    from sketchdeform.camera import framing_camera
    from sketchdeform.meshio import load_mesh
    from sketchdeform.render import render
    from sketchdeform.topology import display_proxy
    V, F = load_mesh("builtin:cow")
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(V, F.astype(np.int32)))
    ms.meshing_surface_subdivision_loop(iterations=2, threshold=pymeshlab.PercentageValue(0))
    V, F = ms.current_mesh().vertex_matrix(), ms.current_mesh().face_matrix()
    p = display_proxy(V, F, 20_000)
    X, G = V[p.vertices], p.faces.astype(np.int64)
    area = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    N = np.zeros_like(V)
    for c in range(3):
        np.add.at(N, F[:, c], area)
    drawn = np.cross(X[G[:, 1]] - X[G[:, 0]], X[G[:, 2]] - X[G[:, 0]])
    away = np.flatnonzero((drawn * N[p.vertices][G].sum(axis=1)).sum(axis=1) < 0)
    assert 0 < len(away) < 0.02 * len(G) and np.array_equal(p.two_sided, away)
    T = p.triangles()
    assert len(T) == len(G) + len(away) and np.array_equal(T[:len(G)], p.faces)
    assert np.array_equal(T[len(G):], p.faces[away][:, ::-1])

    def front(Y, faces, cam):
        faces = np.asarray(faces, dtype=np.int64)
        n = np.cross(Y[faces[:, 1]] - Y[faces[:, 0]], Y[faces[:, 2]] - Y[faces[:, 0]])
        return faces[(n * (cam.eye - Y[faces].mean(axis=1))).sum(axis=1) > 0]
    alone = both = 0
    for d, up in FOUR_SIDES:
        cam = framing_camera(V, 1200, 900, direction=d, up=up)
        inside = binary_erosion(~bare(render(V, front(V, F, cam), cam, background=RED)),
                                iterations=4)
        alone += int((bare(render(X, front(X, G, cam), cam, background=RED)) & inside).sum())
        both += int((bare(render(X, front(X, T, cam), cam, background=RED)) & inside).sum())
    assert alone > 40 and both < alone / 2, (alone, both)
