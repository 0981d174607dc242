/* sketchdeform MeshLab filter plugin: the sketch filters (Kho & Garland 2005) as MeshLab
 * filters. The computation is sketchdeform's Python kernels: in a Python process (pymeshlab)
 * through a handler the package installs with sketchdeform_set_handler(); elsewhere (the
 * MeshLab GUI) by handing a copy of the mesh to one long-lived `sketchdeform meshlab-worker`.
 * SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef SKETCHDEFORM_FILTER_PLUGIN_H
#define SKETCHDEFORM_FILTER_PLUGIN_H

#include <common/plugins/interfaces/filter_plugin.h>

class SketchDeformPlugin : public QObject, public FilterPlugin
{
	Q_OBJECT
	MESHLAB_PLUGIN_IID_EXPORTER(FILTER_PLUGIN_IID)
	Q_INTERFACES(FilterPlugin)

public:
	enum { FP_BEND, FP_TWIST, FP_SCALE, FP_REGION, FP_SESSION, FP_MORPH, FP_LIVE };

	SketchDeformPlugin();
	QString pluginName() const override;
	QString filterName(ActionIDType filter) const override;
	QString pythonFilterName(ActionIDType filter) const override;
	QString filterInfo(ActionIDType filter) const override;
	FilterClass getClass(const QAction* a) const override;
	FilterArity filterArity(const QAction*) const override;
	int getPreConditions(const QAction*) const override;
	int postCondition(const QAction* a) const override;
	RichParameterList initParameterList(const QAction*, const MeshModel& m) override;
	std::map<std::string, QVariant> applyFilter(
		const QAction* action,
		const RichParameterList& parameters,
		MeshDocument& md,
		unsigned int& postConditionMask,
		vcg::CallBackPos* cb) override;
};

#endif
