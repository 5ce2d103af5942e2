"""The comparator dock: a project's scans in 2–4 linked pixel-space views, the magnifier, the
automatic steps (fiducials, tie points) as tasks, and measuring a control point.

Linking: the views share the zoom (screen px per scan px); "go to point" centres every view on
the point's position on its photo (measured, else predicted). Every edit of the session's
measurements goes through the undo stack. Nothing here computes: predictions, templates,
fiducials, ties and the writing of the tables are core calls through ``plugin/core.py``.
"""

from __future__ import annotations

import math
import tempfile

from qgis.core import (
    QgsApplication,
    QgsCoordinateReferenceSystem,
    QgsCoordinateTransform,
    QgsMapLayerProxyModel,
    QgsPointXY,
    QgsProject,
)
from qgis.gui import QgsDockWidget, QgsFieldComboBox, QgsMapLayerComboBox
from qgis.PyQt.QtCore import QCoreApplication, QSize, Qt
from qgis.PyQt.QtGui import QIcon, QKeySequence, QPixmap
from qgis.PyQt.QtWidgets import (
    QAction,
    QComboBox,
    QFileDialog,
    QFormLayout,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QListWidget,
    QListWidgetItem,
    QProgressBar,
    QPushButton,
    QShortcut,
    QSpinBox,
    QSplitter,
    QTableWidget,
    QTableWidgetItem,
    QTabWidget,
    QToolBar,
    QUndoCommand,
    QUndoStack,
    QVBoxLayout,
    QWidget,
)

from ...core import (
    AerotriError,
    image_point_rows,
    load_document,
    measure_api,
    read_scan_project,
    record_point,
    record_request,
    run,
    write_fiducial_table,
    write_outputs,
)
from .magnifier import Magnifier
from .tasks import MeasureTask
from .tiles import TileSource
from .view import Marker, ScanView

CROP_PX = 48  # a gallery crop, scan px
TEMPLATE_PX = 31  # a template from a clicked mark before any detection (else 1.3 × the mark)


def tr(text: str) -> str:
    return QCoreApplication.translate("ComparatorDock", text)


class SetObservation(QUndoCommand):
    """Set (or clear, ``new`` None) the session's position of a point on a photo."""

    def __init__(self, dock, point: str, photo: str, new, text: str):
        super().__init__(text)
        self.dock, self.point, self.photo, self.new = dock, point, photo, new
        self.old = dock.observations.get(point, {}).get(photo)

    def _set(self, value):
        obs = self.dock.observations.setdefault(self.point, {})
        if value is None:
            obs.pop(self.photo, None)
        else:
            obs[self.photo] = value
        self.dock.refresh_markers()

    def redo(self):
        self._set(self.new)

    def undo(self):
        self._set(self.old)


class ComparatorDock(QgsDockWidget):
    def __init__(self, iface=None, parent=None):
        super().__init__(tr("aerotri comparator"), parent)
        self.setObjectName("aerotriComparatorDock")
        self.iface = iface
        self.project_path: str | None = None
        self.scans = None
        self.photos: list[str] = []
        self.sources: dict[str, TileSource] = {}
        self.views: list[ScanView] = []
        self.observations: dict[str, dict[str, tuple[float, float]]] = {}  # point → photo → scan px
        self.predictions: dict[str, dict[str, tuple[float, float]]] = {}
        self.fiducial_result = None
        self.reclick_mark: tuple[str, str] | None = None  # (photo, mark) waiting for a click
        self.task: MeasureTask | None = None
        self.undo_stack = QUndoStack(self)
        self._syncing = False
        self.tie_markers: dict[str, list[Marker]] = {}
        self.residual_markers: dict[str, list[Marker]] = {}
        self.solution = None
        self.solution_dir: tempfile.TemporaryDirectory | None = None  # the solve's files, for predict_point
        self._build()

    # --- layout ------------------------------------------------------------------------
    def _build(self) -> None:
        body = QWidget()
        outer = QVBoxLayout(body)
        bar = QToolBar()
        bar.setIconSize(QSize(16, 16))
        self.open_action = QAction(tr("Open project…"), self)
        self.open_action.triggered.connect(self._choose_project)
        bar.addAction(self.open_action)
        bar.addWidget(QLabel(tr(" views ")))
        self.n_views = QSpinBox()
        self.n_views.setRange(2, 4)
        self.n_views.setValue(2)
        self.n_views.valueChanged.connect(self._make_views)
        bar.addWidget(self.n_views)
        self.fit_action = QAction(tr("Fit"), self)
        self.fit_action.setShortcut(QKeySequence("F"))
        self.fit_action.triggered.connect(self.fit_all)
        self.zoom_in_action = QAction(tr("Zoom in"), self)
        self.zoom_in_action.setShortcut(QKeySequence("+"))
        self.zoom_in_action.triggered.connect(lambda: self.zoom_all(1.25))
        self.zoom_out_action = QAction(tr("Zoom out"), self)
        self.zoom_out_action.setShortcut(QKeySequence("-"))
        self.zoom_out_action.triggered.connect(lambda: self.zoom_all(0.8))
        self.undo_action = self.undo_stack.createUndoAction(self, tr("Undo"))
        self.undo_action.setShortcut(QKeySequence.Undo)
        self.redo_action = self.undo_stack.createRedoAction(self, tr("Redo"))
        self.redo_action.setShortcut(QKeySequence.Redo)
        for a in (self.fit_action, self.zoom_in_action, self.zoom_out_action, self.undo_action, self.redo_action):
            bar.addAction(a)
            a.setShortcutContext(Qt.WidgetWithChildrenShortcut)
            self.addAction(a)
        outer.addWidget(bar)

        split = QSplitter(Qt.Horizontal)
        self.view_area = QWidget()
        self.view_grid = QGridLayout(self.view_area)
        self.view_grid.setContentsMargins(0, 0, 0, 0)
        split.addWidget(self.view_area)
        side = QWidget()
        side_layout = QVBoxLayout(side)
        self.magnifier = Magnifier()
        side_layout.addWidget(self.magnifier)
        self.tabs = QTabWidget()
        self.tabs.addTab(self._fiducials_tab(), tr("Fiducials"))
        self.tabs.addTab(self._ties_tab(), tr("Tie points"))
        self.tabs.addTab(self._control_tab(), tr("Control"))
        self.tabs.addTab(self._solution_tab(), tr("Solution"))
        side_layout.addWidget(self.tabs)
        self.progress = QProgressBar()
        self.progress.setRange(0, 100)
        self.cancel_button = QPushButton(tr("Cancel"))
        self.cancel_button.setEnabled(False)
        self.cancel_button.clicked.connect(self.cancel_task)
        row = QHBoxLayout()
        row.addWidget(self.progress)
        row.addWidget(self.cancel_button)
        side_layout.addLayout(row)
        self.status = QLabel()
        self.status.setWordWrap(True)
        side_layout.addWidget(self.status)
        side.setMaximumWidth(430)
        split.addWidget(side)
        split.setStretchFactor(0, 1)
        split.setStretchFactor(1, 0)
        split.setSizes([1000, 400])
        outer.addWidget(split)
        QShortcut(QKeySequence("G"), body, self.go_to_point, context=Qt.WidgetWithChildrenShortcut)
        self.setWidget(body)
        self._enable(False)

    def _fiducials_tab(self) -> QWidget:
        w = QWidget()
        lay = QVBoxLayout(w)
        form = QFormLayout()
        self.template_combo = QComboBox()
        for style in ("cross", "dot", "cross_in_circle", "notch"):
            self.template_combo.addItem(style, style)
        form.addRow(tr("Template"), self.template_combo)
        self.mark_size = QLineEdit("2.0")
        form.addRow(tr("Mark size (mm)"), self.mark_size)
        lay.addLayout(form)
        self.detect_button = QPushButton(tr("Detect fiducials"))
        self.detect_button.clicked.connect(lambda: self.detect_fiducials())
        lay.addWidget(self.detect_button)
        self.gallery = QListWidget()
        self.gallery.setViewMode(QListWidget.IconMode)
        self.gallery.setIconSize(QSize(56, 56))
        self.gallery.setGridSize(QSize(70, 78))
        self.gallery.setResizeMode(QListWidget.Adjust)
        self.gallery.itemDoubleClicked.connect(self._gallery_go_to)
        lay.addWidget(self.gallery)
        row = QHBoxLayout()
        self.accept_button = QPushButton(tr("Accept and write"))
        self.accept_button.clicked.connect(self.accept_fiducials)
        self.reclick_button = QPushButton(tr("Re-click selected mark"))
        self.reclick_button.clicked.connect(self.start_reclick)
        row.addWidget(self.accept_button)
        row.addWidget(self.reclick_button)
        lay.addLayout(row)
        return w

    def _ties_tab(self) -> QWidget:
        w = QWidget()
        lay = QFormLayout(w)
        self.per_model = QSpinBox()
        self.per_model.setRange(6, 60)
        self.per_model.setValue(6)
        lay.addRow(tr("Points per model"), self.per_model)
        self.match_button = QPushButton(tr("Match tie points"))
        self.match_button.clicked.connect(self.match_ties)
        lay.addRow(self.match_button)
        return w

    def _control_tab(self) -> QWidget:
        w = QWidget()
        lay = QFormLayout(w)
        self.point_edit = QLineEdit()
        lay.addRow(tr("Point"), self.point_edit)
        self.type_combo = QComboBox()
        for t in ("XYZ", "XY", "Z", "CHECK"):
            self.type_combo.addItem(t, t)
        lay.addRow(tr("Type"), self.type_combo)
        self.e_edit, self.n_edit, self.h_edit = QLineEdit(), QLineEdit(), QLineEdit()
        lay.addRow(tr("E (m)"), self.e_edit)
        lay.addRow(tr("N (m)"), self.n_edit)
        lay.addRow(tr("H (m)"), self.h_edit)
        self.layer_combo = QgsMapLayerComboBox()
        self.layer_combo.setFilters(QgsMapLayerProxyModel.PointLayer)
        self.layer_combo.setAllowEmptyLayer(True)
        self.field_combo = QgsFieldComboBox()
        self.layer_combo.layerChanged.connect(self.field_combo.setLayer)
        lay.addRow(tr("Point layer"), self.layer_combo)
        lay.addRow(tr("Id field"), self.field_combo)
        self.from_layer_button = QPushButton(tr("E, N (and H) from the layer's feature"))
        self.from_layer_button.clicked.connect(self.ground_from_layer)
        lay.addRow(self.from_layer_button)
        self.dem_combo = QgsMapLayerComboBox()
        self.dem_combo.setFilters(QgsMapLayerProxyModel.RasterLayer)
        self.dem_combo.setAllowEmptyLayer(True)
        lay.addRow(tr("DEM"), self.dem_combo)
        self.z_button = QPushButton(tr("H from the DEM"))
        self.z_button.clicked.connect(self.height_from_dem)
        lay.addRow(self.z_button)
        self.measure_button = QPushButton(tr("Measure (click on a photo)"))
        self.measure_button.setCheckable(True)
        self.measure_button.setShortcut(QKeySequence("M"))
        lay.addRow(self.measure_button)
        self.save_button = QPushButton(tr("Save point to the project"))
        self.save_button.clicked.connect(self.save_point)
        lay.addRow(self.save_button)
        return w

    def _solution_tab(self) -> QWidget:
        w = QWidget()
        lay = QVBoxLayout(w)
        self.solve_button = QPushButton(tr("Solve the project"))
        self.solve_button.clicked.connect(self.solve_project)
        lay.addWidget(self.solve_button)
        self.points_table = QTableWidget(0, 7)
        self.points_table.setHorizontalHeaderLabels([tr("photo"), tr("point"), tr("vx (px)"), tr("vy (px)"),
                                                     tr("w x"), tr("w y"), tr("flagged")])
        self.points_table.setSortingEnabled(True)
        self.points_table.cellDoubleClicked.connect(
            lambda row, _c: self.go_to_point(self.points_table.item(row, 1).text()))
        lay.addWidget(self.points_table)
        return w

    def _enable(self, on: bool) -> None:
        for b in (self.solve_button, self.detect_button, self.accept_button, self.reclick_button, self.match_button,
                  self.save_button, self.measure_button):
            b.setEnabled(on)
        self.accept_button.setEnabled(on and self.fiducial_result is not None)
        self.reclick_button.setEnabled(on and self.fiducial_result is not None)

    def _say(self, text: str) -> None:
        self.status.setText(text)

    # --- project and views -------------------------------------------------------------
    def _choose_project(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, tr("aerotri project"), "", tr("Project (*.toml)"))
        if path:
            self.open_project(path)

    def open_project(self, path: str) -> bool:
        """Open the project's scans; False (and the core's message) when they cannot be read."""
        try:
            scans = read_scan_project(path)
            sources = {p: TileSource(scans.image_path(p), tr("scan of photo {p}").format(p=p)) for p in scans.photos}
        except AerotriError as exc:
            self._say(str(exc))
            return False
        self.close_sources()
        self._drop_solution_dir()
        self.project_path, self.scans, self.sources, self.photos = str(path), scans, sources, list(scans.photos)
        self.observations.clear()
        self.predictions.clear()
        self.undo_stack.clear()
        self.fiducial_result = None
        self.gallery.clear()
        self._make_views()
        self._enable(True)
        self._say(tr("{n} photos: {photos}").format(n=len(self.photos), photos=", ".join(self.photos)))
        return True

    def _make_views(self) -> None:
        for v in self.views:
            v.setParent(None)
            v.deleteLater()
        self.views = []
        while self.view_grid.count():
            item = self.view_grid.takeAt(0)
            if item.widget():
                item.widget().deleteLater()
        if not self.photos:
            return
        n = min(self.n_views.value(), len(self.photos))
        cols = 2 if n > 1 else 1
        for i in range(n):
            box = QWidget()
            lay = QVBoxLayout(box)
            lay.setContentsMargins(1, 1, 1, 1)
            combo = QComboBox()
            for p in self.photos:
                combo.addItem(p, p)
            combo.setCurrentIndex(i)
            view = ScanView(self.photos[i], self.sources[self.photos[i]])
            combo.currentIndexChanged.connect(lambda _i, c=combo, k=i: self.set_view_photo(k, c.currentData()))
            view.clicked.connect(self._clicked)
            view.hovered.connect(self._hovered)
            view.zoomChanged.connect(self._zoom_linked)
            lay.addWidget(combo)
            lay.addWidget(view)
            self.view_grid.addWidget(box, i // cols, i % cols)
            self.views.append(view)
        self.refresh_markers()
        self.fit_all()

    def set_view_photo(self, index: int, photo: str) -> None:
        old = self.views[index]
        view = ScanView(photo, self.sources[photo])
        view.clicked.connect(self._clicked)
        view.hovered.connect(self._hovered)
        view.zoomChanged.connect(self._zoom_linked)
        old.parentWidget().layout().replaceWidget(old, view)
        old.deleteLater()
        self.views[index] = view
        self.refresh_markers()
        view.set_zoom(self.views[0].zoom() if index else old.zoom(), emit=False)

    def view_of(self, photo: str) -> ScanView | None:
        return next((v for v in self.views if v.photo == photo), None)

    def fit_all(self) -> None:
        self._syncing = True
        for v in self.views:
            v.fitInView(v.sceneRect(), Qt.KeepAspectRatio)
        self._syncing = False

    def zoom_all(self, factor: float) -> None:
        if self.views:
            self.views[0].set_zoom(self.views[0].zoom() * factor)

    def _zoom_linked(self, zoom: float) -> None:
        if self._syncing:
            return
        self._syncing = True
        for v in self.views:
            v.set_zoom(zoom, emit=False)
        self._syncing = False

    def go_to_point(self, point: str | None = None, zoom: float | None = None) -> None:
        """Centre every view on the point (measured, else predicted position)."""
        point = point or self.point_edit.text().strip()
        if zoom is not None:
            self._zoom_linked(zoom)
        for v in self.views:
            xy = self.observations.get(point, {}).get(v.photo) or self.predictions.get(point, {}).get(v.photo)
            if xy is not None:
                v.centre_on(*xy)

    def _hovered(self, photo: str, x: float, y: float) -> None:
        self.magnifier.show_at(photo, self.sources[photo], x, y)

    def refresh_markers(self) -> None:
        for v in self.views:
            marks: list[Marker] = []
            if self.fiducial_result is not None:
                for pf in self.fiducial_result.photos:
                    if pf.photo == v.photo:
                        marks += [Marker(m.x_px, m.y_px, "flagged" if m.flagged else "fiducial", m.mark)
                                  for m in pf.marks]
            for point, pred in self.predictions.items():
                if v.photo in pred:
                    marks.append(Marker(*pred[v.photo], "predicted", point))
            for point, obs in self.observations.items():
                if v.photo in obs:
                    marks.append(Marker(*obs[v.photo], "measured", point))
            marks += self.tie_markers.get(v.photo, []) + self.residual_markers.get(v.photo, [])
            v.markers = marks
            v.viewport().update()

    def _drop_solution_dir(self) -> None:
        if self.solution_dir is not None:
            self.solution_dir.cleanup()
            self.solution_dir = None

    def close_sources(self) -> None:
        for s in self.sources.values():
            s.close()
        self.sources = {}

    # --- clicks ------------------------------------------------------------------------
    def _clicked(self, photo: str, x: float, y: float) -> None:
        if self.reclick_mark is not None:
            self.reclick_at(photo, x, y)
        elif self.measure_button.isChecked():
            self.measure_at(photo, x, y)

    def measure_at(self, photo: str, x: float, y: float) -> None:
        """The person's click on ``photo``: the point's position there; on its first photo the
        others are predicted and refined by correlation (``predict_point``)."""
        point = self.point_edit.text().strip()
        if not point:
            self._say(tr("Type the point's id first."))
            return
        first = not self.observations.get(point)
        self.undo_stack.beginMacro(tr("measure {point} on {photo}").format(point=point, photo=photo))
        self.undo_stack.push(SetObservation(self, point, photo, (x, y), tr("measure")))
        lines = [tr("{point} on {photo}: {x:.2f}, {y:.2f}").format(point=point, photo=photo, x=x, y=y)]
        if first:
            targets = [p for p in self.photos if p != photo]
            try:
                result = measure_api().predict_point(measure_api().PredictRequest(
                    self.project_path, photo, (x, y), targets=targets,
                    solution_dir=self.solution_dir.name if self.solution_dir is not None else None,
                    dem=self._dem_file()))
            except AerotriError as exc:
                result = None
                lines.append(str(exc))
            if result is not None:
                self.predictions[point] = {p.photo: tuple(map(float, p.predicted_px)) for p in result.predictions}
                for p in result.predictions:
                    if p.refined_px is not None:
                        self.undo_stack.push(SetObservation(self, point, p.photo, tuple(map(float, p.refined_px)),
                                                            tr("matched")))
                        lines.append(tr("{photo}: matched {x:.2f}, {y:.2f} (ρ {c:.2f}, {m})").format(
                            photo=p.photo, x=p.refined_px[0], y=p.refined_px[1], c=p.correlation, m=p.method))
                    else:
                        lines.append(tr("{photo}: predicted {x:.1f}, {y:.1f} ({m}); click it").format(
                            photo=p.photo, x=p.predicted_px[0], y=p.predicted_px[1], m=p.method))
        self.undo_stack.endMacro()
        self.refresh_markers()
        self._say("\n".join(lines))

    # --- ground coordinates -------------------------------------------------------------
    def _project_crs(self) -> QgsCoordinateReferenceSystem | None:
        try:
            crs = load_document(self.project_path).get("project", {}).get("crs")
        except AerotriError:
            return None
        return QgsCoordinateReferenceSystem(crs) if crs else None

    def ground_from_layer(self) -> bool:
        layer, field = self.layer_combo.currentLayer(), self.field_combo.currentField()
        point = self.point_edit.text().strip()
        if layer is None or not field or not point:
            self._say(tr("Choose a point layer, its id field and type the point's id."))
            return False
        feature = next((f for f in layer.getFeatures() if str(f[field]) == point), None)
        if feature is None:
            self._say(tr("No feature with {field} = {point} in {layer}.").format(field=field, point=point,
                                                                              layer=layer.name()))
            return False
        geom = feature.geometry()
        crs = self._project_crs()
        if crs is not None and crs.isValid() and crs != layer.crs():
            geom.transform(QgsCoordinateTransform(layer.crs(), crs, QgsProject.instance().transformContext()))
        p = geom.constGet()
        self.e_edit.setText(repr(p.x()))
        self.n_edit.setText(repr(p.y()))
        if geom.constGet().is3D() and not math.isnan(p.z()):
            self.h_edit.setText(repr(p.z()))
        return True

    def _dem_file(self) -> str | None:
        """The DEM layer's file when it is a plain GDAL file (for the orientation's prediction)."""
        layer = self.dem_combo.currentLayer()
        if layer is None or layer.providerType() != "gdal":
            return None
        return layer.source().split("|")[0]

    def height_from_dem(self) -> bool:
        layer = self.dem_combo.currentLayer()
        try:
            e, n = float(self.e_edit.text()), float(self.n_edit.text())
        except ValueError:
            self._say(tr("E and N are needed for the DEM's height."))
            return False
        if layer is None:
            self._say(tr("Choose a DEM layer."))
            return False
        crs = self._project_crs()
        pt = QgsPointXY(e, n)
        if crs is not None and crs.isValid() and crs != layer.crs():
            pt = QgsCoordinateTransform(crs, layer.crs(), QgsProject.instance().transformContext()).transform(pt)
        value, ok = layer.dataProvider().sample(pt, 1)
        if not ok:
            self._say(tr("The DEM has no height at {e}, {n}.").format(e=e, n=n))
            return False
        self.h_edit.setText(repr(float(value)))
        return True

    def save_point(self) -> bool:
        """Write the point's positions (and its ground coordinates, when typed) into the project."""
        point = self.point_edit.text().strip()
        obs = self.observations.get(point, {})
        texts = (self.e_edit.text().strip(), self.n_edit.text().strip(), self.h_edit.text().strip())
        try:
            ground = tuple(float(t) for t in texts) if all(texts) else None
        except ValueError:
            self._say(tr("E, N, H must be numbers (a point as decimal separator)."))
            return False
        try:
            result = record_point(record_request(project=self.project_path, point=point, observations=dict(obs),
                                                 ground_enh=ground, point_type=self.type_combo.currentData()))
        except AerotriError as exc:
            self._say(str(exc))
            return False
        self._say(tr("{point} written: {files}").format(point=point, files=", ".join(p.name for p in result.written)))
        return True

    # --- the automatic steps -------------------------------------------------------------
    def _start(self, task: MeasureTask) -> None:
        self.task = task
        task.progressChanged.connect(lambda v: self.progress.setValue(int(v)))
        task.message.connect(self._say)
        task.done.connect(self._task_done)
        self.progress.setValue(0)
        self.cancel_button.setEnabled(True)
        self._enable(False)
        QgsApplication.taskManager().addTask(task)

    def cancel_task(self) -> None:
        if self.task is not None:
            self.task.cancel()

    def _task_done(self, task: MeasureTask) -> None:
        self.task = None
        self.cancel_button.setEnabled(False)
        if task.cancelled or task.error:  # a bar left at the step where it stopped reads as work still going on
            self.progress.setValue(0)
        if task.cancelled:
            self._say(tr("{what}: cancelled, nothing written.").format(what=task.description()))
        elif task.error:
            self._say(task.error)
        else:
            task.on_result(task.result)
        self._enable(True)

    def detect_fiducials(self, template=None) -> None:
        api = measure_api()
        try:
            size = float(self.mark_size.text())
        except ValueError:
            self._say(tr("The mark size must be a number (mm)."))
            return
        style = template if template is not None else self.template_combo.currentData()
        task = MeasureTask(tr("fiducials"), api.measure_fiducials, lambda progress, cancel: api.FiducialRequest(
            self.project_path, template=style, mark_size_mm=size, write=False, progress=progress, cancel=cancel))
        task.on_result = self._fiducials_found
        self._start(task)

    def _fiducials_found(self, result) -> None:
        self.fiducial_result = result
        self.gallery.clear()
        for pf in result.photos:
            src = self.sources[pf.photo]
            for m in pf.marks:
                img = src.window(int(m.x_px) - CROP_PX // 2, int(m.y_px) - CROP_PX // 2, CROP_PX, CROP_PX)
                item = QListWidgetItem(QIcon(QPixmap.fromImage(img)), f"{pf.photo}/{m.mark}")
                item.setData(Qt.UserRole, (pf.photo, m.mark, m.x_px, m.y_px))
                item.setToolTip(tr("score {s:.2f}, residual {r:.1f} µm").format(
                    s=m.score, r=float((m.residual_um ** 2).sum() ** 0.5)))
                if m.flagged:
                    item.setForeground(Qt.red)
                self.gallery.addItem(item)
        n = sum(len(p.marks) for p in result.photos)
        self._say(tr("{n} marks on {p} photos, {f} flagged; check the crops, then accept.").format(
            n=n, p=len(result.photos), f=len(result.flagged)))
        self.refresh_markers()

    def _gallery_go_to(self, item) -> None:
        photo, _mark, x, y = item.data(Qt.UserRole)
        v = self.view_of(photo)
        if v is not None:
            v.set_zoom(4.0, emit=False)
            v.centre_on(x, y)

    def accept_fiducials(self) -> bool:
        if self.fiducial_result is None or self.scans.fiducials_path is None:
            return False
        try:
            path = write_fiducial_table(self.fiducial_result, self.scans.fiducials_path)
        except AerotriError as exc:
            self._say(str(exc))
            return False
        self._say(tr("Fiducial table written: {path}").format(path=path))
        return True

    def start_reclick(self) -> None:
        item = self.gallery.currentItem()
        if item is None:
            self._say(tr("Select a crop in the gallery first."))
            return
        photo, mark, x, y = item.data(Qt.UserRole)
        self.reclick_mark = (photo, mark)
        self._gallery_go_to(item)
        self._say(tr("Click the centre of mark {mark} on photo {photo}: a template is built from it and the "
                     "marks are detected again.").format(mark=mark, photo=photo))

    def reclick_at(self, photo: str, x: float, y: float) -> None:
        self.reclick_mark = None
        size_px, orientation = TEMPLATE_PX, "0"
        found = next((pf for pf in self.fiducial_result.photos if pf.photo == photo), None) \
            if self.fiducial_result is not None else None
        if found is not None:  # the mark and a little of its uniform ground, in the scan's orientation
            try:
                mark_px = float(self.mark_size.text()) * 1000.0 / found.resolution_um
            except ValueError:
                mark_px = TEMPLATE_PX / 1.3
            size_px, orientation = max(int(math.ceil(1.3 * mark_px)) | 1, 9), found.orientation
        try:
            template = measure_api().template_from_scan(self.sources[photo].reader, x, y, size_px, orientation)
        except AerotriError as exc:
            self._say(str(exc))
            return
        self.detect_fiducials(template)

    def match_ties(self) -> None:
        api = measure_api()
        task = MeasureTask(tr("tie points"), api.match_tie_points, lambda progress, cancel: api.TieRequest(
            self.project_path, per_model=self.per_model.value(), progress=progress, cancel=cancel))
        task.on_result = self._ties_found
        self._start(task)

    def _ties_found(self, result) -> None:
        for tp in result.points:
            self.predictions.pop(tp.point, None)
        self.tie_result = result
        self.tie_markers = {}
        for tp in result.points:
            for ph, xy in tp.xy_px.items():
                self.tie_markers.setdefault(ph, []).append(Marker(float(xy[0]), float(xy[1]), "refined", tp.point))
        self.refresh_markers()
        self._say(tr("{n} tie points written to {table}.").format(n=len(result.points), table=result.table_path))

    # --- after a solve ----------------------------------------------------------------------
    def solve_project(self) -> None:
        """The core's run of the project (as the plugin's dialog runs it); then the residuals."""
        task = MeasureTask(tr("solve"), lambda req: run(**req), lambda progress, cancel: {
            "project_path": self.project_path, "progress": progress, "cancel": cancel})
        task.on_result = self.show_solution
        self._start(task)

    def show_solution(self, solution) -> None:
        """Each view: the measured position, the reprojected one (measured − residual, the
        residual being measured − predicted in scan px) and the residual vector of every
        observation, flagged ones in red; the table: residuals and w-tests."""
        self.solution = solution
        self._drop_solution_dir()
        folder = tempfile.TemporaryDirectory(prefix="aerotri-comparator-")
        try:  # the solved orientation for predict_point (a private folder, removed with the dock)
            write_outputs(solution, folder.name)
            self.solution_dir = folder
        except (AerotriError, OSError, AttributeError):
            folder.cleanup()  # predictions stay from the tie points
        self.tie_markers = {}  # every observation is drawn with its residual now
        measured = {(r["photo"], r["point"]): (float(r["x"]), float(r["y"]))
                    for r in image_point_rows(self.scans.image_points_path).rows}
        rows = solution.image_residuals
        self.residual_markers = {}
        self.points_table.setSortingEnabled(False)
        self.points_table.setRowCount(len(rows))
        biggest = max((math.hypot(float(r["vx_meas"]), float(r["vy_meas"])) for r in rows), default=0.0)
        for i, r in enumerate(rows):
            key = (str(r["photo"]), str(r["point"]))
            vx, vy = float(r["vx_meas"]), float(r["vy_meas"])
            flagged = str(r.get("blunder", "")).lower() in ("true", "1", "yes")
            if key in measured:
                x, y = measured[key]
                kind = "flagged" if flagged else "measured"
                self.residual_markers.setdefault(key[0], []).extend([
                    Marker(x, y, kind, key[1], (-vx, -vy)), Marker(x - vx, y - vy, "reprojected")])
            values = [key[0], key[1], f"{vx:.3f}", f"{vy:.3f}", f"{float(r['w_x']):.2f}", f"{float(r['w_y']):.2f}",
                      tr("yes") if flagged else ""]
            for c, text in enumerate(values):
                item = QTableWidgetItem(text)
                if flagged:
                    item.setForeground(Qt.red)
                self.points_table.setItem(i, c, item)
        self.points_table.setSortingEnabled(True)
        # vectors drawn so that the largest is ~40 screen px at zoom 1
        for v in self.views:
            v.vector_scale = 40.0 / biggest if biggest > 0 else 1.0
        self.refresh_markers()
        n_flagged = sum(1 for r in rows if str(r.get("blunder", "")).lower() in ("true", "1", "yes"))
        self._say(tr("Solved: {n} observations, {f} flagged; residual vectors ×{k:.0f}.").format(
            n=len(rows), f=n_flagged, k=self.views[0].vector_scale if self.views else 1))
        self.tabs.setCurrentIndex(3)

    def closeEvent(self, event):  # noqa: N802 - Qt API name
        self.cancel_task()
        super().closeEvent(event)
