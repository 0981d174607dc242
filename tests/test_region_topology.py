"""Region of interest on harder surfaces (paper 4.2, 4.2.1, 4.3): higher genus, open
boundaries, a limb beside the body, fuzzy min-cuts and the user's cut lines."""
import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial.distance import pdist

from helpers import diag, shared_mesh
from sketchdeform.bend import SketchPlane, bend_precomputation, bend_solve
from sketchdeform.cuts import CutPlane, fuzzy_cut, loop_cut, plane_loops
from sketchdeform.meshio import implicit_mesh as implicit
from sketchdeform.region_of_interest import REGION, RIGID, STATIC, region_of_interest
from sketchdeform.topology import components_without_edges, vertex_adjacency


def euler(F):
    E = np.unique(np.sort(np.vstack([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1), axis=0)
    return len(np.unique(F)) - len(E) + len(F)


def torus(cx):
    return f"sqrt((sqrt((x-({cx}))^2+y^2)-0.45)^2+z^2)-0.15"


LIMB = "sqrt((x-min(max(x,{a}),1.6))^2+y^2+z^2)-0.1"      # a capsule along +x, to x = 1.6
BODIES = {0: f"min(sqrt(x^2+y^2+z^2)-0.6, {LIMB.format(a=0.5)})",
          1: f"min({torus(0.5)}, {LIMB.format(a=0.9)})",
          2: f"min(min({torus(-0.4)}, {torus(0.5)}), {LIMB.format(a=0.9)})"}


def pieces(F, mask):
    """Number of connected pieces of the vertices in ``mask`` (joined by mesh edges)."""
    E = np.vstack([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    E = E[mask[E].all(axis=1)]
    n = len(mask)
    G = sp.coo_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(n, n))
    lab = connected_components(G, directed=False)[1]
    return len(np.unique(lab[mask]))


def bend_checks(V, F, C, region, angle=0.7):
    """Bend by a rotated target; static vertices bitwise, nothing outside region and rigid
    parts moves, every rigid part keeps its pairwise distances, the region moves."""
    e1 = (C[-1] - C[0]) / np.linalg.norm(C[-1] - C[0])
    e2 = np.cross(e1, [0.0, 0.0, 1.0] if abs(e1[2]) < 0.9 else [1.0, 0.0, 0.0])
    e2 /= np.linalg.norm(e2)
    plane = SketchPlane(C[0].copy(), e1, e2, np.cross(e1, e2))
    c, s = np.cos(angle), np.sin(angle)
    D = C - C[0]
    T = C[0] + np.outer(D @ e1, c * e1 + s * e2) + np.outer(D @ e2, -s * e1 + c * e2)
    U = bend_solve(bend_precomputation(V, C, plane, region), T)
    moved = np.flatnonzero((U != V).any(axis=1))
    assert len(moved) > 0
    assert np.all(region.labels[moved] != STATIC)
    st = region.labels == STATIC
    assert U[st].tobytes() == V[st].tobytes()
    rng = np.random.default_rng(0)
    for idx in region.rigid_parts:
        k = idx if len(idx) <= 300 else rng.choice(idx, 300, replace=False)
        assert np.abs(pdist(U[k]) - pdist(V[k])).max() <= 1e-9 * diag(V)
    return U


@pytest.mark.parametrize("genus", [0, 1, 2])
def test_limb_on_bodies_of_genus_0_1_2(genus):
    V, F = implicit(BODIES[genus], (-1.1, -0.7, -0.7), (1.8, 0.7, 0.7), 0.025)
    assert euler(F) == 2 - 2 * genus
    C = np.array([[1.2, 0.0, 0.0], [1.35, 0.0, 0.0], [1.5, 0.0, 0.0]])
    for width in (0.0, 0.02):
        r = region_of_interest(V, F, C, width=width)
        x = V[:, 0]
        reg, rig, st = (r.labels == k for k in (REGION, RIGID, STATIC))
        assert pieces(F, reg) == 1 and pieces(F, rig) == 1
        assert np.all(st[x < 1.1]) and np.all(rig[x > 1.55]) and np.all(reg[(x > 1.25) &
                                                                          (x < 1.45)])
        assert np.all((x[reg] > 1.2 - 0.03) & (x[reg] < 1.5 + 0.03))   # bounded by the cuts
        bend_checks(V, F, C, r)


def test_arm_beside_the_torso_gets_only_the_arm():
    torso = "sqrt(x^2+(y-min(max(y,-0.5),0.5))^2+z^2)-0.3"
    shoulder = "sqrt((x-min(max(x,0),0.47))^2+(y-0.45)^2+z^2)-0.12"
    arm = "sqrt((x-0.47)^2+(y-min(max(y,-0.4),0.45))^2+z^2)-0.12"   # 0.05 from the torso
    V, F = implicit(f"min(min({torso},{shoulder}),{arm})", (-0.5, -0.9, -0.5), (0.7, 0.9, 0.5),
                    0.015)
    C = np.array([[0.47, 0.15, 0.0], [0.47, -0.05, 0.0], [0.47, -0.25, 0.0]])
    for width in (0.0, 0.02):
        r = region_of_interest(V, F, C, width=width)
        reg = r.labels == REGION
        assert reg.any() and np.all(V[reg, 0] > 0.3)          # nothing of the torso
        assert pieces(F, reg) == 1
        assert np.all(r.labels[V[:, 0] < 0.25] == STATIC)
        rig = r.labels == RIGID
        assert rig.any() and np.all(V[rig, 0] > 0.3) and np.all(V[rig, 1] < -0.2)
        bend_checks(V, F, C, r)


def tongue_sheet():
    """An open flat sheet: a 20 x 10 body with a 4 x 20 tongue (a limb) on top, unit cells."""
    X, Y = np.meshgrid(np.arange(21.0), np.arange(31.0), indexing="ij")
    V = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)]) * 0.05
    def vid(i, j):
        return i * 31 + j
    quads = [(i, j) for i in range(20) for j in range(30)
             if j < 10 or 8 <= i < 12]
    F = []
    for i, j in quads:
        a, b, c, d = vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)
        F += [(a, b, c), (a, c, d)]
    F = np.array(F)
    used = np.unique(F)
    remap = np.full(len(V), -1)
    remap[used] = np.arange(len(used))
    return V[used], remap[F]


def test_open_surface_cuts_are_strips():
    V, F = tongue_sheet()
    C = np.array([[0.5, 0.7, 0.0], [0.5, 1.0, 0.0], [0.5, 1.3, 0.0]])   # up the tongue
    loops = plane_loops(V, F, C[0], np.array([0.0, 1.0, 0.0]))
    assert loops.count == 1 and len(loops.loop_faces(0)) > 0    # one strip, edge to edge
    for width in (0.0, 0.02):
        r = region_of_interest(V, F, C, width=width)
        y = V[:, 1]
        assert np.all(r.labels[y < 0.65] == STATIC)
        assert np.all(r.labels[y > 1.36] == RIGID)
        assert np.all(r.labels[(y > 0.75) & (y < 1.25)] == REGION)
        assert pieces(F, r.labels == REGION) == 1
        bend_checks(V, F, C, r)


def test_fuzzy_cut_straightens_a_tilted_plane():
    from sketchdeform.builtin_meshes import cylinder
    V, F = cylinder(0.1, 1.0, 64, 129)
    a = np.radians(25)
    n = np.array([0.0, np.cos(a), np.sin(a)])          # a plane tilted 25 degrees
    p = np.array([0.0, 0.5, 0.0])
    loops = plane_loops(V, F, p, n)
    lab = loops.nearest(p)
    plain = loop_cut(V, F, loops, lab, p, n)
    fuzzy = fuzzy_cut(V, F, loops, lab, p, n, 0.06)
    def span(c):
        return np.ptp(V[c.pos, 1])
    assert span(fuzzy) < 0.5 * span(plain)            # the band lets it cut square across
    sd = (V[np.unique(fuzzy.edges)] - p) @ n
    assert np.abs(sd).max() <= 0.06 + 1.0 / 128           # and it stays in the band
    adj = vertex_adjacency(F, len(V))
    comp = components_without_edges(adj, fuzzy.edges)
    assert len(np.unique(comp)) == 2                   # it separates the tube in two
    assert np.array_equal(fuzzy.centre, plain.centre)  # the virtual vertex stays the plane's


def test_cut_lines_make_rigid_parts(cyl):
    V, F = cyl
    C = np.array([[0.0, 0.1, 0.1], [0.0, 0.5, 0.1], [0.0, 1.2, 0.1]])    # past the top
    plane = CutPlane(np.array([0.0, 0.7, 0.0]), np.array([0.0, 1.0, 0.0]),
                     lambda loops: loops.nearest(np.array([0.0, 0.7, 0.1])))
    r = region_of_interest(V, F, C, partitions=[plane])
    y = V[:, 1]
    assert r.virtual_vertex is None and len(r.virtual_vertices) == 1
    assert np.all(r.labels[y > 0.72] == RIGID) and np.all(r.labels[(y > 0.15) & (y < 0.68)]
                                                          == REGION)
    assert abs(r.virtual_vertices[0, 1] - 0.7) < 1e-9
    assert len(r.cut_faces) > 0
    U = bend_checks(V, F, C, r)
    # the piece beyond the cut line moves as one body
    top = r.rigid_parts[0]
    assert np.abs(pdist(U[top[::7]]) - pdist(V[top[::7]])).max() < 1e-12


def test_cut_line_next_to_the_end_joins_the_end_part(cyl):
    V, F = cyl
    C = np.array([[0.0, 0.1, 0.1], [0.0, 0.5, 0.1], [0.0, 0.8, 0.1]])
    plane = CutPlane(np.array([0.0, 0.6, 0.0]), np.array([0.0, 1.0, 0.0]),
                     lambda loops: loops.nearest(np.array([0.0, 0.6, 0.1])))
    r = region_of_interest(V, F, C, partitions=[plane])
    # between the cut line and the end cut: rigid with the end part (one transform, no tear)
    assert len(r.virtual_vertices) == 1 and np.all(r.labels[V[:, 1] > 0.62] == RIGID)
    bend_checks(V, F, C, r)


def test_three_holes_genus_3_cut_through_a_hole():
    V, F = shared_mesh("3holes.off")
    # the start plane x = 0.76 passes through the third hole: two loops (the bars above and
    # below it); the bar the stroke starts on does not separate alone (paper 4.2)
    C = np.array([[0.76, 0.66, 0.65], [0.95, 0.66, 0.65]])
    loops = plane_loops(V, F, C[0], np.array([1.0, 0.0, 0.0]))
    assert loops.count == 2
    r = region_of_interest(V, F, C)
    x = V[:, 0]
    assert np.all(r.labels[x < 0.75] == STATIC)
    assert np.all(r.labels[(x > 0.78) & (x < 0.93)] == REGION)
    assert pieces(F, r.labels == REGION) == 1
    bend_checks(V, F, C, r)


def limb_curve(V, up, frac_top=0.3, frac_end=0.06):
    """A curve down the limb under the mesh's lowest vertex along ``up``."""
    up = np.asarray(up, float)
    h = float(np.ptp(V @ up))
    foot = V[np.argmin(V @ up)]
    return np.array([foot + up * frac_top * h, foot + up * frac_end * h])


@pytest.mark.parametrize("name, up", [("horse.ply", (0, 0, 1)), ("armadillo.obj", (0, 1, 0))])
def test_legs_of_real_meshes(name, up):
    V, F = shared_mesh(name)
    C = limb_curve(V, up)
    band = 0.005 * diag(V)
    r = region_of_interest(V, F, C, width=band)
    reg, rig = r.labels == REGION, r.labels == RIGID
    assert pieces(F, reg) == 1 and pieces(F, rig) == 1
    assert reg.sum() < 0.1 * len(V) and rig.sum() < 0.05 * len(V)   # a leg, not the body
    h = V @ np.asarray(up, float)
    assert np.all(h[reg] < h.min() + 0.32 * np.ptp(h))
    bend_checks(V, F, C, r)


@pytest.mark.parametrize("name", ["fertility.off", "lion.off"])
def test_genus_4_and_open_real_meshes(name):
    V, F = shared_mesh(name)
    ax = int(np.argmax(np.ptp(V, axis=0)))
    e = np.eye(3)[ax]
    lo, hi = V[:, ax].min(), V[:, ax].max()
    tip = V[np.argmax(V[:, ax])]
    C = np.array([tip - e * 0.25 * (hi - lo), tip - e * 0.08 * (hi - lo)])
    r = region_of_interest(V, F, C, width=0.005 * diag(V))
    assert pieces(F, r.labels == REGION) == 1
    bend_checks(V, F, C, r)


def session_case(name):
    from helpers import STROKES
    from sketchdeform.meshio import load_mesh
    from sketchdeform.session import read_session
    s = read_session(STROKES / f"{name}.strokes.json")
    V, F = load_mesh(s.mesh_path())
    return V, F, s.operations[0]


def rigid_parts_hold(V, U, region):
    for idx in region.rigid_parts:
        assert np.abs(pdist(U[idx]) - pdist(V[idx])).max() <= 1e-9 * diag(V)


def test_cow_foot_cut_off_at_the_ankle_stays_rigid():
    from sketchdeform.sketch import sketch_bend_precomputation, sketch_bend_solve
    V, F, op = session_case("cow_leg_foot")
    pre = sketch_bend_precomputation(V, F, op.camera, op.reference, partition=op.partition)
    U = sketch_bend_solve(pre, op.target)
    r = pre.region
    # every vertex of the leg drawn below the cut line (the foot) is rigid
    uv, _ = op.camera.project(V)
    leg = (uv[:, 0] > 300) & (uv[:, 0] < 350) & (V[:, 0] > 0) & (V[:, 2] > 0)
    foot = leg & (uv[:, 1] > 500)
    assert foot.sum() > 10 and np.all(r.labels[foot] == RIGID)
    assert np.any(r.labels[leg & (uv[:, 1] < 490)] == REGION)
    rigid_parts_hold(V, U, r)
    st = r.labels == STATIC
    assert U[st].tobytes() == V[st].tobytes()
    # without the cut line the same stroke bends the foot too
    plain = sketch_bend_precomputation(V, F, op.camera, op.reference)
    assert np.any(plain.region.labels[foot] == REGION)


def test_back_bend_with_four_legs_cut_off():
    from sketchdeform.sketch import sketch_bend_precomputation, sketch_bend_solve
    V, F, op = session_case("quadruped_back")
    pre = sketch_bend_precomputation(V, F, op.camera, op.reference, partition=op.partition)
    U = sketch_bend_solve(pre, op.target)
    r = pre.region
    feet = V[:, 1] < -0.5
    assert np.all(r.labels[feet] == RIGID)
    # four legs below the cut lines, each a rigid body of its own with its own virtual vertex
    # (and the front end beyond the end cut: part 0)
    assert len(r.virtual_vertices) == 5
    assert len(np.unique(r.parts[feet])) == 4 and 0 not in r.parts[feet]
    assert np.allclose(r.virtual_vertices[1:, 1], -0.42, atol=0.03)
    assert pieces(F, r.labels == REGION) == 1
    rigid_parts_hold(V, U, r)
    st = r.labels == STATIC
    assert st.any() and U[st].tobytes() == V[st].tobytes()
    # each leg turns with the back where it hangs: the front legs more than the hind ones
    turn = []
    for g in range(1, 5):
        idx = r.rigid_parts[g]
        a = U[idx[np.argmax(V[idx, 1])]] - U[idx[np.argmin(V[idx, 1])]]
        turn.append((r.virtual_vertices[g, 0], np.degrees(np.arctan2(abs(a[0]), abs(a[1])))))
    turn.sort()
    assert turn[-1][1] > turn[0][1] + 5


def test_implicit_meshes_are_cached_bitwise(tmp_path, monkeypatch):
    """A builtin implicit mesh is marched once per machine: the cached arrays are the
    computed ones, bitwise, and a cache that cannot be written is passed by."""
    from sketchdeform import meshio
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    args = ("x*x + y*y + z*z - 0.25", (-0.6, -0.6, -0.6), (0.6, 0.6, 0.6), 0.05)
    fresh = meshio._marching_cubes(*args)
    first = meshio.implicit_mesh(*args)
    assert list((tmp_path / "sketchdeform" / "builtin").glob("*.npz"))
    again = meshio.implicit_mesh(*args)
    for a, b, c in zip(fresh, first, again, strict=True):
        assert np.array_equal(a, b) and np.array_equal(b, c) and a.dtype == c.dtype
    monkeypatch.setenv("XDG_CACHE_HOME", "/proc/no-such-folder")
    assert np.array_equal(meshio.implicit_mesh(*args)[0], fresh[0])
