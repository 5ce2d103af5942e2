"""Control: a point's id, type and ground coordinates (typed, from a point layer's feature, H from a
DEM layer), one click on a photo — predicted and matched on the others by the core (a task) —
and *Save point to the project* (the tables written, each kept as a backup).

*Measure* places one point: the mode ends with the click (a later click on another view only
gives that view the focus), unless *Lock* keeps it on for a run of points. Every control point of
the project's control table is drawn on every view where the table measures it.
"""

from __future__ import annotations

import math

from qgis.core import (
    QgsCoordinateReferenceSystem,
    QgsCoordinateTransform,
    QgsMapLayerProxyModel,
    QgsPointXY,
    QgsProject,
)
from qgis.gui import QgsFieldComboBox, QgsMapLayerComboBox
from qgis.PyQt.QtCore import QCoreApplication
from qgis.PyQt.QtGui import QKeySequence
from qgis.PyQt.QtWidgets import (
    QCheckBox,
    QComboBox,
    QFormLayout,
    QHBoxLayout,
    QLineEdit,
    QPushButton,
    QVBoxLayout,
)

from ....core import AerotriError, load_document
from ..commands import MeasureCommand, new_token
from ..view import Marker
from . import ComparatorPanel


def tr(text: str) -> str:
    return QCoreApplication.translate("ControlPanel", text)


KINDS = {"CHECK": "check", "UNUSED": "unused"}  # control table type → marker kind (else "control")
ID_FIELDS = ("point", "id", "name", "pid", "point_id")  # a point layer's id field, guessed
HEIGHT_FIELDS = ("h", "height", "z", "elev", "elevation")  # its height field, for a layer without Z


class ControlPanel(ComparatorPanel):
    KEY = "control"

    def title(self) -> str:
        return tr("3 · Control points")

    def __init__(self, dock) -> None:
        super().__init__(dock)
        lay = QVBoxLayout(self)
        lay.setSpacing(4)
        # the two actions first: they must be on screen in a dock 400 px wide beside the map
        row = QHBoxLayout()
        self.measure_button = QPushButton(tr("Measure (click on a photo)"))
        self.measure_button.setObjectName("comparatorMeasure")
        self.measure_button.setCheckable(True)
        self.measure_button.setShortcut(QKeySequence("M"))
        self.measure_button.setToolTip(tr("one click places the point; the others are predicted and matched"))
        self.lock = QCheckBox(tr("Lock"))
        self.lock.setToolTip(tr("keep measuring after a click (one point after another)"))
        row.addWidget(self.measure_button, 1)
        row.addWidget(self.lock)
        lay.addLayout(row)
        self.save_button = QPushButton(tr("Save point to the project"))
        self.save_button.clicked.connect(self.save_point)
        lay.addWidget(self.save_button)
        form = QFormLayout()
        form.setFieldGrowthPolicy(QFormLayout.AllNonFixedFieldsGrow)
        form.setVerticalSpacing(3)
        self.known = QComboBox()
        self.known.setToolTip(tr("the points of the project's control table and of the point layer below; choose "
                                 "one to measure or edit it"))
        self.known.activated.connect(self._known_chosen)
        form.addRow(tr("Point"), self.known)
        ids = QHBoxLayout()
        self.point_edit = QLineEdit()
        self.point_edit.setPlaceholderText(tr("id"))
        self.type_combo = QComboBox()
        for t in self.session.choices["point_types"]:
            self.type_combo.addItem(t, t)
        ids.addWidget(self.point_edit, 1)
        ids.addWidget(self.type_combo)
        form.addRow(tr("Id, type"), ids)
        enh = QHBoxLayout()
        self.e_edit, self.n_edit, self.h_edit = QLineEdit(), QLineEdit(), QLineEdit()
        for edit, axis in ((self.e_edit, "E"), (self.n_edit, "N"), (self.h_edit, "H")):
            edit.setPlaceholderText(tr("{axis} (m)").format(axis=axis))
            edit.setToolTip(tr("{axis} in the project CRS, m, at full precision").format(axis=axis))
            edit.setMinimumWidth(60)
            enh.addWidget(edit)
        form.addRow(tr("E, N, H"), enh)
        source = QHBoxLayout()
        self.layer_combo = QgsMapLayerComboBox()
        self.layer_combo.setFilters(QgsMapLayerProxyModel.PointLayer)
        self.layer_combo.setAllowEmptyLayer(True)
        self.layer_combo.setLayer(None)
        self.field_combo = QgsFieldComboBox()
        self.layer_combo.layerChanged.connect(self._layer_changed)
        self.field_combo.fieldChanged.connect(lambda _f: self.fill_known())
        source.addWidget(self.layer_combo, 2)
        source.addWidget(self.field_combo, 1)
        form.addRow(tr("Point layer"), source)
        self.from_layer_button = QPushButton(tr("E, N (H) from the layer's feature"))
        self.from_layer_button.clicked.connect(self.ground_from_layer)
        form.addRow(self.from_layer_button)
        dem = QHBoxLayout()
        self.dem_combo = QgsMapLayerComboBox()
        self.dem_combo.setFilters(QgsMapLayerProxyModel.RasterLayer)
        self.dem_combo.setAllowEmptyLayer(True)
        self.dem_combo.setLayer(None)
        self.z_button = QPushButton(tr("H from it"))
        self.z_button.clicked.connect(self.height_from_dem)
        dem.addWidget(self.dem_combo, 1)
        dem.addWidget(self.z_button)
        form.addRow(tr("DEM"), dem)
        lay.addLayout(form)
        lay.addStretch(1)
        self.set_idle(False)

    # --- state ------------------------------------------------------------------------
    def summary(self) -> str:
        control = self.session.control
        if not control:
            return tr("no control table yet")
        measured = sum(1 for p in control if len(self.session.control_on_photos(p)) >= 2)
        return tr("{n} points in the control table, {m} measured on two photos or more").format(
            n=len(control), m=measured)

    def set_idle(self, idle: bool) -> None:
        opened = self.session.project_path is not None
        for w in (self.measure_button, self.save_button):
            w.setEnabled(idle and opened)

    def project_opened(self) -> None:
        self.measure_button.setChecked(False)
        self.fill_known()

    def _layer_changed(self, layer) -> None:
        self.field_combo.setLayer(layer)
        names = [f.name() for f in layer.fields()] if layer is not None else []
        guess = next((n for n in names if n.lower() in ID_FIELDS), "")
        if guess:
            self.field_combo.setField(guess)
        self.fill_known()

    def _layer_points(self) -> dict[str, object]:
        """id → feature of the chosen point layer (a survey of ground control, a GCP layer)."""
        layer, field = self.layer_combo.currentLayer(), self.field_combo.currentField()
        if layer is None or not field:
            return {}
        return {str(f[field]): f for f in layer.getFeatures() if f[field] is not None}

    def fill_known(self) -> None:
        """The project's control points, then the chosen layer's points not in the project yet."""
        self.known.clear()
        self.known.addItem(tr("(a new point)"), None)
        for point, row in sorted(self.session.control.items(), key=lambda kv: self.dock.natural(kv[0])):
            photos = self.session.control_on_photos(point)
            self.known.addItem(tr("{point} ({type}; on {n} photos)").format(
                point=point, type=row.get("type", ""), n=len(photos)), ("project", point))
        layer = self.layer_combo.currentLayer()
        for point in sorted(set(self._layer_points()) - set(self.session.control), key=self.dock.natural):
            self.known.addItem(tr("{point} (from {layer})").format(point=point, layer=layer.name()), ("layer", point))

    def _known_chosen(self, index: int) -> None:
        data = self.known.itemData(index)
        if not data:
            return
        where, point = data
        if where == "layer":
            self.point_edit.setText(point)
            self.h_edit.clear()
            self.ground_from_layer()
            feature = self._layer_points().get(point)
            kind = str(feature["type"]).upper() if feature is not None and "type" in feature.fields().names() \
                else ""
            at = self.type_combo.findData(kind)
            if at >= 0:
                self.type_combo.setCurrentIndex(at)
            self.dock.say(tr("{point} from {layer}: E, N{h} filled; press Measure and click it on a photo.").format(
                point=point, layer=self.layer_combo.currentLayer().name(), h=tr(", H") if self.h_edit.text() else ""))
            return
        row = self.session.control[point]
        self.point_edit.setText(point)
        at = self.type_combo.findData(row.get("type", ""))
        if at >= 0:
            self.type_combo.setCurrentIndex(at)
        self.e_edit.setText(row.get("E", ""))
        self.n_edit.setText(row.get("N", ""))
        self.h_edit.setText(row.get("H", ""))
        self.dock.go_to_point(point)

    def markers(self, photo: str) -> list:
        out = [Marker(*xy, KINDS.get(kind, "control"), point)
               for point, kind, xy in self.session.measured_control(photo)]
        for point, pred in self.session.predictions.items():
            if photo in pred:
                out.append(Marker(*pred[photo], "predicted", point))
        for point, obs in self.session.observations.items():
            if photo in obs:
                out.append(Marker(*obs[photo], "measured", point))
        return out

    # --- measuring ----------------------------------------------------------------------
    def clicked(self, photo: str, x: float, y: float) -> bool:
        if not self.measure_button.isChecked():
            return False
        self.measure_at(photo, x, y)
        return True

    def measure_at(self, photo: str, x: float, y: float) -> None:
        """The person's click on ``photo``: the point's position there (one undo step with the
        matches); on its first photo the others are predicted and matched by the core (a task)."""
        point = self.point_edit.text().strip()
        if not point:
            self.dock.say(tr("Type the point's id first (or choose one of the project's points)."))
            return
        if self.session.busy:
            self.dock.say(tr("Wait until {task} has finished (or cancel it).").format(task=self.session.ticket.kind))
            return
        if not self.lock.isChecked():
            self.measure_button.setChecked(False)  # one click, one point (issue 27, defect 3)
        first = self.session.is_first(point)
        token = new_token()
        text = tr("measure {point} on {photo}").format(point=point, photo=photo)
        self.dock.undo_stack.push(MeasureCommand(self.dock, point, {photo: (x, y)}, text, token))
        said = tr("{point} on {photo}: {x:.2f}, {y:.2f}").format(point=point, photo=photo, x=x, y=y)
        self.dock.say(said)
        if first and len(self.session.photos) > 1:
            self.dock.start_task(
                "predict", tr("prediction of {point}").format(point=point), self.dock.core_measure().predict_point,
                lambda _p, _c: self.session.predict_request(point, photo, (x, y), self._dem_file()),
                lambda result: self._predicted(point, token, text, said, result))

    def _predicted(self, point: str, token: int, text: str, said: str, result) -> None:
        matched = self.session.predicted(point, result)
        lines = [said]
        if matched:
            self.dock.undo_stack.push(MeasureCommand(
                self.dock, point, {p.photo: (float(p.refined_px[0]), float(p.refined_px[1])) for p in matched},
                text, token))
        for p in result.predictions:
            if p.refined_px is not None:
                lines.append(tr("{photo}: matched {x:.2f}, {y:.2f} (ρ {c:.2f}, {m})").format(
                    photo=p.photo, x=p.refined_px[0], y=p.refined_px[1], c=p.correlation, m=p.method))
            else:
                lines.append(tr("{photo}: predicted {x:.1f}, {y:.1f} ({m}); click it").format(
                    photo=p.photo, x=p.predicted_px[0], y=p.predicted_px[1], m=p.method))
        for view in self.dock.views:  # the other views centred on where the point was found
            xy = self.session.observations.get(point, {}).get(view.photo) or \
                self.session.predictions.get(point, {}).get(view.photo)
            if xy is not None and view.photo != result.photo:
                view.centre_on(*xy)
        self.dock.refresh_markers()
        self.dock.say("\n".join(lines))

    # --- ground coordinates -------------------------------------------------------------
    def _project_crs(self) -> QgsCoordinateReferenceSystem | None:
        try:
            crs = load_document(self.session.project_path).get("project", {}).get("crs")
        except AerotriError:
            return None
        return QgsCoordinateReferenceSystem(crs) if crs and str(crs).upper() != "LOCAL" else None

    def ground_from_layer(self) -> bool:
        layer, field = self.layer_combo.currentLayer(), self.field_combo.currentField()
        point = self.point_edit.text().strip()
        if layer is None or not field or not point:
            self.dock.say(tr("Choose a point layer, its id field and type the point's id."))
            return False
        feature = next((f for f in layer.getFeatures() if str(f[field]) == point), None)
        if feature is None:
            self.dock.say(tr("No feature with {field} = {point} in {layer}.").format(field=field, point=point,
                                                                                    layer=layer.name()))
            return False
        geom = feature.geometry()
        crs = self._project_crs()
        if crs is not None and crs.isValid() and layer.crs().isValid() and crs != layer.crs():
            geom.transform(QgsCoordinateTransform(layer.crs(), crs, QgsProject.instance().transformContext()))
        p = geom.constGet()
        self.e_edit.setText(repr(p.x()))
        self.n_edit.setText(repr(p.y()))
        if p.is3D() and not math.isnan(p.z()):
            self.h_edit.setText(repr(p.z()))
        else:  # a 2D layer with its heights in a field (a survey's table)
            names = {n.lower(): n for n in feature.fields().names()}
            height = next((names[k] for k in HEIGHT_FIELDS if k in names), None)
            value = feature[height] if height else None
            try:
                self.h_edit.setText(repr(float(value)))
            except (TypeError, ValueError):
                pass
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
            self.dock.say(tr("E and N are needed for the DEM's height."))
            return False
        if layer is None:
            self.dock.say(tr("Choose a DEM layer."))
            return False
        crs = self._project_crs()
        pt = QgsPointXY(e, n)
        if crs is not None and crs.isValid() and crs != layer.crs():
            pt = QgsCoordinateTransform(crs, layer.crs(), QgsProject.instance().transformContext()).transform(pt)
        value, ok = layer.dataProvider().sample(pt, 1)
        if not ok:
            self.dock.say(tr("The DEM has no height at {e}, {n}.").format(e=e, n=n))
            return False
        self.h_edit.setText(repr(float(value)))
        return True

    def save_point(self) -> bool:
        """Write the point's positions (and its ground coordinates, when typed) into the project."""
        point = self.point_edit.text().strip()
        texts = (self.e_edit.text().strip(), self.n_edit.text().strip(), self.h_edit.text().strip())
        try:
            ground = tuple(float(t) for t in texts) if all(texts) else None
        except ValueError:
            self.dock.say(tr("E, N, H must be numbers (a point as decimal separator)."))
            return False
        try:
            written = self.session.save_point(point, ground, self.type_combo.currentData())
        except AerotriError as exc:
            self.dock.say(str(exc))
            return False
        self.dock.say(self.dock.written_text(tr("{point} written").format(point=point), written))
        self.fill_known()
        self.dock.refresh_markers()
        self.dock.refresh_menu()
        return True
