"""What the command line writes keeps what the input had: its vertices (count and order, a
seam's copies too), its faces (polygons too) and its attributes (colours, texture
coordinates, quality); new files get the umask's permissions; a missing folder is an error."""
import json
import os
import subprocess
import sys

import numpy as np
import pymeshlab
import pytest

from helpers import SHARED, STROKES
from sketchdeform.errors import MeshError
from sketchdeform.meshio import read_mesh
from sketchdeform.session import read_session
from sketchdeform.sketch import replay

SESSION = STROKES / "cow_leg.strokes.json"


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "sketchdeform", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


@pytest.fixture(scope="module")
def cow():
    """The cow as its file has it (one pinched seam: two vertices at one position) and its
    bend by the cow_leg session, computed in this process."""
    m = read_mesh("builtin:cow")
    U, F = replay(m.V, m.F, read_session(SESSION).operations)
    assert F is m.F and len(U) == len(m.V)
    return m.V, m.F, U


def coloured_ply(path, V, F):
    rgba = np.column_stack([(V - V.min(0)) / np.ptp(V, axis=0), np.ones(len(V))])
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=V, face_matrix=F.astype(np.int32),
                               v_color_matrix=rgba, v_scalar_array=V[:, 0].copy()))
    ms.save_current_mesh(str(path), save_vertex_color=True, save_vertex_quality=True)
    m = pymeshlab.MeshSet()
    m.load_new_mesh(str(path))
    return m.current_mesh().vertex_color_matrix(), m.current_mesh().vertex_scalar_array()


def test_apply_keeps_the_seam_copies_and_the_vertex_order(tmp_path, cow):
    V, F, U = cow
    out = tmp_path / "bent.ply"
    r = run("apply", SESSION, "-o", out)
    assert r.returncode == 0, r.stderr
    assert "welded 1 coincident vertices for the computation" in r.stderr
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(out))
    m = ms.current_mesh()
    assert m.vertex_number() == len(V) == 2904 and np.array_equal(m.face_matrix(), F)
    assert np.array_equal(m.vertex_matrix(), U)


@pytest.mark.parametrize("ext", [".ply", ".off", ".obj"])
def test_apply_keeps_vertex_colours_and_quality(tmp_path, cow, ext):
    V, F, U = cow
    mesh = tmp_path / "cow.ply"
    colours, quality = coloured_ply(mesh, V, F)
    out = tmp_path / f"bent{ext}"
    r = run("apply", SESSION, "--mesh", mesh, "-o", out)
    assert r.returncode == 0, r.stderr
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(out))
    m = ms.current_mesh()
    assert np.array_equal(m.face_matrix(), F)
    assert np.abs(m.vertex_matrix() - U).max() < (1e-6 if ext != ".ply" else 1e-300)
    assert m.has_vertex_color()
    assert np.abs(m.vertex_color_matrix() - colours).max() < 1 / 255 + 1e-9
    if ext == ".ply":
        assert np.array_equal(m.vertex_scalar_array(), quality)


def textured_obj(path, V, F, quads=True):
    """An OBJ with groups, a material line, texture coordinates per wedge and quads (pairs of
    the cow's triangles written as one polygon where they share an edge the right way)."""
    lines = ["# a textured test mesh", "mtllib none.mtl", "g cow", "usemtl skin"]
    lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in V.tolist()]
    uv = (V[:, :2] - V[:, :2].min(0)) / np.ptp(V[:, :2], axis=0)
    lines += [f"vt {u!r} {v!r}" for u, v in uv.tolist()]
    k = 0
    while k < len(F):
        a = F[k] + 1
        if quads and k + 1 < len(F) and a[0] == F[k + 1][0] + 1 and a[2] == F[k + 1][1] + 1:
            d = F[k + 1][2] + 1
            lines.append(f"f {a[0]}/{a[0]} {a[1]}/{a[1]} {a[2]}/{a[2]} {d}/{d}")
            k += 2
        else:
            lines.append(f"f {a[0]}/{a[0]} {a[1]}/{a[1]} {a[2]}/{a[2]}")
            k += 1
    path.write_text("\n".join(lines) + "\n")
    return lines


def _apply_to_textured_obj(tmp_path, session, V, F):
    """``sketchdeform apply session`` on an OBJ of (V, F) with UVs, groups and materials
    (:func:`textured_obj`): the input's lines and the output's."""
    mesh = tmp_path / "input.obj"
    before = textured_obj(mesh, V, F)
    out = tmp_path / "bent.obj"
    r = run("apply", session, "--mesh", mesh, "-o", out)
    assert r.returncode == 0, r.stderr
    return before, out.read_text().splitlines()


def test_obj_in_obj_out_keeps_every_line_but_the_positions(tmp_path, cow):
    V, F, U = cow
    before, after = _apply_to_textured_obj(tmp_path, SESSION, V, F)
    assert len(after) == len(before)
    other = [i for i, line in enumerate(before) if not line.startswith("v ")]
    assert [after[i] for i in other] == [before[i] for i in other]      # UVs, faces, groups
    P = np.array([line.split()[1:4] for line in after if line.startswith("v ")], float)
    assert np.array_equal(P, U)                                          # exact round trip


def test_obj_normals_are_recomputed(tmp_path, cow):
    V, F, U = cow
    mesh = tmp_path / "cow.obj"
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in V.tolist()]
    lines += ["vn 0 0 1"] * len(V)
    lines += [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in (F + 1).tolist()]
    mesh.write_text("\n".join(lines) + "\n")
    out = tmp_path / "bent.obj"
    assert run("apply", SESSION, "--mesh", mesh, "-o", out).returncode == 0
    N = np.array([ln.split()[1:] for ln in out.read_text().splitlines()
                  if ln.startswith("vn ")], float)
    from sketchdeform.topology import vertex_normals
    assert np.abs(N - vertex_normals(U, F)).max() < 1e-12


def test_obj_to_ply_keeps_wedge_texture_coordinates(tmp_path, cow):
    V, F, U = cow
    mesh = tmp_path / "cow.obj"
    textured_obj(mesh, V, F, quads=False)
    a = pymeshlab.MeshSet()
    a.load_new_mesh(str(mesh))
    out = tmp_path / "bent.ply"
    assert run("apply", SESSION, "--mesh", mesh, "-o", out).returncode == 0
    b = pymeshlab.MeshSet()
    b.load_new_mesh(str(out))
    assert b.current_mesh().has_wedge_tex_coord()
    assert np.array_equal(b.current_mesh().wedge_tex_coord_matrix(),
                          a.current_mesh().wedge_tex_coord_matrix())
    assert np.array_equal(b.current_mesh().vertex_matrix(), U)


def beast_arm_session(tmp_path, end, refine=False):
    """``../shared/meshes/beast.obj`` (skips without it) and a session bending its arm, the
    target ending at the pixel ``end``."""
    src = SHARED / "meshes" / "beast.obj"
    if not src.is_file():
        pytest.skip(f"{src} not present (../shared is only beside a developer's checkout)")
    session = tmp_path / "beast_arm.strokes.json"
    cam = {"width": 800, "height": 600, "eye": [0, 125, 684], "target": [0, 125, 0],
           "up": [0, 1, 0], "fov_y": 40}
    t = np.linspace(0, 1, 20)[:, None]
    ref = (1 - t) * np.array([325, 222]) + t * np.array([250, 248])
    tgt = (1 - t) * np.array([325, 222]) + t * np.array(end)
    bend = {"type": "bend", "reference": ref.tolist(), "target": tgt.tolist()}
    if refine:
        bend["refine"] = True
    session.write_text(json.dumps({"format": "sketchdeform-strokes", "version": 1,
                                   "mesh": str(src), "camera": cam, "operations": [bend]}))
    return src, session


def test_beast_keeps_its_quads_and_uvs(tmp_path):
    """../shared/meshes/beast.obj (quads, texture coordinates): an arm bent keeps every
    polygon and UV, as OBJ and as PLY."""
    src, session = beast_arm_session(tmp_path, (305, 300))
    a = pymeshlab.MeshSet()
    a.load_new_mesh(str(src))
    A = a.current_mesh()
    for ext in (".obj", ".ply"):
        out = tmp_path / f"beast{ext}"
        r = run("apply", session, "-o", out)
        assert r.returncode == 0, r.stderr
        b = pymeshlab.MeshSet()
        b.load_new_mesh(str(out))
        B = b.current_mesh()
        assert B.vertex_number() == A.vertex_number() == 32311
        assert np.array_equal(B.face_matrix(), A.face_matrix())
        assert np.array_equal(B.wedge_tex_coord_matrix(), A.wedge_tex_coord_matrix())
        moved = np.any(B.vertex_matrix() != A.vertex_matrix(), axis=1).sum()
        assert 1000 < moved < 10000
        if ext == ".obj":
            assert len(B.polygonal_face_list()) == len(A.polygonal_face_list()) == 32362


def test_new_files_get_the_umask_permissions(tmp_path):
    """Every kind of file the package writes (a mesh, a batch's table, a session, pictures,
    a GIF) gets 0666 less the umask, as an ordinary open() gives; sessions and pictures used
    to be 0600 (the temporary file's)."""
    from sketchdeform.session import read_session, write_session
    out = tmp_path / "bent.ply"
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    (corpus / "cow_leg.strokes.json").write_bytes(SESSION.read_bytes())
    (tmp_path / "batch").mkdir()
    old = os.umask(0o027)
    try:
        r = run("apply", SESSION, "-o", out)
        b = run("apply", corpus, "-o", tmp_path / "batch")
        f = run("render", STROKES / "cow_leg.strokes.json", "-o", tmp_path / "frames")
        write_session(read_session(SESSION), tmp_path / "my.strokes.json")
    finally:
        os.umask(old)
    assert r.returncode == b.returncode == f.returncode == 0, r.stderr + b.stderr + f.stderr
    made = [out, tmp_path / "batch" / "batch.json", tmp_path / "my.strokes.json",
            *(tmp_path / "frames").glob("*.png")]
    assert len(made) > 4
    for p in made:
        assert (p.stat().st_mode & 0o777) == 0o640, p


def test_an_output_folder_that_does_not_exist_is_an_error(tmp_path):
    out = tmp_path / "no" / "such" / "bent.ply"
    r = run("apply", SESSION, "-o", out)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "does not exist" in r.stderr
    assert not (tmp_path / "no").exists()


@pytest.mark.parametrize("args", [["apply", "cow_leg", "-o", "-", "--format", "obj"],
                                  ["sessions"]])
def test_a_closed_pipe_is_one_line(args):
    """Standard output closed by its reader (``| head``): one line on stderr, exit 2, and
    nothing claims the mesh was written."""
    p = subprocess.Popen([sys.executable, "-m", "sketchdeform", *args], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    p.stdout.close()
    err = p.stderr.read().decode()
    assert p.wait(timeout=300) == 2
    lines = [line for line in err.splitlines() if "error" in line.lower()]
    assert lines == ["sketchdeform: error: standard output was closed before everything was "
                     "written (a pipe whose reader stopped)"], err
    assert "wrote" not in err and "Traceback" not in err


def test_a_failed_render_leaves_nothing(tmp_path):
    """A stroke that misses fails after the input's frame was drawn: that frame and the
    folder the command made are gone again; a folder that was there stays, with its files."""
    d = json.loads(SESSION.read_text())
    d["operations"][0]["reference"] = [[5, 5], [40, 8], [80, 12]]
    bad = tmp_path / "miss.strokes.json"
    bad.write_text(json.dumps(d))
    out = tmp_path / "frames"
    r = run("render", bad, "-o", out)
    assert r.returncode == 2 and "no point of the stroke hits the model" in r.stderr
    assert not out.exists()
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    assert run("render", bad, "-o", out).returncode == 2
    assert [p.name for p in out.iterdir()] == ["mine.txt"]


def test_one_input_written_twice(tmp_path, cow):
    """save_result twice from one read (the input, then the result): both files right."""
    from sketchdeform.meshio import save_result
    V, F, U = cow
    mesh = tmp_path / "cow.ply"
    coloured_ply(mesh, V, F)
    m = read_mesh(str(mesh))
    save_result(tmp_path / "a.ply", m, m.V, m.F)
    save_result(tmp_path / "b.ply", m, U, m.F)
    for name, expect in (("a.ply", V), ("b.ply", U)):
        ms = pymeshlab.MeshSet()
        ms.load_new_mesh(str(tmp_path / name))
        assert np.array_equal(ms.current_mesh().vertex_matrix(), expect)
        assert ms.current_mesh().has_vertex_color()


REFINE = STROKES / "cylinder_coarse_refine.strokes.json"


@pytest.fixture(scope="module")
def refined():
    """The coarse cylinder, and its refined U-bend computed in this process: the rest
    positions of the new vertices (where they lie on the input's surface) and the result."""
    from sketchdeform.sketch import sketch_bend_precomputation
    m = read_mesh("builtin:cylinder_coarse")
    op = read_session(REFINE).operations[0]
    pre = sketch_bend_precomputation(m.V, m.F, op.camera, op.reference)
    r = pre.refined(m.F, op.target)
    assert len(r.V) > 4 * len(m.V)
    return m.V, m.F, r


def test_a_refined_ply_keeps_its_colours_and_quality(tmp_path, refined):
    """The input's vertices keep their colour and quality bitwise; a new vertex's are
    interpolated where it lies on the input's surface: a colour and a quality that are
    linear in the position come out as that linear function at the new vertex."""
    V, F, r = refined
    mesh = tmp_path / "tube.ply"
    colours, quality = coloured_ply(mesh, V, F)
    for ext in (".ply", ".off"):
        out = tmp_path / f"bent{ext}"
        p = run("apply", REFINE, "--mesh", mesh, "-o", out)
        assert p.returncode == 0, p.stderr
        ms = pymeshlab.MeshSet()
        ms.load_new_mesh(str(out))
        m = ms.current_mesh()
        assert m.vertex_number() == len(r.V) and np.array_equal(m.face_matrix(), r.F)
        assert np.abs(m.vertex_matrix() - r.U).max() < (1e-300 if ext == ".ply" else 1e-6)
        C = m.vertex_color_matrix()
        assert np.array_equal(C[:len(V)], colours)
        linear = (r.V - V.min(0)) / np.ptp(V, axis=0)
        assert np.abs(C[len(V):, :3] - linear[len(V):]).max() < 1.5 / 255
        if ext == ".ply":
            Q = m.vertex_scalar_array()
            assert np.array_equal(Q[:len(V)], quality)
            assert np.abs(Q[len(V):] - r.V[len(V):, 0]).max() < 1e-6


def test_a_refined_obj_keeps_its_lines_and_interpolates_its_uvs(tmp_path, refined):
    """An OBJ refined: every line but the moved ``v`` lines and the split polygons stays as
    it was, in its place (groups, materials, unsplit quads); the split polygons become their
    triangles, whose new corners' texture coordinates are the input's interpolated (linear
    in the position here, so exactly the linear function at the new vertex)."""
    V, F, r = refined
    before, after = _apply_to_textured_obj(tmp_path, REFINE, V, F)
    assert after[:4] == before[:4]                              # comment, mtllib, g, usemtl
    kept_faces = [line for line in before if line.startswith("f ")
                  and line in set(after)]
    assert 0 < len(kept_faces) < len([line for line in before if line.startswith("f ")])
    assert any(len(line.split()) == 5 for line in kept_faces)   # unsplit quads stay quads
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(tmp_path / "bent.obj"))
    m = ms.current_mesh()
    assert m.vertex_number() == len(r.V) and m.face_number() == len(r.F)
    assert np.abs(m.vertex_matrix() - r.U).max() == 0
    uv_of = (r.V[:, :2] - V[:, :2].min(0)) / np.ptp(V[:, :2], axis=0)
    corner_uv = m.wedge_tex_coord_matrix().reshape(-1, 3, 2)
    assert np.abs(corner_uv - uv_of[m.face_matrix()]).max() < 1e-6     # MeshLab's UVs: float


def test_a_refined_beast_keeps_its_uvs_across_its_seams(tmp_path):
    """../shared/meshes/beast.obj (quads, UV seams): an arm bent with refinement keeps the
    input's vertices first, every polygon the refinement did not split, and the texture
    coordinates of every corner of the input's polygons; the new corners' lie inside their
    polygon's UV triangle."""
    src, session = beast_arm_session(tmp_path, (290, 320), refine=True)
    a = pymeshlab.MeshSet()
    a.load_new_mesh(str(src))
    A = a.current_mesh()
    out = tmp_path / "beast.obj"
    p = run("apply", session, "-o", out)
    assert p.returncode == 0, p.stderr
    b = pymeshlab.MeshSet()
    b.load_new_mesh(str(out))
    B = b.current_mesh()
    n = A.vertex_number()
    assert B.vertex_number() > n and B.face_number() > A.face_number()
    assert np.array_equal(np.isin(B.face_matrix(), np.arange(n)).any(), True)
    src_lines = src.read_text().splitlines()
    out_lines = set(out.read_text().splitlines())
    faces = [line for line in src_lines if line.startswith("f ")]
    kept = sum(line in out_lines for line in faces)
    assert len(faces) * 0.5 < kept < len(faces)
    uv = B.wedge_tex_coord_matrix()
    assert np.isfinite(uv).all() and uv.min() >= A.wedge_tex_coord_matrix().min() - 1e-12
    assert uv.max() <= A.wedge_tex_coord_matrix().max() + 1e-12


def _ply(path, V, F, coord="double", index="int", fmt="binary_little_endian", vextra=(),
         counts=None):
    """A PLY of (V, F) as other tools write it: the coordinates' and indices' types, the
    format, extra vertex properties (zeros), per-face corner counts (``counts``: the first
    ``k`` of each face's indices of a (m, 4) ``F``)."""
    order = ">" if fmt == "binary_big_endian" else "<"
    vt = order + {"double": "f8", "float": "f4"}[coord]
    it = order + {"int": "i4", "uint": "u4"}[index]
    head = [f"ply\nformat {fmt} 1.0\ncomment other tool\nelement vertex {len(V)}\n"]
    head += [f"property {coord} {c}\n" for c in ("x", "y", "z", *vextra)]
    head += [f"element face {len(F)}\nproperty list uchar {index} vertex_indices\nend_header\n"]
    if fmt == "ascii":
        body = "".join(" ".join(map(repr, v.tolist())) + "\n" for v in V.astype(vt))
        body += "".join(f"3 {a} {b} {c}\n" for a, b, c in F)
        path.write_text("".join(head) + body)
        return path
    vert = np.zeros((len(V), 3 + len(vextra)), vt)
    vert[:, :3] = V
    k = np.full(len(F), 3) if counts is None else counts
    faces = b"".join(np.uint8(n).tobytes() + np.asarray(f[:n], it).tobytes()
                     for n, f in zip(k, F, strict=True))
    path.write_bytes("".join(head).encode() + vert.tobytes() + faces)
    return path


def test_a_plain_ply_is_read_as_pymeshlab_reads_it_and_the_rest_by_pymeshlab(tmp_path, cow):
    """A binary PLY of positions and triangles only is read from its bytes: the numbers
    pymeshlab's reader gives, float or double, int or uint indices, no MeshSet; big-endian
    too, which pymeshlab misreads where it has doubles. A PLY with anything more (normals,
    ascii, polygons) is pymeshlab's, whose MeshSet keeps it; a big-endian one with doubles
    is refused in one line saying why."""
    from sketchdeform.meshio import plain_ply
    V, F, _ = cow

    def by_pymeshlab(p):
        ms = pymeshlab.MeshSet()
        ms.load_new_mesh(str(p))
        return ms.current_mesh().vertex_matrix(), ms.current_mesh().face_matrix()
    for coord in ("double", "float"):
        for index in ("int", "uint"):
            p = _ply(tmp_path / f"{coord}_{index}.ply", V, F, coord, index)
            got = plain_ply(p)
            assert got is not None and got[0].dtype == np.float64 and got[1].dtype == np.int32
            E = by_pymeshlab(p)
            assert np.array_equal(got[0], E[0]) and np.array_equal(got[1], E[1])
            m = read_mesh(str(p))
            assert m.meshset is None and np.array_equal(m.V, E[0])
    for coord in ("double", "float"):          # big-endian: pymeshlab misreads the doubles
        got = plain_ply(_ply(tmp_path / f"big_{coord}.ply", V, F, coord,
                             fmt="binary_big_endian"))
        assert np.array_equal(got[0], V.astype("<f8" if coord == "double" else "<f4"))
        assert np.array_equal(got[1], F)
    quads = np.column_stack([F, F[:, 0]])
    counts = np.where(np.arange(len(F)) % 2 == 0, 3, 4)
    for name, kw in (("normals", {"vextra": ("nx", "ny", "nz")}), ("ascii", {"fmt": "ascii"}),
                     ("big_normals", {"coord": "float", "fmt": "binary_big_endian",
                                      "vextra": ("nx", "ny", "nz")}),
                     ("polygons", {"counts": counts})):
        p = _ply(tmp_path / f"{name}.ply", V, quads if name == "polygons" else F, **kw)
        assert plain_ply(p) is None, name
        assert read_mesh(str(p)).meshset is not None, name
    p = _ply(tmp_path / "big_double_normals.ply", V, F, fmt="binary_big_endian",
             vextra=("nx", "ny", "nz"))               # pymeshlab's: refused, saying why
    with pytest.raises(MeshError, match="big-endian PLY with double properties, which "
                                        "pymeshlab misreads"):
        read_mesh(str(p))


def test_a_plain_ply_comes_out_as_through_pymeshlab(tmp_path, cow, monkeypatch):
    """``apply`` of a plain PLY (read from its bytes, written by sketchdeform's writer)
    writes the numbers and the layout that pymeshlab's reader and writer gave, but the
    comment line."""
    from sketchdeform import meshio
    from sketchdeform.meshio import save_result
    V, F, U = cow
    p = _ply(tmp_path / "cow.ply", V, F, "float")
    fast = read_mesh(str(p))
    save_result(tmp_path / "fast.ply", fast, U, fast.F)
    monkeypatch.setattr(meshio, "plain_ply", lambda path: None)
    slow = read_mesh(str(p))
    assert slow.meshset is not None
    save_result(tmp_path / "slow.ply", slow, U, slow.F)
    a, b = (tmp_path / "fast.ply").read_bytes(), (tmp_path / "slow.ply").read_bytes()
    assert a.replace(b"comment sketchdeform", b"comment VCGLIB generated") == b
