"""Vertex adjacency of a triangle mesh, once per mesh, with cheap per-stroke edge cuts."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components


@dataclass
class VertexAdjacency:
    """Symmetric vertex adjacency (CSR, sorted, no duplicates) of a mesh.

    Attributes
    ----------
    n : int
        Number of vertices.
    indptr, indices : int arrays
        The CSR structure.
    rows : (nnz,) int array
        Row of each entry.
    keys : (nnz,) int64 array
        ``rows * n + indices``, sorted: finds an edge's entries by binary search.
    """

    n: int
    indptr: np.ndarray
    indices: np.ndarray
    rows: np.ndarray
    keys: np.ndarray


def vertex_adjacency(F, n: int) -> VertexAdjacency:
    """The vertex adjacency of faces ``F`` (m, 3) over ``n`` vertices (once per mesh)."""
    F = np.asarray(F, dtype=np.int64)
    i = np.concatenate([F[:, 0], F[:, 1], F[:, 2], F[:, 1], F[:, 2], F[:, 0]])
    j = np.concatenate([F[:, 1], F[:, 2], F[:, 0], F[:, 0], F[:, 1], F[:, 2]])
    A = sp.csr_matrix((np.ones(len(i), dtype=np.int8), (i, j)), shape=(n, n))
    A.sum_duplicates()
    A.sort_indices()
    rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(A.indptr))
    return VertexAdjacency(n, A.indptr.astype(np.int64), A.indices.astype(np.int64), rows,
                           rows * n + A.indices)


def components_without_edges(adj: VertexAdjacency, E) -> np.ndarray:
    """Connected component of each vertex once the undirected edges ``E`` (e, 2) are cut.

    Returns
    -------
    labels : (n,) int array
    """
    E = np.asarray(E, dtype=np.int64).reshape(-1, 2)
    n = adj.n
    q = np.concatenate([E[:, 0] * n + E[:, 1], E[:, 1] * n + E[:, 0]])
    pos = np.minimum(np.searchsorted(adj.keys, q), len(adj.keys) - 1)
    pos = np.unique(pos[adj.keys[pos] == q])          # pairs that are not edges cut nothing
    keep = np.ones(len(adj.keys), dtype=bool)
    keep[pos] = False
    removed = np.bincount(adj.rows[pos], minlength=n)
    indptr = adj.indptr - np.concatenate([[0], np.cumsum(removed)])
    indices = adj.indices[keep]
    G = sp.csr_matrix((np.ones(len(indices), dtype=np.int8), indices, indptr), shape=(n, n))
    # The graph is symmetric, so its strongly connected components are its components (and
    # scipy finds them without building the transpose).
    return connected_components(G, directed=True, connection="strong")[1]
