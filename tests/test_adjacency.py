import numpy as np

from sketchdeform.adjacency import components_without_edges, vertex_adjacency
from sketchdeform.builtin_meshes import cylinder


def test_adjacency_is_the_edge_set():
    V, F = cylinder(0.1, 1.0, 8, 5)
    adj = vertex_adjacency(F, len(V))
    E = {tuple(sorted(e)) for f in F for e in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))}
    got = {(int(r), int(c)) for r, c in zip(adj.rows, adj.indices) if r < c}
    assert got == E
    assert np.all(np.diff(adj.keys) > 0)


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
