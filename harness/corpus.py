"""Artist edits on real characters: the corpus the real-character tests and
``bench/bench_corpus.py`` run (issue: edits on real characters).

Each edit is what a user does in the live window: a camera that frames the character, a
reference stroke drawn along a part and a target stroke for where it should go (screen
pixels, 800 x 600), and what must hold afterwards: screen points on parts the stroke does not
run over (other limbs, the torso, the head) whose vertex must stay bitwise, and screen points
on the part drawn over whose vertex must move. The meshes are ``../shared/meshes`` (not
shipped: :func:`available` says which are here) and the samples pymeshlab ships (``builtin:``).

:func:`evaluate` runs one edit and measures it: faces through faces and folded faces added,
volume change, how far the tip lands from where the target puts it (in percent of the
reference curve's length), and the same for Open3D's ARAP given the same fixed part (the
static vertices) and the same tip (the part past the end, where the target puts it).
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

_SHARED = Path(__file__).resolve().parents[1].parent / "shared"
SHARED_MESHES = Path(os.environ.get("SKETCHDEFORM_SHARED", _SHARED)) / "meshes"


@dataclass(frozen=True)
class View:
    eye: tuple
    target: tuple
    up: tuple = (0.0, 1.0, 0.0)
    fov: float = 30.0

    def camera(self):
        from sketchdeform.camera import Camera
        return Camera.look_at(800, 600, self.eye, self.target, self.up, self.fov)


@dataclass(frozen=True)
class Edit:
    """One edit: ``mesh`` (a file name in ``../shared/meshes`` or ``builtin:NAME``), the view,
    the strokes (screen points), the points that must stay or move, the issue's classes it
    exercises (1 other parts dragged, 2 components left behind, 3 joints, 4 shapes followed,
    5 a stroke started on the body)
    and, where it still fails, what is wrong (``known``)."""

    name: str
    mesh: str
    view: View
    reference: tuple
    target: tuple
    stay: tuple = ()
    move: tuple = ()
    what: str = ""
    classes: tuple = field(default=())
    known: str = ""           # a known failure, what is wrong (the test expects it to fail)

    def path(self) -> str:
        return self.mesh if self.mesh.startswith("builtin:") else str(SHARED_MESHES / self.mesh)


OGRE = View((0, 16, 70), (0, 16, 0))
OGRE_SIDE = View((70, 16, 0), (0, 16, 0))
BEAST = View((0, 125, 600), (0, 125, 0))
ARMADILLO = View((0, 0, 2.2), (0, 0, 0))
HORSE = View((0.4, 0, 0), (0, 0, 0), (0, 0, 1))
COW = View((2.2, -0.05, 0), (0, -0.05, 0), fov=40)

#: The edits (screen points of 800 x 600 views; ``docs/images/corpus_*.png`` show them).
EDITS = (
    Edit("ogre_arm_raise", "ogre.obj", OGRE, ((290, 200), (240, 260), (200, 300), (160, 345)),
         ((290, 200), (230, 180), (170, 160), (110, 150)),
         stay=((400, 300), (360, 520), (600, 330), (400, 100)), move=((165, 340),),
         what="the right arm raised from the shoulder", classes=(1, 3)),
    Edit("ogre_arm_lower", "ogre.obj", OGRE, ((505, 195), (560, 260), (600, 300), (640, 350)),
         ((505, 195), (525, 260), (535, 320), (540, 390)),
         stay=((400, 300), (440, 520), (170, 330), (400, 100)), move=((635, 345),),
         what="the left arm lowered to the side", classes=(1, 3)),
    Edit("ogre_forearm_up", "ogre.obj", OGRE, ((555, 268), (600, 310), (640, 355)),
         ((555, 268), (600, 245), (640, 215)),
         stay=((400, 300), (500, 200), (170, 330)), move=((640, 350),),
         what="the left forearm raised at the elbow", classes=(3,)),
    Edit("ogre_hand_down", "ogre.obj", OGRE, ((605, 318), (630, 343), (652, 372)),
         ((605, 318), (618, 350), (618, 388)),
         stay=((400, 300), (540, 260), (440, 500)), move=((650, 370),),
         what="the left hand bent down at the wrist", classes=(1, 3)),
    Edit("ogre_head_tilt", "ogre.obj", OGRE, ((400, 150), (400, 100), (400, 50)),
         ((400, 150), (415, 100), (445, 60)),
         stay=((400, 300), (300, 200), (500, 200)), move=((400, 60), (385, 85)),
         what="the head tilted (eyes and teeth are components of their own)", classes=(1, 2)),
    Edit("ogre_leg_out", "ogre.obj", OGRE, ((440, 440), (450, 500), (455, 550)),
         ((440, 440), (480, 490), (520, 520)),
         stay=((400, 300), (355, 520), (400, 420)), move=((455, 545),),
         what="the left leg swung out (under the loincloth)", classes=(1,)),
    Edit("ogre_forearm_forward", "ogre.obj", OGRE_SIDE, ((410, 285), (390, 320), (365, 360)),
         ((410, 285), (370, 292), (330, 285)),
         stay=((400, 100), (420, 470), (460, 250)), move=((362, 362),),
         what="a forearm brought forwards, seen from the side", classes=(3,)),
    Edit("beast_arm_raise", "beast.obj", BEAST, ((300, 160), (220, 190), (170, 210), (120, 232)),
         ((300, 160), (240, 120), (200, 90), (170, 60)),
         stay=((400, 250), (330, 420), (600, 200), (400, 70)), move=((125, 232),),
         what="the right arm raised", classes=(1, 3)),
    Edit("beast_forearm_up", "beast.obj", BEAST, ((590, 190), (640, 210), (680, 240)),
         ((590, 190), (630, 160), (655, 120)),
         stay=((400, 250), (500, 160), (200, 200)), move=((675, 238),),
         what="the left forearm raised at the elbow", classes=(3,)),
    Edit("beast_hand_down", "beast.obj", BEAST, ((615, 212), (650, 225), (685, 245)),
         ((615, 212), (640, 250), (648, 290)),
         stay=((400, 250), (540, 180), (470, 450)), move=((680, 243),),
         what="the left hand bent down", classes=(1, 3)),
    Edit("beast_leg_out", "beast.obj", BEAST, ((335, 330), (315, 420), (300, 510)),
         ((335, 330), (275, 400), (215, 445)),
         stay=((400, 200), (470, 420), (150, 220)), move=((300, 505),),
         what="the right leg swung out", classes=(1, 3)),
    Edit("beast_head_tilt", "beast.obj", BEAST, ((400, 125), (400, 85), (400, 50)),
         ((400, 125), (420, 88), (450, 60)),
         stay=((400, 250), (300, 160), (500, 160)), move=((400, 55),),
         what="the head tilted", classes=(1,)),
    Edit("beast_arm_curl", "beast.obj", BEAST, ((300, 160), (220, 190), (170, 210), (120, 232)),
         ((300, 160), (230, 150), (180, 120), (170, 80), (200, 50), (240, 60)),
         stay=((400, 250), (330, 420), (600, 200)), move=((125, 232),),
         what="the right arm curled up into a U", classes=(4,)),
    Edit("armadillo_arm_lower", "armadillo.obj", ARMADILLO,
         ((265, 225), (225, 190), (200, 125)), ((265, 225), (205, 250), (150, 300)),
         stay=((400, 300), (320, 480), (560, 180), (400, 180)), move=((200, 130),),
         what="the right arm lowered", classes=(1, 3)),
    Edit("armadillo_arm_out", "armadillo.obj", ARMADILLO,
         ((535, 225), (578, 180), (598, 118)), ((535, 225), (600, 220), (665, 205)),
         stay=((400, 300), (480, 480), (230, 170)), move=((598, 125),),
         what="the left arm stretched out", classes=(1, 3)),
    Edit("armadillo_ear_droop", "armadillo.obj", ARMADILLO,
         ((345, 125), (330, 95), (318, 72)), ((345, 125), (312, 112), (282, 112)),
         stay=((400, 200), (455, 80), (400, 300)), move=((320, 75),),
         what="the right ear drooped", classes=(3,)),
    Edit("armadillo_leg_out", "armadillo.obj", ARMADILLO,
         ((318, 385), (305, 470), (300, 545)), ((318, 385), (265, 455), (225, 505)),
         stay=((400, 250), (490, 480), (400, 330)), move=((304, 540),),
         what="the right leg swung out", classes=(1, 3)),
    Edit("horse_front_leg_lift", "horse.ply", HORSE, ((492, 345), (492, 425), (505, 500)),
         ((492, 345), (530, 410), (580, 430)),
         stay=((350, 260), (200, 450), (590, 150), (440, 505)), move=((500, 470),),
         what="a front leg lifted forwards (the far one: the stroke starts on the body)",
         classes=(1, 3)),
    Edit("horse_neck_raise", "horse.ply", HORSE, ((480, 230), (545, 170), (600, 130)),
         ((480, 230), (520, 150), (540, 80)),
         stay=((350, 260), (200, 450), (498, 458)), move=((600, 135),),
         what="the neck raised", classes=(1, 3)),
    Edit("horse_hind_leg_back", "horse.ply", HORSE, ((210, 345), (200, 430), (205, 512)),
         ((210, 345), (165, 415), (115, 450)),
         stay=((350, 260), (498, 458), (590, 150)), move=((202, 430),),
         what="a hind leg swung back (the far one: the stroke starts on the body)",
         classes=(1, 3)),
    Edit("cow_front_leg", "builtin:cow", COW, ((325, 418), (323, 470), (320, 516)),
         ((325, 418), (300, 470), (260, 490)),
         stay=((450, 300), (660, 474), (150, 200)), move=((318, 510),),
         what="a front leg bent forwards", classes=(3,)),
    Edit("cow_hind_leg", "builtin:cow", COW, ((652, 425), (655, 470), (660, 518)),
         ((652, 425), (690, 470), (732, 488)),
         stay=((450, 300), (320, 470), (150, 200)), move=((660, 515),),
         what="a hind leg swung back", classes=(1, 3)),
    Edit("cow_hind_leg_from_rump", "builtin:cow", COW,
         ((645, 340), (650, 400), (655, 460), (660, 518)),
         ((645, 340), (670, 400), (710, 450), (750, 480)),
         stay=((450, 300), (320, 470), (150, 200)), move=((660, 515),),
         what="a hind leg swung back, the stroke started on the rump", classes=(1, 3, 5)),
    Edit("cow_tail_swing", "builtin:cow", COW, ((690, 300), (700, 350), (712, 395)),
         ((690, 300), (730, 330), (770, 340)),
         stay=((450, 300), (660, 474), (150, 200)), move=((712, 392),),
         what="the tail swung out", classes=(1,)),
    Edit("cow_neck_lower", "builtin:cow", COW, ((280, 235), (200, 205), (120, 190)),
         ((280, 235), (215, 265), (160, 320)),
         stay=((450, 300), (660, 474), (320, 470)), move=((110, 190),),
         what="the head lowered to graze", classes=(1, 3)),
    Edit("bunny_ear_droop", "builtin:bunny",
         View((0.3118795, 0.2411075, 1.9075685), (0.3118795, 0.2411075, 0.3075685)),
         ((303, 150), (355, 130), (405, 110)), ((303, 150), (350, 162), (392, 192)),
         stay=((400, 350), (250, 140), (600, 430)), move=((400, 112),),
         what="the near ear drooped", classes=(3,)),
)


def available(edit: Edit) -> bool:
    """True where the edit's mesh is on this machine."""
    return edit.mesh.startswith("builtin:") or (SHARED_MESHES / edit.mesh).is_file()


_MESHES: dict = {}


def mesh_of(edit: Edit):
    """(V, F) of the edit's mesh, read once per process."""
    from sketchdeform.meshio import load_mesh
    if edit.mesh not in _MESHES:
        _MESHES[edit.mesh] = load_mesh(edit.path())
    return _MESHES[edit.mesh]


def picked(V, F, camera, points) -> np.ndarray:
    """The vertex under each screen point (the nearest corner of the first face hit; -1 on a
    miss)."""
    from sketchdeform.raycast import first_hits
    P = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    t, face = first_hits(V, F, camera, P)
    out = np.full(len(P), -1, dtype=np.int64)
    O, D = camera.rays(P)
    for i in np.flatnonzero(face >= 0):
        X = O[i] + t[i] * D[i]
        corners = F[face[i]]
        out[i] = corners[np.argmin(np.linalg.norm(V[corners] - X, axis=1))]
    return out


@dataclass
class Measured:
    """What :func:`evaluate` measured for one deformation (ours or a peer's)."""

    new_intersecting: int
    new_folded: int
    volume_change: float
    tip_error: float          # percent of the reference curve's length
    seconds: float

    def row(self) -> list:
        return [self.new_intersecting, self.new_folded, f"{100 * self.volume_change:+.1f}",
                f"{self.tip_error:.1f}", f"{self.seconds:.2f}"]


def _tip_set(pre):
    """The tip's vertices: the part beyond the end cut, else the region's last 5 % of s."""
    r = pre.region
    if len(r.rigid):
        return r.rigid
    reg = r.region
    return reg[pre.s >= 0.95 * pre.s.max()]


def evaluate(edit: Edit, peer: bool = True, measure: bool = True):
    """Run ``edit``; returns (U, ours, arap or None, details). ``details`` holds the picked
    stay/move vertices and whether they held; ``measure`` False skips the quality numbers
    (ours is then None) and the peer."""
    from sketchdeform.polyline import length
    from sketchdeform.sketch import sketch_bend_precomputation
    V, F = mesh_of(edit)
    F = np.asarray(F)
    cam = edit.view.camera()
    t0 = time.perf_counter()
    pre = sketch_bend_precomputation(V, F, cam, np.asarray(edit.reference, float))
    U = pre.solve(np.asarray(edit.target, float))
    seconds = time.perf_counter() - t0
    stay = picked(V, F, cam, edit.stay)
    move = picked(V, F, cam, edit.move)
    L = length(pre.C)
    details = {"stay": stay, "move": move,
               "stayed": [bool(i < 0 or np.array_equal(U[i], V[i])) for i in stay],
               "moved": [bool(i < 0 or np.linalg.norm(U[i] - V[i]) > 0.01 * L) for i in move],
               "region": len(pre.region.region), "rigid": len(pre.region.rigid)}
    if not measure:
        return U, None, None, details
    ours, arap, error = bend_numbers(V, F, cam, edit.reference, edit.target, U, F, seconds,
                                     peer, static=pre.region.static)
    if error:
        details["arap_error"] = error
    return U, ours, arap, details


def bend_numbers(V, F, camera, reference, target, U, FU=None, seconds=0.0, peer=True,
                 static=None, partition=(), turning_offset=None):
    """The numbers of a bend of (V, F) through ``camera`` from the ``reference`` to the
    ``target`` stroke (screen points) whose result is (U, FU) (FU: F unless refined), and the
    same for Open3D's ARAP given the same fixed part (``static``, the bend's static vertices;
    computed here when None) and the same tip where the target puts it (eq. 6 unsmoothed,
    with the bend's cut lines ``partition`` and ``turning_offset``).

    Returns (ours: Measured, arap: Measured or None, error: str or None): arap is None without
    ``peer`` or where Open3D's solve fails (``error`` then says how).
    """
    from sketchdeform.polyline import length
    from sketchdeform.quality import (
        folded_faces,
        folds_added,
        self_intersecting_faces,
        volume,
    )
    from sketchdeform.sketch import sketch_bend_precomputation
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    FU = F if FU is None else np.asarray(FU)
    ref, tgt = np.asarray(reference, float), np.asarray(target, float)
    raw = sketch_bend_precomputation(V, F, camera, ref, smooth=False,
                                     partition=partition or None)
    R = raw.solve(tgt, turning_offset)
    tip = _tip_set(raw)
    L = length(raw.C)
    v0 = volume(V, F)
    si0 = int(self_intersecting_faces(V, F).sum())

    def numbers(W, FW, secs):
        folds = int(folds_added(V, W[:len(V)], F).sum()) if FW is F else \
            max(0, int(folded_faces(W, FW).sum()) - int(folded_faces(V, F).sum()))
        return Measured(max(0, int(self_intersecting_faces(W, FW).sum()) - si0), folds,
                        volume(W, FW) / v0 - 1.0,
                        100.0 * float(np.linalg.norm(W[tip].mean(0) - R[tip].mean(0))) / L,
                        secs)

    ours = numbers(np.asarray(U, dtype=np.float64), FU, seconds)
    if not peer:
        return ours, None, None
    fixed = raw.region.static if static is None else static
    try:
        W, secs = _arap(V, F, fixed, tip, R[tip])
    except ImportError:                  # an install without the [live] extra
        return ours, None, "Open3D is not installed (pip install 'sketchdeform[live]')"
    except RuntimeError as e:            # Open3D's ARAP fails on some artists' meshes
        return ours, None, str(e).splitlines()[0][:120]
    return ours, numbers(W, F, secs), None


def _arap(V, F, static, handle, positions, iterations=10):
    """Open3D's ARAP with the static part fixed and the handle at ``positions`` (raises
    RuntimeError where Open3D's solve fails: "something went wrong with updating R" on a
    mesh with degenerate faces, as the ogre's)."""
    import open3d as o3d
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(V),
                                     o3d.utility.Vector3iVector(np.asarray(F, np.int32)))
    ids = np.concatenate([static, handle]).astype(np.int32)
    pos = np.vstack([V[static], positions])
    t = time.perf_counter()
    out = mesh.deform_as_rigid_as_possible(o3d.utility.IntVector(ids),
                                           o3d.utility.Vector3dVector(pos), iterations)
    secs = time.perf_counter() - t
    return np.asarray(out.vertices), secs


def frame_numbers(frame, peer=True):
    """:func:`bend_numbers` of one operation frame (``sketchdeform.frames.Frame``) when it
    shows a bend (that bend, on the mesh before it), else None."""
    op = frame.op
    if getattr(op, "type", "") != "bend" or frame.before is None:
        return None
    Fb = frame.F_before if frame.F_before is not None else frame.F
    return bend_numbers(frame.before, Fb, op.camera, op.reference, op.target, frame.U, frame.F,
                        peer=peer, partition=op.partition, turning_offset=op.turning_offset)


def report_entries(got) -> dict:
    """The harness report's entries for :func:`bend_numbers`' result (empty for None)."""
    if got is None:
        return {}
    ours, arap, error = got
    out = {"tip": f"{ours.tip_error:.1f} % of the stroke from where the target puts it"}
    if arap is not None:
        out["ARAP (same fixed part and tip)"] = (
            f"{arap.new_intersecting} faces through faces and {arap.new_folded} folded "
            f"added, volume {100 * arap.volume_change:+.1f} %, tip {arap.tip_error:.1f} %")
    elif error:
        out["ARAP (same fixed part and tip)"] = f"failed: {error}"
    return out
