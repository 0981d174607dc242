"""The JSON Schema that ships with the package agrees with the reader: every recorded session
and the spec's example validate; files the reader refuses for their shape are refused."""
import copy
import json

import jsonschema
import numpy as np
import pytest
from test_session import SPEC_EXAMPLE

from helpers import ROOT, STROKES

SCHEMA = json.loads((STROKES / "strokes.schema.json").read_text())


def test_the_schema_is_a_valid_schema():
    jsonschema.Draft202012Validator.check_schema(SCHEMA)


@pytest.mark.parametrize("path", sorted(STROKES.glob("*.strokes.json")), ids=lambda p: p.name)
def test_every_recorded_session_validates(path):
    jsonschema.validate(json.loads(path.read_text()), SCHEMA)


def test_the_spec_example_validates():
    jsonschema.validate(copy.deepcopy(SPEC_EXAMPLE), SCHEMA)
    assert "strokes.schema.json" in (ROOT / "docs" / "STROKES.md").read_text()


@pytest.mark.parametrize("mutate", [
    lambda d: d.update(version=True),
    lambda d: d.update(camera={"width": 800, "height": 600, "eye": ["2.2", 0, 0],
                               "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40}),
    lambda d: d["operations"][0].update(smooth="yes"),
    lambda d: d["operations"][1].pop("angle"),
    lambda d: d["operations"].append({"type": "squash"}),
    lambda d: d["camera"].update(width=20000),
])
def test_what_the_reader_refuses_the_schema_refuses(mutate):
    from sketchdeform.errors import SessionError
    from sketchdeform.session import session_from_dict
    d = copy.deepcopy(SPEC_EXAMPLE)
    mutate(d)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(d, SCHEMA)
    with pytest.raises(SessionError):
        session_from_dict(d)


def test_the_open3d_camera_form_validates(tmp_path):
    import open3d as o3d
    p = o3d.camera.PinholeCameraParameters()
    p.intrinsic = o3d.camera.PinholeCameraIntrinsic(800, 600, 700.0, 700.0, 399.5, 299.5)
    p.extrinsic = np.eye(4)
    path = tmp_path / "c.json"
    o3d.io.write_pinhole_camera_parameters(str(path), p)
    d = copy.deepcopy(SPEC_EXAMPLE)
    d["camera"] = json.loads(path.read_text())
    jsonschema.validate(d, SCHEMA)
    from sketchdeform.session import session_from_dict
    assert session_from_dict(d).camera.K[0, 2] == 400.0


@pytest.mark.parametrize("wrap", [True, False], ids=["ViewTrajectory", "bare view"])
def test_the_open3d_view_form_validates(wrap):
    from test_camera import VIEW

    from sketchdeform.session import session_from_dict
    d = copy.deepcopy(SPEC_EXAMPLE)
    cam = ({"class_name": "ViewTrajectory", "interval": 29, "is_loop": False,
            "trajectory": [VIEW], "version_major": 1, "version_minor": 0} if wrap else
           dict(VIEW))
    d["camera"] = {**cam, "width": 800, "height": 600}
    jsonschema.validate(d, SCHEMA)
    c = session_from_dict(d).camera
    assert c.width == 800 and np.allclose(c.eye, [0, 0, 0.7 * 2 / np.tan(np.radians(30))])
    del d["camera"]["width"]                     # Open3D does not write the window's size
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(d, SCHEMA)
