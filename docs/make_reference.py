"""Write ``plugin/filter_table.json`` (the filter table the compiled plugin exports: the C++
is its source) and ``docs/FILTERS.md``, the reference of every MeshLab filter and parameter,
from it (``sketchdeform build-plugin`` first).

    python docs/make_reference.py
"""
import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

if __name__ == "__main__":
    from sketchdeform.meshlab import plugin_filter_docs
    table = HERE.parent / "plugin" / "filter_table.json"
    table.write_text(json.dumps(plugin_filter_docs(), indent=1, ensure_ascii=False) + "\n",
                     encoding="utf-8")
    print(table)
    out = HERE / "FILTERS.md"            # from the table just written: a fresh interpreter
    subprocess.run([sys.executable, "-c", "import sys; from pathlib import Path; "
                    "from sketchdeform.meshlab import reference_markdown; "
                    "Path(sys.argv[1]).write_text(reference_markdown() + '\\n')", str(out)],
                   check=True)
    print(out)
