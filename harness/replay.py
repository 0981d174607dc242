"""Replay a stroke session into images and geometry fingerprints."""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from sketchdeform.frames import iter_frames
from sketchdeform.meshio import load_session
from sketchdeform.topology import bbox_diagonal
from sketchdeform.views import frame_views


def fingerprint(U, F, diag) -> dict:
    """Small geometry summary of a frame: counts, bounding box, centroid, volume, and a hash of
    the positions rounded at 1e-6 of the input's diagonal."""
    U = np.asarray(U, dtype=np.float64)
    a, b, c = U[F[:, 0]], U[F[:, 1]], U[F[:, 2]]
    vol = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
    q = np.round(U / (1e-6 * diag)).astype(np.int64)
    return {"vertices": int(len(U)), "faces": int(len(F)),
            "bbox_min": U.min(axis=0).tolist(), "bbox_max": U.max(axis=0).tolist(),
            "centroid": U.mean(axis=0).tolist(), "volume": vol,
            "hash": hashlib.sha256(q.tobytes()).hexdigest()[:16]}


def case_images(path, perturb=None):
    """Images and fingerprints of every frame of the session at ``path``.

    Parameters
    ----------
    perturb : callable, optional
        ``perturb(frame) -> U``: a deliberate change (for the harness's own self-test).

    Returns
    -------
    images : dict name -> (h, w, 4) uint8
    geometry : dict name -> fingerprint
    """
    session, V, F = load_session(path)
    diag = bbox_diagonal(V)
    images, geometry, cache = {}, {}, {}
    for fr in iter_frames(session, V, F):
        if perturb is not None:
            fr.U = perturb(fr)
        geometry[fr.name] = fingerprint(fr.U, fr.F, diag)
        images.update(frame_views(fr, cache))
    for name, img in images.items():
        if not np.any(img[..., :3] != img[0, 0, :3]):
            raise AssertionError(f"{Path(path).name}: frame {name} rendered blank")
    return images, geometry
