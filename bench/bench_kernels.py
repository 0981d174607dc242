"""The compiled kernels beside their numpy references, phase by phase, in one run.

    python bench/bench_kernels.py [--sizes 100000 1000000] [--repeat 5]

Per size (the generated cylinder, the bench's long stroke's band for the smoothing system):
the vertex adjacency, the weld of a mesh with nothing to weld (hashed against the sort of
whole rows), the smoothing system's rows, a stable sort of random keys, the long stroke's
drag through its smoothing basis, and the joint relaxation's faces and pairs near the region
and its fold check of the bend (which folds nothing); then the band graph of the short
stroke's larger fuzzy cut, its pieces through the patches and its joint relaxation (its bend
folds the cap's rim: the patches' crossing tests and the faces near them); min and median of
``--repeat`` runs each, the kernel's and numpy's alternating. Nothing here gates a test.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_bend import times  # noqa: E402  (the benches' one timer)


def ms(v):
    return f"{v[0] * 1e3:.1f} / {v[1] * 1e3:.1f} ms"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[100_000, 1_000_000])
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    from bench_bend import case

    from sketchdeform import compiled, cuts, parallel, relaxation, topology
    from sketchdeform.bend import drag_solve
    from sketchdeform.sketch import sketch_bend_precomputation, target_of
    from sketchdeform.smoothing import smoothing_precomputation
    if compiled.library() is None:
        raise SystemExit("the compiled kernels are not built: pip install -e . or "
                         "sketchdeform build-plugin")
    print(f"{os.cpu_count()} cores; min / median of {a.repeat} runs\n")
    print("| mesh | phase | compiled | numpy | numpy / compiled |")
    print("|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    for n in a.sizes:
        V, F, cam, ref, tgt = case(n, "long")
        adj = topology.vertex_adjacency(F, len(V))
        pre = sketch_bend_precomputation(V, F, cam, ref, adjacency=adj)
        with parallel.blas_threads():
            pre.prepare_drag()
        T = target_of(pre, tgt)
        band = np.flatnonzero((V[:, 1] > 0.1) & (V[:, 1] < 0.8))
        movable = pre.region.labels == 1
        rel = relaxation.relaxation_precomputation(V, F, movable)
        U = pre.drag(tgt)
        keys = rng.integers(0, 2**40, 2 * n)

        def numpy(fn):
            def run():
                os.environ["SKETCHDEFORM_KERNELS"] = "numpy"
                try:
                    fn()
                finally:
                    del os.environ["SKETCHDEFORM_KERNELS"]
            return run
        cases = [
            ("vertex adjacency", lambda: topology.vertex_adjacency(F, len(V)),
             lambda: topology.vertex_adjacency_numpy(F, len(V))),
            ("connected components (whole mesh)",
             lambda: topology._components(adj.indptr, adj.indices, adj.n),
             lambda: topology._components_scipy(adj.indptr, adj.indices, adj.n, True)),
            ("weld (nothing to weld)", lambda: topology.weld(V, F),
             lambda: topology.weld_exact(V, F)),
            (f"smoothing system ({len(band) // 1000}k rows)",
             lambda: smoothing_precomputation(V, adj, band),
             numpy(lambda: smoothing_precomputation(V, adj, band))),
            (f"stable sort of {2 * n // 1000}k random keys", lambda: compiled.stable_argsort(keys),
             lambda: np.argsort(keys, kind="stable")),
            (f"bend drag through the basis ({len(pre.data.idx) // 1000}k rows)",
             lambda: drag_solve(pre.data, T), numpy(lambda: drag_solve(pre.data, T))),
            (f"faces and pairs a bend can fold ({movable.sum() // 1000}k movable)",
             lambda: relaxation.region_faces(F, len(V), movable),
             lambda: relaxation.region_faces_numpy(F, len(V), movable)),
            (f"the fold check ({len(rel.fa) // 1000}k pairs)",
             lambda: relaxation.folded_pairs(rel, U),
             lambda: np.flatnonzero(relaxation.folds(rel, U))),
        ]
        sV, sF, scam, sref, stgt = case(n, "short")
        graphs: list = []                   # the short stroke's fuzzy cuts' band graphs
        pieces: list = []                   # and its pieces through the patches
        real, real_pieces = cuts.band_graph, topology._components_of_patches
        cuts.band_graph = lambda *g: graphs.append(g) or real(*g)
        topology._components_of_patches = lambda *c: pieces.append(c) or real_pieces(*c)
        sadj = topology.vertex_adjacency(sF, len(sV))
        sadj.patches()                      # (a session's second stroke on: kept per mesh)
        try:
            short = sketch_bend_precomputation(sV, sF, scam, sref, adjacency=sadj)
        finally:
            cuts.band_graph, topology._components_of_patches = real, real_pieces
        g = max(graphs, key=lambda g: len(g[2]))
        cases.append((f"a fuzzy cut's band graph ({len(g[2]) // 1000}k candidate faces)",
                      lambda: compiled.band_graph(*g), lambda: cuts.band_graph_numpy(*g)))
        if pieces:
            c = pieces[0]
            cases.append((f"the pieces through the patches ({len(c[2])} cut pairs)",
                          lambda: real_pieces(*c),
                          lambda: topology._components_of_patches_numpy(*c)))
        srel = relaxation.relaxation_precomputation(sV, sF, short.region.labels == 1)
        raw = short.drag(stgt)
        cases.append((f"the short stroke's joint relaxation "
                      f"({len(relaxation.folded_pairs(srel, raw))} folded pairs)",
                      lambda: relaxation.relaxed(srel, raw),
                      numpy(lambda: relaxation.relaxed(srel, raw))))
        for name, fast, ref in cases:
            fast(), ref()                                   # warm
            tf, tr = times(fast, a.repeat)[0], times(ref, a.repeat)[0]
            print(f"| cylinder {len(V) // 1000}k | {name} | {ms(tf)} | {ms(tr)} | "
                  f"{tr[0] / tf[0]:.1f}x |")


if __name__ == "__main__":
    main()
