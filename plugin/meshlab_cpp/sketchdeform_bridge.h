/* The bridge between the sketchdeform MeshLab plugins (the filters, the Sketch Deform edit
 * tool) and the Python package when it runs in a process of its own (the MeshLab GUI): the
 * mesh file a computation reads (SDMESH1), the result file it writes (SDRES1: records of a
 * 4-byte tag, two int64 counts and the payload, little-endian; sketchdeform/filters.py writes
 * and reads the same), the sketchdeform command to run, and the document side of a result.
 * SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef SKETCHDEFORM_BRIDGE_H
#define SKETCHDEFORM_BRIDGE_H

#include <vector>

#include <QProcessEnvironment>
#include <QString>
#include <QStringList>

#include <common/ml_document/mesh_model.h>

namespace sdbridge {

struct OutLayer {
	QString name;
	std::vector<double> V;
	std::vector<int> F;
};

/* What a computation hands back (a result file's records). */
struct Result {
	bool hasMesh = false;
	std::vector<double> outV;       // (n, 3) row-major
	std::vector<int> outF;          // (m, 3)
	bool hasQuality = false;
	std::vector<double> quality;
	bool hasSelection = false;
	std::vector<unsigned char> vsel, fsel;
	bool hasColours = false;        // RGBA per vertex, for a view to draw (VCOL)
	std::vector<unsigned char> colours;
	bool hasMoved = false;          // instead of a mesh: some vertices of it moved (VMOV)
	std::vector<int> movedIndex;    // (k,)
	std::vector<double> movedV;     // (k, 3)
	long long movedOf = 0;          // the mesh's vertex count
	bool hasOrigin = false;         // where a refined mesh lies in the input (ORIG)
	long long originInputs = 0;     // its first originInputs vertices are the input's
	std::vector<int> originFrom;    // (k, 3): input vertices of each new vertex
	std::vector<double> originVW;   // (k, 3): and their weights
	std::vector<int> originParent;  // (m',): the input face each face lies in
	std::vector<double> originCW;   // (m', 3, 3): its corners' weights over the parent's
	std::vector<OutLayer> layers;
	QStringList log;
};

bool writeMeshFile(const QString& path, const std::vector<double>& V, const std::vector<int>& F);
bool readResultFile(const QString& path, Result& x);

/* The sketchdeform command the GUI runs: $SKETCHDEFORM_EXE, else sketchdeform on the PATH. */
QString executable();
/* MeshLab's environment for a worker it starts, less what would load MeshLab's libraries or
 * Qt plugins into Python (LD_LIBRARY_PATH, LD_PRELOAD, PYTHONPATH, ...). */
QProcessEnvironment workerEnvironment();

/* A mesh's positions (double in both builds) and faces; compacts it first where needed. */
void meshToArrays(CMeshO& m, std::vector<double>& V, std::vector<int>& F);
/* The mesh made anew from positions and faces. */
void fillMesh(CMeshO& m, const std::vector<double>& V, const std::vector<int>& F);
/* A refined result on the same mesh, its attributes kept (see the definition); with the
 * result's origin (``origin`` having hasOrigin), interpolated exactly where it lies, the
 * texture coordinates per wedge from ``inputWedges`` (the input's, 3 a face) where given. */
void refineMesh(CMeshO& m, const std::vector<double>& V, const std::vector<int>& F,
                const Result* origin = nullptr,
                const std::vector<CFaceO::TexCoordType>* inputWedges = nullptr);
/* Every index of F below nv. */
bool validIndices(const std::vector<int>& F, size_t nv);

}  // namespace sdbridge

#endif
