/* sketchdeform's MeshLab edit tool (see edit_sketchdeform.h).
 * SPDX-License-Identifier: GPL-3.0-or-later */
#include "edit_sketchdeform.h"
#include "sketchdeform_abi.h"
#include "sketchdeform_bridge.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

#include <GL/gl.h>

#include <QAction>
#include <QApplication>
#include <QDesktopWidget>
#include <QDir>
#include <QElapsedTimer>
#include <QFileInfo>
#include <QFont>
#include <QFontMetrics>
#include <QGridLayout>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QKeyEvent>
#include <QLabel>
#include <QMouseEvent>
#include <QPainter>
#include <QPainterPath>
#include <QPixmap>
#include <QPointer>
#include <QProcess>
#include <QProcessEnvironment>
#include <QPushButton>
#include <QTemporaryDir>
#include <QTimer>
#include <QVBoxLayout>
#include <QWheelEvent>
#include <QWidget>

#include <common/ml_shared_data_context/ml_scene_gl_shared_data_context.h>
#include <vcg/complex/algorithms/update/bounding.h>
#include <vcg/complex/algorithms/update/normal.h>

namespace {

class SketchDeformTool;

/* How long a pointer move waits for the worker's answer to show it in the next paint. */
const int ANSWER_WAIT_MS = 60;

/* The worker: one `sketchdeform meshlab-edit-worker` per MeshLab process, kept between
 * activations of the tool, so that Python and the package load once. Its answers go to the
 * active tool; one request is in flight at a time. */
struct Link {
	QProcess* proc = nullptr;
	QString program;
	bool ready = false;           // its first line read and its protocol checked
	QJsonObject hello;
	int discard = 0;              // answers still to come for a tool that has ended
};
Link g_link;
SketchDeformTool* g_tool = nullptr;

void startWorker();

/* Navigation inside the tool. MeshLab hands every mouse event to an active edit tool, so its
 * view could only be turned after Esc. A filter on the view hands the other buttons to
 * MeshLab's own trackball: a right drag is MeshLab's left drag (it turns the view; with Ctrl it
 * pans, with Shift it zooms, MeshLab's modifiers), a middle drag its middle drag (pan), the
 * wheel its wheel (zoom; Shift + wheel the FOV), a right double click its double click (the
 * centre). The tool is suspended for the event's length with MeshLab's own "Not editing"
 * action (Esc's), the only way into the trackball: GLArea exports nothing a plugin could call. */
class Navigator : public QObject
{
public:
	Navigator(QWidget* view, QAction* suspend) : view(view), suspend(suspend)
	{
		view->installEventFilter(this);
	}
	~Navigator() override
	{
		if (view.isNull())
			return;
		if (held != Qt::NoButton)      /* ended mid-drag: MeshLab's trackball gets its release */
			end(QPoint(0, 0), Qt::NoModifier);
		view->removeEventFilter(this);
	}

	bool navigating() const { return held != Qt::NoButton; }
	std::function<void()> moved;      /* called after each navigation */

	bool eventFilter(QObject* o, QEvent* ev) override
	{
		if (o != view.data() || passing || suspend.isNull())
			return false;
		const QEvent::Type t = ev->type();
		if (t == QEvent::MouseButtonPress || t == QEvent::MouseButtonRelease || t == QEvent::MouseButtonDblClick) {
			QMouseEvent* e = static_cast<QMouseEvent*>(ev);
			if (t == QEvent::MouseButtonRelease && held != Qt::NoButton) {
				if (e->button() == held)
					end(e->pos(), e->modifiers());
				return true;
			}
			const Qt::MouseButton as = e->button() == Qt::RightButton ? Qt::LeftButton
			                         : e->button() == Qt::MiddleButton ? Qt::MiddleButton : Qt::NoButton;
			if (as == Qt::NoButton || held != Qt::NoButton || suspended() || (e->buttons() & Qt::LeftButton))
				return false;
			if (t == QEvent::MouseButtonDblClick) {
				toggle();
				pass(QMouseEvent(t, e->pos(), as, as, e->modifiers()));
				toggle();
				finished();
				return true;
			}
			if (t != QEvent::MouseButtonPress)
				return false;
			toggle();
			held = e->button();
			mapped = as;
			pass(QMouseEvent(t, e->pos(), as, as, e->modifiers()));
			return true;
		}
		if (t == QEvent::Wheel && held == Qt::NoButton && !suspended()) {
			QWheelEvent* e = static_cast<QWheelEvent*>(ev);
			toggle();
			pass(QWheelEvent(e->posF(), e->globalPosF(), e->pixelDelta(), e->angleDelta(), e->buttons(),
			                 e->modifiers(), e->phase(), e->inverted()));
			toggle();
			finished();
			return true;
		}
		return false;
	}

private:
	QPointer<QWidget> view;           /* MeshLab may end the view before the tool */
	QPointer<QAction> suspend;
	bool passing = false;
	Qt::MouseButton held = Qt::NoButton, mapped = Qt::NoButton;

	bool suspended() const { return suspend.isNull() || suspend->isChecked(); }
	void toggle()
	{
		if (!suspend.isNull())
			suspend->trigger();
	}

	void pass(QEvent&& e)
	{
		passing = true;
		QCoreApplication::sendEvent(view, &e);
		passing = false;
	}

	void end(const QPoint& at, Qt::KeyboardModifiers mods)
	{
		pass(QMouseEvent(QEvent::MouseButtonRelease, at, mapped, Qt::NoButton, mods));
		held = mapped = Qt::NoButton;
		if (suspended())
			toggle();
		finished();
	}

	void finished()
	{
		if (moved)
			moved();
	}
};

/* MeshLab's "Not editing" action (Esc): checkable, on the main window. */
QAction* suspendAction(QWidget* view)
{
	for (QAction* a : view->window()->findChildren<QAction*>())
		if (a->isCheckable() && a->shortcut() == QKeySequence(Qt::Key_Escape))
			return a;
	return nullptr;
}

class SketchDeformTool : public EditTool
{
public:
	static const QString info()
	{
		return "Sketch Deform: draw a reference stroke along a part of the mesh, then a target "
		       "stroke: the part bends the way the reference would bend into the target (Kho and "
		       "Garland, Sketching Mesh Deformations, 2005). Twist, local scale, cut lines, the "
		       "spline handles, morph, undo and redo are keys (the panel lists them). A right drag "
		       "turns the view (Ctrl: pans, Shift: zooms), the wheel zooms, a right double click "
		       "centres it; Esc suspends the tool. "
		       "The session is kept beside the mesh (s saves it).";
	}

	~SketchDeformTool() override { finish(); }

	/* MeshLab calls this one; the document is kept for the morph's layers (l) */
	bool startEdit(MeshDocument& md, GLArea* gla, MLSceneGLSharedDataContext* cont) override
	{
		doc = &md;
		return md.mm() != nullptr && startEdit(*md.mm(), gla, cont);
	}

	bool startEdit(MeshModel& m, GLArea* gla, MLSceneGLSharedDataContext* cont) override
	{
		if (m.cm.fn == 0) {
			log("sketchdeform: the current mesh has no faces; a point cloud cannot be deformed by sketching");
			return false;
		}
		finish();
		mm = &m;
		shared = cont;
		view = nullptr;
		for (QWidget* w : QApplication::allWidgets())        /* GLArea is a QGLWidget */
			if ((void*)w == (void*)gla)
				view = w;
		QAction* suspend = view != nullptr ? suspendAction(view) : nullptr;
		if (suspend != nullptr) {
			nav = new Navigator(view, suspend);
			nav->moved = [this] { viewMoved(); };
		}
		else
			log("sketchdeform: MeshLab's Not editing action (Esc) is not found: the view turns only "
			    "with the tool off");
		dir = new QTemporaryDir();
		std::vector<double> V;
		std::vector<int> F;
		sdbridge::meshToArrays(m.cm, V, F);
		inputWedges.clear();                 /* what a refinement's wedges are made from */
		if (vcg::tri::HasPerWedgeTexCoord(m.cm))
			for (size_t i = 0; i < m.cm.face.size(); ++i)
				for (int k = 0; k < 3; ++k)
					inputWedges.push_back(m.cm.face[i].WT(k));
		if (!dir->isValid() || !sdbridge::writeMeshFile(dir->filePath("mesh.sdmesh"), V, F)) {
			log("sketchdeform: cannot write the mesh to a temporary folder; check TMPDIR and free space");
			finish();
			return false;
		}
		g_tool = this;
		/* MeshLab quits without ending its edit tool: the temporary folder goes at its quit */
		static bool quitting = false;
		if (!quitting && QCoreApplication::instance() != nullptr) {
			quitting = true;
			QObject::connect(QCoreApplication::instance(), &QCoreApplication::aboutToQuit, [] {
				if (g_tool != nullptr)
					g_tool->finish();
			});
		}
		startWorker();
		if (g_link.ready)
			onReady();
		status = "starting sketchdeform...";
		showPanel();
		if (view != nullptr)       /* the tool's keys work at once, without a click in the view */
			view->setFocus();
		return true;
	}

	void endEdit(MeshModel&, GLArea*, MLSceneGLSharedDataContext*) override { finish(); }

	void mousePressEvent(QMouseEvent* e, MeshModel&, GLArea*) override
	{
		if (e->button() != Qt::LeftButton || (nav != nullptr && nav->navigating()))
			return;
		if (orthographic) {
			const char* why = "sketchdeform: MeshLab's view is orthographic (FOV below 5 degrees); "
			                  "widen the FOV (Shift + mouse wheel in the 3D view) to draw strokes";
			log("%s", why);
			status = why;
			if (statusLabel != nullptr)
				statusLabel->setText(status);
			return;
		}
		drawing = true;
		queue.append(QJsonArray{"press", px(e->pos().x()), px(e->pos().y()), "left"});
		pump();
	}

	void mouseMoveEvent(QMouseEvent* e, MeshModel&, GLArea*) override
	{
		if (!drawing)
			return;
		queue.append(QJsonArray{"move", px(e->pos().x()), px(e->pos().y())});
		pump();
		waitBriefly();
	}

	/* Once per paint, the answer to the moves so far is waited for here, up to ANSWER_WAIT_MS,
	 * so that the paint this move asks for shows it. Otherwise Qt runs that paint first (and
	 * with a mesh that paints slower than the pointer moves, one more after it) before the
	 * answer's notifier: measured on a 100k-vertex mesh under llvmpipe, two paints per
	 * update. An answer slower than the wait comes as before, the view never waiting longer. */
	void waitBriefly()
	{
		if (!inFlight || answeredSincePaint || g_link.proc == nullptr)
			return;
		QElapsedTimer t;
		t.start();
		while (inFlight && g_link.proc != nullptr && t.elapsed() < ANSWER_WAIT_MS)
			if (!g_link.proc->waitForReadyRead(int(ANSWER_WAIT_MS - t.elapsed())))
				break;
	}

	void mouseReleaseEvent(QMouseEvent* e, MeshModel&, GLArea*) override
	{
		if (!drawing || e->button() != Qt::LeftButton)
			return;
		drawing = false;
		queue.append(QJsonArray{"release", px(e->pos().x()), px(e->pos().y())});
		pump();
	}

	void keyPressEvent(QKeyEvent* e, MeshModel&, GLArea*) override
	{
		const QString k = e->text().toLower();
		if (k.size() != 1 || !k[0].isLetter() || (e->modifiers() & (Qt::ControlModifier | Qt::AltModifier)))
			return;
		e->accept();
		key(k);
	}

	void key(const QString& k)
	{
		queue.append(QJsonArray{"key", k});
		pump();
	}

	void decorate(MeshModel& m, GLArea*, QPainter*) override
	{

		double mv[16], pr[16];
		GLint vp[4];
		glGetDoublev(GL_MODELVIEW_MATRIX, mv);
		glGetDoublev(GL_PROJECTION_MATRIX, pr);
		glGetIntegerv(GL_VIEWPORT, vp);
		width = vp[2];
		height = vp[3];
		if (view != nullptr && view->width() > 0)
			dpr = (double)width / view->width();
		orthographic = std::fabs(pr[11]) < 0.5;      /* a perspective projection has -1 there */
		camera = cameraOf(mv, pr, m.cm.Tr);
		if (logView && !orthographic) {
			logView = false;
			log("sketchdeform: the view moved; camera of the view: %s",
			    QJsonDocument(camera).toJson(QJsonDocument::Compact).constData());
		}
		answeredSincePaint = false;
		if (g_link.ready && !startSent)
			sendStart();
		drawRegion(m);
		drawStrokes();
	}

	/* After the view was turned, zoomed or panned inside the tool: the camera the next stroke
	 * uses goes to the log once the navigation has rested (the wheel sends an event a notch). */
	void viewMoved()
	{
		const int serial = ++navSerial;
		QTimer::singleShot(400, [serial] {
			if (g_tool != nullptr && g_tool->navSerial == serial && g_tool->view != nullptr) {
				g_tool->logView = true;
				g_tool->view->update();
			}
		});
	}

	/* -- the worker's side ------------------------------------------------------------------ */

	void onReady()
	{
		buildButtons();
		if (!camera.isEmpty() && !startSent)
			sendStart();
	}

	void onAnswer(const QJsonObject& a)
	{
		inFlight = false;
		answeredSincePaint = true;
		if (a.contains("error")) {
			const QString why = a.value("error").toString();
			log("sketchdeform: %s", why.toUtf8().constData());
			status = why;
		}
		else {
			if (a.value("mesh").toBool() || a.value("colours").toBool() || a.value("layers").toInt() > 0)
				takeResult(a.value("mesh").toBool(), a.value("colours").toBool(), a.value("layers").toInt() > 0);
			strokes = a.value("strokes").toArray();
			status = a.value("status").toString();
			playing = a.value("playing").toBool();
			previews = a.value("previews").toInt();
			for (const QJsonValue& msg : a.value("messages").toArray())
				log("sketchdeform: %s", msg.toString().toUtf8().constData());
		}
		if (statusLabel != nullptr)
			statusLabel->setText(status);
		if (view != nullptr)
			view->update();
		if (playing)
			QTimer::singleShot(40, [] { if (g_tool != nullptr) g_tool->pump(true); });
		pump();
	}

	void onWorkerGone(const QString& why)
	{
		inFlight = false;
		startSent = false;
		queue = QJsonArray();
		status = why;
		log("%s", why.toUtf8().constData());
		if (statusLabel != nullptr)
			statusLabel->setText(status);
	}

	void pump(bool tick = false)
	{
		if (!g_link.ready || !startSent || inFlight || g_link.proc == nullptr)
			return;
		if (queue.isEmpty() && !(tick && playing))
			return;
		QJsonObject req;
		req["events"] = queue;
		req["camera"] = camera;
		req["result"] = dir->filePath("result.sdres");
		queue = QJsonArray();
		send(req);
	}

private:
	Navigator* nav = nullptr;
	int navSerial = 0;
	bool logView = false;
	MeshModel* mm = nullptr;
	MeshDocument* doc = nullptr;
	MLSceneGLSharedDataContext* shared = nullptr;
	QWidget* view = nullptr;
	QTemporaryDir* dir = nullptr;
	QWidget* panel = nullptr;
	QLabel* statusLabel = nullptr;
	QJsonArray queue;             // events not yet sent (all of them: a stroke keeps its points)
	QJsonObject camera;           // the view at the last paint, as a session camera
	QJsonArray strokes;           // what the worker says to draw: [kind, [[x, y], ...]]
	std::vector<unsigned char> colours;   // RGBA per vertex: the region, alpha 0 elsewhere
	std::vector<CFaceO::TexCoordType> inputWedges;   // the mesh's wedge UVs when the tool began
	std::vector<unsigned int> regionFaces;
	std::vector<unsigned int> vertexFaceStart, vertexFaces;   // faces of each vertex (CSR)
	QString status;
	bool inFlight = false, startSent = false, drawing = false, playing = false;
	bool answeredSincePaint = false;
	bool orthographic = false;    // MeshLab's view at FOV below 5 degrees: no camera of ours
	int width = 0, height = 0, previews = 0;
	double dpr = 1.0;

	double px(int logical) const { return logical * dpr; }

	void send(const QJsonObject& req)
	{
		inFlight = true;
		g_link.proc->write(QJsonDocument(req).toJson(QJsonDocument::Compact) + "\n");
	}

	/* The height of the info area MeshLab draws along the view's bottom edge (six lines of
	 * 12 px Helvetica, as GLArea::displayInfo lays it out): the spline strip stays above it. */
	static int infoAreaHeight()
	{
		QFont font;
		font.setFamily("Helvetica");
		font.setPixelSize(12);
		QFontMetrics metrics(font);
		const int border = std::max(4, metrics.leading()) / 2;
		return (metrics.height() + metrics.leading()) * 6 + 2 * border;
	}

	void sendStart()
	{
		QJsonObject s;
		s["mesh"] = dir->filePath("mesh.sdmesh");
		s["file"] = mm->fullName();
		s["session"] = sessionPath();
		s["camera"] = camera;
		s["inset_bottom"] = px(infoAreaHeight());
		QJsonObject req;
		req["start"] = s;
		startSent = true;
		send(req);
		log("sketchdeform: Sketch Deform on %s; the session goes to %s", qUtf8Printable(mm->label()),
		    qUtf8Printable(sessionPath()));
		log("sketchdeform: camera of the view: %s",
		    QJsonDocument(camera).toJson(QJsonDocument::Compact).constData());
	}

	QString sessionPath() const
	{
		QFileInfo f(mm->fullName());
		if (mm->fullName().isEmpty() || !f.dir().exists())
			return QDir::current().filePath("sketch.strokes.json");
		return f.dir().filePath(f.completeBaseName() + ".strokes.json");
	}

	void finish()
	{
		if (g_tool == this) {
			if (startSent && g_link.proc != nullptr) {
				/* the answer in flight and the stop's are not the next tool's */
				g_link.discard += (inFlight ? 1 : 0) + 1;
				g_link.proc->write("{\"stop\": true}\n");
			}
			g_tool = nullptr;
		}
		delete nav;
		nav = nullptr;
		logView = false;
		startSent = inFlight = drawing = playing = false;
		queue = QJsonArray();
		strokes = QJsonArray();
		colours.clear();
		regionFaces.clear();
		vertexFaces.clear();
		delete panel;
		panel = nullptr;
		statusLabel = nullptr;
		delete dir;
		dir = nullptr;
		if (view != nullptr)
			view->update();
	}

	void takeResult(bool mesh, bool colour, bool layers)
	{
		sdbridge::Result r;
		if (!sdbridge::readResultFile(dir->filePath("result.sdres"), r)) {
			log("sketchdeform: the worker wrote no readable result; is it the sketchdeform of this plugin's version?");
			return;
		}
		if (layers)
			addLayers(r.layers);
		CMeshO& m = mm->cm;
		if (mesh && r.hasMoved && r.movedOf == (long long)m.vert.size() &&
		    sdbridge::validIndices(r.movedIndex, m.vert.size())) {
			/* a drag: the rows that moved, and the normals of the faces around them */
			const size_t k = r.movedIndex.size();
			for (size_t j = 0; j < k; ++j)
				m.vert[r.movedIndex[j]].P() = Point3m(r.movedV[3 * j], r.movedV[3 * j + 1], r.movedV[3 * j + 2]);
			updateNormalsAround(m, r.movedIndex);
			vcg::tri::UpdateBounding<CMeshO>::Box(m);
			buffersChanged(false);
		}
		else if (mesh && r.hasMesh && r.outV.size() % 3 == 0 && r.outF.size() % 3 == 0 &&
		         sdbridge::validIndices(r.outF, r.outV.size() / 3)) {
			const size_t nv = r.outV.size() / 3;
			bool same = nv == m.vert.size() && r.outF.size() == 3 * m.face.size();
			for (size_t i = 0; same && i < m.face.size(); ++i)
				for (int k = 0; k < 3; ++k)
					same = same && (int)vcg::tri::Index(m, m.face[i].V(k)) == r.outF[3 * i + k];
			if (same)
				for (size_t i = 0; i < nv; ++i)
					m.vert[i].P() = Point3m(r.outV[3 * i], r.outV[3 * i + 1], r.outV[3 * i + 2]);
			else
				sdbridge::refineMesh(m, r.outV, r.outF, &r, &inputWedges);
			vcg::tri::UpdateBounding<CMeshO>::Box(m);
			vcg::tri::UpdateNormal<CMeshO>::PerVertexNormalizedPerFaceNormalized(m);
			if (!same)
				vertexFaces.clear();                /* made again on the next drag */
			buffersChanged(!same);
		}
		if (colour && r.hasColours) {
			colours = r.colours;
			regionFaces.clear();
			if (colours.size() == 4 * m.vert.size())
				for (size_t i = 0; i < m.face.size(); ++i) {
					unsigned int a = vcg::tri::Index(m, m.face[i].V(0)), b = vcg::tri::Index(m, m.face[i].V(1)),
					             c = vcg::tri::Index(m, m.face[i].V(2));
					if (colours[4 * a + 3] && colours[4 * b + 3] && colours[4 * c + 3])
						regionFaces.insert(regionFaces.end(), {a, b, c});
				}
		}
	}

	/* The morph's frames as layers of the document, as the morph filter adds them (named
	 * after the mesh, visible), drawn the way MeshLab draws a layer a filter made: MeshLab's
	 * own slots, reached through Qt's meta-object system (its executable exports nothing). */
	void addLayers(const std::vector<sdbridge::OutLayer>& layers)
	{
		if (doc == nullptr || view == nullptr)
			return;
		QWidget* main = view->window();
		QStringList names;
		for (const sdbridge::OutLayer& l : layers) {
			if (l.V.size() % 3 != 0 || l.F.size() % 3 != 0 || !sdbridge::validIndices(l.F, l.V.size() / 3))
				continue;
			MeshModel* nm = doc->addNewMesh("", QFileInfo(mm->label()).completeBaseName() + "_" + l.name, false);
			sdbridge::fillMesh(nm->cm, l.V, l.F);
			nm->updateBoxAndNormals();
			if (!QMetaObject::invokeMethod(main, "addRenderingDataIfNewlyGeneratedMesh", Qt::DirectConnection,
			                               Q_ARG(int, nm->id())))
				log("sketchdeform: MeshLab did not take the layer %s for drawing", qUtf8Printable(nm->label()));
			names << nm->label();
		}
		QMetaObject::invokeMethod(main, "updateLayerDialog", Qt::DirectConnection);
		if (!names.isEmpty())
			log("sketchdeform: added the layers %s", qUtf8Printable(names.join(", ")));
		view->update();
	}

	void buffersChanged(bool connectivity)
	{
		if (shared == nullptr)
			return;
		MLRenderingData::RendAtts atts;
		atts[MLRenderingData::ATT_NAMES::ATT_VERTPOSITION] = true;
		atts[MLRenderingData::ATT_NAMES::ATT_VERTNORMAL] = true;
		atts[MLRenderingData::ATT_NAMES::ATT_FACENORMAL] = true;
		shared->meshAttributesUpdated(mm->id(), connectivity, connectivity ? MLRenderingData::RendAtts(true) : atts);
		shared->manageBuffers(mm->id());
	}

	/* The normals MeshLab's filters leave (vcg's PerVertexNormalizedPerFaceNormalized: a face's
	 * normal its edges' cross product, a vertex's the normalized sum of its faces'), made again
	 * only around the vertices that moved: the faces on them, and those faces' vertices. */
	void updateNormalsAround(CMeshO& m, const std::vector<int>& moved)
	{
		const size_t nv = m.vert.size(), nf = m.face.size();
		if (vertexFaceStart.size() != nv + 1 || vertexFaces.empty()) {      /* once per topology */
			vertexFaceStart.assign(nv + 1, 0);
			for (size_t i = 0; i < nf; ++i)
				for (int k = 0; k < 3; ++k)
					++vertexFaceStart[vcg::tri::Index(m, m.face[i].V(k)) + 1];
			for (size_t v = 0; v < nv; ++v)
				vertexFaceStart[v + 1] += vertexFaceStart[v];
			vertexFaces.assign(vertexFaceStart[nv], 0);
			std::vector<unsigned int> at(vertexFaceStart.begin(), vertexFaceStart.end() - 1);
			for (size_t i = 0; i < nf; ++i)
				for (int k = 0; k < 3; ++k)
					vertexFaces[at[vcg::tri::Index(m, m.face[i].V(k))]++] = (unsigned int)i;
		}
		std::vector<char> faceMark(nf, 0), vertMark(nv, 0);
		std::vector<unsigned int> faces, verts;
		for (int v : moved)
			for (unsigned int j = vertexFaceStart[v]; j < vertexFaceStart[v + 1]; ++j) {
				const unsigned int f = vertexFaces[j];
				if (faceMark[f])
					continue;
				faceMark[f] = 1;
				faces.push_back(f);
				for (int k = 0; k < 3; ++k) {
					const unsigned int w = vcg::tri::Index(m, m.face[f].V(k));
					if (!vertMark[w]) {
						vertMark[w] = 1;
						verts.push_back(w);
					}
				}
			}
		for (unsigned int w : verts) {
			Point3m n(0, 0, 0);
			for (unsigned int j = vertexFaceStart[w]; j < vertexFaceStart[w + 1]; ++j) {
				CFaceO& f = m.face[vertexFaces[j]];
				n += (f.V(1)->P() - f.V(0)->P()) ^ (f.V(2)->P() - f.V(0)->P());
			}
			m.vert[w].N() = n.Normalize();
		}
		for (unsigned int fi : faces) {
			CFaceO& f = m.face[fi];
			f.N() = ((f.V(1)->P() - f.V(0)->P()) ^ (f.V(2)->P() - f.V(0)->P())).Normalize();
		}
	}

	/* The view as a stroke-session camera (OpenCV: x right, y down, z forwards, pixels from the
	 * top-left corner) from OpenGL's matrices at paint time: the mesh's own matrix, then the
	 * modelview (the camera looks down -z, y up), then the perspective projection. */
	QJsonObject cameraOf(const double* mv, const double* pr, const Matrix44m& tr) const
	{
		double M[4][4], T[4][4], E[4][4];
		for (int i = 0; i < 4; ++i)
			for (int j = 0; j < 4; ++j) {
				M[i][j] = mv[4 * j + i];               /* OpenGL stores columns */
				T[i][j] = (double)tr[i][j];            /* vcg stores rows */
			}
		const double flip[4] = {1, -1, -1, 1};
		for (int i = 0; i < 4; ++i)
			for (int j = 0; j < 4; ++j) {
				double e = 0;
				for (int k = 0; k < 4; ++k)
					e += M[i][k] * T[k][j];
				E[i][j] = flip[i] * e;
			}
		/* MeshLab's modelview scales the scene to a unit box: the same pixels as the rigid
		 * camera with the scale taken out of camera space */
		const double scale = std::cbrt(E[0][0] * (E[1][1] * E[2][2] - E[1][2] * E[2][1]) -
		                               E[0][1] * (E[1][0] * E[2][2] - E[1][2] * E[2][0]) +
		                               E[0][2] * (E[1][0] * E[2][1] - E[1][1] * E[2][0]));
		if (std::isfinite(scale) && scale > 0)
			for (int i = 0; i < 3; ++i)
				for (int j = 0; j < 4; ++j)
					E[i][j] /= scale;
		const double P00 = pr[0], P11 = pr[5], P02 = pr[8], P12 = pr[9];
		QJsonArray ext, K;
		for (int i = 0; i < 4; ++i)
			ext.append(QJsonArray{E[i][0], E[i][1], E[i][2], E[i][3]});
		K.append(QJsonArray{0.5 * width * P00, 0.0, 0.5 * width * (1.0 - P02)});
		K.append(QJsonArray{0.0, 0.5 * height * P11, 0.5 * height * (1.0 + P12)});
		K.append(QJsonArray{0.0, 0.0, 1.0});
		QJsonObject cam;
		cam["width"] = width;
		cam["height"] = height;
		cam["intrinsic"] = K;
		cam["extrinsic"] = ext;
		return cam;
	}

	void drawRegion(MeshModel& m)
	{
		if (regionFaces.empty() || colours.size() != 4 * m.cm.vert.size())
			return;
		std::vector<float> P(3 * m.cm.vert.size());
		for (size_t i = 0; i < m.cm.vert.size(); ++i)
			for (int k = 0; k < 3; ++k)
				P[3 * i + k] = (float)m.cm.vert[i].P()[k];
		double tr[16];
		for (int i = 0; i < 4; ++i)
			for (int j = 0; j < 4; ++j)
				tr[4 * j + i] = (double)m.cm.Tr[i][j];
		glPushAttrib(GL_ALL_ATTRIB_BITS);
		glMatrixMode(GL_MODELVIEW);
		glPushMatrix();
		glMultMatrixd(tr);
		glDisable(GL_LIGHTING);
		glDisable(GL_TEXTURE_2D);
		glEnable(GL_DEPTH_TEST);
		glEnable(GL_POLYGON_OFFSET_FILL);
		glPolygonOffset(-1.0f, -1.0f);
		glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);
		glEnableClientState(GL_VERTEX_ARRAY);
		glEnableClientState(GL_COLOR_ARRAY);
		glVertexPointer(3, GL_FLOAT, 0, P.data());
		glColorPointer(4, GL_UNSIGNED_BYTE, 0, colours.data());
		glDrawElements(GL_TRIANGLES, (GLsizei)regionFaces.size(), GL_UNSIGNED_INT, regionFaces.data());
		glDisableClientState(GL_COLOR_ARRAY);
		glDisableClientState(GL_VERTEX_ARRAY);
		glPopMatrix();
		glPopAttrib();
	}

	void drawStrokes()
	{
		if (strokes.isEmpty() && queue.isEmpty())
			return;
		const QJsonObject rgb = g_link.hello.value("colours").toObject();
		glPushAttrib(GL_ALL_ATTRIB_BITS);
		glMatrixMode(GL_PROJECTION);
		glPushMatrix();
		glLoadIdentity();
		glOrtho(0, width, height, 0, -1, 1);
		glMatrixMode(GL_MODELVIEW);
		glPushMatrix();
		glLoadIdentity();
		glDisable(GL_DEPTH_TEST);
		glDisable(GL_LIGHTING);
		glDisable(GL_TEXTURE_2D);
		glLineWidth(2.0f);
		glPointSize(9.0f);
		auto colour = [&](const QString& kind) {
			QJsonArray c = rgb.value(kind).toArray();
			if (c.size() == 3)
				glColor3ub(c[0].toInt(), c[1].toInt(), c[2].toInt());
			else
				glColor3ub(80, 80, 80);
		};
		auto line = [&](const QJsonArray& pts, GLenum mode) {
			glBegin(mode);
			for (const QJsonValue& p : pts) {
				QJsonArray xy = p.toArray();
				glVertex2d(xy[0].toDouble(), xy[1].toDouble());
			}
			glEnd();
		};
		for (const QJsonValue& s : strokes) {
			QJsonArray ks = s.toArray();
			const QString kind = ks[0].toString();
			colour(kind);
			line(ks[1].toArray(), kind == "handle" ? GL_POINTS : GL_LINE_STRIP);
		}
		/* the points drawn since the last answer, so the stroke follows the pointer at once */
		QJsonArray fresh;
		for (const QJsonValue& ev : queue) {
			QJsonArray e = ev.toArray();
			if (e[0].toString() != "key")
				fresh.append(QJsonArray{e[1], e[2]});
		}
		if (!fresh.isEmpty()) {
			colour("target");
			line(fresh, GL_LINE_STRIP);
		}
		glPopMatrix();
		glMatrixMode(GL_PROJECTION);
		glPopMatrix();
		glMatrixMode(GL_MODELVIEW);
		glPopAttrib();
	}

	/* The options panel: the status line and a button per key (from the worker's key table). */
	void showPanel()
	{
		if (view == nullptr)
			return;
		panel = new QWidget(view->window(), Qt::Tool);
		panel->setWindowTitle("Sketch Deform");
		panel->setObjectName("sketchdeform_panel");
		QVBoxLayout* v = new QVBoxLayout(panel);
		QLabel* title = new QLabel("<b>Sketch Deform</b>: draw on the mesh with the left button; "
		                           "a right drag turns the view (Ctrl: pans, Shift: zooms), the "
		                           "wheel zooms, a right double click centres it; Esc suspends "
		                           "the tool");
		title->setWordWrap(true);
		v->addWidget(title);
		statusLabel = new QLabel(status);
		statusLabel->setWordWrap(true);
		statusLabel->setMinimumWidth(240);
		v->addWidget(statusLabel);
		QWidget* keys = new QWidget();
		keys->setObjectName("keys");
		new QGridLayout(keys);
		v->addWidget(keys);
		buildButtons();
		panel->adjustSize();
		place();
		panel->show();
	}

	/* Beside MeshLab's window where the screen has room (it covers nothing), else over the
	 * view's top right corner. */
	void place()
	{
		QWidget* top = view->window();
		QRect screen = QApplication::desktop() != nullptr ? QApplication::desktop()->availableGeometry(top)
		                                                  : QRect(0, 0, 1 << 16, 1 << 16);
		QPoint at(top->frameGeometry().right() + 4, view->mapToGlobal(QPoint(0, 0)).y());
		if (at.x() + panel->width() > screen.right())
			at = view->mapToGlobal(QPoint(std::max(0, view->width() - panel->width() - 8), 8));
		panel->move(at);
	}

	void buildButtons()
	{
		if (panel == nullptr || !g_link.ready)
			return;
		QWidget* keys = panel->findChild<QWidget*>("keys");
		QGridLayout* grid = keys != nullptr ? qobject_cast<QGridLayout*>(keys->layout()) : nullptr;
		if (grid == nullptr || grid->count() > 0)
			return;
		int i = 0;
		QStringList seen;
		for (const QJsonValue& kv : g_link.hello.value("keys").toArray()) {
			const QJsonArray pair = kv.toArray();
			const QString k = pair[0].toString(), text = pair[1].toString();
			if (seen.contains(text))
				continue;
			seen << text;
			QPushButton* b = new QPushButton(QString("%1  %2").arg(k, text));
			b->setFocusPolicy(Qt::NoFocus);
			b->setStyleSheet("text-align: left; padding: 2px 6px;");
			QObject::connect(b, &QPushButton::clicked, [k] { if (g_tool != nullptr) g_tool->key(k); });
			grid->addWidget(b, i, 0);
			++i;
		}
		panel->adjustSize();
		place();
	}
};

void dispatch(const QByteArray& line)
{
	QJsonObject obj = QJsonDocument::fromJson(line).object();
	if (!g_link.ready) {
		if (obj.value("protocol").toInt(-1) != SKETCHDEFORM_EDIT_PROTOCOL) {
			const QString why = QString("sketchdeform: '%1 meshlab-edit-worker' does not speak this "
			                            "plugin's protocol (it said: %2); install the sketchdeform of "
			                            "this plugin's version").arg(g_link.program, QString::fromUtf8(line.left(200)));
			g_link.proc->kill();
			if (g_tool != nullptr)
				g_tool->onWorkerGone(why);
			return;
		}
		g_link.hello = obj;
		g_link.ready = true;
		if (g_tool != nullptr)
			g_tool->onReady();
		return;
	}
	if (g_link.discard > 0) {
		--g_link.discard;
		return;
	}
	if (g_tool != nullptr)
		g_tool->onAnswer(obj);
}

void startWorker()
{
	const QString exe = sdbridge::executable();
	if (g_link.proc != nullptr && g_link.proc->state() != QProcess::NotRunning && exe == g_link.program)
		return;
	if (g_link.proc != nullptr) {
		g_link.proc->disconnect();
		g_link.proc->kill();
		g_link.proc->waitForFinished(1000);
		g_link.proc->deleteLater();
	}
	g_link = Link();
	g_link.program = exe;
	QProcess* proc = new QProcess();
	g_link.proc = proc;
	proc->setProcessEnvironment(sdbridge::workerEnvironment());
	proc->setProcessChannelMode(QProcess::ForwardedErrorChannel);   // tracebacks: MeshLab's terminal
	QObject::connect(proc, &QProcess::readyReadStandardOutput, [proc] {
		while (proc == g_link.proc && proc->canReadLine())
			dispatch(proc->readLine().trimmed());
	});
	QObject::connect(proc, QOverload<int, QProcess::ExitStatus>::of(&QProcess::finished),
	                 [proc](int code, QProcess::ExitStatus) {
		if (proc != g_link.proc)
			return;
		g_link.ready = false;
		if (g_tool != nullptr)
			g_tool->onWorkerGone(QString("sketchdeform: the worker '%1 meshlab-edit-worker' stopped "
			                             "(exit %2); its messages are in MeshLab's terminal; the mesh "
			                             "stays as shown, and turning the tool on again starts a new one")
			                         .arg(g_link.program).arg(code));
	});
	QObject::connect(proc, &QProcess::errorOccurred, [proc](QProcess::ProcessError e) {
		if (proc != g_link.proc || e != QProcess::FailedToStart)
			return;
		if (g_tool != nullptr)
			g_tool->onWorkerGone(QString("sketchdeform: cannot run '%1' (%2); install sketchdeform "
			                             "(pip install sketchdeform) and put its sketchdeform command "
			                             "on the PATH, or set SKETCHDEFORM_EXE to its path")
			                         .arg(g_link.program, proc->errorString()));
	});
	if (QCoreApplication::instance() != nullptr)
		QObject::connect(QCoreApplication::instance(), &QCoreApplication::aboutToQuit, [proc] {
			if (proc != g_link.proc)
				return;
			proc->closeWriteChannel();
			if (!proc->waitForFinished(3000))
				proc->kill();
		});
	proc->start(exe, {"meshlab-edit-worker"});
}

}  // namespace

/* The tool's button: a reference stroke (blue) bending into a target (red), drawn here (a
 * MeshLab edit tool without an icon gets no toolbar button). */
static QIcon sketchIcon()
{
	QPixmap pm(32, 32);
	pm.fill(Qt::transparent);
	QPainter p(&pm);
	p.setRenderHint(QPainter::Antialiasing);
	QPainterPath ref, tgt;
	ref.moveTo(8, 29);
	ref.cubicTo(8, 20, 8, 12, 8, 3);
	tgt.moveTo(8, 29);
	tgt.cubicTo(9, 17, 17, 9, 29, 7);
	p.setPen(QPen(QColor(30, 60, 230), 3.0, Qt::SolidLine, Qt::RoundCap));
	p.drawPath(ref);
	p.setPen(QPen(QColor(230, 30, 30), 3.0, Qt::SolidLine, Qt::RoundCap));
	p.drawPath(tgt);
	return QIcon(pm);
}

SketchDeformEditFactory::SketchDeformEditFactory()
{
	sketch = new QAction(sketchIcon(), "Sketch Deform", this);
	sketch->setCheckable(true);
	sketch->setShortcut(QKeySequence("Ctrl+Alt+K"));
	sketch->setToolTip("Sketch Deform: bend, twist and scale the mesh by drawing strokes on it (Ctrl+Alt+K)");
	actionList.push_back(sketch);
}

QString SketchDeformEditFactory::pluginName() const { return "EditSketchDeform"; }

EditTool* SketchDeformEditFactory::getEditTool(const QAction* a)
{
	return a == sketch ? new SketchDeformTool() : nullptr;
}

QString SketchDeformEditFactory::getEditToolDescription(const QAction*) { return SketchDeformTool::info(); }

MESHLAB_PLUGIN_NAME_EXPORTER(SketchDeformEditFactory)
