"""Mesh input and output through pymeshlab (an adapter: the kernels never import it)."""
from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np

from . import files
from .builtin_meshes import GENERATED, IMPLICIT, SAMPLES, builtin_names  # noqa: F401
from .errors import MeshError
from .session import read_session
from .spatial import bounds
from .topology import vertex_normals
from .topology import weld as weld_mesh


def sample_mesh_dir() -> Path:
    """``pymeshlab/tests/sample_meshes`` of the installed wheel (found without importing its
    binding, which is slow to import: docs/SETTINGS.md)."""
    # sys.path's own finder: the import hooks (the filters' binding) stay for the import
    from importlib.machinery import PathFinder
    spec = PathFinder.find_spec("pymeshlab")
    if spec is None or not spec.submodule_search_locations:
        # not installed (or not a package): the import says so as it always did
        import pymeshlab
        return Path(os.path.dirname(pymeshlab.__file__)) / "tests" / "sample_meshes"
    return Path(list(spec.submodule_search_locations)[0]) / "tests" / "sample_meshes"


def plain_obj(path):
    """(V, F) of an OBJ file that holds nothing but comments, ``v x y z`` and ``f a b c``
    lines (triangles, 1-based positive indices), else None: what pymeshlab reads from such a
    file (bitwise, tested on the samples), without importing pymeshlab. The builtin samples
    use it; other files go through pymeshlab, which reads every OBJ dialect."""
    try:
        text = Path(path).read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError):
        return None
    vs, fs = [], []
    for line in text.splitlines():
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        if parts[0] == "v" and len(parts) == 4:
            vs.append(parts[1:])
        elif parts[0] == "f" and len(parts) == 4 and all(q.isdigit() for q in parts[1:]):
            fs.append(parts[1:])
        else:
            return None
    try:
        V = np.array(vs, dtype=np.float64).reshape(-1, 3)
    except ValueError:
        return None
    F = np.array(fs, dtype=np.int64).reshape(-1, 3) - 1
    if not len(F) or F.min() < 0 or F.max() >= len(V):
        return None
    return V, F


def implicit_mesh(expr, lo, hi, voxel):
    """(V, F) of the implicit surface ``expr`` = 0 (muparser, in x, y, z) in the box ``lo`` ..
    ``hi`` by pymeshlab's marching cubes at ``voxel``, duplicate vertices merged.

    Kept in a cache (``$XDG_CACHE_HOME/sketchdeform/builtin``, else ``~/.cache``), keyed by
    the expression, the box, the voxel and pymeshlab's version: the figure costs seconds of
    marching cubes, once per machine instead of once per process (every test, batch task and
    Dask worker). The cached arrays are the computed ones, bitwise; a cache that cannot be
    read or written is passed by."""
    import hashlib
    from importlib.metadata import PackageNotFoundError, version
    try:
        pm = version("pymeshlab")
    except PackageNotFoundError:
        pm = "?"
    key = hashlib.sha1(repr((expr, tuple(map(float, lo)), tuple(map(float, hi)),
                             float(voxel), pm)).encode()).hexdigest()[:20]
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / \
        "sketchdeform" / "builtin" / f"{key}.npz"
    try:
        with np.load(cache) as z:
            return z["V"].copy(), z["F"].copy()
    except (OSError, ValueError, KeyError):
        pass
    V, F = _marching_cubes(expr, lo, hi, voxel)
    try:
        cache.parent.mkdir(parents=True, exist_ok=True)
        tmp = cache.with_name(f".{cache.stem}.{os.getpid()}.npz")
        np.savez(tmp, V=V, F=F)
        os.replace(tmp, cache)
    except OSError:
        pass
    return V, F


def _marching_cubes(expr, lo, hi, voxel):
    import pymeshlab
    ms = pymeshlab.MeshSet()
    ms.create_implicit_surface(expr=expr, voxelsize=voxel, minx=lo[0], miny=lo[1], minz=lo[2],
                               maxx=hi[0], maxy=hi[1], maxz=hi[2])
    ms.meshing_remove_duplicate_vertices()
    m = ms.current_mesh()
    return m.vertex_matrix().astype(np.float64), m.face_matrix().astype(np.int64)


class MeshFile:
    """A mesh as it was read: the input's vertices and faces (count and order as in the file,
    nothing welded), and what pymeshlab read beside them (colours, texture coordinates,
    quality, polygons), so that a result can be written like its input
    (:func:`save_result`).

    Attributes
    ----------
    V : (n, 3) float64 array
    F : (m, 3) int32 array
    path : Path or None
        The file (None for a generated ``builtin:`` mesh).
    meshset : pymeshlab.MeshSet or None
        The MeshSet it was read into, where pymeshlab read it.
    """

    def __init__(self, V, F, path=None, meshset=None):
        self.V, self.F, self.path, self.meshset = V, F, path, meshset


def read_mesh(spec: str) -> MeshFile:
    """The mesh ``builtin:NAME`` or a mesh file pymeshlab loads, as it is in the file."""
    V, F, ms, path = _load(spec)
    return MeshFile(V, F, path, ms)


def load_mesh(spec: str, weld: bool = True, log=None):
    """Vertices and faces of ``builtin:NAME`` or of a mesh file pymeshlab loads, coincident
    vertices welded (``weld``; a triangle soup from a scanner or an exporter then bends like
    the surface it shows; ``log(message)``, when given, hears how many). What is shown or
    sketched on works on this; what is written keeps the file's vertices (:func:`read_mesh`,
    ``sketch.replay``).

    Returns
    -------
    V : (n, 3) float64 array
    F : (m, 3) int32 array
    """
    V, F, _, _ = _load(spec)
    if not weld:
        return V, F
    w = weld_mesh(V, F)
    if w.merged:
        msg = (f"{spec}: welded {w.merged} coincident vertices ({len(V)} -> {len(w.V)}) so "
               f"that the surface is connected")
        if log is not None:
            log(msg)
    return w.V, w.F


def _load(spec: str):
    """(V, F, MeshSet or None, path or None) of a mesh spec."""
    if spec.startswith("builtin:"):
        name = spec[len("builtin:"):]
        if name in GENERATED:
            return (*GENERATED[name](), None, None)
        if name in IMPLICIT:
            return (*implicit_mesh(*IMPLICIT[name]), None, None)
        if name in SAMPLES:
            spec = str(sample_mesh_dir() / SAMPLES[name])
            plain = plain_obj(spec) if spec.endswith(".obj") else None
            if plain is not None:                     # what pymeshlab reads, without it
                return (*check_mesh(plain[0], plain[1], spec), None, Path(spec))
        else:
            raise MeshError(f"mesh: unknown builtin {name!r}; use one of "
                            f"{', '.join('builtin:' + n for n in builtin_names())}")
    if not Path(spec).is_file():
        raise MeshError(f"mesh: no such file {spec!r}; give a path relative to the session file "
                        f"or a builtin:NAME")
    if spec.endswith(".sdmesh"):                      # the MeshLab plugin's exact hand-off
        return (*check_mesh(*read_sdmesh(spec), spec), None, Path(spec))
    declared = check_mesh_file(spec)                  # before pymeshlab's importers see it
    if spec.lower().endswith(".ply"):
        plain = plain_ply(spec)
        if plain is not None:                         # what pymeshlab reads, without it
            return (*check_mesh(plain[0], plain[1], spec), None, Path(spec))
    import pymeshlab
    ms = pymeshlab.MeshSet()
    try:
        ms.load_new_mesh(spec)
    except pymeshlab.PyMeshLabException as e:
        text = str(e)                            # several lines; the reader's own is the last
        why = text.split("Error details:")[-1] if "Error details:" in text else text
        why = " ".join(why.split()) or "no reason given"
        raise MeshError(f"mesh: pymeshlab cannot load {spec!r} ({why}); give a mesh file "
                        f"(ply, obj, off, stl, ...)") from None
    m = ms.current_mesh()
    if declared is not None and m.vertex_number() != declared and _big_endian_doubles(spec):
        raise MeshError(f"mesh: {spec} is a big-endian PLY with double properties, which "
                        f"pymeshlab misreads ({m.vertex_number()} of its {declared} vertices); "
                        f"write it little-endian (or with float properties)")
    if declared is not None and m.vertex_number() != declared:
        raise MeshError(f"mesh: {spec} declares {declared} vertices but {m.vertex_number()} "
                        f"could be read (some are not numbers); fix the file")
    return (*check_mesh(m.vertex_matrix(), m.face_matrix(), spec), ms, Path(spec))


def _big_endian_doubles(path) -> bool:
    """Whether ``path`` is a big-endian PLY with a double property (pymeshlab 2025.07 reads
    fewer vertices and faces than such a file has)."""
    try:
        with open(path, "rb") as f:
            fmt, elements, _ = _ply_header(f.read(1 << 16), Path(path).name)
    except (OSError, MeshError):
        return False
    return fmt == b"binary_big_endian" and any(
        t == "f8" or (isinstance(t, tuple) and "f8" in t) for _, _, props in elements
        for _, t in props)


def plain_ply(path):
    """(V, F) of a binary PLY that holds nothing but what :func:`_write_ply` writes
    (little-endian; big-endian is read too, and written little-endian, as MeshLab writes
    it): one vertex element of exactly x, y, z (all float or all double), then one face
    element of exactly one list of corner indices (uchar count, int or uint indices), every
    face a triangle. None for any other PLY: pymeshlab reads those, and the result keeps
    what they hold (normals, colours, quality, texture coordinates, polygons). Read straight
    from the bytes, these are the numbers pymeshlab's reader gives (a float widened to a
    double exactly), without its MeshSet: the result is then written by :func:`_write_ply`,
    as MeshLab would write it (docs/SPEED.md). Call after :func:`check_mesh_file`."""
    try:
        data = Path(path).read_bytes()
        fmt, elements, start = _ply_header(data, Path(path).name)
    except (OSError, MeshError):
        return None
    if fmt not in (b"binary_little_endian", b"binary_big_endian") or len(elements) != 2:
        return None
    order = "<" if fmt == b"binary_little_endian" else ">"
    (ve, nv, vprops), (fe, nf, fprops) = elements
    types = {t for _, t in vprops}
    if ve != b"vertex" or fe != b"face" or [p for p, _ in vprops] != [b"x", b"y", b"z"] or \
            len(types) != 1 or types - {"f4", "f8"}:
        return None
    if len(fprops) != 1 or fprops[0][0] not in _CORNERS or fprops[0][1] not in (("u1", "i4"),
                                                                            ("u1", "u4")):
        return None
    vt = np.dtype(vprops[0][1]).newbyteorder(order)
    face = np.dtype([("n", "u1"), ("v", np.dtype(fprops[0][1][1]).newbyteorder(order), (3,))])
    at = start + nv * 3 * vt.itemsize
    if nv <= 0 or nf <= 0 or at + nf * face.itemsize > len(data):
        return None
    faces = np.frombuffer(data, face, nf, at)
    if not np.all(faces["n"] == 3):
        return None                                   # polygons: pymeshlab keeps them
    V = np.frombuffer(data, vt, 3 * nv, start).astype(np.float64).reshape(nv, 3)
    F = faces["v"].astype(np.int32)
    if F.min() < 0 or F.max() >= nv:
        return None
    return V, F


def check_mesh_file(path) -> int | None:
    """Check an untrusted mesh file before pymeshlab's importers read it (they crash the
    process on an out-of-range face index or allocate whatever a header claims): OBJ vertices
    must be finite numbers and face indices in range; OFF and PLY counts must fit the file;
    OFF face indices in range; a binary STL's size must match its triangle count.

    Returns
    -------
    n : int or None
        The number of vertices the file declares (OBJ, OFF, PLY), to compare with what is
        read; None for other formats.
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in (".obj", ".off", ".ply", ".stl"):
        return None
    data = p.read_bytes()
    name = p.name
    if ext == ".obj":
        return _check_obj(data, name)
    if ext == ".off":
        return _check_off(data, name)
    if ext == ".ply":
        return _check_ply(data, name)
    _check_stl(data, name)
    return None


def _bad(name, what):
    return MeshError(f"mesh: {name}: {what}; the file is damaged or not what its extension "
                     f"says")


def _numbers(tokens, dtype, name, what):
    try:
        return np.array(tokens, dtype=dtype)
    except (ValueError, OverflowError):
        raise _bad(name, f"{what} that are not numbers") from None


#: Bytes of an OBJ checked at a time (the check's memory is a few times this, whatever the
#: file's size).
OBJ_CHECK_BLOCK = 1 << 22


def _check_obj(data, name) -> int:
    nv, lo, hi, zero = 0, 0, 0, False
    start = 0
    while start < len(data):
        end = data.find(b"\n", min(len(data), start + OBJ_CHECK_BLOCK))
        end = len(data) if end < 0 else end + 1
        block = data[start:end]
        start = end
        lines = [ln.lstrip() for ln in block.splitlines()]  # "  f 1 2 3" is a face line too
        vs = [ln.split() for ln in lines if ln[:2] == b"v " or ln[:2] == b"v\t"]
        if any(len(v) < 4 for v in vs):
            raise _bad(name, "a 'v' line with fewer than three coordinates")
        X = _numbers([t for v in vs for t in v[1:4]], np.float64, name, "vertex coordinates")
        if not np.all(np.isfinite(X)):
            raise _bad(name, "vertex coordinates that are NaN or infinite")
        nv += len(vs)
        idx = [t.split(b"/")[0] for ln in lines if ln[:2] in (b"f ", b"f\t")
               for t in ln.split()[1:]]
        I = _numbers(idx, np.int64, name, "face indices")
        if len(I):
            lo, hi, zero = min(lo, int(I.min())), max(hi, int(I.max())), zero or bool(
                np.any(I == 0))
    if zero or hi > nv or lo < -nv:
        raise _bad(name, f"face indices outside 1..{nv} (the file has {nv} vertices)")
    return nv


def _header_lines(data):
    for ln in data.splitlines():
        ln = ln.split(b"#")[0].strip()
        if ln:
            yield ln


def _check_off(data, name) -> int:
    it = _header_lines(data)
    head = next(it, b"")
    if not head.endswith(b"OFF"):
        raise _bad(name, "no OFF header")
    rest = head[:-3].split()                       # "OFF 8 6 0" on one line is allowed too
    toks = rest if len(rest) >= 2 else next(it, b"").split()
    c = _numbers(toks[:3], np.int64, name, "counts")
    if len(c) < 2 or np.any(c < 0):
        raise _bad(name, "vertex and face counts that are missing or negative")
    nv, nf = int(c[0]), int(c[1])
    body = [ln for ln in it]
    if len(body) < nv + nf:
        raise _bad(name, f"counts of {nv} vertices and {nf} faces but {len(body)} data lines")
    for ln in body[nv:nv + nf]:
        f = ln.split()
        k = _numbers(f[:1], np.int64, name, "face sizes")
        if len(k) == 0 or k[0] < 3 or len(f) < 1 + k[0]:
            raise _bad(name, "a face line that is not 'n i1 .. in' with n >= 3")
        ids = _numbers(f[1:1 + int(k[0])], np.int64, name, "face indices")
        if np.any(ids < 0) or np.any(ids >= nv):
            raise _bad(name, f"face indices outside 0..{nv - 1}")
    X = _numbers([t for ln in body[:nv] for t in ln.split()[:3]], np.float64, name,
                 "vertex coordinates")
    if len(X) != 3 * nv or not np.all(np.isfinite(X)):
        raise _bad(name, "vertex coordinates that are missing, NaN or infinite")
    return nv


_PLY_TYPES = {b"char": "i1", b"int8": "i1", b"uchar": "u1", b"uint8": "u1", b"short": "i2",
              b"int16": "i2", b"ushort": "u2", b"uint16": "u2", b"int": "i4", b"int32": "i4",
              b"uint": "u4", b"uint32": "u4", b"float": "f4", b"float32": "f4",
              b"double": "f8", b"float64": "f8"}

#: The most corners a PLY face may list (a polygon with more is taken for damage).
PLY_MAX_CORNERS = 4096
_CORNERS = (b"vertex_indices", b"vertex_index")


def _ply_header(data, name):
    """A PLY's header: (format, elements, start), ``elements`` a list of (name, count,
    [(property, numpy type | (count type, item type))]) (None: a type PLY does not name),
    ``start`` where the data begins (after ``end_header``'s line)."""
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise _bad(name, "no PLY header")
    elements: list = []
    fmt = b"ascii"
    for ln in data[:end].splitlines():
        f = ln.split()
        if len(f) >= 2 and f[0] == b"format":
            fmt = f[1]
        if len(f) == 3 and f[0] == b"element":
            n = _numbers(f[2:3], np.int64, name, "element counts")
            elements.append((f[1], int(n[0]), []))
        elif len(f) >= 3 and f[0] == b"property" and elements:
            if f[1] == b"list" and len(f) >= 5:
                elements[-1][2].append((f[4], (_PLY_TYPES.get(f[2]), _PLY_TYPES.get(f[3]))))
            else:
                elements[-1][2].append((f[2], _PLY_TYPES.get(f[1])))
    return fmt, elements, data.find(b"\n", end) + 1


def _check_ply(data, name) -> int:
    fmt, elements, start = _ply_header(data, name)
    counts = {el.decode("ascii", "replace"): n for el, n, _ in elements}
    size = len(data) - data.find(b"end_header")
    for el, n in counts.items():
        if n < 0 or n > size:
            raise _bad(name, f"a header that claims {n} {el} elements in {size} bytes")
    if fmt in (b"binary_little_endian", b"binary_big_endian"):
        _check_ply_binary(data, start, elements, "<" if b"little" in fmt else ">",
                          counts.get("vertex", 0), name)
    return counts.get("vertex", 0)


def _check_ply_binary(data, at, elements, order, nv, name) -> None:
    """Walk a binary PLY's elements: every list's count sane and inside the file, and the
    faces' corner indices in range (pymeshlab's reader trusts both: a huge count overflows
    its buffer and aborts the process)."""
    for el, n, props in elements:
        if any(t is None or (isinstance(t, tuple) and None in t) for _, t in props):
            raise _bad(name, f"a PLY property type it does not know in element {el!r}")
        lists = [i for i, (_, t) in enumerate(props) if isinstance(t, tuple)]
        if not lists:
            stride = sum(np.dtype(t).itemsize for _, t in props)
            at += n * stride
            if at > len(data):
                raise _bad(name, f"binary {el.decode('ascii', 'replace')} data shorter than "
                                 f"its header says")
            continue
        at = _walk_ply_lists(data, at, el, n, props, order, nv, name)


def _walk_ply_lists(data, at, el, n, props, order, nv, name) -> int:
    """The offset after ``n`` records of an element with list properties: first as if every
    list had the first record's counts (one strided view; every polygon mesh of one face
    size), else record by record."""
    def dt(t):
        return np.dtype(t).newbyteorder(order)
    first = at
    fields: list = []
    for p, t in props:                                    # the first record's layout
        if isinstance(t, tuple):
            c = np.frombuffer(data, dt(t[0]), 1, at) if at + dt(t[0]).itemsize <= len(data) \
                else np.zeros(0)
            if len(c) == 0:
                raise _bad(name, "binary face data shorter than its header says")
            k = int(c[0])
            fields.append((p, t, k))
            at += dt(t[0]).itemsize + max(k, 0) * dt(t[1]).itemsize
        else:
            fields.append((p, t, None))
            at += dt(t).itemsize
    stride = at - first
    is_faces = el in (b"face", b"faces")
    if all(k is None or 0 <= k <= PLY_MAX_CORNERS for _, _, k in fields) and \
            first + n * stride <= len(data):
        rec: list = []
        for p, t, k in fields:
            if k is None:
                rec.append((p.decode("ascii", "replace"), dt(t)))
            else:
                rec.append((p.decode("ascii", "replace") + "#n", dt(t[0])))
                rec.append((p.decode("ascii", "replace"), dt(t[1]), (k,)))
        try:
            arr = np.frombuffer(data, np.dtype(rec), n, first)
        except ValueError:
            arr = None
        if arr is not None and all(k is None or np.all(arr[p.decode("ascii", "replace") + "#n"]
                                                       == k) for p, _, k in fields):
            if is_faces:
                for p, _, k in fields:
                    if k is not None and n and k and p in _CORNERS:
                        ids = arr[p.decode("ascii", "replace")]
                        if k < 3 or ids.min() < 0 or ids.max() >= nv:
                            raise _bad(name, f"faces with fewer than 3 corners or corner "
                                             f"indices outside 0..{nv - 1}")
            return first + n * stride
    at = first                                            # mixed face sizes: one by one
    for _ in range(n):
        for p, t in props:
            if not isinstance(t, tuple):
                at += dt(t).itemsize
                continue
            ct, it = dt(t[0]), dt(t[1])
            if at + ct.itemsize > len(data):
                raise _bad(name, "binary face data shorter than its header says")
            k = int(np.frombuffer(data, ct, 1, at)[0])
            at += ct.itemsize
            if not 0 <= k <= PLY_MAX_CORNERS or at + k * it.itemsize > len(data):
                raise _bad(name, f"a face that lists {k} corners (at most "
                                 f"{PLY_MAX_CORNERS}, inside the file)")
            if is_faces and k and p in _CORNERS:
                ids = np.frombuffer(data, it, k, at)
                if k < 3 or ids.min() < 0 or ids.max() >= nv:
                    raise _bad(name, f"faces with fewer than 3 corners or corner indices "
                                     f"outside 0..{nv - 1}")
            at += k * it.itemsize
    return at


def _check_stl(data, name) -> None:
    if data[:5].lower() == b"solid" and b"facet" in data[:1000]:
        return                                          # ASCII STL
    if len(data) < 84:
        raise _bad(name, "a binary STL shorter than its header")
    n = int(np.frombuffer(data[80:84], "<u4")[0])
    if len(data) < 84 + 50 * n:
        raise _bad(name, f"a binary STL that claims {n} triangles in {len(data)} bytes")


def load_session(path, mesh=None, log=None):
    """A stroke session and the mesh it replays on: the session's ``mesh`` (relative to the
    session file) or ``mesh`` when given (a path relative to the working folder, or
    ``builtin:NAME``). The one "read session, load mesh" of the command line, the live window
    and the harness.

    Returns
    -------
    session : session.Session
    V : (n, 3) float64 array
    F : (m, 3) int32 array
    """
    session = read_session(path)
    V, F = load_mesh(str(mesh) if mesh else session.mesh_path(), log=log)
    return session, V, F


def read_session_mesh(path, mesh=None):
    """A stroke session and its mesh as the file has it (:func:`read_mesh`): what the command
    line replays and writes back like the input."""
    session = read_session(path)
    return session, read_mesh(str(mesh) if mesh else str(session.mesh_path()))


def check_mesh(V, F, name="mesh"):
    """Checked float64 vertices and int32 faces."""
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F)
    if V.ndim != 2 or V.shape[1] != 3 or len(V) == 0:
        raise MeshError(f"{name}: needs vertices, an (n, 3) array; got shape {V.shape}")
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
        raise MeshError(f"{name}: needs triangle faces, an (m, 3) array; got shape {F.shape} "
                        f"(a point cloud cannot be deformed by sketching)")
    if not np.all(np.isfinite(V)):
        raise MeshError(f"{name}: vertex coordinates contain NaN or infinite numbers")
    if F.min() < 0 or F.max() >= len(V):
        raise MeshError(f"{name}: face indices out of range")
    _check_magnitudes(V, name)
    return V, F.astype(np.int32, copy=False)


#: The largest coordinate a mesh may have (the spatial kernels square coordinates in float32,
#: which ends at 3.4e38: 1e15 keeps their squares far inside it).
MAX_COORDINATE = 1e15

#: The farthest a mesh may lie from the origin in units of its own size: double precision holds
#: 16 digits, so a mesh 1e9 of its sizes away keeps 7 digits of its shape, below that the bend
#: is rounding noise.
MAX_OFFSET_RATIO = 1e9


def _check_magnitudes(V, name):
    """Refuse coordinates that double precision cannot bend: beyond ``MAX_COORDINATE``, or a
    mesh farther from the origin than ``MAX_OFFSET_RATIO`` times its size."""
    lo, hi = bounds(V)
    big = float(max(np.abs(lo).max(), np.abs(hi).max()))
    if big > MAX_COORDINATE:
        raise MeshError(f"{name}: coordinates up to {big:.3g}, more than {MAX_COORDINATE:.0e}; "
                        f"scale the mesh down (in MeshLab: Transform: Scale) before deforming it")
    size = float(np.linalg.norm(hi - lo))
    centre = float(np.abs(0.5 * (hi + lo)).max())
    if centre > MAX_OFFSET_RATIO * size:
        raise MeshError(f"{name}: the mesh lies {centre:.3g} from the origin, more than "
                        f"{MAX_OFFSET_RATIO:.0e} times its size ({size:.3g}): double precision "
                        f"cannot bend it there; move it near the origin first (in MeshLab: "
                        f"Transform: Translate, Center on bbox)")


#: Extensions of the mesh formats the output may have: each holds faces (a point-cloud format
#: such as .xyz would drop them) and pymeshlab writes it (.sdmesh: the plugin's exact one).
MESH_FORMATS = (".ply", ".obj", ".off", ".stl", ".wrl", ".dae", ".x3d", ".3ds", ".sdmesh")

#: What a written file may hold beyond positions and faces: nothing the input did not have,
#: so pymeshlab is told not to add colours, quality, normals or texture coordinates.
_NO_EXTRAS = ("save_vertex_color", "save_vertex_quality", "save_vertex_normal",
              "save_vertex_radius", "save_face_color", "save_face_quality", "save_wedge_color",
              "save_wedge_texcoord", "save_wedge_normal", "save_polygonal")
_FLAGS: dict = {}


def check_output_path(path) -> Path:
    """``path`` as an output mesh: a known extension of a format that holds faces."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in MESH_FORMATS:
        what = "has no extension" if not ext else f"ends in {ext!r}"
        hint = " (a point-cloud format: it cannot hold faces)" if ext in (
            ".xyz", ".pts", ".asc", ".e57", ".ptx", ".pcd") else ""
        raise MeshError(f"{path}: the output {what}{hint}; give a mesh file ending in "
                        f"{', '.join(MESH_FORMATS)}")
    return path


def save_mesh(path, V, F):
    """Write a mesh (format by the extension, one of :data:`MESH_FORMATS`), positions and faces
    only, atomically (:func:`atomic_write`)."""
    path = check_output_path(path)
    return atomic_write(path, lambda tmp: _write(tmp, path.suffix.lower(), V, F))


def atomic_write(path, write) -> Path:
    """Write the mesh file ``path`` through ``write(tmp)`` atomically (``files.atomic_write``:
    whatever was at ``path`` survives every failure, the new file gets the umask's
    permissions, the folder must exist); a format whose writer does not report a full disk
    must end complete (:func:`_check_complete`)."""
    return files.atomic_write(path, write, check=_check_complete, error=MeshError,
                              leftovers=(".mtl",))     # pymeshlab's OBJ writes one beside


#: How the formats whose writers do not report a failed write end (pymeshlab's COLLADA and
#: X3D writers leave a truncated file on a full disk and say nothing).
_CLOSING = {".dae": b"</COLLADA>", ".x3d": b"</X3D>"}


def _check_complete(tmp, path: Path) -> None:
    """A written file of a format in :data:`_CLOSING` must end with its closing tag."""
    end = _CLOSING.get(path.suffix.lower())
    if end is None:
        return
    with open(tmp, "rb") as f:
        f.seek(max(0, os.path.getsize(tmp) - 256))
        tail = f.read().rstrip()
    if not tail.endswith(end):
        raise MeshError(f"{path}: the mesh was written only in part (it does not end with "
                        f"{end.decode()}: the disk is full or a file size limit was hit); "
                        f"free some space")


def save_result(path, source: MeshFile, U, F, origin=None) -> Path:
    """Write the result (``U``, ``F``) of an operation on ``source`` like ``source``: the
    input's vertices (count and order), faces (polygons too) and attributes (vertex colours,
    texture coordinates per vertex and per wedge, quality, face colours), with positions
    moved and normals recomputed. An OBJ from an OBJ is the input file with its ``v`` (and
    ``vn``) lines rewritten, every other line as it was (groups, materials, UVs, polygons);
    a plain PLY (:func:`plain_ply`: positions and triangles only) is written by
    :func:`_write_ply`; other formats are written by pymeshlab from the MeshSet the input was
    read into.

    A refined result comes with its ``origin`` (``refinement.InputOrigin``, from
    ``sketch.replay_mesh``): the input's vertices first, then the new ones, whose attributes
    are interpolated from the input's (per vertex, per wedge within each face) and whose
    faces take their parent face's; an OBJ then keeps every line but the polygons that were
    split, which become the triangles they were split into, in their place. A refined result
    without an origin, or one of a generated mesh, is written like :func:`save_mesh`."""
    path = check_output_path(path)
    ext = path.suffix.lower()
    same = F is source.F or (F.shape == source.F.shape and np.array_equal(F, source.F))
    if origin is not None and not same and ext != ".sdmesh" and source.meshset is not None:
        if ext == ".obj" and source.path is not None and source.path.suffix.lower() == ".obj":
            lines = _obj_refined(source, U, F, origin)
            if lines is not None:
                return atomic_write(path, lambda tmp: _write_lines(tmp, lines))
        return atomic_write(path, lambda tmp: _write_refined(tmp, ext, source, U, F, origin))
    if not same or len(U) != len(source.V) or ext == ".sdmesh":
        return save_mesh(path, U, F)
    if ext == ".obj" and source.path is not None and source.path.suffix.lower() == ".obj":
        lines = _obj_like(source.path, source.V, U, F)
        if lines is not None:
            return atomic_write(path, lambda tmp: _write_lines(tmp, lines))
    if source.meshset is None:
        return save_mesh(path, U, F)
    return atomic_write(path, lambda tmp: _write_meshset(tmp, ext, source, U))


def _write_lines(tmp, lines):
    with open(tmp, "w", encoding="utf-8", newline="\n") as f:    # errors: files.atomic_write
        f.writelines(lines)


def _obj_like(src: Path, V, U, F, normals=None):
    """The lines of the OBJ ``src`` with the positions ``U`` (its ``v`` lines, in order; a
    vertex that did not move keeps its line as it was) and, where it has ``vn`` lines, the
    normals of the moved mesh (area-weighted, per vertex, each ``vn`` taking the normal of the
    vertex its face corners give it). None where the file's ``v`` lines are not ``V`` (then
    pymeshlab's writer is used). ``normals``: the vertex normals to write, where the caller
    has them (a refined mesh's, at the input's vertices)."""
    try:
        text = src.read_text(encoding="utf-8", errors="surrogateescape")
    except OSError:
        return None
    lines = text.splitlines(keepends=True)
    vrows = [i for i, line in enumerate(lines) if line.startswith("v ") or line.startswith("v\t")]
    if len(vrows) != len(V):
        return None
    try:
        P = np.array([lines[i].split()[1:4] for i in vrows], dtype=np.float64)
    except ValueError:
        return None
    if P.shape != V.shape or not np.array_equal(P, V):
        return None
    moved = np.flatnonzero(np.any(U != V, axis=1))
    for i, (x, y, z) in zip(moved.tolist(), U[moved].tolist(), strict=True):
        tail = lines[vrows[i]].split()[4:]          # shortest round-trip text of each double
        lines[vrows[i]] = " ".join(["v", repr(x), repr(y), repr(z), *tail]) + "\n"
    nrows = [i for i, line in enumerate(lines) if line.startswith("vn ")]
    if nrows and len(moved):
        N = vertex_normals(U, F) if normals is None else normals
        owner = np.full(len(nrows), -1, dtype=np.int64)
        nv = 0
        nn = 0
        for line in lines:
            if line.startswith("v "):
                nv += 1
            elif line.startswith("vn "):
                nn += 1
            elif line.startswith("f "):
                for corner in line.split()[1:]:
                    ids = corner.split("/")
                    if len(ids) == 3 and ids[2]:
                        v, n = int(ids[0]), int(ids[2])
                        v = v - 1 if v > 0 else nv + v
                        n = n - 1 if n > 0 else nn + n
                        if 0 <= n < len(owner) and 0 <= v < len(N):
                            owner[n] = v
        for k in np.flatnonzero(owner >= 0).tolist():
            x, y, z = N[owner[k]].tolist()
            lines[nrows[k]] = f"vn {x!r} {y!r} {z!r}\n"
    return lines


def _obj_refined(source: MeshFile, U, F, origin):
    """The lines of the OBJ a refined result is written as: the input's lines (its ``v``
    lines moved, its ``vn`` recomputed) with each polygon that was split replaced, in its
    place, by the triangles it became; new corners get new ``v``, ``vt`` (interpolated in
    the polygon's own texture coordinates) and ``vn`` lines after the last of each kind.
    None where the file's faces cannot be matched with the triangles pymeshlab read (relative
    indices, a polygon whose triangles are not of its corners): pymeshlab's writer is used
    then."""
    n = origin.n_input
    N = vertex_normals(U, F)
    lines = _obj_like(source.path, source.V, U[:n], None, normals=N[:n])
    if lines is None:
        return None
    counts = {"v": 0, "vt": 0, "vn": 0}
    last = {"v": -1, "vt": -1, "vn": -1}
    rows: list[int] = []                  # per input triangle: its line,
    tri_corners: list[tuple] = []         # and its corners' (v, vt, vn)
    uv: list[tuple[float, float]] = []
    F_in = np.asarray(source.F)
    for i, line in enumerate(lines):
        head = line.split(None, 1)[0] if line.strip() else ""
        if head in counts:
            counts[head] += 1
            last[head] = i
            if head == "vt":
                parts = line.split()
                try:
                    uv.append((float(parts[1]), float(parts[2]) if len(parts) > 2 else 0.0))
                except (ValueError, IndexError):
                    return None
        elif head == "f":
            corners = []
            for token in line.split()[1:]:
                ids = (token.split("/") + ["", ""])[:3]
                try:
                    v, vt, vn = (int(x) - 1 if x else -1 for x in ids)
                except ValueError:
                    return None
                if v < 0 or vt < -1 or vn < -1:
                    return None                          # relative indices: not handled here
                corners.append((v, vt, vn))
            # pymeshlab reads a polygon of k corners as k - 2 triangles of its corners, in
            # the file's order (a fan, or ear by ear where it is not convex)
            at = {c[0]: c for c in reversed(corners)}
            for _ in range(len(corners) - 2):
                k = len(rows)
                if k >= len(F_in) or any(int(v) not in at for v in F_in[k]):
                    return None
                rows.append(i)
                tri_corners.append(tuple(at[int(v)] for v in F_in[k]))
    if len(tri_corners) != len(F_in):
        return None
    TC = np.array(tri_corners, dtype=np.int64)            # (m, 3, 3): corner, (v, t, n)
    if not np.array_equal(TC[:, :, 0], F_in):
        return None
    lineage = origin.lineage
    parent, W = lineage.parent, lineage.weights
    m = len(F_in)
    eye = np.broadcast_to(np.eye(3), (m, 3, 3))
    changed = np.zeros(m, dtype=bool)
    changed[parent[m:]] = True
    changed[:m] |= np.any(W[:m] != eye, axis=(1, 2)) | (parent[:m] != np.arange(m))
    tri_line = np.asarray(rows, dtype=np.int64)
    changed_lines = set(tri_line[changed].tolist())
    UV = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    new_v = [f"v {x!r} {y!r} {z!r}\n" for x, y, z in U[n:].tolist()]
    new_vt: list[str] = []
    new_vn: list[str] = []
    vt_of: dict[tuple[float, float], int] = {}
    vn_of: dict[int, int] = {}
    out_of_line: dict[int, list[str]] = {i: [] for i in changed_lines}
    for f in np.flatnonzero(np.isin(tri_line[parent], list(changed_lines))).tolist():
        p = parent[f]
        parts = []
        for c in range(3):
            w = W[f, c]
            j = int(np.argmax(w))
            unit = w[j] == 1.0
            v = int(F[f, c])
            token = str(v + 1)
            has_t, has_n = TC[p, 0, 1] >= 0, TC[p, 0, 2] >= 0
            if has_t or has_n:
                if unit:
                    t = int(TC[p, j, 1])
                elif has_t:
                    if np.any(TC[p, :, 1] >= len(UV)):
                        return None
                    x, y = (w @ UV[TC[p, :, 1]]).tolist()
                    t = vt_of.setdefault((x, y), counts["vt"] + len(new_vt))
                    if t == counts["vt"] + len(new_vt):
                        new_vt.append(f"vt {x!r} {y!r}\n")
                token += "/" + (str(t + 1) if has_t else "")
            if has_n:
                if unit:
                    k = int(TC[p, j, 2])
                else:
                    k = vn_of.setdefault(v, counts["vn"] + len(new_vn))
                    if k == counts["vn"] + len(new_vn):
                        x, y, z = N[v].tolist()
                        new_vn.append(f"vn {x!r} {y!r} {z!r}\n")
                token += "/" + str(k + 1)
            parts.append(token)
        out_of_line[int(tri_line[p])].append("f " + " ".join(parts) + "\n")
    for i, faces in out_of_line.items():
        lines[i] = "".join(faces)
    for kind, extra in sorted((("v", new_v), ("vt", new_vt), ("vn", new_vn)),
                              key=lambda e: -last[e[0]]):
        if extra:
            after = last[kind] if last[kind] >= 0 else (last["v"] if kind != "v" else -1)
            lines[after + 1:after + 1] = extra
    return lines


def _write_refined(tmp, ext, source: MeshFile, U, F, origin):
    """pymeshlab writes a refined result with the input's attributes carried over
    (``origin``: the new vertices' interpolated, the faces' their parent's)."""
    import pymeshlab
    m = source.meshset.current_mesh()
    extra = {}
    if m.has_vertex_color():
        # in MeshLab's 8-bit steps, rounded half up as the plugin rounds (pymeshlab truncates)
        c = origin.vertex_values(np.round(m.vertex_color_matrix() * 255))
        extra["v_color_matrix"] = np.clip(np.floor(c + 0.5), 0, 255) / 255
    if m.has_vertex_scalar():
        extra["v_scalar_array"] = origin.vertex_values(m.vertex_scalar_array())
    if m.has_vertex_tex_coord():
        extra["v_tex_coords_matrix"] = origin.vertex_values(m.vertex_tex_coord_matrix())
    if m.has_wedge_tex_coord():
        wedge = m.wedge_tex_coord_matrix().reshape(-1, 3, 2)
        extra["w_tex_coords_matrix"] = origin.wedge_values(wedge).reshape(-1, 2)
    if m.has_face_color():
        extra["f_color_matrix"] = origin.face_values(m.face_color_matrix())
    if m.has_face_scalar():
        extra["f_scalar_array"] = origin.face_values(m.face_scalar_array())
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(U, np.float64),
                               face_matrix=np.asarray(F, np.int32), **extra))
    ms.compute_normal_per_face()
    ms.compute_normal_per_vertex()
    _save_current(ms, tmp, _keeping(ms.current_mesh(), source, polygonal=False))


def _keeping(m, source: MeshFile, polygonal: bool) -> dict:
    """pymeshlab's save flags that write what the mesh ``m`` has (and normals where the input
    file had them), nothing it has not."""
    return {
        "save_vertex_color": m.has_vertex_color(), "save_vertex_quality": m.has_vertex_scalar(),
        "save_vertex_normal": source.path is not None and _declares_normals(source.path),
        "save_vertex_radius": False, "save_face_color": m.has_face_color(),
        "save_face_quality": m.has_face_scalar(), "save_wedge_color": False,
        "save_wedge_texcoord": m.has_wedge_tex_coord(), "save_wedge_normal": False,
        "save_vertex_texcoord": m.has_vertex_tex_coord(), "save_polygonal": polygonal,
        "save_textures": False}


def _declares_normals(path) -> bool:
    """Whether the mesh file itself holds vertex normals (PLY nx, OFF's NOFF, OBJ vn)."""
    try:
        with open(path, "rb") as f:
            head = f.read(4096)
    except OSError:
        return False
    ext = Path(path).suffix.lower()
    if ext == ".ply":
        return b"property float nx" in head or b"property double nx" in head
    if ext == ".off":
        return head.lstrip()[:4].upper().startswith(b"N") or head.lstrip()[:5].upper() == b"CNOFF"
    if ext == ".obj":
        return b"\nvn " in head
    return False


def _write_meshset(tmp, ext, source: MeshFile, U):
    """pymeshlab writes the input's MeshSet with the positions ``U`` (set exactly:
    :func:`_set_positions`) and its normals recomputed, saving what the input had and nothing
    it did not."""
    ms = source.meshset
    _set_positions(ms, U)
    ms.compute_normal_per_face()
    ms.compute_normal_per_vertex()
    _save_current(ms, tmp, _keeping(ms.current_mesh(), source, polygonal=True))


#: x' = 0, w' = 1: the transform that puts every vertex at the origin.
_TO_ORIGIN = np.diag([0.0, 0.0, 0.0, 1.0])


def _set_positions(ms, U) -> None:
    """The current mesh of ``ms`` with its vertices at ``U`` (n, 3), exactly (a coordinate
    -0.0 comes out as 0.0, the same number), every other attribute as it was. pymeshlab has
    no setter: ``U`` goes in as a point cloud layer, the mesh's vertices to the origin (a
    frozen transform), then MeshLab's linear morph to the layer at 100 %,
    ``0 + (u - 0) * 1 == u``; the layer is removed. (The expression
    filter it replaces, ``compute_coord_by_function``, parsed three expressions per vertex:
    3x slower, docs/SPEED.md.)"""
    import pymeshlab
    mid = ms.current_mesh_id()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.ascontiguousarray(U, dtype=np.float64)),
                "sketchdeform positions")
    tid = ms.current_mesh_id()
    try:
        ms.set_current_mesh(mid)
        ms.set_matrix(transformmatrix=_TO_ORIGIN, freeze=True)
        ms.compute_coord_linear_morphing(targetmesh=tid, percentmorph=100)
    finally:
        ms.set_current_mesh(tid)
        ms.delete_current_mesh()
        ms.set_current_mesh(mid)


def _save_current(ms, tmp, flags: dict):
    """pymeshlab's save of the current mesh with the ``flags`` its format takes (each format
    takes its own subset: the others are dropped, as pymeshlab names them)."""
    import pymeshlab
    while True:
        try:
            ms.save_current_mesh(str(tmp), **flags)
            return
        except pymeshlab.PyMeshLabException as e:
            bad = [name for name in flags if f"Parameter {name} not found" in str(e)]
            if not bad:
                why = " ".join(str(e).replace(str(tmp), "").replace(":", " ").split())
                raise MeshError(f"{tmp}: pymeshlab cannot save this ({why}); check the folder "
                                f"and free space") from None
            for name in bad:
                del flags[name]


#: Faces per write of a binary PLY (bounds the copy the file is written from).
_PLY_CHUNK = 1 << 18


def _write_ply(tmp, V, F):
    """Binary little-endian PLY, positions (double) and triangles, laid out as MeshLab writes
    it (the same bytes but the comment line), straight from the arrays: no MeshSet copies
    (faster and smaller than through pymeshlab: docs/SETTINGS.md)."""
    V = np.asarray(V, dtype="<f8")
    F = np.asarray(F)
    head = (f"ply\nformat binary_little_endian 1.0\ncomment sketchdeform\n"
            f"element vertex {len(V)}\nproperty double x\nproperty double y\n"
            f"property double z\nelement face {len(F)}\n"
            f"property list uchar int vertex_indices\nend_header\n")
    face = np.dtype([("n", "u1"), ("v", "<i4", (3,))])          # 13 bytes, packed
    with open(tmp, "wb") as f:          # errors: files.atomic_write
        f.write(head.encode("ascii"))
        f.write(np.ascontiguousarray(V).tobytes())
        for i in range(0, len(F), _PLY_CHUNK):
            part = np.empty(min(_PLY_CHUNK, len(F) - i), dtype=face)
            part["n"] = 3
            part["v"] = F[i:i + _PLY_CHUNK]
            f.write(part.tobytes())



def _write(tmp, ext, V, F):
    if ext == ".sdmesh":
        write_sdmesh(tmp, V, F)
        return
    if ext == ".ply":
        _write_ply(tmp, V, F)
        return
    import pymeshlab
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(V, np.float64),
                               face_matrix=np.asarray(F, np.int32)))
    _save_current(ms, tmp, _FLAGS.setdefault(ext, {k: False for k in _NO_EXTRAS}))


# -- the plugin's bridge format (plugin/meshlab_cpp, tests/meshlab_host) ------------------------

#: ``.sdmesh``: the plain mesh file the MeshLab plugin hands to an external run.
MESH_MAGIC = b"SDMESH1\0"


def write_sdmesh(path, V, F) -> Path:
    """The plain mesh file the plugin writes for an external run (``SDMESH1``, two int64
    counts, float64 positions, int32 faces; little-endian): exact in both directions."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    Path(path).write_bytes(MESH_MAGIC + struct.pack("<qq", len(V), len(F))
                           + np.ascontiguousarray(V, dtype="<f8").tobytes()
                           + np.ascontiguousarray(F, dtype="<i4").tobytes())
    return Path(path)


def read_sdmesh(path) -> tuple[np.ndarray, np.ndarray]:
    """(V, F) of a ``.sdmesh`` file; a malformed one is a ``MeshError``."""
    data = Path(path).read_bytes()
    if len(data) < 24 or data[:8] != MESH_MAGIC:
        raise MeshError(f"{path}: not a sketchdeform .sdmesh file")
    nv, nf = struct.unpack("<qq", data[8:24])
    if nv < 0 or nf < 0 or len(data) != 24 + 24 * nv + 12 * nf:
        raise MeshError(f"{path}: the .sdmesh file is truncated or its counts are wrong")
    V = np.frombuffer(data, "<f8", 3 * nv, 24).reshape(nv, 3).astype(np.float64)
    F = np.frombuffer(data, "<i4", 3 * nf, 24 + 24 * nv).reshape(nf, 3).astype(np.int32)
    return V, F
