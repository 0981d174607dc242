"""Make the pictures and GIFs in ``docs/images`` that show twist, local scale and the morph.

    python docs/make_images.py [--out docs/images] [--live]

Every mesh here is one any machine has: the cow that ships with pymeshlab and sketchdeform's
generated ``builtin:`` meshes, through the recorded sessions in ``strokes/``. Each picture is
what ``sketchdeform render`` draws (moderngl, flat-shaded), arranged side by side; the
strokes are drawn where they were drawn (reference blue, target or amount red). ``--live``
also records a live sketch (a real ``sketchdeform live`` window under Xvfb, driven by
xdotool: a bend on the cow's leg, the mesh following the target stroke, then a spline handle
dragged) as ``live_drag.gif``.
"""
from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from sketchdeform.frames import iter_frames
from sketchdeform.meshio import load_session
from sketchdeform.views import frame_views, save_gif, save_png, side_by_side

ROOT = Path(__file__).resolve().parents[1]
STROKES = ROOT / "strokes"


def _frames(name, morph=None):
    session, V, F = load_session(STROKES / f"{name}.strokes.json")
    if morph is not None:
        session = dataclasses.replace(session, morph_frames=tuple(morph))
    cache: dict = {}
    return [(fr, frame_views(fr, cache)) for fr in iter_frames(session, V, F)]


def operation_picture(name, out):
    """strokes over the input | result | region coloured by s, of a one-operation session."""
    (_, _), (fr, views) = _frames(name)[:2]
    parts = [views[fr.name + "_strokes"], views[fr.name]]
    if fr.name + "_region" in views:
        parts.append(views[fr.name + "_region"])
    return save_png(side_by_side(*parts), out)


def session_picture(name, out):
    """The input with every operation's strokes | the result of the whole session."""
    from sketchdeform.views import draw_strokes
    frames = _frames(name)
    first, last = frames[0], frames[-1]
    img = first[1][first[0].name]
    for fr, _ in frames[1:]:
        img = draw_strokes(img, fr.op)
    return save_png(side_by_side(img, last[1][last[0].name]), out)


def steps_picture(name, out, crop=None):
    """One row per operation: its strokes over the mesh it was drawn on | its result (for a
    session whose later strokes are drawn on the earlier results), at half size."""
    rows = []
    for fr, views in _frames(name)[1:]:
        before, after = views[fr.name + "_strokes"], views[fr.name]
        if crop is not None:
            x0, y0, x1, y1 = crop
            before, after = before[y0:y1, x0:x1], after[y0:y1, x0:x1]
        rows.append(side_by_side(before, after)[::2, ::2])
    return save_png(np.vstack(rows), out)


def grid_picture(name, out, crop, per_row=4):
    """Each operation's strokes over the mesh it was drawn on, then the result, in a grid at
    half size (for a session whose later strokes are drawn on the earlier results)."""
    x0, y0, x1, y1 = crop
    frames = _frames(name)
    cells = [views[fr.name + "_strokes"] for fr, views in frames[1:]]
    cells.append(frames[-1][1][frames[-1][0].name])
    cells = [c[y0:y1, x0:x1][::2, ::2] for c in cells]
    blank = np.full_like(cells[0], 255)
    cells += [blank] * (-len(cells) % per_row)
    rows = [np.hstack(cells[i:i + per_row]) for i in range(0, len(cells), per_row)]
    return save_png(np.vstack(rows), out)


def letters_picture(out, names=("j", "l", "u", "n"), crop=(120, 60, 480, 540)):
    """Paper Fig. 11: letters from one cylinder (one bend each), side by side."""
    x0, y0, x1, y1 = crop
    imgs = []
    for n in names:
        fr, views = _frames(f"cylinder_letter_{n}")[1]
        imgs.append(views[fr.name][y0:y1, x0:x1])
    return save_png(side_by_side(*imgs), out)


def morph_pictures(name, strip_out, gif_out, steps=9, strip_steps=5, crop=None):
    """The morph of a session's bend (paper 6.1, Fig. 15): a strip of in-betweens and a GIF
    that goes there and back."""
    a = np.linspace(0.0, 1.0, steps)
    frames = [views[fr.name] for fr, views in _frames(name, morph=a)
              if fr.name.startswith("morph")]
    if crop is not None:
        x0, y0, x1, y1 = crop
        frames = [f[y0:y1, x0:x1] for f in frames]
    pick = np.linspace(0, steps - 1, strip_steps).round().astype(int)
    save_png(side_by_side(*[frames[i] for i in pick]), strip_out)
    save_gif(frames, gif_out, duration=90)
    return strip_out, gif_out


def live_gif(out):
    """Drive a live window (Xvfb, xdotool) through a bend and a handle drag; its screenshots
    become a GIF."""
    import tempfile

    from PIL import Image

    from sketchdeform.harness.xdrive import Display, LiveProcess, start_session
    display = Display()
    try:
        with tempfile.TemporaryDirectory() as d:
            live = LiveProcess(display, d, start_session(d))
            try:
                live.draw_leg_bend(pause=0.08)
                live.wait_for_mesh_shots(2)
                live.drag([(400, 550), (400, 545), (400, 540), (400, 535), (400, 530)],
                          pause=0.1)
                live.wait_for_mesh_shots(3)
                live.quit()
            finally:
                live.kill()
            ims = [Image.open(p).convert("RGB").resize((480, 360), Image.LANCZOS)
                   for p in sorted(live.shots.glob("*.png"))]
    finally:
        display.close()
    durations = [600] + [120] * (len(ims) - 2) + [1500]
    ims[0].save(out, save_all=True, append_images=ims[1:], duration=durations, loop=0,
                optimize=True)
    return out


def tremor_picture(out, crop=(110, 90, 600, 480)):
    """Paper Fig. 9: the tremor sessions' strokes | raw bend | smoothed bend."""
    (_, _), (raw, rv) = _frames("cylinder_tremor_raw")[:2]
    (_, _), (sm, sv) = _frames("cylinder_tremor_smooth")[:2]
    x0, y0, x1, y1 = crop
    parts = [rv[raw.name + "_strokes"], rv[raw.name], sv[sm.name]]
    return save_png(side_by_side(*[p[y0:y1, x0:x1] for p in parts]), out)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(ROOT / "docs" / "images"))
    p.add_argument("--live", action="store_true", help="also record the live window's GIF")
    a = p.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    written = [
        operation_picture("cow_neck_twist", out / "twist_cow_neck.png"),
        operation_picture("cylinder_inflate", out / "scale_cylinder_inflate.png"),
        tremor_picture(out / "smooth_tremor.png"),
        operation_picture("hand_wrist", out / "hand_wrist.png"),
        session_picture("hand_fingers", out / "hand_fingers.png"),
        operation_picture("figure_arm_beyond", out / "figure_arm_beyond.png"),
        letters_picture(out / "letters.png"),
        grid_picture("figure_repose", out / "figure_repose.png", crop=(120, 30, 660, 560)),
        steps_picture("pony_fig12", out / "pony_fig12.png", crop=(60, 0, 740, 470)),
        *morph_pictures("cow_leg", out / "morph_cow_leg_strip.png", out / "morph_cow_leg.gif",
                        crop=(150, 190, 470, 550)),
        *morph_pictures("cylinder_letter_j", out / "morph_letter_j_strip.png",
                        out / "morph_letter_j.gif", crop=(120, 60, 480, 540)),
    ]
    if a.live:
        written.append(live_gif(out / "live_drag.gif"))
    for w in written:
        print(w)


if __name__ == "__main__":
    main()
