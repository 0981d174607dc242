"""Every colour sketchdeform draws with, in one place (RGB in [0, 1]; ``*_RGB8`` for pillow).

The mesh is drawn in ``BASE``; a region coloured by s runs blue (0) through green to red (1)
(paper Fig. 3, :func:`s_colors`), its rigid parts ``RIGID`` gold; strokes are drawn reference
blue, target red, cut lines green, in the pictures (pillow) and the live window alike.
"""
from __future__ import annotations

import numpy as np

BASE = np.array([0.80, 0.78, 0.72])
RIGID = np.array([0.85, 0.70, 0.20])

STROKE_RGB8 = {"reference": (30, 60, 230), "target": (230, 30, 30), "cut": (20, 170, 40),
               "ui": (120, 120, 120), "handle": (200, 110, 0), "text": (20, 20, 20)}
STROKE = {kind: tuple(c / 255.0 for c in rgb) for kind, rgb in STROKE_RGB8.items()}

_S_BLUE = np.array([0.15, 0.30, 0.95])
_S_GREEN = np.array([0.20, 0.85, 0.30])
_S_RED = np.array([0.95, 0.15, 0.10])


def s_colors(s) -> np.ndarray:
    """(n, 3) colours of parameters ``s`` (n,): blue at 0, green at 0.5, red at 1."""
    s = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)[:, None]
    lo = _S_BLUE + (_S_GREEN - _S_BLUE) * np.clip(2 * s, 0, 1)
    return np.where(s < 0.5, lo, _S_GREEN + (_S_RED - _S_GREEN) * np.clip(2 * s - 1, 0, 1))


def region_colours(values, n) -> np.ndarray:
    """(n, 3) colours of a region shown by s: the base colour, s on the region (blue .. red),
    gold on the rigid part (``values``: nan static, s in [0, 1] region, inf rigid, as the
    live controller's ``colours()``; None: all base)."""
    col = np.tile(BASE, (n, 1))
    if values is None:
        return col
    v = np.asarray(values)
    reg = np.isfinite(v)
    col[reg] = s_colors(v[reg])
    col[np.isposinf(v)] = RIGID
    return col
