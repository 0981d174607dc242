"""One case (a recorded session, or any mesh and camera) checked against its references:
geometry first (a fingerprint per frame, and which vertices moved), then pixels; or, when
updating, the references rewritten where the result changed. The image tests, the pytest
plugin and any other caller share this."""
from __future__ import annotations

import dataclasses
import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .compare import (
    DEFAULT_TOLERANCE,
    REPO_REFERENCES,
    UPDATE_COMMAND,
    References,
    Tolerance,
    compare_frame,
    describe,
    out_dir,
    save_png,
    write_artifacts,
    write_atomic,
)
from .replay import CaseFrames, session_frames

if TYPE_CHECKING:
    from sketchdeform.quality import Quality


@dataclass
class CaseCheck:
    """What checking one case found.

    Attributes
    ----------
    case : str
        The case's name.
    problems : list of str
        One line per frame that differs (empty: the case passes).
    results : list of dict
        ``compare_frame`` per image (for the report).
    warnings : list of str
        Frames that differ a little (within the warn threshold).
    geometry : list of str
        The geometry problems among ``problems``.
    quality : sketchdeform.quality.Quality or None
        The frames' quality numbers (reported, not compared).
    numbers : dict
        The last bend's tip and ARAP's numbers (``CaseFrames.numbers``; reported only).
    """

    case: str
    problems: list = field(default_factory=list)
    results: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    geometry: list = field(default_factory=list)
    quality: Quality | None = None
    numbers: dict = field(default_factory=dict)

    def report(self) -> dict | None:
        """The report's numbers: quality's, then :attr:`numbers` (None with neither)."""
        if self.quality is None and not self.numbers:
            return None
        return {**({} if self.quality is None else self.quality.to_dict()), **self.numbers}

    @property
    def only_missing(self) -> bool:
        """True when every problem is a missing reference."""
        return bool(self.problems) and all("no reference" in p or "no geometry reference" in p
                                           for p in self.problems)


def case_name(path) -> str:
    return Path(path).name.split(".")[0]


def _read_positions(path: Path) -> dict:
    """The stored positions per frame; none where the file is missing or damaged (the
    geometry check still runs, and an update rewrites it)."""
    if not path.is_file():
        return {}
    try:
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        return {}


def _read_geometry(path: Path) -> dict | None:
    """The geometry fingerprints per frame: {} where there is no file, None where it is
    damaged (not a JSON object)."""
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _write_positions(path: Path, positions: dict):
    buf = io.BytesIO()
    arrays: dict = {k: np.asarray(v, np.float32) for k, v in positions.items()}
    np.savez_compressed(buf, **arrays)
    write_atomic(path, buf.getvalue())


def moved_vertices(want, got, diag, tol=1e-6) -> str:
    """Which vertices moved (by more than ``tol`` of the diagonal) between a reference frame's
    positions and this run's, and by how much (in units and in % of the input's diagonal)."""
    if want is None:
        return "no reference positions to say which vertices moved"
    if len(want) != len(got):
        return f"vertex count {len(want)} -> {len(got)}"
    d = np.linalg.norm(np.asarray(got, np.float64) - np.asarray(want, np.float64), axis=1)
    moved = np.flatnonzero(d > tol * diag)
    if not len(moved):
        return f"no vertex moved by more than {tol:g} of the diagonal (faces changed)"
    k = int(moved[np.argmax(d[moved])])
    return (f"{len(moved)} of {len(d)} vertices moved, by up to {d[k]:.3g} "
            f"({100 * d[k] / diag:.3g} % of the diagonal; mean {d[moved].mean():.3g}), the "
            f"most vertex {k}")


def same_geometry(want: dict, got: dict, diag: float, tol: float = 1e-6, want_pos=None,
                  got_pos=None) -> bool:
    """Whether two fingerprints describe the same frame: the counts equal, and either the
    rounded positions' hash equal with the bounding boxes within 1e-6 of the diagonal (the
    hash rounds relative to the diagonal, so it alone misses a uniform scale), or, given the
    positions, every vertex within ``tol`` of the diagonal of its reference (the geometry
    tolerance; a hash also differs where a coordinate rounds the other way)."""
    if want["vertices"] != got["vertices"] or want.get("faces", got["faces"]) != got["faces"]:
        return False
    if want["hash"] != got["hash"]:
        if want_pos is None or got_pos is None or len(want_pos) != len(got_pos):
            return False
        d = np.abs(np.asarray(got_pos, np.float64) - np.asarray(want_pos, np.float64))
        return bool(d.max(initial=0.0) <= tol * diag)
    box = np.abs(np.subtract(want["bbox_min"] + want["bbox_max"],
                             got["bbox_min"] + got["bbox_max"]))
    return bool(box.max() <= 1e-6 * diag)


def update_frames(case, frames: CaseFrames, refs: References = REPO_REFERENCES) -> CaseCheck:
    """Rewrite ``case``'s references on this backend, only where the result changed (so a
    reference moves only when the result does)."""
    from sketchdeform.render import backend_name
    backend = backend_name()
    gpath = refs.geometry(case)
    old = _read_geometry(gpath) or {}                # a damaged one is rewritten
    keep = {k: old[k] for k, g in frames.geometry.items()
            if k in old and same_geometry(old[k], g, frames.diag)}
    geometry = {**frames.geometry, **keep}
    if geometry != old:
        write_atomic(gpath, (json.dumps(geometry, indent=1, sort_keys=True) + "\n").encode())
    vpath = refs.vertices(case)
    oldpos = _read_positions(vpath)
    if set(oldpos) != set(frames.positions) or any(k not in keep for k in frames.positions):
        _write_positions(vpath, {k: oldpos[k] if k in keep and k in oldpos else v
                                 for k, v in frames.positions.items()})
    for name, img in frames.images.items():
        if compare_frame(img, backend, case, name, refs)["status"] != "pass" or \
                not refs.image(backend, case, name).is_file():
            save_png(img, refs.image(backend, case, name), optimize=True)
    return CaseCheck(case)


def check_frames(case, frames: CaseFrames, refs: References = REPO_REFERENCES,
                 tol: Tolerance = DEFAULT_TOLERANCE, artifacts=None,
                 update=UPDATE_COMMAND) -> CaseCheck:
    """Compare ``frames`` with ``case``'s references: every frame's geometry (within
    ``tol.geometry``; a changed one says which vertices moved), then every image (exact on
    the backend that made the references unless ``tol.exact`` is off, tolerant elsewhere;
    tolerant too where a frame's geometry is within ``tol.geometry`` of its reference but not
    the same to the fingerprint's rounding: another numpy or scipy on the same renderer moves
    a vertex by a few ulps, and an edge pixel with it).
    Failing frames get their artefacts (expected, actual, diff) under ``artifacts`` (default
    ``harness_out/``)."""
    from sketchdeform.render import backend_name, renderer_name
    backend = backend_name()
    out = CaseCheck(case, quality=frames.quality, numbers=frames.numbers)
    gpath = refs.geometry(case)
    want = _read_geometry(gpath)
    if not gpath.is_file():
        out.geometry.append(f"{case}: no geometry reference {gpath.name}")
    elif want is None:
        out.geometry.append(f"{case}: the geometry reference {gpath.name} is damaged (not a "
                            f"JSON object); rewrite it with --update-references")
    else:
        pos = _read_positions(refs.vertices(case))
        for name, g in frames.geometry.items():
            w = want.get(name)
            if w is None:
                out.geometry.append(f"{case}/{name}: no geometry reference")
            elif not same_geometry(w, g, frames.diag, tol.geometry, pos.get(name),
                                   frames.positions.get(name)):
                moved = moved_vertices(pos.get(name), frames.positions[name], frames.diag,
                                       tol.geometry)
                out.geometry.append(f"{case}/{name}: geometry changed: {moved}; "
                                    f"volume {w['volume']:.6g} -> {g['volume']:.6g}")
    out.problems += out.geometry
    if tol.exact and want is not None and any(
            name in want and want[name]["hash"] != g["hash"]
            for name, g in frames.geometry.items()):
        tol = dataclasses.replace(tol, exact=False)
    for name, img in frames.images.items():
        r = compare_frame(img, backend, case, name, refs, tol)
        out.results.append(r)
        if r["status"] in ("fail", "missing"):
            d = write_artifacts(r, artifacts or out_dir(), case, backend, renderer_name(),
                                update)
            what = "no reference" if r["status"] == "missing" else \
                f"the reference {r['reference']} is damaged (not a PNG); rewrite it with " \
                f"--update-references" if r.get("damaged") else describe(r)
            out.problems.append(f"{case}/{name}: {what}; see {d}")
        elif r["status"] == "warn":
            out.warnings.append(f"{case}/{name}: {describe(r)}")
    return out


def update_case(path, refs: References = REPO_REFERENCES) -> CaseCheck:
    """:func:`update_frames` of a recorded session."""
    return update_frames(case_name(path), session_frames(path), refs)


def check_case(path, perturb=None, artifacts=None, refs: References = REPO_REFERENCES,
               tol: Tolerance = DEFAULT_TOLERANCE) -> CaseCheck:
    """:func:`check_frames` of a recorded session."""
    return check_frames(case_name(path), session_frames(path, perturb), refs, tol, artifacts)
