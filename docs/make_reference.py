"""Write ``docs/FILTERS.md``, the reference of every MeshLab filter and parameter, from the
compiled plugin (``sketchdeform build-plugin`` first).

    python docs/make_reference.py
"""
from pathlib import Path

from sketchdeform.meshlab import reference_markdown

if __name__ == "__main__":
    out = Path(__file__).resolve().parent / "FILTERS.md"
    out.write_text(reference_markdown() + "\n")
    print(out)
