"""Regenerate the recorded sessions in this folder (a record of how they were drawn).

The strokes are sampled every ~3 px along hand-placed paths, rounded to whole pixels, the
way mouse events arrive. Run: python strokes/make_sessions.py
"""
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent


def path(*pts, step=3.0):
    """Whole-pixel samples about ``step`` px apart along line segments and arcs.

    Each item is (x, y) or ("arc", cx, cy, r, a0_deg, a1_deg)."""
    out = []
    for p in pts:
        if p[0] == "arc":
            _, cx, cy, r, a0, a1 = p
            n = max(2, int(abs(np.radians(a1 - a0)) * r / step))
            a = np.radians(np.linspace(a0, a1, n))
            seg = np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])
        else:
            seg = np.array([p], float)
        if out:
            a, b = out[-1][-1], seg[0]
            n = max(1, int(np.hypot(*(b - a)) / step))
            out.append(a + (b - a) * np.linspace(0, 1, n + 1)[1:, None])
        out.append(seg)
    P = np.vstack(out)
    P = np.round(P).astype(int)
    keep = np.concatenate([[True], np.any(np.diff(P, axis=0) != 0, axis=1)])
    return P[keep].tolist()


def write(name, mesh, camera, operations, morph=None):
    d = {"format": "sketchdeform-strokes", "version": 1, "mesh": mesh, "camera": camera,
         "operations": operations}
    if morph:
        d["morph"] = morph
    text = json.dumps(d, indent=1)
    (HERE / f"{name}.strokes.json").write_text(text + "\n")


cow_cam = {"width": 800, "height": 600, "eye": [2.2, -0.05, 0.0], "target": [0.0, -0.05, 0.0],
           "up": [0.0, 1.0, 0.0], "fov_y": 40.0}
write("cow_leg", "builtin:cow", cow_cam, [
    {"type": "bend",
     "reference": path((325, 418), (323, 470), (320, 516)),
     "target": path((325, 418), ("arc", 245, 418, 80, 0, 60), (260, 490))}],
    morph={"operation": 0, "frames": [0.0, 0.25, 0.5, 0.75, 1.0]})

cyl_cam = {"width": 600, "height": 600, "eye": [0.0, 0.5, 3.0], "target": [0.0, 0.5, 0.0],
           "up": [0.0, 1.0, 0.0], "fov_y": 30.0}
write("cylinder_letter_j", "builtin:cylinder", cyl_cam, [
    {"type": "bend",
     "reference": path((300, 128), (300, 300), (300, 500)),
     "target": path((300, 128), (300, 310), ("arc", 240, 310, 60, 0, 180))}],
    morph={"operation": 0, "frames": [0.0, 0.5, 1.0]})

bunny_cam = {"width": 800, "height": 600, "eye": [0.3118795, 0.2411075, 1.9075685],
             "target": [0.3118795, 0.2411075, 0.3075685], "up": [0.0, 1.0, 0.0], "fov_y": 30.0}
write("bunny_ear", "builtin:bunny", bunny_cam, [
    {"type": "bend",
     "reference": path((303, 150), (350, 128), (408, 108)),
     "target": path((303, 150), ("arc", 303, 50, 100, 90, 10))}])

write("cow_neck_twist", "builtin:cow", cow_cam, [
    {"type": "twist", "reference": path((275, 235), (230, 205), (190, 190)), "angle": 60.0}])

write("cylinder_s_curve", "builtin:cylinder", cyl_cam, [
    {"type": "bend",
     "reference": path((300, 470), (300, 300), (300, 128)),
     "target": path((300, 470), (345, 140)),
     "turning_offset": [[0.0, 0.0], [0.25, 0.27], [0.5, 0.5], [0.75, 0.73], [1.0, 1.0]]}])

write("cylinder_inflate", "builtin:cylinder", cyl_cam, [
    {"type": "scale", "reference": path((300, 470), (300, 128)),
     "profile": [[0.0, 1.0], [0.3, 1.8], [0.55, 0.6], [0.8, 1.5], [1.0, 1.0]]}])


def trembling(P, amplitude=3.0, seed=0):
    """Hand tremor: each sample moved by up to ``amplitude`` px (uniform, fixed seed)."""
    rng = np.random.default_rng(seed)
    Q = np.asarray(P, float) + rng.uniform(-amplitude, amplitude, (len(P), 2))
    Q[0] = P[0]
    return np.round(Q).astype(int).tolist()


# Paper Fig. 9: one bend drawn with 3 px of tremor, without and with smoothing (5.4).
quarter = path((300, 450), ("arc", 472, 450, 172, 180, 270))
for name, smooth in (("cylinder_tremor_raw", False), ("cylinder_tremor_smooth", True)):
    write(name, "builtin:cylinder", cyl_cam, [
        {"type": "bend", "reference": path((300, 450), (300, 180)),
         "target": trembling(quarter), "smooth": smooth}])

# Paper Fig. 10: a U-bend of a coarse cylinder, without and with refinement (5.5).
u_turn = path((300, 450), (300, 400), ("arc", 360, 400, 60, 180, 360), (420, 450))
for name, refine in (("cylinder_coarse_bend", False), ("cylinder_coarse_refine", True)):
    write(name, "builtin:cylinder_coarse", cyl_cam, [
        {"type": "bend", "reference": path((300, 450), (300, 180)), "target": u_turn,
         "refine": refine}])


# Paper Fig. 3: the cow's leg with the foot cut off as a rigid part by a cut line at the ankle.
write("cow_leg_foot", "builtin:cow", cow_cam, [
    {"type": "bend",
     "reference": path((325, 418), (323, 470), (320, 516)),
     "target": path((325, 418), ("arc", 245, 418, 80, 0, 60), (260, 490)),
     "partition": [[[296, 494], [352, 494]]]}])


def projected(camera, X):
    """Whole-pixel screen points of world points ``X`` in ``camera`` (a look-at dict)."""
    from sketchdeform.camera import Camera
    cam = Camera.look_at(camera["width"], camera["height"], camera["eye"], camera["target"],
                         camera["up"], camera["fov_y"])
    return np.round(cam.project(np.asarray(X, float))[0]).astype(int).tolist()


# Paper Fig. 4 / 12: a back bent with its four legs cut off as rigid parts, on the generated
# quadruped (builtin:quadruped: the far legs stand apart from the near ones, so a side view
# shows every leg on its own).
quad_cam = {"width": 800, "height": 600, "eye": [0.0, 0.7, 3.2], "target": [0.0, -0.35, 0.0],
            "up": [0.0, 1.0, 0.0], "fov_y": 40.0}
spine = np.column_stack([np.linspace(-0.95, 0.95, 60), np.full(60, 0.1), np.zeros(60)])
ref_px = projected(quad_cam, spine)
bent = np.array(ref_px, float)
a = np.radians(np.linspace(0.0, 30.0, len(bent)))          # the front end raised, gradually
d = np.diff(bent, axis=0)
ang = np.arctan2(d[:, 1], d[:, 0]) - a[1:]
seg = np.linalg.norm(d, axis=1)
bent = np.vstack([bent[:1], bent[0] + np.cumsum(np.column_stack([np.cos(ang), np.sin(ang)])
                                                * seg[:, None], axis=0)])
legs = [(-0.55, 0.15), (0.55, 0.15), (-0.3, -0.15), (0.3, -0.15)]
cuts = [projected(quad_cam, [[x - 0.13, -0.42, z], [x + 0.13, -0.42, z]]) for x, z in legs]
write("quadruped_back", "builtin:quadruped", quad_cam, [
    {"type": "bend", "reference": ref_px, "target": np.round(bent).astype(int).tolist(),
     "partition": cuts}])


# Paper Fig. 13 and issue 14's wrist: the generated hand (builtin:hand). A forearm bent up by 90
# degrees with a cut line at the wrist (the hand rigid); and the two outer fingers curled
# outwards in the view's plane, each its own bend (the other fingers stay where they are).
hand_cam = {"width": 800, "height": 600, "eye": [-0.15, 0.05, 2.6], "target": [-0.15, 0.05, 0.0],
            "up": [0.0, 1.0, 0.0], "fov_y": 40.0}
fore = projected(hand_cam, np.column_stack([np.linspace(-0.75, -0.02, 60), np.zeros(60),
                                            np.full(60, 0.12)]))
A, B = np.array(fore[0], float), np.array(fore[-1], float)
L = float(np.linalg.norm(B - A))
r = 0.45 * L
straight = [A + t * np.array([L - np.pi / 2 * r, 0.0]) for t in np.linspace(0, 1, 30)]
c = straight[-1] + [0.0, -r]
up = [c + r * np.array([np.cos(t), np.sin(t)]) for t in np.linspace(np.pi / 2, 0, 40)[1:]]
wrist = projected(hand_cam, [[-0.03, 0.2, 0.12], [-0.03, -0.2, 0.12]])


def curled(P, degrees):
    """A finger stroke ``P`` curled by ``degrees`` along its length (positive: clockwise on
    screen, downwards for a stroke drawn rightwards)."""
    P = np.asarray(P, float)
    d = np.diff(P, axis=0)
    a = np.radians(np.linspace(0.0, degrees, len(P)))[1:]
    ang = np.arctan2(d[:, 1], d[:, 0]) + a
    seg = np.linalg.norm(d, axis=1)
    return np.vstack([P[:1], P[0] + np.cumsum(np.column_stack([np.cos(ang), np.sin(ang)])
                                              * seg[:, None], axis=0)])


finger = {y: projected(hand_cam, np.column_stack([np.linspace(0.31, 0.56 - 0.08 * abs(y) / 0.1,
                                                              30), np.full(30, y),
                                                  np.full(30, 0.03)]))
          for y in (-0.1, 0.1)}
write("hand_wrist", "builtin:hand", hand_cam, [
    {"type": "bend", "reference": fore, "target": np.round(straight + up).astype(int).tolist(),
     "partition": [wrist]}])
write("hand_fingers", "builtin:hand", hand_cam, [
    {"type": "bend", "reference": finger[y], "target": np.round(curled(finger[y], a)).astype(
        int).tolist()} for y, a in ((-0.1, 80), (0.1, -80))])


# Paper Fig. 14 on the generated figure (builtin:figure, the right arm raised 20 degrees): a
# reference from near the elbow run past the hand into empty space, the forearm bent up by 60
# degrees (the start plane also meets the hip and the leg below; only the forearm moves).
fig_cam = {"width": 800, "height": 600, "eye": [0.0, 0.0, 3.6], "target": [0.0, -0.05, 0.0],
           "up": [0.0, 1.0, 0.0], "fov_y": 40.0}
c20, s20 = np.cos(np.radians(20)), np.sin(np.radians(20))
t = np.linspace(0.5, 1.6, 40)
beyond = np.array(projected(fig_cam, np.column_stack([t * c20, 0.38 + t * s20, np.full(40, 0.06)])),
                  float)
a60 = np.radians(-60)
raised = beyond[0] + (beyond - beyond[0]) @ np.array([[np.cos(a60), np.sin(a60)],
                                                      [-np.sin(a60), np.cos(a60)]])
write("figure_arm_beyond", "builtin:figure", fig_cam, [
    {"type": "bend", "reference": np.round(beyond).astype(int).tolist(),
     "target": np.round(raised).astype(int).tolist()}])


# Paper Fig. 11: letters from one cylinder, each one bend of the whole cylinder into a target
# as long as the reference (342 px) that leaves in the reference's direction (the J is
# cylinder_letter_j).
down = path((300, 128), (300, 300), (300, 470))
up = path((300, 470), (300, 300), (300, 128))
letters = {   # bend radii above the cylinder's (37 px): a tighter one would pass through itself
    "l": (down, path((300, 128), (300, 308), ("arc", 345, 308, 45, 180, 90), (436, 353))),
    "u": (down, path((300, 128), (300, 213), ("arc", 355, 213, 55, 180, 0), (410, 128))),
    "n": (up, path((300, 470), (300, 385), ("arc", 355, 385, 55, 180, 360), (410, 470))),
}
for name, (ref, target) in letters.items():
    write(f"cylinder_letter_{name}", "builtin:cylinder", cyl_cam, [
        {"type": "bend", "reference": ref, "target": target}])


# Paper Fig. 1 on the generated figure: reposed in seven steps, each drawn in the same view:
# the left arm swung down, the right forearm bent up, the right upper arm twisted by 90
# degrees (the bent forearm turns towards the viewer), the head turned by 60 degrees (a twist
# whose axis runs up the neck through the head: the nose turns aside), the right leg swung
# out, the left forearm bent up and the left upper arm twisted (both arms twisted, as in
# the paper).
def rotated(P, degrees):
    """Screen points ``P`` rotated about their first point (positive: clockwise on screen)."""
    P = np.asarray(P, float)
    a = np.radians(degrees)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return np.round(P[0] + (P - P[0]) @ R.T).astype(int).tolist()


class Steps:
    """A session built step by step, each stroke placed on the result of the steps before:
    ``moved(mask, X)`` carries points ``X`` (k, 3) by the rigid motion that best takes the
    input's vertices ``mask`` to where the steps so far put them (a part moved as a whole),
    ``stroke(X)`` gives their whole-pixel screen points, ``add(op)`` appends an operation and
    replays."""

    def __init__(self, mesh, camera):
        from sketchdeform.camera import Camera
        from sketchdeform.meshio import load_mesh
        self.mesh, self.camera, self.ops = mesh, camera, []
        self.cam = Camera.look_at(camera["width"], camera["height"], camera["eye"],
                                  camera["target"], camera["up"], camera["fov_y"])
        self.V, self.F = load_mesh(mesh)
        self.U = self.V

    def add(self, op):
        from sketchdeform.session import session_from_dict
        from sketchdeform.sketch import replay
        self.ops.append(op)
        ops = session_from_dict({"format": "sketchdeform-strokes", "version": 1,
                                 "mesh": self.mesh, "camera": self.camera,
                                 "operations": self.ops}).operations
        self.U, _ = replay(self.V, self.F, ops)

    def moved(self, mask, X):
        A, B = self.V[mask], self.U[mask]
        ca, cb = A.mean(axis=0), B.mean(axis=0)
        u, _, vt = np.linalg.svd((A - ca).T @ (B - cb))
        R = (u @ np.diag([1, 1, np.sign(np.linalg.det(u @ vt))]) @ vt).T
        return (np.asarray(X, float) - ca) @ R.T + cb

    def stroke(self, X):
        return np.round(self.cam.project(np.asarray(X, float))[0]).astype(int).tolist()


n = 40
left_arm = projected(fig_cam, np.column_stack([np.linspace(-0.3, -1.0, n), np.full(n, 0.38),
                                               np.full(n, 0.06)]))
t = np.linspace(0.5, 1.6, n)
right_fore = projected(fig_cam, np.column_stack([t * c20, 0.38 + t * s20, np.full(n, 0.06)]))
t = np.linspace(0.2, 0.46, n)
right_upper = projected(fig_cam, np.column_stack([t * c20, 0.38 + t * s20, np.zeros(n)]))
head = projected(fig_cam, np.column_stack([np.full(n, 0.003), np.linspace(0.57, 0.79, n),
                                          np.zeros(n)]))
right_leg = projected(fig_cam, np.column_stack([np.full(n, 0.09), np.linspace(-0.3, -1.15, n),
                                                np.full(n, 0.08)]))
fig = Steps("builtin:figure", fig_cam)
for op in [{"type": "bend", "reference": left_arm, "target": rotated(left_arm, -50)},
           {"type": "bend", "reference": right_fore, "target": rotated(right_fore, -60)},
           {"type": "twist", "reference": right_upper, "angle": 90.0},
           {"type": "twist", "reference": head, "angle": 60.0},
           {"type": "bend", "reference": right_leg, "target": rotated(right_leg, -25)}]:
    fig.add(op)
# the left arm, swung down by the first step: its forearm bent up at the elbow, then its upper
# arm twisted by 90 degrees (the bent forearm turns towards the viewer)
arm = (fig.V[:, 0] < -0.35) & (np.abs(fig.V[:, 1] - 0.38) < 0.07)
fore = fig.stroke(fig.moved(arm, np.linspace([-0.56, 0.38, 0.06], [-1.0, 0.38, 0.06], n)))
fig.add({"type": "bend", "reference": fore, "target": rotated(fore, 60)})
upper = (fig.V[:, 0] < -0.3) & (fig.V[:, 0] > -0.5) & (np.abs(fig.V[:, 1] - 0.38) < 0.07)
fig.add({"type": "twist", "angle": 90.0, "reference": fig.stroke(
    fig.moved(upper, np.linspace([-0.33, 0.38, 0.0], [-0.52, 0.38, 0.0], n)))})
write("figure_repose", "builtin:figure", fig_cam, fig.ops)


# Paper Fig. 12 on the generated pony (builtin:pony), four deformations drawn in one side view,
# each on the result of the one before: the body bent (its front raised 20 degrees) with the
# four legs cut off as rigid parts, the neck twisted by 50 degrees (the head turns towards the
# viewer), and the two front legs bent below the knee (the near one forwards, the far one
# back).
pony_cam = {"width": 800, "height": 600, "eye": [0.2, 0.5, 3.6], "target": [0.2, -0.2, 0.0],
            "up": [0.0, 1.0, 0.0], "fov_y": 40.0}


def pony_steps():
    pony = Steps("builtin:pony", pony_cam)
    x, y, z = pony.V.T
    spine = projected(pony_cam, np.column_stack([np.linspace(-0.6, 0.55, 60), np.full(60, 0.05),
                                                 np.zeros(60)]))
    legs = [(-0.5, 0.12), (0.5, 0.12), (-0.28, -0.12), (0.28, -0.12)]
    cuts = [projected(pony_cam, [[lx - 0.12, -0.3, lz], [lx + 0.12, -0.3, lz]])
            for lx, lz in legs]
    pony.add({"type": "bend", "reference": spine,
              "target": curled(spine, -20).round().astype(int).tolist(), "partition": cuts})
    neck = (x > 0.62) & (y > 0.1) & (x < 1.0) & (y < 0.55) & (y < 1.3 * (x - 0.6) + 0.2)
    axis = np.linspace([0.64, 0.1, 0.0], [0.95, 0.52, 0.0], 40)
    pony.add({"type": "twist", "reference": pony.stroke(pony.moved(neck, axis)),
              "angle": 50.0})
    for (lx, lz), turn in zip(legs[1::2], (-30, 30), strict=True):   # the two front legs
        leg = (np.abs(x - lx) < 0.08) & (np.abs(z - lz) < 0.08) & (y < -0.3)
        shin = np.linspace([lx, -0.42, lz], [lx, -1.05, lz], 40)
        ref = pony.stroke(pony.moved(leg, shin))
        pony.add({"type": "bend", "reference": ref, "target": rotated(ref, turn)})
    return pony.ops


write("pony_fig12", "builtin:pony", pony_cam, pony_steps())
