"""One recorded session checked against its references: geometry first (a fingerprint per
frame), then pixels; or, when updating, the references rewritten where the result changed.
The image tests and any other caller share this."""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from harness.compare import (
    compare_frame,
    geometry_path,
    out_dir,
    reference_path,
    save_png,
    write_artifacts,
)
from harness.replay import case_images
from sketchdeform.render import backend_name, renderer_name


@dataclass
class CaseCheck:
    """What checking one session found.

    Attributes
    ----------
    case : str
        The session's name.
    problems : list of str
        One line per frame that differs (empty: the case passes).
    results : list of dict
        ``compare_frame`` per image (for the report).
    warnings : list of str
        Frames that differ a little (within the warn threshold).
    """

    case: str
    problems: list = field(default_factory=list)
    results: list = field(default_factory=list)
    warnings: list = field(default_factory=list)

    @property
    def only_missing(self) -> bool:
        """True when every problem is a missing reference."""
        return bool(self.problems) and all("no reference" in p or "no geometry reference" in p
                                           for p in self.problems)


def update_case(path: Path, perturb=None) -> CaseCheck:
    """Rewrite the references of ``path``'s frames on this backend, only where the result
    changed (so a reference moves only when the result does)."""
    case = Path(path).name.split(".")[0]
    images, geometry = case_images(path, perturb)
    backend = backend_name()
    gpath = geometry_path(case)
    old = json.loads(gpath.read_text()) if gpath.is_file() else {}
    keep = {k: old[k] for k, g in geometry.items()
            if k in old and old[k]["hash"] == g["hash"] and old[k]["vertices"] == g["vertices"]}
    geometry = {**geometry, **keep}
    if geometry != old:
        gpath.parent.mkdir(parents=True, exist_ok=True)
        tmp = gpath.with_name(f".{gpath.name}.tmp")
        tmp.write_text(json.dumps(geometry, indent=1, sort_keys=True) + "\n")
        tmp.replace(gpath)
    for name, img in images.items():
        if compare_frame(img, backend, case, name)["status"] != "pass" or \
                not reference_path(backend, case, name).is_file():
            save_png(img, reference_path(backend, case, name), optimize=True)
    return CaseCheck(case)


def check_case(path: Path, perturb=None, artifacts=None) -> CaseCheck:
    """Compare ``path``'s frames with the references: every geometry fingerprint exactly,
    then every image (exact on the backend that made the references, tolerant elsewhere).
    Failing frames get their artefacts (expected, actual, diff) under ``artifacts``
    (default ``harness_out/``)."""
    case = Path(path).name.split(".")[0]
    images, geometry = case_images(path, perturb)
    backend = backend_name()
    out = CaseCheck(case)
    gpath = geometry_path(case)
    if not gpath.is_file():
        out.problems.append(f"{case}: no geometry reference {gpath.name}")
    else:
        want = json.loads(gpath.read_text())
        for name, g in geometry.items():
            w = want.get(name)
            if w is None:
                out.problems.append(f"{case}/{name}: no geometry reference")
            elif w["hash"] != g["hash"] or w["vertices"] != g["vertices"]:
                out.problems.append(
                    f"{case}/{name}: geometry changed (centroid {w['centroid']} -> "
                    f"{g['centroid']}, volume {w['volume']:.6g} -> {g['volume']:.6g})")
    for name, img in images.items():
        r = compare_frame(img, backend, case, name)
        out.results.append(r)
        if r["status"] in ("fail", "missing"):
            d = write_artifacts(r, artifacts or out_dir(), case, backend, renderer_name())
            what = "no reference" if r["status"] == "missing" else \
                f"{100 * r['fraction']:.4f} % of pixels differ ({r['how']} comparison)"
            out.problems.append(f"{case}/{name}: {what}; see {d}")
        elif r["status"] == "warn":
            out.warnings.append(f"{case}/{name}: {100 * r['fraction']:.4f} % of pixels differ")
    return out
