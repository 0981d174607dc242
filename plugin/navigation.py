"""The live session's view: where it looks from, and orbiting, panning and zooming it with
the mouse. ``controller.LiveController`` holds one :class:`Navigation`; a host that
navigates itself (MeshLab's edit tool) hands its view over with :meth:`Navigation.take`."""
from __future__ import annotations

import numpy as np

from .camera import Camera

#: Orbit speed (radians per pixel) and zoom factor per scroll step.
ORBIT_RAD_PER_PX = 0.01
ZOOM_PER_STEP = 0.9


class Navigation:
    """A view that turns about a target point, slides and moves towards it.

    Parameters
    ----------
    camera : Camera
        The first view.
    centre : (3,) float array or None
        What orbiting turns about (its depth along the view: the mesh's centre); None: a
        point one unit ahead.
    """

    def __init__(self, camera: Camera, centre=None):
        self.centre = None if centre is None else np.asarray(centre, dtype=np.float64)
        self.take(camera)

    def take(self, cam: Camera) -> None:
        """Take the view of ``cam``; orbiting turns about the centre's depth."""
        self.width, self.height = cam.width, cam.height
        self.eye = cam.eye.copy()
        self.up = -cam.down
        c = self.centre if self.centre is not None else cam.eye
        depth = float((c - self.eye) @ cam.forward)
        self.target = self.eye + cam.forward * (depth if depth > 0 else 1.0)
        self.fy = float(cam.K[1, 1])
        self._camera = cam

    @property
    def camera(self) -> Camera:
        """The current view."""
        return self._camera

    def _rebuild(self) -> None:
        fov = float(np.degrees(2 * np.arctan(0.5 * self.height / self.fy)))
        self._camera = Camera.look_at(self.width, self.height, self.eye, self.target, self.up,
                                      fov)

    def orbit(self, dx, dy) -> None:
        """Turn the view about its target by a drag of (dx, dy) pixels."""
        cam = self._camera
        d = self.eye - self.target
        for axis, ang in ((-cam.down, -dx * ORBIT_RAD_PER_PX), (cam.right, -dy * ORBIT_RAD_PER_PX)):
            d = _rotate(d, axis, ang)
            self.up = _rotate(self.up, axis, ang)
        self.eye = self.target + d
        self._rebuild()

    def pan(self, dx, dy) -> None:
        """Slide the view by a drag of (dx, dy) pixels (the point under the cursor follows)."""
        cam = self._camera
        dist = float(np.linalg.norm(self.eye - self.target))
        move = (-dx * cam.right - dy * cam.down) * dist / self.fy
        self.eye = self.eye + move
        self.target = self.target + move
        self._rebuild()

    def zoom(self, steps) -> None:
        """Move towards the target (positive steps) or away from it."""
        d = self.eye - self.target
        self.eye = self.target + d * ZOOM_PER_STEP ** float(steps)
        self._rebuild()


def _rotate(v, axis, angle):
    k = axis / np.linalg.norm(axis)
    c, s = np.cos(angle), np.sin(angle)
    return v * c + np.cross(k, v) * s + k * (k @ v) * (1 - c)
