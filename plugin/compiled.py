"""The compiled kernels: ``libsketchdeform_kernels.so`` (``meshlab_cpp/kernels.cpp``, built
with the MeshLab plugin by the wheel's build, ``pip install``, or ``sketchdeform
build-plugin``), loaded with ctypes on first use.

Each kernel stands in for a numpy phase that is bound by passes over memory, with the same
result; the numpy code stays beside it as the reference, and the tests hold the two equal
(bitwise). Where the library is missing or was built for another version of this interface,
the numpy code runs and one warning says how to build it. ``SKETCHDEFORM_KERNELS=numpy``
turns the kernels off (the reference everywhere), read at call time; a path there names the
library to load. Timings: docs/SPEED.md.
"""
from __future__ import annotations

import ctypes
import os
import threading
import warnings
from pathlib import Path
from typing import Any

import numpy as np

#: The version of the kernels' C interface (``SD_KERNELS_VERSION`` in ``kernels.cpp``).
VERSION = 12
LIBRARY = "libsketchdeform_kernels.so"
_HERE = Path(__file__).resolve().parent
#: Where the library is looked for: the package's (a wheel's, or an editable install's in a
#: checkout), then what ``sketchdeform build-plugin`` built in a checkout.
PLACES = (_HERE / "_plugin" / LIBRARY, _HERE / "meshlab_cpp" / "build-double" / LIBRARY)

_state: dict[str, Any] = {"lib": None, "tried": None}
_LOADING = threading.Lock()             # the kernels' callers run in the workers' threads

_i64p = ctypes.POINTER(ctypes.c_int64)
_i32p = ctypes.POINTER(ctypes.c_int32)
_u64p = ctypes.POINTER(ctypes.c_uint64)


def _declare(lib) -> None:
    lib.sd_kernels_version.restype = ctypes.c_int
    lib.sd_stable_argsort_u64.argtypes = [_u64p, ctypes.c_int64, _i64p]
    lib.sd_stable_argsort_u64.restype = ctypes.c_int
    lib.sd_vertex_adjacency.argtypes = [_i32p, ctypes.c_int64, ctypes.c_int64, _i64p, _i32p]
    lib.sd_vertex_adjacency.restype = ctypes.c_int64
    f64p = ctypes.POINTER(ctypes.c_double)
    lib.sd_smoothing_rows.argtypes = [f64p, _i64p, _i32p, _i64p, _i32p,
                                      ctypes.c_int64, ctypes.c_int64, ctypes.c_double,
                                      ctypes.c_double, _i64p, f64p, _i32p, f64p, f64p, _i64p,
                                      _i32p, f64p]
    lib.sd_smoothing_rows.restype = ctypes.c_int64
    f32p = ctypes.POINTER(ctypes.c_float)
    lib.sd_bend_drag_rows.argtypes = [f32p, f32p, f64p, f64p, f64p, f64p, f64p, f64p, f64p,
                                      _i64p, ctypes.c_int64, ctypes.c_int64, ctypes.c_int64,
                                      f64p]
    lib.sd_bend_drag_rows.restype = None
    for kind, ip in (("i32", _i32p), ("i64", _i64p)):
        dots = getattr(lib, f"sd_pair_dots_{kind}")
        dots.argtypes = [f64p, ip, ip, ctypes.c_int64, ip, ip, ctypes.c_int64, f64p,
                         ctypes.c_double, ctypes.c_void_p]
        dots.restype = ctypes.c_int64
        faces = getattr(lib, f"sd_region_faces_{kind}")
        faces.argtypes = [ip, ctypes.c_int64, ctypes.c_int64, ctypes.POINTER(ctypes.c_uint8),
                          ip, _i64p, ip, ip]
        faces.restype = ctypes.c_int64
        near = getattr(lib, f"sd_faces_near_{kind}")
        near.argtypes = [f64p, ip, ctypes.c_int64, f64p, f64p, _i64p]
        near.restype = ctypes.c_int64
        crossing = getattr(lib, f"sd_faces_crossing_{kind}")
        crossing.argtypes = [f64p, ip, _i64p, ctypes.c_int64, _i64p, ctypes.c_int64,
                             ctypes.POINTER(ctypes.c_uint8)]
        crossing.restype = ctypes.c_int64
        comps = getattr(lib, f"sd_components_{kind}")
        comps.argtypes = [_i64p, ip, ctypes.c_int64, ip]
        comps.restype = ctypes.c_int64
        graph = getattr(lib, f"sd_band_graph_{kind}")
        graph.argtypes = [ip, ctypes.c_int64, _i64p, ctypes.c_int64, _i64p, ctypes.c_int64,
                          _i64p, ctypes.c_int64, _i64p, _i64p, _i64p, _i64p, _i64p]
        graph.restype = ctypes.c_int64
        pieces = getattr(lib, f"sd_patch_components_{kind}")
        pieces.argtypes = [ctypes.c_int64, _i64p, ip, ctypes.c_int64, ip, ip, ip, _i64p, ip,
                           ctypes.c_int64, _i64p, ctypes.c_int64, ip]
        pieces.restype = ctypes.c_int64
    lib.sd_min_cut_source.argtypes = [ctypes.c_int64, _i64p, _i64p, _i64p, ctypes.c_int64,
                                      ctypes.c_int64, ctypes.POINTER(ctypes.c_uint8)]
    lib.sd_min_cut_source.restype = ctypes.c_int64


def library():
    """The loaded kernels (a ``ctypes.CDLL``), or None: turned off, or missing or stale (then
    one warning, once per process, names the fix)."""
    choice = os.environ.get("SKETCHDEFORM_KERNELS", "")
    if choice == "numpy":
        return None
    if _state["tried"] == choice:
        return _state["lib"]
    with _LOADING:
        if _state["tried"] != choice:
            _load(choice)
    return _state["lib"]


def _load(choice: str) -> None:
    _state["lib"] = None
    places = (Path(choice),) if choice else PLACES
    path = next((p for p in places if p.is_file()), None)
    why = None
    if path is None:
        why = f"no {LIBRARY} in {', '.join(str(p.parent) for p in places)}"
    else:
        try:
            lib = ctypes.CDLL(str(path))
            version = lib.sd_kernels_version()
        except (OSError, AttributeError) as e:
            why = f"{path} cannot be loaded ({e})"
        else:
            if version != VERSION:
                why = f"{path} is version {version} of the kernels, this package needs {VERSION}"
            else:
                _declare(lib)
                _state["lib"] = lib
    _state["tried"] = choice
    if why is not None:
        warnings.warn(f"sketchdeform: the compiled kernels are not used ({why}); numpy runs "
                      f"instead, slower on big meshes: reinstall the package, or run "
                      f"sketchdeform build-plugin in a checkout", RuntimeWarning, stacklevel=5)


def _ptr(a: np.ndarray, kind):
    return a.ctypes.data_as(kind)


def stable_argsort(keys) -> np.ndarray:
    """``np.argsort(keys, kind="stable")`` of the integer ``keys`` (n,), as int64: the kernels'
    radix sort where they are loaded and the keys are non-negative, else numpy's (the
    reference; a stable sort's order is unique, so both give the same)."""
    k = np.asarray(keys)
    lib = library() if k.ndim == 1 and k.dtype.kind in "iu" and len(k) > 1 else None
    if lib is None or (k.dtype.kind == "i" and int(k.min()) < 0):
        return np.argsort(k, kind="stable").astype(np.int64, copy=False)
    k = np.ascontiguousarray(k, dtype=np.uint64)
    out = np.empty(len(k), dtype=np.int64)
    if lib.sd_stable_argsort_u64(_ptr(k, _u64p), len(k), _ptr(out, _i64p)) != 0:
        raise MemoryError("sketchdeform: no memory for the stable sort")
    return out


def vertex_adjacency_arrays(F, n: int) -> tuple | None:
    """(indptr (n + 1,) int64, indices int32): the CSR rows of the vertex adjacency of the
    triangles ``F`` (``topology.vertex_adjacency``'s), by the kernels; None without them, at
    2**31 vertices or more, with a face index out of range or where the kernel's memory ran
    out (the caller's numpy path then runs, and reports it)."""
    lib = library()
    if lib is None or n >= 2**31 - 1:
        return None
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1] != 3 or F.dtype.kind not in "iu":
        return None
    if F.dtype.itemsize > 4 and F.size and (F.min() < 0 or F.max() >= n):
        return None                                # (int32 would wrap them into range)
    F32 = np.ascontiguousarray(F, dtype=np.int32)
    indptr = np.empty(n + 1, dtype=np.int64)
    room = np.empty(6 * len(F32), dtype=np.int32)
    count = lib.sd_vertex_adjacency(_ptr(F32, _i32p), len(F32), n, _ptr(indptr, _i64p),
                                    _ptr(room, _i32p))
    if count < 0:
        return None
    return indptr, room[:count].copy()            # a copy: no view of the longer room


def smoothing_rows(X, indptr, indices, free, local, lo: int, hi: int, floor: float,
                   ratio: float) -> dict | None:
    """Rows ``lo:hi`` of the smoothing system (``smoothing._system_block``'s dict, the same
    arrays) by the kernels, the positions ``X`` (n, 3) read as they are (float64, C order: no
    copy); None without them, where an index array is not int32 or where the kernel's memory
    ran out (the caller's numpy code then runs)."""
    lib = library()
    if lib is None or indices.dtype != np.int32 or local.dtype != np.int32:
        return None
    f64p = ctypes.POINTER(ctypes.c_double)
    m = hi - lo
    rows = free[lo:hi]
    room = int((indptr[rows + 1] - indptr[rows]).sum())
    count = np.empty(m, dtype=np.int64)
    data = np.empty(room + m)
    idx = np.empty(room + m, dtype=np.int32)
    d, wc = np.empty(m), np.empty(m)
    ring_rows = np.empty(room, dtype=np.int64)
    ring_cols = np.empty(room, dtype=np.int32)
    ring_w = np.empty(room)
    free = np.ascontiguousarray(free, dtype=np.int64)
    X = np.ascontiguousarray(X, dtype=np.float64)
    nr = lib.sd_smoothing_rows(
        _ptr(X, f64p), _ptr(indptr, _i64p), _ptr(indices, _i32p), _ptr(free, _i64p),
        _ptr(local, _i32p), lo, hi, floor, ratio, _ptr(count, _i64p), _ptr(data, f64p),
        _ptr(idx, _i32p), _ptr(d, f64p), _ptr(wc, f64p), _ptr(ring_rows, _i64p),
        _ptr(ring_cols, _i32p), _ptr(ring_w, f64p))
    if nr < 0:
        return None                               # no memory there: numpy's path says so
    n_in = room - nr
    # the ring's entries are few: copies, not views that would hold the rooms sized for all
    return {"count": count, "data": data[:n_in + m], "idx": idx[:n_in + m], "d": d, "wc": wc,
            "ring_rows": ring_rows[:nr].copy(), "ring_cols": ring_cols[:nr].copy(),
            "ring_w": ring_w[:nr].copy()}


def _is(a, dtype, ndim) -> bool:
    return isinstance(a, np.ndarray) and a.dtype == dtype and a.ndim == ndim and \
        a.flags.c_contiguous


def bend_drag_rows(cm1, sn, d1, d2, w, anchor2, e1, e2, rest, flat, lo: int, hi: int,
                   Uf) -> bool:
    """A bend drag's region rows ``lo:hi`` written into the flat positions ``Uf`` by the
    kernels (``bend._drag_positions``' arithmetic after its float32 cosines ``cm1`` (less 1)
    and sines ``sn``, the same float64 operations in the same order: bitwise its result);
    False without the kernels or where an array is not of the kind they read (the caller's
    numpy code then runs)."""
    lib = library()
    if lib is None:
        return False
    r = len(d1)
    if not (_is(cm1, np.float32, 1) and _is(sn, np.float32, 1) and len(cm1) == hi - lo
            and len(sn) == hi - lo and _is(d1, np.float64, 1) and _is(d2, np.float64, 1)
            and len(d2) == r and _is(w, np.complex128, 1) and len(w) == hi - lo
            and _is(anchor2, np.complex128, 1) and len(anchor2) == r
            and _is(rest, np.float64, 2) and rest.shape == (r, 3)
            and _is(flat, np.int64, 2) and flat.shape == (r, 3) and _is(Uf, np.float64, 1)
            and 0 <= lo <= hi <= r):
        return False
    f64p, f32p = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_float)
    e1 = np.ascontiguousarray(e1, dtype=np.float64)
    e2 = np.ascontiguousarray(e2, dtype=np.float64)
    lib.sd_bend_drag_rows(_ptr(cm1, f32p), _ptr(sn, f32p), _ptr(d1, f64p), _ptr(d2, f64p),
                          _ptr(w, f64p), _ptr(anchor2, f64p), _ptr(e1, f64p), _ptr(e2, f64p),
                          _ptr(rest, f64p), _ptr(flat, _i64p), r, lo, hi, _ptr(Uf, f64p))
    return True


def _faces_kind(F):
    """("i32" or "i64", its pointer type) of the faces ``F`` (C order, int32 or int64)."""
    return ("i32", _i32p) if F.dtype == np.int32 else ("i64", _i64p)


def pair_index_type(F):
    """The integer type of the relaxation's face and pair indices beside the faces ``F``
    (int32 or int64, C order): F's own (int32 below 2**31 faces: half a scan's memory)."""
    return np.int32 if F.dtype == np.int32 and len(F) < 2**31 - 1 else np.int64


def pair_dots(U, F, faces, fa, fb, rest=None, c: float = 0.0) -> np.ndarray | None:
    """``relaxation.pair_dots`` by the kernels, or with ``rest`` the indices of the pairs
    that fold (``relaxation.folded_pairs``): ``F`` int32 or int64 (C order), ``faces``,
    ``fa``, ``fb`` indices (of :func:`pair_index_type` without a copy). None without the
    kernels or where their memory ran out (the numpy path then runs)."""
    lib = library()
    if lib is None:
        return None
    U = np.ascontiguousarray(U, dtype=np.float64)
    kind, ip = _faces_kind(F)
    if kind == "i32" and pair_index_type(F) is not np.int32:
        F = np.ascontiguousarray(F, dtype=np.int64)
        kind, ip = _faces_kind(F)
    it = np.int32 if kind == "i32" else np.int64
    faces, fa, fb = (np.ascontiguousarray(x, dtype=it) for x in (faces, fa, fb))
    f64p = ctypes.POINTER(ctypes.c_double)
    out = np.empty(len(fa), dtype=np.float64 if rest is None else np.int64)
    count = getattr(lib, f"sd_pair_dots_{kind}")(
        _ptr(U, f64p), _ptr(F, ip), _ptr(faces, ip), len(faces), _ptr(fa, ip),
        _ptr(fb, ip), len(fa), None if rest is None else _ptr(rest, f64p), c,
        out.ctypes.data)
    if count < 0:
        return None
    return out if rest is None else out[:count].copy()


def region_faces(F, n: int, movable) -> tuple | None:
    """(faces, fa, fb), of :func:`pair_index_type`: ``relaxation.region_faces`` by the
    kernels (``F`` (m, 3) int32 or int64, C order, vertices in [0, n); ``movable`` (n,)
    bool); None without them or where their memory ran out."""
    lib = library()
    if lib is None:
        return None
    if pair_index_type(F) is not F.dtype.type:
        F = np.ascontiguousarray(F, dtype=np.int64)
    kind, ip = _faces_kind(F)
    it = pair_index_type(F)
    mv = np.ascontiguousarray(movable, dtype=np.uint8)
    faces = np.empty(len(F), dtype=it)
    q = np.zeros(1, dtype=np.int64)
    fa = np.empty(3 * len(F), dtype=it)
    fb = np.empty(3 * len(F), dtype=it)
    count = getattr(lib, f"sd_region_faces_{kind}")(
        _ptr(F, ip), len(F), n, _ptr(mv, ctypes.POINTER(ctypes.c_uint8)), _ptr(faces, ip),
        _ptr(q, _i64p), _ptr(fa, ip), _ptr(fb, ip))
    if count < 0:
        return None
    # Views of the room: its pages past what was written were never touched (not resident).
    return faces[:int(q[0])], fa[:count], fb[:count]


def components(indptr, indices, n: int) -> np.ndarray | None:
    """(n,) labels of the connected components of the symmetric graph (``indptr`` (n + 1,)
    int64, ``indices`` int32 or int64), numbered in the order of each component's smallest
    node: ``topology._components``'s scipy labels (int32, as scipy gives them, below 2**31
    nodes) by the kernels, which run without the GIL; None without them or where their
    memory ran out."""
    lib = library()
    if lib is None:
        return None
    indptr = np.ascontiguousarray(indptr, dtype=np.int64)
    kind = "i32" if indices.dtype == np.int32 and n < 2**31 - 1 else "i64"
    it = np.int32 if kind == "i32" else np.int64
    ip = _i32p if kind == "i32" else _i64p
    indices = np.ascontiguousarray(indices, dtype=it)
    out = np.empty(n, dtype=it)
    count = getattr(lib, f"sd_components_{kind}")(_ptr(indptr, _i64p), _ptr(indices, ip), n,
                                                  _ptr(out, ip))
    if count < 0:
        return None
    return out if kind == "i32" else out.astype(np.int32) if count < 2**31 - 1 else out


def faces_array(F) -> np.ndarray:
    """``F`` as int32 or int64 in C order (a copy only where it is neither)."""
    F = np.asarray(F)
    if F.dtype in (np.int32, np.int64) and F.flags.c_contiguous:
        return F
    return np.ascontiguousarray(F, dtype=np.int64)


def _positions_and_faces(X, F) -> tuple:
    """(X float64 C order, F as :func:`faces_array`, F's kind and pointer type)."""
    F = faces_array(F)
    return (np.ascontiguousarray(X, dtype=np.float64), F) + _faces_kind(F)


def faces_near(X, F, lo, hi) -> np.ndarray | None:
    """The faces of ``F`` (indices, increasing) whose boxes at ``X`` overlap the closed box
    ``lo``..``hi`` (3 each): ``relaxation.faces_near`` by the kernels; None without them."""
    lib = library()
    if lib is None:
        return None
    X, F, kind, ip = _positions_and_faces(X, F)
    f64p = ctypes.POINTER(ctypes.c_double)
    lo = np.ascontiguousarray(lo, dtype=np.float64)
    hi = np.ascontiguousarray(hi, dtype=np.float64)
    out = np.empty(len(F), dtype=np.int64)
    count = getattr(lib, f"sd_faces_near_{kind}")(_ptr(X, f64p), _ptr(F, ip), len(F),
                                                   _ptr(lo, f64p), _ptr(hi, f64p),
                                                   _ptr(out, _i64p))
    return out[:count].copy()


def faces_crossing(V, F, a, b) -> np.ndarray | None:
    """``quality.faces_crossing`` by the kernels (the same booleans): which faces ``a`` pass
    through one of the faces ``b`` sharing no vertex with them; None without the kernels,
    where their memory ran out or at a corner that is not finite (the numpy path then
    runs)."""
    lib = library()
    if lib is None:
        return None
    V, F, kind, ip = _positions_and_faces(V, F)
    f64p = ctypes.POINTER(ctypes.c_double)
    a = np.ascontiguousarray(a, dtype=np.int64)
    b = np.ascontiguousarray(b, dtype=np.int64)
    out = np.empty(len(a), dtype=np.uint8)
    status = getattr(lib, f"sd_faces_crossing_{kind}")(
        _ptr(V, f64p), _ptr(F, ip), _ptr(a, _i64p), len(a), _ptr(b, _i64p), len(b),
        _ptr(out, ctypes.POINTER(ctypes.c_uint8)))
    return None if status < 0 else out.view(bool)


def band_graph(F, nv: int, cand, seeds, local) -> tuple | None:
    """``cuts.band_graph_numpy``'s (band, i, j, e, bf, other, ring) by the kernels: the same
    band, border (bf, other) and ring, and the same arcs (i, j, e) in another order (by their
    first entry's face, not by their side); None without them or where their memory ran
    out."""
    lib = library()
    if lib is None:
        return None
    F = faces_array(F)
    kind, ip = _faces_kind(F)
    cand, seeds, local = (np.ascontiguousarray(a, dtype=np.int64) for a in (cand, seeds, local))
    nc = len(cand)
    band = np.empty(nc, dtype=np.int64)
    arcs = np.empty((3 * nc, 4), dtype=np.int64)
    border = np.empty((3 * nc, 2), dtype=np.int64)
    ring = np.empty(len(local), dtype=np.int64)
    counts = np.zeros(4, dtype=np.int64)
    status = getattr(lib, f"sd_band_graph_{kind}")(
        _ptr(F, ip), nv, _ptr(cand, _i64p), nc, _ptr(seeds, _i64p), len(seeds),
        _ptr(local, _i64p), len(local), _ptr(band, _i64p), _ptr(arcs, _i64p),
        _ptr(border, _i64p), _ptr(ring, _i64p), _ptr(counts, _i64p))
    if status < 0:
        return None
    nb, na, nbd, nr = (int(c) for c in counts)
    a, b = arcs[:na], border[:nbd]
    return band[:nb], a[:, 0], a[:, 1], a[:, 2:], b[:, 0], b[:, 1], ring[:nr]


def patch_components(indptr, indices, of, members, position, start, edges, E) -> \
        np.ndarray | None:
    """``topology._components_of_patches_numpy``'s labels (n,) by the kernels: the vertex
    graph (``indptr``, ``indices``) less the pairs ``E`` (k, 2), through its patches (their
    arrays as ``topology.VertexPatches`` holds them); None without the kernels or where
    their memory ran out."""
    lib = library()
    if lib is None:
        return None
    it = np.int32 if indices.dtype == np.int32 else np.int64
    kind, ip = ("i32", _i32p) if it is np.int32 else ("i64", _i64p)
    indices, of, members, position, edges = (np.ascontiguousarray(a, dtype=it) for a in
                                             (indices, of, members, position, edges))
    indptr = np.ascontiguousarray(indptr, dtype=np.int64)
    start = np.ascontiguousarray(start, dtype=np.int64)
    E = np.ascontiguousarray(E, dtype=np.int64).reshape(-1, 2)
    n = len(of)
    out = np.empty(n, dtype=it)
    count = getattr(lib, f"sd_patch_components_{kind}")(
        n, _ptr(indptr, _i64p), _ptr(indices, ip), len(start) - 1, _ptr(of, ip),
        _ptr(members, ip), _ptr(position, ip), _ptr(start, _i64p), _ptr(edges, ip),
        len(edges), _ptr(E, _i64p), len(E), _ptr(out, ip))
    if count < 0:
        return None
    return out if it is np.int32 or count >= 2**31 - 1 else out.astype(np.int32)


def min_cut_source(C, s: int, t: int) -> np.ndarray | None:
    """The source side of the minimum cut of the capacities ``C`` (a square scipy sparse
    matrix, entries >= 0) between the nodes ``s`` and ``t``: (n,) bool, what the source
    still reaches in the residual graph of a maximum flow (the same set for every maximum
    flow: ``cuts.min_cut_source_scipy``'s); None without the kernels or where their memory
    ran out (the scipy path then runs)."""
    lib = library()
    if lib is None:
        return None
    C = C.tocsr()
    C.sum_duplicates()                                # (sorts each row's indices too)
    n = C.shape[0]
    indptr = np.ascontiguousarray(C.indptr, dtype=np.int64)
    indices = np.ascontiguousarray(C.indices, dtype=np.int64)
    data = np.ascontiguousarray(C.data, dtype=np.int64)
    out = np.empty(n, dtype=np.uint8)
    status = lib.sd_min_cut_source(n, _ptr(indptr, _i64p), _ptr(indices, _i64p),
                                   _ptr(data, _i64p), s, t,
                                   _ptr(out, ctypes.POINTER(ctypes.c_uint8)))
    return None if status < 0 else out.view(bool)
