"""Helpers shared by the tests (imported as ``helpers``; pyproject puts tests/ on the path).
Fixtures live in conftest.py."""
import os
from pathlib import Path

import numpy as np
import pytest

from sketchdeform.meshio import load_mesh
from sketchdeform.topology import bbox_diagonal

ROOT = Path(__file__).resolve().parents[1]
STROKES = ROOT / "strokes"
SHARED = Path(os.environ.get("SKETCHDEFORM_SHARED", ROOT.parent / "shared"))


def screen_line(camera, A, B, n=40):
    """Screen samples of the world segment A-B."""
    X = np.linspace(A, B, n)
    return camera.project(X)[0]


def diag(V):
    return bbox_diagonal(V)


def shared_mesh(name):
    p = SHARED / "meshes" / name
    if not p.is_file():
        pytest.skip(f"{p} not present (../shared is only beside a developer's checkout)")
    return load_mesh(str(p))


def rotation_about(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def screen_distance(camera, A, B) -> float:
    """Largest on-screen distance (pixels) between corresponding points A and B (n, 3)."""
    import numpy as np
    return float(np.linalg.norm(camera.project(A)[0] - camera.project(B)[0], axis=1).max())
