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
