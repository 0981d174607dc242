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
