/* sketchdeform MeshLab filter plugin (see filter_sketchdeform.h).
 * SPDX-License-Identifier: GPL-3.0-or-later */
#include "filter_sketchdeform.h"
#include "sketchdeform_abi.h"
#include "sketchdeform_bridge.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <unistd.h>
#include <vector>

#include <QCoreApplication>
#include <QDir>
#include <QFile>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QProcessEnvironment>
#include <QFileInfo>
#include <QTemporaryDir>

#include <vcg/complex/algorithms/update/bounding.h>
#include <vcg/complex/algorithms/update/normal.h>
#include <vcg/complex/allocate.h>


namespace {

using sdbridge::OutLayer;

/* One filter call: the input mesh, the progress callback, the results (applied to the
 * document only once the whole computation has succeeded, so an error leaves every mesh as
 * it was). */
struct Context : sdbridge::Result {
	std::vector<double> V;          // input positions, (n, 3) row-major, double in both builds
	std::vector<int> F;             // input faces, (m, 3)
	vcg::CallBackPos* cb = nullptr;
	QString error;
};

typedef sketchdeform_handler Handler;
Handler g_handler = nullptr;

}  // namespace

/* -- the C interface the Python package calls through ctypes ------------------------------ */

SD_EXPORT int sketchdeform_abi_version() { return SKETCHDEFORM_ABI_VERSION; }
SD_EXPORT const char* sketchdeform_meshlab_version()
{
	static const std::string v = meshlab::meshlabVersion();
	return v.c_str();
}
SD_EXPORT void sketchdeform_set_handler(Handler h) { g_handler = h; }
SD_EXPORT void sketchdeform_skip_exit_destructors()
{
	/* exit() runs its handlers last registered first: this one runs before the destructors
	 * registered when pymeshlab's libraries were loaded, and ends the process there. */
	static bool registered = false;
	if (registered)
		return;
	registered = true;
	on_exit(
		[](int status, void*) {
			std::fflush(nullptr);
			_exit(status);
		},
		nullptr);
}
SD_EXPORT long long sd_vertex_count(void* c) { return (long long)((Context*)c)->V.size() / 3; }
SD_EXPORT long long sd_face_count(void* c) { return (long long)((Context*)c)->F.size() / 3; }
SD_EXPORT void sd_get_mesh(void* c, double* V, int* F)
{
	Context* x = (Context*)c;
	std::memcpy(V, x->V.data(), x->V.size() * sizeof(double));
	std::memcpy(F, x->F.data(), x->F.size() * sizeof(int));
}
SD_EXPORT void sd_set_mesh(void* c, const double* V, long long nv, const int* F, long long nf)
{
	Context* x = (Context*)c;
	x->hasMesh = true;
	x->outV.assign(V, V + 3 * nv);
	x->outF.assign(F, F + 3 * nf);
}
SD_EXPORT void sd_set_origin(void* c, long long n_input, const int* vf, const double* vw,
                             long long k, const int* fp, const double* cw, long long nf)
{
	Context* x = (Context*)c;
	x->hasOrigin = true;
	x->originInputs = n_input;
	x->originFrom.assign(vf, vf + 3 * k);
	x->originVW.assign(vw, vw + 3 * k);
	x->originParent.assign(fp, fp + nf);
	x->originCW.assign(cw, cw + 9 * nf);
}
SD_EXPORT void sd_set_quality(void* c, const double* q, long long n)
{
	Context* x = (Context*)c;
	x->hasQuality = true;
	x->quality.assign(q, q + n);
}
SD_EXPORT void sd_set_selection(void* c, const unsigned char* v, long long nv,
                                const unsigned char* f, long long nf)
{
	Context* x = (Context*)c;
	x->hasSelection = true;
	x->vsel.assign(v, v + nv);
	x->fsel.assign(f, f + nf);
}
SD_EXPORT void sd_add_layer(void* c, const char* name, const double* V, long long nv,
                            const int* F, long long nf)
{
	Context* x = (Context*)c;
	x->layers.push_back({QString::fromUtf8(name), std::vector<double>(V, V + 3 * nv),
	                     std::vector<int>(F, F + 3 * nf)});
}
SD_EXPORT void sd_set_error(void* c, const char* msg) { ((Context*)c)->error = QString::fromUtf8(msg); }
SD_EXPORT void sd_log(void* c, const char* msg) { ((Context*)c)->log << QString::fromUtf8(msg); }
SD_EXPORT void sd_progress(void* c, int percent, const char* msg)
{
	Context* x = (Context*)c;
	if (x->cb != nullptr)
		x->cb(percent, msg);
}

namespace {

/* -- the external run (MeshLab's GUI, where no Python handler is installed) ---------------- */

/* One long-lived `sketchdeform meshlab-worker` per MeshLab process: Python and the package
 * load once, so a filter run costs its computation, not an interpreter's start (2-3 s). It is
 * started when a sketch filter's dialog opens (initParameterList), so it is usually ready by
 * the time Apply is pressed, and started again if it died. A request and its answer are one
 * JSON line each (sketchdeform/meshlab.py, serve_worker); the mesh and the result travel as
 * files, as for a one-shot run. Filters run on MeshLab's main thread; the progress callback
 * processes events, so a second call during one is refused rather than interleaved. */
class Worker
{
public:
	void start(const QString& exe)
	{
		if (proc != nullptr && (proc->state() == QProcess::NotRunning || exe != program))
			discard();
		if (proc != nullptr)
			return;
		program = exe;
		proc = new QProcess();
		proc->setProcessEnvironment(sdbridge::workerEnvironment());
		proc->setProcessChannelMode(QProcess::ForwardedErrorChannel);   // tracebacks: MeshLab's terminal
		proc->start(exe, {"meshlab-worker"});
		ready = false;
	}

	void call(const QString& exe, const QByteArray& request, Context& x)
	{
		if (busy)
			throw MLException("sketchdeform: another sketch filter is still running; wait for it to finish");
		busy = true;
		try {
			run(exe, request, x);
		}
		catch (...) {
			busy = false;
			throw;
		}
		busy = false;
	}

	/* MeshLab quits: the worker's input closes and it ends. */
	void stop()
	{
		if (proc == nullptr)
			return;
		proc->closeWriteChannel();
		if (!proc->waitForFinished(3000))
			proc->kill();
		proc->waitForFinished(1000);
		delete proc;
		proc = nullptr;
	}

private:
	QProcess* proc = nullptr;
	QString program;
	bool ready = false;
	bool busy = false;

	void discard()
	{
		proc->kill();
		proc->waitForFinished(1000);
		delete proc;
		proc = nullptr;
	}

	QString died(const QString& when)
	{
		QString why = proc->error() == QProcess::FailedToStart
		    ? QString("cannot run '%1' (%2); install sketchdeform (pip install sketchdeform) and put "
		              "its sketchdeform command on the PATH, or set SKETCHDEFORM_EXE to its path")
		          .arg(program, proc->errorString())
		    : QString("sketchdeform: the worker '%1 meshlab-worker' stopped %2 (exit %3); its "
		              "messages are in MeshLab's terminal, and the next filter run starts a new one")
		          .arg(program, when).arg(proc->exitCode());
		discard();
		return why;
	}

	/* The worker's next line; false if it ended first. Progress ticks keep the GUI alive. */
	bool readLine(QByteArray& line, Context& x)
	{
		int tick = 0;
		while (!proc->canReadLine()) {
			if (proc->state() == QProcess::NotRunning)
				return false;
			proc->waitForReadyRead(100);
			if (x.cb != nullptr)
				x.cb((tick++ * 2) % 100, "sketchdeform: computing");
		}
		line = proc->readLine().trimmed();
		return true;
	}

	void run(const QString& exe, const QByteArray& request, Context& x)
	{
		start(exe);
		if (!proc->waitForStarted(30000) && proc->state() != QProcess::Running)
			throw MLException(died("before it started"));
		QByteArray line;
		if (!ready) {
			if (!readLine(line, x))
				throw MLException(died("while starting"));
			QJsonObject hello = QJsonDocument::fromJson(line).object();
			if (hello.value("protocol").toInt(-1) != SKETCHDEFORM_WORKER_PROTOCOL) {
				discard();
				throw MLException(QString("sketchdeform: '%1 meshlab-worker' does not speak this "
				                          "plugin's protocol (it said: %2); install the sketchdeform "
				                          "of this plugin's version").arg(program, QString::fromUtf8(line.left(200))));
			}
			ready = true;
		}
		proc->write(request + "\n");
		if (!readLine(line, x))
			throw MLException(died("during the filter"));
		QJsonObject reply = QJsonDocument::fromJson(line).object();
		if (reply.contains("error"))
			throw MLException(reply.value("error").toString());
		if (!reply.value("ok").toBool()) {
			discard();
			throw MLException(QString("sketchdeform: the worker answered '%1'; install the "
			                          "sketchdeform of this plugin's version").arg(QString::fromUtf8(line.left(200))));
		}
	}
};

Worker& worker()
{
	static Worker* w = nullptr;
	if (w == nullptr) {
		w = new Worker();
		if (QCoreApplication::instance() != nullptr)
			QObject::connect(QCoreApplication::instance(), &QCoreApplication::aboutToQuit, [] { worker().stop(); });
	}
	return *w;
}

void runExternal(const QString& exe, const QString& filter, const QByteArray& params, Context& x)
{
	QTemporaryDir dir;
	if (!dir.isValid())
		throw MLException("sketchdeform: cannot make a temporary folder; check TMPDIR and free space");
	QString in = dir.filePath("input.sdmesh"), out = dir.filePath("result.sdres"),
	        pj = dir.filePath("params.json");
	QFile pf(pj);
	if (!sdbridge::writeMeshFile(in, x.V, x.F) || !pf.open(QIODevice::WriteOnly) || pf.write(params) != params.size())
		throw MLException("sketchdeform: cannot write the mesh to a temporary folder; check free space");
	pf.close();
	QJsonObject req;
	req["filter"] = filter;
	req["params"] = pj;
	req["mesh"] = in;
	req["result"] = out;
	worker().call(exe, QJsonDocument(req).toJson(QJsonDocument::Compact), x);
	if (!sdbridge::readResultFile(out, x))
		throw MLException(QString("sketchdeform: '%1' wrote no readable result; is it the "
		                          "sketchdeform of this plugin's version?").arg(exe));
}

/* -- the document side ----------------------------------------------------------------------- */

/* A MeshLab shot (vcg: rows of rot are the view's axes, tra its viewpoint, the camera looking
 * down -z, pixels from the bottom-left corner, y up) as the stroke-session camera (OpenCV:
 * x right, y down, z forwards, pixels from the top-left corner). */
QJsonObject cameraOfShot(const Shotm& shot)
{
	const vcg::Camera<Scalarm>& in = shot.Intrinsics;
	const double w = in.ViewportPx[0], h = in.ViewportPx[1];
	const double fx = in.FocalMm / in.PixelSizeMm[0], fy = in.FocalMm / in.PixelSizeMm[1];
	const Point3m c = shot.GetViewPoint();
	const double flip[3] = {1, -1, -1};
	QJsonArray E, K;
	for (int i = 0; i < 3; ++i) {
		QJsonArray row;
		double t = 0;
		for (int j = 0; j < 3; ++j) {
			double r = flip[i] * (double)shot.Extrinsics.Rot()[i][j];
			row.append(r);
			t -= r * (double)c[j];
		}
		row.append(t);
		E.append(row);
	}
	E.append(QJsonArray{0.0, 0.0, 0.0, 1.0});
	K.append(QJsonArray{fx, 0.0, (double)in.CenterPx[0]});
	K.append(QJsonArray{0.0, fy, h - (double)in.CenterPx[1]});
	K.append(QJsonArray{0.0, 0.0, 1.0});
	QJsonObject cam;
	cam["width"] = (int)w;
	cam["height"] = (int)h;
	cam["intrinsic"] = K;
	cam["extrinsic"] = E;
	return cam;
}

}  // namespace

SketchDeformPlugin::SketchDeformPlugin()
{
	typeList = {FP_BEND, FP_TWIST, FP_SCALE, FP_REGION, FP_SESSION, FP_MORPH, FP_LIVE};
	for (ActionIDType t : types())
		actionList.push_back(new QAction(filterName(t), this));
}

QString SketchDeformPlugin::pluginName() const { return "FilterSketchDeform"; }

/* The filters' ids for the helpers below, which are not members (the reference documentation
 * asks them without a plugin instance). */
enum : int {
	FP_BEND = SketchDeformPlugin::FP_BEND, FP_TWIST = SketchDeformPlugin::FP_TWIST,
	FP_SCALE = SketchDeformPlugin::FP_SCALE, FP_REGION = SketchDeformPlugin::FP_REGION,
	FP_SESSION = SketchDeformPlugin::FP_SESSION, FP_MORPH = SketchDeformPlugin::FP_MORPH,
	FP_LIVE = SketchDeformPlugin::FP_LIVE
};

static QString nameOf(int f)
{
	switch (f) {
	case FP_BEND: return "Sketch Bend";
	case FP_TWIST: return "Sketch Twist";
	case FP_SCALE: return "Sketch Local Scale";
	case FP_REGION: return "Sketch Region Selection";
	case FP_SESSION: return "Apply Sketch Session";
	case FP_MORPH: return "Sketch Morph Frames";
	case FP_LIVE: return "Sketch in a Live Window";
	}
	return QString();
}

static QString pythonNameOf(int f)
{
	switch (f) {
	case FP_BEND: return "apply_coord_sketch_bend";
	case FP_TWIST: return "apply_coord_sketch_twist";
	case FP_SCALE: return "apply_coord_sketch_scale";
	case FP_REGION: return "compute_selection_sketch_region";
	case FP_SESSION: return "apply_sketch_session";
	case FP_MORPH: return "generate_sketch_morph_frames";
	case FP_LIVE: return "apply_sketch_live_window";
	}
	return QString();
}

static const char* PAPER = "<br>Kho and Garland, <i>Sketching Mesh Deformations</i>, I3D 2005. "
                           "Computed by the sketchdeform package (its Python kernels).";

static QString infoOf(int f)
{
	QString s;
	switch (f) {
	case FP_BEND:
		s = "Bends the part of the mesh under a reference stroke the way the reference would bend "
		    "into a target stroke (paper 5.1). The strokes are screen points of the camera they "
		    "were drawn in; the region between the cutting planes at the stroke's ends moves, each "
		    "vertex with its closest point of the curve; what lies beyond the far end moves rigidly, "
		    "the rest stays exactly where it was. With refine, stretched and bent edges are split "
		    "(paper 5.5): the mesh keeps its layer and id but gains vertices.";
		break;
	case FP_TWIST:
		s = "Twists the part of the mesh along an axis stroke about an axis inside the model "
		    "(paper 5.2), by an angle or by the length of an amount stroke (one degree per pixel).";
		break;
	case FP_SCALE:
		s = "Scales each vertex's distance from an axis inside the model by a spline profile F(s) "
		    "along the axis stroke (paper 5.3).";
		break;
	case FP_REGION:
		s = "Selects the region of interest of a reference stroke (paper 4.2) and writes each "
		    "vertex's curve parameter s into vertex quality (paper Fig. 3): s in [0, 1] on the "
		    "region, 0 on the static part, 1 on the rigid part. Coordinates do not change.";
		break;
	case FP_SESSION:
		s = "Replays the operations of a sketchdeform stroke session (*.strokes.json) on the "
		    "current mesh; the session's own mesh key is not used.";
		break;
	case FP_MORPH:
		s = "Adds one layer per morph frame (paper 6.1) of the bend of the current mesh from the "
		    "reference into the target stroke, named after the mesh and the frame's percent of "
		    "the bend (cow_morph_25); the current mesh does not change.";
		break;
	case FP_LIVE:
		s = "Sketches on the current mesh in a sketchdeform live window. If the session file does "
		    "not exist yet (or edit is on), the window opens and saves the session there on close; "
		    "then the session is applied to the mesh. Replaying a recorded script applies the "
		    "saved session without opening a window.";
		break;
	}
	return s + PAPER;
}

QString SketchDeformPlugin::filterName(ActionIDType f) const { return nameOf(f); }
QString SketchDeformPlugin::pythonFilterName(ActionIDType f) const { return pythonNameOf(f); }
QString SketchDeformPlugin::filterInfo(ActionIDType f) const { return infoOf(f); }

SketchDeformPlugin::FilterClass SketchDeformPlugin::getClass(const QAction* a) const
{
	switch (ID(a)) {
	case FP_REGION: return FilterClass(FilterPlugin::Selection | FilterPlugin::Quality);
	case FP_MORPH: return FilterPlugin::Layer;
	default: return FilterPlugin::Smoothing;   // "Smoothing, Fairing and Deformation"
	}
}

FilterPlugin::FilterArity SketchDeformPlugin::filterArity(const QAction*) const { return SINGLE_MESH; }

int SketchDeformPlugin::getPreConditions(const QAction*) const { return MeshModel::MM_FACENUMBER; }

int SketchDeformPlugin::postCondition(const QAction* a) const
{
	switch (ID(a)) {
	case FP_REGION: return MeshModel::MM_VERTQUALITY | MeshModel::MM_VERTFLAGSELECT | MeshModel::MM_FACEFLAGSELECT;
	case FP_MORPH: return MeshModel::MM_NONE;
	default: return MeshModel::MM_ALL;        // a refined bend changes the topology
	}
}

static const char* STROKE = "A JSON list of [x, y] screen points in pixels of the camera, x to the "
                            "right and y down from the top-left corner of the image.";
static const char* CAMERA =
	"The camera the strokes were drawn in, as JSON in the stroke-session camera form: "
	"{\"width\", \"height\", \"eye\", \"target\", \"up\", \"fov_y\"} or {\"width\", \"height\", "
	"\"intrinsic\" (3x3), \"extrinsic\" (4x4 world-to-camera)}; or Open3D's camera JSON "
	"(write_pinhole_camera_parameters), or the view Open3D's window copies with Ctrl+C with "
	"\"width\" and \"height\" added.";
static const char* VIEW =
	"MeshLab's 3D view as the camera (GUI only): choose Current Trackball and press Get shot; "
	"the strokes are then pixels of the 3D view, x to the right and y down from its top-left "
	"corner. Used when Camera is empty; the log shows the camera it gave, for scripts "
	"(MeshLab 2025.07 does not keep shots in filter scripts).";
static const char* LIVE_VIEW =
	"MeshLab's 3D view as the window's first view (GUI only): choose Current Trackball and press "
	"Get shot; the window opens at the 3D view's size, seeing what it sees. Used when Camera is "
	"empty.";
static const char* SPLINE = "Spline control points as JSON [[s, F(s)], ...], s strictly increasing in "
                            "[0, 1]; empty for none.";

/* The parameters of a filter; they do not depend on the mesh. */
static RichParameterList parametersOf(int id)
{
	RichParameterList p;
	switch (id) {
	case FP_BEND:
		p.addParam(RichString("reference", "", "Reference stroke", QString("Drawn along the part to bend. ") + STROKE));
		p.addParam(RichString("target", "", "Target stroke", QString("Where the reference should go. ") + STROKE));
		p.addParam(RichString("camera", "", "Camera", CAMERA));
		p.addParam(RichShot("view", Shotm(), "View", VIEW));
		p.addParam(RichString("turning_offset", "", "Turning offset spline",
		                      QString("Offsets the target's turning angles by F(s) - s (paper 5.3, eq. 8). ") + SPLINE));
		p.addParam(RichString("partition", "", "Cut lines",
		                      "JSON list of cut lines, each two [x, y] screen points (paper 4.2.1): every "
		                      "part they cut off the region moves rigidly. Empty for none."));
		p.addParam(RichBool("smooth", true, "Smooth parameters", "Smooth the deformation parameters over the region (paper 5.4)."));
		p.addParam(RichBool("refine", false, "Refine", "Split the region's stretched and bent edges (paper 5.5)."));
		break;
	case FP_TWIST:
		p.addParam(RichString("reference", "", "Axis stroke", QString("Drawn along the part to twist; every node's ray must enter and leave the model. ") + STROKE));
		p.addParam(RichString("camera", "", "Camera", CAMERA));
		p.addParam(RichShot("view", Shotm(), "View", VIEW));
		p.addParam(RichString("angle", "0", "Angle (degrees)",
		                      "Maximum twist in degrees, reached at s = 1 (a number; kept as text so that it "
		                      "travels in double precision: pymeshlab passes MeshLab float parameters in "
		                      "single precision). Leave 0 when an amount stroke is given."));
		p.addParam(RichString("amount", "", "Amount stroke",
		                      QString("Instead of angle: one degree per pixel of its length, positive when its end lies right of its start. ") + STROKE));
		p.addParam(RichString("speed", "", "Speed spline", QString("theta(s) = F(s) theta_max (paper 5.3). ") + SPLINE));
		p.addParam(RichBool("smooth", true, "Smooth parameters", "Smooth the twist angle over the region (paper 5.4)."));
		break;
	case FP_SCALE:
		p.addParam(RichString("reference", "", "Axis stroke", QString("Drawn along the part to scale. ") + STROKE));
		p.addParam(RichString("camera", "", "Camera", CAMERA));
		p.addParam(RichShot("view", Shotm(), "View", VIEW));
		p.addParam(RichString("profile", "", "Scale profile", QString("F(s), the factor on the distance from the axis (1: unchanged). ") + SPLINE));
		p.addParam(RichBool("smooth", false, "Smooth the factor",
		                    "Smooth F - 1 over the region (paper 5.4), so that a profile starting away from 1 "
		                    "or changing fast leaves no ridge; off, each vertex takes F at its own s."));
		break;
	case FP_REGION:
		p.addParam(RichString("reference", "", "Reference stroke", STROKE));
		p.addParam(RichString("camera", "", "Camera", CAMERA));
		p.addParam(RichShot("view", Shotm(), "View", VIEW));
		break;
	case FP_SESSION:
		p.addParam(RichFileOpen("session", "", {"*.strokes.json", "*.json"}, "Stroke session",
		                        "A *.strokes.json file (the stroke-session format, version 1)."));
		break;
	case FP_MORPH:
		p.addParam(RichString("reference", "", "Reference stroke", STROKE));
		p.addParam(RichString("target", "", "Target stroke", STROKE));
		p.addParam(RichString("camera", "", "Camera", CAMERA));
		p.addParam(RichShot("view", Shotm(), "View", VIEW));
		p.addParam(RichString("frames", "[0, 0.25, 0.5, 0.75, 1]", "Frames",
		                      "JSON list of fractions in [0, 1]: 0 the input, 1 the full bend."));
		break;
	case FP_LIVE:
		p.addParam(RichFileSave("session", "sketch.strokes.json", "*.strokes.json", "Session file",
		                        "Where the window saves the session; the filter applies it."));
		p.addParam(RichBool("edit", false, "Edit", "Open the window even if the session file exists (going on from it)."));
		p.addParam(RichString("camera", "", "Camera",
		                      QString("The view the window opens in, when it opens on the mesh (a new session); "
		                              "empty: a view framing the mesh. ") + CAMERA));
		p.addParam(RichShot("view", Shotm(), "View", LIVE_VIEW));
		break;
	}
	return p;
}

RichParameterList SketchDeformPlugin::initParameterList(const QAction* a, const MeshModel&)
{
	/* The GUI (not pymeshlab, which asks every filter's parameters when it loads the plugin):
	 * the worker loads while the user fills the dialog. */
	if (g_handler == nullptr && QCoreApplication::instance() != nullptr &&
	    QCoreApplication::instance()->inherits("QGuiApplication"))
		worker().start(sdbridge::executable());
	return parametersOf(ID(a));
}

/* Every filter's names, help and parameters (name, label, help, type, default, hidden) as
 * JSON: the reference documentation and the Python docstrings are made from it, so that they
 * say what MeshLab shows. */
SD_EXPORT const char* sketchdeform_filter_docs()
{
	static std::string out;
	if (out.empty()) {
		QJsonArray filters;
		for (int id = SketchDeformPlugin::FP_BEND; id <= SketchDeformPlugin::FP_LIVE; ++id) {
			QJsonArray params;
			RichParameterList pl = parametersOf(id);
			for (unsigned int i = 0; i < pl.size(); ++i) {
				const RichParameter& rp = pl.at(i);
				QJsonObject q;
				q["name"] = rp.name();
				q["label"] = rp.fieldDescription();
				q["help"] = rp.toolTip();
				q["type"] = rp.stringType();
				q["hidden"] = rp.isAdvanced();
				const Value& v = rp.value();
				if (v.isBool())
					q["default"] = v.getBool();
				else if (v.isString())
					q["default"] = v.getString();
				else if (v.isShot()) {       /* MeshLab's view: pymeshlab cannot pass a shot */
					q["default"] = QJsonValue();
					q["gui_only"] = true;
				}
				params.append(q);
			}
			QJsonObject f;
			f["python_name"] = pythonNameOf(id);
			f["name"] = nameOf(id);
			f["help"] = infoOf(id);
			f["parameters"] = params;
			filters.append(f);
		}
		out = QJsonDocument(filters).toJson(QJsonDocument::Compact).toStdString();
	}
	return out.c_str();
}

std::map<std::string, QVariant> SketchDeformPlugin::applyFilter(
	const QAction* action, const RichParameterList& par, MeshDocument& md,
	unsigned int& postConditionMask, vcg::CallBackPos* cb)
{
	MeshModel* mm = md.mm();
	if (mm == nullptr)
		throw MLException("sketchdeform: no current mesh; load a mesh first");
	CMeshO& m = mm->cm;
	if (m.fn == 0)
		throw MLException("sketchdeform: the current mesh has no faces; a point cloud cannot be deformed by sketching");

	/* Only the filter's own parameters travel: the GUI's MainWindow::executeFilter joins
	 * MeshLab's global parameters (MeshLab::Appearance::..., the decorators') into ``par``. */
	QJsonObject params;
	const RichParameterList own = parametersOf(ID(action));
	for (unsigned int i = 0; i < own.size(); ++i) {
		const QString key = own.at(i).name();
		const RichParameter& rp = par.hasParameter(key) ? par.getParameterByName(key) : own.at(i);
		const Value& v = rp.value();
		if (v.isShot()) {         /* the view (GUI only): the camera, when no camera is given */
			const Shotm shot = v.getShot();
			if (!shot.IsValid())
				continue;
			if (!params.value("camera").toString().trimmed().isEmpty())
				throw MLException("camera and view: both are set; empty Camera to use the view, or "
				                  "reopen the dialog (its View is unset) to use the camera");
			if (shot.Intrinsics.cameraType != vcg::Camera<Scalarm>::PERSPECTIVE)
				throw MLException("view: MeshLab's view is orthographic (FOV below 5 degrees); widen "
				                  "the FOV (Shift + mouse wheel in the 3D view) and press Get shot again");
			const QByteArray cam = QJsonDocument(cameraOfShot(shot)).toJson(QJsonDocument::Compact);
			params["camera"] = QString::fromUtf8(cam);
			/* logged before the computation: a run that fails still shows the camera */
			log("sketchdeform: camera of the view: %s", cam.constData());
		}
		else if (v.isBool())
			params[rp.name()] = v.getBool();
		else if (v.isFloat())
			params[rp.name()] = (double)v.getFloat();
		else
			params[rp.name()] = v.getString();
	}
	QString name = pythonFilterName(ID(action));
	QByteArray json = QJsonDocument(params).toJson(QJsonDocument::Compact);

	Context x;
	x.cb = cb;
	sdbridge::meshToArrays(m, x.V, x.F);
	if (g_handler != nullptr) {
		QByteArray n = name.toUtf8();
		if (g_handler(n.constData(), json.constData(), &x) != 0 || !x.error.isEmpty())
			throw MLException(x.error.isEmpty() ? QString("sketchdeform: %1 failed").arg(name) : x.error);
	}
	else
		runExternal(sdbridge::executable(), name, json, x);

	/* check everything before the document changes */
	size_t nv = x.V.size() / 3;
	if (x.hasMesh && (x.outV.size() % 3 != 0 || x.outF.size() % 3 != 0 || !sdbridge::validIndices(x.outF, x.outV.size() / 3)))
		throw MLException("sketchdeform: the computation returned a malformed mesh");
	if ((x.hasQuality && x.quality.size() != nv) ||
	    (x.hasSelection && (x.vsel.size() != nv || x.fsel.size() != x.F.size() / 3)))
		throw MLException("sketchdeform: the computation returned per-vertex values of the wrong size");
	for (const OutLayer& l : x.layers)
		if (!sdbridge::validIndices(l.F, l.V.size() / 3))
			throw MLException("sketchdeform: the computation returned a malformed layer");

	postConditionMask = MeshModel::MM_NONE;
	if (x.hasMesh) {
		if (x.outV.size() == x.V.size() && x.outF == x.F) {
			for (size_t i = 0; i < nv; ++i)
				m.vert[i].P() = Point3m(x.outV[3 * i], x.outV[3 * i + 1], x.outV[3 * i + 2]);
			postConditionMask = MeshModel::MM_VERTCOORD | MeshModel::MM_VERTNORMAL | MeshModel::MM_FACENORMAL;
		}
		else {   /* refined: the same mesh (layer, id, name) with the new vertices and faces */
			sdbridge::refineMesh(m, x.outV, x.outF, &x);
			postConditionMask = MeshModel::MM_ALL;
		}
		vcg::tri::UpdateBounding<CMeshO>::Box(m);
		if (m.fn > 0)
			vcg::tri::UpdateNormal<CMeshO>::PerVertexNormalizedPerFaceNormalized(m);
	}
	if (x.hasQuality) {
		mm->updateDataMask(MeshModel::MM_VERTQUALITY);
		for (size_t i = 0; i < nv; ++i)
			m.vert[i].Q() = (Scalarm)x.quality[i];
		postConditionMask |= MeshModel::MM_VERTQUALITY;
	}
	if (x.hasSelection) {
		for (size_t i = 0; i < nv; ++i) {
			if (x.vsel[i]) m.vert[i].SetS(); else m.vert[i].ClearS();
		}
		for (size_t i = 0; i < x.fsel.size(); ++i) {
			if (x.fsel[i]) m.face[i].SetS(); else m.face[i].ClearS();
		}
		postConditionMask |= MeshModel::MM_VERTFLAGSELECT | MeshModel::MM_FACEFLAGSELECT;
	}
	for (const OutLayer& l : x.layers) {
		MeshModel* nm = md.addNewMesh("", QFileInfo(mm->label()).completeBaseName() + "_" + l.name, false);
		sdbridge::fillMesh(nm->cm, l.V, l.F);
		nm->updateBoxAndNormals();
	}
	for (const QString& line : x.log)
		log("%s", line.toUtf8().constData());
	return std::map<std::string, QVariant>();
}

MESHLAB_PLUGIN_NAME_EXPORTER(SketchDeformPlugin)
