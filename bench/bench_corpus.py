"""Artist edits on real characters (``harness.corpus``): quality beside Open3D's ARAP.

    python bench/bench_corpus.py [--no-peer] [--sessions] [NAME ...]

Per edit: faces through faces and folded faces added, volume change, how far the tip lands
from where the target puts it (percent of the reference curve's length), seconds; then the
same for Open3D's ``deform_as_rigid_as_possible`` (10 iterations) given the same fixed part
(our static vertices) and the same tip (the part beyond the end cut, or the region's last
5 %, where the unsmoothed bend puts it). Edits whose mesh is not here (``../shared/meshes``)
are left out. With ``--sessions``, the same numbers for the recorded sessions in
``strokes/`` whose last operation is a bend (that bend, on the mesh before it). Nothing here
gates a test; results go in docs/QUALITY.md.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.corpus import EDITS, available, evaluate, frame_numbers  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def sessions(names, peer):
    """Rows for the recorded sessions (``strokes/``)."""
    import time

    from sketchdeform.frames import iter_frames
    from sketchdeform.meshio import load_session
    for path in sorted((ROOT / "strokes").glob("*.strokes.json")):
        name = path.name.split(".")[0]
        if names and not any(n in name for n in names):
            continue
        session, V, F = load_session(str(path))
        t = time.perf_counter()
        frames = [fr for fr in iter_frames(session, V, F) if fr.name.startswith("op")]
        secs = time.perf_counter() - t
        got = frame_numbers(frames[-1], peer) if frames else None
        if got is None:
            continue
        ours, arap, error = got
        ours.seconds = secs                    # the whole session's replay
        peer_row = arap.row() if arap else (["failed"] + ["-"] * 4 if error else ["-"] * 5)
        yield [name] + ours.row() + peer_row


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("names", nargs="*", help="edits to run (substrings; default all)")
    p.add_argument("--no-peer", action="store_true", help="skip Open3D's ARAP")
    p.add_argument("--sessions", action="store_true",
                   help="the recorded sessions in strokes/ instead of the corpus")
    a = p.parse_args(argv)
    head = ("edit", "ours: +isect", "+fold", "vol %", "tip %", "s",
            "ARAP: +isect", "+fold", "vol %", "tip %", "s")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    if a.sessions:
        for row in sessions(a.names, not a.no_peer):
            print("| " + " | ".join(str(x) for x in row) + " |", flush=True)
        return
    for e in EDITS:
        if a.names and not any(n in e.name for n in a.names):
            continue
        if not available(e):
            continue
        _, ours, arap, d = evaluate(e, peer=not a.no_peer)
        peer = arap.row() if arap else (["failed"] + ["-"] * 4 if "arap_error" in d
                                        else ["-"] * 5)
        row = [e.name + (" (known)" if e.known else "")] + ours.row() + peer
        print("| " + " | ".join(str(x) for x in row) + " |", flush=True)


if __name__ == "__main__":
    main()
