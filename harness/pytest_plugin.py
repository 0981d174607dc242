"""The sketchdeform pytest plugin (entry point ``pytest11``, on whenever sketchdeform is
installed): image and geometry regression tests of sketch sessions, or of any mesh and
camera, against references kept next to the tests, the way pytest-mpl and syrupy work.

    def test_leg(sketch_images):
        sketch_images.session("cow_leg.strokes.json")         # every frame of a session

    @pytest.mark.sketch_images(levels=4, fail=0.005)           # this test's tolerances
    def test_my_mesh(sketch_images):
        sketch_images.mesh("bent", V, F, camera)               # or a callable -> (V, F, camera)

``pytest --update-references`` (or ``SKETCHDEFORM_UPDATE_REFERENCES=1``) writes the
references of this rendering backend; otherwise a missing reference fails. References live in
``reference_images/`` beside the test file (``sketchdeform_references`` in the ini, relative
to the rootdir, picks one folder for all): ``CASE.geometry.json``, ``CASE.vertices.npz``,
``BACKEND/CASE/FRAME.png`` (BACKEND: the renderer and its driver's version, e.g.
``llvmpipe-mesa-22.3.6``). Against references of this backend images compare exactly; a
marker that gives an image tolerance applies it here too (and on other backends, where the
tolerances always apply: another version of the same renderer first). Ini options and their
defaults: ``sketchdeform_levels = 2``, ``sketchdeform_shift = 1``, ``sketchdeform_warn =
0.0002``, ``sketchdeform_fail = 0.001``, ``sketchdeform_exact = true``,
``sketchdeform_geometry = 1e-6`` (how far a vertex may move, of the diagonal),
``sketchdeform_report = harness_out`` (``SKETCHDEFORM_HARNESS_OUT`` overrides it). After the
run, ``REPORT/report.html`` and ``report.json`` hold every checked case (also with
pytest-xdist: the workers write their cases, the controller joins them).
"""
from __future__ import annotations

import os
import shutil
import warnings
from pathlib import Path

import pytest

INI = {"sketchdeform_references": ("folder of references, relative to the rootdir (default: "
                                   "reference_images beside each test file)", None),
       "sketchdeform_levels": ("sketchdeform images: channel levels a pixel may differ by", "2"),
       "sketchdeform_shift": ("sketchdeform images: pixels a match may lie away", "1"),
       "sketchdeform_warn": ("sketchdeform images: fraction of pixels that warns", "0.0002"),
       "sketchdeform_fail": ("sketchdeform images: fraction of pixels that fails", "0.001"),
       "sketchdeform_exact": ("sketchdeform images: compare the bytes against references of "
                              "the same renderer and version (true) or use the tolerances "
                              "there too (false)", "true"),
       "sketchdeform_geometry": ("sketchdeform geometry: how far a vertex may move, a fraction "
                                 "of the bounding-box diagonal", "1e-6"),
       "sketchdeform_report": ("sketchdeform images: report folder, relative to the rootdir",
                               "harness_out"),
       "sketchdeform_peer": ("sketchdeform report: measure Open3D's ARAP on each session's "
                             "last bend beside ours (true) or not (false)", "true")}


def pytest_addoption(parser):
    group = parser.getgroup("sketchdeform", "sketchdeform image references")
    group.addoption("--update-references", action="store_true", default=False,
                    help="write the sketch_images references of this rendering backend "
                         "(where the result changed) instead of comparing")
    for name, (help_, default) in INI.items():
        parser.addini(name, help_, default=default)


def pytest_configure(config):
    config.addinivalue_line("markers", "sketch_images(levels=2, shift=1, warn=0.0002, "
                            "fail=0.001, exact=True, geometry=1e-6, references=None): "
                            "tolerances (an image tolerance given turns exact off; and the "
                            "reference "
                            "folder) of this test's sketch_images checks")


def updating(config) -> bool:
    return bool(config.getoption("--update-references")) or \
        os.environ.get("SKETCHDEFORM_UPDATE_REFERENCES") == "1"


def report_dir(config) -> Path:
    env = os.environ.get("SKETCHDEFORM_HARNESS_OUT")
    return Path(env) if env else Path(config.rootpath) / config.getini("sketchdeform_report")


def _is_worker(config) -> bool:
    return hasattr(config, "workerinput")             # pytest-xdist


def pytest_sessionstart(session):
    """One fresh report per run: the last run's cases go, from a folder this plugin wrote
    (it holds its marker file; any other folder of that name is left alone)."""
    from .compare import REPORT_MARKER
    d = report_dir(session.config)
    if not _is_worker(session.config) and (d / REPORT_MARKER).is_file():
        for sub in ("cases", "images", "failures"):
            shutil.rmtree(d / sub, ignore_errors=True)


def pytest_sessionfinish(session):
    config = session.config
    d = report_dir(config)
    if _is_worker(config) or not (d / "cases").is_dir() or not any((d / "cases").iterdir()):
        return
    from sketchdeform.render import renderer_name

    from .compare import write_report
    config._sketchdeform_report = write_report(d, renderer_name(), _update_command(config))


def pytest_terminal_summary(terminalreporter, config):
    p = getattr(config, "_sketchdeform_report", None)
    if p is not None:
        terminalreporter.write_line(f"sketchdeform image report: {p}")


def _update_command(config) -> str:
    return "python -m pytest " + " ".join(str(a) for a in config.invocation_params.args
                                          if a != "--update-references") + \
        " --update-references"


class SketchImages:
    """The ``sketch_images`` fixture: check cases against the references of this test."""

    def __init__(self, request):
        from .compare import References, Tolerance
        self.request = request
        config = request.config
        mark = request.node.get_closest_marker("sketch_images")
        opts = dict(mark.kwargs) if mark else {}
        ini = {k: config.getini(f"sketchdeform_{k}")
               for k in ("levels", "shift", "warn", "fail", "exact", "geometry")}
        # a marker that gives an image tolerance means it, on every backend: it turns the
        # exact comparison (against references of this renderer and version) off
        loosened = any(k in opts for k in ("levels", "shift", "warn", "fail"))
        exact = opts.get("exact", False if loosened else
                         str(ini["exact"]).strip().lower() not in ("false", "0", "no"))
        try:
            self.tolerance = Tolerance(
                levels=int(opts.get("levels", ini["levels"])),
                shift=int(opts.get("shift", ini["shift"])),
                warn=float(opts.get("warn", ini["warn"])),
                fail=float(opts.get("fail", ini["fail"])), exact=bool(exact),
                geometry=float(opts.get("geometry", ini["geometry"])))
        except ValueError as e:
            raise pytest.UsageError(f"sketch_images tolerances: {e}") from None
        folder = opts.get("references") or config.getini("sketchdeform_references")
        if folder:
            root = Path(config.rootpath) / folder
        else:
            root = Path(request.node.fspath).parent / "reference_images"
        self.references = References(root)
        self.checked: list = []

    def session(self, path, perturb=None, name=None):
        """Check (or update) every frame of the stroke session at ``path`` (relative paths
        from the test file's folder)."""
        from .cases import case_name
        from .replay import session_frames
        p = Path(path)
        if not p.is_absolute():
            p = Path(self.request.node.fspath).parent / p
        peer = self.request.config.getini("sketchdeform_peer").strip().lower() != "false"
        return self._check(name or case_name(p), session_frames(p, perturb, peer))

    def mesh(self, name, V, F=None, camera=None):
        """Check (or update) one mesh seen through ``camera``; ``V`` may be a callable that
        returns ``(V, F, camera)``."""
        from .replay import mesh_frames
        if callable(V):
            V, F, camera = V()
        if F is None or camera is None:
            raise TypeError("sketch_images.mesh: give V, F and camera (or a callable "
                            "returning them)")
        return self._check(name, mesh_frames(V, F, camera))

    def _check(self, case, frames):
        from sketchdeform.render import renderer_name

        from .cases import check_frames, update_frames
        from .compare import record_case
        config = self.request.config
        if updating(config):
            return update_frames(case, frames, self.references)
        c = check_frames(case, frames, self.references, self.tolerance,
                         report_dir(config) / "failures", _update_command(config))
        record_case(report_dir(config), case, c.results, c.geometry, c.report())
        self.checked.append(c)
        for w in c.warnings:
            warnings.warn(w, stacklevel=3)
        if c.problems:
            pytest.fail("\n".join(c.problems) + f"\nrendered by {renderer_name()}; if the "
                        f"change is intended, look at the images, then run: "
                        f"{_update_command(config)}", pytrace=False)
        return c


@pytest.fixture
def sketch_images(request):
    """Image and geometry regression checks of sketch sessions and meshes (see the
    ``sketchdeform.harness.pytest_plugin`` module)."""
    return SketchImages(request)
