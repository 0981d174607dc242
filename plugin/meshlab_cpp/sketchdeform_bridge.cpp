/* See sketchdeform_bridge.h.
 * SPDX-License-Identifier: GPL-3.0-or-later */
#include "sketchdeform_bridge.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>

#include <QFile>
#include <QProcessEnvironment>

#include <vcg/complex/allocate.h>

namespace sdbridge {

const char MESH_MAGIC[8] = {'S', 'D', 'M', 'E', 'S', 'H', '1', '\0'};
const char RESULT_MAGIC[8] = {'S', 'D', 'R', 'E', 'S', '1', '\0', '\0'};

bool writeMeshFile(const QString& path, const std::vector<double>& V, const std::vector<int>& F)
{
	QFile f(path);
	if (!f.open(QIODevice::WriteOnly))
		return false;
	int64_t n[2] = {(int64_t)V.size() / 3, (int64_t)F.size() / 3};
	f.write(MESH_MAGIC, 8);
	f.write((const char*)n, sizeof(n));
	f.write((const char*)V.data(), V.size() * sizeof(double));
	f.write((const char*)F.data(), F.size() * sizeof(int));
	return f.error() == QFile::NoError;
}

bool readResultFile(const QString& path, Result& x)
{
	QFile f(path);
	if (!f.open(QIODevice::ReadOnly))
		return false;
	QByteArray all = f.readAll();
	const char* p = all.constData();
	const char* end = p + all.size();
	if (all.size() < 8 || std::memcmp(p, RESULT_MAGIC, 8) != 0)
		return false;
	p += 8;
	auto take = [&](void* dst, size_t bytes) {
		if ((size_t)(end - p) < bytes)
			return false;
		std::memcpy(dst, p, bytes);
		p += bytes;
		return true;
	};
	while (p < end) {
		char tag[4];
		int64_t a, b;
		if (!take(tag, 4) || !take(&a, 8) || !take(&b, 8) || a < 0 || b < 0)
			return false;
		QByteArray t(tag, 4);
		if (t == "MESH" || t == "LAYR") {
			QString name;
			if (t == "LAYR") {
				int64_t len;
				if (!take(&len, 8) || len < 0 || len > end - p)
					return false;
				name = QString::fromUtf8(p, (int)len);
				p += len;
			}
			std::vector<double> V(3 * a);
			std::vector<int> F(3 * b);
			if (!take(V.data(), V.size() * sizeof(double)) || !take(F.data(), F.size() * sizeof(int)))
				return false;
			if (t == "MESH") {
				x.hasMesh = true;
				x.outV.swap(V);
				x.outF.swap(F);
			}
			else
				x.layers.push_back({name, V, F});
		}
		else if (t == "QUAL") {
			x.hasQuality = true;
			x.quality.resize(a);
			if (!take(x.quality.data(), a * sizeof(double)))
				return false;
		}
		else if (t == "VSEL") {
			x.hasSelection = true;
			x.vsel.resize(a);
			x.fsel.resize(b);
			if (!take(x.vsel.data(), a) || !take(x.fsel.data(), b))
				return false;
		}
		else if (t == "VMOV") {
			x.hasMoved = true;
			x.movedOf = b;
			x.movedIndex.resize(a);
			x.movedV.resize(3 * a);
			if (!take(x.movedIndex.data(), a * sizeof(int)) || !take(x.movedV.data(), 3 * a * sizeof(double)))
				return false;
		}
		else if (t == "ORIG") {
			int64_t n;
			if (!take(&n, 8) || n < 0)
				return false;
			x.hasOrigin = true;
			x.originInputs = n;
			x.originFrom.resize(3 * a);
			x.originVW.resize(3 * a);
			x.originParent.resize(b);
			x.originCW.resize(9 * b);
			if (!take(x.originFrom.data(), 3 * a * sizeof(int)) ||
			    !take(x.originVW.data(), 3 * a * sizeof(double)) ||
			    !take(x.originParent.data(), b * sizeof(int)) ||
			    !take(x.originCW.data(), 9 * b * sizeof(double)))
				return false;
		}
		else if (t == "VCOL") {
			x.hasColours = true;
			x.colours.resize(4 * a);
			if (!take(x.colours.data(), 4 * a))
				return false;
		}
		else if (t == "LOGM") {
			if ((int64_t)(end - p) < a)
				return false;
			x.log << QString::fromUtf8(p, (int)a);
			p += a;
		}
		else
			return false;
	}
	return true;
}

/* The sketchdeform command the GUI runs: from the user's environment only ($SKETCHDEFORM_EXE,
 * else sketchdeform on the PATH), never from a parameter: a filter script (.mlx) from anyone
 * would otherwise choose the program the plugin starts. */
QString executable()
{
	QString exe = QProcessEnvironment::systemEnvironment().value("SKETCHDEFORM_EXE");
	return exe.isEmpty() ? QString("sketchdeform") : exe;
}

QProcessEnvironment workerEnvironment()
{
	QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
	for (const char* v : {"LD_LIBRARY_PATH", "LD_PRELOAD", "PYTHONPATH", "PYTHONHOME",
	                      "QT_PLUGIN_PATH", "QT_QPA_PLATFORM_PLUGIN_PATH"})
		env.remove(v);
	return env;
}

void meshToArrays(CMeshO& m, std::vector<double>& V, std::vector<int>& F)
{
	if (m.vn != (int)m.vert.size() || m.fn != (int)m.face.size())
		vcg::tri::Allocator<CMeshO>::CompactEveryVector(m);
	V.resize(3 * m.vert.size());
	F.resize(3 * m.face.size());
	for (size_t i = 0; i < m.vert.size(); ++i)
		for (int k = 0; k < 3; ++k)
			V[3 * i + k] = (double)m.vert[i].P()[k];
	for (size_t i = 0; i < m.face.size(); ++i)
		for (int k = 0; k < 3; ++k)
			F[3 * i + k] = (int)vcg::tri::Index(m, m.face[i].V(k));
}

void fillMesh(CMeshO& m, const std::vector<double>& V, const std::vector<int>& F)
{
	m.Clear();
	size_t nv = V.size() / 3, nf = F.size() / 3;
	vcg::tri::Allocator<CMeshO>::AddVertices(m, nv);
	vcg::tri::Allocator<CMeshO>::AddFaces(m, nf);
	for (size_t i = 0; i < nv; ++i)
		m.vert[i].P() = Point3m(V[3 * i], V[3 * i + 1], V[3 * i + 2]);
	for (size_t i = 0; i < nf; ++i)
		for (int k = 0; k < 3; ++k)
			m.face[i].V(k) = &m.vert[F[3 * i + k]];
}

/* A refined result (paper 5.5): the input's vertices come first, unchanged in order, the new
 * ones after them; each input face is still at its index (one half of it where it was split)
 * and the other halves follow. So the mesh keeps its vertices and faces with every attribute
 * they carry (colour, quality, texture coordinates, custom attributes), gets the new ones
 * appended, and each new vertex takes the attributes of its neighbours made before it (its
 * edge's ends) - colour and quality their mean -, each new face those of the earlier face
 * it shares an edge with. */
namespace {

/* Whether ``o`` describes a refinement into nv, nf of an input the mesh (nv0 vertices, nf0
 * faces) begins with: the input's vertices are the mesh's first originInputs, its faces
 * among the first nf0 (the mesh may hold an earlier refinement of that input). */
bool originFits(const Result* o, size_t nv0, size_t nf0, size_t nv, size_t nf)
{
	if (o == nullptr || !o->hasOrigin || o->originInputs <= 0 || (size_t)o->originInputs > nv0 ||
	    nv < (size_t)o->originInputs || o->originFrom.size() != 3 * (nv - o->originInputs) ||
	    o->originParent.size() != nf || o->originCW.size() != 9 * nf)
		return false;
	for (int v : o->originFrom)
		if (v < 0 || (long long)v >= o->originInputs)
			return false;
	for (size_t f = 0; f < nf; ++f)
		if (o->originParent[f] < 0 || (size_t)o->originParent[f] >= std::min(nf0, nf) ||
		    (o->originParent[f] != (int)f && (size_t)o->originParent[f] >= f))
			return false;
	return true;
}

/* The new vertices' and faces' attributes where the origin says they lie: a new vertex's
 * colour, quality and texture coordinate are its input vertices' weighted; a face takes
 * its parent's attributes, and its wedges' texture coordinates are the parent's weighted. */
void interpolateOrigin(CMeshO& m, const Result& o, const std::vector<CFaceO::TexCoordType>& wedges)
{
	size_t nv = m.vert.size(), nf = m.face.size(), nv0 = (size_t)o.originInputs;
	bool col = vcg::tri::HasPerVertexColor(m), qual = vcg::tri::HasPerVertexQuality(m);
	bool vtex = vcg::tri::HasPerVertexTexCoord(m);
	for (size_t a = nv0; a < nv; ++a) {
		const int* from = &o.originFrom[3 * (a - nv0)];
		const double* w = &o.originVW[3 * (a - nv0)];
		int first = from[w[0] > 0 ? 0 : (w[1] > 0 ? 1 : 2)];
		Point3m p = m.vert[a].P();
		m.vert[a].ImportData(m.vert[first]);
		m.vert[a].P() = p;
		if (col)
			for (int k = 0; k < 4; ++k) {
				double c = 0;
				for (int j = 0; j < 3; ++j)
					c += w[j] * m.vert[from[j]].C()[k];
				m.vert[a].C()[k] = (unsigned char)std::lround(std::min(255.0, std::max(0.0, c)));
			}
		if (qual) {
			double q = 0;
			for (int j = 0; j < 3; ++j)
				q += w[j] * m.vert[from[j]].Q();
			m.vert[a].Q() = (Scalarm)q;
		}
		if (vtex) {
			double u = 0, v = 0;
			for (int j = 0; j < 3; ++j) {
				u += w[j] * m.vert[from[j]].T().U();
				v += w[j] * m.vert[from[j]].T().V();
			}
			m.vert[a].T().U() = u;
			m.vert[a].T().V() = v;
		}
	}
	for (size_t f = 0; f < nf; ++f) {
		if (o.originParent[f] == (int)f)
			continue;
		CVertexO* corner[3] = {m.face[f].V(0), m.face[f].V(1), m.face[f].V(2)};
		m.face[f].ImportData(m.face[o.originParent[f]]);
		for (int c = 0; c < 3; ++c)
			m.face[f].V(c) = corner[c];
	}
	if (wedges.empty())
		return;
	for (size_t f = 0; f < nf; ++f) {
		size_t p = (size_t)o.originParent[f];
		if (3 * p + 2 >= wedges.size())
			continue;
		for (int c = 0; c < 3; ++c) {
			const double* w = &o.originCW[9 * f + 3 * c];
			double u = 0, v = 0;
			for (int j = 0; j < 3; ++j) {
				u += w[j] * wedges[3 * p + j].U();
				v += w[j] * wedges[3 * p + j].V();
			}
			m.face[f].WT(c).U() = u;
			m.face[f].WT(c).V() = v;
			m.face[f].WT(c).N() = wedges[3 * p].N();
		}
	}
}

}  // namespace

void refineMesh(CMeshO& m, const std::vector<double>& V, const std::vector<int>& F,
                const Result* origin, const std::vector<CFaceO::TexCoordType>* inputWedges)
{
	size_t nv0 = m.vert.size(), nf0 = m.face.size();
	size_t nv = V.size() / 3, nf = F.size() / 3;
	bool exact = originFits(origin, nv0, nf0, nv, nf);
	std::vector<CFaceO::TexCoordType> wedges;       /* the input's, before faces change */
	if (exact && vcg::tri::HasPerWedgeTexCoord(m)) {
		if (inputWedges != nullptr && !inputWedges->empty())
			wedges = *inputWedges;
		else {
			wedges.resize(3 * nf0);
			for (size_t i = 0; i < nf0; ++i)
				for (int k = 0; k < 3; ++k)
					wedges[3 * i + k] = m.face[i].WT(k);
		}
	}
	if (exact && (nv < nv0 || nf < nf0)) {
		/* fewer than the mesh holds (an undone refinement): the mesh's first nv vertices and
		 * nf faces stay, with their attributes; the rest go */
		for (size_t i = 0; i < nf0; ++i)
			for (int k = 0; k < 3; ++k)
				m.face[i].V(k) = &m.vert[0];
		for (size_t i = nf; i < nf0; ++i)
			vcg::tri::Allocator<CMeshO>::DeleteFace(m, m.face[i]);
		for (size_t i = nv; i < nv0; ++i)
			vcg::tri::Allocator<CMeshO>::DeleteVertex(m, m.vert[i]);
		vcg::tri::Allocator<CMeshO>::CompactEveryVector(m);
		nv0 = m.vert.size();
		nf0 = m.face.size();
	}
	else if (nv < nv0 || nf < nf0) {     /* not a refinement of this mesh: a new mesh */
		m.Clear();
		nv0 = nf0 = 0;
	}
	if (nv > nv0)
		vcg::tri::Allocator<CMeshO>::AddVertices(m, nv - nv0);
	if (nf > nf0)
		vcg::tri::Allocator<CMeshO>::AddFaces(m, nf - nf0);
	for (size_t i = 0; i < nv; ++i)
		m.vert[i].P() = Point3m(V[3 * i], V[3 * i + 1], V[3 * i + 2]);
	for (size_t i = 0; i < nf; ++i)
		for (int k = 0; k < 3; ++k)
			m.face[i].V(k) = &m.vert[F[3 * i + k]];
	if (exact) {
		interpolateOrigin(m, *origin, wedges);
		return;
	}
	if (nv0 == 0)
		return;
	/* new vertices: from their neighbours made before them (by induction all set), else,
	 * where later splits took those away, from any neighbour set already */
	std::vector<std::vector<int>> nbr(nv - nv0);
	for (size_t i = 0; i < nf; ++i)
		for (int k = 0; k < 3; ++k) {
			int a = F[3 * i + k];
			if ((size_t)a >= nv0)
				for (int j = 1; j < 3; ++j)
					nbr[a - nv0].push_back(F[3 * i + (k + j) % 3]);
		}
	std::vector<char> set(nv, 0);
	std::fill(set.begin(), set.begin() + nv0, 1);
	bool col = vcg::tri::HasPerVertexColor(m), qual = vcg::tri::HasPerVertexQuality(m);
	for (bool changed = true; changed;) {
		changed = false;
		for (size_t a = nv0; a < nv; ++a) {
			if (set[a])
				continue;
			std::vector<int> e;
			for (int b : nbr[a - nv0])
				if (set[b] && (size_t)b < a)
					e.push_back(b);
			if (e.empty())
				for (int b : nbr[a - nv0])
					if (set[b])
						e.push_back(b);
			if (e.empty())
				continue;
			std::sort(e.begin(), e.end());
			e.erase(std::unique(e.begin(), e.end()), e.end());
			Point3m p = m.vert[a].P();
			m.vert[a].ImportData(m.vert[e[0]]);
			m.vert[a].P() = p;
			if (col) {
				double c[4] = {0, 0, 0, 0};
				for (int b : e)
					for (int k = 0; k < 4; ++k)
						c[k] += m.vert[b].C()[k];
				for (int k = 0; k < 4; ++k)
					m.vert[a].C()[k] = (unsigned char)std::lround(c[k] / e.size());
			}
			if (qual) {
				double q = 0;
				for (int b : e)
					q += m.vert[b].Q();
				m.vert[a].Q() = (Scalarm)(q / e.size());
			}
			set[a] = 1;
			changed = true;
		}
	}
	/* new faces: from the earlier face they share an edge with */
	std::map<std::pair<int, int>, size_t> edgeFace;
	for (size_t i = 0; i < nf; ++i) {
		for (int k = 0; k < 3; ++k) {
			int a = F[3 * i + k], b = F[3 * i + (k + 1) % 3];
			std::pair<int, int> key(std::min(a, b), std::max(a, b));
			auto it = edgeFace.find(key);
			if (i >= nf0 && it != edgeFace.end() && it->second < i) {
				m.face[i].ImportData(m.face[it->second]);
				for (int c = 0; c < 3; ++c)
					m.face[i].V(c) = &m.vert[F[3 * i + c]];
				break;
			}
		}
		for (int k = 0; k < 3; ++k) {
			int a = F[3 * i + k], b = F[3 * i + (k + 1) % 3];
			edgeFace.emplace(std::make_pair(std::min(a, b), std::max(a, b)), i);
		}
	}
}

bool validIndices(const std::vector<int>& F, size_t nv)
{
	for (int i : F)
		if (i < 0 || (size_t)i >= nv)
			return false;
	return true;
}

}  // namespace sdbridge
