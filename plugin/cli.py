"""The ``sketchdeform`` command line.

    sketchdeform apply SESSION.strokes.json -o OUT.ply [--mesh PATH]
    sketchdeform demo [-o DIR]

Bad input gets a one-line message that names the problem and the fix, exit code 2, and no
output file.
"""
from __future__ import annotations

import argparse
import sys
import warnings
from importlib import resources
from pathlib import Path

from .errors import SketchDeformError

DEMO_SESSION = "cow_leg.strokes.json"


def _parser():
    p = argparse.ArgumentParser(prog="sketchdeform",
                                description="Sketch-based mesh deformation (Kho & Garland 2005).")
    sub = p.add_subparsers(dest="command", required=True)
    a = sub.add_parser("apply", help="replay a stroke session and write the result mesh")
    a.add_argument("session", help="a *.strokes.json file")
    a.add_argument("-o", "--output", required=True,
                   help="output mesh; any format pymeshlab saves (.ply, .obj, .off, .stl, ...)")
    a.add_argument("--mesh", help="use this mesh instead of the session's 'mesh'")
    d = sub.add_parser("demo", help="bend a leg of the pymeshlab cow from a recorded session")
    d.add_argument("-o", "--output", default="sketchdeform-demo",
                   help="folder for the demo's files (default: ./sketchdeform-demo)")
    return p


def session_file(name: str) -> Path:
    """Path of a session shipped in ``strokes/``."""
    return Path(str(resources.files("sketchdeform.strokes") / name))


def _apply(args):
    from .meshio import load_mesh, save_mesh
    from .session import read_session
    from .sketch import run_operations
    session = read_session(args.session)
    V, F = load_mesh(args.mesh if args.mesh else session.mesh_path())
    out = Path(args.output)
    if not out.suffix:
        raise SketchDeformError(f"{out}: the output needs a mesh file extension (.ply, .obj, "
                                f".off, .stl)")
    results = run_operations(V, F, session.operations)
    U = results[-1] if results else V
    _save(save_mesh, out, U, F)
    print(f"wrote {out} ({len(U)} vertices, {len(F)} faces, "
          f"{len(session.operations)} operation(s))")


def _save(save_mesh, out, U, F):
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        save_mesh(out, U, F)
    except BaseException:
        out.unlink(missing_ok=True)
        raise


def _demo(args):
    from .meshio import load_mesh, save_mesh
    from .session import read_session
    from .sketch import run_operations
    path = session_file(DEMO_SESSION)
    session = read_session(path)
    V, F = load_mesh(session.mesh_path())
    U = run_operations(V, F, session.operations)[-1]
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    save_mesh(out / "cow_input.ply", V, F)
    save_mesh(out / "cow_bent.ply", U, F)
    written = ["cow_input.ply", "cow_bent.ply"]
    try:
        from .views import before_after_png
        before_after_png(V, U, F, session.operations[0], out / "cow_before_after.png")
        written.append("cow_before_after.png")
    except ImportError:
        pass
    moved = int((U != V).any(axis=1).sum())
    print(f"sketchdeform demo: bent the cow's front leg from {path.name} "
          f"({moved} of {len(V)} vertices moved)")
    for w in written:
        print(f"  {out / w}")


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            {"apply": _apply, "demo": _demo}[args.command](args)
    except SketchDeformError as e:
        print(f"sketchdeform: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
