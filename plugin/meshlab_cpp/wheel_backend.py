"""sketchdeform's build backend (PEP 517, in-tree: pyproject's ``backend-path``): setuptools'
own, plus the MeshLab plugin compiled as part of building a wheel, the way a compiled Python
package is built. ``pip install .``, ``pip install sketchdeform-*.tar.gz``, ``pip wheel .`` and
``pip install -e .`` run CMake on this folder against the vendored MeshLab headers
(``third_party/meshlab-2025.07``, in the sdist) and the ``libmeshlab-common.so`` of the
pymeshlab wheel in the build environment, and put the double-precision plugin in the package
(``sketchdeform/_plugin/``), which makes the wheel a platform wheel
(``py3-none-linux_x86_64``: the plugin does not depend on the Python version).

The build needs a C++17 compiler, CMake and the Qt5, Eigen and GLEW headers from the system
(Debian: g++ cmake make qtbase5-dev libqt5opengl5-dev libeigen3-dev libglew-dev); without
them the build stops with one line saying so. Standard library only: it runs before the
package's dependencies are installed.
"""
from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import NoReturn

from setuptools import build_meta as _setuptools
from setuptools.build_meta import (  # noqa: F401  (the hooks passed through as they are)
    build_sdist,
    get_requires_for_build_sdist,
    get_requires_for_build_wheel,
    prepare_metadata_for_build_editable,
    prepare_metadata_for_build_wheel,
)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
PLUGIN = "libfilter_sketchdeform.so"
EDIT_PLUGIN = "libedit_sketchdeform.so"       # MeshLab's Sketch Deform edit tool (the GUI)
KERNELS = "libsketchdeform_kernels.so"        # the compiled kernels (sketchdeform.compiled)
OUT = ROOT / "plugin" / "_plugin"

BUILD_PACKAGES = "g++ cmake make qtbase5-dev libqt5opengl5-dev libeigen3-dev libglew-dev"


def _fail(message: str) -> NoReturn:
    print(f"sketchdeform build: {message}", file=sys.stderr)
    raise SystemExit(1)


def _pymeshlab_lib() -> Path:
    spec = importlib.util.find_spec("pymeshlab")
    origin = spec.origin if spec is not None else None
    if origin is None:
        _fail("no pymeshlab in the build environment (pyproject's build-system requires it)")
    lib = Path(str(origin)).parent / "lib"
    if not (lib / "libmeshlab-common.so").is_file():
        _fail(f"{lib} has no libmeshlab-common.so: not the pymeshlab wheel the plugin needs")
    return lib


def build_plugin() -> Path:
    """Compile the double plugin into ``plugin/_plugin/`` (what the wheel ships)."""
    if sys.platform != "linux":
        _fail("the MeshLab plugin builds on Linux only (pymeshlab's wheel for Linux)")
    for tool in ("cmake", "c++"):
        if shutil.which(tool) is None:
            _fail(f"{tool} not found; install the build tools (Debian: apt-get install "
                  f"{BUILD_PACKAGES})")
    lib = _pymeshlab_lib()
    vendored = ROOT / "third_party" / "meshlab-2025.07"
    if not (vendored / "common").is_dir():
        _fail(f"the vendored MeshLab headers are not at {vendored}")
    jobs = str(os.cpu_count() or 2)
    with tempfile.TemporaryDirectory(prefix="sketchdeform-plugin-") as build:
        for cmd in (["cmake", "-S", str(HERE), "-B", build, "-DCMAKE_BUILD_TYPE=Release",
                     "-DMESHLAB_SCALAR=double", f"-DMESHLAB_SOURCES={vendored}",
                     f"-DMESHLAB_COMMON_LIB={lib / 'libmeshlab-common.so'}",
                     f"-DMESHLAB_QT_LIBDIR={lib}"],
                    ["cmake", "--build", build, "-j", jobs]):
            r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            if r.returncode != 0:
                print("\n".join(r.stdout.splitlines()[-25:]), file=sys.stderr)
                _fail(f"{' '.join(cmd[:2])} failed (the build needs {BUILD_PACKAGES})")
        OUT.mkdir(exist_ok=True)
        for name in (PLUGIN, EDIT_PLUGIN, KERNELS):   # the filters, the GUI's edit tool, kernels
            tmp = OUT / f".{name}.tmp"
            shutil.copy(Path(build) / name, tmp)
            os.replace(tmp, OUT / name)
    # the vendored headers too, so that an installed sketchdeform builds the float plugin for
    # the MeshLab GUI (sketchdeform build-plugin --precision float) without a checkout
    headers = OUT / vendored.name
    if headers.exists():
        shutil.rmtree(headers)
    shutil.copytree(vendored, headers)
    return OUT / PLUGIN


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    build_plugin()
    return _setuptools.build_wheel(wheel_directory, config_settings, metadata_directory)


def build_editable(wheel_directory, config_settings=None, metadata_directory=None):
    build_plugin()
    return _setuptools.build_editable(wheel_directory, config_settings, metadata_directory)


def get_requires_for_build_editable(config_settings=None):
    return _setuptools.get_requires_for_build_editable(config_settings)


try:                                   # setuptools >= 70.1: its own bdist_wheel command
    from setuptools.command.bdist_wheel import bdist_wheel as _bdist_wheel
except ImportError:                    # pragma: no cover - older setuptools
    from wheel.bdist_wheel import bdist_wheel as _bdist_wheel


class PlatformWheel(_bdist_wheel):
    """A wheel for this platform (it holds a compiled plugin), for any Python 3: the plugin is
    a MeshLab plugin, loaded by pymeshlab's libmeshlab-common, not a Python extension."""

    def finalize_options(self):
        super().finalize_options()
        self.root_is_pure = False

    def get_tag(self):
        _, _, plat = super().get_tag()
        return "py3", "none", plat
