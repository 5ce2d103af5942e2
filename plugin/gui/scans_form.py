"""*Assemble a new project from a folder of scans*: the scans, the camera's certificate, the flight
index → the core's ``project.new.new_project`` (what ``aerotri new`` does), so the project file is
the command line's. No table is needed yet: the comparator measures the fiducials, the tie points
and the control next.
"""

from __future__ import annotations

import os
from pathlib import Path

from qgis.gui import QgsFileWidget, QgsProjectionSelectionWidget
from qgis.PyQt.QtCore import QT_TRANSLATE_NOOP, QCoreApplication
from qgis.PyQt.QtWidgets import (
    QCheckBox,
    QComboBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QVBoxLayout,
    QWidget,
)

from ..core import (
    AerotriError,
    certificate,
    new_project,
    new_project_request,
    read_distortion_table,
    read_fiducials_mm,
    scan_files,
)
from .assemble_widget import IO_MODELS, METHODS, AssembleError, crs_text, file_widget, spin_box

CONTEXT = "ScansForm"
CSV_FILTER = QT_TRANSLATE_NOOP(CONTEXT, "CSV files (*.csv *.txt);;All files (*.*)")


def tr(text: str) -> str:
    return QCoreApplication.translate(CONTEXT, text)


class ScansForm(QWidget):
    """The fields of a project made from scans; :meth:`save` writes it and returns its path."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)

        scans = QGroupBox(tr("Scans"))
        form = QFormLayout(scans)
        self.folder = file_widget(context=CONTEXT, mode=QgsFileWidget.GetDirectory)
        self.folder.setObjectName("scansFolder")
        self.pattern = QLineEdit("*.tif")
        self.pattern.setToolTip(tr("which files of the folder are the scans; the photo id is the file name "
                                   "without its extension"))
        self.found = QLabel()
        self.found.setWordWrap(True)
        self.folder.fileChanged.connect(self._preview)
        self.pattern.textChanged.connect(self._preview)
        form.addRow(tr("Folder"), self.folder)
        form.addRow(tr("Files"), self.pattern)
        form.addRow("", self.found)

        camera = QGroupBox(tr("Camera (the calibration certificate)"))
        cform = QFormLayout(camera)
        self.focal = spin_box(1.0, 2000.0, 152.0, 3, "mm")
        self.ppx = spin_box(-50.0, 50.0, 0.0, 3, "mm")
        self.ppy = spin_box(-50.0, 50.0, 0.0, 3, "mm")
        pp = QHBoxLayout()
        pp.addWidget(QLabel(tr("x")))
        pp.addWidget(self.ppx)
        pp.addWidget(QLabel(tr("y")))
        pp.addWidget(self.ppy)
        self.fiducials = file_widget(CSV_FILTER, context=CONTEXT)
        self.fiducials.setObjectName("certificateFiducials")
        self.distortion = file_widget(CSV_FILTER, context=CONTEXT)
        self.distortion.setObjectName("certificateDistortion")
        self.interior = QComboBox()
        for model in IO_MODELS:
            self.interior.addItem(tr(model), model)
        cform.addRow(tr("Focal length"), self.focal)
        cform.addRow(tr("Principal point"), pp)
        cform.addRow(tr("Fiducials (mark,x,y in mm)"), self.fiducials)
        cform.addRow(tr("Radial distortion (radius_mm,distortion_um)"), self.distortion)
        cform.addRow(tr("Interior orientation"), self.interior)

        flight = QGroupBox(tr("Flight"))
        fform = QFormLayout(flight)
        self.index = file_widget(CSV_FILTER, context=CONTEXT)
        self.index.setObjectName("flightIndex")
        self.index.setToolTip(tr("approximate photo centres photo,E,N[,H][,strip] in flight order, in the CRS "
                                 "below: the strips, and the photos file with their σ"))
        self.sigma_xy = spin_box(0.01, 10000.0, 50.0, 2, "m")
        self.sigma_h = spin_box(0.01, 10000.0, 30.0, 2, "m")
        self.flying = spin_box(0.0, 100000.0, 0.0, 1, "m")
        self.flying.setSpecialValueText(tr("the mean H of the flight index"))
        self.ground = spin_box(-12000.0, 100000.0, 0.0, 1, "m")
        fform.addRow(tr("Flight index (optional)"), self.index)
        fform.addRow(tr("Index σ E, N"), self.sigma_xy)
        fform.addRow(tr("Index σ H"), self.sigma_h)
        fform.addRow(tr("Flying height"), self.flying)
        fform.addRow(tr("Ground height"), self.ground)

        project = QGroupBox(tr("Project"))
        pform = QFormLayout(project)
        self.name = QLineEdit()
        self.name.setPlaceholderText(tr("empty: the project folder's name"))
        self.crs = QgsProjectionSelectionWidget()
        self.crs.setOptionVisible(QgsProjectionSelectionWidget.CrsNotSet, True)
        self.local = QCheckBox(tr("LOCAL (an engineering system, no CRS)"))
        self.local.toggled.connect(lambda on: self.crs.setEnabled(not on))
        self.method = QComboBox()
        for method in METHODS:
            self.method.addItem(tr(method), method)
        self.save_path = file_widget(QT_TRANSLATE_NOOP(CONTEXT, "aerotri project (*.toml)"), QgsFileWidget.SaveFile,
                                     CONTEXT)
        self.save_path.setObjectName("scansProjectFile")
        self.save_path.lineEdit().setPlaceholderText(tr("empty: project.toml beside the scans folder"))
        self.replace = QCheckBox(tr("Replace an existing project file"))
        pform.addRow(tr("Name"), self.name)
        pform.addRow(tr("CRS of control and outputs"), self.crs)
        pform.addRow("", self.local)
        pform.addRow(tr("Method"), self.method)
        pform.addRow(tr("Save project as"), self.save_path)
        pform.addRow("", self.replace)

        top = QHBoxLayout()
        left, right = QVBoxLayout(), QVBoxLayout()
        left.addWidget(scans)
        left.addWidget(project)
        right.addWidget(camera)
        right.addWidget(flight)
        top.addLayout(left, 1)
        top.addLayout(right, 1)
        lay.addLayout(top)
        lay.addStretch(1)

    # --- the scans ------------------------------------------------------------------------
    def scans_pattern(self) -> str:
        folder = self.folder.filePath().strip()
        if not folder:
            raise AssembleError(tr("choose the folder of the scans"))
        return os.path.join(folder, self.pattern.text().strip() or "*")

    def _preview(self, *_args) -> None:
        try:
            files = scan_files(self.scans_pattern())
        except (AssembleError, AerotriError) as exc:
            self.found.setText(str(exc))
            return
        ids = [p.stem for p in files]
        shown = ", ".join(ids[:6]) + (", …" if len(ids) > 6 else "")
        self.found.setText(tr("{n} scans: {ids}").format(n=len(ids), ids=shown))

    # --- the project ------------------------------------------------------------------------
    def project_path(self) -> str:
        path = self.save_path.filePath().strip()
        if not path:
            folder = self.folder.filePath().strip()
            if not folder:
                raise AssembleError(tr("choose the folder of the scans"))
            path = str(Path(folder).resolve().parent / "project.toml")
        return path if path.lower().endswith(".toml") else path + ".toml"

    def _crs_value(self) -> str:
        if self.local.isChecked():
            return "LOCAL"
        crs = self.crs.crs()
        if not crs.isValid():
            raise AssembleError(tr("choose the CRS of the control points and the outputs, or tick LOCAL"))
        return crs_text(crs)

    def request(self):
        """The core's ``NewProjectRequest`` for the fields. :raises AssembleError: a field missing."""
        fiducials = self.fiducials.filePath().strip()
        if not fiducials:
            raise AssembleError(tr("the certificate's calibrated fiducial coordinates are needed (a CSV mark,x,y)"))
        try:
            marks = read_fiducials_mm(fiducials)
            distortion = self.distortion.filePath().strip()
            radii, values = read_distortion_table(distortion) if distortion else (None, None)
        except AerotriError as exc:
            raise AssembleError(str(exc)) from exc
        index = self.index.filePath().strip() or None
        return new_project_request(
            project=self.project_path(), scans=self.scans_pattern(), crs=self._crs_value(),
            camera=certificate(focal_length_mm=self.focal.value(), fiducials_mm=marks,
                               principal_point_mm=(self.ppx.value(), self.ppy.value()),
                               radial_distortion_radius_mm=radii, radial_distortion_um=values,
                               interior_orientation=self.interior.currentData()),
            name=self.name.text().strip() or None, method=self.method.currentData(), flight_index=index,
            index_sigma_xy_m=self.sigma_xy.value(), index_sigma_h_m=self.sigma_h.value(),
            flying_height_m=self.flying.value() or None, ground_height_m=self.ground.value(),
            force=self.replace.isChecked())

    def save(self):
        """Write the project (the core's ``new_project``); its ``NewProjectResult``.

        :raises AssembleError: a field missing. :raises AerotriError: the core's message."""
        return new_project(self.request())
