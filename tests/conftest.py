"""Fixtures shared by the tests; plain helpers are in helpers.py (gui_helpers.py for the real
MeshLab GUI's tests)."""
import os
import shutil
import sys
from pathlib import Path

import pytest

from sketchdeform.builtin_meshes import cylinder
from sketchdeform.camera import Camera
from sketchdeform.meshio import load_mesh


@pytest.fixture(scope="session")
def cow():
    return load_mesh("builtin:cow")


@pytest.fixture(scope="session")
def cyl():
    """Capped cylinder along +y, y in [0, 1], radius 0.1."""
    return cylinder(0.1, 1.0, 32, 65)


@pytest.fixture(scope="session")
def front_camera():
    """Looks at the cylinder from +z; image x = world x, image y = -world y."""
    return Camera.look_at(600, 600, [0.0, 0.5, 3.0], [0.0, 0.5, 0.0], [0.0, 1.0, 0.0], 30.0)


def _gui_exe():
    from sketchdeform.harness import meshlab_gui
    exe = os.environ.get("SKETCHDEFORM_MESHLAB_GUI", "")
    why = None
    if not exe:
        why = ("SKETCHDEFORM_MESHLAB_GUI is not set: build the GUI once with "
               "'bash tests/meshlab_gui/build_gui.sh' and export its output")
    elif not Path(exe).is_file():
        why = f"SKETCHDEFORM_MESHLAB_GUI={exe} is not a file"
    elif meshlab_gui.missing_tools():
        why = f"missing {', '.join(meshlab_gui.missing_tools())} (.ci/run installs them)"
    if why and os.environ.get("CI") == "true":
        pytest.fail(why)                         # CI builds it: a skip there would hide a gap
    if why:
        pytest.skip(why)
    return Path(exe)


@pytest.fixture(scope="session")
def gui_setup(tmp_path_factory):
    """The real MeshLab GUI (test_meshlab_gui*.py), the float plugin built against its
    libmeshlab-common.so, a display: once per test process (each xdist worker its own)."""
    from sketchdeform import meshlab
    from sketchdeform.harness.xdrive import Display
    exe = _gui_exe()
    folder = tmp_path_factory.mktemp("plugin")
    saved = os.environ.get("SKETCHDEFORM_PLUGIN_DIR")
    os.environ["SKETCHDEFORM_PLUGIN_DIR"] = str(folder)
    try:
        so = meshlab.build("float", common_lib=exe.parent / "libmeshlab-common.so",
                           log=lambda *_: None)
    finally:
        if saved is None:
            os.environ.pop("SKETCHDEFORM_PLUGIN_DIR")
        else:
            os.environ["SKETCHDEFORM_PLUGIN_DIR"] = saved
    command = shutil.which("sketchdeform", path=str(Path(sys.executable).parent))
    assert command, "the sketchdeform command of this environment"
    display = Display()
    yield exe, so, command, display
    display.close()


@pytest.fixture
def gui(gui_setup, tmp_path):
    """MeshLab on a copy of pymeshlab's cow; closed after the test."""
    from sketchdeform.harness import meshlab_gui
    from sketchdeform.meshio import sample_mesh_dir
    exe, so, command, display = gui_setup
    cow = tmp_path / "cow.obj"
    shutil.copy(sample_mesh_dir() / "cow.obj", cow)
    g = meshlab_gui.MeshLabGUI(exe, display, tmp_path, so, cow, command)
    yield g
    if g.proc.poll() is None:
        g.screenshot(tmp_path / "last.png")
    g.quit()


#: Test files that start processes, windows, compilers or the real MeshLab GUI, or replay every
#: recorded session: ``pytest -m "not slow"`` leaves them out (the kernels' tests alone).
SLOW_FILES = {"test_meshlab_gui.py", "test_meshlab_gui_tool.py", "test_meshlab_plugin.py",
              "test_live_window.py", "test_harness_images.py", "test_recorded_sessions.py",
              "test_cli.py", "test_robustness.py", "test_properties.py", "test_readme.py",
              "test_minimal_install.py", "test_outputs.py", "test_controller.py",
              "test_parallel.py", "test_corpus.py", "test_reliability.py",
              "test_threads.py", "test_faults.py"}


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.name in SLOW_FILES:
            item.add_marker(pytest.mark.slow)
