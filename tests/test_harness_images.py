"""Every recorded session, replayed headlessly and compared with reference_images/.

Geometry first (a fingerprint per frame), then pixels. ``--update-references`` (or
SKETCHDEFORM_UPDATE_REFERENCES=1) rewrites the references of this backend.
"""
import json
import os

import numpy as np
import pytest

from conftest import STROKES
from harness.compare import (UPDATE_COMMAND, compare_frame, failing_pixels, geometry_path,
                             out_dir, reference_path, save_png, write_artifacts, write_report)
from harness.replay import case_images
from sketchdeform.render import backend_name, renderer_name

SESSIONS = sorted(STROKES.glob("*.strokes.json"))
RESULTS = {}


def updating(config):
    return config.getoption("--update-references") or \
        os.environ.get("SKETCHDEFORM_UPDATE_REFERENCES") == "1"


@pytest.fixture(scope="module", autouse=True)
def report():
    yield
    if RESULTS:
        p = write_report(RESULTS, out_dir(), renderer_name())
        print(f"\nimage report: {p}  (rendered by {renderer_name()})")


def check_case(path, config, perturb=None, record=True):
    case = path.name.split(".")[0]
    images, geometry = case_images(path, perturb)
    backend = backend_name()
    gpath = geometry_path(case)
    if updating(config) and perturb is None:
        # Rewrite only what changed, so a reference moves only when the result does.
        old = json.loads(gpath.read_text()) if gpath.is_file() else {}
        keep = {k: old[k] for k, g in geometry.items()
                if k in old and old[k]["hash"] == g["hash"] and old[k]["vertices"] == g["vertices"]}
        geometry = {**geometry, **keep}
        if geometry != old:
            gpath.parent.mkdir(parents=True, exist_ok=True)
            gpath.write_text(json.dumps(geometry, indent=1, sort_keys=True) + "\n")
        for name, img in images.items():
            if compare_frame(img, backend, case, name)["status"] != "pass" or \
                    not reference_path(backend, case, name).is_file():
                save_png(img, reference_path(backend, case, name), optimize=True)
        return []
    problems = []
    if not gpath.is_file():
        problems.append(f"{case}: no geometry reference {gpath.name}")
    else:
        want = json.loads(gpath.read_text())
        for name, g in geometry.items():
            w = want.get(name)
            if w is None:
                problems.append(f"{case}/{name}: no geometry reference")
            elif w["hash"] != g["hash"] or w["vertices"] != g["vertices"]:
                problems.append(f"{case}/{name}: geometry changed (centroid {w['centroid']} -> "
                                f"{g['centroid']}, volume {w['volume']:.6g} -> {g['volume']:.6g})")
    results = []
    for name, img in images.items():
        r = compare_frame(img, backend, case, name)
        results.append(r)
        if r["status"] in ("fail", "missing"):
            d = write_artifacts(r, out_dir(), case, backend, renderer_name())
            what = "no reference" if r["status"] == "missing" else \
                f"{100 * r['fraction']:.4f} % of pixels differ ({r['how']} comparison)"
            problems.append(f"{case}/{name}: {what}; see {d}")
        elif r["status"] == "warn":
            import warnings
            warnings.warn(f"{case}/{name}: {100 * r['fraction']:.4f} % of pixels differ")
    if record:
        RESULTS[case] = results
    missing_only = all("no reference" in p or "no geometry reference" in p for p in problems)
    if problems and missing_only and os.environ.get("CI") != "true":
        pytest.skip(f"{case}: references missing; make them with: {UPDATE_COMMAND}")
    return problems


@pytest.mark.parametrize("path", SESSIONS, ids=lambda p: p.name.split(".")[0])
def test_session_images(path, request):
    problems = check_case(path, request.config)
    assert not problems, ("\n".join(problems) + f"\nrendered by {renderer_name()}; if the change "
                          f"is intended, look at the images, then run: {UPDATE_COMMAND}")


def test_the_harness_catches_a_small_real_bug(request):
    """Move half of the region by 1 % of the diagonal in every bent frame: it must fail."""
    if updating(request.config):
        pytest.skip("updating references")
    path = STROKES / "cow_leg.strokes.json"

    def perturb(fr):
        U = fr.U.copy()
        if fr.pre is not None:
            idx = fr.pre.region.region
            idx = idx[: len(idx) // 2]
            diag = np.linalg.norm(U.max(axis=0) - U.min(axis=0))
            U[idx] += 0.01 * diag * fr.camera.right
        return U
    problems = check_case(path, request.config, perturb, record=False)
    assert any("geometry changed" in p for p in problems)
    assert any("pixels differ" in p for p in problems)


def test_tolerant_metric():
    rng = np.random.default_rng(0)
    A = rng.integers(0, 255, size=(40, 50, 4), dtype=np.uint8)
    assert not failing_pixels(A, A).any()
    B = A.copy()
    B[..., :3] = np.clip(B[..., :3].astype(int) + 2, 0, 255)     # within 2 levels
    assert not failing_pixels(A, B).any()
    D = A.copy()
    D[10:14, 10:14, :3] = 255 - D[10:14, 10:14, :3]
    m = failing_pixels(A, D)
    assert m[10:14, 10:14].sum() >= 8 and m.sum() <= 16
