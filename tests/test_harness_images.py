"""Every recorded session, replayed headlessly and compared with reference_images/, through
the package's own pytest plugin (the ``sketch_images`` fixture, as a user's project would).

Geometry first (a fingerprint per frame, and which vertices moved), then pixels.
``--update-references`` (or SKETCHDEFORM_UPDATE_REFERENCES=1) rewrites the references of this
backend. Runs in parallel too (``-n auto``, pytest-xdist): the report joins the workers' cases.
"""
import json
import subprocess
import sys

import numpy as np
import pytest

from helpers import ROOT, STROKES
from sketchdeform.harness.cases import check_case, moved_vertices, same_geometry
from sketchdeform.harness.compare import (
    UPDATE_COMMAND,
    References,
    Tolerance,
    compare_frame,
    describe,
    failing_pixels,
    record_case,
    save_png,
    write_report,
)
from sketchdeform.harness.pytest_plugin import updating
from sketchdeform.topology import bbox_diagonal

#: This repository's references (the harness's own default is its checkout's folder, which an
#: installed package does not have).
REPO_REFERENCES = References(ROOT / "reference_images")

SESSIONS = sorted(STROKES.glob("*.strokes.json"))


@pytest.mark.parametrize("path", SESSIONS, ids=lambda p: p.name.split(".")[0])
def test_session_images(path, sketch_images):
    assert sketch_images.references.root == ROOT / "reference_images"      # the ini's folder
    sketch_images.session(path)


def region_moved(fraction, half=False):
    """A perturbation for ``check_case``: every bent frame's region (its first half, with
    ``half``) moved right by ``fraction`` of the diagonal."""
    def perturb(fr):
        U = fr.U.copy()
        if fr.pre is not None:
            idx = fr.pre.region.region
            idx = idx[: len(idx) // 2] if half else idx
            U[idx] += fraction * bbox_diagonal(U) * fr.camera.right
        return U
    return perturb


def test_the_harness_catches_a_small_real_bug(request, tmp_path):
    """Move half of the region by 1 % of the diagonal in every bent frame: it must fail, and
    say which vertices moved and by how much."""
    if updating(request.config):
        pytest.skip("updating references")
    path = STROKES / "cow_leg.strokes.json"
    c = check_case(path, region_moved(0.01, half=True), artifacts=tmp_path, refs=REPO_REFERENCES)
    geo = [p for p in c.problems if "geometry changed" in p]
    assert geo and any("pixels differ" in p for p in c.problems)
    assert any(" vertices moved, by up to " in p and "1 % of the diagonal" in p for p in geo), geo


def test_a_frame_within_the_geometry_tolerance_but_not_the_same_compares_tolerantly(request,
                                                                                  tmp_path):
    """Exact images where every frame's geometry is the reference's to the fingerprint's
    rounding; where one moved within the geometry tolerance (another numpy or scipy moves a
    vertex by ulps, and an edge pixel with it), the case's images are compared tolerantly:
    0.4e-6 of the diagonal passes, with every image compared the tolerant way."""
    if updating(request.config):
        pytest.skip("updating references")
    path = STROKES / "cow_leg.strokes.json"
    same = check_case(path, artifacts=tmp_path, refs=REPO_REFERENCES)
    assert not same.problems and {r["how"] for r in same.results} == {"exact"}
    near = check_case(path, region_moved(4e-7), artifacts=tmp_path, refs=REPO_REFERENCES)
    assert not near.problems, near.problems
    assert {r["how"] for r in near.results} == {"tolerant"}


def test_moved_vertices_says_how_many_and_how_far():
    A = np.zeros((10, 3))
    B = A.copy()
    B[3] = [0.0, 0.5, 0.0]
    B[7] = [0.1, 0.0, 0.0]
    assert moved_vertices(A, B, 10.0) == ("2 of 10 vertices moved, by up to 0.5 (5 % of the "
                                          "diagonal; mean 0.3), the most vertex 3")
    assert moved_vertices(A, B[:9], 10.0) == "vertex count 10 -> 9"


def test_tolerant_metric():
    rng = np.random.default_rng(0)
    A = rng.integers(0, 255, size=(40, 50, 4), dtype=np.uint8)
    assert not failing_pixels(A, A).any()
    B = A.copy()
    B[..., :3] = np.clip(B[..., :3].astype(int) + 2, 0, 255)     # within 2 levels
    assert not failing_pixels(A, B).any()
    assert failing_pixels(A, B, levels=1).any()
    D = A.copy()
    D[10:14, 10:14, :3] = 255 - D[10:14, 10:14, :3]
    m = failing_pixels(A, D)
    assert m[10:14, 10:14].sum() >= 8 and m.sum() <= 16
    S = np.roll(A, 2, axis=1)                                     # a 2 px shift
    assert failing_pixels(A, S, shift=1).mean() > 0.5 and not failing_pixels(A, S, shift=2)[
        :, 2:-2].any()
    with pytest.raises(ValueError, match="warn, fail"):
        Tolerance(warn=0.1, fail=0.01)
    assert Tolerance(geometry=0).geometry == 0.0 and isinstance(Tolerance(geometry=0).geometry,
                                                                  float)
    for bad in (True, "1e-6", -1e-6, 0.5):
        with pytest.raises(ValueError, match="geometry"):
            Tolerance(geometry=bad)


def test_tolerances_mean_what_they_say_on_the_backend_that_made_the_references(tmp_path):
    """Against a reference of the same backend the comparison is exact by default, and says
    truthfully how many pixels differ; a tolerance given (exact off) applies there too."""
    rng = np.random.default_rng(2)
    A = rng.integers(0, 255, size=(240, 320, 4), dtype=np.uint8)
    refs = References(tmp_path)
    save_png(A, refs.image("llvmpipe-mesa-22.3.6", "case", "input"))
    B = A.copy()
    B[:127, :4, 0] = np.clip(B[:127, :4, 0].astype(int) + 1, 0, 255)     # 508 pixels, 1 level
    r = compare_frame(B, "llvmpipe-mesa-22.3.6", "case", "input", refs, Tolerance())
    changed = int((B != A).any(axis=-1).sum())
    assert r["status"] == "fail" and r["how"] == "exact" and r["differ"] == changed > 400
    assert r["fraction"] == changed / 76800
    assert describe(r) == (f"{changed} of 76800 pixels differ ({100 * changed / 76800:.4f} %), "
                           "0 beyond the tolerance (exact comparison)")
    loose = compare_frame(B, "llvmpipe-mesa-22.3.6", "case", "input", refs,
                          Tolerance(levels=4, exact=False))
    assert loose["status"] == "pass" and loose["how"] == "tolerant"
    assert loose["differ"] == changed and loose["fraction"] == 0.0
    strict = compare_frame(B, "llvmpipe-mesa-22.3.6", "case", "input", refs,
                           Tolerance(levels=0, shift=0, warn=0.0, fail=0.001, exact=False))
    assert strict["status"] == "fail" and strict["fraction"] == changed / 76800
    # another Mesa version of llvmpipe: the tolerances, against the same renderer first
    save_png(A, refs.image("nvidia-535.54.03", "case", "input"))
    other = compare_frame(B, "llvmpipe-mesa-23.1.0", "case", "input", refs, Tolerance())
    assert other["how"] == "tolerant" and other["status"] == "pass"
    assert other["reference"].endswith("llvmpipe-mesa-22.3.6/case/input.png")


def test_the_backend_is_the_renderer_and_its_version():
    from sketchdeform.render import backend_key
    assert backend_key("llvmpipe", "4.5 (Core Profile) Mesa 22.3.6") == "llvmpipe-mesa-22.3.6"
    assert backend_key("nvidia", "4.6.0 NVIDIA 535.54.03") == "nvidia-535.54.03"


def test_the_geometry_tolerance():
    V = np.random.default_rng(3).random((50, 3))
    fp = {"vertices": 50, "faces": 10, "hash": "a", "bbox_min": [0, 0, 0],
          "bbox_max": [1, 1, 1]}
    moved = V.copy()
    moved[7] += [0.0, 4e-6, 0.0]
    other = dict(fp, hash="b")
    assert not same_geometry(fp, other, 1.0)                        # no positions: the hash
    assert not same_geometry(fp, other, 1.0, 1e-6, V, moved)
    assert same_geometry(fp, other, 1.0, 1e-5, V, moved)
    assert not same_geometry(fp, dict(other, vertices=49), 1.0, 1.0, V, moved[:49])
    assert "1 of 50 vertices moved" in moved_vertices(V, moved, 1.0, 1e-6)


def test_no_reference_without_a_session(request):
    """References whose session is gone are reported (and removed by the update)."""
    import shutil
    cases = {p.name.split(".")[0] for p in SESSIONS}
    root = REPO_REFERENCES.root
    orphans = [p for p in list(root.glob("*.geometry.json")) + list(root.glob("*.vertices.npz"))
               if p.name.split(".")[0] not in cases]
    orphans += [d for d in root.glob("*/*") if d.is_dir() and d.name not in cases]
    if updating(request.config):
        for p in orphans:
            shutil.rmtree(p) if p.is_dir() else p.unlink()
        return
    assert not orphans, f"references without a session: {orphans}; remove them with: " \
                        f"{UPDATE_COMMAND}"


def test_the_report_shows_failures_first_with_diffs(tmp_path):
    """A geometry-only failure shows as a failing case; counts, labels, diff and JSON."""
    rng = np.random.default_rng(1)
    A = rng.integers(0, 255, size=(30, 40, 4), dtype=np.uint8)
    B = A.copy()
    B[5:9, 5:9, :3] = 255 - B[5:9, 5:9, :3]
    mask = failing_pixels(B, A)
    ok = {"frame": "input", "status": "pass", "how": "exact", "fraction": 0.0, "actual": A,
          "expected": A}
    record_case(tmp_path, "good", [ok])
    record_case(tmp_path, "bad", [{"frame": "op0_bend", "status": "fail", "how": "exact",
                                   "fraction": float(mask.mean()), "actual": B, "expected": A,
                                   "mask": mask}])
    record_case(tmp_path, "geo", [ok], ["geo/input: geometry changed"])
    page = write_report(tmp_path, "test")
    text = page.read_text()
    assert "2 fail, 0 warn, 1 pass" in text
    assert text.index("bad: fail") < text.index("good: pass")
    assert text.index("geo: fail") < text.index("good: pass")
    assert "<th>expected</th><th>actual</th><th>diff</th>" in text
    assert (tmp_path / "images" / "bad" / "op0_bend.diff.png").is_file()
    assert "src='images/" not in text and "href='images/" not in text   # one file
    assert text.count("data:image/png;base64,") >= 7      # good: 1; bad: 3 thumbs, 3 full
    summary = json.loads((tmp_path / "report.json").read_text())
    assert summary["counts"] == {"pass": 1, "warn": 0, "fail": 2}
    assert summary["cases"]["geo"]["geometry"] == ["geo/input: geometry changed"]


USER_TEST = '''
import numpy as np
import pytest
from sketchdeform.builtin_meshes import cylinder

CAMERA = {"width": 160, "height": 120, "eye": [0, 0.5, 3], "target": [0, 0.5, 0],
          "up": [0, 1, 0], "fov_y": 30}

def test_mesh(sketch_images):
    V, F = cylinder(0.1, 1.0, 12, 9)
    sketch_images.mesh("tube", V * SCALE, F, CAMERA)

@pytest.mark.sketch_images(levels=255)
def test_callable(sketch_images):
    sketch_images.mesh("tube_fn", lambda: (*cylinder(0.1, 1.0, 12, 9), CAMERA))
'''


def _pytest(folder, *args, scale="1.0"):
    (folder / "test_user.py").write_text(USER_TEST.replace("SCALE", scale))
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "-p", "no:dash", *args], cwd=folder, capture_output=True, text=True,
                          timeout=300, env={**__import__("os").environ,
                                            "SKETCHDEFORM_HARNESS_OUT": str(folder / "out")})


def test_the_plugin_in_a_users_project(tmp_path):
    """A project of its own, with only the installed package: references beside its test
    file, missing ones fail until --update-references writes them, a change fails with the
    vertices that moved, and the report is written."""
    r = _pytest(tmp_path)
    assert r.returncode == 1 and "tube_fn: no geometry reference" in r.stdout, r.stdout
    r = _pytest(tmp_path, "--update-references")
    assert r.returncode == 0, r.stdout
    refs = tmp_path / "reference_images"
    assert (refs / "tube.geometry.json").is_file() and (refs / "tube.vertices.npz").is_file()
    assert len(list(refs.glob("*/tube/result.png"))) == 1
    r = _pytest(tmp_path)
    assert r.returncode == 0, r.stdout
    assert "sketchdeform image report:" in r.stdout
    r = _pytest(tmp_path, scale="1.01")
    assert r.returncode == 1 and "tube/result: geometry changed: 109 of 110 vertices moved" \
        in r.stdout, r.stdout
    summary = json.loads((tmp_path / "out" / "report.json").read_text())
    assert summary["counts"] == {"pass": 1, "warn": 0, "fail": 1}


def test_the_image_suite_in_parallel_gives_the_same_report(tmp_path):
    """pytest-xdist (-n 2): every session checked on some worker, the controller's report
    joins them, each case as a serial run finds it (all pass)."""
    import os
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-n", "2", "-p", "no:dash",
                        "-p", "no:cacheprovider", str(ROOT / "tests" / "test_harness_images.py"),
                        "-k", "test_session_images"], capture_output=True, text=True,
                       timeout=600, cwd=ROOT,
                       env={**os.environ, "SKETCHDEFORM_HARNESS_OUT": str(tmp_path)})
    assert r.returncode == 0, r.stdout[-3000:]
    summary = json.loads((tmp_path / "report.json").read_text())
    assert set(summary["cases"]) == {p.name.split(".")[0] for p in SESSIONS}
    assert summary["counts"] == {"pass": len(SESSIONS), "warn": 0, "fail": 0}


def test_a_run_clears_only_a_report_folder_of_its_own(tmp_path):
    """The plugin is on in every project where sketchdeform is installed: a folder named like
    its report that it did not write is left alone."""
    theirs = tmp_path / "harness_out" / "images"
    theirs.mkdir(parents=True)
    (theirs / "keep.png").write_bytes(b"x")
    (tmp_path / "test_nothing.py").write_text("def test_nothing():\n    pass\n")
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:dash", "-p",
                        "no:cacheprovider"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout
    assert (theirs / "keep.png").is_file()


def test_damaged_references_are_named_and_an_update_repairs_them(tmp_path):
    """A geometry JSON, a positions file and a PNG that are not what they should be: the run
    fails with one line per reference naming it and the fix (no traceback), and
    --update-references rewrites them."""
    assert _pytest(tmp_path, "--update-references").returncode == 0
    refs = tmp_path / "reference_images"
    (refs / "tube.geometry.json").write_text("garbage")
    (refs / "tube.vertices.npz").write_bytes(b"x")
    png = next(refs.glob("*/tube/result.png"))
    png.write_bytes(b"x")
    r = _pytest(tmp_path)
    assert r.returncode == 1 and "Traceback" not in r.stdout and "Error" not in r.stdout, r.stdout
    assert "tube: the geometry reference tube.geometry.json is damaged" in r.stdout, r.stdout
    assert "tube/result.png is damaged (not a PNG); rewrite it with --update-references" in \
        r.stdout, r.stdout
    assert _pytest(tmp_path, "--update-references").returncode == 0
    r = _pytest(tmp_path)
    assert r.returncode == 0, r.stdout


def test_the_report_gives_the_last_bends_tip_and_arap_beside_it(tmp_path):
    """A session ending in a bend: the report's numbers say where its tip landed and what
    Open3D's ARAP does on the same problem; without the peer, the tip alone."""
    from sketchdeform.harness.replay import session_frames
    path = STROKES / "cylinder_letter_l.strokes.json"
    frames = session_frames(path)
    tip = frames.numbers["tip"]
    assert tip.startswith("0.0 %"), tip
    arap = frames.numbers["ARAP (same fixed part and tip)"]
    assert "faces through faces" in arap and "volume" in arap, arap
    added = int(arap.split()[0])
    assert added > 0                         # ARAP passes the tube through itself here
    assert set(session_frames(path, peer=False).numbers) == {"tip"}
    c = check_case(path, artifacts=tmp_path)
    assert c.report()["tip"] == tip and "intersecting faces" in c.report()


def test_without_open3d_the_report_says_so_and_keeps_the_tip(monkeypatch):
    from sketchdeform.harness.replay import session_frames
    monkeypatch.setitem(sys.modules, "open3d", None)          # import open3d: ImportError
    frames = session_frames(STROKES / "cylinder_letter_l.strokes.json")
    assert frames.numbers["tip"].startswith("0.0 %")
    assert "not installed" in frames.numbers["ARAP (same fixed part and tip)"]


def test_a_render_in_chunks_is_the_render_in_one(monkeypatch):
    """The faces drawn a few at a time (ties in depth included: the cow's mesh twice, the
    copy later) give the image of one draw, with grey, face and vertex colours."""
    from sketchdeform import render as r
    from sketchdeform.camera import framing_camera
    from sketchdeform.meshio import load_mesh
    V, F = load_mesh("builtin:cow")
    F2 = np.concatenate([F, F[::-1]])                  # every face twice: depth ties
    cam = framing_camera(V, 160, 120)
    rng = np.random.default_rng(2)
    fc, vc = rng.random((len(F2), 3)), rng.random((len(V), 3))
    shots = {}
    for chunk in (1 << 30, 1000, 7):
        monkeypatch.setattr(r, "RENDER_FACES", chunk)
        shots[chunk] = [r.render(V, F2, cam), r.render(V, F2, cam, face_colors=fc),
                        r.render(V, F2, cam, vertex_colors=vc)]
    for chunk in (1000, 7):
        for one, parts in zip(shots[1 << 30], shots[chunk], strict=True):
            assert np.array_equal(one, parts)
    assert len({img.tobytes() for img in shots[7]}) == 3      # three different pictures
