"""Pictures a user wants: the result, before | after, strokes over the image, the region
coloured by s. Built on ``sketchdeform.render`` (moderngl) and pillow."""
from __future__ import annotations

import numpy as np

from .colours import BASE, RIGID, STROKE_RGB8, s_colors
from .files import atomic_write
from .region_of_interest import RIGID as RIGID_LABEL
from .render import render


def draw_strokes(img, op, width=2):
    """RGBA image (h, w, 4) uint8 with the operation's strokes drawn over it (reference blue,
    target red, cut lines green), at the pixels where they were drawn."""
    Image, ImageDraw = _pil("Image"), _pil("ImageDraw")
    im = Image.fromarray(img)
    d = ImageDraw.Draw(im)
    for name, kind in (("reference", "reference"), ("target", "target"), ("amount", "target")):
        rgb = STROKE_RGB8[kind]
        P = getattr(op, name, None)
        if P is not None and len(P) > 1:
            d.line([tuple(map(float, p)) for p in P], fill=rgb + (255,), width=width)
    for line in getattr(op, "partition", ()):
        d.line([tuple(map(float, p)) for p in line], fill=STROKE_RGB8["cut"] + (255,), width=width)
    return np.asarray(im).copy()


def region_image(V, F, camera, pre) -> np.ndarray:
    """The region coloured by s (blue 0 .. red 1, paper Fig. 3), rigid part in gold."""
    col = np.tile(BASE, (len(V), 1))
    col[pre.region.labels == RIGID_LABEL] = RIGID
    col[pre.region.region] = s_colors(pre.s)
    return render(V, F, camera, vertex_colors=col)


def side_by_side(*imgs) -> np.ndarray:
    return np.concatenate(imgs, axis=1)


def _pil(name):
    from .optional import require
    return require(f"PIL.{name}", "writing pictures")


def save_png(img, path):
    """Write ``img`` as a PNG, atomically (``files.atomic_write``: a full disk leaves no
    part of a picture, and whatever was at ``path`` stays)."""
    image = _pil("Image").fromarray(np.asarray(img))
    atomic_write(path, lambda tmp: image.save(str(tmp), format="PNG"))
    return path


def save_gif(frames, path, duration=120):
    """An animated GIF of ``frames`` (RGBA images) that goes there and back, looping."""
    Image = _pil("Image")
    ims = [Image.fromarray(np.asarray(m)).convert("RGB") for m in frames]
    ims = ims + ims[-2:0:-1]
    atomic_write(path, lambda tmp: ims[0].save(str(tmp), format="GIF", save_all=True,
                                               append_images=ims[1:], duration=duration,
                                               loop=0, optimize=True))
    return path


def before_after_png(V, U, F, op, path):
    """Write before (with strokes) | after, side by side."""
    a = draw_strokes(render(V, F, op.camera), op)
    b = render(U, F, op.camera)
    return save_png(side_by_side(a, b), path)


#: Renders ``frame_views`` keeps for the next frames (the input's, a morph's base, the last).
RENDER_CACHE = 4


def frame_views(frame, cache=None) -> dict:
    """Every picture of one frame (``frames.Frame``), by file-safe name: the result; for an
    operation also its strokes over the mesh before it, before | after, and the region
    coloured by s. ``cache`` (a dict) shares renders of the same positions between frames:
    it keeps the last ``RENDER_CACHE`` renders (a frame's "before" is the frame before's
    result), so memory stays flat over a long session."""
    cache = {} if cache is None else cache

    def shot(U, F):
        key = (id(U), id(F), id(frame.camera))
        if key not in cache:
            cache[key] = (U, F, frame.camera, render(U, F, frame.camera))  # kept: ids unique
            while len(cache) > RENDER_CACHE:
                del cache[next(iter(cache))]                 # the oldest (insertion order)
        return cache[key][3]
    img = shot(frame.U, frame.F)
    out = {frame.name: img}
    if frame.op is not None and frame.name.startswith("op"):
        strokes = draw_strokes(shot(frame.before, frame.F_before), frame.op)
        out[frame.name + "_strokes"] = strokes
        out[frame.name + "_before_after"] = side_by_side(strokes, img)
        if frame.pre is not None:
            out[frame.name + "_region"] = region_image(frame.before, frame.F_before,
                                                       frame.camera, frame.pre)
    return out
