"""Every Python snippet in the README and in docs/ runs as written (in a fresh process, in a
temporary folder), and every relative link there (files, pictures, section anchors) leads
somewhere."""
import re
import subprocess
import sys

import pytest

from helpers import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SNIPPETS = [code for page in PAGES
            for code in re.findall(r"```python\n(.*?)```", page.read_text(), re.S)]


def anchors(page):
    """GitHub's anchors of a page's headings: lower case, punctuation dropped, spaces to -."""
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-")
            for h in re.findall(r"^#+ (.*)$", page.read_text(), re.M)}


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_relative_links_lead_somewhere(page):
    bad = []
    for link in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
        if re.match(r"[a-z]+:", link):
            continue
        path, _, anchor = link.partition("#")
        target = (page.parent / path).resolve() if path else page
        if not target.exists():
            bad.append(link)
        elif anchor and anchor not in anchors(target):
            bad.append(link)
    assert not bad, f"{page.name}: links that lead nowhere: {bad}"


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
