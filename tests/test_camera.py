import numpy as np
import pytest

from sketchdeform.camera import Camera
from sketchdeform.errors import CameraError


def test_look_at_matches_spec_pinhole_example():
    # The spec's pinhole example: camera at z = 5 looking down -z, y image-down = -world y.
    E = [[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 5], [0, 0, 0, 1]]
    K = [[700.0, 0, 400], [0, 700.0, 300], [0, 0, 1]]
    a = Camera(800, 600, K, E)
    b = Camera.look_at(800, 600, [0, 0, 5], [0, 0, 0], [0, 1, 0],
                       2 * np.degrees(np.arctan(300 / 700)))
    assert np.allclose(a.E, b.E) and np.allclose(a.K, b.K)
    assert np.allclose(a.eye, [0, 0, 5]) and np.allclose(a.forward, [0, 0, -1])
    assert np.allclose(a.right, [1, 0, 0]) and np.allclose(a.down, [0, -1, 0])


def test_rays_and_projection_round_trip():
    cam = Camera.look_at(640, 480, [1.0, 2.0, 3.0], [0.1, -0.2, 0.3], [0, 1, 0], 50.0)
    P = np.array([[0.0, 0.0], [320.0, 240.0], [639.5, 10.25], [17.0, 470.0]])
    O, D = cam.rays(P)
    X = O + 2.5 * D
    Q, z = cam.project(X)
    assert np.allclose(Q, P, atol=1e-9) and np.all(z > 0)
    # Points on the sketch plane through a point, parallel to the image.
    C = cam.on_plane(P, [0.1, -0.2, 0.3])
    assert np.allclose((C - [0.1, -0.2, 0.3]) @ cam.forward, 0, atol=1e-12)
    assert np.allclose(cam.project(C)[0], P, atol=1e-9)


@pytest.mark.parametrize("K,E,msg", [
    ([[0, 0, 400], [0, 700, 300], [0, 0, 1]], np.eye(4), "singular"),
    ([[700, 0, 400], [0, 700, 300], [0, 0, 1]], np.full((4, 4), np.nan), "NaN or infinite"),
    ([[700, 0, np.inf], [0, 700, 300], [0, 0, 1]], np.eye(4), "NaN or infinite"),
    (np.eye(2), np.eye(4), "3x3"),
])
def test_bad_cameras(K, E, msg):
    with pytest.raises(CameraError, match=msg):
        Camera(800, 600, K, E)


def test_bad_look_at():
    with pytest.raises(CameraError, match="coincide"):
        Camera.look_at(10, 10, [0, 0, 0], [0, 0, 0], [0, 1, 0], 40)
    with pytest.raises(CameraError, match="parallel"):
        Camera.look_at(10, 10, [0, 0, 1], [0, 0, 0], [0, 0, 1], 40)


def test_open3d_cameras_round_trip_bitwise(tmp_path):
    """One convention (pixel (0, 0)'s corner at 0), converted at Open3D's boundary: a camera
    through Open3D's PinholeCameraParameters, its JSON file and back is the same camera, and
    the same strokes bend the cow the same, bitwise."""
    import json

    import open3d as o3d

    from helpers import STROKES
    from sketchdeform.camera import from_open3d, to_open3d
    from sketchdeform.meshio import load_session
    from sketchdeform.operations import Bend, parse_camera
    from sketchdeform.sketch import replay
    s, V, F = load_session(STROKES / "cow_leg.strokes.json")
    cam = s.camera
    w, h, fx, fy, cx, cy, E = to_open3d(cam)
    assert (cx, cy) == (cam.K[0, 2] - 0.5, cam.K[1, 2] - 0.5)
    p = o3d.camera.PinholeCameraParameters()
    p.intrinsic = o3d.camera.PinholeCameraIntrinsic(w, h, fx, fy, cx, cy)
    p.extrinsic = E
    back = from_open3d(w, h, np.asarray(p.intrinsic.intrinsic_matrix), p.extrinsic)
    assert np.array_equal(back.K, cam.K) and np.array_equal(back.E, cam.E)
    path = tmp_path / "cam.json"
    o3d.io.write_pinhole_camera_parameters(str(path), p)
    read = parse_camera(json.loads(path.read_text()), "camera")
    assert np.array_equal(read.K, cam.K) and np.array_equal(read.E, cam.E)
    op = s.operations[0]
    a = replay(V, F, [op])[0]
    b = replay(V, F, [Bend(read, op.reference, op.target)])[0]
    assert np.array_equal(a, b)
