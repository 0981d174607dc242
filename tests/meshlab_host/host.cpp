/* A MeshLab host for the tests: loads the plugins in MeshLabApplication::extraPluginsLocation()
 * with MeshLab's PluginManager (as MeshLab's GUI does at start-up), then
 *   sketchdeform_meshlab_host list                       prints "python_name<TAB>filter name"
 *   sketchdeform_meshlab_host apply NAME IN OUT [k=v...]  applies filter NAME (python name)
 * to the mesh IN (.sdmesh) and writes the current mesh to OUT (.sdmesh). Exit 2 and the
 * filter's message on stderr when the filter fails. Like MeshLab's MainWindow, it joins the
 * global parameters into the filter's list before applyFilter.
 * SPDX-License-Identifier: GPL-3.0-or-later */
#include <cstdint>
#include <cstring>
#include <iostream>

#include <QDir>
#include <QFile>

#include <common/globals.h>
#include <common/mlapplication.h>
#include <common/mlexception.h>
#include <common/plugins/plugin_manager.h>
#include <common/parameters/rich_parameter_list.h>
#include <common/parameters/rich_parameters.h>
#include <vcg/complex/allocate.h>

static bool readMesh(const QString& path, CMeshO& m)
{
	QFile f(path);
	if (!f.open(QIODevice::ReadOnly))
		return false;
	QByteArray b = f.readAll();
	if (b.size() < 24 || std::memcmp(b.constData(), "SDMESH1", 8) != 0)
		return false;
	int64_t n[2];
	std::memcpy(n, b.constData() + 8, 16);
	const double* V = (const double*)(b.constData() + 24);
	const int* F = (const int*)(b.constData() + 24 + 24 * n[0]);
	vcg::tri::Allocator<CMeshO>::AddVertices(m, n[0]);
	vcg::tri::Allocator<CMeshO>::AddFaces(m, n[1]);
	for (int64_t i = 0; i < n[0]; ++i)
		m.vert[i].P() = Point3m(V[3 * i], V[3 * i + 1], V[3 * i + 2]);
	for (int64_t i = 0; i < n[1]; ++i)
		for (int k = 0; k < 3; ++k)
			m.face[i].V(k) = &m.vert[F[3 * i + k]];
	return true;
}

static bool writeMesh(const QString& path, CMeshO& m)
{
	QFile f(path);
	if (!f.open(QIODevice::WriteOnly))
		return false;
	int64_t n[2] = {(int64_t)m.vert.size(), (int64_t)m.face.size()};
	f.write("SDMESH1", 8);
	f.write((const char*)n, 16);
	for (auto& v : m.vert)
		for (int k = 0; k < 3; ++k) {
			double x = v.P()[k];
			f.write((const char*)&x, 8);
		}
	for (auto& fc : m.face)
		for (int k = 0; k < 3; ++k) {
			int i = (int)vcg::tri::Index(m, fc.V(k));
			f.write((const char*)&i, 4);
		}
	return true;
}

int main(int argc, char* argv[])
{
	MeshLabApplication app(argc, argv);
	std::setlocale(LC_ALL, "C");
	QLocale::setDefault(QLocale::C);
	QCoreApplication::setOrganizationName(MeshLabApplication::organization());
	QCoreApplication::setApplicationName(MeshLabApplication::appArchitecturalName(
		MeshLabApplication::HW_ARCHITECTURE(QSysInfo::WordSize)));
	PluginManager& pm = meshlab::pluginManagerInstance();
	try {
		pm.loadPlugins(QDir(MeshLabApplication::extraPluginsLocation()));
	}
	catch (const MLException& e) {
		std::cerr << "load: " << e.what() << "\n";
		return 1;
	}
	QString cmd = argc > 1 ? argv[1] : "list";
	if (cmd == "where") {
		std::cout << MeshLabApplication::extraPluginsLocation().toStdString() << "\n";
		return 0;
	}
	for (FilterPlugin* fp : pm.filterPluginIterator()) {
		for (QAction* a : fp->actions()) {
			QString py = fp->pythonFilterName(a);
			if (cmd == "list") {
				std::cout << py.toStdString() << "\t" << fp->filterName(a).toStdString() << "\n";
				continue;
			}
			if (cmd != "apply" || argc < 5 || py != argv[2])
				continue;
			MeshDocument md;
			MeshModel* mm = md.addNewMesh("", "mesh");
			if (!readMesh(argv[3], mm->cm)) {
				std::cerr << "cannot read " << argv[3] << "\n";
				return 1;
			}
			mm->updateBoxAndNormals();
			RichParameterList par = fp->initParameterList(a, md);
			for (int i = 5; i < argc; ++i) {
				QString kv = QString::fromLocal8Bit(argv[i]);
				QString k = kv.section('=', 0, 0), v = kv.section('=', 1);
				RichParameter& p = par.getParameterByName(k);
				if (p.value().isBool())
					par.setValue(k, BoolValue(v == "true"));
				else if (p.value().isFloat())
					par.setValue(k, FloatValue(v.toDouble()));
				else
					par.setValue(k, StringValue(v));
			}
			/* as MainWindow::executeFilter does: the filter's list joined with MeshLab's
			 * global parameters (the plugins' and the window's own) */
			RichParameterList globals(meshlab::defaultGlobalParameterList());
			globals.addParam(RichColor("MeshLab::Appearance::backgroundBotColor",
			                           QColor(128, 128, 255), "", ""));
			globals.addParam(RichColor("MeshLab::Appearance::backgroundTopColor",
			                           QColor(0, 0, 0), "", ""));
			globals.addParam(RichInt("MeshLab::System::maxGPUMemDedicatedToGeometry", 350, "", ""));
			globals.addParam(RichBool("MeshLab::System::highPrecisionRendering", false, "", ""));
			globals.addParam(RichString("MeshLab::MeshSetName", "ms", "", ""));
			par.join(globals);
			unsigned int mask = 0;
			try {
				fp->applyFilter(a, par, md, mask, [](const int, const char*) { return true; });
			}
			catch (const MLException& e) {
				std::cerr << e.what() << "\n";
				return 2;
			}
			return writeMesh(argv[4], md.mm()->cm) ? 0 : 1;
		}
	}
	return cmd == "list" ? 0 : 3;
}
