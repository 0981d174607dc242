"""Meshes any machine has: generated shapes (pure numpy) and the names of the samples that the
pymeshlab wheel ships (loaded by ``sketchdeform.meshio``)."""
from __future__ import annotations

import numpy as np

#: ``builtin:NAME`` -> file in ``pymeshlab/tests/sample_meshes``.
SAMPLES = {"cow": "cow.obj", "bunny": "bunny.obj", "airplane": "airplane.obj", "bone": "bone.ply"}


def cylinder(radius: float = 0.1, height: float = 1.0, n_around: int = 48, n_rings: int = 97,
             caps: bool = True):
    """A closed, capped cylinder along +y from y = 0 to y = ``height``.

    Parameters
    ----------
    radius, height : float
    n_around : int
        Vertices per ring.
    n_rings : int
        Number of rings (>= 2).
    caps : bool
        Close the ends with triangle fans (one centre vertex each); otherwise an open tube.

    Returns
    -------
    V : (n, 3) float array
    F : (m, 3) int32 array
        Outward-facing triangles.
    """
    a = np.linspace(0.0, 2.0 * np.pi, n_around, endpoint=False)
    y = np.linspace(0.0, height, n_rings)
    ring = np.column_stack([radius * np.cos(a), np.zeros(n_around), -radius * np.sin(a)])
    V = np.repeat(ring[None], n_rings, axis=0)
    V[:, :, 1] = y[:, None]
    V = V.reshape(-1, 3)
    i = np.arange(n_rings - 1)[:, None] * n_around
    j = np.arange(n_around)[None, :]
    a0 = (i + j).ravel()
    a1 = (i + (j + 1) % n_around).ravel()
    b0, b1 = a0 + n_around, a1 + n_around
    F = np.concatenate([np.column_stack([a0, a1, b1]), np.column_stack([a0, b1, b0])])
    if caps:
        nb = len(V)
        V = np.vstack([V, [[0.0, 0.0, 0.0], [0.0, height, 0.0]]])
        jj = np.arange(n_around)
        jn = (jj + 1) % n_around
        top = (n_rings - 1) * n_around
        bottom_fan = np.column_stack([np.full(n_around, nb), jn, jj])
        top_fan = np.column_stack([np.full(n_around, nb + 1), top + jj, top + jn])
        F = np.concatenate([F, bottom_fan, top_fan])
    return V, F.astype(np.int32)


def cylinder_with(n_vertices: int, radius: float = 0.1, height: float = 1.0):
    """A capped cylinder with about ``n_vertices`` vertices and rings about as far apart as
    the vertices of a ring (for benchmarks)."""
    ratio = height / (2.0 * np.pi * radius)
    n_around = max(8, int(round(np.sqrt(n_vertices / ratio))))
    n_rings = max(2, int(round(n_vertices / n_around)))
    return cylinder(radius, height, n_around, n_rings)


def coarse_cylinder():
    """A coarse capped cylinder (16 around, 9 rings): the refinement demo's mesh (paper 5.5)."""
    return cylinder(0.1, 1.0, 16, 9)


GENERATED = {"cylinder": cylinder, "cylinder_coarse": coarse_cylinder}


def _capsule(a, b, r):
    """muparser distance to the capsule from a to b (axis-aligned segment), radius r."""
    (ax, ay, az), (bx, by, bz) = a, b
    def cl(v, lo, hi):
        return f"min(max({v},{min(lo, hi)}),{max(lo, hi)})"
    return (f"sqrt((x-{cl('x', ax, bx)})^2+(y-{cl('y', ay, by)})^2+(z-{cl('z', az, bz)})^2)"
            f"-{r}")


def _union(*d):
    out = d[0]
    for e in d[1:]:
        out = f"min({out},{e})"
    return out


def _rounded_box(c, h, r):
    """muparser distance to an axis-aligned box of centre c, half sizes h, rounded by r."""
    parts = [f"max(abs({v}-({cv}))-{hv},0)^2" for v, cv, hv in zip("xyz", c, h, strict=True)]
    return f"sqrt({'+'.join(parts)})-{r}"


#: The hand: a forearm along x ending at the wrist (x = 0), a flat palm, four fingers along +x
#: and a thumb along +y (paper Fig. 13; its forearm bent with the hand cut off rigid at the
#: wrist). The capsules are axis-aligned (``_capsule``).
_HAND = _union(_capsule((-0.9, 0, 0), (-0.05, 0, 0), 0.11),
               _rounded_box((0.14, 0, 0), (0.12, 0.09, 0.015), 0.035),
               *[_capsule((0.3, y, 0), (0.58 - 0.08 * abs(y) / 0.1, y, 0), 0.024)
                 for y in (-0.1, -0.035, 0.035, 0.1)],
               _capsule((0.06, 0.13, 0), (0.06, 0.27, 0), 0.03))

def _tube(a, b, r, step):
    """A tube from a to b of radius r along any direction: spheres ``step`` apart (the
    capsules above are axis-aligned)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
    return _union(*[_capsule(tuple(p), tuple(p), r) for p in np.linspace(a, b, n)])


#: A standing figure with its arms held out sideways (paper Fig. 14's strokes beyond the edge
#: of the surface; Fig. 1's reposing): torso, head with a nose (so that a turn of the head
#: shows from the front), legs; the left arm level, the right one raised 20 degrees, so a plane
#: across the right forearm also meets the hip and the leg below.
_FIGURE = _union(_capsule((0, -0.05, 0), (0, 0.45, 0), 0.17),
                 _capsule((0, 0.68, 0), (0, 0.7, 0), 0.11),
                 _capsule((0, 0.69, 0.08), (0, 0.69, 0.15), 0.025),          # a nose
                 _capsule((-0.85, 0.38, 0), (0, 0.38, 0), 0.055),
                 _tube((0.0, 0.38, 0), (0.85 * np.cos(np.radians(20)),
                                        0.38 + 0.85 * np.sin(np.radians(20)), 0), 0.055, 0.012),
                 _capsule((-0.09, -0.1, 0), (-0.09, -1.0, 0), 0.075),
                 _capsule((0.09, -0.1, 0), (0.09, -1.0, 0), 0.075))

#: A pony for paper Fig. 12 (legs cut off as rigid parts while the body bends, the neck
#: twisted, the front legs bent): a body along x, a neck rising forwards into a long head (so
#: that a turn of the neck shows from the side), a tail, and four legs, the near pair (z > 0)
#: and the far pair (z < 0) at different x, so a side view shows every leg on its own.
_PONY = _union(_capsule((-0.7, 0, 0), (0.7, 0, 0), 0.22),
               _tube((0.6, 0.05, 0), (0.95, 0.5, 0), 0.1, 0.02),
               _tube((0.95, 0.55, 0), (1.28, 0.38, 0), 0.085, 0.02),
               _tube((-0.72, 0.05, 0), (-0.98, -0.35, 0), 0.04, 0.02),
               *[_capsule((x, 0, z), (x, -0.9, z), 0.07)
                 for x, z in ((-0.5, 0.12), (0.5, 0.12), (-0.28, -0.12), (0.28, -0.12))])

#: ``builtin:NAME`` -> (implicit distance expression in x, y, z (muparser), box min, box max,
#: voxel size): surfaces that ``meshio`` extracts with pymeshlab's marching cubes.
#: quadruped: a capsule body along x with four legs, the near pair (z > 0) and the far pair
#: (z < 0) at different x, so a side view shows every leg on its own (paper Fig. 4 / 12).
IMPLICIT = {"quadruped": (_union(_capsule((-0.8, 0, 0), (0.8, 0, 0), 0.25),
                                 *[_capsule((x, 0, z), (x, -0.9, z), 0.08)
                                   for x, z in ((-0.55, 0.15), (0.55, 0.15), (-0.3, -0.15),
                                                (0.3, -0.15))]),
                          (-1.2, -1.1, -0.4), (1.2, 0.4, 0.4), 0.025),
            "hand": (_HAND, (-1.05, -0.2, -0.16), (0.7, 0.36, 0.16), 0.011),
            "figure": (_FIGURE, (-0.98, -1.12, -0.22), (0.98, 0.86, 0.22), 0.015),
            "pony": (_PONY, (-1.1, -1.0, -0.3), (1.42, 0.7, 0.3), 0.02)}


def builtin_names():
    """The names ``builtin:NAME`` takes: pymeshlab's samples, generated and implicit meshes."""
    return sorted(set(SAMPLES) | set(GENERATED) | set(IMPLICIT))
