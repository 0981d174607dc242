/* sketchdeform's MeshLab edit tool, Sketch Deform: the sketch deformations (Kho & Garland
 * 2005) drawn on MeshLab's own 3D view. The tool draws the strokes and the region over the
 * view and hands the pointer and the keys, in pixels of the view, to one long-lived
 * `sketchdeform meshlab-edit-worker` (sketchdeform/meshlab_edit.py), which runs the live
 * window's controller: the mesh follows a drag, a release applies the operation, and the
 * session it keeps replays to the vertices shown.
 * SPDX-License-Identifier: GPL-3.0-or-later */
#ifndef SKETCHDEFORM_EDIT_PLUGIN_H
#define SKETCHDEFORM_EDIT_PLUGIN_H

#include <common/plugins/interfaces/edit_plugin.h>

class SketchDeformEditFactory : public QObject, public EditPlugin
{
	Q_OBJECT
	MESHLAB_PLUGIN_IID_EXPORTER(EDIT_PLUGIN_IID)
	Q_INTERFACES(EditPlugin)

public:
	SketchDeformEditFactory();
	QString pluginName() const override;
	EditTool* getEditTool(const QAction*) override;
	QString getEditToolDescription(const QAction*) override;

private:
	QAction* sketch;
};

#endif
