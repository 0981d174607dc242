"""The compiled MeshLab plugin on a real pymeshlab.MeshSet: listed, run through apply_filter
and the bound methods, recorded in .mlx scripts that replay bitwise, errors as
PyMeshLabException, the GUI's external run, and the float build in a MeshLab-style host."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pymeshlab
import pytest

import sketchdeform
from helpers import ROOT, STROKES
from sketchdeform import filters, meshlab
from sketchdeform.filters import DEFAULTS, FILTERS, read_sdmesh, write_sdmesh
from sketchdeform.meshio import load_mesh, sample_mesh_dir
from sketchdeform.session import read_session
from sketchdeform.sketch import run_operations
from sketchdeform.topology import weld

SESSION = STROKES / "cow_leg.strokes.json"
COW = str(sample_mesh_dir() / "cow.obj")
EXE = str(Path(sys.executable).with_name("sketchdeform"))


@pytest.fixture(scope="module", autouse=True)
def plugin():
    """The double plugin, built here if missing or stale (CMake, g++, Qt5 headers)."""
    if not meshlab.load():
        meshlab.build("double", log=lambda *_: None)
        meshlab.load(required=True)
    return meshlab.loaded_plugin()


def cow_set():
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(COW)
    return ms


def bend_op(name="cow_leg"):
    return read_session(STROKES / f"{name}.strokes.json").operations[0]


def test_filters_are_meshlab_filters(capfd):
    listed = pymeshlab.filter_list()
    for name in FILTERS:
        assert name in listed
        assert callable(getattr(pymeshlab.MeshSet, name))
        capfd.readouterr()
        pymeshlab.print_filter_parameter_list(name)
        text = capfd.readouterr().out
        params = [line.split(":")[0].strip() for line in text.splitlines()
                  if line.startswith("\t")]
        # no program parameter; the view (a MeshLab shot) is listed but pymeshlab cannot set it
        view = ["view"] if "camera" in FILTERS[name] else []
        assert [p for p in params if p != "view"] == list(FILTERS[name]), (name, params)
        assert [p for p in params if p == "view"] == view, (name, params)
    assert issubclass(sketchdeform.SketchFilterError, pymeshlab.PyMeshLabException)
    assert issubclass(sketchdeform.SketchFilterError, sketchdeform.SketchDeformError)


def test_apply_filter_method_and_command_line_agree_bitwise(tmp_path):
    op = bend_op()
    a = cow_set()
    a.apply_filter("apply_coord_sketch_bend", reference=json.dumps(op.reference.tolist()),
                   target=json.dumps(op.target.tolist()),
                   camera=json.dumps(op.camera.to_dict()))
    b = cow_set()
    b.apply_coord_sketch_bend(reference=op.reference, target=op.target, camera=op.camera)
    out = tmp_path / "cli.sdmesh"
    r = subprocess.run([EXE, "apply", str(SESSION), "--mesh", COW, "-o", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    U, F = read_sdmesh(out)
    assert "welded 1 coincident vertices" in r.stderr       # the cow has one pinched seam
    c = cow_set()
    w = weld(c.current_mesh().vertex_matrix(), c.current_mesh().face_matrix())
    assert w.merged == 1
    for ms in (a, b):       # every face keeps MeshLab's vertices: every copy moves alike
        m = ms.current_mesh()
        assert np.array_equal(m.vertex_matrix(), U)
        assert np.array_equal(m.face_matrix(), F)
        assert ms.current_mesh_id() == 0 and ms.mesh_number() == 1
    assert len(U) == c.current_mesh().vertex_number()
    assert np.any(U != c.current_mesh().vertex_matrix())


def test_mlx_script_replays_the_pipeline_bitwise(tmp_path):
    op = bend_op()
    tw = read_session(STROKES / "cow_neck_twist.strokes.json").operations[-1]
    ms = cow_set()
    ms.meshing_remove_duplicate_vertices()                      # built-in
    ms.apply_coord_sketch_bend(reference=op.reference, target=op.target, camera=op.camera)
    ms.apply_coord_laplacian_smoothing(stepsmoothnum=1)          # built-in
    ms.apply_coord_sketch_twist(reference=tw.reference, camera=tw.camera,
                                angle=tw.angle or 0.0, amount=tw.amount)
    ms.apply_coord_sketch_bend(op.reference, op.target, op.camera, refine=True)
    ms.apply_sketch_session(session=SESSION)
    m = ms.current_mesh()
    A, FA = m.vertex_matrix().copy(), m.face_matrix().copy()
    assert ms.current_mesh_id() == 0 and ms.mesh_number() == 1 and len(A) > 2903   # refined
    script = tmp_path / "pipeline.mlx"
    ms.save_filter_script(str(script))
    text = script.read_text()
    assert "sketchdeform_" not in text and "Per Vertex Geometric Function" not in text
    assert text.count('filter name="Sketch Bend"') == 2
    replay = cow_set()
    replay.load_filter_script(str(script))
    replay.apply_filter_script()
    r = replay.current_mesh()
    assert np.array_equal(r.vertex_matrix(), A) and np.array_equal(r.face_matrix(), FA)


def test_refine_keeps_the_mesh_in_place():
    V, F = load_mesh("builtin:cow")
    s = read_session(STROKES / "cylinder_coarse_refine.strokes.json")
    from sketchdeform.builtin_meshes import GENERATED
    V, F = load_mesh(s.mesh)
    U, F2 = run_operations(V, F, s.operations)[-1]
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(V, F.astype(np.int32)), "coarse")
    mid = ms.current_mesh_id()
    ms.apply_sketch_session(session=str(STROKES / "cylinder_coarse_refine.strokes.json"))
    m = ms.current_mesh()
    assert ms.current_mesh_id() == mid and m.label() == "coarse" and ms.mesh_number() == 1
    assert np.array_equal(m.face_matrix(), F2) and np.array_equal(m.vertex_matrix(), U)
    assert GENERATED


def test_refine_keeps_the_input_vertices_colours_and_quality():
    """A refined bend used to rebuild the mesh: every vertex colour and quality value of the
    whole mesh was wiped, even where nothing was split. The input's vertices keep theirs,
    bitwise; a new vertex gets a mix of its neighbours' (within their range)."""
    s = read_session(STROKES / "cylinder_coarse_refine.strokes.json")
    V, F = load_mesh(s.mesh)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(V, F.astype(np.int32)), "coarse")
    ms.compute_color_by_function_per_vertex(x="255*(y>0.5)", y="128", z="0")
    ms.compute_scalar_by_function_per_vertex(q="y")
    m0 = ms.current_mesh()
    c0, q0 = m0.vertex_color_matrix().copy(), m0.vertex_scalar_array().copy()
    ms.apply_sketch_session(session=str(STROKES / "cylinder_coarse_refine.strokes.json"))
    m = ms.current_mesh()
    n = len(V)
    assert m.vertex_number() > n                                     # it refined
    c, q = m.vertex_color_matrix(), m.vertex_scalar_array()
    assert np.array_equal(c[:n], c0) and np.array_equal(q[:n], q0)
    assert np.all(c[n:, 1] == c0[0, 1]) and np.all(c[n:, 2] == 0)    # the constant channels
    assert c[n:, 0].min() >= 0 and c[n:, 0].max() <= 1 and len(np.unique(c[n:, 0])) > 2
    assert q[n:].min() >= q0.min() and q[n:].max() <= q0.max()


def test_a_refined_soup_keeps_its_attributes_the_same_in_the_filters_and_on_the_command_line(
        tmp_path):
    """A triangle soup (every face its own three vertices: every edge a seam) with colours,
    quality and texture coordinates per wedge, refined: the filter and ``sketchdeform apply``
    give the same mesh (the input's vertices first, a copy of each new vertex per side of
    its edge) with the same attributes; the input's stay bitwise, and the new vertices'
    quality and their wedges' UVs are the same interpolation (quality = x, u = x scaled)."""
    s = read_session(STROKES / "cylinder_coarse_refine.strokes.json")
    V, F = load_mesh(s.mesh)
    Vs = V[F].reshape(-1, 3)
    Fs = np.arange(len(Vs), dtype=np.int32).reshape(-1, 3)
    lo, span = Vs.min(0), np.ptp(Vs, axis=0)
    rgba = np.column_stack([(Vs - lo) / span, np.ones(len(Vs))])
    uv = ((Vs[:, :2] - lo[:2]) / span[:2])[Fs].reshape(-1, 2)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=Vs, face_matrix=Fs, v_color_matrix=rgba,
                               v_scalar_array=Vs[:, 0].copy(), w_tex_coords_matrix=uv))
    soup = tmp_path / "soup.ply"
    ms.save_current_mesh(str(soup), save_vertex_color=True, save_vertex_quality=True,
                         save_wedge_texcoord=True)
    a = pymeshlab.MeshSet()
    a.load_new_mesh(str(soup))
    c0, q0 = a.current_mesh().vertex_color_matrix(), a.current_mesh().vertex_scalar_array()
    a.apply_sketch_session(session=str(STROKES / "cylinder_coarse_refine.strokes.json"))
    A = a.current_mesh()
    out = tmp_path / "bent.ply"
    r = subprocess.run([sys.executable, "-m", "sketchdeform", "apply",
                        str(STROKES / "cylinder_coarse_refine.strokes.json"), "--mesh",
                        str(soup), "-o", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    b = pymeshlab.MeshSet()
    b.load_new_mesh(str(out))
    B = b.current_mesh()
    n = len(Vs)
    assert A.vertex_number() == B.vertex_number() > n + 200
    assert np.array_equal(A.face_matrix(), B.face_matrix())
    assert np.array_equal(A.vertex_matrix(), B.vertex_matrix())
    assert np.array_equal(A.vertex_color_matrix(), B.vertex_color_matrix())
    assert np.abs(A.vertex_scalar_array() - B.vertex_scalar_array()).max() < 1e-6
    assert np.abs(A.wedge_tex_coord_matrix() - B.wedge_tex_coord_matrix()).max() < 1e-6
    assert np.array_equal(A.vertex_color_matrix()[:n], c0)
    assert np.array_equal(A.vertex_scalar_array()[:n], q0)
    q = A.vertex_scalar_array()[A.face_matrix()].reshape(-1)
    u = A.wedge_tex_coord_matrix()[:, 0]
    assert np.abs(u - (q - lo[0]) / span[0]).max() < 1e-6
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components
    FA = A.face_matrix()                                  # still a soup: one piece per face
    inc = sp.coo_matrix((np.ones(FA.size), (np.repeat(np.arange(len(FA)), 3), FA.ravel())))
    assert connected_components(inc @ inc.T, directed=False)[0] == len(Fs)


def test_region_selection_quality_and_morph_layers():
    op = bend_op()
    ms = cow_set()
    V0 = ms.current_mesh().vertex_matrix().copy()
    ms.compute_selection_sketch_region(reference=op.reference, camera=op.camera)
    m = ms.current_mesh()
    assert np.array_equal(m.vertex_matrix(), V0)
    sel, q = m.vertex_selection_array(), m.vertex_scalar_array()
    assert 50 < sel.sum() < 300 and m.selected_face_number() > 0
    assert np.all((q >= 0) & (q <= 1)) and q[sel].max() > 0.9 and q[sel].min() < 0.2
    F = m.face_matrix()
    assert np.array_equal(m.face_selection_array(), sel[F].all(axis=1))
    ms.generate_sketch_morph_frames(reference=op.reference, target=op.target, camera=op.camera,
                                    frames=[0.0, 0.5, 1.0])
    assert ms.mesh_number() == 4 and ms.current_mesh_id() == 0
    labels = [ms.mesh(i).label() for i in range(1, 4)]
    assert labels == ["cow_morph_0", "cow_morph_50", "cow_morph_100"]
    assert np.allclose(ms.mesh(1).vertex_matrix(), V0, atol=1e-9)    # a = 0: the input
    full = cow_set()
    full.apply_coord_sketch_bend(reference=op.reference, target=op.target, camera=op.camera)
    assert np.allclose(ms.mesh(3).vertex_matrix(), full.current_mesh().vertex_matrix(),
                       atol=1e-9)


def test_live_window_filter_replays_a_saved_session(tmp_path):
    saved = tmp_path / "sketch.strokes.json"
    shutil.copy(SESSION, saved)
    ms = cow_set()
    ms.apply_sketch_live_window(session=saved)        # the file exists: no window, replayed
    expect = cow_set()
    expect.apply_sketch_session(session=SESSION)
    assert np.array_equal(ms.current_mesh().vertex_matrix(),
                          expect.current_mesh().vertex_matrix())


def test_live_window_filter_checks_its_camera_before_a_window_opens(tmp_path):
    """A bad camera for a new session is the filter's one-line error: no window, no file."""
    ms = cow_set()
    new = tmp_path / "new.strokes.json"
    with pytest.raises(sketchdeform.SketchFilterError, match=r"^camera\.height: required"):
        ms.apply_sketch_live_window(session=new, camera='{"width": 640}')
    assert not new.exists()
    assert np.array_equal(ms.current_mesh().vertex_matrix(),
                          cow_set().current_mesh().vertex_matrix())


@pytest.mark.parametrize("kwargs,pattern", [
    (dict(reference=[[10, 10], [20, 12], [30, 15]]), r"^reference: no point of the stroke"),
    (dict(reference=[[325, 418]]), r"^reference: a stroke needs at least two distinct"),
    (dict(target=[[325, 418], [325, 418]]), r"^target: a stroke needs at least two distinct"),
    (dict(reference="[[1, 2], [3,"), r"^reference: not valid JSON"),
    (dict(reference="[[1, NaN], [3, 4]]"), r"^reference: contains NaN"),
    (dict(reference=[["1", 2], [3, 4]]), r"^reference: must be a list of \[x, y\]"),
    (dict(camera=None), r"^camera: required"),
    (dict(camera={"width": 10}), r"^camera.height: required"),
    (dict(smooth="no"), r"^smooth: must be True or False"),
    (dict(refine=1), r"^refine: must be True or False"),
    (dict(targett=[[0, 0], [1, 1]]), r"^targett: apply_coord_sketch_bend has no such"),
    (dict(turning_offset=[[0.5, 0], [0.2, 1]]), r"^turning_offset"),
    (dict(partition=[[[1, 2], [3, 4], [5, 6]]]), r"^partition\[0\]: a cut line is exactly two"),
])
def test_bend_errors_name_the_parameter_and_leave_the_mesh(kwargs, pattern):
    op = bend_op()
    args = dict(reference=op.reference, target=op.target, camera=op.camera)
    args.update(kwargs)
    ms = cow_set()
    V0 = ms.current_mesh().vertex_matrix().copy()
    with pytest.raises(sketchdeform.SketchFilterError, match=pattern) as e:
        ms.apply_coord_sketch_bend(**args)
    assert "\n" not in str(e.value)
    assert np.array_equal(ms.current_mesh().vertex_matrix(), V0) and ms.mesh_number() == 1


@pytest.mark.parametrize("kwargs,pattern", [
    (dict(angle=pymeshlab.PureValue(30)), r"^angle: must be a number"),
    (dict(angle=30, amount=[[0, 0], [40, 0]]), r"^angle: give exactly one"),
    (dict(), r"^angle: give exactly one"),
    (dict(angle=1e308), r"^angle: 1e\+308 degrees is beyond \+-36000"),
])
def test_twist_errors(kwargs, pattern):
    tw = read_session(STROKES / "cow_neck_twist.strokes.json").operations[-1]
    ms = cow_set()
    V0 = ms.current_mesh().vertex_matrix().copy()
    with pytest.raises(pymeshlab.PyMeshLabException, match=pattern):
        ms.apply_coord_sketch_twist(reference=tw.reference, camera=tw.camera, **kwargs)
    assert np.array_equal(ms.current_mesh().vertex_matrix(), V0)


def test_apply_filter_errors_are_pymeshlab_exceptions(tmp_path):
    ms = cow_set()
    V0 = ms.current_mesh().vertex_matrix().copy()
    with pytest.raises(pymeshlab.PyMeshLabException, match="camera: required"):
        ms.apply_filter("apply_coord_sketch_bend", reference="[[1, 1], [2, 2]]",
                        target="[[1, 1], [2, 2]]")
    bad = tmp_path / "bad.strokes.json"
    bad.write_text('{"format": "sketchdeform-strokes", "version": 1}')
    with pytest.raises(pymeshlab.PyMeshLabException, match="mesh: required"):
        ms.apply_sketch_session(session=bad)
    with pytest.raises(pymeshlab.PyMeshLabException, match="session: no such file"):
        ms.apply_sketch_session(session=tmp_path / "nowhere.strokes.json")
    with pytest.raises(sketchdeform.SketchFilterError, match="no mesh"):
        pymeshlab.MeshSet().apply_sketch_session(session=SESSION)
    assert np.array_equal(ms.current_mesh().vertex_matrix(), V0)


def _rss_kb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


def test_a_thousand_calls_keep_memory_flat():
    """No per-call custom attributes or leaks: RSS after 1000 calls within 10 % of after 100
    (times are printed for the note, not asserted)."""
    import time
    op = bend_op()
    ms = cow_set()
    ref, cam = json.dumps(op.reference.tolist()), json.dumps(op.camera.to_dict())
    rss, times = [], []
    for i in range(1000):
        t = time.perf_counter()
        ms.apply_filter("compute_selection_sketch_region", reference=ref, camera=cam)
        times.append(time.perf_counter() - t)
        if i in (99, 999):
            rss.append(_rss_kb())
    print(f"\nregion filter: {1e3 * np.median(times[:100]):.2f} ms (calls 1-100), "
          f"{1e3 * np.median(times[-100:]):.2f} ms (901-1000); RSS {rss[0]} -> {rss[1]} kB")
    assert rss[1] <= 1.10 * rss[0]


def _external(code, *args):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["SKETCHDEFORM_EXE"] = EXE
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True,
                          text=True, env=env, timeout=300)


EXTERNAL = r'''
import json, sys, numpy as np, pymeshlab
pymeshlab.load_plugin(sys.argv[1])          # the plugin alone: no handler, as in MeshLab's GUI
ms = pymeshlab.MeshSet(); ms.load_new_mesh(sys.argv[2])
s = json.load(open(sys.argv[3])); op = s["operations"][0]
ms.apply_filter("apply_coord_sketch_bend", reference=json.dumps(op["reference"]),
                target=json.dumps(op["target"]), camera=json.dumps(s["camera"]), refine=True)
m = ms.current_mesh()
np.save(sys.argv[4], m.vertex_matrix())
np.save(sys.argv[5], m.face_matrix())
try:
    ms.apply_filter("apply_coord_sketch_bend", reference="[[1, 1], [2, 2]]",
                    target="[[1, 1], [2, 2]]", camera=json.dumps(s["camera"]))
except pymeshlab.PyMeshLabException as e:
    print(str(e).splitlines()[-1])
'''


def test_the_gui_worker_answers_each_call_on_one_line_and_lives_on(tmp_path):
    """``sketchdeform meshlab-worker`` (what the GUI plugin keeps running): a ready line, then
    one answer per request; the result file is the in-process result byte for byte; a bad
    request or a failing filter is an error answer, and the next call still works."""
    from sketchdeform.filters import run_filter
    V, F = load_mesh(COW)
    write_sdmesh(tmp_path / "in.sdmesh", V, F)
    s = json.loads(SESSION.read_text())
    op = s["operations"][0]
    params = {"reference": json.dumps(op["reference"]), "target": json.dumps(op["target"]),
              "camera": json.dumps(s["camera"])}
    (tmp_path / "p.json").write_text(json.dumps(params))
    (tmp_path / "bad.json").write_text(json.dumps({**params, "reference": "[[1, 1], [2, 2]]"}))

    def request(params_file, result):
        return json.dumps({"filter": "apply_coord_sketch_bend", "params": str(params_file),
                           "mesh": str(tmp_path / "in.sdmesh"), "result": str(result)})
    lines = [request(tmp_path / "p.json", tmp_path / "a.sdres"), "not json", "[1, 2]",
             '{"filter": "apply_coord_sketch_bend"}',
             request(tmp_path / "bad.json", tmp_path / "bad.sdres"),
             request(tmp_path / "p.json", tmp_path / "b.sdres")]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    r = subprocess.run([EXE, "meshlab-worker"], input="\n".join(lines) + "\n",
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    answers = [json.loads(line) for line in r.stdout.splitlines()]   # nothing else on stdout
    assert answers[0] == {"sketchdeform": sketchdeform.__version__, "protocol": 1}
    assert answers[1] == {"ok": True} and answers[6] == {"ok": True}
    assert answers[2]["error"].startswith("worker request: not JSON")
    assert answers[3] == {"error": "worker request: must be a JSON object"}
    assert answers[4] == {"error": "worker request: missing params, mesh, result"}
    assert answers[5]["error"].startswith("reference: no point of the stroke hits the model")
    assert not (tmp_path / "bad.sdres").exists()
    expect = run_filter("apply_coord_sketch_bend", params, V, F).to_bytes()
    assert (tmp_path / "a.sdres").read_bytes() == expect
    assert (tmp_path / "b.sdres").read_bytes() == expect


def test_external_run_equals_in_process(plugin, tmp_path):
    r = _external(EXTERNAL, plugin, COW, SESSION, tmp_path / "V.npy", tmp_path / "F.npy")
    assert r.returncode == 0, r.stderr
    assert "Details: reference: no point of the stroke hits the model" in r.stdout
    op = bend_op()
    ms = cow_set()
    ms.apply_coord_sketch_bend(reference=op.reference, target=op.target, camera=op.camera,
                               refine=True)
    assert np.array_equal(np.load(tmp_path / "V.npy"), ms.current_mesh().vertex_matrix())
    assert np.array_equal(np.load(tmp_path / "F.npy"), ms.current_mesh().face_matrix())


HOST = ROOT / "tests" / "meshlab_host"


@pytest.fixture(scope="module")
def float_host(tmp_path_factory):
    """The float libmeshlab-common and host built from the vendored sources, and the float
    plugin in the host's extra-plugins folder (a private XDG_DATA_HOME)."""
    for tool in ("cmake", "c++"):
        if shutil.which(tool) is None:
            pytest.fail(f"{tool} is missing: .ci/run installs the build tools")
    build = HOST / "build-float"
    for cmd in (["cmake", "-S", str(HOST), "-B", str(build), "-DMESHLAB_SCALAR=float"],
                ["cmake", "--build", str(build), "-j", str(os.cpu_count() or 2)]):
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    os.environ.setdefault("SKETCHDEFORM_PLUGIN_DIR", "")
    saved = os.environ.pop("SKETCHDEFORM_PLUGIN_DIR")
    try:
        os.environ["SKETCHDEFORM_PLUGIN_DIR"] = str(HOST / "build-plugins")
        so = meshlab.build("float", common_lib=build / "libmeshlab-common.so",
                           log=lambda *_: None)
    finally:
        os.environ.pop("SKETCHDEFORM_PLUGIN_DIR")
        if saved:
            os.environ["SKETCHDEFORM_PLUGIN_DIR"] = saved
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DISPLAY")}
    env.update(XDG_DATA_HOME=str(tmp_path_factory.mktemp("xdg")), QT_QPA_PLATFORM="offscreen",
               SKETCHDEFORM_EXE=EXE, XDG_RUNTIME_DIR=str(tmp_path_factory.mktemp("run")))
    exe = build / "sketchdeform_meshlab_host"
    where = subprocess.run([str(exe), "where"], capture_output=True, text=True, env=env)
    folder = Path(where.stdout.strip())
    assert folder.name == "2025.07" and "MeshLab_64bit_fp" in str(folder), where.stdout
    shutil.copy(so, folder / so.name)
    return exe, env


def test_float_build_loads_and_runs_in_a_meshlab_host(float_host, tmp_path):
    exe, env = float_host
    listed = subprocess.run([str(exe), "list"], capture_output=True, text=True, env=env)
    assert listed.returncode == 0, listed.stderr
    names = dict(line.split("\t") for line in listed.stdout.splitlines())
    assert names["apply_coord_sketch_bend"] == "Sketch Bend" and set(FILTERS) <= set(names)
    V, F = load_mesh("builtin:cow")
    write_sdmesh(tmp_path / "in.sdmesh", V, F)
    r = subprocess.run([str(exe), "apply", "apply_sketch_session", tmp_path / "in.sdmesh",
                        tmp_path / "out.sdmesh", f"session={SESSION}"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    U, F2 = read_sdmesh(tmp_path / "out.sdmesh")
    expect, _ = run_operations(V.astype(np.float32).astype(np.float64), F,
                               read_session(SESSION).operations)[-1]
    assert np.array_equal(F2, F)
    assert np.abs(U - expect).max() < 1e-5 * np.ptp(V, axis=0).max()   # float precision
    assert np.any(U != V.astype(np.float32))
    bad = subprocess.run([str(exe), "apply", "apply_coord_sketch_bend", tmp_path / "in.sdmesh",
                          tmp_path / "bad.sdmesh", "reference=[[1, 1], [2, 2]]",
                          "target=[[1, 1], [2, 2]]", "camera=" + json.dumps(
                              read_session(SESSION).camera.to_dict())],
                         capture_output=True, text=True, env=env, timeout=300)
    assert bad.returncode == 2 and not (tmp_path / "bad.sdmesh").exists()
    assert bad.stderr.strip().splitlines()[-1].startswith("reference: no point of the stroke")


def test_a_failed_call_then_a_fresh_meshset_does_not_crash():
    """pymeshlab 2025.7 leaves a dangling log pointer after any filter error; the guard keeps
    the failed MeshSet alive until a later call succeeds (run apart: a crash kills the process)."""
    code = r'''
import sys, pymeshlab, sketchdeform
for i in range(3):
    ms = pymeshlab.MeshSet(); ms.load_new_mesh(sys.argv[1])
    for call in (lambda: ms.apply_coord_sketch_bend(reference="[[1, 1], [2, 2]]",
                                                    target="[[1, 1], [2, 2]]", camera="{}"),
                 lambda: ms.apply_filter("compute_selection_by_condition_per_vertex",
                                         condselect="x >< 2")):
        try:
            call()
        except pymeshlab.PyMeshLabException:
            pass
    del ms
print("survived")
'''
    r = subprocess.run([sys.executable, "-c", code, COW], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0 and "survived" in r.stdout, (r.returncode, r.stderr[-2000:])


def test_failed_calls_and_scripts_free_their_meshsets():
    """The guard used to keep every failed MeshSet alive until a call succeeded (300 failures:
    84 -> 263 MB); now a filter succeeds at once on a private MeshSet after each failure,
    of apply_filter and of apply_filter_script (an .mlx replay, which the guard did not
    cover): memory stays flat, and a fresh MeshSet after a failed script and ``del`` works."""
    code = r'''
import resource, sys, pymeshlab, sketchdeform
cow = sys.argv[1]
ms = pymeshlab.MeshSet(); ms.load_new_mesh(cow)
ms.compute_selection_by_condition_per_vertex(condselect="x > 0")
ms.save_filter_script(sys.argv[2])
bad = open(sys.argv[2]).read().replace("x &gt; 0", "x &gt;&lt; 2")
open(sys.argv[2], "w").write(bad)
def rss():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
for i in range(200):
    ms = pymeshlab.MeshSet(); ms.load_new_mesh(cow)
    try:
        if i % 2:
            ms.compute_selection_by_condition_per_vertex(condselect="x >< 2")
        else:
            ms.load_filter_script(sys.argv[2]); ms.apply_filter_script()
    except pymeshlab.PyMeshLabException:
        pass
    del ms
    if i == 19:
        r0 = rss()
ms = pymeshlab.MeshSet(); ms.load_new_mesh(cow)
ms.compute_selection_by_condition_per_vertex(condselect="x > 0")
print("grew", rss() - r0)
'''
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        r = subprocess.run([sys.executable, "-c", code, COW, str(Path(tmp) / "bad.mlx")],
                           capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, (r.returncode, r.stderr[-2000:])
    grew = float(r.stdout.split("grew")[1])
    assert grew < 40, f"{grew} MB more after 180 failed calls"


def test_twist_angle_travels_in_double_precision():
    """pymeshlab passes MeshLab float parameters in single precision; the angle is text, so a
    twist by 30.1 degrees is the session's twist by 30.1, bitwise."""
    from sketchdeform.operations import Twist
    tw = read_session(STROKES / "cow_neck_twist.strokes.json").operations[-1]
    ms = cow_set()
    V, F = ms.current_mesh().vertex_matrix().copy(), ms.current_mesh().face_matrix().copy()
    ms.apply_coord_sketch_twist(reference=tw.reference, camera=tw.camera, angle=30.1)
    U, _ = run_operations(V, F, [Twist(tw.camera, tw.reference, angle=30.1)])[-1]
    assert np.array_equal(ms.current_mesh().vertex_matrix(), U) and np.any(U != V)


def test_an_open3d_view_is_a_filter_camera():
    """The view JSON Open3D's Visualizer copies (Ctrl+C), with the window's size, is a camera
    for the filters: the same bend as the pinhole camera it stands for, bitwise."""
    from sketchdeform.operations import parse_camera
    op = bend_op()
    zoom = 2.2 * np.tan(np.radians(20)) / 2.0            # the cow session's eye, 2.2 away
    view = {"class_name": "ViewTrajectory", "interval": 29, "is_loop": False,
            "trajectory": [{"front": [1, 0, 0], "lookat": [0, -0.05, 0], "up": [0, 1, 0],
                            "zoom": zoom, "field_of_view": 40.0,
                            "boundingbox_min": [-1, -1, -1], "boundingbox_max": [1, 1, 1]}],
            "version_major": 1, "version_minor": 0, "width": 800, "height": 600}
    cam = parse_camera(view)
    assert np.allclose(cam.eye, [2.2, -0.05, 0], atol=1e-12)
    a, b = cow_set(), cow_set()
    a.apply_filter("apply_coord_sketch_bend", reference=json.dumps(op.reference.tolist()),
                   target=json.dumps(op.target.tolist()), camera=json.dumps(view))
    b.apply_coord_sketch_bend(reference=op.reference, target=op.target, camera=cam.to_dict())
    A, B = a.current_mesh().vertex_matrix(), b.current_mesh().vertex_matrix()
    assert np.array_equal(A, B) and np.any(A != cow_set().current_mesh().vertex_matrix())


def test_the_filter_reference_is_what_the_plugin_declares():
    """The filter table (plugin/filter_table.json, which FILTERS and DEFAULTS are derived
    from) is what the compiled plugin exports, and docs/FILTERS.md is made from it: every
    filter and parameter has help text and a kind, the file is current; the bound methods'
    docstrings carry the same."""
    docs = meshlab.plugin_filter_docs()
    assert docs == filters.TABLE == meshlab.filter_docs(), (
        "plugin/filter_table.json is stale: run python docs/make_reference.py")
    assert [f["python_name"] for f in docs] == list(FILTERS)
    for f in docs:
        assert len(f["help"]) > 40
        python = [p for p in f["parameters"] if not p.get("gui_only")]
        assert [p["name"] for p in python] == list(FILTERS[f["python_name"]])
        gui = [p["name"] for p in f["parameters"] if p.get("gui_only")]
        assert gui == (["view"] if "camera" in FILTERS[f["python_name"]] else [])
        for p in f["parameters"]:
            assert p["label"] and len(p["help"]) > 20, (f["python_name"], p["name"])
        for p in python:
            doc = getattr(pymeshlab.MeshSet, f["python_name"]).__doc__
            assert p["help"] in doc
        declared = {p["name"]: p["default"] for p in python
                    if FILTERS[f["python_name"]][p["name"]] in ("bool", "number", "frames")}
        assert DEFAULTS.get(f["python_name"], {}) == declared, f["python_name"]
    text = (ROOT / "docs" / "FILTERS.md").read_text()
    assert text == meshlab.reference_markdown() + "\n", (
        "docs/FILTERS.md is stale: run python docs/make_reference.py")
    assert "| `angle` | Angle (degrees) |" in text and "| degrees |" in text


def test_a_parameter_without_a_kind_is_named_with_the_fix():
    """A parameter the plugin declares whose name has no kind in filters.KINDS stops the
    table's derivation with one line naming the filter, the parameter and where to add it."""
    with pytest.raises(RuntimeError, match=r"apply_x's parameter 'hue' has no kind; add it "
                                           r"to sketchdeform.filters.KINDS"):
        filters._kind("apply_x", "hue")
    assert filters._kind("apply_sketch_live_window", "camera") == "camera?"
    assert filters._kind("apply_coord_sketch_bend", "camera") == "camera"


def test_one_header_states_the_c_interface_and_its_version_is_checked(plugin):
    """meshlab_cpp/sketchdeform_abi.h is the C interface: the functions it declares are the
    ones the package declares for ctypes (and the plugin exports), and its version is the
    package's; load() refuses a plugin of another version."""
    import ctypes
    import re
    header = (ROOT / "plugin" / "meshlab_cpp" / "sketchdeform_abi.h").read_text()
    declared = set(re.findall(r"^SD_EXPORT [^(]*?\b(\w+)\(", header, re.M))
    version = int(re.search(r"#define SKETCHDEFORM_ABI_VERSION (\d+)", header).group(1))
    assert version == meshlab.ABI_VERSION
    protocol = re.search(r"#define SKETCHDEFORM_WORKER_PROTOCOL (\d+)", header).group(1)
    assert int(protocol) == meshlab.WORKER_PROTOCOL
    from sketchdeform.meshlab_edit import EDIT_PROTOCOL
    edit = re.search(r"#define SKETCHDEFORM_EDIT_PROTOCOL (\d+)", header).group(1)
    assert int(edit) == EDIT_PROTOCOL
    source = (ROOT / "plugin" / "meshlab.py").read_text()
    used = {n for n in re.findall(r"lib\.(\w+)", source) if n.startswith(("sd_", "sketchdeform_"))}
    assert len(used) >= 12
    assert used <= declared, used - declared
    lib = ctypes.CDLL(str(plugin))
    for name in declared:
        assert hasattr(lib, name), name                   # exported by the built plugin
    assert lib.sketchdeform_abi_version() == version


def test_the_scale_filter_smooths_when_asked_and_old_scripts_scale_as_before(tmp_path):
    """Sketch Local Scale's ``smooth`` (paper 5.4, off by default as in a session) gives what
    the numpy API gives, on and off; an ``.mlx`` recorded before the parameter existed (no
    ``smooth`` in it) replays unsmoothed."""
    from sketchdeform import api
    from sketchdeform.meshio import load_session
    session, V, F = load_session(STROKES / "cylinder_inflate.strokes.json")
    op = session.operations[-1]
    got = {}
    for smooth in (False, True):
        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(V, F))
        ms.apply_coord_sketch_scale(reference=op.reference, camera=op.camera,
                                    profile=op.profile, smooth=smooth)
        got[smooth] = ms.current_mesh().vertex_matrix()
        assert np.array_equal(got[smooth], api.scale(V, F, op.camera, op.reference, op.profile,
                                                     smooth=smooth))
    assert np.abs(got[True] - got[False]).max() > 1e-4 * np.ptp(V)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(V, F))
    ms.apply_coord_sketch_scale(reference=op.reference, camera=op.camera, profile=op.profile)
    assert np.array_equal(ms.current_mesh().vertex_matrix(), got[False])       # the default
    script = tmp_path / "scale.mlx"
    ms.save_filter_script(str(script))
    lines = script.read_text().splitlines()
    old = [line for line in lines if 'name="smooth"' not in line]
    assert len(old) == len(lines) - 1
    script.write_text("\n".join(old) + "\n")
    replay = pymeshlab.MeshSet()
    replay.add_mesh(pymeshlab.Mesh(V, F))
    replay.load_filter_script(str(script))
    replay.apply_filter_script()
    assert np.array_equal(replay.current_mesh().vertex_matrix(), got[False])


def test_the_double_build_s_edit_tool_links_against_pymeshlab_s_meshlab(plugin):
    """The Sketch Deform edit tool of the double build (for MeshLab2025.07d, whose
    libmeshlab-common is pymeshlab's) is built beside the filters, and every symbol it needs
    resolves against pymeshlab's libraries, all at once (RTLD_NOW): one that only a MeshLab
    executable has, or a library pymeshlab does not bring, fails here. (The float build's tool
    runs in the real GUI: test_meshlab_gui_tool.py.)"""
    edit = Path(plugin).with_name(meshlab.EDIT_PLUGIN_NAME)
    assert edit.is_file(), f"no edit tool beside {plugin}"
    code = ("import ctypes, os, sys, pymeshlab\n"
            "lib = ctypes.CDLL(sys.argv[1], mode=os.RTLD_NOW)\n"
            "print(bool(lib.qt_plugin_instance), bool(lib.qt_plugin_query_metadata))\n")
    r = subprocess.run([sys.executable, "-c", code, str(edit)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and r.stdout.split() == ["True", "True"], r.stderr[-2000:]
