"""Replay a stroke session (or take any mesh and camera) into images and geometry
fingerprints."""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sketchdeform.frames import iter_frames
from sketchdeform.meshio import load_session
from sketchdeform.topology import bbox_diagonal
from sketchdeform.views import frame_views

if TYPE_CHECKING:
    from sketchdeform.quality import Quality


@dataclass
class CaseFrames:
    """What a case rendered.

    Attributes
    ----------
    images : dict name -> (h, w, 4) uint8
        Every picture of every frame (results, strokes, before | after, regions).
    geometry : dict name -> dict
        A :func:`fingerprint` per frame.
    positions : dict name -> (n, 3) float64
        Each frame's vertex positions (kept as references, to say which vertices moved).
    diag : float
        The input's bounding-box diagonal (the scale of the tolerances).
    quality : sketchdeform.quality.Quality or None
        Intersecting and folded faces and the volume change, input against the last
        operation's result (for the report).
    numbers : dict
        Where the last operation is a bend: how far its tip lands from where the target puts
        it, and Open3D's ARAP's numbers on the same problem (``corpus.report_entries``; for
        the report, not compared).
    """

    images: dict = field(default_factory=dict)
    geometry: dict = field(default_factory=dict)
    positions: dict = field(default_factory=dict)
    diag: float = 1.0
    quality: Quality | None = None
    numbers: dict = field(default_factory=dict)


def fingerprint(U, F, diag) -> dict:
    """Small geometry summary of a frame: counts, bounding box, centroid, volume, and a hash of
    the positions rounded at 1e-6 of the input's diagonal."""
    U = np.asarray(U, dtype=np.float64)
    F = np.asarray(F)
    a, b, c = U[F[:, 0]], U[F[:, 1]], U[F[:, 2]]
    vol = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
    q = np.round(U / (1e-6 * diag)).astype(np.int64)
    return {"vertices": int(len(U)), "faces": int(len(F)),
            "bbox_min": U.min(axis=0).tolist(), "bbox_max": U.max(axis=0).tolist(),
            "centroid": U.mean(axis=0).tolist(), "volume": vol,
            "hash": hashlib.sha256(q.tobytes()).hexdigest()[:16]}


def _not_blank(name, images):
    for frame, img in images.items():
        if not np.any(img[..., :3] != img[0, 0, :3]):
            raise AssertionError(f"{name}: frame {frame} rendered blank")


def session_frames(path, perturb=None, peer=True) -> CaseFrames:
    """Images, fingerprints and positions of every frame of the session at ``path``.

    Parameters
    ----------
    perturb : callable, optional
        ``perturb(frame) -> U``: a deliberate change (for the harness's own self-test).
    peer : bool, optional
        Measure Open3D's ARAP on the last bend for the report (default True).
    """
    from sketchdeform.quality import quality

    from .corpus import frame_numbers, report_entries
    session, V, F = load_session(path)
    out = CaseFrames(diag=bbox_diagonal(V))
    cache: dict = {}
    last = None
    for fr in iter_frames(session, V, F):
        if perturb is not None:
            fr.U = perturb(fr)
        out.geometry[fr.name] = fingerprint(fr.U, fr.F, out.diag)
        out.positions[fr.name] = np.asarray(fr.U, dtype=np.float64)
        out.images.update(frame_views(fr, cache))
        if fr.name.startswith("op"):
            last = fr
    _not_blank(Path(path).name, out.images)
    if last is not None:
        out.quality = quality(V, F, last.U, last.F)
        out.numbers = report_entries(frame_numbers(last, peer))
    return out


def mesh_frames(V, F, camera, name="result") -> CaseFrames:
    """One frame: the mesh (V, F) seen through ``camera`` (a ``Camera`` or any session camera
    form), for meshes that no session made."""
    from sketchdeform.operations import parse_camera
    from sketchdeform.render import render
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    cam = parse_camera(camera, "camera")
    out = CaseFrames(diag=bbox_diagonal(V))
    out.geometry[name] = fingerprint(V, F, out.diag)
    out.positions[name] = V
    out.images[name] = render(V, F, cam)
    _not_blank(name, out.images)
    return out

