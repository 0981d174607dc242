"""Flat-shaded off-screen rendering with moderngl on EGL (an adapter: kernels never import it).

Everything but rasterization happens on the CPU in float64: face normals, a head-light shade
per face, and the projection of the session's own camera to clip coordinates (so strokes drawn
over the image land exactly where they were drawn). The GPU gets a non-indexed triangle list
and draws it with no MSAA, no blending and no sRGB framebuffer. One standalone context serves
the whole process (a second current context breaks the first one's objects).
"""
from __future__ import annotations

from collections import deque

import numpy as np

from . import parallel
from .camera import Camera
from .errors import SketchDeformError
from .topology import face_normals  # noqa: F401  (render.face_normals stays importable)

_CTX = None
_PROG = None

BACKGROUND = (1.0, 1.0, 1.0, 1.0)
#: Faces a render draws at a time (bounds its temporaries and the driver's buffers; in one
#: piece a big mesh's render held several times the mesh: docs/SPEED.md).
RENDER_FACES = 1 << 17
#: Chunks whose arrays are made ahead of the one drawn, on the workers' threads.
RENDER_AHEAD = 2
from .colours import BASE as BASE_COLOR  # noqa: E402,F401  (render.s_colors stays)

_VS = """
#version 330
in vec4 in_clip;
in vec3 in_color;
out vec3 v_color;
void main() { gl_Position = in_clip; v_color = in_color; }
"""
_FS = """
#version 330
in vec3 v_color;
out vec4 f_color;
void main() { f_color = vec4(v_color, 1.0); }
"""


class RenderError(SketchDeformError):
    """Rendering is not possible here (no EGL driver, an image larger than the GPU draws)."""


def context():
    """The process's moderngl standalone EGL context (created on first use)."""
    global _CTX, _PROG
    if _CTX is None:
        from .optional import require
        moderngl = require("moderngl", "rendering")
        try:
            _CTX = moderngl.create_standalone_context(backend="egl")
        except Exception as e:  # pragma: no cover - depends on the machine
            raise RenderError(
                "no EGL OpenGL context could be created; install Mesa's EGL driver "
                "(Debian: apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri) or the NVIDIA "
                f"driver ({str(e).splitlines()[0] if str(e) else type(e).__name__})") from None
        _PROG = _CTX.program(vertex_shader=_VS, fragment_shader=_FS)
    return _CTX


def renderer_name() -> str:
    """GL_RENDERER of the context, e.g. 'llvmpipe (LLVM 15.0.6, 256 bits)'."""
    return context().info["GL_RENDERER"]


def renderer_family() -> str:
    """A short, path-safe name of the renderer: 'llvmpipe', 'nvidia', ..."""
    r = renderer_name().lower()
    for key in ("llvmpipe", "softpipe", "nvidia", "amd", "radeon", "intel"):
        if key in r:
            return key
    return "".join(c if c.isalnum() else "-" for c in r.split("(")[0].strip()) or "unknown"


def backend_name() -> str:
    """The renderer and its driver's version, path-safe: 'llvmpipe-mesa-22.3.6' (GL_VERSION
    '4.5 (Core Profile) Mesa 22.3.6'), 'nvidia-535.54.03'. References made by one backend
    compare exactly only against the same backend; another version of the same renderer is
    compared with the tolerances."""
    return backend_key(renderer_family(), context().info.get("GL_VERSION", ""))


def backend_key(family: str, gl_version: str) -> str:
    """``family`` and the driver's part of ``gl_version`` (what follows the GL version and
    its profile), lower case, path-safe: ('llvmpipe', '4.5 (Core Profile) Mesa 22.3.6') ->
    'llvmpipe-mesa-22.3.6'."""
    import re
    rest = re.sub(r"^\s*[\d.]+\s*(\([^)]*\))?\s*", "", gl_version).lower()
    words = [w for w in re.split(r"[^a-z0-9.]+", rest) if w and w != family]
    return "-".join([family] + words)


def clip_coordinates(X, camera: Camera, near: float, far: float) -> np.ndarray:
    """(n, 4) OpenGL clip coordinates of world points for the pinhole ``camera``."""
    Xc = np.asarray(X, dtype=np.float64) @ camera.R.T + camera.E[:3, 3]
    K, w, h = camera.K, camera.width, camera.height
    x, y, z = Xc[:, 0], Xc[:, 1], Xc[:, 2]
    out = np.empty((len(Xc), 4))
    out[:, 0] = (2.0 * K[0, 0] / w) * x + (2.0 * K[0, 1] / w) * y + (2.0 * K[0, 2] / w - 1.0) * z
    out[:, 1] = -(2.0 * K[1, 1] / h) * y + (1.0 - 2.0 * K[1, 2] / h) * z
    out[:, 2] = (far + near) / (far - near) * z - 2.0 * far * near / (far - near)
    out[:, 3] = z
    return out


def _chunk_arrays(V, F, clip, eye, vc, fc, a: int) -> tuple:
    """The clip coordinates of the corners of faces ``a`` .. ``a + RENDER_FACES`` of ``F``
    and their colours, shaded (float32, one row a corner)."""
    f = F[a:a + RENDER_FACES]
    corners = tuple(np.take(V, f[:, k], axis=0) for k in range(3))
    N = face_normals(V, f, corners)
    cen = corners[0] + corners[1]
    cen += corners[2]
    cen /= 3.0
    del corners
    to_eye = eye - cen
    to_eye /= np.maximum(np.linalg.norm(to_eye, axis=1, keepdims=True), 1e-300)
    shade = 0.18 + 0.82 * np.abs(np.einsum("ij,ij->i", N, to_eye))   # two-sided head-light
    del N, cen, to_eye
    colors = np.empty((len(f), 3, 3), dtype=np.float32)
    if vc is not None:
        colors[:] = np.take(vc, f, axis=0) * shade[:, None, None]
    else:
        part = fc if len(fc) == 1 else fc[a:a + RENDER_FACES]
        colors[:] = (part * shade[:, None])[:, None, :]
    return np.take(clip, f.ravel(), axis=0), colors


def render(V, F, camera: Camera, vertex_colors=None, face_colors=None,
           background=BACKGROUND) -> np.ndarray:
    """Render a flat-shaded mesh.

    Parameters
    ----------
    V : (n, 3) float array
    F : (m, 3) int array
    camera : Camera
    vertex_colors : (n, 3) float array, optional
        Per-vertex RGB in [0, 1], interpolated inside faces; else ``face_colors`` or a neutral
        grey.
    face_colors : (m, 3) float array, optional

    Returns
    -------
    image : (height, width, 4) uint8 array
        RGBA, row 0 at the top.
    """
    ctx = context()
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    if F.dtype.kind not in "iu":
        F = F.astype(np.int64)
    eye = camera.eye
    depth = (V - eye) @ camera.forward
    span = float(np.ptp(depth)) if len(depth) else 1.0
    far = float(depth.max()) + 0.05 * span + 1e-6
    near = max(float(depth.min()) - 0.05 * span, far * 1e-4)
    del depth
    clip = clip_coordinates(V, camera, near, far).astype(np.float32)
    vc = None if vertex_colors is None else np.asarray(vertex_colors, np.float64)
    fc = BASE_COLOR[None] if face_colors is None else np.asarray(face_colors, np.float64)
    w, h = camera.width, camera.height
    limit = int(ctx.info.get("GL_MAX_RENDERBUFFER_SIZE", 16384))
    if max(w, h) > limit:
        raise RenderError(f"camera: {w} x {h} is larger than this renderer draws ({limit} "
                          f"pixels a side, {renderer_name()}); render a smaller image")
    try:
        fbo = ctx.simple_framebuffer((w, h), components=4)
    except Exception as e:
        raise RenderError(f"camera: cannot make a {w} x {h} framebuffer ({e}); render a "
                          f"smaller image") from None
    fbo.use()
    ctx.enable(ctx.DEPTH_TEST)
    ctx.disable(ctx.BLEND)
    ctx.disable(ctx.CULL_FACE)
    fbo.clear(*background, depth=1.0)
    # Non-indexed: three corners a face, positions and colours in two buffers, drawn
    # RENDER_FACES faces at a time: the float64 temporaries and the driver's buffers are a
    # chunk's, not the mesh's, and draws in order rasterize as one draw does (ties in depth
    # go to the earlier face either way: the same image). The next chunks' arrays are made on
    # the workers while this thread (the context's) draws one (at most RENDER_AHEAD at once).
    chunks = range(0, len(F), RENDER_FACES)
    pending: deque = deque()
    for a in chunks:
        while len(pending) <= RENDER_AHEAD and a + len(pending) * RENDER_FACES < len(F):
            b = a + len(pending) * RENDER_FACES
            pending.append(parallel.submit(
                lambda b=b: _chunk_arrays(V, F, clip, eye, vc, fc, b)))
        corners, colors = pending.popleft().result()
        vbo = ctx.buffer(corners)
        cbo = ctx.buffer(colors)
        del corners, colors
        vao = ctx.vertex_array(_PROG, [(vbo, "4f", "in_clip"), (cbo, "3f", "in_color")])
        try:
            vao.render()
        finally:
            vao.release()
            vbo.release()
            cbo.release()
    ctx.finish()
    img = np.frombuffer(fbo.read(components=4, alignment=1), dtype=np.uint8).reshape(h, w, 4)
    img = img[::-1].copy()
    fbo.release()
    return img
