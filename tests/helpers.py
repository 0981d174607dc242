"""Helpers shared by the tests (imported as ``helpers``; pytest puts tests/ on the path)."""
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STROKES = ROOT / "strokes"
SHARED = Path(os.environ.get("SKETCHDEFORM_SHARED", ROOT.parent / "shared"))
