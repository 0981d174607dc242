"""The live session's undo history: the steps done, each with the mesh after it, and the ones
undone, which redo puts back until a new step clears them. ``controller.LiveController``
holds one :class:`History` and does what a user sees around it (the mesh shown, the spline
strip, the messages, the autosave)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .camera import Camera


@dataclass
class Step:
    """One undoable step: the operations it added to the session (a "view" when the camera
    moved since the last one, then the operation), the mesh after it, its per-stroke state
    (kept for the last step only, for its spline handles and its morph) and, for a spline
    edit, the step it replaced (undo puts that back)."""

    ops: list
    U: np.ndarray
    F: np.ndarray
    pre: Any = None                 # the stroke's precomputation (BendStroke or AxisStroke)
    replaced: "Step | None" = None
    lineage: Any = None             # refinement.FaceLineage of F over the input's faces


class History:
    """The steps done (``steps``) and undone (``redo_steps``, the last undone last)."""

    def __init__(self):
        self.steps: list[Step] = []
        self.redo_steps: list[Step] = []

    @property
    def last(self) -> Step | None:
        return self.steps[-1] if self.steps else None

    def push(self, step: Step, clear_redo: bool = True) -> None:
        """Append a step; only the last one keeps its per-stroke state (memory). A new step
        clears what was undone (``clear_redo``: a session's replayed view keeps it)."""
        if self.steps:
            self.steps[-1].pre = None
        self.steps.append(step)
        if clear_redo:
            self.redo_steps.clear()

    def replace_last(self, step: Step) -> None:
        """The last step made again (a spline edit): ``step.replaced`` is the one it
        replaces, which undo puts back."""
        self.steps[-1] = step
        self.redo_steps.clear()

    def undo(self) -> bool:
        """Take the last step back (a spline edit: back to the step it replaced); False when
        there is none."""
        if not self.steps:
            return False
        last = self.steps.pop()
        if last.replaced is not None:
            self.steps.append(last.replaced)
        self.redo_steps.append(last)
        return True

    def redo(self) -> bool:
        """Put the last undone step back; False when there is none."""
        if not self.redo_steps:
            return False
        step = self.redo_steps.pop()
        if step.replaced is not None:
            self.steps.pop()
        self.steps.append(step)
        return True

    def operations(self) -> list:
        """The session's operations, step after step."""
        return [op for st in self.steps for op in st.ops]

    def view_before(self, k: int, first: Camera) -> Camera:
        """The camera the session has after its first ``k`` steps (``first`` before any)."""
        cam = first
        for st in self.steps[:k]:
            for op in st.ops:
                cam = op.camera
        return cam
