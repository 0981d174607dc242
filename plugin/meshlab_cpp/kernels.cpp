/* sketchdeform's compiled kernels (libsketchdeform_kernels.so): the phases of a stroke that
 * numpy spends in passes over memory, each the same result as its numpy reference
 * (sketchdeform/compiled.py loads this with ctypes; the tests hold every kernel to the numpy
 * code it replaces, bitwise). Plain C interface, no MeshLab, no Qt; built by the same CMake
 * build as the MeshLab plugin. Change SD_KERNELS_VERSION with any change of a signature (and
 * compiled.VERSION with it).
 * SPDX-License-Identifier: GPL-3.0-or-later */
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#define SD_KERNEL extern "C" __attribute__((visibility("default")))
#define SD_KERNELS_VERSION 1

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
 * returned; the rest of the room is left as it was). -1 where a face index is out of range. */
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
	std::vector<int64_t> fill(indptr, indptr + n);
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
