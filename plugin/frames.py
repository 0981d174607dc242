"""The frames of a stroke session: the input, the result after each operation, and the morph's
in-between frames. Pure geometry (no rendering): the command line's ``render`` and the
harness draw them."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .sketch import apply_operation
from .topology import AdjacencyCache


@dataclass
class Frame:
    """One frame: a name (file-safe), positions and faces, the camera to view them in, the
    operation it shows (None for the input), the mesh before that operation and its per-stroke
    state (``sketch.BendStroke`` for a bend, ``sketch.AxisStroke`` for twist and scale)."""

    name: str
    U: np.ndarray
    F: np.ndarray
    camera: object
    op: object = None
    op_index: int | None = None
    before: np.ndarray | None = None
    pre: object = None
    F_before: np.ndarray | None = None


def frame_count(session) -> int:
    """How many frames :func:`iter_frames` yields: the input, one per operation, the morph's."""
    return 1 + len(session.operations) + (0 if session.morph_operation is None
                                          else len(session.morph_frames))


def session_frames(session, V, F) -> list:
    """All frames of ``session`` applied to (V, F), in order."""
    return list(iter_frames(session, V, F))


def iter_frames(session, V, F):
    """The frames of ``session`` applied to (V, F), one at a time (a caller that does not keep
    them holds one operation's meshes at a time, whatever the session's length)."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    yield Frame("input", V, F, session.camera)
    U = V
    cam = session.camera
    cache = AdjacencyCache()
    for i, op in enumerate(session.operations):
        key = f"operations[{i}]"
        before, F_before = U, F
        U, F, pre = apply_operation(U, F_before, op, key, cache.of(F_before, len(U)))
        cam = op.camera
        yield Frame(f"op{i}_{op.type}", U, F, cam, op, i, before, pre, F_before)
        if session.morph_operation == i:
            # the in-betweens bend the mesh as it was (refinement applies to the result only)
            frames = pre.in_betweens(op.target, session.morph_frames, op.turning_offset,
                                     f"{key}.target")
            for a, U_a in zip(session.morph_frames, frames, strict=True):
                yield Frame(f"morph{i}_{a:.3f}", U_a, F_before, cam, op, i, before, pre,
                            F_before)
