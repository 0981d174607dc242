"""Every Python snippet in the README runs as written (in a fresh process, in a temporary
folder)."""
import re
import subprocess
import sys

import pytest

from helpers import ROOT

SNIPPETS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)


def test_the_readme_has_snippets():
    assert SNIPPETS


@pytest.mark.parametrize("code", SNIPPETS, ids=[f"snippet{i}" for i in range(len(SNIPPETS))])
def test_readme_snippet_runs(code, tmp_path):
    if "def test_" in code:          # a test file: pytest writes its references, then passes
        (tmp_path / "test_snippet.py").write_text(code)
        for extra in (["--update-references"], []):
            r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:dash",
                                "-p", "no:cacheprovider", *extra], cwd=tmp_path,
                               capture_output=True, text=True, timeout=300)
            assert r.returncode == 0, r.stdout[-3000:]
        assert (tmp_path / "reference_images" / "tube.geometry.json").is_file()
        return
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
