/* sketchdeform's compiled kernels (libsketchdeform_kernels.so): the phases of a stroke that
 * numpy spends in passes over memory, each the same result as its numpy reference
 * (sketchdeform/compiled.py loads this with ctypes; the tests hold every kernel to the numpy
 * code it replaces, bitwise). Plain C interface, no MeshLab, no Qt; built by the same CMake
 * build as the MeshLab plugin. Change SD_KERNELS_VERSION with any change of a signature (and
 * compiled.VERSION with it).
 * SPDX-License-Identifier: GPL-3.0-or-later */
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#define SD_KERNEL extern "C" __attribute__((visibility("default")))
#define SD_KERNELS_VERSION 12

SD_KERNEL int sd_kernels_version(void) { return SD_KERNELS_VERSION; }

/* The stable order of the n unsigned keys (numpy's argsort(kind="stable"): a stable sort's
 * order is unique): a least-significant-digit radix sort of (key, index) pairs, a byte a
 * pass, skipping the bytes every key shares (all of them counted in one read of the keys).
 * out: n int64. 0 on success, -1 where memory ran out. */
SD_KERNEL int sd_stable_argsort_u64(const uint64_t* keys, int64_t n, int64_t* out)
{
	if (n <= 0) return 0;
	std::vector<uint64_t> ka, kb;
	std::vector<int64_t> ib;
	std::vector<int64_t> count(8 * 256, 0);
	try {
		ka.assign(keys, keys + n);
		kb.resize(static_cast<size_t>(n));
		ib.resize(static_cast<size_t>(n));
	}
	catch (...) {
		return -1;
	}
	for (int64_t i = 0; i < n; ++i) {
		const uint64_t k = keys[i];
		for (int b = 0; b < 8; ++b) ++count[256 * b + ((k >> (8 * b)) & 255)];
		out[i] = i;
	}
	uint64_t* ksrc = ka.data();
	uint64_t* kdst = kb.data();
	int64_t* isrc = out;
	int64_t* idst = ib.data();
	for (int b = 0; b < 8; ++b) {
		int64_t* c = count.data() + 256 * b;
		const int shift = 8 * b;
		if (c[(ksrc[0] >> shift) & 255] == n) continue;      // one digit for all: in order
		int64_t sum = 0;
		for (int d = 0; d < 256; ++d) {
			const int64_t k = c[d];
			c[d] = sum;
			sum += k;
		}
		for (int64_t i = 0; i < n; ++i) {
			const uint64_t k = ksrc[i];
			const int64_t at = c[(k >> shift) & 255]++;
			kdst[at] = k;
			idst[at] = isrc[i];
		}
		std::swap(ksrc, kdst);
		std::swap(isrc, idst);
	}
	if (isrc != out) std::memcpy(out, isrc, sizeof(int64_t) * static_cast<size_t>(n));
	return 0;
}

/* The vertex adjacency of m triangles F (int32, m x 3) over n vertices, as CSR rows (each
 * row's neighbours sorted, each once; a degenerate side (i, i) is no edge): topology.
 * vertex_adjacency's arrays. indptr: n + 1 int64; indices: room for 6 m int32 (the count is
 * returned; the rest of the room is left as it was). -1 where a face index is out of range,
 * -2 where memory ran out. */
SD_KERNEL int64_t sd_vertex_adjacency(const int32_t* F, int64_t m, int64_t n, int64_t* indptr,
                                      int32_t* indices)
{
	std::fill(indptr, indptr + n + 1, 0);
	for (int64_t k = 0; k < 3 * m; ++k)
		if (F[k] < 0 || F[k] >= n) return -1;
	for (int64_t f = 0; f < m; ++f)
		for (int s = 0; s < 3; ++s) {
			const int32_t a = F[3 * f + s], b = F[3 * f + (s + 1) % 3];
			if (a != b) {
				++indptr[a + 1];
				++indptr[b + 1];
			}
		}
	for (int64_t v = 0; v < n; ++v) indptr[v + 1] += indptr[v];
	std::vector<int64_t> fill;
	try {                               // no exception crosses the C interface
		fill.assign(indptr, indptr + n);
	}
	catch (...) {
		return -2;
	}
	for (int64_t f = 0; f < m; ++f)
		for (int s = 0; s < 3; ++s) {
			const int32_t a = F[3 * f + s], b = F[3 * f + (s + 1) % 3];
			if (a != b) {
				indices[fill[a]++] = b;
				indices[fill[b]++] = a;
			}
		}
	int64_t w = 0;                      // rows sorted and their repeats dropped, in place
	for (int64_t v = 0; v < n; ++v) {
		int32_t* row = indices + indptr[v];
		const int64_t len = indptr[v + 1] - indptr[v];
		std::sort(row, row + len);
		const int64_t start = w;       // w <= the row's start: nothing unread is overwritten
		for (int64_t i = 0; i < len; ++i) {
			const int32_t x = row[i];
			if (i == 0 || x != indices[w - 1]) indices[w++] = x;
		}
		indptr[v] = start;
	}
	indptr[n] = w;
	return w;
}

/* Rows lo..hi-1 of the smoothing system of the sorted vertices `free` (smoothing.
 * _system_block's arrays, the same arithmetic in the same order): for each row i, vertex
 * v = free[i], its neighbours c in the adjacency (indptr, indices) in order, the weight
 * w = 1 / max(|X_v - X_c|, floor) (X: the mesh's positions, (n, 3) row-major; the squared
 * length summed x, y, z), d = the sum of the
 * row's w in order, wc = d / ratio. A's row: -w at the local column local[c] of each free
 * neighbour, d + wc at the row's own column lo + i in its sorted place; the others go to the
 * ring (row lo + i, vertex c, w). Sized by the caller: count, d, wc m; data, idx (the row's
 * entries plus one) and the ring arrays the block's adjacency entries plus m. Returns the
 * number of ring entries, -1 where memory ran out. */
SD_KERNEL int64_t sd_smoothing_rows(const double* X, const int64_t* indptr, const int32_t* indices,
                                    const int64_t* free, const int32_t* local, int64_t lo,
                                    int64_t hi, double floor, double ratio, int64_t* count,
                                    double* data, int32_t* idx, double* d, double* wc,
                                    int64_t* ring_rows, int32_t* ring_cols, double* ring_w)
{
	int64_t at = 0, ring = 0;
	std::vector<double> w;
	int64_t longest = 0;
	for (int64_t i = lo; i < hi; ++i)
		longest = std::max(longest, indptr[free[i] + 1] - indptr[free[i]]);
	try {                               // no exception crosses the C interface
		w.resize(static_cast<size_t>(longest));
	}
	catch (...) {
		return -1;
	}
	for (int64_t i = 0; i < hi - lo; ++i) {
		const int64_t v = free[lo + i];
		const int64_t a = indptr[v], b = indptr[v + 1];
		double sum = 0.0;
		for (int64_t j = a; j < b; ++j) {
			const int32_t c = indices[j];
			double L2 = 0.0, t;
			const double* p = X + 3 * v;
			const double* q = X + 3 * static_cast<int64_t>(c);
			t = p[0] - q[0];
			L2 += t * t;
			t = p[1] - q[1];
			L2 += t * t;
			t = p[2] - q[2];
			L2 += t * t;
			double len = std::sqrt(L2);
			if (!(len >= floor)) len = floor;      // np.maximum (no NaN reaches here)
			const double wj = 1.0 / len;
			w[static_cast<size_t>(j - a)] = wj;
			sum += wj;
		}
		d[i] = sum;
		wc[i] = sum / ratio;
		const int64_t row = lo + i;
		const int64_t first = at;
		bool diagonal = false;
		for (int64_t j = a; j < b; ++j) {
			const int32_t c = indices[j];
			const int32_t lc = local[c];
			const double wj = w[static_cast<size_t>(j - a)];
			if (lc >= 0) {
				if (!diagonal && lc > row) {
					data[at] = sum + wc[i];
					idx[at++] = static_cast<int32_t>(row);
					diagonal = true;
				}
				data[at] = -wj;
				idx[at++] = lc;
			}
			else {
				ring_rows[ring] = row;
				ring_cols[ring] = c;
				ring_w[ring++] = wj;
			}
		}
		if (!diagonal) {
			data[at] = sum + wc[i];
			idx[at++] = static_cast<int32_t>(row);
		}
		count[i] = at - first;
	}
	return ring;
}

/* A bend's drag, the region's rows lo..hi-1 (bend._drag_positions' region_rows after its
 * cosines and sines, numpy's float64 arithmetic in numpy's order): with c = cm1[i] and
 * s = sn[i] (float32, cos - 1 and sin of the angle), w = the target's point at the row's s
 * less its anchor (complex, interleaved), a = c d1 - s d2 + Re w, b = s d1 + c d2 + Im w, and
 * each coordinate k: U[flat[i][k]] = a e1[k] + b e2[k] + rest[i][k]. rest and flat are
 * (r, 3) row-major (the stroke's own rest rows and flat indices: no copy per layout); cm1,
 * sn, w are the block's own (index i - lo). */
SD_KERNEL void sd_bend_drag_rows(const float* cm1, const float* sn, const double* d1,
                                 const double* d2, const double* w, const double* anchor2,
                                 const double* e1, const double* e2, const double* rest,
                                 const int64_t* flat, int64_t r, int64_t lo, int64_t hi,
                                 double* U)
{
	for (int64_t i = lo; i < hi; ++i) {
		const double c = cm1[i - lo], s = sn[i - lo];
		const double wr = w[2 * (i - lo)] - anchor2[2 * i];
		const double wi = w[2 * (i - lo) + 1] - anchor2[2 * i + 1];
		double a = c * d1[i];
		a -= s * d2[i];
		a += wr;
		double b = s * d1[i];
		b += c * d2[i];
		b += wi;
		for (int k = 0; k < 3; ++k) {
			double col = a * e1[k];
			col += b * e2[k];
			col += rest[3 * i + k];
			U[flat[3 * i + k]] = col;
		}
	}
}

/* The unit normal of triangle f of U, as topology.face_normals computes it (the cross product
 * written out, zero for a degenerate face). */
template <typename I>
static inline void unit_normal(const double* U, const I* f, double* n)
{
	const double* a = U + 3 * static_cast<int64_t>(f[0]);
	const double* b = U + 3 * static_cast<int64_t>(f[1]);
	const double* c = U + 3 * static_cast<int64_t>(f[2]);
	const double u0 = b[0] - a[0], u1 = b[1] - a[1], u2 = b[2] - a[2];
	const double v0 = c[0] - a[0], v1 = c[1] - a[1], v2 = c[2] - a[2];
	double x = u1 * v2;
	x -= u2 * v1;
	double y = u2 * v0;
	y -= u0 * v2;
	double z = u0 * v1;
	z -= u1 * v0;
	double l2 = x * x;
	l2 += y * y;
	l2 += z * z;
	const double l = std::sqrt(l2);
	if (l > 0) {
		n[0] = x / l;
		n[1] = y / l;
		n[2] = z / l;
	}
	else {
		n[0] = n[1] = n[2] = 0.0;
	}
}

/* The dots of the unit normals of the p pairs fa, fb (indices into the q faces `faces` of F)
 * at U, summed in order; with `rest` (not null) only the pairs that fold are kept: the dot
 * below c, rest's not, the two more than 1e-9 apart, their indices written to out (the
 * return value is their count); without it every dot goes to out (doubles; returns p).
 * relaxation.pair_dots_numpy and folded_pairs_numpy, in their order. -1 where memory ran
 * out. faces, fa and fb are of F's index type (int32 beside int32 faces: half the memory of
 * a scan's pairs). */
template <typename I>
static int64_t pair_dots(const double* U, const I* F, const I* faces, int64_t q, const I* fa,
                         const I* fb, int64_t p, const double* rest, double c, void* out)
{
	std::vector<double> N;
	try {
		N.resize(3 * static_cast<size_t>(q));
	}
	catch (...) {
		return -1;
	}
	for (int64_t i = 0; i < q; ++i)
		unit_normal(U, F + 3 * static_cast<int64_t>(faces[i]), N.data() + 3 * i);
	int64_t count = 0;
	for (int64_t i = 0; i < p; ++i) {
		const double* x = N.data() + 3 * static_cast<int64_t>(fa[i]);
		const double* y = N.data() + 3 * static_cast<int64_t>(fb[i]);
		double d = x[0] * y[0];
		d += x[1] * y[1];
		d += x[2] * y[2];
		if (rest == nullptr)
			static_cast<double*>(out)[i] = d;
		else if ((d < c) && !(rest[i] < c) && (std::fabs(d - rest[i]) > 1e-9))
			static_cast<int64_t*>(out)[count++] = i;
	}
	return rest == nullptr ? p : count;
}

SD_KERNEL int64_t sd_pair_dots_i32(const double* U, const int32_t* F, const int32_t* faces,
                                   int64_t q, const int32_t* fa, const int32_t* fb, int64_t p,
                                   const double* rest, double c, void* out)
{
	return pair_dots(U, F, faces, q, fa, fb, p, rest, c, out);
}

SD_KERNEL int64_t sd_pair_dots_i64(const double* U, const int64_t* F, const int64_t* faces,
                                   int64_t q, const int64_t* fa, const int64_t* fb, int64_t p,
                                   const double* rest, double c, void* out)
{
	return pair_dots(U, F, faces, q, fa, fb, p, rest, c, out);
}

/* The faces a bend of the `movable` vertices (n bytes, 0 or 1) can fold and their pairs
 * (relaxation.region_faces_numpy, the same arrays): the m faces of F (vertices in [0, n))
 * that have a vertex on a face with a movable vertex, in order (written to faces, room for
 * m; their count to *q), and the pairs of them across each side they share (indices into
 * faces, written to fa, fb: room for 3 m): the sides (ends sorted) grouped by their smaller
 * end by a counting sort, each group ordered by the larger end (stably: the faces' order,
 * then the sides'), each side paired with the next one of the same edge. Returns the number
 * of pairs, -1 where memory ran out. */
/* region_faces' pairing of the k faces `faces` of F by their sides, with the sides' larger
 * ends and owners held as J (int32 where n and k allow: half the memory). */
template <typename I, typename J>
static int64_t pair_sides(const I* F, int64_t n, const I* faces, int64_t k, I* fa, I* fb)
{
	std::vector<int64_t> start, at;
	std::vector<J> hi, owner;
	try {
		start.assign(static_cast<size_t>(n) + 1, 0);
		hi.resize(3 * static_cast<size_t>(k));
		owner.resize(3 * static_cast<size_t>(k));
	}
	catch (...) {
		return -1;
	}
	for (int64_t i = 0; i < k; ++i) {
		const I* t = F + 3 * static_cast<int64_t>(faces[i]);
		for (int j = 0; j < 3; ++j) ++start[std::min<int64_t>(t[j], t[(j + 1) % 3]) + 1];
	}
	for (int64_t v = 0; v < n; ++v) start[v + 1] += start[v];
	try {
		at.assign(start.begin(), start.end() - 1);
	}
	catch (...) {
		return -1;
	}
	for (int64_t i = 0; i < k; ++i) {
		const I* t = F + 3 * static_cast<int64_t>(faces[i]);
		for (int j = 0; j < 3; ++j) {
			const int64_t a = t[j], b = t[(j + 1) % 3];
			const int64_t slot = at[std::min(a, b)]++;
			hi[slot] = static_cast<J>(std::max(a, b));
			owner[slot] = static_cast<J>(i);
		}
	}
	std::vector<int64_t>().swap(at);
	int64_t count = 0;
	for (int64_t v = 0; v < n; ++v) {
		const int64_t lo = start[v], up = start[v + 1];
		for (int64_t s = lo + 1; s < up; ++s) {          // insertion sort: stable, short runs
			const J h = hi[s], o = owner[s];
			int64_t j = s;
			for (; j > lo && hi[j - 1] > h; --j) {
				hi[j] = hi[j - 1];
				owner[j] = owner[j - 1];
			}
			hi[j] = h;
			owner[j] = o;
		}
		for (int64_t s = lo + 1; s < up; ++s) {
			if (hi[s] == hi[s - 1]) {
				fa[count] = static_cast<I>(owner[s - 1]);
				fb[count] = static_cast<I>(owner[s]);
				++count;
			}
		}
	}
	return count;
}

/* The faces a bend of the `movable` vertices (n bytes, 0 or 1) can fold and their pairs
 * (relaxation.region_faces_numpy, the same arrays): the m faces of F (vertices in [0, n))
 * that have a vertex on a face with a movable vertex, in order (written to faces, room for
 * m; their count to *q), and the pairs of them across each side they share (indices into
 * faces, written to fa, fb: room for 3 m): the sides (ends sorted) grouped by their smaller
 * end by a counting sort, each group ordered by the larger end (stably: the faces' order,
 * then the sides'), each side paired with the next one of the same edge. Returns the number
 * of pairs, -1 where memory ran out. faces, fa and fb are of F's index type (m below 2**31
 * with int32 faces). */
template <typename I>
static int64_t region_faces(const I* F, int64_t m, int64_t n, const uint8_t* movable,
                            I* faces, int64_t* q, I* fa, I* fb)
{
	std::vector<uint8_t> near;
	try {
		near.assign(static_cast<size_t>(n), 0);
	}
	catch (...) {
		return -1;
	}
	for (int64_t f = 0; f < m; ++f) {
		const I* t = F + 3 * f;
		if (movable[t[0]] || movable[t[1]] || movable[t[2]])
			near[t[0]] = near[t[1]] = near[t[2]] = 1;
	}
	int64_t k = 0;
	for (int64_t f = 0; f < m; ++f) {
		const I* t = F + 3 * f;
		if (near[t[0]] || near[t[1]] || near[t[2]]) faces[k++] = static_cast<I>(f);
	}
	*q = k;
	std::vector<uint8_t>().swap(near);
	if (n < INT32_MAX && 3 * k < INT32_MAX) return pair_sides<I, int32_t>(F, n, faces, k, fa, fb);
	return pair_sides<I, int64_t>(F, n, faces, k, fa, fb);
}

SD_KERNEL int64_t sd_region_faces_i32(const int32_t* F, int64_t m, int64_t n,
                                      const uint8_t* movable, int32_t* faces, int64_t* q,
                                      int32_t* fa, int32_t* fb)
{
	return region_faces(F, m, n, movable, faces, q, fa, fb);
}

SD_KERNEL int64_t sd_region_faces_i64(const int64_t* F, int64_t m, int64_t n,
                                      const uint8_t* movable, int64_t* faces, int64_t* q,
                                      int64_t* fa, int64_t* fb)
{
	return region_faces(F, m, n, movable, faces, q, fa, fb);
}

/* The connected components of the symmetric graph (indptr (n + 1), indices) over n nodes:
 * out[i] the component of node i, the components numbered in the order of their smallest
 * node (what scipy's connected_components gives such a graph). A union-find whose root is
 * always its set's smallest node (the larger root joins the smaller), paths halved. Called
 * through ctypes, it runs without the GIL (scipy's holds it: a live window's frames stop).
 * Returns the number of components, -1 where memory ran out. */
template <typename I>
static int64_t components(const int64_t* indptr, const I* indices, int64_t n, I* out)
{
	std::vector<I> parent;
	try {
		parent.resize(static_cast<size_t>(n));
	}
	catch (...) {
		return -1;
	}
	for (int64_t i = 0; i < n; ++i) parent[i] = static_cast<I>(i);
	auto root = [&parent](I x) {
		while (parent[x] != x) {
			parent[x] = parent[parent[x]];
			x = parent[x];
		}
		return x;
	};
	for (int64_t i = 0; i < n; ++i) {
		for (int64_t p = indptr[i]; p < indptr[i + 1]; ++p) {
			I a = root(static_cast<I>(i));
			I b = root(indices[p]);
			if (a == b) continue;
			if (a < b) parent[b] = a;
			else parent[a] = b;
		}
	}
	int64_t count = 0;
	for (int64_t i = 0; i < n; ++i) {
		const I r = root(static_cast<I>(i));
		out[i] = r == static_cast<I>(i) ? static_cast<I>(count++) : out[r];
	}
	return count;
}

SD_KERNEL int64_t sd_components_i32(const int64_t* indptr, const int32_t* indices, int64_t n,
                                    int32_t* out)
{
	return components(indptr, indices, n, out);
}

SD_KERNEL int64_t sd_components_i64(const int64_t* indptr, const int64_t* indices, int64_t n,
                                    int64_t* out)
{
	return components(indptr, indices, n, out);
}

/* The faces of F (m of them) whose boxes at X overlap the closed box lo..hi (3 doubles each),
 * their indices written to out in order (room for m); returns their count
 * (relaxation.faces_near_numpy: a face's box is its corners' min and max, the test
 * face lo <= hi and face hi >= lo on every axis). */
template <typename I>
static int64_t faces_near(const double* X, const I* F, int64_t m, const double* lo,
                          const double* hi, int64_t* out)
{
	int64_t count = 0;
	for (int64_t f = 0; f < m; ++f) {
		const double* a = X + 3 * static_cast<int64_t>(F[3 * f]);
		const double* b = X + 3 * static_cast<int64_t>(F[3 * f + 1]);
		const double* c = X + 3 * static_cast<int64_t>(F[3 * f + 2]);
		bool in = true;
		for (int k = 0; k < 3 && in; ++k) {
			const double l = std::min(std::min(a[k], b[k]), c[k]);
			const double h = std::max(std::max(a[k], b[k]), c[k]);
			in = (l <= hi[k]) && (h >= lo[k]);
		}
		if (in) out[count++] = f;
	}
	return count;
}

SD_KERNEL int64_t sd_faces_near_i32(const double* X, const int32_t* F, int64_t m,
                                    const double* lo, const double* hi, int64_t* out)
{
	return faces_near(X, F, m, lo, hi, out);
}

SD_KERNEL int64_t sd_faces_near_i64(const double* X, const int64_t* F, int64_t m,
                                    const double* lo, const double* hi, int64_t* out)
{
	return faces_near(X, F, m, lo, hi, out);
}

static inline void cross3(const double* a, const double* b, double* out)
{
	out[0] = a[1] * b[2];
	out[0] -= a[2] * b[1];
	out[1] = a[2] * b[0];
	out[1] -= a[0] * b[2];
	out[2] = a[0] * b[1];
	out[2] -= a[1] * b[0];
}

static inline double dot3(const double* a, const double* b)
{
	double d = a[0] * b[0];
	d += a[1] * b[1];
	d += a[2] * b[2];
	return d;
}

/* Whether the segment P->Q passes through the interior of the triangle ABC: quality._edges_cross,
 * its operations in its order (numpy's cross, einsum and norm over three terms). */
static inline bool edge_crosses(const double* P, const double* Q, const double* A,
                                const double* B, const double* C)
{
	double D[3], e1[3], e2[3], s[3], h[3], q[3];
	for (int k = 0; k < 3; ++k) {
		D[k] = Q[k] - P[k];
		e1[k] = B[k] - A[k];
		e2[k] = C[k] - A[k];
		s[k] = P[k] - A[k];
	}
	cross3(D, e2, h);
	const double det = dot3(e1, h);
	const double bound = 1e-12 * std::sqrt(dot3(e1, e1)) * std::sqrt(dot3(e2, e2)) *
	                     std::sqrt(dot3(D, D));
	if (!(std::fabs(det) > bound)) return false;
	const double inv = 1.0 / det;
	const double u = inv * dot3(s, h);
	cross3(s, e1, q);
	const double v = inv * dot3(D, q);
	const double t = inv * dot3(e2, q);
	return (u > 0) && (v > 0) && (u + v < 1) && (t > 0) && (t < 1);
}

/* Whether the triangles S and T (three corners each, 3 doubles a corner) pass through each
 * other: an edge of one through the other's interior. */
static inline bool triangles_cross(const double* const* S, const double* const* T)
{
	for (int e = 0; e < 3; ++e) {
		if (edge_crosses(S[e], S[(e + 1) % 3], T[0], T[1], T[2])) return true;
		if (edge_crosses(T[e], T[(e + 1) % 3], S[0], S[1], S[2])) return true;
	}
	return false;
}

/* Which of the na faces a (indices into F) pass through one of the nb faces b sharing no
 * vertex with them, at V (quality.faces_crossing_numpy, the same booleans): the pairs whose
 * closed boxes overlap, found as numpy's overlapping_boxes finds them (on the axis the boxes
 * spread most, a box of b whose low end lies in a box of a's interval, or one of a whose low
 * end lies in one of b's interval above its low end: each by bisection in the low ends,
 * sorted), tested on the other axes, for a shared vertex, then edge by edge. out: na bytes,
 * 0 or 1. Returns 0, -1 where memory ran out, -2 at a corner that is not finite (numpy's path
 * then answers). */
template <typename I>
static int64_t faces_crossing(const double* V, const I* F, const int64_t* a, int64_t na,
                              const int64_t* b, int64_t nb, uint8_t* out)
{
	std::vector<double> box, keys_a, keys_b;
	std::vector<int64_t> order_a, order_b;
	try {
		box.resize(6 * static_cast<size_t>(na + nb));
		keys_a.resize(static_cast<size_t>(na));
		keys_b.resize(static_cast<size_t>(nb));
		order_a.resize(static_cast<size_t>(na));
		order_b.resize(static_cast<size_t>(nb));
	}
	catch (...) {
		return -1;
	}
	auto corner = [&](int64_t f, int j) { return V + 3 * static_cast<int64_t>(F[3 * f + j]); };
	double span_lo[3] = {INFINITY, INFINITY, INFINITY};
	double span_hi[3] = {-INFINITY, -INFINITY, -INFINITY};
	for (int64_t i = 0; i < na + nb; ++i) {
		const int64_t f = i < na ? a[i] : b[i - na];
		double* x = box.data() + 6 * i;
		for (int k = 0; k < 3; ++k) {
			const double p = corner(f, 0)[k], q = corner(f, 1)[k], r = corner(f, 2)[k];
			if (!std::isfinite(p) || !std::isfinite(q) || !std::isfinite(r)) return -2;
			x[k] = std::min(std::min(p, q), r);
			x[3 + k] = std::max(std::max(p, q), r);
			span_lo[k] = std::min(span_lo[k], x[k]);
			span_hi[k] = std::max(span_hi[k], x[3 + k]);
		}
	}
	int ax = 0;
	for (int k = 1; k < 3; ++k)
		if (span_hi[k] - span_lo[k] > span_hi[ax] - span_lo[ax]) ax = k;
	const double* ba = box.data();
	const double* bb = box.data() + 6 * na;
	auto sorted = [&](const double* bx, int64_t count, std::vector<int64_t>& order,
	                  std::vector<double>& keys) {
		for (int64_t i = 0; i < count; ++i) order[i] = i;
		std::sort(order.begin(), order.end(),
		          [&](int64_t p, int64_t q) { return bx[6 * p + ax] < bx[6 * q + ax]; });
		for (int64_t i = 0; i < count; ++i) keys[i] = bx[6 * order[i] + ax];
	};
	sorted(ba, na, order_a, keys_a);
	sorted(bb, nb, order_b, keys_b);
	std::fill(out, out + na, 0);
	auto test = [&](int64_t i, int64_t j) {
		if (out[i]) return;
		const double* x = ba + 6 * i;
		const double* y = bb + 6 * j;
		for (int k = 0; k < 3; ++k)
			if (!(x[k] <= y[3 + k] && y[k] <= x[3 + k])) return;
		const I* fi = F + 3 * a[i];
		const I* fj = F + 3 * b[j];
		for (int p = 0; p < 3; ++p)
			for (int q = 0; q < 3; ++q)
				if (fi[p] == fj[q]) return;
		const double* S[3] = {corner(a[i], 0), corner(a[i], 1), corner(a[i], 2)};
		const double* T[3] = {corner(b[j], 0), corner(b[j], 1), corner(b[j], 2)};
		if (triangles_cross(S, T)) out[i] = 1;
	};
	for (int64_t i = 0; i < na; ++i) {          // b starts in [lo_a, hi_a]
		auto it = std::lower_bound(keys_b.begin(), keys_b.end(), ba[6 * i + ax]);
		for (; it != keys_b.end() && *it <= ba[6 * i + 3 + ax]; ++it)
			test(i, order_b[it - keys_b.begin()]);
	}
	for (int64_t j = 0; j < nb; ++j) {          // a starts in (lo_b, hi_b]
		auto it = std::upper_bound(keys_a.begin(), keys_a.end(), bb[6 * j + ax]);
		for (; it != keys_a.end() && *it <= bb[6 * j + 3 + ax]; ++it)
			test(order_a[it - keys_a.begin()], j);
	}
	return 0;
}

SD_KERNEL int64_t sd_faces_crossing_i32(const double* V, const int32_t* F, const int64_t* a,
                                        int64_t na, const int64_t* b, int64_t nb, uint8_t* out)
{
	return faces_crossing(V, F, a, na, b, nb, out);
}

SD_KERNEL int64_t sd_faces_crossing_i64(const double* V, const int64_t* F, const int64_t* a,
                                        int64_t na, const int64_t* b, int64_t nb, uint8_t* out)
{
	return faces_crossing(V, F, a, na, b, nb, out);
}

/* The source side of the minimum cut of the graph C (n nodes; CSR rows indptr (n + 1),
 * indices sorted within each row, capacities data >= 0) between the nodes s and t: the nodes
 * the source still reaches in the residual graph of a maximum flow. That set is the same for
 * every maximum flow, so it is cuts' scipy path's (maximum_flow, then a breadth-first search
 * of C - flow) bitwise; the flow here is Boykov and Kolmogorov's (2004: two search trees
 * grown from s and t, augmented where they meet, their orphans adopted, with the timestamp
 * and distance marks of their maxflow library), then a breadth-first search of what is left.
 * out: n bytes, 1 on the source side. Returns 0, -1 where memory ran out, -2 for a capacity
 * below 0 or an index out of range. */
SD_KERNEL int64_t sd_min_cut_source(int64_t n, const int64_t* indptr, const int64_t* indices,
                                    const int64_t* data, int64_t s, int64_t t, uint8_t* out)
{
	if (n <= 0 || s < 0 || s >= n || t < 0 || t >= n || s == t) return -2;
	const int64_t nnz = indptr[n];
	for (int64_t k = 0; k < nnz; ++k)
		if (data[k] < 0 || indices[k] < 0 || indices[k] >= n) return -2;
	/* arcs in pairs (a, a ^ 1): one pair per unordered pair of nodes joined either way */
	std::vector<int64_t> tail, head, cap, first, next_arc;
	auto find = [&](int64_t u, int64_t v) -> int64_t {       // C[u, v]'s position, or -1
		const int64_t* lo = indices + indptr[u];
		const int64_t* hi = indices + indptr[u + 1];
		const int64_t* it = std::lower_bound(lo, hi, v);
		return (it != hi && *it == v) ? it - indices : -1;
	};
	try {
		tail.reserve(static_cast<size_t>(2 * nnz));
		head.reserve(static_cast<size_t>(2 * nnz));
		cap.reserve(static_cast<size_t>(2 * nnz));
		for (int64_t u = 0; u < n; ++u)
			for (int64_t k = indptr[u]; k < indptr[u + 1]; ++k) {
				const int64_t v = indices[k];
				if (v == u) continue;
				const int64_t r = find(v, u);
				if (r >= 0 && v < u) continue;                  // the pair made from row v
				tail.push_back(u), head.push_back(v), cap.push_back(data[k]);
				tail.push_back(v), head.push_back(u), cap.push_back(r >= 0 ? data[r] : 0);
			}
		first.assign(static_cast<size_t>(n), -1);
		next_arc.resize(tail.size());
	}
	catch (...) {
		return -1;
	}
	const int64_t m = static_cast<int64_t>(tail.size());
	for (int64_t a = m - 1; a >= 0; --a) {
		next_arc[a] = first[tail[a]];
		first[tail[a]] = a;
	}
	const int8_t FREE = 0, SRC = 1, SNK = 2;
	const int64_t TERMINAL = -2, ORPHAN = -3, NONE = -1;
	std::vector<int8_t> tree;
	std::vector<int64_t> parent, ts, dist, active, orphans;
	std::vector<uint8_t> queued;
	try {
		tree.assign(static_cast<size_t>(n), FREE);
		parent.assign(static_cast<size_t>(n), NONE);
		ts.assign(static_cast<size_t>(n), 0);
		dist.assign(static_cast<size_t>(n), 0);
		queued.assign(static_cast<size_t>(n), 0);
		active.reserve(static_cast<size_t>(n));
	}
	catch (...) {
		return -1;
	}
	/* parent[v]: the arc from v towards its parent (its head the parent); the tree's flow
	 * runs along it in the sink's tree and against it (its sister) in the source's */
	size_t front = 0;
	auto activate = [&](int64_t v) {
		if (!queued[v]) {
			queued[v] = 1;
			active.push_back(v);
		}
	};
	tree[s] = SRC, tree[t] = SNK;
	parent[s] = parent[t] = TERMINAL;
	dist[s] = dist[t] = 1;
	activate(s);
	activate(t);
	int64_t time = 0;
	const int64_t FAR = INT64_MAX;
	try {
		while (front < active.size()) {
			const int64_t p = active[front++];
			queued[p] = 0;
			if (front > (1u << 20) && front * 2 > active.size()) {   // reclaim the queue
				active.erase(active.begin(), active.begin() + static_cast<int64_t>(front));
				front = 0;
			}
			if (tree[p] == FREE) continue;
			int64_t meet = NONE;                        // the arc from the source's tree
			for (int64_t a = first[p]; a >= 0 && meet == NONE; a = next_arc[a]) {
				const int64_t q = head[a];
				const int64_t into = tree[p] == SRC ? a : (a ^ 1);   // the arc the flow uses
				if (cap[into] == 0) continue;
				if (tree[q] == FREE) {
					tree[q] = tree[p];
					parent[q] = a ^ 1;
					ts[q] = ts[p];
					dist[q] = dist[p] + 1;
					activate(q);
				}
				else if (tree[q] != tree[p]) {
					meet = into;
				}
				else if (ts[q] <= ts[p] && dist[q] > dist[p]) {
					parent[q] = a ^ 1;
					ts[q] = ts[p];
					dist[q] = dist[p] + 1;
				}
			}
			if (meet == NONE) continue;
			activate(p);                                // it may have more to give
			++time;
			/* augment along s .. tail[meet] -> head[meet] .. t by its bottleneck: on the
			 * source's side the flow runs against each node's parent arc (its sister), on
			 * the sink's side along it; a tree arc it saturates orphans its child */
			auto used = [&](int64_t v, bool source) {
				return source ? (parent[v] ^ 1) : parent[v];
			};
			int64_t flow = cap[meet];
			for (const bool source : {true, false})
				for (int64_t v = source ? tail[meet] : head[meet]; parent[v] != TERMINAL;
				     v = head[parent[v]])
					flow = std::min(flow, cap[used(v, source)]);
			cap[meet] -= flow;
			cap[meet ^ 1] += flow;
			for (const bool source : {true, false})
				for (int64_t v = source ? tail[meet] : head[meet]; parent[v] != TERMINAL;) {
					const int64_t a = used(v, source);
					const int64_t up = head[parent[v]];
					cap[a] -= flow;
					cap[a ^ 1] += flow;
					if (cap[a] == 0) {
						parent[v] = ORPHAN;
						orphans.push_back(v);
					}
					v = up;
				}
			/* adopt the orphans: a parent in their tree still rooted at its terminal, the
			 * closest one; else they leave the tree, their children orphans too. In their
			 * library's order: the path's nearest its roots first, then the children of
			 * those that left, last (each child after every orphan found before it: an
			 * orphan tried too soon would see its neighbours' orphaned roots and leave
			 * the tree when it need not). */
			std::reverse(orphans.begin(), orphans.end());
			for (size_t next = 0; next < orphans.size(); ++next) {
				const int64_t p2 = orphans[next];
				const int8_t side = tree[p2];
				int64_t best = NONE, best_d = FAR;
				for (int64_t a = first[p2]; a >= 0; a = next_arc[a]) {
					const int64_t q = head[a];
					if (tree[q] != side) continue;
					if (cap[side == SRC ? (a ^ 1) : a] == 0) continue;
					int64_t d = 0, j = q;
					for (;;) {                          // q's distance to its terminal
						if (ts[j] == time) {
							d += dist[j];
							break;
						}
						const int64_t up = parent[j];
						++d;
						if (up == TERMINAL) {
							ts[j] = time;
							dist[j] = 1;
							break;
						}
						if (up == ORPHAN) {
							d = FAR;
							break;
						}
						j = head[up];
					}
					if (d == FAR) continue;
					if (d < best_d) {
						best = a;
						best_d = d;
					}
					for (j = q; ts[j] != time; j = head[parent[j]]) {
						ts[j] = time;
						dist[j] = d--;
					}
				}
				if (best != NONE) {
					parent[p2] = best;
					ts[p2] = time;
					dist[p2] = best_d + 1;
					continue;
				}
				for (int64_t a = first[p2]; a >= 0; a = next_arc[a]) {
					const int64_t q = head[a];
					if (tree[q] != side) continue;
					if (cap[side == SRC ? (a ^ 1) : a] > 0) activate(q);
					const int64_t up = parent[q];
					if (up != TERMINAL && up != ORPHAN && head[up] == p2) {
						parent[q] = ORPHAN;
						orphans.push_back(q);
					}
				}
				tree[p2] = FREE;
			}
			orphans.clear();
		}
		/* what the source reaches in the residual graph */
		std::fill(out, out + n, 0);
		std::vector<int64_t> stack(1, s);
		out[s] = 1;
		while (!stack.empty()) {
			const int64_t u = stack.back();
			stack.pop_back();
			for (int64_t a = first[u]; a >= 0; a = next_arc[a])
				if (cap[a] > 0 && !out[head[a]]) {
					out[head[a]] = 1;
					stack.push_back(head[a]);
				}
		}
	}
	catch (...) {
		return -1;
	}
	return 0;
}

/* An open-addressing table from a side's key (lo * nv + hi, below 2**63) to a slot value
 * (an int64 >= 0; -1: none), sized a power of two at least twice the keys it takes. */
struct SideTable {
	std::vector<uint64_t> key;
	std::vector<int64_t> value;
	uint64_t mask = 0;
	int shift = 64;
	explicit SideTable(int64_t count)
	{
		uint64_t size = 16;
		int bits = 4;
		while (size < 2 * static_cast<uint64_t>(count)) {
			size <<= 1;
			++bits;
		}
		key.assign(size, UINT64_MAX);
		value.assign(size, -1);
		mask = size - 1;
		shift = 64 - bits;
	}
	/* the slot of k: where it is, or the empty slot where it goes */
	uint64_t slot(uint64_t k) const
	{
		uint64_t h = (k * 0x9E3779B97F4A7C15ull) >> shift;
		while (key[h] != UINT64_MAX && key[h] != k) h = (h + 1) & mask;
		return h;
	}
};

/* The fuzzy cut's band graph (cuts.band_graph_numpy, the same sets): of the nc candidate
 * faces `cand` of F (vertices in [0, nv)), the dual arcs (two faces sharing a side: an arc
 * from each side's entry to the next entry of the same side, entries in the faces' order,
 * sides in order), the band (the candidates connected by arcs to one of the `ns` candidates
 * at positions `seeds`, in cand's order), its arcs (band-local ends i, j and the side's ends
 * lo, hi: arcs[4 a .. 4 a + 3]), its border sides (the entries no arc has, in entry order:
 * the band-local face and the first face of `local` (nl faces, increasing) other than that
 * face with the same side, -1 if none: border[2 b], border[2 b + 1]) and the ring (the faces
 * of `local` with a corner on a band face, in order). Rooms: band nc, arcs 4 * 3 nc, border
 * 2 * 3 nc, ring nl; counts[0..3] = their lengths. Returns 0, -1 where memory ran out. */
template <typename I>
static int64_t band_graph(const I* F, int64_t nv, const int64_t* cand, int64_t nc,
                          const int64_t* seeds, int64_t ns, const int64_t* local, int64_t nl,
                          int64_t* band, int64_t* arcs, int64_t* border, int64_t* ring,
                          int64_t* counts)
{
	try {
		const int64_t ne = 3 * nc;
		auto side = [&](int64_t e, int64_t* lo, int64_t* hi) {
			const I* t = F + 3 * cand[e / 3];
			const int j = static_cast<int>(e % 3);
			const int64_t a = t[j], b = t[(j + 1) % 3];
			*lo = std::min(a, b);
			*hi = std::max(a, b);
		};
		std::vector<uint8_t> inner(static_cast<size_t>(ne), 0);
		std::vector<int64_t> pair_a, pair_b;        // entries: the arc from a to b
		pair_a.reserve(static_cast<size_t>(ne / 2 + 1));
		pair_b.reserve(static_cast<size_t>(ne / 2 + 1));
		{
			SideTable last(ne);
			for (int64_t e = 0; e < ne; ++e) {
				int64_t lo, hi;
				side(e, &lo, &hi);
				const uint64_t h = last.slot(static_cast<uint64_t>(lo * nv + hi));
				if (last.value[h] >= 0) {
					pair_a.push_back(last.value[h]);
					pair_b.push_back(e);
					inner[last.value[h]] = inner[e] = 1;
				}
				last.key[h] = static_cast<uint64_t>(lo * nv + hi);
				last.value[h] = e;
			}
		}
		/* the candidates' components (union-find, roots their smallest member) */
		std::vector<int64_t> parent(static_cast<size_t>(nc));
		for (int64_t c = 0; c < nc; ++c) parent[c] = c;
		auto root = [&parent](int64_t x) {
			while (parent[x] != x) {
				parent[x] = parent[parent[x]];
				x = parent[x];
			}
			return x;
		};
		const int64_t na_all = static_cast<int64_t>(pair_a.size());
		for (int64_t k = 0; k < na_all; ++k) {
			const int64_t a = root(pair_a[k] / 3), b = root(pair_b[k] / 3);
			if (a < b) parent[b] = a;
			else if (b < a) parent[a] = b;
		}
		std::vector<uint8_t> seeded(static_cast<size_t>(nc), 0);
		for (int64_t k = 0; k < ns; ++k) seeded[root(seeds[k])] = 1;
		std::vector<int64_t> id(static_cast<size_t>(nc), -1);
		int64_t nb = 0;
		for (int64_t c = 0; c < nc; ++c)
			if (seeded[root(c)]) {
				id[c] = nb;
				band[nb++] = cand[c];
			}
		int64_t na = 0;
		for (int64_t k = 0; k < na_all; ++k) {
			const int64_t a = id[pair_a[k] / 3];
			if (a < 0) continue;
			int64_t lo, hi;
			side(pair_a[k], &lo, &hi);
			arcs[4 * na] = a;
			arcs[4 * na + 1] = id[pair_b[k] / 3];
			arcs[4 * na + 2] = lo;
			arcs[4 * na + 3] = hi;
			++na;
		}
		/* the border sides, and the band's corners */
		std::vector<uint8_t> corner(static_cast<size_t>(nv), 0);
		for (int64_t b = 0; b < nb; ++b) {
			const I* t = F + 3 * band[b];
			corner[t[0]] = corner[t[1]] = corner[t[2]] = 1;
		}
		int64_t nbd = 0;
		std::vector<int64_t> owner;
		SideTable open(ne);
		for (int64_t e = 0; e < ne; ++e) {
			if (inner[e] || id[e / 3] < 0) continue;
			int64_t lo, hi;
			side(e, &lo, &hi);
			const uint64_t h = open.slot(static_cast<uint64_t>(lo * nv + hi));
			open.key[h] = static_cast<uint64_t>(lo * nv + hi);
			open.value[h] = nbd;
			border[2 * nbd] = id[e / 3];
			border[2 * nbd + 1] = -1;
			owner.push_back(cand[e / 3]);
			++nbd;
		}
		int64_t nr = 0;
		for (int64_t k = 0; k < nl; ++k) {
			const int64_t f = local[k];
			const I* t = F + 3 * f;
			if (!(corner[t[0]] || corner[t[1]] || corner[t[2]])) continue;
			ring[nr++] = f;
			for (int j = 0; j < 3; ++j) {
				const int64_t a = t[j], b = t[(j + 1) % 3];
				const uint64_t k2 = static_cast<uint64_t>(std::min(a, b) * nv + std::max(a, b));
				const int64_t at = open.value[open.slot(k2)];
				if (at >= 0 && border[2 * at + 1] < 0 && owner[at] != f) border[2 * at + 1] = f;
			}
		}
		counts[0] = nb;
		counts[1] = na;
		counts[2] = nbd;
		counts[3] = nr;
	}
	catch (...) {
		return -1;
	}
	return 0;
}

SD_KERNEL int64_t sd_band_graph_i32(const int32_t* F, int64_t nv, const int64_t* cand,
                                    int64_t nc, const int64_t* seeds, int64_t ns,
                                    const int64_t* local, int64_t nl, int64_t* band,
                                    int64_t* arcs, int64_t* border, int64_t* ring,
                                    int64_t* counts)
{
	return band_graph(F, nv, cand, nc, seeds, ns, local, nl, band, arcs, border, ring, counts);
}

SD_KERNEL int64_t sd_band_graph_i64(const int64_t* F, int64_t nv, const int64_t* cand,
                                    int64_t nc, const int64_t* seeds, int64_t ns,
                                    const int64_t* local, int64_t nl, int64_t* band,
                                    int64_t* arcs, int64_t* border, int64_t* ring,
                                    int64_t* counts)
{
	return band_graph(F, nv, cand, nc, seeds, ns, local, nl, band, arcs, border, ring, counts);
}

/* The connected components of a mesh's vertex graph (CSR rows indptr (n + 1), indices) once
 * the k vertex pairs `cut` (k x 2) are taken out of it, through its patches
 * (topology.VertexPatches: `of` (n), `members` (n), `position` (n), `start` (P + 1) and the
 * ne patch pairs `edges` (ne x 2)): topology._components_of_patches_numpy's labels. A
 * union-find over the P patches (those a cut pair touches stand for nothing) and the vertices
 * of the touched ones: the whole patches joined by their pairs, each touched vertex to each
 * neighbour it keeps; then every vertex in order takes its root's label, numbered as first
 * seen (the components in the order of their smallest vertex, as scipy numbers the whole
 * graph's). out: n labels. Returns their count, -1 where memory ran out. */
template <typename I>
static int64_t patch_components(int64_t n, const int64_t* indptr, const I* indices, int64_t P,
                                const I* of, const I* members, const I* position,
                                const int64_t* start, const I* edges, int64_t ne,
                                const int64_t* cut, int64_t k, I* out)
{
	try {
		std::vector<uint8_t> touched(static_cast<size_t>(P), 0);
		for (int64_t c = 0; c < 2 * k; ++c) touched[of[cut[c]]] = 1;
		std::vector<int64_t> at(static_cast<size_t>(P), -1);
		int64_t d = 0;
		for (int64_t p = 0; p < P; ++p)
			if (touched[p]) {
				at[p] = P + d;
				d += start[p + 1] - start[p];
			}
		auto node = [&](int64_t v) -> int64_t {
			const int64_t p = of[v];
			return touched[p] ? at[p] + position[v] - start[p] : p;
		};
		std::vector<int64_t> parent(static_cast<size_t>(P + d));
		for (int64_t x = 0; x < P + d; ++x) parent[x] = x;
		auto root = [&parent](int64_t x) {
			while (parent[x] != x) {
				parent[x] = parent[parent[x]];
				x = parent[x];
			}
			return x;
		};
		auto unite = [&](int64_t a, int64_t b) {
			a = root(a);
			b = root(b);
			if (a < b) parent[b] = a;
			else if (b < a) parent[a] = b;
		};
		for (int64_t e = 0; e < ne; ++e) {
			const int64_t a = edges[2 * e], b = edges[2 * e + 1];
			if (!touched[a] && !touched[b]) unite(a, b);
		}
		SideTable removed(k);
		for (int64_t c = 0; c < k; ++c) {
			const int64_t a = cut[2 * c], b = cut[2 * c + 1];
			const uint64_t key = static_cast<uint64_t>(std::min(a, b) * n + std::max(a, b));
			removed.key[removed.slot(key)] = key;
		}
		for (int64_t p = 0; p < P; ++p) {
			if (!touched[p]) continue;
			for (int64_t m = start[p]; m < start[p + 1]; ++m) {
				const int64_t v = members[m];
				for (int64_t q = indptr[v]; q < indptr[v + 1]; ++q) {
					const int64_t w = indices[q];
					const uint64_t key = static_cast<uint64_t>(std::min(v, w) * n + std::max(v, w));
					if (removed.key[removed.slot(key)] == key) continue;
					unite(at[p] + m - start[p], node(w));
				}
			}
		}
		std::vector<int64_t> label(static_cast<size_t>(P + d), -1);
		int64_t count = 0;
		for (int64_t v = 0; v < n; ++v) {
			const int64_t r = root(node(v));
			if (label[r] < 0) label[r] = count++;
			out[v] = static_cast<I>(label[r]);
		}
		return count;
	}
	catch (...) {
		return -1;
	}
}

SD_KERNEL int64_t sd_patch_components_i32(int64_t n, const int64_t* indptr,
                                          const int32_t* indices, int64_t P, const int32_t* of,
                                          const int32_t* members, const int32_t* position,
                                          const int64_t* start, const int32_t* edges,
                                          int64_t ne, const int64_t* cut, int64_t k,
                                          int32_t* out)
{
	return patch_components(n, indptr, indices, P, of, members, position, start, edges, ne,
	                        cut, k, out);
}

SD_KERNEL int64_t sd_patch_components_i64(int64_t n, const int64_t* indptr,
                                          const int64_t* indices, int64_t P, const int64_t* of,
                                          const int64_t* members, const int64_t* position,
                                          const int64_t* start, const int64_t* edges,
                                          int64_t ne, const int64_t* cut, int64_t k,
                                          int64_t* out)
{
	return patch_components(n, indptr, indices, P, of, members, position, start, edges, ne,
	                        cut, k, out);
}
