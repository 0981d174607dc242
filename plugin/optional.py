"""Optional dependencies, imported when a face of the package first needs them (trimesh's
habit): the kernels need numpy and scipy alone; rendering needs moderngl and pillow
(``pip install 'sketchdeform[render]'``), the live window Open3D (``sketchdeform[live]``),
the MeshLab filters pymeshlab."""
from __future__ import annotations

import importlib

from .errors import SketchDeformError

#: module -> (pip requirement, extra that brings it)
PROVIDERS = {"moderngl": ("moderngl", "render"), "PIL": ("pillow", "render"),
             "open3d": ("open3d", "live"), "pymeshlab": ("pymeshlab", None),
             "distributed": ("distributed", "dask")}


class MissingDependency(SketchDeformError):
    """An optional dependency that a face of sketchdeform needs is not installed."""


def require(module: str, purpose: str):
    """``module`` imported, or a :class:`MissingDependency` that says what to install."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        req, extra = PROVIDERS.get(module.split(".")[0], (module.split(".")[0], None))
        how = f"pip install 'sketchdeform[{extra}]'" if extra else f"pip install {req}"
        raise MissingDependency(f"{purpose} needs {req}, which cannot be imported ({e}); "
                                f"{how}") from None
