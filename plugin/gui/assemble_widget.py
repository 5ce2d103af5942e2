"""Assembling a project file (docs/format.md §2) from the camera, the tables and a control source.

The project is written by the core's one TOML writer; the tables the form peeks into (the
photo ids of the image points, a film camera's calibrated fiducials) are read by the core's
CSV reader (``aerotri_core.project.table_preview``), so the form accepts what the core does.
"""

from __future__ import annotations

import os
from pathlib import Path

from qgis.core import QgsCoordinateReferenceSystem, QgsMapLayerProxyModel, QgsProject
from qgis.gui import QgsFieldComboBox, QgsFileWidget, QgsMapLayerComboBox, QgsProjectionSelectionWidget
from qgis.PyQt.QtCore import QT_TRANSLATE_NOOP, QCoreApplication
from qgis.PyQt.QtWidgets import (
    QButtonGroup,
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QRadioButton,
    QSpinBox,
    QStackedWidget,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from ..core import (
    AerotriError,
    photos_in_image_points,
    read_fiducials_mm,
    relative_path,
    set_strips,
    write_project_toml,
)
from ..qgis_io.control_layer import ControlFields, ControlLayerError, control_rows, write_control_csv
from .strips_widget import StripsError, StripsWidget

CONTEXT = "AssembleWidget"
CSV_FILTER = QT_TRANSLATE_NOOP(CONTEXT, "CSV files (*.csv *.txt);;All files (*.*)")
#: (``[camera]`` kind, label)
CAMERA_KINDS = [("film", QT_TRANSLATE_NOOP(CONTEXT, "Film: fiducial marks, comparator/scanner coordinates")),
                ("digital", QT_TRANSLATE_NOOP(CONTEXT, "Digital: pixel coordinates")),
                ("mm", QT_TRANSLATE_NOOP(CONTEXT, "Photo coordinates in mm (already refined for film deformation)"))]
METHODS = ["strip", "bundle"]  # values of [project] method
IO_MODELS = ["affine", "similarity", "projective"]  # values of [camera] interior_orientation
FIELD_GUESSES = {
    "point": ("point", "id", "name", "pid", "point_id"),
    "east": ("e", "east", "easting", "x"),
    "north": ("n", "north", "northing", "y"),
    "height": ("h", "height", "z", "elev", "elevation"),
    "type": ("type", "kind", "class"),
}


def tr(text: str) -> str:
    return QCoreApplication.translate(CONTEXT, text)


class AssembleError(ValueError):
    """The form cannot become a project yet; the message says which input is missing or wrong."""


def crs_text(crs: QgsCoordinateReferenceSystem) -> str:
    """A CRS as the project file's ``crs``: its authority code when pyproj knows it, else WKT2."""
    authid = crs.authid()
    if authid.upper().startswith(("EPSG:", "ESRI:", "IGNF:")):
        return authid
    return crs.toWkt(QgsCoordinateReferenceSystem.WKT2_2019)


def spin_box(low: float, high: float, value: float, decimals: int, suffix: str = "") -> QDoubleSpinBox:
    """A number field of that range, decimals and unit."""
    box = QDoubleSpinBox()
    box.setRange(low, high)
    box.setDecimals(decimals)
    box.setValue(value)
    if suffix:
        box.setSuffix(f" {suffix}")
    return box


def _numbers(text: str, what: str, count: int | None = None) -> list[float] | None:
    text = text.strip()
    if not text:
        return None
    try:
        values = [float(t) for t in text.replace(";", ",").split(",") if t.strip()]
    except ValueError:
        raise AssembleError(tr("{what}: expected numbers separated by commas, got {text!r}").format(
            what=what, text=text)) from None
    if count is not None and len(values) != count:
        raise AssembleError(tr("{what}: expected {count} numbers, got {got}").format(
            what=what, count=count, got=len(values)))
    return values


def file_widget(filter_: str | None = None, mode=QgsFileWidget.GetFile, context: str = CONTEXT) -> QgsFileWidget:
    """A file (or folder) field; ``filter_`` marked for translation in ``context`` (the caller's form)."""
    widget = QgsFileWidget()
    widget.setStorageMode(mode)
    if filter_:
        widget.setFilter(QCoreApplication.translate(context, filter_))
    return widget


class AssembleWidget(QTabWidget):
    """The tabs Project, Camera, Measurements, Control, Strips, Weights & corrections."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.addTab(self._project_tab(), tr("Project"))
        self.addTab(self._camera_tab(), tr("Camera"))
        self.addTab(self._measurements_tab(), tr("Measurements"))
        self.addTab(self._control_tab(), tr("Control"))
        self.strips = StripsWidget(self._photos_from_image_points, self)
        self.addTab(self.strips, tr("Strips"))
        self.addTab(self._weights_tab(), tr("Weights && corrections"))

    # --- tabs -------------------------------------------------------------------------
    def _project_tab(self) -> QWidget:
        page = QWidget()
        form = QFormLayout(page)
        self.name = QLineEdit("Strip 1")
        self.crs = QgsProjectionSelectionWidget()
        self.crs.setOptionVisible(QgsProjectionSelectionWidget.CrsNotSet, True)
        self.local = QCheckBox(tr("LOCAL: an engineering system, E N H already Cartesian metres (no CRS)"))
        self.local.toggled.connect(lambda on: self.crs.setEnabled(not on))
        self.method = QComboBox()
        for method in METHODS:
            self.method.addItem(tr(method), method)
        self.save_path = file_widget(QT_TRANSLATE_NOOP(CONTEXT, "aerotri project (*.toml)"), QgsFileWidget.SaveFile)
        self.save_path.setDefaultRoot(str(Path.home()))
        form.addRow(tr("Name"), self.name)
        form.addRow(tr("CRS of control and outputs"), self.crs)
        form.addRow("", self.local)
        form.addRow(tr("Method"), self.method)
        form.addRow(tr("Save project as"), self.save_path)
        form.addRow(QLabel(tr("Table paths are written relative to the project file.")))
        return page

    def _camera_tab(self) -> QWidget:
        page = QWidget()
        form = QFormLayout(page)
        self.focal = spin_box(1.0, 2000.0, 152.0, 4, "mm")
        self.ppx = spin_box(-50.0, 50.0, 0.0, 4, "mm")
        self.ppy = spin_box(-50.0, 50.0, 0.0, 4, "mm")
        pp = QHBoxLayout()
        pp.addWidget(QLabel(tr("x")))
        pp.addWidget(self.ppx)
        pp.addWidget(QLabel(tr("y")))
        pp.addWidget(self.ppy)
        self.kind = QComboBox()
        for key, label in CAMERA_KINDS:
            self.kind.addItem(tr(label), key)
        self.kind_pages = QStackedWidget()
        film = QWidget()
        film_form = QFormLayout(film)
        self.fiducials_mm = file_widget(CSV_FILTER)
        self.interior = QComboBox()
        for model in IO_MODELS:
            self.interior.addItem(tr(model), model)
        film_form.addRow(tr("Calibrated fiducials (mark,x,y in mm)"), self.fiducials_mm)
        film_form.addRow(tr("Interior orientation"), self.interior)
        digital = QWidget()
        digital_form = QFormLayout(digital)
        self.pixel_size = spin_box(0.0001, 1.0, 0.006, 6, "mm")
        self.width_px = QSpinBox()
        self.height_px = QSpinBox()
        for box, value in ((self.width_px, 8858), (self.height_px, 12996)):
            box.setRange(1, 1_000_000)
            box.setValue(value)
            box.setSuffix(" px")
        digital_form.addRow(tr("Pixel size"), self.pixel_size)
        digital_form.addRow(tr("Image width"), self.width_px)
        digital_form.addRow(tr("Image height"), self.height_px)
        self.kind_pages.addWidget(film)
        self.kind_pages.addWidget(digital)
        self.kind_pages.addWidget(QLabel(tr("Measurements are photo coordinates in mm, x right, y up.")))
        self.kind.currentIndexChanged.connect(self._kind_changed)
        self.radial_radius = QLineEdit()
        self.radial_radius.setPlaceholderText(tr("r1, r2, … in mm (calibration table); empty: none"))
        self.radial_dr = QLineEdit()
        self.radial_dr.setPlaceholderText(tr("dr1, dr2, … in µm, positive outward"))
        self.radial_k = QLineEdit()
        self.radial_k.setPlaceholderText(tr("k0, k1, k2, k3 (dr in mm, r in mm); empty: none"))
        self.decentering = QLineEdit()
        self.decentering.setPlaceholderText(tr("p1, p2; empty: none"))
        form.addRow(tr("Focal length"), self.focal)
        form.addRow(tr("Principal point"), pp)
        form.addRow(tr("Measurements"), self.kind)
        form.addRow(self.kind_pages)
        form.addRow(tr("Radial distortion: radii"), self.radial_radius)
        form.addRow(tr("Radial distortion: dr"), self.radial_dr)
        form.addRow(tr("… or coefficients k"), self.radial_k)
        form.addRow(tr("Decentering p"), self.decentering)
        return page

    def _measurements_tab(self) -> QWidget:
        page = QWidget()
        form = QFormLayout(page)
        self.image_points = file_widget(CSV_FILTER)
        self.fiducial_marks = file_widget(CSV_FILTER)
        form.addRow(tr("Image points (photo,point,x,y[,sigma])"), self.image_points)
        form.addRow(tr("Fiducial marks (photo,mark,x,y; film)"), self.fiducial_marks)
        return page

    def _control_tab(self) -> QWidget:
        page = QWidget()
        box = QVBoxLayout(page)
        self.control_from_file = QRadioButton(tr("From a CSV file (point,E,N,H,type[,sigma_E,sigma_N,sigma_H])"))
        self.control_from_layer = QRadioButton(
            tr("From a point layer of this QGIS project (written as control.csv beside the project file)"))
        group = QButtonGroup(page)
        group.addButton(self.control_from_file)
        group.addButton(self.control_from_layer)
        self.control_from_file.setChecked(True)
        self.control_file = file_widget(CSV_FILTER)
        self.control_layer = QgsMapLayerComboBox()
        self.control_layer.setFilters(QgsMapLayerProxyModel.PointLayer)
        self.control_layer.setAllowEmptyLayer(True)
        self.control_layer.setLayer(None)
        self.field_combos: dict[str, QgsFieldComboBox] = {}
        form = QFormLayout()
        labels = {"point": tr("Point id"), "east": tr("E (empty: geometry X)"), "north": tr("N (empty: geometry Y)"),
                  "height": tr("H (empty: geometry Z)"), "type": tr("Type (empty: all XYZ)")}
        for key, label in labels.items():
            combo = QgsFieldComboBox()
            combo.setAllowEmptyFieldName(key != "point")
            self.field_combos[key] = combo
            form.addRow(label, combo)
        self.control_layer.layerChanged.connect(self._layer_changed)
        box.addWidget(self.control_from_file)
        box.addWidget(self.control_file)
        box.addWidget(self.control_from_layer)
        box.addWidget(self.control_layer)
        box.addLayout(form)
        box.addStretch(1)
        return page

    def _weights_tab(self) -> QWidget:
        page = QWidget()
        form = QFormLayout(page)
        self.sigma_image = spin_box(0.01, 1000.0, 5.0, 3, "µm")
        self.sigma_xy = spin_box(0.0001, 100.0, 0.02, 4, "m")
        self.sigma_h = spin_box(0.0001, 100.0, 0.04, 4, "m")
        self.refraction = QCheckBox(tr("Atmospheric refraction"))
        self.refraction.setChecked(True)
        self.curvature = QCheckBox(tr("Earth curvature (LOCAL projects)"))
        self.curvature.setChecked(True)
        form.addRow(tr("Image measurements σ"), self.sigma_image)
        form.addRow(tr("Control E, N σ"), self.sigma_xy)
        form.addRow(tr("Control H σ"), self.sigma_h)
        form.addRow(tr("Corrections"), self.refraction)
        form.addRow("", self.curvature)
        return page

    # --- reactions --------------------------------------------------------------------
    def _kind_changed(self, index: int) -> None:
        self.kind_pages.setCurrentIndex(index)
        self.fiducial_marks.setEnabled(self.kind.currentData() == "film")

    def _layer_changed(self, layer) -> None:
        names = [f.name() for f in layer.fields()] if layer is not None else []
        for key, combo in self.field_combos.items():
            combo.setLayer(layer)
            guess = next((n for n in names if n.lower() in FIELD_GUESSES[key]), "")
            combo.setField(guess)
        if layer is not None and self.control_from_layer.isChecked() and not self.crs.crs().isValid():
            self.crs.setCrs(layer.crs())

    def _photos_from_image_points(self) -> list[str]:
        path = self.image_points.filePath().strip()
        if not path:
            return []
        try:
            return photos_in_image_points(path)
        except AerotriError:
            return []

    # --- the project ------------------------------------------------------------------
    def _crs_value(self) -> str:
        if self.local.isChecked():
            return "LOCAL"
        crs = self.crs.crs()
        if not crs.isValid():
            raise AssembleError(tr("choose the CRS of the control points (Project tab), or tick LOCAL"))
        return crs_text(crs)

    def _camera(self) -> dict:
        kind = self.kind.currentData()
        camera: dict = {
            "focal_length_mm": self.focal.value(),
            "principal_point_mm": [self.ppx.value(), self.ppy.value()],
        }
        if kind == "film":
            camera["interior_orientation"] = self.interior.currentData()
        elif kind == "digital":
            camera["pixel_size_mm"] = self.pixel_size.value()
            camera["image_size_px"] = [self.width_px.value(), self.height_px.value()]
        radii = _numbers(self.radial_radius.text(), tr("radial distortion radii"))
        dr = _numbers(self.radial_dr.text(), tr("radial distortion dr"), len(radii) if radii else None)
        if (radii is None) != (dr is None):
            raise AssembleError(tr("radial distortion table: give both the radii and the dr values (Camera tab)"))
        if radii is not None:
            camera["radial_distortion_radius_mm"] = radii
            camera["radial_distortion_um"] = dr
        k = _numbers(self.radial_k.text(), tr("radial distortion k"))
        if k is not None:
            camera["radial_distortion_k"] = k
        p = _numbers(self.decentering.text(), tr("decentering p"), 2)
        if p is not None:
            camera["decentering_p"] = p
        if kind == "film":
            path = self.fiducials_mm.filePath().strip()
            if not path:
                raise AssembleError(tr("a film camera needs its calibrated fiducial coordinates (Camera tab)"))
            try:
                camera["fiducials_mm"] = read_fiducials_mm(path)
            except AerotriError as exc:
                raise AssembleError(str(exc)) from exc
        return camera

    def _control_file(self, base: Path, crs_value: str) -> str:
        if not self.control_from_layer.isChecked():
            path = self.control_file.filePath().strip()
            if not path:
                raise AssembleError(tr("choose the control points file (Control tab)"))
            return relative_path(path, base)
        layer = self.control_layer.currentLayer()
        if layer is None:
            raise AssembleError(tr("choose the point layer with the control points (Control tab)"))
        chosen = {key: combo.currentField() for key, combo in self.field_combos.items()}
        fields = ControlFields(point=chosen["point"], east=chosen["east"], north=chosen["north"],
                               height=chosen["height"], type=chosen["type"])
        if not fields.point:
            raise AssembleError(tr("choose the field with the point ids (Control tab)"))
        target = None if crs_value == "LOCAL" else self.crs.crs()
        try:
            rows = control_rows(layer.getFeatures(), fields, layer.crs(), target,
                                QgsProject.instance().transformContext(), layer_name=layer.name())
        except ControlLayerError as exc:
            raise AssembleError(str(exc)) from exc
        write_control_csv(rows, base / "control.csv")
        return "control.csv"

    def project_path(self) -> str:
        path = self.save_path.filePath().strip()
        if not path:
            raise AssembleError(tr("choose where to save the project file (Project tab, Save project as)"))
        return path if path.lower().endswith(".toml") else path + ".toml"

    def project_data(self, project_path: str) -> dict:
        """The project as a document for the core's TOML writer; writes control.csv when the
        control comes from a layer.

        :raises AssembleError: an input is missing or wrong; the message says which.
        """
        base = Path(os.path.abspath(project_path)).parent
        crs_value = self._crs_value()
        image_points = self.image_points.filePath().strip()
        if not image_points:
            raise AssembleError(tr("choose the image points file (Measurements tab)"))
        measurements = {"image_points": relative_path(image_points, base)}
        camera = self._camera()
        if self.kind.currentData() == "film":
            marks = self.fiducial_marks.filePath().strip()
            if not marks:
                raise AssembleError(tr("a film camera needs the measured fiducial marks (Measurements tab)"))
            measurements["fiducial_marks"] = relative_path(marks, base)
        try:
            strips = self.strips.strips()
        except StripsError as exc:
            raise AssembleError(str(exc)) from exc
        base.mkdir(parents=True, exist_ok=True)
        data: dict = {
            "project": {"name": self.name.text().strip() or base.name, "crs": crs_value,
                        "method": self.method.currentData()},
            "camera": camera,
            "measurements": measurements,
            "control": {"file": self._control_file(base, crs_value)},
        }
        set_strips(data, strips)
        data["corrections"] = {"refraction": self.refraction.isChecked(),
                               "earth_curvature": self.curvature.isChecked()}
        data["weights"] = {"image_um": self.sigma_image.value(), "control_xy_m": self.sigma_xy.value(),
                           "control_h_m": self.sigma_h.value()}
        return data

    def save(self) -> str:
        """Write the project file (and control.csv from a layer); return its path.

        :raises AssembleError: an input is missing or wrong, or the file cannot be written.
        """
        path = self.project_path()
        data = self.project_data(path)
        try:
            write_project_toml(data, path)
        except AerotriError as exc:
            raise AssembleError(tr("{path}: cannot write the project file: {error}").format(path=path, error=exc)) \
                from exc
        return path
