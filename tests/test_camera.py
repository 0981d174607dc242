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


VIEW_SCRIPT = r"""
import json, sys
import numpy as np
import open3d as o3d
mesh = o3d.geometry.TriangleMesh.create_sphere(1.0)
mesh.translate([0.3, 0.1, -0.2])
mesh.scale(1.7, [0, 0, 0])
vis = o3d.visualization.Visualizer()
assert vis.create_window(width=640, height=480)
vis.add_geometry(mesh)
vc = vis.get_view_control()
vc.rotate(120, -40)
vc.scale(-3)
vc.translate(20, 10)
vc.change_field_of_view(step=-5)
vis.poll_events()
vis.update_renderer()
p = vc.convert_to_pinhole_camera_parameters()
json.dump({"view": vis.get_view_status(), "K": np.asarray(p.intrinsic.intrinsic_matrix).tolist(),
           "E": np.asarray(p.extrinsic).tolist()}, open(sys.argv[1], "w"))
vis.destroy_window()
"""


def _open3d_view_and_pinhole(tmp_path):
    """A real Open3D Visualizer under Xvfb (in a process of its own: a GL window), its view
    moved by hand: the view JSON it copies (``get_view_status``, what Ctrl+C puts on the
    clipboard) and its own pinhole camera."""
    import json
    import subprocess
    import sys

    from sketchdeform.harness.xdrive import Display, missing_tools
    if missing_tools():
        pytest.skip(f"needs {', '.join(missing_tools())} (apt-get install xvfb xdotool)")
    d = Display()
    try:
        out = tmp_path / "view.json"
        r = subprocess.run([sys.executable, "-c", VIEW_SCRIPT, str(out)], env=d.env(tmp_path),
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr[-2000:]
    finally:
        d.close()
    got = json.loads(out.read_text())
    return got["view"], np.array(got["K"]), np.array(got["E"])


def test_open3d_view_json_is_the_camera_open3d_renders(tmp_path):
    """The ViewTrajectory JSON the Visualizer copies (plus the window's size) is read as the
    camera Open3D itself reports for that view."""
    import json

    from sketchdeform.camera import to_open3d
    from sketchdeform.operations import parse_camera
    text, K, E = _open3d_view_and_pinhole(tmp_path)
    d = json.loads(text)
    assert d["class_name"] == "ViewTrajectory"
    for c in (parse_camera({**d, "width": 640, "height": 480}),
              parse_camera(d["trajectory"][0], size=(640, 480))):     # the bare view, --size
        w, h, fx, fy, cx, cy, E2 = to_open3d(c)
        assert (w, h) == (640, 480)
        assert np.allclose([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], K, rtol=0, atol=1e-9)
        assert np.allclose(E2, E, rtol=0, atol=1e-12)


VIEW = {"front": [0.0, 0.0, 1.0], "lookat": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0],
        "zoom": 0.7, "field_of_view": 60.0, "boundingbox_min": [-1.0, -1.0, -1.0],
        "boundingbox_max": [1.0, 1.0, 1.0]}


@pytest.mark.parametrize("c,msg", [
    (VIEW, r"camera\.width: an Open3D view does not record its window's size"),
    ({"class_name": "ViewTrajectory", "trajectory": [VIEW, VIEW], "width": 8, "height": 8},
     r"camera\.trajectory: give exactly one view"),
    ({**VIEW, "width": 8, "height": 8, "field_of_view": 3.0},
     r"camera: field_of_view must be from 5 to 90 degrees .*orthographic"),
    ({**VIEW, "width": 8, "height": 8, "zoom": 0}, r"camera: zoom must be a positive number"),
    ({**VIEW, "width": 8, "height": 8, "up": [0, 0, 1]}, r"camera: .*up is parallel"),
    ({**{k: v for k, v in VIEW.items() if k != "lookat"}, "width": 8, "height": 8},
     r"camera\.lookat: required in an Open3D view"),
    ({**VIEW, "width": 8, "height": 8, "boundingbox_max": [-1, -1, -1]},
     r"camera: boundingbox_max must exceed boundingbox_min"),
])
def test_bad_open3d_views_name_the_key(c, msg):
    from sketchdeform.errors import SessionError
    from sketchdeform.operations import parse_camera
    with pytest.raises(SessionError, match=msg):
        parse_camera(c)
