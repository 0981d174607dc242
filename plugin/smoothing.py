"""Smoothing of deformation parameters over the mesh (paper 5.4).

Per-vertex deformation parameters u (the bend's s and theta, the twist's theta) jump where
the skinning jumps and wobble where a stroke trembles. Smoothing minimises

    E(u') = sum_i [ sum_{j in N(i)} w_ij (u'_i - u'_j)^2 + w_c,i (u_i - u'_i)^2 ]

over the free (region) vertices, with w_ij = 1 / |v_j - v_i| and sum_j w_ij = ``ratio``
w_c,i (the paper's ratio is 10). Neighbours outside the free set (static and rigid vertices)
keep their own parameters and enter as fixed values, so the smoothing also blends the region
into its static and rigid neighbours, while those stay exactly where they are.

The normal equations are (D + W_c - W_FF) u' = W_c u + W_FB u_B: symmetric, positive definite
and strictly diagonally dominant (diagonal (1 + 1/ratio) d_i against off-diagonal sum at most
d_i). ``smoothing_precomputation`` builds and factors that matrix once per stroke;
``smoothing_solve`` is the cheap per-update solve. The factorization (SuperLU with a
symmetric ordering) was measured against Jacobi-preconditioned conjugate gradients
(bench/bench_smoothing.py): see ``tolerances.SMOOTHING_SOLVER``.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import compiled, parallel
from . import tolerances as tol
from .region_of_interest import RIGID
from .topology import VertexAdjacency, bbox_diagonal


@dataclass
class SmoothingData:
    """What ``smoothing_precomputation`` keeps for ``smoothing_solve``.

    Attributes
    ----------
    free : (r,) int array
        Vertices whose parameters are smoothed.
    ring : (b,) int array
        Their neighbours outside ``free`` (fixed values).
    A : (r, r) sparse matrix
        D + W_c - W_FF.
    B : (r, b) sparse matrix
        W_FB, coupling to the fixed ring.
    wc : (r,) float array
        The data weights w_c.
    method : str
        "lu" or "cg".
    lu : SuperLU or None
    jacobi : sparse diagonal matrix or None
        The CG preconditioner, inverse of A's diagonal.
    """

    free: np.ndarray
    ring: np.ndarray
    A: sp.csr_matrix
    B: sp.csr_matrix
    wc: np.ndarray
    method: str
    lu: Any = None                  # scipy SuperLU
    jacobi: Any = None               # scipy dia_matrix

    def rhs(self, u, u_ring) -> np.ndarray:
        """W_c u + W_FB u_ring, (r,) or (r, c)."""
        u = np.asarray(u, dtype=np.float64)
        wc = self.wc if u.ndim == 1 else self.wc[:, None]
        b = wc * u
        if len(self.ring):
            b += self.B @ np.asarray(u_ring, dtype=np.float64)
        return b


def _rows_of(adj: VertexAdjacency, free):
    """Adjacency entries (row, column) of the rows ``free``, all of them, vectorized (rows
    int32 while the positions fit, columns of the adjacency's type)."""
    rows, pos = adj.entries(free)
    return rows, adj.indices[pos]


def smoothing_precomputation(V, adjacency: VertexAdjacency, free, ratio=None,
                             method=None, diagonal=None) -> SmoothingData:
    """Build (and for "lu", factor) the smoothing system of the vertices ``free``.

    Parameters
    ----------
    V : (n, 3) float array
        Rest positions (the weights are 1 / rest edge length).
    adjacency : VertexAdjacency
        Of the whole mesh (``topology.vertex_adjacency``).
    free : (r,) int array
        Sorted, distinct vertex indices.
    ratio : float, optional
        sum_j w_ij / w_c,i (default 10, the paper's); larger smooths more.
    method : {"lu", "cg"}, optional
    diagonal : float, optional
        The length of ``V``'s bounding box's diagonal (the edge length floor's scale) where
        the caller has it (``spatial.MeshBoxes.diagonal``, the same number); None: computed
        here, a pass over the whole mesh.

    Returns
    -------
    SmoothingData
    """
    V = np.asarray(V, dtype=np.float64)
    free = np.asarray(free, dtype=np.int64)
    ratio = tol.SMOOTHING_RATIO if ratio is None else ratio            # read at call time
    method = tol.SMOOTHING_SOLVER if method is None else method
    if not ratio > 0:
        raise ValueError(f"smoothing ratio must be positive, got {ratio!r}")
    if method not in ("lu", "cg"):
        raise ValueError(f"smoothing method must be 'lu' or 'cg', got {method!r}")
    r = len(free)
    diag = diagonal if diagonal is not None else bbox_diagonal(V) if len(V) else 1.0
    floor = tol.SMOOTHING_MIN_EDGE_RTOL * diag
    it = np.int32 if r + len(adjacency.indices) < 2**31 - 1 else np.int64
    local = np.full(adjacency.n, -1, dtype=it)
    local[free] = np.arange(r, dtype=it)
    X = np.ascontiguousarray(V)           # (no copy: V is float64 above, rows as stored)
    # as many blocks at a time as there are workers: a block each up to _BLOCK_ROWS rows in
    # all, else blocks of _LONG_BLOCK rows (their work arrays stay in cache)
    wk = max(1, min(parallel.WORKERS, r // parallel.MIN_ROWS))
    step = max(1, -(-r // wk)) if r <= _BLOCK_ROWS else _LONG_BLOCK
    def block(lo, X=X, local=local):
        return _system_block(X, adjacency, free, local, lo, min(r, lo + step), floor, ratio)
    starts = list(range(0, r, step))
    blocks = []
    for k in range(0, len(starts), wk):
        blocks += parallel.run_all(*(functools.partial(block, lo) for lo in starts[k:k + wk]))
    del local, X, block
    # A = D + W_c - W_FF, CSR, each row's diagonal at its sorted place: the arrays (and so
    # every product with A) are those of ``sp.diags(d + wc) - W``; built in blocks of rows,
    # so the per-entry work arrays stay small (measured: docs/SETTINGS.md).
    def cat(k, blocks=blocks):              # one block (most regions): no copy
        if len(blocks) <= 1:
            return blocks[0].pop(k) if blocks else np.zeros(0)
        # np.concatenate's array, each block's part let go once copied in: the blocks and
        # the whole system are not held at once (on a scan, the command's peak memory)
        out = np.empty(sum(len(b[k]) for b in blocks), dtype=blocks[0][k].dtype)
        at = 0
        for b in blocks:
            part = b.pop(k)
            out[at:at + len(part)] = part
            at += len(part)
        return out
    indptr = np.zeros(r + 1, dtype=np.int64)
    np.cumsum(cat("count"), out=indptr[1:])
    A = sp.csr_matrix((cat("data"), cat("idx").astype(it, copy=False), indptr), shape=(r, r))
    A.has_sorted_indices = True
    d, wc = cat("d"), cat("wc")
    ring, rc = np.unique(cat("ring_cols").astype(np.int64), return_inverse=True)
    indptr_b = np.zeros(r + 1, dtype=np.int64)
    np.cumsum(np.bincount(cat("ring_rows").astype(np.int64), minlength=r), out=indptr_b[1:])
    B = sp.csr_matrix((cat("ring_w"), rc.astype(it), indptr_b), shape=(r, len(ring)))
    lu = jacobi = None
    if method == "cg":
        jacobi = sp.diags(1.0 / (d + wc)) if r else None
    else:
        lu = spla.splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A",
                       options={"SymmetricMode": True}) if r else None
    return SmoothingData(free, ring, A, B, wc, method, lu, jacobi)


#: Rows of the smoothing system built in one block per worker, at most.
_BLOCK_ROWS = 1 << 17

#: Rows per block of a longer system (measured: docs/SETTINGS.md).
_LONG_BLOCK = 1 << 14


def _system_block(X, adjacency: VertexAdjacency, free, local, lo: int, hi: int, floor: float,
                  ratio: float) -> dict:
    """Rows ``lo:hi`` of the smoothing system: A's entries in CSR order (``count`` per row,
    ``data``, ``idx``), the diagonal's parts ``d`` and ``wc``, and the entries coupling to
    the fixed ring (``ring_rows`` (global), ``ring_cols`` (vertices), ``ring_w``): the
    compiled kernel's (``compiled.smoothing_rows``), else :func:`_system_block_numpy`'s, the
    same arrays."""
    got = compiled.smoothing_rows(X, adjacency.indptr, adjacency.indices, free, local, lo, hi,
                                  floor, ratio)
    return got if got is not None else \
        _system_block_numpy(X, adjacency, free, local, lo, hi, floor, ratio)


def _system_block_numpy(X, adjacency: VertexAdjacency, free, local, lo: int, hi: int,
                        floor: float, ratio: float) -> dict:
    """:func:`_system_block` in numpy: the kernel's reference."""
    m = hi - lo
    rows, cols = _rows_of(adjacency, free[lo:hi])
    rows_p, cols_p = rows.astype(np.intp), cols.astype(np.intp)  # numpy gathers by intp
    L2 = np.zeros(len(rows))
    for k in range(3):                      # one coordinate at a time: 1-D gathers (take
        x = X[:, k]                         # without out=, which numpy buffers)
        dk = np.take(x[free[lo:hi]], rows_p)
        dk -= np.take(x, cols_p)
        dk *= dk
        L2 += dk
    del dk
    w = np.sqrt(L2, out=L2)
    np.maximum(w, floor, out=w)
    np.divide(1.0, w, out=w)
    d = np.bincount(rows, weights=w, minlength=m)
    wc = d / ratio
    lc = local[cols_p]
    del rows_p, cols_p
    inside = lc >= 0
    out = ~inside
    r_in, c_in, w_in = rows[inside], lc[inside], w[inside]
    del lc
    r_glob = r_in + lo                      # the row's own column in A
    n_in = np.bincount(r_in, minlength=m)
    start = np.zeros(m, dtype=np.int64)
    np.cumsum(n_in[:-1] + 1, out=start[1:])
    below = np.bincount(r_in[c_in < r_glob], minlength=m)
    at = np.arange(len(r_in), dtype=np.int64)   # rank within the row, then position
    at -= np.repeat(np.cumsum(n_in) - n_in, n_in)
    at += start[r_in]
    at += c_in > r_glob
    data = np.empty(len(r_in) + m)
    idx = np.empty(len(r_in) + m, dtype=local.dtype)
    data[at], idx[at] = -w_in, c_in
    dpos = start + below
    data[dpos], idx[dpos] = d + wc, np.arange(lo, hi, dtype=local.dtype)
    return {"count": n_in + 1, "data": data, "idx": idx, "d": d, "wc": wc,
            "ring_rows": rows[out] + lo, "ring_cols": cols[out], "ring_w": w[out]}


def smoothing_solve(data: SmoothingData, u, u_ring) -> np.ndarray:
    """Smoothed parameters u' of the free vertices.

    Parameters
    ----------
    data : SmoothingData
    u : (r,) or (r, c) float array
        Parameters of the free vertices (c columns are smoothed independently).
    u_ring : (b,) or (b, c) float array
        Fixed parameters of ``data.ring``.

    Returns
    -------
    u_smooth : (r,) or (r, c) float array
        A new array. Parameters that are all zero (with a zero ring) stay exactly zero.
    """
    u = np.asarray(u, dtype=np.float64)
    if len(data.free) == 0:
        return u.copy()
    b = data.rhs(u, u_ring)
    if data.method == "lu":
        return data.lu.solve(b)
    cols = b.reshape(len(b), -1)
    x0 = u.reshape(len(u), -1)
    out = np.empty_like(cols)
    for k in range(cols.shape[1]):          # a handful of columns, each one CG solve
        if not cols[:, k].any():
            out[:, k] = 0.0
            continue
        out[:, k] = conjugate_gradient(data, cols[:, k], x0[:, k], tol.SMOOTHING_CG_RTOL)
    return out.reshape(b.shape)


try:                                    # the kernel scipy's own CSR matrix-vector product calls
    from scipy.sparse._sparsetools import csr_matvec as _csr_matvec
except ImportError:                     # pragma: no cover - scipy moved it: its public product
    _csr_matvec = None

#: Elements per block of a long system's conjugate gradient steps (measured:
#: docs/SETTINGS.md).
_CG_BLOCK = 16384

#: Systems with at least this many rows split their matrix products over the workers (below
#: it threads cost more than they save; measured: docs/SETTINGS.md).
_PARALLEL_ROWS = 1 << 17


def _product_into(A, parts, v, out) -> None:
    """``out[:] = A @ v``, bitwise scipy's product (each row summed in order from 0), its rows
    in ``parts`` (slices) over the workers."""
    if _csr_matvec is None:
        out[:] = A @ v
        return

    def rows(sl):
        o = out[sl]
        o[:] = 0.0
        _csr_matvec(sl.stop - sl.start, A.shape[1], A.indptr[sl.start:sl.stop + 1], A.indices,
                    A.data, v, o)
    parallel.run_all(*(functools.partial(rows, sl) for sl in parts))


def conjugate_gradient(data: SmoothingData, b, x0, rtol) -> np.ndarray:
    """The solution of ``data.A x = b`` by Jacobi-preconditioned conjugate gradients: scipy's
    ``scipy.sparse.linalg.cg(A, b, x0=x0, rtol=rtol, atol=0, M=data.jacobi)`` step for step,
    so the same x bitwise where it stops where scipy does (tested), with its work arrays made
    once instead of per iteration and, on large systems, its matrix products split by rows
    over the workers.

    It stops where scipy's test (the residual's norm below ``rtol * |b|``) holds and every
    row's Jacobi-scaled residual ``z = M r`` is at most ``SMOOTHING_CG_ROW_FACTOR * rtol``
    times the largest of ``M b`` (``tolerances``): the system is diagonally dominant (its
    diagonal is ``1 + 1 / SMOOTHING_RATIO`` times the row's weights), so no row of x is then
    off by more than ``1 + SMOOTHING_RATIO`` (11) times that. The norm alone stopped early
    where a few rows weigh far more than the rest (edges near the length floor, on a
    subdivided character's 4M vertices: 0.8 radians off in a bend's angles).

    Parameters
    ----------
    data : SmoothingData
        With ``method`` "cg" (its ``jacobi`` preconditioner).
    b, x0 : (r,) float arrays
    rtol : float
        Stop once the residual's norm is below ``rtol * |b|``.

    Returns
    -------
    x : (r,) float array
        A new array (``b`` itself where ``b`` is zero, as scipy returns it).
    """
    A = data.A
    b = np.asarray(b, dtype=np.float64)
    bnrm2 = np.linalg.norm(b)
    atol = max(0.0, float(rtol) * float(bnrm2))
    if bnrm2 == 0:
        return b
    n = len(b)
    k = parallel.WORKERS if n >= _PARALLEL_ROWS else 1
    cut = np.searchsorted(A.indptr, np.linspace(0, A.indptr[-1], k + 1)[1:-1])
    edges = np.concatenate([[0], np.clip(cut, 0, n), [n]]).astype(int)
    parts = [slice(a, z) for a, z in zip(edges[:-1], edges[1:], strict=True) if z > a]
    jd = data.jacobi.diagonal()                 # M's diagonal: psolve(r) is 0 + jd * r
    x = np.array(x0, dtype=np.float64)
    q, z, p, tmp = (np.empty(n) for _ in range(4))
    if x.any():
        _product_into(A, parts, x, q)
        r = b - q
    else:
        r = b.copy()
    # a long system's elementwise steps in blocks a worker's cache holds (its vectors do not
    # fit, and the product in between evicts them), each part's blocks in its worker
    blk = _CG_BLOCK if n >= _PARALLEL_ROWS else n

    def each_block(step):
        def job(sl):
            for lo in range(sl.start, sl.stop, blk):
                step(slice(lo, min(sl.stop, lo + blk)))
        parallel.run_all(*(functools.partial(job, sl) for sl in parts))

    def precondition(b_):                       # z = M r, as a product summed from 0
        np.multiply(jd[b_], r[b_], out=z[b_])
        z[b_] += 0.0                            # (-0 comes out as +0)

    def step(b_):                               # x += alpha p, r -= alpha q, then z = M r
        t = tmp[b_]
        np.multiply(p[b_], alpha, out=t)
        x[b_] += t
        np.multiply(q[b_], alpha, out=t)
        r[b_] -= t
        precondition(b_)

    def direction(b_):                          # p = beta p + z
        p[b_] *= beta
        p[b_] += z[b_]
    each_block(precondition)
    # scipy's test, and every row's scaled residual z = M r within the guard (the docstring)
    guard = float(tol.SMOOTHING_CG_ROW_FACTOR) * float(rtol) * float(np.abs(jd * b).max())
    rho_prev = beta = alpha = 1.0
    for it in range(10 * n):
        if np.linalg.norm(r) < atol and np.abs(z).max() <= guard:
            break
        rho = np.dot(r, z)
        if it > 0:
            beta = rho / rho_prev
            each_block(direction)
        else:
            p[:] = z
        _product_into(A, parts, p, q)
        alpha = rho / np.dot(p, q)
        each_block(step)
        rho_prev = rho
    return x



@dataclass
class SmoothingBasis:
    """The smoothing of a field u = f(s) over one stroke's region in closed form, for a live
    drag (:func:`drag_basis`): f's values at ``nodes`` and at the rigid parts' parameters,
    ``p`` (G + g,), give the smoothed field as ``f(s) + M @ p``.

    The correction ``M`` is the smoothing's effect on the cubic spline through the nodes (one
    solve per column, once per stroke: a factorization for all of them on a small region, else
    a CG solve per column to ``tolerances.DRAG_BASIS_CG_RTOL``), so the result is exact for
    such an f (to that tolerance) and for any other f off only by what the smoothing would
    change in the spline's interpolation error (a few hundredths of the interpolation error
    where f is smooth on the mesh's scale). A drag then costs one small matrix product instead
    of a solve; the release solves exactly.

    Attributes
    ----------
    nodes : (G,) float array
        Increasing values of s in [0, 1], the first 0 and the last 1.
    M : (r, G + g) float32 array
        Correction per node value and per rigid part's value; zero rows for held vertices.
    """

    nodes: np.ndarray
    M: np.ndarray

    def smoothed(self, u, p, sl=slice(None)) -> np.ndarray:
        """``u + M[sl] @ p``: the smoothed field on the rows ``sl`` from its unsmoothed values
        ``u`` there and ``p`` (G + g,), the field at ``nodes`` then at the rigid parts."""
        u = np.array(u, dtype=np.float64)
        u += self.M[sl] @ np.asarray(p, dtype=np.float32)
        return u


def smoothing_basis(data: SmoothingData, ring: RingValues, s, free, n_rigid: int,
                    nodes) -> SmoothingBasis:
    """Build the :class:`SmoothingBasis` of a region's smoothing system.

    Parameters
    ----------
    data : SmoothingData
        The system of the region's rows ``free``.
    ring : RingValues
    s : (r,) float array
        The region's parameters.
    free : (r,) bool array
    n_rigid : int
        Rigid parts (g).
    nodes : (G,) float array
        Increasing, at least 4, spanning [0, 1].

    Returns
    -------
    SmoothingBasis
    """
    from scipy.interpolate import make_interp_spline
    nodes = np.asarray(nodes, dtype=np.float64)
    G, g = len(nodes), int(n_rigid)
    card = make_interp_spline(nodes, np.eye(G), k=3)        # cardinal cubic splines
    free = np.asarray(free, dtype=bool)
    s = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)
    # M holds the splines' values (float32) until each column's solve overwrites them: no
    # second (r, G) array, and their float64 values a block of rows at a time
    M = np.zeros((len(s), G + g), dtype=np.float32)
    for k in range(0, len(s), _BASIS_ROWS):
        M[k:k + _BASIS_ROWS, :G] = card(s[k:k + _BASIS_ROWS])
    R = np.zeros((len(ring.pos), G + g))                   # ring values per basis column
    rig = ring.part >= 0
    R[np.flatnonzero(rig), G + ring.part[rig]] = 1.0
    held = ring.pos >= 0
    R[held, :G] = M[ring.pos[held], :G]
    rows = np.flatnonzero(free)
    if 0 < len(rows) <= _BASIS_LU_ROWS:     # small: one factorization, all columns at once
        BR = data.B @ R if len(ring.pos) else np.zeros((len(data.free), G + g))
        X0 = np.zeros((len(rows), G + g))
        X0[:, :G] = M[rows, :G]
        lu = data.lu if data.lu is not None else spla.splu(
            data.A.tocsc(), permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
        M[:] = 0.0
        M[rows] = lu.solve(data.wc[:, None] * X0 + BR) - X0
        return SmoothingBasis(nodes, M)
    # one solve per column, warm from the spline (the rigid parts' columns: zero), the
    # columns taken out of M and put back _BASIS_GROUP at a time: a column of M alone is
    # one float in every row's cache line (read and written whole)
    rtol = tol.DRAG_BASIS_CG_RTOL
    for k0 in range(0, G + g, _BASIS_GROUP):
        k1 = min(G + g, k0 + _BASIS_GROUP)
        X0 = np.ascontiguousarray(M[rows, k0:k1].T)      # (k1 - k0, free rows) float32
        for c, k in enumerate(range(k0, k1)):
            x0 = X0[c].astype(np.float64)
            b = data.wc * x0
            if len(ring.pos):               # the ring's column (not all columns at once:
                b += data.B @ R[:, k]       # a dense (r, G + g) float64 array)
            X0[c] = 0.0 if not b.any() else conjugate_gradient(data, b, x0, rtol) - x0
        M[rows, k0:k1] = X0.T
        del X0
    M[~free] = 0.0                          # held rows: no correction
    return SmoothingBasis(nodes, M)


#: Columns of the basis taken out of its (r, G + g) array and solved at a time (measured:
#: docs/SETTINGS.md).
_BASIS_GROUP = 8

#: Rows whose cardinal splines the basis evaluates at a time (in float64, kept as float32: the
#: whole region's float64 values at once were 1.3 GB on a 3.5M-vertex region).
_BASIS_ROWS = 1 << 16

#: Up to this many rows the basis factors the system once (SuperLU) for all its columns;
#: above, a CG solve per column is cheaper (measured: docs/SETTINGS.md).
_BASIS_LU_ROWS = 30000


def drag_basis(skin, joint: float = 0.0) -> SmoothingBasis | None:
    """The :class:`SmoothingBasis` of a skinned region (``skinning.SkinnedRegion``) with a
    smoothing system, built once and kept on it (``skin.basis``); None without smoothing.
    ``joint`` (in s), when positive and below 1/8, puts ``DRAG_NODES`` nodes over
    [0, 4 joint], where a bend's rotation ramps up, and as many over the rest. Safe to call
    from a background thread while the region is used."""
    if skin.basis is not None or skin.smoothing is None:
        return skin.basis
    n = max(4, int(tol.DRAG_NODES))
    a = 4.0 * joint
    nodes = np.linspace(0.0, 1.0, n) if not 0 < a < 0.5 else \
        np.concatenate([np.linspace(0.0, a, n), np.linspace(a, 1.0, n)[1:]])
    skin.basis = smoothing_basis(skin.smoothing, skin.ring, skin.s, skin.free,
                                 len(skin.s_rigid), nodes)
    return skin.basis


@dataclass
class RingValues:
    """How the fixed ring of a region's smoothing system gets its values (once per stroke).

    Static neighbours take the parameters under which a vertex stays put (0), rigid ones the
    virtual vertex's, and region vertices held out of the system (``pinned``: the ones past
    the far end of the curve, which hang on its last point) their own unsmoothed values.
    """

    part: np.ndarray           # (b,) int: rigid part of a rigid neighbour, -1 otherwise
    pos: np.ndarray            # (b,) int: position in the region arrays, -1 if not a region row

    def __call__(self, rigid_values, region_values) -> np.ndarray:
        """(b,) values: ``rigid_values[part]`` at rigid neighbours (one value per rigid part),
        ``region_values[pos]`` at pinned region vertices, 0 at static ones."""
        out = np.zeros(len(self.pos))
        rig = self.part >= 0
        out[rig] = np.asarray(rigid_values, dtype=np.float64).reshape(-1)[self.part[rig]]
        held = self.pos >= 0
        out[held] = np.asarray(region_values)[self.pos[held]]
        return out


def region_smoothing(V, adjacency: VertexAdjacency, region, idx, pinned, diagonal=None):
    """The smoothing system of a region (``region_of_interest.Region``; ``idx`` (r,) its
    sorted vertex indices) with the rows ``pinned`` (r,) bool held fixed (``diagonal``: as
    :func:`smoothing_precomputation`'s); returns (SmoothingData, RingValues, free (r,) bool)."""
    if adjacency is None:
        raise ValueError("smoothing needs the mesh's adjacency (topology.vertex_adjacency(F, "
                         "len(V))); pass adjacency=, or smooth=False")
    free = ~np.asarray(pinned, dtype=bool)
    data = smoothing_precomputation(V, adjacency, idx[free], diagonal=diagonal)
    lab = np.asarray(region.labels)[data.ring]
    part = np.where(lab == RIGID, region.parts[data.ring], -1)
    pos = np.searchsorted(idx, data.ring)
    pos = np.where((pos < len(idx)) & (idx[np.minimum(pos, len(idx) - 1)] == data.ring), pos, -1)
    return data, RingValues(part, pos), free
