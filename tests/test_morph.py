"""Skeleton-based morph (paper 6.1)."""
import numpy as np
import pymeshlab
import pytest

from helpers import diag, screen_line
from sketchdeform.morph import in_between_curve, linear_frame, morph_frame, morph_frames
from sketchdeform.sketch import sketch_bend_precomputation, sketch_bend_solve, target_of


@pytest.fixture(scope="module")
def bend90(cyl, front_camera):
    V, F = cyl
    cam = front_camera
    ref = screen_line(cam, [0, 0.2, 0.1], [0, 1.1, 0.1], 60)
    a = np.linspace(0, np.pi / 2, 60)
    r = np.linalg.norm(ref[-1] - ref[0]) / (np.pi / 2)
    tgt = ref[0] + np.column_stack([r * (1 - np.cos(a)), -r * np.sin(a)])   # quarter circle
    pre = sketch_bend_precomputation(V, F, cam, ref)
    return V, F, pre, target_of(pre, tgt), sketch_bend_solve(pre, tgt)


def edges(F):
    E = np.vstack([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    return np.unique(np.sort(E, axis=1), axis=0)


def test_ends_are_input_and_bend(bend90):
    V, F, pre, T, U = bend90
    assert np.abs(morph_frame(pre.data, T, 0.0) - V).max() <= 1e-12 * diag(V)
    assert np.abs(morph_frame(pre.data, T, 1.0) - U).max() <= 1e-12 * diag(V)
    assert np.abs(in_between_curve(pre.data, T, 1.0)[-1] - T[-1]).max() < 1e-12


def test_middle_frame_keeps_edge_lengths_better_than_linear(bend90):
    V, F, pre, T, U = bend90
    E = edges(F)
    reg = np.zeros(len(V), bool)
    reg[pre.region.region] = True
    E = E[reg[E[:, 0]] & reg[E[:, 1]]]

    def err(X):
        l0 = np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1)
        l1 = np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1)
        return float(np.mean(np.abs(l1 / l0 - 1)))
    e_morph = err(morph_frame(pre.data, T, 0.5))
    e_lin = err(linear_frame(V, U, 0.5))
    e_end = err(U)
    print(f"mean |edge length ratio - 1| at a=0.5: morph {e_morph:.4f}, linear {e_lin:.4f}, "
          f"full bend {e_end:.4f}")
    assert e_morph < 0.5 * e_lin


def test_frames_change_monotonically(bend90):
    V, F, pre, T, U = bend90
    fr = morph_frames(pre.data, T, np.linspace(0, 1, 9))
    tip = pre.region.rigid if len(pre.region.rigid) else pre.region.region
    d = [np.linalg.norm(X[tip] - V[tip], axis=1).mean() for X in fr]
    assert np.all(np.diff(d) > 0)
    # The tip's direction turns steadily from the reference's to the target's.
    c = [X[tip].mean(axis=0) - pre.C[0] for X in fr]
    ang = np.unwrap([np.arctan2(v @ pre.plane.e2, v @ pre.plane.e1) for v in c])
    assert np.all(np.diff(ang) * np.sign(ang[-1] - ang[0]) > 0)


def test_morph_filter_adds_layers(cow):
    from helpers import STROKES
    from sketchdeform.meshio import sample_mesh_dir
    from sketchdeform.session import read_session
    op = read_session(STROKES / "cow_leg.strokes.json").operations[0]
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(sample_mesh_dir() / "cow.obj"))
    V0 = ms.current_mesh().vertex_matrix().copy()
    ms.generate_sketch_morph_frames(reference=op.reference, target=op.target,
                                    camera=op.camera, frames=[0.0, 0.5, 1.0])
    assert ms.mesh_number() == 4
    assert np.array_equal(ms.current_mesh().vertex_matrix(), V0)
    with pytest.raises(pymeshlab.PyMeshLabException, match="frames"):
        ms.generate_sketch_morph_frames(reference=op.reference, target=op.target,
                                        camera=op.camera, frames=[1.5])
    assert ms.mesh_number() == 4


def test_a_turning_offset_bends_morph_ends_on_the_bend():
    """strokes/cylinder_s_curve has turning offsets (paper 5.3): with a morph added, the
    frames that `render`, the harness and --gif draw end on the bend itself (they ended 14.5 %
    of the diagonal away when the morph's target left the offsets out)."""
    import json

    from helpers import STROKES
    from sketchdeform.frames import session_frames
    from sketchdeform.meshio import load_mesh
    from sketchdeform.session import session_from_dict
    d = json.loads((STROKES / "cylinder_s_curve.strokes.json").read_text())
    assert d["operations"][0].get("turning_offset")
    d["morph"] = {"operation": 0, "frames": [0.0, 0.5, 1.0]}
    s = session_from_dict(d)
    V, F = load_mesh(s.mesh)
    frames = session_frames(s, V, F)
    bent = next(f for f in frames if f.name == "op0_bend").U
    last = next(f for f in frames if f.name == "morph0_1.000").U
    first = next(f for f in frames if f.name == "morph0_0.000").U
    assert np.abs(last - bent).max() <= 1e-9 * diag(V)
    assert np.abs(first - V).max() <= 1e-12 * diag(V)


def test_every_face_s_morph_of_a_turning_offset_bend_ends_on_the_bend(tmp_path):
    """The morph's last frame is the bend it morphs, turning offset (paper 5.3) included, in
    every face that draws a morph: the session frames (``sketchdeform render``, the harness,
    ``--gif``), the numpy API and the live window. (The session frames once built their
    target without the offset and ended 14.5 % of the diagonal away.)"""
    import dataclasses

    from helpers import STROKES
    from sketchdeform import api
    from sketchdeform.controller import controller_from_session
    from sketchdeform.frames import iter_frames
    from sketchdeform.meshio import load_session
    session, V, F = load_session(STROKES / "cylinder_s_curve.strokes.json")
    op = session.operations[0]
    assert op.turning_offset is not None
    session = dataclasses.replace(session, morph_operation=0, morph_frames=np.array([0.5, 1.0]))
    frames = {f.name: f for f in iter_frames(session, V, F)}
    U = frames["op0_bend"].U
    d = diag(V)
    assert np.abs(U - V).max() > 0.1 * d                   # the bend bends
    assert np.abs(frames["morph0_1.000"].U - U).max() <= 1e-9 * d
    assert np.abs(frames["morph0_0.500"].U - U).max() > 0.05 * d
    W = api.morph(V, F, op.camera, op.reference, op.target, [1.0],
                  turning_offset=op.turning_offset)[0]
    assert np.abs(W - api.bend(V, F, op.camera, op.reference, op.target,
                               turning_offset=op.turning_offset)).max() <= 1e-9 * d
    assert np.abs(W - U).max() <= 1e-9 * d
    ctl = controller_from_session(session, V, F, tmp_path / "s.strokes.json", log=lambda m: None)
    ctl.play_morph()
    assert np.abs(ctl.playback[12] - ctl.U).max() <= 1e-9 * d     # the 13th frame: a = 1
    assert np.array_equal(ctl.U, U)
