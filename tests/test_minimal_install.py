"""The layers hold at import: the kernels run with numpy and scipy alone, ``import
sketchdeform`` pulls in no renderer, window or interpolation library, and a missing optional
dependency is one clear error naming what to install."""
import subprocess
import sys

from helpers import ROOT

KERNELS = ["topology", "bend", "camera", "errors", "filters", "frames", "cuts", "morph",
           "parallel", "polyline", "raycast", "reference_curve", "refinement",
           "region_of_interest", "session", "skinning", "sketch", "smoothing", "spline",
           "stroke", "tolerances", "twist", "controller", "builtin_meshes", "optional",
           "quality", "keys", "batch"]

BLOCKED = r'''
import sys
for name in ("pymeshlab", "open3d", "moderngl", "PIL"):
    sys.modules[name] = None                      # import raises ImportError
'''


def run(code):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)


def test_kernels_and_a_bend_without_pymeshlab_open3d_moderngl_pillow():
    code = BLOCKED + f'''
import importlib, numpy as np
import sketchdeform
for k in {KERNELS!r}:
    importlib.import_module("sketchdeform." + k)
from sketchdeform.builtin_meshes import cylinder
from sketchdeform.camera import Camera
from sketchdeform.api import bend as sketch_bend
V, F = cylinder(0.1, 1.0, 24, 33)
cam = Camera.look_at(600, 600, [0, 0.5, 3.0], [0, 0.5, 0], [0, 1, 0], 30.0)
ref = cam.project(np.linspace([0, 0.2, 0.1], [0, 0.8, 0.1], 30))[0]
tgt = ref[0] + (ref - ref[0]) @ np.array([[0.8, 0.6], [-0.6, 0.8]])
U = sketch_bend(V, F, cam, ref, tgt)
assert np.isfinite(U).all() and np.any(U != V)
assert not hasattr(sketchdeform, "_meshlab")        # no pymeshlab: no filters bound
print("ok")
'''
    r = run(code)
    assert r.returncode == 0 and "ok" in r.stdout, r.stderr[-3000:]


def test_import_sketchdeform_loads_no_optional_library():
    r = run("import sys, sketchdeform\n"
            "bad = [m for m in ('open3d', 'moderngl', 'PIL', 'scipy.interpolate') "
            "if m in sys.modules]\n"
            "print(bad)")
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr


def test_missing_optional_dependency_is_one_clear_line(tmp_path):
    code = BLOCKED + f'''
from sketchdeform.cli import main
raise SystemExit(main(["render", "strokes/cow_leg.strokes.json", "-o", {str(tmp_path)!r}]))
'''
    r = run(code.replace('"pymeshlab", ', ""))                  # the mesh loader stays
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip() == ("sketchdeform: error: rendering needs moderngl, which cannot "
                                "be imported (import of moderngl halted; None in sys.modules); "
                                "pip install 'sketchdeform[render]'")


def test_the_pytest_plugin_loads_without_the_render_extra():
    """pytest loads the plugin wherever sketchdeform is installed: it must not need moderngl or
    pillow until a test asks for sketch_images."""
    r = run(BLOCKED + "import sketchdeform.harness.pytest_plugin as p\n"
                      "assert callable(p.sketch_images)\nprint('ok')")
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def test_import_and_help_do_not_load_pymeshlab_and_a_later_import_binds_the_filters():
    """``import sketchdeform`` and ``sketchdeform --help`` stay light (no pymeshlab, scipy,
    Open3D); importing pymeshlab afterwards finds the filters bound all the same."""
    r = run("import sys, sketchdeform\n"
            "assert not {'pymeshlab', 'scipy', 'open3d', 'moderngl'} & set(sys.modules)\n"
            "import pymeshlab\n"
            "assert 'apply_coord_sketch_bend' in pymeshlab.filter_list()\n"
            "assert callable(pymeshlab.MeshSet.apply_coord_sketch_bend)\nprint('ok')")
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
    r = run("import sys, runpy\nsys.argv = ['sketchdeform', '--help']\n"
            "try:\n    runpy.run_module('sketchdeform', run_name='__main__')\n"
            "except SystemExit:\n    pass\n"
            "assert not {'pymeshlab', 'scipy', 'open3d'} & set(sys.modules), sorted(m for m in "
            "sys.modules if m.split('.')[0] in ('pymeshlab', 'scipy', 'open3d'))\n")
    assert r.returncode == 0, r.stderr
