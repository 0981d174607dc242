"""Camera: pixels <-> rays, projection, and the sketch plane (paper 4.1).

The camera is a pinhole in the OpenCV convention, as Open3D's ``PinholeCameraParameters``
holds it: ``K`` (3, 3) intrinsic in pixels, ``E`` (4, 4) world-to-camera extrinsic with camera
x to the right, y downwards and z forwards. Screen points are ``[x, y]`` in continuous pixel
coordinates of the image, origin at the top-left corner of the image (the corner of pixel
(0, 0)), x to the right, y downwards: the coordinates of mouse events.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import CameraError


@dataclass(frozen=True)
class Camera:
    """Pinhole camera.

    Attributes
    ----------
    width, height : int
        Image size in pixels.
    K : (3, 3) float array
        Intrinsic matrix (fx, fy, cx, cy in pixels).
    E : (4, 4) float array
        World-to-camera extrinsic matrix, OpenCV convention.
    """

    width: int
    height: int
    K: np.ndarray
    E: np.ndarray

    def __post_init__(self):
        K = np.array(self.K, dtype=np.float64)
        E = np.array(self.E, dtype=np.float64)
        if K.shape != (3, 3):
            raise CameraError(f"camera intrinsic must be 3x3, got shape {K.shape}")
        if E.shape != (4, 4):
            raise CameraError(f"camera extrinsic must be 4x4, got shape {E.shape}")
        if not (np.all(np.isfinite(K)) and np.all(np.isfinite(E))):
            raise CameraError("camera matrices contain NaN or infinite numbers; give finite values")
        if abs(np.linalg.det(K)) < 1e-12 or K[0, 0] == 0 or K[1, 1] == 0:
            raise CameraError("camera intrinsic is singular (fx, fy must be non-zero); "
                              "give [[fx,0,cx],[0,fy,cy],[0,0,1]]")
        R = E[:3, :3]
        if abs(np.linalg.det(R)) < 1e-9:
            raise CameraError("camera extrinsic rotation is singular; give a rotation matrix")
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise CameraError(f"camera width and height must be positive, got "
                              f"{self.width} x {self.height}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "E", E)
        object.__setattr__(self, "width", int(self.width))
        object.__setattr__(self, "height", int(self.height))

    # -- frames ------------------------------------------------------------------------
    @property
    def R(self) -> np.ndarray:
        """(3, 3) world-to-camera rotation."""
        return self.E[:3, :3]

    @property
    def eye(self) -> np.ndarray:
        """(3,) camera centre in world coordinates."""
        return -np.linalg.solve(self.R, self.E[:3, 3])

    @property
    def right(self) -> np.ndarray:
        """(3,) world direction of the image's +x axis."""
        return _unit(np.linalg.solve(self.R, [1.0, 0.0, 0.0]))

    @property
    def down(self) -> np.ndarray:
        """(3,) world direction of the image's +y axis."""
        return _unit(np.linalg.solve(self.R, [0.0, 1.0, 0.0]))

    @property
    def forward(self) -> np.ndarray:
        """(3,) world viewing direction: the sketch plane's normal."""
        return _unit(np.linalg.solve(self.R, [0.0, 0.0, 1.0]))

    # -- rays and projection -----------------------------------------------------------
    def rays(self, P) -> tuple[np.ndarray, np.ndarray]:
        """World rays through screen points.

        Parameters
        ----------
        P : (k, 2) float array
            Screen points in pixels.

        Returns
        -------
        O : (k, 3) float array
            Ray origins (the camera centre).
        D : (k, 3) float array
            Unit ray directions in world coordinates.
        """
        P = np.asarray(P, dtype=np.float64).reshape(-1, 2)
        h = np.column_stack([P, np.ones(len(P))])
        dc = np.linalg.solve(self.K, h.T).T          # camera-space directions, z = 1
        dw = np.linalg.solve(self.R, dc.T).T
        dw /= np.linalg.norm(dw, axis=1, keepdims=True)
        O = np.broadcast_to(self.eye, dw.shape).copy()
        return O, dw

    def project(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Project world points to the screen.

        Parameters
        ----------
        X : (n, 3) float array

        Returns
        -------
        P : (n, 2) float array
            Screen points in pixels.
        z : (n,) float array
            Depth along the viewing direction (camera z).
        """
        X = np.asarray(X, dtype=np.float64).reshape(-1, 3)
        Xc = X @ self.R.T + self.E[:3, 3]
        z = Xc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uvw = Xc @ self.K.T
            P = uvw[:, :2] / uvw[:, 2:3]
        return P, z

    def on_plane(self, P, plane_point) -> np.ndarray:
        """Screen points mapped onto the plane through ``plane_point`` parallel to the image.

        Parameters
        ----------
        P : (k, 2) float array
            Screen points in pixels.
        plane_point : (3,) float array
            A world point of the sketch plane.

        Returns
        -------
        C : (k, 3) float array
            World points where the rays through ``P`` meet the sketch plane.
        """
        O, D = self.rays(P)
        n = self.forward
        depth = float(np.dot(np.asarray(plane_point, float) - O[0], n))
        t = depth / (D @ n)
        return O + D * t[:, None]

    # -- constructors ------------------------------------------------------------------
    @classmethod
    def look_at(cls, width, height, eye, target, up, fov_y) -> "Camera":
        """Camera from the look-at form: ``eye``, ``target``, ``up`` (world) and ``fov_y``
        (vertical field of view, degrees)."""
        eye = np.asarray(eye, dtype=np.float64)
        target = np.asarray(target, dtype=np.float64)
        up = np.asarray(up, dtype=np.float64)
        for name, a in (("eye", eye), ("target", target), ("up", up)):
            if a.shape != (3,) or not np.all(np.isfinite(a)):
                raise CameraError(f"camera {name} must be 3 finite numbers")
        fov_y = float(fov_y)
        if not np.isfinite(fov_y) or not 0.0 < fov_y < 180.0:
            raise CameraError(f"camera fov_y must be in (0, 180) degrees, got {fov_y}")
        f = target - eye
        if np.linalg.norm(f) == 0:
            raise CameraError("camera eye and target coincide; move the eye away from the target")
        z = _unit(f)
        x = np.cross(z, up)
        if np.linalg.norm(x) < 1e-12:
            raise CameraError("camera up is parallel to the viewing direction; give another up")
        x = _unit(x)
        y = np.cross(z, x)
        R = np.stack([x, y, z])
        E = np.eye(4)
        E[:3, :3] = R
        E[:3, 3] = -R @ eye
        fy = 0.5 * float(height) / np.tan(np.radians(fov_y) / 2.0)
        K = np.array([[fy, 0.0, width / 2.0], [0.0, fy, height / 2.0], [0.0, 0.0, 1.0]])
        return cls(int(width), int(height), K, E)

    def to_dict(self) -> dict:
        """The pinhole form of the stroke-session ``camera`` key."""
        return {"width": self.width, "height": self.height,
                "intrinsic": self.K.tolist(), "extrinsic": self.E.tolist()}


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def framing_camera(V, width=800, height=600, direction=(0.0, 0.0, 1.0), up=(0.0, 1.0, 0.0),
                   fov_y=40.0, margin=1.15) -> Camera:
    """A look-at camera that frames the points ``V`` (n, 3), looking along ``-direction``."""
    V = np.asarray(V, dtype=np.float64)
    lo, hi = V.min(axis=0), V.max(axis=0)
    c = 0.5 * (lo + hi)
    r = 0.5 * np.linalg.norm(hi - lo)
    d = _unit(direction)
    half = np.radians(fov_y) / 2.0
    half = min(half, np.arctan(np.tan(half) * width / height))
    dist = margin * r / np.sin(half)
    return Camera.look_at(width, height, c + d * dist, c, up, fov_y)


#: Open3D (like OpenCV's calibration files) puts the centre of pixel (0, 0) at (0, 0);
#: sketchdeform puts that pixel's top-left corner there (mouse-event coordinates), so its
#: principal point is Open3D's plus half a pixel. Converted here, at the boundary, only.
OPEN3D_PIXEL_OFFSET = 0.5


def to_open3d(camera: Camera) -> tuple:
    """(width, height, fx, fy, cx, cy, extrinsic) in Open3D's convention."""
    K = camera.K
    return (camera.width, camera.height, float(K[0, 0]), float(K[1, 1]),
            float(K[0, 2]) - OPEN3D_PIXEL_OFFSET, float(K[1, 2]) - OPEN3D_PIXEL_OFFSET,
            camera.E.copy())


def from_open3d(width, height, intrinsic_matrix, extrinsic) -> Camera:
    """The camera an Open3D ``PinholeCameraParameters`` describes (``intrinsic_matrix`` 3x3
    in Open3D's pixel-centre convention, ``extrinsic`` 4x4 world-to-camera)."""
    K = np.array(intrinsic_matrix, dtype=np.float64).reshape(3, 3)
    K[0, 2] += OPEN3D_PIXEL_OFFSET
    K[1, 2] += OPEN3D_PIXEL_OFFSET
    return Camera(int(width), int(height), K, np.asarray(extrinsic, dtype=np.float64))


#: Open3D's legacy visualizer keeps its field of view in [5, 90] degrees; below 5 it projects
#: orthographically, which no pinhole camera describes.
OPEN3D_FOV_RANGE = (5.0, 90.0)


def from_open3d_view(width, height, front, lookat, up, zoom, field_of_view, bbox_min,
                     bbox_max) -> Camera:
    """The camera an Open3D view (the JSON the legacy Visualizer copies with Ctrl+C: one
    entry of a ``ViewTrajectory``) shows in a ``width`` x ``height`` window.

    Open3D's ``ViewControl`` places the eye at ``lookat + front * d`` with
    ``d = zoom * max_extent / tan(field_of_view / 2)``, ``max_extent`` the largest side of the
    geometry's bounding box, and renders with a look-at (``up`` orthogonalised) and a vertical
    ``field_of_view`` in degrees, the principal point at the image centre.
    """
    front, lookat, up = (np.asarray(a, dtype=np.float64) for a in (front, lookat, up))
    lo, hi = np.asarray(bbox_min, dtype=np.float64), np.asarray(bbox_max, dtype=np.float64)
    for name, a in (("front", front), ("lookat", lookat), ("up", up),
                    ("boundingbox_min", lo), ("boundingbox_max", hi)):
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise CameraError(f"{name} must be 3 finite numbers")
    fov, zoom = float(field_of_view), float(zoom)
    a, b = OPEN3D_FOV_RANGE
    if not a <= fov <= b:
        raise CameraError(f"field_of_view must be from {a:g} to {b:g} degrees (Open3D's "
                          f"perspective range; below {a:g} it is orthographic), got {fov:g}")
    extent = float((hi - lo).max())
    if not (np.isfinite(zoom) and zoom > 0):
        raise CameraError(f"zoom must be a positive number, got {zoom:g}")
    if not (np.isfinite(extent) and extent > 0):
        raise CameraError("boundingbox_max must exceed boundingbox_min (the view's geometry)")
    if np.linalg.norm(front) == 0:
        raise CameraError("front must not be zero")
    distance = zoom * extent / np.tan(np.radians(fov) / 2.0)
    return Camera.look_at(width, height, lookat + _unit(front) * distance, lookat, up, fov)


def from_open3d_parameters(p) -> Camera:
    """A :class:`Camera` from an ``open3d.camera.PinholeCameraParameters`` object (its
    intrinsic's size and matrix, its extrinsic)."""
    return from_open3d(p.intrinsic.width, p.intrinsic.height,
                       np.asarray(p.intrinsic.intrinsic_matrix), np.asarray(p.extrinsic))


def is_open3d_parameters(p) -> bool:
    """Whether ``p`` looks like ``open3d.camera.PinholeCameraParameters``."""
    return hasattr(p, "intrinsic") and hasattr(p, "extrinsic") and hasattr(
        p.intrinsic, "intrinsic_matrix")
