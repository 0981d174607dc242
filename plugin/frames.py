"""The frames of a stroke session: the input, the result after each operation, and the morph's
in-between frames. Pure geometry (no rendering): the command line's ``render`` and the
harness draw them."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .adjacency import vertex_adjacency
from .morph import morph_frame
from .sketch import apply_operation, target_of


@dataclass
class Frame:
    """One frame: a name (file-safe), positions, the camera to view them in, the operation it
    shows (None for the input), the positions before that operation and its per-stroke state
    (``SketchBend`` for a bend, ``AxisData`` for twist and scale)."""

    name: str
    U: np.ndarray
    camera: object
    op: object = None
    op_index: int | None = None
    before: np.ndarray | None = None
    pre: object = None


def session_frames(session, V, F) -> list:
    """All frames of ``session`` applied to (V, F), in order."""
    V = np.asarray(V, dtype=np.float64)
    frames = [Frame("input", V, session.camera)]
    U = V
    cam = session.camera
    adjacency = vertex_adjacency(F, len(V))               # once per mesh
    for i, op in enumerate(session.operations):
        key = f"operations[{i}]"
        before = U
        U, pre = apply_operation(U, F, op, key, adjacency)
        cam = op.camera
        frames.append(Frame(f"op{i}_{op.type}", U, cam, op, i, before, pre))
        if session.morph_operation == i:
            T = target_of(pre, op.target, f"{key}.target")
            for a in session.morph_frames:
                frames.append(Frame(f"morph{i}_{a:.3f}", morph_frame(pre.data, T, a), cam, op, i,
                                    before, pre))
    return frames
