"""Property-based: generated sessions, cameras and meshes (duplicated vertices, degenerate
faces, far-off origins, extreme scales). For every input the replay either gives a finite
mesh whose static part is bitwise unchanged, or one SketchDeformError of one line; never
another exception, a crash or a non-finite vertex."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sketchdeform.builtin_meshes import cylinder
from sketchdeform.camera import framing_camera
from sketchdeform.errors import SketchDeformError
from sketchdeform.operations import Bend, Scale, Twist
from sketchdeform.region_of_interest import STATIC
from sketchdeform.sketch import apply_operation

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])


@st.composite
def meshes(draw):
    V, F = cylinder(0.1, 1.0, draw(st.integers(6, 20)), draw(st.integers(3, 20)))
    scale = draw(st.sampled_from([1e-4, 1.0, 1e4]))
    shift = draw(st.sampled_from([0.0, 1e6, -3e3]))
    V = V * scale + shift
    if draw(st.booleans()):                       # duplicated vertices (an unwelded seam)
        k = draw(st.integers(1, 10))
        V = np.vstack([V, V[:k]])
        F = F.copy()
        F[F < k] += len(V) - 2 * k + k            # faces use the copies
    if draw(st.booleans()):                       # a degenerate face
        F = np.vstack([F, [[0, 0, 1]]])
    return V, F.astype(np.int32)


@st.composite
def strokes(draw, camera, min_points=2):
    n = draw(st.integers(min_points, 12))
    W, H = camera.width, camera.height
    xs = st.floats(-0.5 * W, 1.5 * W, allow_nan=False)
    ys = st.floats(-0.5 * H, 1.5 * H, allow_nan=False)
    return np.array([[draw(xs), draw(ys)] for _ in range(n)])


def line_stroke(draw, camera):
    """A stroke along the middle of the view, where it usually hits the model."""
    W, H = camera.width, camera.height
    y0, y1 = draw(st.floats(0.2, 0.5)) * H, draw(st.floats(0.55, 0.8)) * H
    x = draw(st.floats(0.49, 0.51)) * W
    n = draw(st.integers(3, 15))
    return np.column_stack([np.full(n, x) + draw(st.floats(-0.01, 0.01)) * W *
                            np.linspace(0, 1, n), np.linspace(y0, y1, n)])


@st.composite
def cases(draw):
    V, F = draw(meshes())
    cam = framing_camera(V, draw(st.sampled_from([64, 320, 800])),
                         draw(st.sampled_from([48, 240, 600])))
    ref = line_stroke(draw, cam) if draw(st.integers(0, 3)) else draw(strokes(cam))
    kind = draw(st.sampled_from(["bend", "twist", "scale"]))
    try:
        if kind == "bend":
            tgt = ref[0] + (ref - ref[0]) * draw(st.floats(-2, 2)) if draw(st.booleans()) \
                else draw(strokes(cam))
            op = Bend(cam, ref, tgt, smooth=draw(st.booleans()), refine=draw(st.booleans()))
        elif kind == "twist":
            op = Twist(cam, ref, angle=draw(st.floats(-720, 720).filter(lambda a: a != 0)),
                       smooth=draw(st.booleans()))
        else:
            op = Scale(cam, ref, profile=np.array([[0.0, 1.0], [0.5, draw(st.floats(0, 5))],
                                                   [1.0, 1.0]]))
    except SketchDeformError as e:
        op = e                                    # a refused operation is a fine outcome
    return V, F, op


@SETTINGS
@given(cases())
def test_every_generated_case_is_a_finite_mesh_or_one_line(case):
    V, F, op = case
    if isinstance(op, SketchDeformError):
        assert "\n" not in str(op)
        return
    V0 = V.copy()
    try:
        U, F2, pre = apply_operation(V, F, op, "operations[0]")
    except SketchDeformError as e:
        assert "\n" not in str(e) and str(e)
        assert np.array_equal(V, V0)
        return
    assert np.all(np.isfinite(U)) and np.array_equal(V, V0)
    if F2 is F:                                   # not refined: the static part is bitwise
        static = pre.region.labels == STATIC
        assert np.array_equal(U[static], V[static])


def test_the_suite_reaches_both_outcomes():
    """The generator is not vacuous: some cases deform, some are refused."""
    outcomes = set()

    @settings(max_examples=60, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(cases())
    def probe(case):
        V, F, op = case
        if isinstance(op, SketchDeformError):
            outcomes.add("refused")
            return
        try:
            apply_operation(V, F, op, "operations[0]")
            outcomes.add("deformed")
        except SketchDeformError:
            outcomes.add("refused")
    probe()
    assert outcomes == {"deformed", "refused"}


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-10 ** 30, 10 ** 30) |
    st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner,
                                                                max_size=3),
    max_leaves=12)


@st.composite
def hostile_sessions(draw):
    """The recorded cow session with one value replaced by anything JSON can hold."""
    import copy
    import json

    from helpers import STROKES
    d = json.loads((STROKES / "cow_leg.strokes.json").read_text())
    d = copy.deepcopy(d)
    path = draw(st.sampled_from([("camera", "eye"), ("camera", "width"), ("camera",),
                                 ("operations", 0, "reference"), ("operations", 0, "target"),
                                 ("operations", 0, "smooth"), ("operations", 0),
                                 ("operations",), ("version",), ("morph",), ("mesh",),
                                 ("operations", 0, "turning_offset")]))
    node = d
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = draw(JSON_VALUES)
    return d


@pytest.mark.faults
@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(hostile_sessions())
def test_hostile_sessions_through_the_command_line(tmp_path_factory, d):
    """The command line (in-process): exit 0 with a finite mesh, or exit 2 with one line and
    no output file; never a traceback."""
    import contextlib
    import io
    import json

    from sketchdeform.cli import main
    from sketchdeform.meshio import load_mesh
    tmp = tmp_path_factory.mktemp("h")
    s = tmp / "s.strokes.json"
    s.write_text(json.dumps(d))
    out = tmp / "out.ply"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(["apply", str(s), "-o", str(out)])
    if rc == 0:
        U, _ = load_mesh(str(out))
        assert np.all(np.isfinite(U))
    else:
        assert rc == 2 and not out.exists()
        lines = err.getvalue().strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("sketchdeform: error:"), lines
