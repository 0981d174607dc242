"""Stroke sessions (../shared/spec/STROKES.md, version 1): reading, writing, every error."""
import copy
import json

import numpy as np
import pytest

from helpers import STROKES
from sketchdeform.errors import SessionError
from sketchdeform.operations import operation_from_dict, parse_camera
from sketchdeform.session import read_session, session_from_dict, write_session

SPEC_EXAMPLE = {
    "format": "sketchdeform-strokes", "version": 1, "mesh": "builtin:cow",
    "camera": {"width": 800, "height": 600,
               "intrinsic": [[700.0, 0.0, 400.0], [0.0, 700.0, 300.0], [0.0, 0.0, 1.0]],
               "extrinsic": [[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 5], [0, 0, 0, 1]]},
    "operations": [
        {"type": "bend", "reference": [[412, 300], [415, 330], [419, 361]],
         "target": [[412, 300], [440, 325], [470, 340]],
         "partition": [[[380, 250], [460, 255]]],
         "turning_offset": [[0.0, 0.0], [0.5, 0.2], [1.0, 1.0]], "smooth": True, "refine": False},
        {"type": "twist", "reference": [[300, 120], [310, 200]], "angle": 90.0,
         "speed": [[0.0, 0.0], [1.0, 1.0]]},
        {"type": "twist", "reference": [[300, 120], [310, 200]],
         "amount": [[500, 500], [590, 500]]},
        {"type": "scale", "reference": [[200, 100], [200, 400]],
         "profile": [[0.0, 1.0], [0.5, 1.6], [1.0, 1.0]]},
        {"type": "view", "camera": {"width": 800, "height": 600, "eye": [3, 1, 4],
                                    "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40.0}}],
    "morph": {"operation": 0, "frames": [0.0, 0.25, 0.5, 0.75, 1.0]}}


def test_spec_example_reads():
    s = session_from_dict(copy.deepcopy(SPEC_EXAMPLE))
    assert [o.type for o in s.operations] == ["bend", "twist", "twist", "scale", "view"]
    assert s.operations[1].angle == 90.0 and s.operations[2].amount.shape == (2, 2)
    assert len(s.operations[0].partition) == 1 and s.operations[0].smooth is True
    assert s.morph_operation == 0 and np.allclose(s.morph_frames, [0, .25, .5, .75, 1])
    assert np.allclose(s.camera.eye, [0, 0, 5])


def test_view_changes_the_camera_of_later_operations():
    d = copy.deepcopy(SPEC_EXAMPLE)
    d["operations"].append({"type": "scale", "reference": [[1, 1], [50, 60]]})
    s = session_from_dict(d)
    assert np.allclose(s.operations[-1].camera.eye, [3, 1, 4])
    assert np.allclose(s.operations[0].camera.eye, [0, 0, 5])


@pytest.mark.parametrize("path", sorted(STROKES.glob("*.strokes.json")), ids=lambda p: p.name)
def test_round_trip(path, tmp_path):
    s = read_session(path)
    out = write_session(s, tmp_path / path.name)
    t = read_session(out)
    assert s.to_dict() == t.to_dict()
    assert json.loads(out.read_text())["format"] == "sketchdeform-strokes"


def test_unknown_keys_are_kept_and_ignored(tmp_path):
    d = copy.deepcopy(SPEC_EXAMPLE)
    d["x-app"] = {"who": "me"}
    d["operations"][0]["x-note"] = "kept"
    s = session_from_dict(d)
    back = s.to_dict()
    assert back["x-app"] == {"who": "me"} and back["operations"][0]["x-note"] == "kept"


def mutate(fn):
    d = copy.deepcopy(SPEC_EXAMPLE)
    fn(d)
    return d


BAD = {
    # The spec's list of errors a reader must name, each with the key in the message.
    "one-point stroke": (lambda d: d["operations"][0].update(reference=[[1, 2]]),
                         r"operations\[0\]\.reference: .*at least two distinct points"),
    "repeated-point stroke": (lambda d: d["operations"][0].update(target=[[1, 2], [1, 2]]),
                              r"operations\[0\]\.target: .*at least two distinct points"),
    "non-finite camera": (lambda d: d["camera"]["extrinsic"][0].__setitem__(3, float("nan")),
                          r"camera"),
    "singular intrinsic": (lambda d: d["camera"].update(
        intrinsic=[[0, 0, 400], [0, 0, 300], [0, 0, 1]]), r"camera: .*singular"),
    "spline out of order": (lambda d: d["operations"][0].update(
        turning_offset=[[0.0, 0.0], [0.6, 0.5], [0.4, 1.0]]),
        r"operations\[0\]\.turning_offset: .*strictly increasing"),
    "spline outside [0,1]": (lambda d: d["operations"][3].update(profile=[[0.0, 1], [1.2, 1]]),
                             r"operations\[3\]\.profile: .*\[0, 1\]"),
    "unknown operation": (lambda d: d["operations"].append({"type": "squash"}),
                          r"operations\[5\]\.type: unknown operation type 'squash'"),
    "morph of a non-bend": (lambda d: d["morph"].update(operation=1),
                            r"morph\.operation: operation 1 is a 'twist'"),
    "infinite number": (lambda d: d["operations"][1].update(angle=float("inf")),
                        r"operations\.1\.angle|operations\[1\]\.angle"),
    "NaN in a stroke": (lambda d: d["operations"][0]["reference"][1].__setitem__(0, float("nan")),
                        r"operations.*reference"),
    # And the shape of the file.
    "wrong format": (lambda d: d.update(format="other"), r"format"),
    "newer version": (lambda d: d.update(version=2), r"version: .*reads version 1"),
    "no mesh": (lambda d: d.pop("mesh"), r"mesh: required"),
    "no camera": (lambda d: d.pop("camera"), r"camera: required"),
    "half a camera": (lambda d: d["camera"].pop("intrinsic"), r"camera"),
    "twist without angle": (lambda d: d["operations"][1].pop("angle"),
                            r"operations\[1\]: a twist needs exactly one"),
    "partition of three points": (lambda d: d["operations"][0].update(
        partition=[[[1, 1], [2, 2], [3, 3]]]), r"operations\[0\]\.partition\[0\]"),
    "smooth not a bool": (lambda d: d["operations"][0].update(smooth="yes"),
                          r"operations\[0\]\.smooth"),
    "morph frame outside": (lambda d: d["morph"].update(frames=[0.0, 1.5]), r"morph\.frames"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_errors_name_the_key(case):
    fn, pattern = BAD[case]
    with pytest.raises(SessionError, match=pattern):
        session_from_dict(mutate(fn))


def test_nan_in_file_text(tmp_path):
    p = tmp_path / "bad.strokes.json"
    p.write_text(json.dumps(SPEC_EXAMPLE).replace("90.0", "NaN"))
    with pytest.raises(SessionError, match="NaN.*finite"):
        read_session(p)


def test_not_json_and_missing(tmp_path):
    p = tmp_path / "bad.strokes.json"
    p.write_text("{not json")
    with pytest.raises(SessionError, match="not valid JSON"):
        read_session(p)
    with pytest.raises(SessionError, match="no such session file"):
        read_session(tmp_path / "missing.strokes.json")


def test_operations_are_frozen_values_that_check_themselves():
    import dataclasses

    from sketchdeform.camera import Camera
    from sketchdeform.operations import OPERATION_TYPES, Bend, Twist
    from sketchdeform.sketch import run_operations
    s = session_from_dict(copy.deepcopy(SPEC_EXAMPLE))
    assert set(OPERATION_TYPES) == {"bend", "twist", "scale", "view"}
    for op, raw in zip(s.operations, SPEC_EXAMPLE["operations"], strict=True):
        assert type(op) is OPERATION_TYPES[raw["type"]]
        with pytest.raises(dataclasses.FrozenInstanceError):
            op.camera = None
        if hasattr(op, "reference"):
            with pytest.raises(ValueError):
                op.reference[0, 0] = 1.0                    # the arrays are read-only too
    cam = s.camera
    with pytest.raises(SessionError, match="angle: a twist needs exactly one"):
        Twist(cam, [[0, 0], [1, 1]])
    with pytest.raises(SessionError, match="angle: .* beyond"):
        Twist(cam, [[0, 0], [1, 1]], angle=1e9)
    with pytest.raises(SessionError, match=r"partition\[0\]: a cut line is exactly two"):
        Bend(cam, [[0, 0], [1, 1]], [[0, 0], [2, 2]], partition=[[[0, 0], [1, 1], [2, 2]]])
    with pytest.raises(SessionError, match="smooth: must be true or false"):
        Bend(cam, [[0, 0], [1, 1]], [[0, 0], [2, 2]], smooth="no")
    assert isinstance(cam, Camera) and run_operations is not None


def test_a_filters_parameters_are_checked_by_the_session_validator():
    """The filters turn their JSON-text parameters into the session's form and call the one
    validator: the same record, and the same message with the key bare."""
    from sketchdeform.filters import operation
    cam = {"width": 800, "height": 600, "eye": [0, 0, 3], "target": [0, 0, 0],
           "up": [0, 1, 0], "fov_y": 40}
    ref, tgt = [[300, 300], [400, 310], [500, 330]], [[300, 300], [400, 280], [480, 220]]
    spline = [[0, 0], [0.5, 0.6], [1, 1]]
    camera = parse_camera(cam, "camera")
    cases = [
        ("apply_coord_sketch_bend",
         dict(reference=ref, target=tgt, partition=[[[350, 250], [350, 350]]],
              turning_offset=spline, smooth=False, refine=True),
         {"type": "bend", "reference": ref, "target": tgt,
          "partition": [[[350, 250], [350, 350]]], "turning_offset": spline, "smooth": False,
          "refine": True}),
        ("apply_coord_sketch_twist", dict(reference=ref, amount=tgt, speed=spline),
         {"type": "twist", "reference": ref, "amount": tgt, "speed": spline}),
        ("apply_coord_sketch_twist", dict(reference=ref, angle="30"),
         {"type": "twist", "reference": ref, "angle": 30}),
        ("apply_coord_sketch_scale", dict(reference=ref, profile=spline, smooth=True),
         {"type": "scale", "reference": ref, "profile": spline, "smooth": True}),
    ]
    for name, p, o in cases:
        params = {k: v if isinstance(v, (bool, str)) else json.dumps(v) for k, v in p.items()}
        got = operation(name, {**params, "camera": json.dumps(cam)})
        assert got.to_dict() == operation_from_dict(o, "operations[0]", camera).to_dict()
        assert got.extra == {}
    with pytest.raises(SessionError, match=r"^target: .*at least two distinct") as e:
        operation("apply_coord_sketch_bend", {"reference": json.dumps(ref),
                                              "target": "[[1, 2], [1, 2]]",
                                              "camera": json.dumps(cam)})
    with pytest.raises(SessionError, match=r"^operations\[0\]\.target: ") as s:
        operation_from_dict({"type": "bend", "reference": ref, "target": [[1, 2], [1, 2]]},
                            "operations[0]", camera)
    assert str(s.value) == f"operations[0].{e.value}"


def test_a_scales_smooth_flag_is_a_known_key():
    o = operation_from_dict({"type": "scale", "reference": [[0, 0], [9, 9]], "smooth": False},
                            "operations[0]", parse_camera(SPEC_EXAMPLE["camera"], "camera"))
    assert o.extra == {} and "smooth" not in o.to_dict()
