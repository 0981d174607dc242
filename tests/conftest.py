import os
from pathlib import Path

import numpy as np
import pytest

from sketchdeform.builtin_meshes import cylinder
from sketchdeform.camera import Camera
from sketchdeform.meshio import load_mesh

ROOT = Path(__file__).resolve().parents[1]
STROKES = ROOT / "strokes"
SHARED = Path(os.environ.get("SKETCHDEFORM_SHARED", ROOT.parent / "shared"))


def pytest_addoption(parser):
    parser.addoption("--update-references", action="store_true", default=False,
                     help="rewrite reference_images/ from the current renders")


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


def screen_line(camera, A, B, n=40):
    """Screen samples of the world segment A-B."""
    X = np.linspace(A, B, n)
    return camera.project(X)[0]


def diag(V):
    return float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))


def shared_mesh(name):
    p = SHARED / "meshes" / name
    if not p.is_file():
        pytest.skip(f"{p} not present (../shared is only beside a developer's checkout)")
    return load_mesh(str(p))


def rotation_about(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
