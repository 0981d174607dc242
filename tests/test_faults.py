"""The fault-injection suite (issue: reliability at the edges): real faults, each asserting
that no file of the user changed and that the process ended with one line.

``python -m pytest -m faults tests`` runs it: this file (full disks on a real tmpfs) and the
fault tests marked ``faults`` elsewhere, where their fixtures live: writes cut short by a file
size limit and signals during saves (``test_reliability``), a killed X server and signals
to the live window (``test_live_window``), hostile ``.mlx`` scripts
(``test_meshlab_plugin``), hostile corpora, FIFOs, devices and endless input
(``test_reliability``). The hypothesis suite beside it is ``test_properties``.

A tmpfs needs root (``mount``); elsewhere these tests skip, saying so. Each mounts its own
small file system in its temporary folder, fills it to a few kilobytes, and unmounts it."""
import hashlib
import shutil
import subprocess
import sys

import pytest

from helpers import STROKES

pytestmark = pytest.mark.faults

OLD = b"the user's file, as it was\n" * 400          # 10.8 kB


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "sketchdeform.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


def digest(p):
    return hashlib.sha256(open(p, "rb").read()).hexdigest()


def one_line_exit_2(r, *words):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("sketchdeform: error")]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def full_disk(tmp_path):
    """A 256 kB tmpfs at ``tmp_path/disk``: ``fill(*names)`` writes the user's old files
    there, then a filler that leaves no block free, and gives the old files' digests."""
    disk = tmp_path / "disk"
    disk.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(disk)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.strip() or 'not root'}); the "
                    f"file size limit tests in test_reliability cover full disks without it")

    def fill(*names):
        for name in names:
            (disk / name).parent.mkdir(parents=True, exist_ok=True)
            (disk / name).write_bytes(OLD)
        (disk / "filler").write_bytes(b"\0" * shutil.disk_usage(disk).free)
        return {name: digest(disk / name) for name in names}
    try:
        yield disk, fill
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)


def listing(disk):
    return sorted(str(p.relative_to(disk)) for p in disk.rglob("*"))


@pytest.mark.parametrize("ext", [".ply", ".obj", ".off", ".stl", ".dae", ".x3d", ".wrl"])
def test_apply_onto_a_full_disk_keeps_the_old_file(full_disk, ext):
    """Every format ``apply`` writes, onto a disk that fills up while it writes: one line
    naming the file, exit 2, the file that was there bitwise, no temporary left."""
    disk, fill = full_disk
    before = fill(f"bent{ext}")
    files = listing(disk)
    one_line_exit_2(run("apply", "cow_leg", "-o", disk / f"bent{ext}"), str(disk / f"bent{ext}"))
    assert digest(disk / f"bent{ext}") == before[f"bent{ext}"]
    assert listing(disk) == files


def test_a_refined_obj_onto_a_full_disk_keeps_the_old_file(full_disk, tmp_path):
    """The refined OBJ's own writer (the input's lines, the split polygons replaced)."""
    disk, fill = full_disk
    mesh = tmp_path / "tube.obj"
    src = STROKES / "cylinder_coarse_refine.strokes.json"
    from sketchdeform.meshio import read_mesh, save_mesh
    m = read_mesh("builtin:cylinder_coarse")
    save_mesh(mesh, m.V, m.F)
    before = fill("bent.obj")
    one_line_exit_2(run("apply", src, "--mesh", mesh, "-o", disk / "bent.obj"),
                    str(disk / "bent.obj"), "disk is full")
    assert digest(disk / "bent.obj") == before["bent.obj"]
    assert listing(disk) == ["bent.obj", "filler"]


def test_render_onto_a_full_disk_names_the_frame_and_leaves_what_was_there(full_disk):
    """Frames and a GIF onto a full disk: one line naming the picture and the fix, the
    picture that was there before unchanged, nothing else left in the folder."""
    disk, fill = full_disk
    before = fill("frames/0_input.png")
    line = one_line_exit_2(run("render", "cow_leg", "-o", disk / "frames"), "disk is full")
    assert str(disk / "frames") in line and ".png" in line
    assert digest(disk / "frames" / "0_input.png") == before["frames/0_input.png"]
    assert listing(disk) == ["filler", "frames", "frames/0_input.png"]


def test_a_batch_onto_a_full_disk_is_a_row_per_session_and_keeps_the_old_results(full_disk,
                                                                                 tmp_path):
    """A batch whose output folder fills up: each session that could not be written is its
    row of the table with the reason, the one error line names what could not be written
    (here the batch's own batch.json), exit 2, and the results that were there stay."""
    disk, fill = full_disk
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    for n in ("cow_leg", "cow_neck_twist"):
        shutil.copy(STROKES / f"{n}.strokes.json", corpus)
    before = fill("out/cow_leg.ply", "out/cow_neck_twist.ply")
    r = run("apply", corpus, "-o", disk / "out")
    one_line_exit_2(r, "disk is full")
    rows = [line for line in r.stdout.splitlines() if line.startswith(("cow_leg", "cow_neck"))]
    assert len(rows) == 2 and all("error" in row and "disk is full" in row for row in rows)
    for name, d in before.items():
        assert digest(disk / name) == d
    assert listing(disk) == ["filler", "out", "out/cow_leg.ply", "out/cow_neck_twist.ply"]


def test_a_session_saved_onto_a_full_disk_keeps_the_old_one(full_disk, tmp_path):
    """A stroke session written by the numpy API's session writer (what the live window and
    the edit tool save with) onto a full disk: one error naming the file, the old session
    bitwise."""
    disk, fill = full_disk
    from sketchdeform.errors import SketchDeformError
    from sketchdeform.session import read_session, write_session
    s = read_session(STROKES / "cow_leg.strokes.json")
    before = fill("my.strokes.json")
    with pytest.raises((SketchDeformError, OSError)) as e:
        write_session(s, disk / "my.strokes.json")
    assert "my.strokes.json" in str(e.value)
    assert digest(disk / "my.strokes.json") == before["my.strokes.json"]
    assert listing(disk) == ["filler", "my.strokes.json"]


def test_an_interrupt_while_the_temporary_file_is_made_leaves_none(tmp_path, monkeypatch):
    """The race the signal tests hit now and then, made certain: SIGTERM's handler runs the
    moment ``mkstemp`` has made the file, before the writer knows its name (the signal may
    be taken by any thread, so masking it on the main one did not do). The interrupt waits
    for the end of the held section, and the cleanup removes the file; the old file stays."""
    import tempfile

    from sketchdeform import files
    old = tmp_path / "out.ply"
    old.write_bytes(OLD)
    real = tempfile.mkstemp

    def mkstemp_then_signal(*a, **k):
        made = real(*a, **k)
        files.interrupt(KeyboardInterrupt("SIGTERM"))    # what the CLI's handler calls
        return made
    monkeypatch.setattr(tempfile, "mkstemp", mkstemp_then_signal)
    with pytest.raises(KeyboardInterrupt):
        files.write_bytes(old, b"new")
    assert old.read_bytes() == OLD
    assert [p.name for p in tmp_path.iterdir()] == ["out.ply"]
    with pytest.raises(KeyboardInterrupt):                # outside a held section: at once
        files.interrupt(KeyboardInterrupt())
