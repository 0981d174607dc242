"""Fixtures shared by the tests; plain helpers are in helpers.py."""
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


#: Test files that start processes, windows, compilers or the real MeshLab GUI, or replay every
#: recorded session: ``pytest -m "not slow"`` leaves them out (the kernels' tests alone).
SLOW_FILES = {"test_meshlab_gui.py", "test_meshlab_plugin.py", "test_live_window.py",
              "test_harness_images.py", "test_recorded_sessions.py", "test_cli.py",
              "test_robustness.py", "test_properties.py", "test_readme.py",
              "test_minimal_install.py", "test_outputs.py", "test_controller.py",
              "test_parallel.py", "test_corpus.py", "test_reliability.py",
              "test_threads.py", "test_faults.py"}


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.name in SLOW_FILES:
            item.add_marker(pytest.mark.slow)
