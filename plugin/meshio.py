"""Mesh input and output through pymeshlab (an adapter: the kernels never import it)."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .builtin_meshes import GENERATED, IMPLICIT, SAMPLES
from .errors import MeshError


def sample_mesh_dir() -> Path:
    """``pymeshlab/tests/sample_meshes`` of the installed wheel (found without importing its
    binding, which costs 0.2 s)."""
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
    ``hi`` by pymeshlab's marching cubes at ``voxel``, duplicate vertices merged."""
    import pymeshlab
    ms = pymeshlab.MeshSet()
    ms.create_implicit_surface(expr=expr, voxelsize=voxel, minx=lo[0], miny=lo[1], minz=lo[2],
                               maxx=hi[0], maxy=hi[1], maxz=hi[2])
    ms.meshing_remove_duplicate_vertices()
    m = ms.current_mesh()
    return m.vertex_matrix().astype(np.float64), m.face_matrix().astype(np.int64)


def builtin_names():
    """The names ``builtin:NAME`` takes: pymeshlab's samples, generated and implicit meshes."""
    return sorted(set(SAMPLES) | set(GENERATED) | set(IMPLICIT))


def load_mesh(spec: str, weld: bool = True, log=None):
    """Vertices and faces of ``builtin:NAME`` or of a mesh file pymeshlab loads, coincident
    vertices welded (``weld``; a triangle soup from a scanner or an exporter then bends like
    the surface it shows; ``log(message)``, when given, hears how many).

    Returns
    -------
    V : (n, 3) float64 array
    F : (m, 3) int32 array
    """
    V, F = _load(spec)
    if not weld:
        return V, F
    from .topology import weld as weld_mesh
    w = weld_mesh(V, F)
    if w.merged:
        msg = (f"{spec}: welded {w.merged} coincident vertices ({len(V)} -> {len(w.V)}) so "
               f"that the surface is connected")
        if log is not None:
            log(msg)
    return w.V, w.F


def _load(spec: str):
    if spec.startswith("builtin:"):
        name = spec[len("builtin:"):]
        if name in GENERATED:
            return GENERATED[name]()
        if name in IMPLICIT:
            return implicit_mesh(*IMPLICIT[name])
        if name in SAMPLES:
            spec = str(sample_mesh_dir() / SAMPLES[name])
            plain = plain_obj(spec) if spec.endswith(".obj") else None
            if plain is not None:                     # what pymeshlab reads, without it
                return check_mesh(plain[0], plain[1], spec)
        else:
            raise MeshError(f"mesh: unknown builtin {name!r}; use one of "
                            f"{', '.join('builtin:' + n for n in builtin_names())}")
    if not Path(spec).is_file():
        raise MeshError(f"mesh: no such file {spec!r}; give a path relative to the session file "
                        f"or a builtin:NAME")
    if spec.endswith(".sdmesh"):                      # the MeshLab plugin's exact hand-off
        from .filters import read_sdmesh
        return check_mesh(*read_sdmesh(spec), spec)
    declared = check_mesh_file(spec)                  # before pymeshlab's importers see it
    import pymeshlab
    ms = pymeshlab.MeshSet()
    try:
        ms.load_new_mesh(spec)
    except pymeshlab.PyMeshLabException as e:
        raise MeshError(f"mesh: pymeshlab cannot load {spec!r} ({e}); give a mesh file "
                        f"(ply, obj, off, stl, ...)") from None
    m = ms.current_mesh()
    if declared is not None and m.vertex_number() != declared:
        raise MeshError(f"mesh: {spec} declares {declared} vertices but {m.vertex_number()} "
                        f"could be read (some are not numbers); fix the file")
    return check_mesh(m.vertex_matrix(), m.face_matrix(), spec)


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


def _check_obj(data, name) -> int:
    lines = data.splitlines()
    vs = [ln.split() for ln in lines if ln[:2] == b"v " or ln[:2] == b"v\t"]
    if any(len(v) < 4 for v in vs):
        raise _bad(name, "a 'v' line with fewer than three coordinates")
    X = _numbers([t for v in vs for t in v[1:4]], np.float64, name, "vertex coordinates")
    if not np.all(np.isfinite(X)):
        raise _bad(name, "vertex coordinates that are NaN or infinite")
    nv = len(vs)
    idx = [t.split(b"/")[0] for ln in lines if ln[:2] in (b"f ", b"f\t")
           for t in ln.split()[1:]]
    I = _numbers(idx, np.int64, name, "face indices")
    if len(I) and (np.any(I == 0) or np.any(I > nv) or np.any(I < -nv)):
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


def _check_ply(data, name) -> int:
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise _bad(name, "no PLY header")
    counts = {}
    for ln in data[:end].splitlines():
        f = ln.split()
        if len(f) == 3 and f[0] == b"element":
            n = _numbers(f[2:3], np.int64, name, "element counts")
            counts[f[1].decode("ascii", "replace")] = int(n[0])
    size = len(data) - end
    for el, n in counts.items():
        if n < 0 or n > size:
            raise _bad(name, f"a header that claims {n} {el} elements in {size} bytes")
    return counts.get("vertex", 0)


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
    from .session import read_session
    session = read_session(path)
    V, F = load_mesh(str(mesh) if mesh else session.mesh_path(), log=log)
    return session, V, F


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
    return V, F.astype(np.int32, copy=False)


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
    only, atomically: into a uniquely named temporary file in the same folder, renamed over
    ``path`` only once complete, so whatever was at ``path`` survives every failure (a full
    disk, an unwritable folder, the process killed)."""
    import os
    import tempfile
    path = check_output_path(path)
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=folder)
    os.close(fd)
    try:
        _write(tmp, path.suffix.lower(), V, F)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


#: Faces per write of a binary PLY (bounds the copy the file is written from).
_PLY_CHUNK = 1 << 18


def _write_ply(tmp, V, F):
    """Binary little-endian PLY, positions (double) and triangles, laid out as MeshLab writes
    it (the same bytes but the comment line), straight from the arrays: no MeshSet copies
    (a 1M-vertex result: 0.3 s and 100 MB less than through pymeshlab)."""
    V = np.asarray(V, dtype="<f8")
    F = np.asarray(F)
    head = (f"ply\nformat binary_little_endian 1.0\ncomment sketchdeform\n"
            f"element vertex {len(V)}\nproperty double x\nproperty double y\n"
            f"property double z\nelement face {len(F)}\n"
            f"property list uchar int vertex_indices\nend_header\n")
    face = np.dtype([("n", "u1"), ("v", "<i4", (3,))])          # 13 bytes, packed
    try:
        with open(tmp, "wb") as f:
            f.write(head.encode("ascii"))
            f.write(np.ascontiguousarray(V).tobytes())
            for i in range(0, len(F), _PLY_CHUNK):
                part = np.empty(min(_PLY_CHUNK, len(F) - i), dtype=face)
                part["n"] = 3
                part["v"] = F[i:i + _PLY_CHUNK]
                f.write(part.tobytes())
    except OSError as e:
        raise MeshError(f"{tmp}: cannot write the mesh ({e.strerror or e}); check the folder "
                        f"and free space") from None


def _write(tmp, ext, V, F):
    if ext == ".sdmesh":
        from .filters import write_sdmesh
        write_sdmesh(tmp, V, F)
        return
    if ext == ".ply":
        _write_ply(tmp, V, F)
        return
    import pymeshlab
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(V, np.float64),
                               face_matrix=np.asarray(F, np.int32)))
    flags = _FLAGS.setdefault(ext, {k: False for k in _NO_EXTRAS})
    while True:                         # each format takes its own subset of the flags
        try:
            ms.save_current_mesh(str(tmp), **flags)
            return
        except pymeshlab.PyMeshLabException as e:
            bad = [k for k in flags if f"Parameter {k} not found" in str(e)]
            if not bad:
                raise MeshError(f"{tmp}: pymeshlab cannot save this ({e}); check the folder "
                                f"and free space") from None
            for k in bad:
                del flags[k]
