"""The compiled MeshLab plugins on disk: where they are (packaged, built in a checkout, in the
cache) and how they are built (CMake, a C++17 compiler, Qt5 headers) against the vendored
MeshLab headers (``third_party/meshlab-2025.07``) and a ``libmeshlab-common.so``:
``sketchdeform build-plugin``. Loading and binding them is ``sketchdeform.meshlab``'s."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from .errors import SketchDeformError

PLUGIN_NAME = "libfilter_sketchdeform.so"
#: MeshLab's Sketch Deform edit tool, built beside the filters (the GUI loads it; pymeshlab has
#: no 3D view and does not).
EDIT_PLUGIN_NAME = "libedit_sketchdeform.so"
SOURCE_DIR = Path(__file__).resolve().parent / "meshlab_cpp"
#: The vendored MeshLab headers: a checkout's (or an unpacked sdist's), else the copy a wheel
#: holds (``sketchdeform/_plugin/meshlab-2025.07``).
VENDORED = Path(__file__).resolve().parent.parent / "third_party" / "meshlab-2025.07"
if not VENDORED.is_dir():
    VENDORED = Path(__file__).resolve().parent / "_plugin" / "meshlab-2025.07"
#: The pymeshlab the plugin is built against (the host checks MeshLab's version).
PYMESHLAB_VERSION = "2025.7.post1"

class PluginError(SketchDeformError):
    """The MeshLab plugin is missing, stale or cannot be built or loaded."""


def build_dir(precision: str = "double") -> Path:
    """Where ``build-plugin`` puts the plugin of ``precision`` ("double" or "float"):
    ``$SKETCHDEFORM_PLUGIN_DIR/<precision>``; else ``plugin/meshlab_cpp/build-<precision>`` in
    a checkout, ``~/.cache/sketchdeform/build-<precision>`` from an installed package."""
    root = os.environ.get("SKETCHDEFORM_PLUGIN_DIR")
    if root:
        return Path(root) / precision
    if _in_checkout():
        return SOURCE_DIR / f"build-{precision}"
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return cache / "sketchdeform" / f"build-{precision}"      # not inside site-packages


def _in_checkout() -> bool:
    """Whether this is a checkout (or an unpacked sdist), not an installed wheel."""
    return (Path(__file__).resolve().parent.parent / "third_party").is_dir()


def plugin_path(precision: str = "double") -> Path:
    """Where ``build-plugin`` puts the plugin of ``precision`` (see :func:`build_dir`)."""
    return build_dir(precision) / PLUGIN_NAME


def packaged_plugin() -> Path | None:
    """The double plugin that building the wheel compiled into the package
    (``sketchdeform/_plugin``; ``plugin/_plugin`` in a checkout, where an editable install
    builds it), or None."""
    p = Path(__file__).resolve().parent / "_plugin" / PLUGIN_NAME
    return p if p.is_file() else None


def _double_plugin() -> tuple[Path, str | None]:
    """The double plugin to load, and why it cannot be (None when it can): the one
    ``build-plugin`` made (``$SKETCHDEFORM_PLUGIN_DIR``, or the checkout's, while it is not
    older than its sources), else the one the wheel installed."""
    built = plugin_path("double")
    if built.is_file() and not _stale(built):
        return built, None
    packaged = packaged_plugin()
    # in a checkout (an editable install) the sources may have changed since it was built;
    # in an installed wheel its files' times say nothing
    if (packaged is not None and not os.environ.get("SKETCHDEFORM_PLUGIN_DIR")
            and not (_in_checkout() and _stale(packaged))):
        return packaged, None
    if built.is_file():
        return built, f"the MeshLab plugin {built} is older than its sources"
    return built, (f"the sketchdeform MeshLab plugin is not built ({built} is missing, and "
                   f"this installation has none)")


def pymeshlab_lib_dir() -> Path:
    import importlib.util
    spec = importlib.util.find_spec("pymeshlab")
    if spec is None or spec.origin is None:
        raise PluginError("pymeshlab is not installed; pip install pymeshlab=="
                          f"{PYMESHLAB_VERSION}")
    return Path(spec.origin).parent / "lib"


def build(precision: str = "double", common_lib=None, qt_lib_dir=None, log=print) -> Path:
    """Configure and build the plugin with CMake; returns its path.

    Parameters
    ----------
    precision : {"double", "float"}
        "double" for pymeshlab and MeshLab2025.07d (linked against the pymeshlab wheel's
        libmeshlab-common.so), "float" for MeshLab2025.07 (needs ``common_lib``, a float
        libmeshlab-common.so).
    """
    if precision not in ("double", "float"):
        raise PluginError(f"precision: use double or float, got {precision!r}")
    for tool in ("cmake", "c++"):
        if shutil.which(tool) is None:
            raise PluginError(f"build-plugin: {tool} not found; install the build tools "
                              f"(Debian: apt-get install g++ cmake make qtbase5-dev "
                              f"libqt5opengl5-dev libeigen3-dev libglew-dev)")
    if not (VENDORED / "common").is_dir():
        raise PluginError(f"build-plugin: the vendored MeshLab headers are not at {VENDORED}; "
                          f"reinstall sketchdeform (pip install --force-reinstall sketchdeform)")
    if precision == "double" and common_lib is None:
        lib = pymeshlab_lib_dir()
        common_lib, qt_lib_dir = lib / "libmeshlab-common.so", lib
    if common_lib is None:
        raise PluginError("build-plugin: a float build needs --common-lib, a float "
                          "libmeshlab-common.so (MeshLab2025.07's, or tests/meshlab_host's)")
    if not Path(common_lib).is_file():           # before any compiling
        raise PluginError(f"build-plugin: --common-lib {common_lib}: no such file; give the "
                          f"libmeshlab-common.so of your MeshLab (an extracted AppImage keeps "
                          f"it in usr/lib/, a build from source in src/distrib/)")
    out = build_dir(precision)
    out.mkdir(parents=True, exist_ok=True)
    _forget_other_source(out)
    cfg = ["cmake", "-S", str(SOURCE_DIR), "-B", str(out), "-DCMAKE_BUILD_TYPE=Release",
           f"-DMESHLAB_SCALAR={precision}", f"-DMESHLAB_SOURCES={VENDORED}",
           f"-DMESHLAB_COMMON_LIB={common_lib}"]
    if qt_lib_dir is not None:
        cfg.append(f"-DMESHLAB_QT_LIBDIR={qt_lib_dir}")
    for cmd in (cfg, ["cmake", "--build", str(out), "-j", str(os.cpu_count() or 2)]):
        done = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if done.returncode != 0:
            tail = "\n".join(done.stdout.strip().splitlines()[-15:])
            raise PluginError(f"build-plugin: {' '.join(cmd[:2])} failed:\n{tail}\n(the build "
                              f"needs g++ cmake make qtbase5-dev libqt5opengl5-dev "
                              f"libeigen3-dev libglew-dev)")
    so = out / PLUGIN_NAME
    os.utime(so)            # up to date now, even where an unchanged build relinked nothing
    log(f"built {so} ({precision}) and, beside it, MeshLab's Sketch Deform edit tool "
        f"{EDIT_PLUGIN_NAME}")
    return so


def _forget_other_source(out: Path):
    """A build folder configured from another copy of the sources (a checkout's, then an
    installed package's, or the other way round) is configured afresh: CMake refuses it."""
    cache = out / "CMakeCache.txt"
    if not cache.is_file():
        return
    for line in cache.read_text(errors="replace").splitlines():
        if line.startswith("CMAKE_HOME_DIRECTORY:INTERNAL="):
            if Path(line.split("=", 1)[1]).resolve() != SOURCE_DIR:
                cache.unlink()
                shutil.rmtree(out / "CMakeFiles", ignore_errors=True)
            return


def _stale(path: Path) -> bool:
    built = path.stat().st_mtime
    return any(p.stat().st_mtime > built for p in SOURCE_DIR.iterdir()
               if p.suffix in (".cpp", ".h", ".txt", ".cmake"))
