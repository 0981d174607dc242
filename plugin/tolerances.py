"""Tolerances and defaults, in one place.

Screen quantities are in pixels of the camera the stroke was drawn in; world lengths are
relative to the mesh's bounding-box diagonal unless stated otherwise.
"""

#: Segments of a filtered stroke shorter than this (pixels) are merged (paper 4.1).
MERGE_PX = 5.0

#: Half-width of the averaging filter window applied to raw strokes (paper 4.1): each interior
#: sample is replaced by the mean of itself and this many neighbours on each side.
AVERAGING_HALF_WIDTH = 1

#: Two screen samples closer than this (pixels) count as the same point.
DISTINCT_PX = 1e-9

#: BLAS threads while an operation runs (None: leave BLAS as it is). The kernels use the
#: cores themselves; one BLAS thread keeps them steady under load (parallel.blas_threads).
BLAS_THREADS = 1

#: Freed memory (MB) that glibc's allocator keeps in the process rather than handing back to
#: the system, set once by the first operation (``parallel.keep_freed_memory``): a stroke's
#: work arrays are fresh pages otherwise, and a fresh page costs microseconds (measured:
#: docs/SETTINGS.md). 0 or None: leave the
#: allocator as it is. Not set where the process's environment tunes malloc itself (``MALLOC_*_``,
#: ``GLIBC_TUNABLES``) or where the C library is not glibc.
KEEP_FREED_MB = 256

#: Vertices per chunk of the spatial index of a mesh's faces (``spatial.face_groups``): plane
#: and screen-window queries look at the faces of the chunks whose boxes they meet.
SPATIAL_CHUNK = 64

#: Vertices per run of the patches a big mesh's cut pieces are found on
#: (``topology.VertexPatches``), and the meshes that get them (built on a mesh's second
#: stroke). Smaller meshes keep the whole graph: there the patches cost more once than they
#: save per stroke (measured: docs/SETTINGS.md).
PATCH_VERTICES = 64
PATCH_MIN_VERTICES = 200_000

#: Rows per chunk in the closest-point-on-polyline kernel: each chunk is a few dozen numpy
#: calls, so long chunks keep the interpreter's share (and two threads' contention for it)
#: small (measured: docs/SETTINGS.md).
CLOSEST_POINT_CHUNK = 16384

#: Values a chunk's float32 work arrays may hold (chunks get fewer rows where the curve has
#: many nodes): 4M values, 16 MB.
CLOSEST_POINT_CELLS = 1 << 22

#: Two hits of one ray closer than this (times the mesh diagonal) with the same facing are one
#: hit seen twice (a ray through a shared edge or vertex).
HIT_MERGE_RTOL = 1e-6

#: A cut loop at an end of the stroke counts as slicing the body (rather than the limb) when it
#: is more than this many times the size of the limb's cross-section in the middle of the
#: stroke; the cut then moves along the stroke to the first loop that fits the limb.
LOOP_SIZE_RATIO = 2.5

#: Step (in s) of that search along the stroke, and how far in it goes.
LOOP_SEARCH_STEP = 0.025
LOOP_SEARCH_MAX = 0.45

#: Smoothing of deformation parameters (paper 5.4): sum_j w_ij = SMOOTHING_RATIO * w_c (the
#: paper's 10).
SMOOTHING_RATIO = 10.0

#: With smoothing on (5.4), the reference and target curves of a bend are also low-passed
#: along their length by a Gaussian of this many pixels (of the stroke's camera, at the
#: curve's depth) before the bend: the tremor a stroke carries goes the same way on a mesh of
#: 1k or 1M vertices (the mesh smoothing's reach is a few rings, a length that shrinks with
#: the edges). 0 gives the paper's smoothing alone.
CURVE_SMOOTHING_PX = 6.0

#: With smoothing on, a bend's rotation grows from 0 at the start cut to its value over this
#: many pixels of the curve (a joint of a fixed length: the static side neither creases nor
#: folds where the target leaves the start in another direction). 0: at once (the paper).
JOINT_PX = 12.0

#: ... and over at least this many of the part's radii per radian the joint turns, so that
#: its inner side bends no tighter than the part is thick (smoothstep's sharpest turn is 1.5
#: times its mean).
JOINT_RADII = 2.0

#: With smoothing on, a bend turns (against its reference) no tighter than this many times the
#: part's radius at each s: a tighter stroke would pass the part's inner side through itself,
#: so the extra turning spreads along the curve. 0: the target as drawn.
BEND_RADII = 1.2

#: With smoothing on, a twist axis's depths (the midpoints of each stroke node's front and
#: back hits) are low-passed along the stroke by a Gaussian of this fraction of its length: a
#: bump in front (a nose on a head) would otherwise kink the axis, and a twist about a kinked
#: axis tears the part (a head turned by 60 degrees: 68 faces through faces; none with a
#: quarter of the length). 0: the paper's midpoints as they are.
AXIS_DEPTH_SMOOTHING = 0.25

#: Edges shorter than this (times the mesh diagonal) weigh as if they had this length.
SMOOTHING_MIN_EDGE_RTOL = 1e-12

#: Solver of the smoothing system: "lu" (factor once per stroke, reuse per update) or "cg"
#: (Jacobi-preconditioned conjugate gradients from the unsmoothed values).
SMOOTHING_SOLVER = "cg"

#: Relative residual at which the "cg" solver stops.
SMOOTHING_CG_RTOL = 1e-6

#: ... once every row's Jacobi-scaled residual is also at most this many times that, against
#: the largest of the right-hand side's (a row's solution is then off by at most
#: 1 + SMOOTHING_RATIO times its residual, the system's diagonal dominance:
#: ``smoothing.conjugate_gradient``). The residual's
#: norm alone stops early where a few rows weigh far more than the rest (edges near the length
#: floor dominate it).
SMOOTHING_CG_ROW_FACTOR = 10.0

#: A live drag smooths through a basis built once per stroke (``smoothing.SmoothingBasis``):
#: the field's values at this many evenly spaced s (a cubic spline through them), plus as many
#: again over a bend's start joint, where the rotation ramps up. The release and every replay
#: solve exactly; the preview is within a fraction of a pixel of them.
DRAG_NODES = 24

#: Relative residual at which the drag basis's solves stop (one "cg" solve per column, once
#: per stroke; the release and every replay still solve to ``SMOOTHING_CG_RTOL``). The
#: preview's error is the spline's between the nodes, not the solves' (measured:
#: docs/SETTINGS.md).
DRAG_BASIS_CG_RTOL = 1e-4

#: Adaptive refinement (paper 5.5): split an edge whose deformed length exceeds this many times
#: its rest length (and the mesh's local edge length) ...
REFINE_STRETCH = 1.5

#: ... or whose deformed midpoint makes an angle below this (radians) with its half edges.
REFINE_BEND_ANGLE = 3.141592653589793 - 3.141592653589793 / 24

#: Edges shorter than this fraction of the mesh's local edge length are not split for bending
#: (a crease in the deformation would otherwise split forever).
REFINE_MIN_EDGE_RATIO = 0.25

#: Safety bound on the rounds of splits.
REFINE_MAX_ROUNDS = 40

#: Refinement stops before the mesh would have more than this many times its faces (a wild
#: target would otherwise double them round after round: the cost must follow the mesh).
REFINE_MAX_GROWTH = 8

#: Fuzzy cuts (paper 4.2.1): half-width of the band around a cutting plane, in pixels of the
#: stroke's camera at the stroke's depth.
CUT_BAND_PX = 5.0

#: A band arc weighs its edge's length times (dihedral angle + this, radians), so a cut on flat
#: ground is still as short as it can be.
CUT_ANGLE_FLOOR = 0.1

#: The largest arc capacity once the weights are scaled to integers for the flow.
CUT_FLOW_SCALE = 100000

#: Separate components that sit on the moving part (eyes, teeth, nails, clothes: parts of an
#: artist's model that no cut touches) move with it, rigidly: a component whose centre lies
#: within the moving part's bounding box grown by this fraction of its diagonal, and most of
#: whose vertices are nearer to moving vertices than to static ones (each within this fraction
#: of the diagonal of its nearest vertex), joins the rigid part it sits on, or moves with the
#: skin of the region under it (by the rigid motion that best fits it there). 0 leaves every
#: other component static.
ATTACH_REACH = 0.1

#: Components that sit on the region and touch or pass into each other (a tooth set in its
#: gum, an eye under its lid) move as one body: two are one where a vertex of one lies within
#: this many times the components' typical vertex spacing (the median distance of a vertex to
#: its nearest neighbour) of a vertex of the other, among its ATTACH_TOUCH_NEIGHBOURS nearest.
ATTACH_TOUCH = 2.0
ATTACH_TOUCH_NEIGHBOURS = 16

#: Each vertex of a component that sits on the region is tied into the region's smoothing by
#: edges to this many region vertices nearest it, so that it takes the skin's parameter and
#: angles there (docs/QUALITY.md measures the choice).
ATTACH_SKIN_NEIGHBOURS = 4

#: The sketch plane (paper 4.1) passes through the first hit of the stroke's rays, unless the
#: stroke crosses a depth jump (an occlusion boundary: from a body onto a leg behind it) and
#: lies over the part beyond the jump for longer: then it passes through that part's first
#: hit. A jump is a change of depth steeper than this many pixels of depth per pixel along
#: the stroke, sampled every ``DEPTH_JUMP_STEP_PX`` pixels.
DEPTH_JUMP_SLOPE = 8.0
DEPTH_JUMP_STEP_PX = 2.0
#: ... searched for by halving the intervals of the stroke whose ends change depth faster than
#: this many pixels of depth a pixel (a jump is slower than that over a long interval).
DEPTH_JUMP_SEARCH_SLOPE = 0.25

#: The cuts are the loops of the component(s) a stroke is drawn over (``sketch.stroke_body``):
#: the component its rays hit most, and any other hit at least this share as often. An eye,
#: a lip or a loincloth the stroke crosses briefly is not the part it bends.
BODY_HIT_SHARE = 0.5

#: Seconds a ``--dask`` scheduler has to accept the connection and begin its handshake (a
#: Dask scheduler speaks first, at once). Dask's own connect timeout does not cover a server
#: that accepts and never answers: without this bound the batch waited forever.
DASK_CONNECT_SECONDS = 10.0

#: The most triangles the live window draws: a bigger mesh (a scan) is drawn through a
#: stand-in of at most this many (``topology.display_proxy``: one vertex per grid cell), so a
#: frame stays about a tenth of a second on a software renderer (llvmpipe: 2.7 s a frame at
#: 5.9M triangles, 82 ms at 93k). Strokes, regions and the saved session use the whole mesh.
#: ``sketchdeform live --display-faces`` sets it per window.
LIVE_DISPLAY_FACES = 300_000

#: Joint relaxation (``relaxation``): the rings of the region's skin round each fold a patch
#: takes, and the larger patch tried where the first does not mend the joint.
RELAX_RINGS = (3, 5)

#: The largest cotangent weight of the relaxation (an artist's sliver has cotangents in the
#: thousands; clamped, its vertices still move with their neighbours).
RELAX_MAX_WEIGHT = 5.0

#: The polish of a bend whose joints the patches leave folded (``relaxation.polished``): the
#: as-rigid-as-possible iterations over the region's skin (0 turns it off), and the end of
#: a region with no rigid part beyond it that it keeps where the bend put it (the last
#: fraction of s), so that the tip still lands where the target puts it.
RELAX_POLISH = 10
RELAX_TIP = 0.05

#: The most vertices the polish moves: each of its steps fits a rotation per vertex (about
#: 3 us each here, 10 steps, up to two starts), so a scan's region of half a million
#: vertices would take half a minute per release; such a region keeps the patches alone.
RELAX_POLISH_VERTICES = 50_000
