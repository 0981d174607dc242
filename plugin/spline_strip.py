"""The spline strip of the live window and the MeshLab tool: after an operation its spline
controls (paper 5.3: a bend's turning offsets, a twist's speed, a scale's profile) show as five
handles along the bottom of the view, dragged up and down to reshape the operation."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .spline import control_spline

#: Spline controls per operation type: (the operation's field, label, value range, default
#: F(s) when the operation has none).
SPLINES = {"bend": ("turning_offset", "turning offset F(s)", (-1.0, 2.0), lambda s: s),
           "twist": ("speed", "twist speed F(s)", (-1.0, 2.0), lambda s: s),
           "scale": ("profile", "scale profile F(s)", (0.0, 3.0), lambda s: np.ones_like(s))}

#: Handles of a spline strip (at these s), its margins and height in pixels, and how near a
#: press must be to a handle to take it.
SPLINE_S = (0.0, 0.25, 0.5, 0.75, 1.0)
STRIP_MARGIN_PX, STRIP_HEIGHT_PX, STRIP_BOTTOM_PX, HANDLE_PICK_PX = 40, 70, 14, 12


@dataclass
class SplineEditor:
    """The spline strip of the last operation: control points [s, F(s)] the user drags
    vertically (s stays), drawn in a ``width`` x ``height`` view, ``bottom`` pixels above its
    bottom edge (more where the view draws something of its own there)."""

    kind: str                      # "bend", "twist" or "scale"
    points: np.ndarray             # (5, 2)
    width: int
    height: int
    grabbed: int | None = None
    changed: bool = False
    bottom: int = STRIP_BOTTOM_PX

    @property
    def field(self) -> str:
        return SPLINES[self.kind][0]

    @property
    def label(self) -> str:
        return SPLINES[self.kind][1]

    def _box(self):
        x0, x1 = STRIP_MARGIN_PX, self.width - STRIP_MARGIN_PX
        y1 = self.height - self.bottom
        return x0, x1, y1 - STRIP_HEIGHT_PX, y1

    def to_screen(self, P) -> np.ndarray:
        x0, x1, y0, y1 = self._box()
        lo, hi = SPLINES[self.kind][2]
        P = np.asarray(P, float)
        return np.column_stack([x0 + P[:, 0] * (x1 - x0),
                                y1 - (P[:, 1] - lo) / (hi - lo) * (y1 - y0)])

    def value_at(self, y) -> float:
        x0, x1, y0, y1 = self._box()
        lo, hi = SPLINES[self.kind][2]
        return float(np.clip(lo + (y1 - y) / (y1 - y0) * (hi - lo), lo, hi))

    def pick(self, x, y) -> int | None:
        if self.width < 4 * STRIP_MARGIN_PX or self.height < 3 * STRIP_HEIGHT_PX + self.bottom:
            return None                                   # too small a view for a strip
        d = np.linalg.norm(self.to_screen(self.points) - [x, y], axis=1)
        i = int(np.argmin(d))
        return i if d[i] <= HANDLE_PICK_PX else None

    def drag(self, y):
        P = self.points.copy()
        P[self.grabbed, 1] = self.value_at(y)
        self.points = P
        self.changed = True

    def polylines(self) -> list:
        """(kind, (k, 2) screen points): the frame, the identity line, the curve, the
        handles (small squares)."""
        x0, x1, y0, y1 = self._box()
        out = [("ui", np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]], float))]
        s = np.linspace(0.0, 1.0, 41)
        default = SPLINES[self.kind][3]
        out.append(("ui", self.to_screen(np.column_stack([s, default(s)]))))
        f = control_spline(self.points, name=self.field)
        out.append(("handle", self.to_screen(np.column_stack([s, f(s)]))))
        for q in self.to_screen(self.points):
            r = 4.0
            out.append(("handle", q + np.array([[-r, -r], [r, -r], [r, r], [-r, r], [-r, -r]])))
        return out
