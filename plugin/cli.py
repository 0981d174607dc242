"""The ``sketchdeform`` command line.

    sketchdeform apply SESSION.strokes.json -o OUT.ply [--mesh PATH]
    sketchdeform render SESSION.strokes.json -o DIR [--gif] [--mesh PATH]
    sketchdeform demo [-o DIR]
    sketchdeform live MESH_OR_SESSION [-o OUT.strokes.json] [--size W H] [--mesh PATH]
    sketchdeform build-plugin [--precision double|float] [--common-lib PATH]
    sketchdeform meshlab-filter NAME PARAMS.json IN.sdmesh OUT.sdres   (the plugin's GUI path)
    sketchdeform meshlab-worker     (the same, one JSON line a call, for one MeshLab process)
    sketchdeform meshlab-edit-worker   (MeshLab's Sketch Deform edit tool: strokes on its canvas)

Bad input gets a one-line message that names the problem and the fix, exit code 2, and no
output file.
"""
from __future__ import annotations

import argparse
import sys
from importlib import resources
from pathlib import Path

from . import tolerances as tol
from .errors import SketchDeformError

DEMO_SESSION = "cow_leg.strokes.json"

#: The largest live window side (X11 refuses windows beyond 32767; screens are far smaller).
MAX_WINDOW_PX = 8192


SESSION_HELP = ("a *.strokes.json file, the name of a packaged session (see 'sketchdeform "
                "sessions'), or - for standard input")


def _epilog(*examples):
    from .builtin_meshes import builtin_names
    return ("examples:\n" + "\n".join(f"  {e}" for e in examples) + "\n\nbuiltin meshes: " +
            ", ".join(f"builtin:{n}" for n in builtin_names()))


def _parser():
    from . import __version__
    from .keys import KEY_MAP
    raw = argparse.RawDescriptionHelpFormatter
    p = argparse.ArgumentParser(prog="sketchdeform", formatter_class=raw,
                                description="Sketch-based mesh deformation (Kho & Garland 2005).",
                                epilog=_epilog("sketchdeform demo -o demo-out",
                                               "sketchdeform apply cow_leg -o bent.ply",
                                               "sketchdeform render cow_leg -o frames --gif",
                                               "sketchdeform live builtin:cow -o my.strokes.json",
                                               "sketchdeform sessions"))
    p.add_argument("-V", "--version", action="version", version=f"sketchdeform {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    a = sub.add_parser("apply", help="replay a stroke session and write the result mesh",
                       formatter_class=raw, epilog=_epilog(
                           "sketchdeform apply cow_leg -o bent.ply",
                           "sketchdeform apply my.strokes.json --mesh scan.obj -o out.obj",
                           "cat my.strokes.json | sketchdeform apply - -o out.ply",
                           "sketchdeform apply cow_leg -o - --format obj > bent.obj",
                           "sketchdeform apply corpus/ -o results/ --jobs 2",
                           "sketchdeform apply 'corpus/*.strokes.json' -o results/ --dask",
                           "sketchdeform apply corpus/ -o results/ --dask tcp://sched:8786"))
    a.add_argument("session", nargs="+", help=SESSION_HELP + "; several, a folder of sessions "
                   "or a quoted glob pattern make a batch, written into the -o folder")
    a.add_argument("-o", "--output", required=True,
                   help="output mesh: .ply, .obj, .off, .stl, .wrl, .dae, .x3d, .3ds or .sdmesh "
                        "(positions and faces; written atomically), or - for standard output "
                        "(in --format; the messages go to standard error); for a batch, a "
                        "folder: NAME.FORMAT per session and batch.json")
    a.add_argument("--format", default="ply", metavar="EXT",
                   help="the format written to standard output with -o -, or of a batch's "
                        "meshes (default: ply)")
    _batch_arguments(a)
    a.add_argument("--mesh", help="use this mesh (a path relative to the current folder, or "
                                  "builtin:NAME) instead of the session's 'mesh'")
    r = sub.add_parser("render", help="render a session's frames (input, each operation, "
                                      "morph) to PNGs", formatter_class=raw,
                       epilog=_epilog("sketchdeform render cow_leg -o frames",
                                      "sketchdeform render cylinder_letter_j -o j --gif",
                                      "sketchdeform render corpus/ -o frames/ --jobs 2"))
    r.add_argument("session", nargs="+", help=SESSION_HELP + "; several, a folder or a quoted "
                   "glob pattern make a batch: a subfolder of -o per session")
    r.add_argument("-o", "--output", required=True, help="folder for the PNGs")
    _batch_arguments(r)
    r.add_argument("--gif", action="store_true", help="also write the morph as an animated GIF")
    r.add_argument("--mesh", help="use this mesh (a path relative to the current folder, or "
                                  "builtin:NAME) instead of the session's 'mesh'")
    lv = sub.add_parser("live", help="sketch in an Open3D window; the strokes are saved as a "
                                     "session that 'apply' replays to the same vertices",
                        formatter_class=raw,
                        epilog=KEY_MAP.replace(" | ", "\n  ").replace("keys: ", "keys:\n  ") +
                        "\n\n" + _epilog("sketchdeform live builtin:cow -o my.strokes.json",
                                          "xvfb-run -a sketchdeform live scan.obj",
                                          "sketchdeform live my.strokes.json"))
    lv.add_argument("input", help="a mesh (file or builtin:NAME) or a *.strokes.json session "
                                  "to go on from")
    lv.add_argument("-o", "--output", default="live.strokes.json",
                    help="session file written on 's' and on exit (default: live.strokes.json); "
                         "an autosave beside it after every operation")
    lv.add_argument("--mesh", help="with a session input: go on from it on this mesh instead "
                                   "of the session's 'mesh'")
    lv.add_argument("--size", type=int, nargs=2, metavar=("W", "H"), default=[800, 600],
                    help="window size in pixels for a mesh input (default 800 600)")
    lv.add_argument("--camera", help="with a mesh input: start in this view, a JSON file in "
                    "any camera form of the session format (look-at, pinhole, Open3D's "
                    "write_pinhole_camera_parameters file, or the view Open3D's window copies "
                    "with Ctrl+C; --size gives a view's window size)")
    lv.add_argument("--screenshots", help="folder for a PNG at start and after every change")
    lv.add_argument("--dump-vertices", help="write the shown vertices to this .npy on exit")
    lv.add_argument("--stats", help="write frame times and latencies to this JSON on exit")
    lv.add_argument("--max-seconds", type=float, help="close the window after this long")
    lv.add_argument("--display-faces", type=int, metavar="N",
                    help="draw at most N triangles: a bigger mesh is drawn through a coarser "
                         "stand-in while strokes and results use the whole mesh (default "
                         f"{tol.LIVE_DISPLAY_FACES}: about a tenth of a second a frame on a "
                         "software renderer; raise it on a GPU)")
    b = sub.add_parser("build-plugin", help="build the MeshLab filter plugin (CMake, g++, Qt5 "
                                            "headers) that 'import sketchdeform' loads")
    b.add_argument("--precision", choices=("double", "float"), default="double",
                   help="double: pymeshlab and MeshLab2025.07d (default); float: the default "
                        "MeshLab2025.07 download (needs --common-lib)")
    b.add_argument("--common-lib", help="libmeshlab-common.so to link (default for double: "
                                        "the pymeshlab wheel's)")
    b.add_argument("--qt-lib-dir", help="folder of the Qt5 libraries to link (default for "
                                        "double: the pymeshlab wheel's; else the system's)")
    mf = sub.add_parser("meshlab-filter", help="compute one filter call for the MeshLab plugin "
                                               "(run by the plugin inside the MeshLab GUI)")
    mf.add_argument("name", help="the filter's python name, e.g. apply_coord_sketch_bend")
    mf.add_argument("params", help="the filter's parameters, a JSON file")
    mf.add_argument("mesh", help="the input mesh, a .sdmesh file")
    mf.add_argument("result", help="where to write the result (.sdres)")
    sub.add_parser("meshlab-worker", help="compute the MeshLab plugin's filter calls, one JSON "
                                          "line each, until its input closes (started by the "
                                          "plugin inside the MeshLab GUI)")
    sub.add_parser("meshlab-edit-worker", help="compute MeshLab's Sketch Deform edit tool "
                                               "(strokes drawn on MeshLab's 3D view), one JSON "
                                               "line each, until its input closes (started by "
                                               "the tool)")
    sub.add_parser("sessions", help="list the sessions that ship with sketchdeform (use their "
                                    "names with apply, render, live)")
    d = sub.add_parser("demo", help="bend a leg of the pymeshlab cow from a recorded session")
    d.add_argument("-o", "--output", default="sketchdeform-demo",
                   help="folder for the demo's files (default: ./sketchdeform-demo)")
    return p


def _batch_arguments(p):
    p.add_argument("--jobs", "-j", type=int, default=1, metavar="N",
                   help="a batch's sessions on N local processes (default 1; 0: one per core)")
    p.add_argument("--dask", nargs="?", const="local", metavar="ADDRESS",
                   help="run a batch on Dask (pip install 'sketchdeform[dask]'): a LocalCluster "
                        "of --jobs workers, or the scheduler at ADDRESS; the workers need the "
                        "sessions, meshes and -o folder at the same paths")


def session_file(name: str) -> Path:
    """Path of a session shipped in ``strokes/``."""
    return Path(str(resources.files("sketchdeform.strokes") / name))


def packaged_sessions() -> dict:
    """name -> path of the sessions in ``strokes/``."""
    folder = Path(str(resources.files("sketchdeform.strokes")))
    return {p.name[:-len(".strokes.json")]: p for p in sorted(folder.glob("*.strokes.json"))}


def _session_arg(value: str):
    """A session argument: a file, a packaged session's name, or - (standard input, read into
    a temporary file so that relative mesh paths resolve from the current folder)."""
    if value == "-":
        import tempfile
        f = tempfile.NamedTemporaryFile("w", suffix=".strokes.json", dir=".", delete=False)
        import os

        from .session import MAX_SESSION_BYTES
        with f:
            text = sys.stdin.read(MAX_SESSION_BYTES + 1)
            if len(text) > MAX_SESSION_BYTES:
                f.close()
                os.unlink(f.name)
                raise SketchDeformError(f"-: more than {MAX_SESSION_BYTES} characters on "
                                        f"standard input, more than a session holds; give a "
                                        f"*.strokes.json session")
            f.write(text)
        _TEMPORARY.append(Path(f.name))
        return Path(f.name)
    p = Path(value)
    if not p.exists() and value in packaged_sessions():
        return packaged_sessions()[value]
    return p


_TEMPORARY: list = []


#: Where messages go (progress, what was written, warnings): standard error, always, so that
#: standard output holds only data (a mesh with -o -, a batch's table, the session list).
_LOG = None


def _log(message: str):
    print(message, file=_LOG or sys.stderr, flush=True)


def _sessions(args):
    from .session import read_session
    for name, path in packaged_sessions().items():
        s = read_session(path)
        ops = ", ".join(op.type for op in s.operations)
        print(f"{name:24s} {s.mesh:26s} {ops}{' + morph' if s.morph_operation is not None else ''}")


def _batch_or_one(args):
    """The sessions of a command: one (returned as the argument) or a batch (run here)."""
    from .batch import expand_sessions
    if args.session == ["-"]:
        return "-"
    paths, many = expand_sessions(args.session, packaged_sessions())
    if not many:
        return str(paths[0])
    if "-" in args.session:
        raise SketchDeformError("-: standard input is one session; give files for a batch")
    _run_batch(args, paths)
    return None


def _run_batch(args, paths):
    import time

    from .batch import (
        BatchItem,
        apply_task,
        default_jobs,
        render_task,
        run_batch,
        session_name,
        table,
        write_summary,
    )
    from .meshio import MESH_FORMATS
    out = Path(args.output)
    if out.exists() and not out.is_dir() or args.output == "-":
        raise SketchDeformError(f"-o {args.output}: a batch writes into a folder; give a "
                                f"folder (it is made if missing)")
    if args.jobs < 0:
        raise SketchDeformError(f"--jobs {args.jobs}: give a number of processes, 0 for one "
                                f"per core")
    jobs = args.jobs or default_jobs()
    mesh = args.mesh
    if mesh and not mesh.startswith("builtin:"):
        mesh = str(Path(mesh).resolve())          # the workers may run elsewhere
    if args.command == "apply":
        ext = "." + args.format.lower().lstrip(".")
        if ext not in MESH_FORMATS:
            raise SketchDeformError(f"--format {args.format}: not a mesh format; give one of "
                                    f"{', '.join(e[1:] for e in MESH_FORMATS)}")
        task, suffix, gif = apply_task, ext, False
    else:
        task, suffix, gif = render_task, "", args.gif
    items = [BatchItem(session_name(p), str(Path(p).resolve()),
                       str((out / f"{session_name(p)}{suffix}").resolve()), mesh, gif)
             for p in paths]
    _batch_not_inputs(items, mesh)                # run_batch makes the output folder
    if not args.dask:
        how = f"{jobs} process{'es' if jobs > 1 else ''}"
    elif args.dask == "local":
        how = f"Dask LocalCluster of {jobs} workers"
    else:
        how = f"Dask at {args.dask}"
    _log(f"{args.command}: {len(items)} sessions on {how}")

    def progress(k, n, r):
        _log(f"  [{k}/{n}] {r.name}: {r.status}{'' if r.status == 'ok' else ' (' + r.error + ')'}"
             f" {r.seconds:.2f} s")
    t = time.perf_counter()
    finished: list = []

    def counted(k, n, r):
        finished.append(r)
        progress(k, n, r)
    try:
        results = run_batch(task, items, jobs, args.dask, counted)
    except KeyboardInterrupt:
        ok = [r for r in finished if r.status == "ok"]
        rest = "" if len(ok) == len(items) else ", the others not"
        raise _Interrupted(f"{len(ok)} of {len(items)} sessions were written to {out}"
                           f"{rest}") from None
    seconds = time.perf_counter() - t
    print(table(results, seconds, how), flush=True)       # the batch's result: data
    write_summary(out / "batch.json", results, seconds, how)
    failed = [r for r in results if r.status != "ok"]
    if failed:
        raise SketchDeformError(f"{len(failed)} of {len(results)} sessions failed (see the "
                                f"table, and {out / 'batch.json'}); the others were written")


class _Interrupted(KeyboardInterrupt):
    """Ctrl-C in a batch: its argument says what was written."""


def _batch_not_inputs(items, mesh):
    """Refuse a batch, before any work, where an output would overwrite an input of any of
    its sessions (a session file, the mesh it names, ``--mesh``, a pymeshlab sample)."""
    from .errors import SessionError
    from .session import read_session
    inputs = [mesh] if mesh else []
    for it in items:
        inputs.append(it.session)
        if not mesh:
            try:
                inputs.append(read_session(it.session).mesh_path())
            except (SessionError, OSError):
                pass                          # that session's own row says what is wrong
    for it in items:
        try:
            _not_an_input(Path(it.output), *inputs)
        except SketchDeformError as e:
            raise SketchDeformError(f"session {it.name}: {e}; or give -o another "
                                    f"folder") from None


def _apply(args):
    from .meshio import check_output_path, read_session_mesh, save_result
    from .sketch import replay_mesh
    one = _batch_or_one(args)
    if one is None:
        return
    args.session = one
    if args.output == "-":
        return _apply_to_stdout(args)
    out = Path(args.output)
    path = _session_arg(args.session)
    _not_an_input(out, path, args.mesh)             # before any work
    check_output_path(out)
    _output_folder(out)
    session, mesh = read_session_mesh(path, args.mesh)
    if not args.mesh:
        _not_an_input(out, session.mesh_path())
    n = len(session.operations)
    V = mesh.V

    def progress(i, op):                            # long work says where it is
        if n > 1 or len(V) > 200_000:
            _log(f"  [{i + 1}/{n}] {op.type} ({len(V)} vertices)")
    notes: list = []                                # said once it worked: a failure is
    r = replay_mesh(V, mesh.F, session.operations, progress, notes.append)   # one line
    U, F = r.U, r.F
    save_result(out, mesh, U, F, r.origin)          # the input's vertices and attributes
    args.wrote = "\n".join([f"sketchdeform: {n}" for n in notes] + [
        f"wrote {getattr(args, 'shown_as', out)} ({len(U)} vertices, {len(F)} faces, "
        f"{len(session.operations)} operation(s))"])
    if not hasattr(args, "shown_as"):               # -o -: said once the data is out
        _log(args.wrote)


def _apply_to_stdout(args):
    """``apply -o -``: the mesh in ``--format`` on standard output, every message on standard
    error; nothing reaches standard output unless the whole mesh was written."""
    import tempfile

    from .meshio import MESH_FORMATS
    ext = "." + args.format.lower().lstrip(".")
    if ext not in MESH_FORMATS:
        raise SketchDeformError(f"--format {args.format}: not a mesh format; give one of "
                                f"{', '.join(e[1:] for e in MESH_FORMATS)}")
    global _LOG
    _LOG = sys.stderr
    with tempfile.TemporaryDirectory() as d:
        args.session = [args.session]
        args.output = str(Path(d) / f"result{ext}")
        args.shown_as = f"{ext[1:]} to standard output"
        _apply(args)
        data = Path(args.output).read_bytes()
    sys.stdout.buffer.write(data)
    sys.stdout.buffer.flush()
    _log(args.wrote)


def _output_folder(out: Path):
    """Refuse an output whose folder does not exist (a typo is not a folder to create)."""
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():
        raise SketchDeformError(f"-o {out}: the folder {str(folder)!r} does not exist; create "
                                f"it first or write somewhere else")


def _input_file(p):
    """The file an input names: ``builtin:NAME`` of a pymeshlab sample is that sample's file
    (pymeshlab's own copy, which no command may overwrite); other builtins have none."""
    if not p:
        return None
    if str(p).startswith("builtin:"):
        from .builtin_meshes import SAMPLES
        from .meshio import sample_mesh_dir
        name = str(p)[len("builtin:"):]
        return sample_mesh_dir() / SAMPLES[name] if name in SAMPLES else None
    return Path(p)


def _not_an_input(out: Path, *inputs):
    """Refuse an output that would overwrite an input (the session, the mesh, a sample)."""
    for p in inputs:
        p = _input_file(p)
        if p is None:
            continue
        same = out.resolve() == p.resolve() or (out.exists() and p.exists() and
                                                 out.samefile(p))
        if same:
            raise SketchDeformError(f"-o {out}: that is an input ({p}); write the result to "
                                    f"another file")


class _Written:
    """The files (and the folder) a command creates, removed again if it fails: a failed
    command leaves nothing behind (a file it replaced is not brought back)."""

    def __init__(self, folder: Path):
        self.folder, self.made = folder, not folder.exists()
        self.files: list = []

    def __enter__(self):
        self.folder.mkdir(parents=True, exist_ok=True)
        return self

    def add(self, path: Path) -> Path:
        if not path.exists():
            self.files.append(path)
        return path

    def __exit__(self, kind, value, tb):
        if kind is None:
            return False
        for p in self.files:
            p.unlink(missing_ok=True)
        if self.made:
            try:
                self.folder.rmdir()
            except OSError:
                pass
        return False


def _render(args):
    from .frames import frame_count, iter_frames
    from .meshio import load_session
    from .render import renderer_name
    from .views import frame_views, save_gif, save_png
    one = _batch_or_one(args)
    if one is None:
        return
    session, V, F = load_session(_session_arg(one), args.mesh)   # welding: internal
    if args.gif and session.morph_operation is None:    # before anything is written
        raise SketchDeformError("--gif: the session has no 'morph'; add "
                                '"morph": {"operation": 0, "frames": [0, 0.5, 1]}')
    out = Path(args.output)
    n = frame_count(session)
    _log(f"rendering {n} frame(s) with {renderer_name()}")
    morph: list = []
    cache: dict = {}
    with _Written(out) as written:              # a stroke that misses leaves no input.png
        for k, fr in enumerate(iter_frames(session, V, F), 1):
            views = frame_views(fr, cache)
            for name, img in views.items():
                save_png(img, written.add(out / f"{name}.png"))
            if fr.name.startswith("morph"):
                morph.append(views[fr.name])
            _log(f"  [{k}/{n}] {out / (fr.name + '.png')}")
        if args.gif:
            if not morph:
                raise SketchDeformError("--gif: the session has no 'morph'; add "
                                        '"morph": {"operation": 0, "frames": [0, 0.5, 1]}')
            save_gif(morph, written.add(out / "morph.gif"))
            _log(f"  {out / 'morph.gif'}")


def _live(args):
    from .camera import framing_camera
    from .controller import LiveController, controller_from_session
    from .live import run_live
    from .meshio import load_mesh, load_session
    out = Path(args.output)
    if not out.name.endswith(".json"):
        raise SketchDeformError(f"-o {args.output}: the live window saves a stroke session "
                                f"(JSON), not a mesh; give -o NAME.strokes.json (then "
                                f"'sketchdeform apply NAME.strokes.json -o MESH' writes the mesh)")
    _not_an_input(out, args.input if not args.input.endswith(".json") else None, args.mesh)
    if args.input.endswith(".json") or args.input in packaged_sessions():
        if args.camera:
            raise SketchDeformError("--camera: a session starts in its own camera; give a mesh "
                                    "to start in another view, or turn the view in the window")
        session, V, F = load_session(_session_arg(args.input), args.mesh)
        c = controller_from_session(session, V, F, args.output)
        if args.mesh:
            c.mesh = str(Path(args.mesh).resolve())
        elif session.path is not None and not session.mesh.startswith("builtin:"):
            c.mesh = session.mesh_path()
    else:
        V, F = load_mesh(args.input)
        w, h = args.size
        if not (16 <= w <= MAX_WINDOW_PX and 16 <= h <= MAX_WINDOW_PX):
            raise SketchDeformError(f"--size: give a window from 16 x 16 to {MAX_WINDOW_PX} x "
                                    f"{MAX_WINDOW_PX} pixels, got {w} x {h}")
        camera = _camera_file(args.camera, (w, h)) if args.camera else framing_camera(V, w, h)
        c = LiveController(V, F, args.input, camera, args.output)
    run_live(c, args.screenshots, args.dump_vertices, args.stats, args.max_seconds,
             args.display_faces)


def _camera_file(path, size):
    """The camera in a JSON file (any form of the session format's ``camera``)."""
    import json

    from .errors import SessionError
    from .operations import parse_camera
    try:
        from .session import read_text_file
        data = json.loads(read_text_file(path, "camera", 16 * 1024 * 1024))
    except json.JSONDecodeError as e:
        raise SketchDeformError(f"--camera {path}: not JSON ({e.msg} at line {e.lineno}); "
                                f"give a camera JSON file") from None
    try:
        return parse_camera(data, "--camera", size=size)
    except SessionError as e:
        raise SketchDeformError(f"{e} (in {path})") from None


def _build_plugin(args):
    from .meshlab import build
    build(args.precision, args.common_lib, args.qt_lib_dir)


def _meshlab_filter(args):
    from .meshlab import run_external
    run_external(args.name, args.params, args.mesh, args.result)


def _meshlab_worker(args):
    from .meshlab import serve_worker
    serve_worker()


def _meshlab_edit_worker(args):
    from .meshlab_edit import serve
    serve()


def _demo(args):
    from .meshio import read_session_mesh, save_result
    from .sketch import replay
    path = session_file(DEMO_SESSION)
    session, mesh = read_session_mesh(path)
    V = mesh.V
    U, F = replay(V, mesh.F, session.operations)            # the demo's bend does not refine
    out = Path(args.output)
    from .optional import require
    require("moderngl", "the demo's picture")      # before anything is written
    require("PIL", "the demo's picture")
    from .views import before_after_png
    with _Written(out) as files:
        save_result(files.add(out / "cow_input.ply"), mesh, V, F)
        save_result(files.add(out / "cow_bent.ply"), mesh, U, F)
        before_after_png(V, U, F, session.operations[0],
                         files.add(out / "cow_before_after.png"))
    written = ["cow_input.ply", "cow_bent.ply", "cow_before_after.png"]
    moved = int((U != V).any(axis=1).sum())
    print(f"sketchdeform demo: bent the cow's front leg from {path.name} "
          f"({moved} of {len(V)} vertices moved)")
    for w in written:
        print(f"  {out / w}")


class _Signalled(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the process is, so that a write in progress cleans up
    as after Ctrl-C: the user's file stays as it was and no temporary file is left."""


#: The signal that stopped this command (SIGTERM or SIGHUP), for its exit status.
_SIGNAL: int | None = None


def _signals_raise(command: str) -> dict:
    """SIGTERM and SIGHUP raise :class:`_Signalled` in the commands that write files (the live
    window saves on them itself; the MeshLab workers end with MeshLab), and Ctrl-C its
    KeyboardInterrupt, each where the process is or, inside ``files.held_interrupts``, when
    that section ends. A handler set by whoever embeds ``main`` is kept. Returns the handlers
    replaced, for ``main`` to put back."""
    import signal
    if command in ("live", "meshlab-worker", "meshlab-edit-worker"):
        return {}

    from .files import interrupt

    def stop(signum, frame):
        global _SIGNAL
        _SIGNAL = signum
        interrupt(_Signalled(signal.Signals(signum).name))

    def ctrl_c(signum, frame):
        interrupt(KeyboardInterrupt())
    replaced = {}
    for sig, handler, default in ((signal.SIGTERM, stop, signal.SIG_DFL),
                                  (signal.SIGHUP, stop, signal.SIG_DFL),
                                  (signal.SIGINT, ctrl_c, signal.default_int_handler)):
        try:
            if signal.getsignal(sig) is default:
                replaced[sig] = signal.signal(sig, handler)
        except ValueError:                        # not the main thread: nothing to set
            break
    return replaced


def _stopped(e: KeyboardInterrupt) -> int:
    """One line and the exit status for Ctrl-C (130) or SIGTERM / SIGHUP (128 + it)."""
    what = e.args[0] if isinstance(e, _Interrupted) and e.args else "nothing was written"
    if _SIGNAL is not None:
        import signal
        if not isinstance(e, _Interrupted):
            what = "a file being written was left as it was"
        print(f"sketchdeform: stopped by {signal.Signals(_SIGNAL).name} ({what})",
              file=sys.stderr)
        return 128 + _SIGNAL
    print(f"sketchdeform: interrupted ({what})", file=sys.stderr)
    return 130


def main(argv=None) -> int:
    global _SIGNAL
    args = _parser().parse_args(argv)
    _SIGNAL = None
    replaced = _signals_raise(args.command)
    try:
        {"apply": _apply, "render": _render, "demo": _demo, "live": _live,
         "sessions": _sessions, "build-plugin": _build_plugin,
         "meshlab-filter": _meshlab_filter, "meshlab-worker": _meshlab_worker,
         "meshlab-edit-worker": _meshlab_edit_worker}[args.command](args)
    except SketchDeformError as e:
        print(f"sketchdeform: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the reader of standard output went away (| head): one line, and no second error
        # when Python flushes the closed stream at exit
        import os
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        print("sketchdeform: error: standard output was closed before everything was "
              "written (a pipe whose reader stopped)", file=sys.stderr)
        return 2
    except OSError as e:
        from .errors import os_error_hint
        where = f" {e.filename}:" if getattr(e, "filename", None) else ""
        print(f"sketchdeform: error:{where} {e.strerror or e}; {os_error_hint(e.errno)}",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        return _stopped(e)
    except ImportError as e:
        # a signal or Ctrl-C while a compiled module (pymeshlab's) initialises: pybind11
        # turns the interrupt into "ImportError: initialization failed"
        cause = e.__cause__ or e.__context__
        if not isinstance(cause, KeyboardInterrupt):
            raise
        return _stopped(cause)
    finally:
        global _LOG
        _LOG = None
        for t in _TEMPORARY:
            t.unlink(missing_ok=True)
        _TEMPORARY.clear()
        import signal
        for sig, handler in replaced.items():
            signal.signal(sig, handler)
    return 0


if __name__ == "__main__":
    sys.exit(main())
