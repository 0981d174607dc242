"""The spatial index of a mesh's faces (``spatial``): its queries are supersets of the whole
mesh's answers, at any pose, for any vertex order, so everything that uses it is bitwise what
the whole-mesh passes give."""
import numpy as np
import pytest

from sketchdeform import spatial
from sketchdeform.builtin_meshes import cylinder_with
from sketchdeform.camera import Camera
from sketchdeform.cuts import fuzzy_cut, plane_loops
from sketchdeform.raycast import candidate_faces
from sketchdeform.region_of_interest import region_of_interest
from sketchdeform.sketch import (
    band_width,
    lift_reference,
    sketch_bend_precomputation,
    sketch_bend_solve,
)
from sketchdeform.topology import bbox_diagonal, vertex_adjacency


def shuffled(V, F, seed=0):
    """The same mesh with its vertices stored in a random order (no coherence to use)."""
    perm = np.random.default_rng(seed).permutation(len(V))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(V))
    return V[perm], inv[F].astype(F.dtype)


def bent_cylinder():
    """A cylinder and the pose a bend gives it (its groups built on the rest pose)."""
    V, F = cylinder_with(20000)
    cam = Camera.look_at(600, 600, [0, 0.5, 3.0], [0, 0.5, 0], [0, 1, 0], 30.0)
    ref = cam.project(np.linspace([0, 0.2, 0.1], [0, 0.8, 0.1], 40))[0]
    a = np.linspace(0, np.pi / 2, 40)
    r = np.linalg.norm(ref[-1] - ref[0]) / (np.pi / 2)
    tgt = ref[0] + np.column_stack([r * (1 - np.cos(a)), -r * np.sin(a)])
    U = sketch_bend_solve(sketch_bend_precomputation(V, F, cam, ref), tgt)
    return V, U, F, cam


def planes(V, k, seed=1):
    rng = np.random.default_rng(seed)
    lo, hi = V.min(axis=0), V.max(axis=0)
    for _ in range(k):
        n = rng.normal(size=3)
        yield rng.uniform(lo, hi), n / np.linalg.norm(n)


@pytest.mark.parametrize("order", ["compact", "shuffled"])
def test_plane_and_window_queries_hold_every_face_the_whole_mesh_finds(order):
    V0, U, F, cam = bent_cylinder()
    perm = spatial.morton_order(V0) if order == "compact" else \
        np.random.default_rng(0).permutation(len(V0))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(V0))
    V0, U, F = V0[perm], U[perm], inv[F].astype(F.dtype)
    groups = spatial.face_groups(V0, F)
    assert (groups.order is None) == (order == "compact")    # a compact order kept as stored
    assert np.array_equal(np.sort(groups.faces), np.arange(len(F)))
    for pose in (V0, U):                                     # the rest pose and a bent one
        boxes = spatial.mesh_boxes(pose, groups)
        assert boxes.diagonal() == bbox_diagonal(pose)       # the same number
        total = 0
        for p, n in planes(pose, 12):
            sd = spatial.plane_distance(pose, p, n)
            s = sd[F] >= 0
            crossing = np.flatnonzero((s[:, 0] != s[:, 1]) | (s[:, 0] != s[:, 2]))
            got = boxes.near_plane(p, n)
            assert np.all(np.diff(got) > 0)                  # sorted, distinct
            assert np.isin(crossing, got).all()
            reach = 0.05
            close = np.flatnonzero((np.abs(sd[F]) <= reach).any(axis=1))
            assert np.isin(close, boxes.near_plane(p, n, reach)).all()
            total += len(got)
        assert total < 0.5 * 12 * len(F)                     # and it does cull
        X, z = cam.project(pose)
        for lo, hi in (([280, 100], [320, 140]), ([0, 0], [600, 600]), ([590, 0], [600, 5])):
            lo, hi = np.array(lo, float), np.array(hi, float)
            Xf = X[F]
            out = (np.all(Xf[..., 0] < lo[0], axis=1) | np.all(Xf[..., 0] > hi[0], axis=1)
                   | np.all(Xf[..., 1] < lo[1], axis=1) | np.all(Xf[..., 1] > hi[1], axis=1))
            need = np.flatnonzero(~out)
            assert np.isin(need, boxes.in_window(cam, lo, hi)).all()
        from sketchdeform.relaxation import faces_near_numpy
        rng = np.random.default_rng(4)
        a, b = pose.min(axis=0), pose.max(axis=0)
        for size in (0.0, 0.02, 0.2, 2.0):                   # a point .. the whole mesh
            c = rng.uniform(a, b)
            lo, hi = c - size * (b - a), c + size * (b - a)
            got = boxes.near_box(lo, hi)
            assert np.all(np.diff(got) > 0)
            need = faces_near_numpy(pose, F, lo, hi)
            assert np.isin(need, got).all() and (size > 1 or len(got) < len(F) // 2)


def test_window_queries_hold_every_face_for_cameras_anywhere():
    """Cameras all around, close up and inside the mesh's box (chunks behind and across the
    camera plane), and windows of every size: the faces a whole-mesh outcode test keeps are
    among the query's, and the stroke's candidate faces are the same with and without it."""
    V0, U, F, _ = bent_cylinder()
    boxes = spatial.mesh_boxes(U, spatial.face_groups(V0, F))
    rng = np.random.default_rng(11)
    centre = U.mean(axis=0)
    for k in range(24):
        eye = centre + rng.normal(size=3) * (0.05 if k % 4 == 0 else 1.5)
        cam = Camera.look_at(640, 480, eye, centre + rng.normal(size=3) * 0.1,
                             [0, 1, 0], rng.uniform(20, 90))
        X, z = cam.project(U)
        for _ in range(4):
            lo = rng.uniform(-50, 600, 2)
            hi = lo + rng.uniform(0.5, 400, 2)
            with np.errstate(invalid="ignore"):
                code = ((X[:, 0] < lo[0]).astype(np.uint8) | ((X[:, 0] > hi[0]) << 1)
                        | ((X[:, 1] < lo[1]) << 2) | ((X[:, 1] > hi[1]) << 3)).astype(np.uint8)
            code[~(z > 0)] = 0
            need = np.flatnonzero((code[F[:, 0]] & code[F[:, 1]] & code[F[:, 2]]) == 0)
            got = boxes.in_window(cam, lo, hi)
            assert np.all(np.diff(got) > 0) and np.isin(need, got).all()
            P = rng.uniform(lo, hi, size=(5, 2))
            assert np.array_equal(candidate_faces(U, F, cam, P),
                                  candidate_faces(U, F, cam, P, boxes=boxes))


@pytest.mark.parametrize("order", ["compact", "shuffled"])
def test_boxes_kept_from_the_last_pose_are_the_poses_own(order):
    """A pose that moves some vertices (a region, one vertex, the last chunk's, none, all,
    a NaN) gets the boxes a whole-mesh pass gives, bitwise, and the caller's array changed in
    place afterwards is seen as a new pose (the kept copy is the adjacency's own)."""
    V0, U, F, _ = bent_cylinder()
    if order == "shuffled":
        V0, F = shuffled(V0, F, 5)
        U = V0 + 0.01
    adj = vertex_adjacency(F, len(V0))
    rng = np.random.default_rng(4)
    V = V0.copy()
    poses = []
    for k in range(12):
        V = V.copy()
        if k == 1:
            pass                                                  # the same pose again
        elif k == 2:                                              # the last chunk's last
            chunk_order = adj.face_groups(V, F).order
            V[len(V) - 1 if chunk_order is None else chunk_order[-1]] += 0.5
        elif k == 3:
            V[:] = U                                              # every vertex
        elif k == 4:
            V[7, 1] = np.nan
        elif k == 5:
            V[7, 1] = 0.0
        else:
            rows = rng.choice(len(V), rng.integers(1, len(V) // 3), replace=False)
            V[rows] += rng.normal(scale=0.05, size=(len(rows), 3))
        poses.append(V)
    for V in poses:
        got = spatial.boxes_of(V, F, adj)
        want = spatial.mesh_boxes(V, adj.face_groups(V, F))
        assert np.array_equal(got.lo, want.lo, equal_nan=True)
        assert np.array_equal(got.hi, want.hi, equal_nan=True)
    V = poses[-1]
    V[:50] -= 1.0                                                 # changed in place
    got = spatial.boxes_of(V, F, adj)
    want = spatial.mesh_boxes(V, adj.face_groups(V, F))
    assert np.array_equal(got.lo, want.lo) and np.array_equal(got.hi, want.hi)


def test_plane_distance_of_a_subset_is_bitwise_the_whole_meshs():
    V, _ = cylinder_with(5000)
    idx = np.random.default_rng(2).choice(len(V), 777, replace=False)
    p, n = np.array([0.01, 0.4, -0.02]), np.array([0.3, 0.9, 0.1])
    assert np.array_equal(spatial.plane_distance(V[idx], p, n),
                          spatial.plane_distance(V, p, n)[idx])


def test_loops_cuts_regions_and_culls_are_bitwise_the_whole_meshs():
    V0, U, F, cam = bent_cylinder()
    V0, F0 = V0, F
    for V, F in ((U, F0), shuffled(U, F0, 4)):
        groups = spatial.face_groups(V0 if F is F0 else V, F)
        boxes = spatial.mesh_boxes(V, groups)
        for p, n in planes(V, 6, seed=7):
            a, b = plane_loops(V, F, p, n), plane_loops(V, F, p, n, boxes)
            for k in ("faces", "loop", "points", "point_loop", "edges"):
                assert np.array_equal(getattr(a, k), getattr(b, k)), k
            assert a.count == b.count
            for label in range(a.count):
                c0 = fuzzy_cut(V, F, a, label, p, n, 0.02)
                c1 = fuzzy_cut(V, F, a, label, p, n, 0.02, boxes)
                for k in ("edges", "pos", "neg", "faces", "points"):
                    assert np.array_equal(getattr(c0, k), getattr(c1, k)), k
        P = np.random.default_rng(8).uniform([200, 100], [400, 500], size=(25, 2))
        assert np.array_equal(candidate_faces(V, F, cam, P),
                              candidate_faces(V, F, cam, P, boxes=boxes))
    # the region of a stroke on the bent pose
    ref = cam.project(np.linspace([0, 0.25, 0.1], [0, 0.6, 0.1], 30))[0]
    _, C, _ = lift_reference(U, F0, cam, ref)
    adj = vertex_adjacency(F0, len(U))
    w = band_width(cam, C[0])
    r0 = region_of_interest(U, F0, C, adj, w)
    r1 = region_of_interest(U, F0, C, adj, w, boxes=spatial.boxes_of(U, F0, adj))
    assert np.array_equal(r0.labels, r1.labels)
    assert np.array_equal(r0.virtual_vertices, r1.virtual_vertices)


def test_small_and_odd_meshes():
    """Fewer vertices than a chunk, unreferenced vertices, no faces."""
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5.0]])
    F = np.array([[0, 1, 2]])
    boxes = spatial.mesh_boxes(V, spatial.face_groups(V, F))
    assert list(boxes.near_plane([0.5, 0, 0], [1.0, 0, 0])) == [0]
    assert plane_loops(V, F, [0.5, 0, 0], [1.0, 0, 0], boxes).count == 1
    assert plane_loops(V, F, [3.0, 0, 0], [1.0, 0, 0], boxes).count == 0
    far = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    boxes = spatial.mesh_boxes(far, spatial.face_groups(far, F))
    assert list(boxes.near_plane([3.0, 0, 0], [1.0, 0, 0])) == []
    assert list(boxes.near_plane([3.0, 0, 0], [1.0, 0, 0], reach=2.5)) == [0]
    empty = spatial.mesh_boxes(V, spatial.face_groups(V, np.zeros((0, 3), int)))
    assert len(empty.near_plane([0, 0, 0], [1.0, 0, 0])) == 0
    assert spatial.morton_order(np.zeros((0, 3))).shape == (0,)


def test_adjacency_keeps_the_groups_per_faces_array():
    V, F = cylinder_with(3000)
    adj = vertex_adjacency(F, len(V))
    g = adj.face_groups(V, F)
    assert adj.face_groups(V + 1.0, F) is g                 # same faces: kept across poses
    assert adj.face_groups(V, F.copy()) is not g            # other faces: built again
