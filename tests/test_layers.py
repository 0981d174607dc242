"""The package's layers (pyproject's import-linter contract, checked by ``lint-imports`` in
.ci/run) name every module once, so a new module cannot sit outside them, and the version
the package reports is the one it is built as."""
import re
import tomllib
from pathlib import Path

import sketchdeform
from helpers import ROOT

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_every_module_is_in_exactly_one_layer():
    contract = next(c for c in PYPROJECT["tool"]["importlinter"]["contracts"]
                    if c["type"] == "layers")
    named = [m.strip() for layer in contract["layers"] for m in re.split(r"[:|]", layer)]
    modules = sorted(p.stem for p in (ROOT / "plugin").glob("*.py")
                     if p.stem != "__init__")
    assert sorted(named) == modules, (set(named) ^ set(modules))
    assert len(named) == len(set(named))


def test_the_version_is_the_projects():
    assert sketchdeform.__version__ == PYPROJECT["project"]["version"]
    assert Path(sketchdeform.__file__).with_name("_version.py").is_file()


def test_below_the_faces_the_packages_own_modules_are_imported_at_the_top():
    """Function-level imports of the package's own modules only in the faces' layer (where
    they keep ``sketchdeform --help`` and the live window's start fast), in the worker (a
    process entry point), under ``TYPE_CHECKING``, and for the optional libraries' helper."""
    import ast
    contract = next(c for c in PYPROJECT["tool"]["importlinter"]["contracts"]
                    if c["type"] == "layers")
    faces = {m.strip() for m in re.split(r"[:|]", contract["layers"][0])}
    allowed = faces | {"__init__", "meshlab_worker"}
    found = []
    for path in sorted((ROOT / "plugin").glob("*.py")):
        if path.stem in allowed:
            continue
        tree = ast.parse(path.read_text())
        top = {id(n) for n in tree.body}
        checking = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                    and ast.unparse(node.test) == "TYPE_CHECKING" for n in node.body}
        for node in ast.walk(tree):
            if (isinstance(node, ast.ImportFrom) and node.level and id(node) not in top
                    and id(node) not in checking and node.module != "optional"):
                found.append(f"{path.name}:{node.lineno} from .{node.module}")
    assert not found, found
