"""The import form: OpenDroneMap, DBAT/PhotoModeler or a GCP CSV → an aerotri project folder.

Runs the core's importer synchronously (it is fast) on the GUI thread, never lets an
exception escape into Qt: a core error goes to QGIS's message bar at Critical level with
the core's own message, and nothing is written; on success :attr:`ImportDialog.imported`
carries the :class:`ImportResult` (the dialog then opens the written project.toml).
"""

from __future__ import annotations

import traceback

from qgis.core import Qgis, QgsCoordinateReferenceSystem, QgsMessageLog
from qgis.gui import QgsFileWidget, QgsMessageBar, QgsProjectionSelectionWidget
from qgis.PyQt.QtCore import QT_TRANSLATE_NOOP, QCoreApplication, Qt, pyqtSignal
from qgis.PyQt.QtWidgets import (
    QAbstractItemView,
    QCheckBox,
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QLineEdit,
    QPushButton,
    QSizePolicy,
    QSpinBox,
    QStackedWidget,
    QTableWidget,
    QVBoxLayout,
    QWidget,
)

from ..core import AerotriError, missing_dependency
from .assemble_widget import crs_text
from .importing import FORMATS, CameraFields, ImportRequest, ImportResult, run_import

TITLE = "aerotri"
CONTEXT = "ImportDialog"
FORMAT_CHOICES = [("odm", QT_TRANSLATE_NOOP(CONTEXT, "OpenDroneMap gcp_list.txt [+ geo.txt]")),
                  ("dbat", QT_TRANSLATE_NOOP(CONTEXT, "DBAT / PhotoModeler tables (control + image points)")),
                  ("gcpcsv", QT_TRANSLATE_NOOP(CONTEXT, "GCP CSV with per-point accuracies (control.csv only)"))]
TEXT_FILTER = QT_TRANSLATE_NOOP(CONTEXT, "Text tables (*.txt *.csv);;All files (*.*)")
PP_CHOICES = [(False, QT_TRANSLATE_NOOP(CONTEXT, "from the image centre, x right, y up (aerotri)")),
              (True, QT_TRANSLATE_NOOP(CONTEXT, "from the top-left sensor corner, y down (PhotoModeler, DBAT)"))]


def tr(text: str) -> str:
    return QCoreApplication.translate(CONTEXT, text)


class FormError(ValueError):
    """A field of the form is empty; the message says which."""


def _spin(low: float, high: float, value: float, decimals: int, suffix: str) -> QDoubleSpinBox:
    box = QDoubleSpinBox()
    box.setRange(low, high)
    box.setDecimals(decimals)
    box.setValue(value)
    box.setSuffix(f" {suffix}")
    return box


def _file(filter_: str = TEXT_FILTER, mode=QgsFileWidget.GetFile) -> QgsFileWidget:
    widget = QgsFileWidget()
    widget.setStorageMode(mode)
    widget.setFilter(tr(filter_))
    return widget


def _crs_widget(not_set: str) -> QgsProjectionSelectionWidget:
    widget = QgsProjectionSelectionWidget()
    widget.setOptionVisible(QgsProjectionSelectionWidget.CrsNotSet, True)
    widget.setNotSetText(not_set)
    widget.setCrs(QgsCoordinateReferenceSystem())
    return widget


class ImagePointFiles(QWidget):
    """DBAT image point files (``id, image, x, y`` in pixels), each with its sigma in pixels."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.table = QTableWidget(0, 2, self)
        self.table.setHorizontalHeaderLabels([tr("Image points file (id, image, x, y; px)"), tr("σ (px)")])
        self.table.horizontalHeader().setSectionResizeMode(0, QHeaderView.Stretch)
        self.table.horizontalHeader().setSectionResizeMode(1, QHeaderView.ResizeToContents)
        self.table.setSelectionBehavior(QAbstractItemView.SelectRows)
        self.table.verticalHeader().setVisible(False)
        self.table.setMinimumHeight(90)
        add, remove = QPushButton(tr("Add file")), QPushButton(tr("Remove file"))
        add.clicked.connect(lambda: self.add_file())
        remove.clicked.connect(self._remove)
        buttons = QVBoxLayout()
        buttons.addWidget(add)
        buttons.addWidget(remove)
        buttons.addStretch(1)
        row = QHBoxLayout(self)
        row.setContentsMargins(0, 0, 0, 0)
        row.addWidget(self.table, 1)
        row.addLayout(buttons)

    def add_file(self, path: str = "", sigma_px: float = 1.0) -> None:
        r = self.table.rowCount()
        self.table.insertRow(r)
        widget = _file()
        widget.setFilePath(path)
        self.table.setCellWidget(r, 0, widget)
        self.table.setCellWidget(r, 1, _spin(0.001, 1000.0, sigma_px, 3, "px"))

    def _remove(self) -> None:
        rows = sorted({i.row() for i in self.table.selectedIndexes()}, reverse=True)
        for r in rows or ([self.table.rowCount() - 1] if self.table.rowCount() else []):
            self.table.removeRow(r)

    def files(self) -> list[tuple[str, float]]:
        return [(self.table.cellWidget(r, 0).filePath().strip(), self.table.cellWidget(r, 1).value())
                for r in range(self.table.rowCount())]


class ImportDialog(QDialog):
    """Format, input files, camera, CRS, output folder; *Import* writes the project."""

    imported = pyqtSignal(object)  # ImportResult

    def __init__(self, iface, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.iface = iface
        self.last_error: str | None = None
        self.setWindowTitle(tr("aerotri: import a project from other formats"))
        self._build()
        self._format_changed()
        self.resize(720, 640)

    # --- layout -----------------------------------------------------------------------
    def _build(self) -> None:
        self.bar = QgsMessageBar(self)
        self.bar.setSizePolicy(QSizePolicy.Minimum, QSizePolicy.Fixed)
        self.format = QComboBox()
        for key, label in FORMAT_CHOICES:
            self.format.addItem(tr(label), key)
        self.format.currentIndexChanged.connect(self._format_changed)

        self.pages = QStackedWidget()
        odm = QWidget()
        odm_form = QFormLayout(odm)
        self.gcp_list = _file()
        self.geo_txt = _file()
        self.geo_txt.lineEdit().setPlaceholderText(tr("optional: camera positions → photos.csv"))
        self.odm_sigma = _spin(0.001, 1000.0, 1.0, 3, "px")
        odm_form.addRow(tr("gcp_list.txt"), self.gcp_list)
        odm_form.addRow(tr("geo.txt"), self.geo_txt)
        odm_form.addRow(tr("Image point σ"), self.odm_sigma)
        dbat = QWidget()
        dbat_form = QFormLayout(dbat)
        self.dbat_control = _file()
        self.image_point_files = ImagePointFiles()
        dbat_form.addRow(tr("Control (id, label, X, Y, Z[, sX, sY, sZ])"), self.dbat_control)
        dbat_form.addRow(self.image_point_files)
        gcp = QWidget()
        gcp_form = QFormLayout(gcp)
        self.gcp_csv = _file()
        self.input_crs = _crs_widget(tr("as given (lon/lat columns: EPSG:4326)"))
        gcp_form.addRow(tr("GCP CSV (header: name, x, y, z, sx, …)"), self.gcp_csv)
        gcp_form.addRow(tr("CRS of the file"), self.input_crs)
        for page in (odm, dbat, gcp):
            self.pages.addWidget(page)

        self.camera = QGroupBox(tr("Camera (the files hold pixels, not the camera)"))
        cam = QFormLayout(self.camera)
        self.focal = _spin(1.0, 2000.0, 152.0, 4, "mm")
        self.pixel_size = _spin(0.0001, 1.0, 0.006, 6, "mm")
        self.width_px, self.height_px = QSpinBox(), QSpinBox()
        for box, value in ((self.width_px, 8858), (self.height_px, 12996)):
            box.setRange(1, 1_000_000)
            box.setValue(value)
            box.setSuffix(" px")
        size = QHBoxLayout()
        size.addWidget(self.width_px)
        size.addWidget(QLabel(tr("×")))
        size.addWidget(self.height_px)
        self.pp_origin = QComboBox()
        for key, label in PP_CHOICES:
            self.pp_origin.addItem(tr(label), key)
        self.ppx, self.ppy = _spin(-1000.0, 1000.0, 0.0, 4, "mm"), _spin(-1000.0, 1000.0, 0.0, 4, "mm")
        pp = QHBoxLayout()
        pp.addWidget(QLabel(tr("x")))
        pp.addWidget(self.ppx)
        pp.addWidget(QLabel(tr("y")))
        pp.addWidget(self.ppy)
        cam.addRow(tr("Focal length"), self.focal)
        cam.addRow(tr("Pixel size"), self.pixel_size)
        cam.addRow(tr("Image size (W × H)"), size)
        cam.addRow(tr("Principal point"), self.pp_origin)
        cam.addRow("", pp)

        common = QFormLayout()
        self.check = QLineEdit()
        self.check.setPlaceholderText(tr("control point ids held out as check points, e.g. 351,410"))
        self.crs = _crs_widget(tr("the format's default (odm: the file's CRS or its UTM zone; dbat: LOCAL)"))
        self.local = QCheckBox(tr("LOCAL: an engineering system (coordinates copied, no CRS)"))
        self.local.toggled.connect(lambda on: self.crs.setEnabled(not on))
        self.out_dir = _file(mode=QgsFileWidget.GetDirectory)
        self.out_dir.setObjectName("importOutDir")
        self.force = QCheckBox(tr("Replace an existing project.toml / control.csv there (--force)"))
        common.addRow(tr("Check points"), self.check)
        common.addRow(tr("Project CRS"), self.crs)
        common.addRow("", self.local)
        common.addRow(tr("Output folder"), self.out_dir)
        common.addRow("", self.force)

        self.status = QLabel("")
        self.status.setWordWrap(True)
        self.status.setTextInteractionFlags(Qt.TextSelectableByMouse)
        self.import_button = QPushButton(tr("Import"))
        self.import_button.setDefault(True)
        self.buttons = QDialogButtonBox(QDialogButtonBox.Close)
        self.buttons.addButton(self.import_button, QDialogButtonBox.ActionRole)
        self.import_button.clicked.connect(self.do_import)
        self.buttons.rejected.connect(self.reject)

        layout = QVBoxLayout(self)
        layout.addWidget(self.bar)
        top = QFormLayout()
        top.addRow(tr("Format"), self.format)
        layout.addLayout(top)
        layout.addWidget(self.pages)
        layout.addWidget(self.camera)
        layout.addLayout(common)
        layout.addWidget(self.status)
        layout.addStretch(1)
        layout.addWidget(self.buttons)

    def _format_changed(self, *_args) -> None:
        self.pages.setCurrentIndex(self.format.currentIndex())
        self.camera.setVisible(self.current_format() != "gcpcsv")

    def current_format(self) -> str:
        return self.format.currentData()

    def set_format(self, key: str) -> None:
        self.format.setCurrentIndex(self.format.findData(key))

    # --- the request ------------------------------------------------------------------
    def _crs(self, widget: QgsProjectionSelectionWidget) -> str | None:
        crs = widget.crs()
        return crs_text(crs) if crs.isValid() else None

    def request(self) -> ImportRequest:
        """The form as an :class:`ImportRequest`.

        :raises FormError: a file or the output folder is not chosen.
        """
        fmt = self.current_format()
        source = {"odm": (self.gcp_list, tr("choose the gcp_list.txt file")),
                  "dbat": (self.dbat_control, tr("choose the control table file")),
                  "gcpcsv": (self.gcp_csv, tr("choose the GCP CSV file"))}[fmt]
        input_path = source[0].filePath().strip()
        if not input_path:
            raise FormError(source[1])
        out_dir = self.out_dir.filePath().strip()
        if not out_dir:
            raise FormError(tr("choose the output folder"))
        request = ImportRequest(fmt, input_path, out_dir, check=self.check.text().strip(), force=self.force.isChecked(),
                                crs="LOCAL" if self.local.isChecked() else self._crs(self.crs))
        if fmt == "gcpcsv":
            request.input_crs = self._crs(self.input_crs)
            return request
        request.camera = CameraFields(self.focal.value(), self.pixel_size.value(),
                                      (self.width_px.value(), self.height_px.value()),
                                      (self.ppx.value(), self.ppy.value()), bool(self.pp_origin.currentData()))
        if fmt == "odm":
            request.geo_path = self.geo_txt.filePath().strip() or None
            request.image_sigma_px = self.odm_sigma.value()
        else:
            request.image_points = self.image_point_files.files()
            if not request.image_points:
                raise FormError(tr("add at least one image points file (Add file)"))
            if any(not path for path, _sigma in request.image_points):
                raise FormError(tr("choose a file in every row of the image points table (or remove the row)"))
        return request

    # --- importing --------------------------------------------------------------------
    def _critical(self, text: str, details: str | None = None) -> None:
        self.last_error = text
        if details:
            QgsMessageLog.logMessage(details, TITLE, Qgis.Critical)
        if self.iface is not None:
            self.iface.messageBar().pushMessage(TITLE, text, Qgis.Critical, 0)
        self.status.setText("<span style='color:#b00020'>{}</span>".format(
            tr("import failed: {error}").format(error=text)))

    def do_import(self) -> ImportResult | None:
        """Import as the form says; the result, or None (the reason in a message bar)."""
        self.last_error = None
        try:
            request = self.request()
        except FormError as exc:
            self.bar.pushMessage(TITLE, str(exc), Qgis.Warning, 8)
            return None
        try:
            result = run_import(request)
        except AerotriError as exc:
            self._critical(str(exc))
            return None
        except ImportError as exc:
            self._critical(missing_dependency(exc))
            return None
        except Exception as exc:  # noqa: BLE001 - never let an exception escape into Qt
            self._critical(tr("unexpected error in aerotri: {error}").format(error=f"{type(exc).__name__}: {exc}"),
                           traceback.format_exc())
            return None
        try:
            self._succeeded(result)
        except Exception:  # noqa: BLE001
            QgsMessageLog.logMessage(traceback.format_exc(), TITLE, Qgis.Critical)
        return result

    def _succeeded(self, result: ImportResult) -> None:
        for note in result.notes:
            QgsMessageLog.logMessage(tr("import {format}: {note}").format(format=result.format, note=note),
                                     TITLE, Qgis.Info)
        names = ", ".join(p.name for p in result.written)
        text = tr("{format} import: wrote {names} to {folder}").format(
            format=FORMATS[result.format], names=names, folder=result.out_dir)
        if result.project_path is not None:
            text += tr("; {name} is the project file, ready to Run").format(name=result.project_path.name)
        if self.iface is not None:
            self.iface.messageBar().pushMessage(TITLE, text, Qgis.Success, 10)
        self.status.setText(text)
        self.imported.emit(result)
        self.accept()
