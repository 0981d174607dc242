"""The reference curve (paper 4.1): a filtered stroke lifted onto the sketch plane.

The sketch plane passes through the first point where the stroke's rays hit the model and is
parallel to the image plane; the filtered stroke is projected onto it. Beyond the paper, where
the stroke crosses a jump in depth and lies longer over the part beyond it (a stroke started
on the body and drawn down the far leg), the plane passes through that part's first hit
(``raycast.drawn_over_point``).
"""
from __future__ import annotations

import numpy as np

from .camera import Camera


def reference_curve(Q, camera: Camera, hit) -> np.ndarray:
    """Lift a filtered stroke onto the sketch plane through ``hit``.

    Parameters
    ----------
    Q : (k, 2) float array
        Filtered screen stroke (``stroke.filtered_stroke``).
    camera : Camera
        The camera the stroke was drawn in.
    hit : (3,) float array
        The first point where a ray of the stroke meets the model.

    Returns
    -------
    C : (k, 3) float array
        The curve in world coordinates, on the plane through ``hit`` with normal
        ``camera.forward``.
    """
    return camera.on_plane(Q, hit)


def target_curve(Q, camera: Camera, plane_point, start) -> np.ndarray:
    """Lift a filtered target stroke onto the reference's sketch plane and translate it so it
    starts where the reference starts (paper 5.1).

    Parameters
    ----------
    Q : (k, 2) float array
        Filtered target stroke.
    camera : Camera
    plane_point : (3,) float array
        A point of the reference's sketch plane.
    start : (3,) float array
        The reference curve's first point.

    Returns
    -------
    T : (k, 3) float array
    """
    T = camera.on_plane(Q, plane_point)
    shift = np.asarray(start, dtype=np.float64) - T[0]
    if np.any(shift != 0.0):   # keep a target equal to the reference bitwise equal to it
        T = T + shift
    return T
