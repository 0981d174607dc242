"""Every recorded session, replayed headlessly and compared with reference_images/.

Geometry first (a fingerprint per frame), then pixels. ``--update-references`` (or
SKETCHDEFORM_UPDATE_REFERENCES=1) rewrites the references of this backend.
"""
import os
import warnings

import numpy as np
import pytest

from harness.cases import check_case as harness_check_case
from harness.cases import update_case
from harness.compare import UPDATE_COMMAND, failing_pixels, out_dir, write_report
from helpers import STROKES
from sketchdeform.render import renderer_name
from sketchdeform.topology import bbox_diagonal

SESSIONS = sorted(STROKES.glob("*.strokes.json"))
RESULTS = {}
GEOMETRY = {}


def updating(config):
    return config.getoption("--update-references") or \
        os.environ.get("SKETCHDEFORM_UPDATE_REFERENCES") == "1"


@pytest.fixture(scope="module", autouse=True)
def report():
    yield
    if RESULTS:
        p = write_report(RESULTS, out_dir(), renderer_name(), GEOMETRY)
        print(f"\nimage report: {p}  (rendered by {renderer_name()})")


def check_case(path, config, perturb=None, record=True, artifacts=None):
    if updating(config) and perturb is None:
        update_case(path)
        return []
    c = harness_check_case(path, perturb, artifacts)
    for w in c.warnings:
        warnings.warn(w, stacklevel=2)
    if record:
        RESULTS[c.case] = c.results
        GEOMETRY[c.case] = [p for p in c.problems if "geometry" in p]
    return c.problems                   # a missing reference fails too, locally as in CI


@pytest.mark.parametrize("path", SESSIONS, ids=lambda p: p.name.split(".")[0])
def test_session_images(path, request):
    problems = check_case(path, request.config)
    assert not problems, ("\n".join(problems) + f"\nrendered by {renderer_name()}; if the change "
                          f"is intended, look at the images, then run: {UPDATE_COMMAND}")


def test_the_harness_catches_a_small_real_bug(request, tmp_path):
    """Move half of the region by 1 % of the diagonal in every bent frame: it must fail."""
    if updating(request.config):
        pytest.skip("updating references")
    path = STROKES / "cow_leg.strokes.json"

    def perturb(fr):
        U = fr.U.copy()
        if fr.pre is not None:
            idx = fr.pre.region.region
            idx = idx[: len(idx) // 2]
            diag = bbox_diagonal(U)
            U[idx] += 0.01 * diag * fr.camera.right
        return U
    problems = check_case(path, request.config, perturb, record=False, artifacts=tmp_path)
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


def test_no_reference_without_a_session(request):
    """References whose session is gone are reported (and removed by the update)."""
    import shutil

    from harness.compare import REFERENCES
    cases = {p.name.split(".")[0] for p in SESSIONS}
    orphans = [p for p in REFERENCES.glob("*.geometry.json") if p.name.split(".")[0] not in cases]
    orphans += [d for d in REFERENCES.glob("*/*") if d.is_dir() and d.name not in cases]
    if updating(request.config):
        for p in orphans:
            shutil.rmtree(p) if p.is_dir() else p.unlink()
        return
    assert not orphans, f"references without a session: {orphans}; remove them with: " \
                        f"{UPDATE_COMMAND}"


def test_the_report_shows_failures_first_with_diffs(tmp_path):
    """A geometry-only failure shows as a failing case; counts, labels, diff and JSON."""
    import json
    rng = np.random.default_rng(1)
    A = rng.integers(0, 255, size=(30, 40, 4), dtype=np.uint8)
    B = A.copy()
    B[5:9, 5:9, :3] = 255 - B[5:9, 5:9, :3]
    mask = failing_pixels(B, A)
    results = {"good": [{"frame": "input", "status": "pass", "how": "exact", "fraction": 0.0,
                         "actual": A, "expected": A}],
               "bad": [{"frame": "op0_bend", "status": "fail", "how": "exact",
                        "fraction": float(mask.mean()), "actual": B, "expected": A,
                        "mask": mask}],
               "geo": [{"frame": "input", "status": "pass", "how": "exact", "fraction": 0.0,
                        "actual": A, "expected": A}]}
    page = write_report(results, tmp_path, "test", {"geo": ["geo/input: geometry changed"]})
    text = page.read_text()
    assert "2 fail, 0 warn, 1 pass" in text
    assert text.index("bad: fail") < text.index("good: pass")
    assert text.index("geo: fail") < text.index("good: pass")
    assert "<th>expected</th><th>actual</th><th>diff</th>" in text
    assert (tmp_path / "images" / "bad" / "op0_bend.diff.png").is_file()
    summary = json.loads((tmp_path / "report.json").read_text())
    assert summary["counts"] == {"pass": 1, "warn": 0, "fail": 2}
    assert summary["cases"]["geo"]["geometry"] == ["geo/input: geometry changed"]
