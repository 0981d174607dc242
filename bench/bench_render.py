"""Render timing: a ~1M-triangle mesh at 512 x 512 with moderngl (flat shading, CPU normals).

    python bench/bench_render.py
"""
import time

import numpy as np

from sketchdeform.builtin_meshes import cylinder_with
from sketchdeform.camera import Camera
from sketchdeform.render import render, renderer_name


def main():
    V, F = cylinder_with(500_000)
    cam = Camera.look_at(512, 512, [0, 0.5, 3.0], [0, 0.5, 0], [0, 1, 0], 30.0)
    render(V, F, cam)                                   # warm-up (context, shaders)
    ts = []
    for _ in range(5):
        t = time.perf_counter()
        img = render(V, F, cam)
        ts.append(time.perf_counter() - t)
    assert img[..., :3].std() > 0
    print(f"| renderer | triangles | size | render (median of 5) |\n|---|---|---|---|\n"
          f"| {renderer_name()} | {len(F)} | 512x512 | {np.median(ts) * 1e3:.0f} ms |")


if __name__ == "__main__":
    main()
