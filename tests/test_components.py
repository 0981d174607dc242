"""Separate components of an artist's model (eyes, teeth, nails, clothes) move with the part
they sit on, rigidly; components elsewhere stay bitwise (issue: real characters)."""
import numpy as np
import pytest

from helpers import SHARED, diag
from sketchdeform import api
from sketchdeform.builtin_meshes import cylinder
from sketchdeform.camera import Camera
from sketchdeform.region_of_interest import RIGID, STATIC, region_of_interest


def sphere(centre, r, n=12):
    """A closed UV sphere (its own component)."""
    th = np.linspace(0, np.pi, n + 1)[1:-1]
    ph = np.linspace(0, 2 * np.pi, 2 * n, endpoint=False)
    T, P = np.meshgrid(th, ph, indexing="ij")
    ring = np.column_stack([np.sin(T).ravel() * np.cos(P).ravel(), np.cos(T).ravel(),
                            np.sin(T).ravel() * np.sin(P).ravel()])
    V = np.vstack([[0, 1, 0], ring, [0, -1, 0]]) * r + centre
    m, k = len(th), 2 * n
    F = [[0, 1 + (j + 1) % k, 1 + j] for j in range(k)]
    for i in range(m - 1):
        for j in range(k):
            a, b = 1 + i * k + j, 1 + i * k + (j + 1) % k
            F += [[a, b, b + k], [a, b + k, a + k]]
    last = len(V) - 1
    F += [[last, 1 + (m - 1) * k + j, 1 + (m - 1) * k + (j + 1) % k] for j in range(k)]
    return V, np.asarray(F)


def join(*meshes):
    Vs, Fs, off = [], [], 0
    for V, F in meshes:
        Vs.append(V)
        Fs.append(F + off)
        off += len(V)
    return np.vstack(Vs), np.vstack(Fs).astype(np.int32)


@pytest.fixture(scope="module")
def head():
    """A neck and head (a capped cylinder), two eyes sunk into its front near the top, a tooth
    inside, and a ball that lies beside the body far below (not on the head)."""
    body = cylinder(0.1, 1.0, 32, 65)
    eyes = [sphere([x, 0.85, 0.085], 0.025) for x in (-0.04, 0.04)]
    tooth = sphere([0.0, 0.75, 0.05], 0.015)
    ball = sphere([0.2, 0.15, 0.0], 0.05)
    V, F = join(body, *eyes, tooth, ball)
    n0 = len(body[0])
    sizes = [len(m[0]) for m in (*eyes, tooth, ball)]
    cuts = np.cumsum([n0] + sizes)
    parts = {"eye0": np.arange(cuts[0], cuts[1]), "eye1": np.arange(cuts[1], cuts[2]),
             "tooth": np.arange(cuts[2], cuts[3]), "ball": np.arange(cuts[3], cuts[4])}
    return V, F, parts


CAM = Camera.look_at(600, 600, [0, 0.5, 3], [0, 0.5, 0], [0, 1, 0], 30)


def strokes(top_x):
    ref = CAM.project(np.array([[0, 0.45, 0.1], [0, 0.7, 0.1], [0, 1.05, 0.1]]))[0]
    x0, y0 = ref[0]
    tgt = np.array([[x0, y0], [x0 + 0.3 * top_x, y0 - 60], [x0 + top_x, ref[-1][1] + 40]])
    return ref, tgt


def pairwise(X):
    return np.linalg.norm(X[:, None] - X[None], axis=2)


def test_components_on_the_moving_part_move_rigidly_and_the_others_stay(head):
    V, F, parts = head
    ref, tgt = strokes(120)
    U = api.bend(V, F, CAM, ref, tgt)
    d = diag(V)
    for name in ("eye0", "eye1", "tooth"):
        idx = parts[name]
        assert np.abs(U[idx] - V[idx]).max() > 0.02 * d, name         # it moved
        err = np.abs(pairwise(U[idx]) - pairwise(V[idx])).max()
        assert err < 1e-9 * d, (name, err)                            # rigidly
    ball = parts["ball"]
    assert np.array_equal(U[ball], V[ball])                           # bitwise still


def test_an_eye_stays_in_its_socket(head):
    """The eye's centre keeps its distance to the head's surface: it turns with the head."""
    V, F, parts = head
    ref, tgt = strokes(120)
    U = api.bend(V, F, CAM, ref, tgt)
    body = np.arange(parts["eye0"][0])
    for name in ("eye0", "eye1"):
        idx = parts[name]
        c0, c1 = V[idx].mean(axis=0), U[idx].mean(axis=0)
        near = body[np.argsort(np.linalg.norm(V[body] - c0, axis=1))[:20]]
        before = np.linalg.norm(V[near] - c0, axis=1)
        after = np.linalg.norm(U[near] - c1, axis=1)
        assert np.abs(after - before).max() < 0.15 * 0.1, name        # within 15 % of r


def test_a_component_on_the_rigid_part_joins_it(head):
    """With the stroke ending below the eyes, the head beyond the end cut is rigid, and the
    eyes are one body with it."""
    V, F, parts = head
    C = np.array([[0, 0.3, 0.1], [0, 0.5, 0.1], [0, 0.7, 0.1]])
    r = region_of_interest(V, F, C)
    top = np.flatnonzero((V[:, 1] > 0.78) & (np.arange(len(V)) < parts["eye0"][0]))
    assert np.all(r.labels[top] == RIGID)
    for name in ("eye0", "eye1"):
        assert np.all(r.labels[parts[name]] == RIGID)
        assert np.all(r.parts[parts[name]] == r.parts[top[0]])
    assert np.all(r.labels[parts["ball"]] == STATIC)


def test_without_reach_components_stay(head, monkeypatch):
    from sketchdeform import tolerances
    V, F, parts = head
    monkeypatch.setattr(tolerances, "ATTACH_REACH", 0.0)
    ref, tgt = strokes(120)
    U = api.bend(V, F, CAM, ref, tgt)
    for name in ("eye0", "eye1", "tooth", "ball"):
        assert np.array_equal(U[parts[name]], V[parts[name]])


def test_ogre_head_tilt_takes_the_eyes_and_teeth():
    """../shared/meshes/ogre.obj: the eyes, teeth and gums are components of their own; a head
    tilt turns them with the head, the loincloth and the nails stay bitwise."""
    p = SHARED / "meshes" / "ogre.obj"
    if not p.is_file():
        pytest.skip(f"{p} not present (../shared is only beside a developer's checkout)")
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from sketchdeform.meshio import load_mesh
    V, F = load_mesh(str(p))
    n = len(V)
    A = coo_matrix((np.ones(F.size), (F.ravel(), F[:, [1, 2, 0]].ravel())), shape=(n, n))
    _, comp = connected_components(A, directed=False)
    cam = Camera.look_at(800, 600, [0, 25, 40], [0, 25, 0], [0, 1, 0], 30)
    ref = np.array([[400, 310], [400, 200], [400, 110]], float)
    tgt = np.array([[400, 310], [430, 210], [490, 140]], float)
    U = api.bend(V, F, cam, ref, tgt)
    moved = np.any(U != V, axis=1)
    head_parts = [c for c in np.unique(comp) if V[comp == c, 1].min() > 25]  # eyes, teeth
    assert len(head_parts) >= 20
    for c in head_parts:
        idx = np.flatnonzero(comp == c)
        assert moved[idx].all(), c
        err = np.abs(pairwise(U[idx[::7]]) - pairwise(V[idx[::7]])).max()
        assert err < 1e-9 * diag(V), (c, err)
    low = [c for c in np.unique(comp) if V[comp == c, 1].max() < 20]          # cloth, nails
    for c in low:
        assert not moved[comp == c].any(), c


@pytest.fixture(scope="module")
def lidded():
    return lidded_head()


def lidded_head():
    """The head above with a lid over each eye (a second ball passing into the eye) and a
    tooth set into a gum (a flattened ball the tooth passes into)."""
    body = cylinder(0.1, 1.0, 32, 65)
    pieces = {}
    for k, x in enumerate((-0.04, 0.04)):
        pieces[f"eye{k}"] = sphere([x, 0.85, 0.085], 0.025)
        pieces[f"lid{k}"] = sphere([x, 0.872, 0.085], 0.02)
    gum = sphere([0.0, 0.74, 0.05], 0.03)
    pieces["gum"] = (gum[0] * [1, 0.4, 1] + [0, 0.74 * 0.6, 0], gum[1])
    pieces["tooth"] = sphere([0.0, 0.755, 0.05], 0.012)
    names = list(pieces)
    V, F = join(body, *(pieces[n] for n in names))
    cuts = np.cumsum([len(body[0])] + [len(pieces[n][0]) for n in names])
    idx = {n: np.arange(cuts[i], cuts[i + 1]) for i, n in enumerate(names)}
    return V, F, idx


def rigid_error(U, V, idx):
    return float(np.abs(pairwise(U[idx]) - pairwise(V[idx])).max())


@pytest.mark.parametrize("drag", [False, True])
def test_pieces_that_touch_move_as_one_body(lidded, drag):
    """An eye and its lid, a tooth and its gum: each pair keeps its placement exactly (one
    rigid motion), so a bend cannot push one through the other; the exact update and the
    live drag's preview alike."""
    V, F, idx = lidded
    ref, tgt = strokes(120)
    pre = api.bend_precomputation(V, F, CAM, ref)
    U = api.bend_update(pre, tgt, drag=drag)
    d = diag(V)
    for a, b in (("eye0", "lid0"), ("eye1", "lid1"), ("gum", "tooth")):
        both = np.concatenate([idx[a], idx[b]])
        assert np.abs(U[both] - V[both]).max() > 0.02 * d, a       # they moved
        assert rigid_error(U, V, both) < 1e-9 * d, (a, b)          # as one body
    # the two eyes do not touch: each has its own motion, so they need not keep their distance
    assert rigid_error(U, V, np.concatenate([idx["eye0"], idx["eye1"]])) > 1e-6 * d


def test_the_reference_as_target_leaves_every_piece_bitwise(lidded):
    V, F, _ = lidded
    ref, _ = strokes(120)
    U = api.bend(V, F, CAM, ref, ref)
    assert np.array_equal(U, V)


def test_a_twist_turns_the_pieces_rigidly_and_a_scale_scales_them_uniformly(lidded):
    V, F, idx = lidded
    ref = CAM.project(np.array([[0, 0.45, 0.1], [0, 0.7, 0.1], [0, 0.97, 0.1]]))[0]
    d = diag(V)
    U = api.twist(V, F, CAM, ref, angle=60.0)
    for name in ("eye0", "lid0", "tooth"):
        assert np.abs(U[idx[name]] - V[idx[name]]).max() > 0.005 * d, name
        assert rigid_error(U, V, idx[name]) < 1e-9 * d, name
    U = api.scale(V, F, CAM, ref, [[0.0, 1.0], [0.5, 1.6], [1.0, 1.6]])
    for name in ("eye0", "gum"):
        i = idx[name]
        ratio = pairwise(U[i])[np.triu_indices(len(i), 1)] / pairwise(V[i])[np.triu_indices(
            len(i), 1)]
        assert ratio.min() > 1.05, name                       # it grew with the head
        assert ratio.max() - ratio.min() < 1e-9, name          # by one factor: its shape kept


def test_with_edges_adds_edges_once_and_both_ways():
    from sketchdeform.topology import vertex_adjacency
    F = np.array([[0, 1, 2]])
    adj = vertex_adjacency(F, 5)
    out = adj.with_edges([[3, 4], [0, 1], [4, 3]])
    assert out is not adj and adj.indices.tolist() == [1, 2, 0, 2, 0, 1]
    got = {(i, int(j)) for i in range(5) for j in out.indices[out.indptr[i]:out.indptr[i + 1]]}
    assert got == {(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1), (3, 4), (4, 3)}
    assert adj.with_edges(np.zeros((0, 2))) is adj


@pytest.mark.parametrize("top_x", [60, 200])
def test_pieces_stay_out_of_the_skin_they_sit_in(lidded, top_x):
    """Faces that newly pass through others after a bend of the lidded head: the pieces follow
    the skin under them (the old way, a rigid part per piece at the curve point nearest its
    centre, added 145 and 49 here)."""
    from sketchdeform.quality import self_intersecting_faces
    V, F, _ = lidded
    ref, tgt = strokes(top_x)
    U = api.bend(V, F, CAM, ref, tgt)
    before, after = self_intersecting_faces(V, F), self_intersecting_faces(U, F)
    assert int((after & ~before).sum()) <= 15


def test_the_fit_leaves_a_piece_with_a_non_finite_row_as_it_is():
    from sketchdeform.region_of_interest import Region
    from sketchdeform.skinning import AttachedPieces
    V = np.random.default_rng(1).normal(size=(8, 3))
    region = Region(np.ones(8, np.int8), np.zeros(0, int), np.zeros(0, int), None,
                    attached=np.arange(8), attached_starts=np.array([0, 4, 8]))
    pieces = AttachedPieces.of(V, region)
    U = V + [1.0, 2.0, 3.0]
    U[5, 1] = np.nan
    want = U.copy()
    pieces.fit(U, V)
    assert np.allclose(U[:4], V[:4] + [1.0, 2.0, 3.0], atol=1e-12)  # a translation: exact
    assert np.array_equal(U[4:], want[4:], equal_nan=True)         # the other left alone


def test_with_edges_is_the_sparse_matrix_s_adjacency_on_every_row_kept():
    """The merge (``VertexAdjacency.with_edges``) against the whole mesh's sparse matrix
    (``with_edges_sparse``): a cylinder's adjacency (the kernel's and numpy's) with random
    edges, repeats, both directions, self loops and edges already there; the same arrays, and
    with ``rows`` the same neighbours on those rows and none on the others."""
    from sketchdeform.builtin_meshes import cylinder_with
    from sketchdeform.topology import vertex_adjacency, vertex_adjacency_numpy
    rng = np.random.default_rng(8)
    V, F = cylinder_with(20_000)
    for adj in (vertex_adjacency(F, len(V)), vertex_adjacency_numpy(F, len(V))):
        for m in (1, 40, 3000):
            E = rng.integers(0, len(V), (m, 2))
            E = np.vstack([E, E[: m // 2, ::-1], E[:3], [[7, 7]], F[:m, :2]])
            want = adj.with_edges_sparse(E)
            got = adj.with_edges(E)
            assert got.indptr.dtype == want.indptr.dtype and np.array_equal(got.indptr,
                                                                            want.indptr)
            assert got.indices.dtype == want.indices.dtype and np.array_equal(got.indices,
                                                                              want.indices)
            rows = np.unique(np.concatenate([rng.choice(len(V), 500), E[: m // 2, 0]]))
            part = adj.with_edges(E, rows=rows)
            count = np.diff(part.indptr)
            assert not count[np.setdiff1d(np.arange(len(V)), rows)].any()
            assert np.array_equal(count[rows], np.diff(want.indptr)[rows])
            q, pos = part.entries(rows)
            qw, posw = want.entries(rows)
            assert np.array_equal(q, qw) and np.array_equal(part.indices[pos],
                                                            want.indices[posw])
