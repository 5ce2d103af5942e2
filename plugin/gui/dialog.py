"""The aerotri dialog: open or assemble a project, run it in the background, see the result."""

from __future__ import annotations

import os
import tempfile

from qgis.core import Qgis
from qgis.gui import QgsFileWidget, QgsMessageBar
from qgis.PyQt.QtCore import QT_TRANSLATE_NOOP, QCoreApplication, Qt, pyqtSignal
from qgis.PyQt.QtGui import QIcon
from qgis.PyQt.QtWidgets import (
    QApplication,
    QButtonGroup,
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QRadioButton,
    QScrollArea,
    QSizePolicy,
    QVBoxLayout,
    QWidget,
)

from ..core import AerotriError
from ..paths import SAMPLE_PROJECT, icon_path
from ..qgis_io.gpkg import save_group
from ..qgis_io.results import PROJECT_PROPERTY, summary_html
from .assemble_widget import AssembleError, AssembleWidget
from .import_form import ImportDialog
from .importing import ImportResult
from .runner import RunController, open_report
from .scans_form import ScansForm

CONTEXT = "AerotriDialog"
#: (``[project] method`` override or None, label)
METHOD_CHOICES = [(None, QT_TRANSLATE_NOOP(CONTEXT, "As in the project file")),
                  ("strip", QT_TRANSLATE_NOOP(CONTEXT, "strip")), ("bundle", QT_TRANSLATE_NOOP(CONTEXT, "bundle"))]


def tr(text: str) -> str:
    return QCoreApplication.translate(CONTEXT, text)


class AerotriDialog(QDialog):
    """Modeless: the run goes on in a QgsTask while QGIS (and this dialog) stay usable.

    With ``link`` (the plugin's ``ProjectLink``) the project field follows the QGIS project's
    aerotri project, and a project opened, assembled or run here becomes it."""

    measureRequested = pyqtSignal(str)  # noqa: N815 - a project to open in the comparator

    def __init__(self, iface, parent: QWidget | None = None, link=None) -> None:
        super().__init__(parent)
        self.iface = iface
        self.link = link
        self.setWindowTitle(tr("aerotri: analytical aerotriangulation"))
        self.setWindowIcon(QIcon(icon_path()))
        self.controller = RunController(iface, self)
        self.controller.progressChanged.connect(self._progress)
        self.controller.stageChanged.connect(self._stage)
        self.controller.runFinished.connect(self._finished)
        self._build()
        self._mode_changed()
        self._set_running(False)
        screen = QApplication.primaryScreen().availableGeometry() if QApplication.primaryScreen() else None
        self.resize(min(1120, screen.width() - 40) if screen else 1120,
                    min(880, screen.height() - 80) if screen else 880)
        self._linked: str | None = None
        self._saved: str | None = None  # the project file this dialog last saved (assembled)
        if link is not None:
            link.changed.connect(self._link_changed)
            self._link_changed(link.path() or "")

    # --- layout -----------------------------------------------------------------------
    def _build(self) -> None:
        self.bar = QgsMessageBar(self)
        self.bar.setSizePolicy(QSizePolicy.Minimum, QSizePolicy.Fixed)

        source = QGroupBox(tr("Project"))
        source_box = QVBoxLayout(source)
        self.mode_open = QRadioButton(tr("Open a project file"))
        self.mode_assemble = QRadioButton(tr("Assemble a new project from a camera, tables and control"))
        self.mode_scans = QRadioButton(tr("Assemble a new project from a folder of scans (measured in the comparator)"))
        self.mode_scans.setObjectName("modeScans")
        modes = QButtonGroup(self)
        modes.addButton(self.mode_open)
        modes.addButton(self.mode_assemble)
        modes.addButton(self.mode_scans)
        self.mode_open.setChecked(True)
        for radio in (self.mode_open, self.mode_assemble, self.mode_scans):
            radio.toggled.connect(self._mode_changed)
        self.project_file = QgsFileWidget()
        self.project_file.setObjectName("projectFile")
        self.project_file.setFilter(tr("aerotri project (*.toml);;All files (*.*)"))
        if SAMPLE_PROJECT.is_file():
            self.project_file.setDefaultRoot(str(SAMPLE_PROJECT.parent))
        self.import_button = QPushButton(tr("Import…"))
        self.import_button.setToolTip(tr("Make a project from OpenDroneMap, DBAT/PhotoModeler or GCP CSV files"))
        self.import_button.clicked.connect(self.open_import)
        self.import_form: ImportDialog | None = None
        self.assemble = AssembleWidget()
        source_box.addWidget(self.mode_open)
        file_row = QHBoxLayout()
        file_row.addWidget(self.project_file, 1)
        file_row.addWidget(self.import_button)
        source_box.addLayout(file_row)
        source_box.addWidget(self.mode_assemble)
        source_box.addWidget(self.assemble, 100)
        self.scans_form = ScansForm()
        source_box.addWidget(self.mode_scans)
        source_box.addWidget(self.scans_form, 100)
        source_box.addStretch(1)  # takes the room while the assembly forms are hidden

        run_box = QGroupBox(tr("Run"))
        run_form = QFormLayout(run_box)
        self.method = QComboBox()
        for key, label in METHOD_CHOICES:
            self.method.addItem(tr(label), key)
        self.output_dir = QgsFileWidget()
        self.output_dir.setObjectName("outputDir")
        self.output_dir.setStorageMode(QgsFileWidget.GetDirectory)
        self.output_dir.lineEdit().setPlaceholderText(tr("empty: a new temporary folder"))
        self.gpkg_file = QgsFileWidget()
        self.gpkg_file.setObjectName("gpkgFile")
        self.gpkg_file.setStorageMode(QgsFileWidget.SaveFile)
        self.gpkg_file.setFilter(tr("GeoPackage (*.gpkg)"))
        self.gpkg_file.lineEdit().setPlaceholderText(
            tr("empty: beside the project file, named after it (project.toml → project.gpkg)"))
        self.progress = QProgressBar()
        self.progress.setRange(0, 100)
        self.status = QLabel("")
        self.status.setWordWrap(True)
        self.status.setTextInteractionFlags(Qt.TextSelectableByMouse)
        run_form.addRow(tr("Method"), self.method)
        run_form.addRow(tr("Output folder"), self.output_dir)
        run_form.addRow(tr("Results GeoPackage"), self.gpkg_file)
        run_form.addRow(tr("Progress"), self.progress)
        run_form.addRow("", self.status)
        self.summary = QLabel("")
        self.summary.setObjectName("summaryPanel")
        self.summary.setTextFormat(Qt.RichText)
        self.summary.setWordWrap(True)
        self.summary.setTextInteractionFlags(Qt.TextSelectableByMouse)
        run_form.addRow(tr("Summary"), self.summary)

        self.save_button = QPushButton(tr("Save project"))
        self.measure_button = QPushButton(tr("Measure in the comparator"))
        self.measure_button.setObjectName("measureInComparator")
        self.measure_button.setToolTip(tr("open the project in the comparator dock: fiducials, tie points, control"))
        self.run_button = QPushButton(tr("Run"))
        self.run_button.setDefault(True)
        self.solve_again_button = QPushButton(tr("Solve again"))
        self.solve_again_button.setToolTip(tr(
            "Write the types of control points and the 'use' of image observations edited in the result layers' "
            "attribute tables into the project's tables (a backup of each is kept), then run again and replace "
            "the results"))
        self.cancel_button = QPushButton(tr("Cancel run"))
        self.report_button = QPushButton(tr("Open report"))
        self.gpkg_button = QPushButton(tr("Save results as GeoPackage…"))
        self.buttons = QDialogButtonBox(QDialogButtonBox.Close)
        for button in (self.save_button, self.measure_button, self.run_button, self.solve_again_button,
                       self.cancel_button, self.report_button, self.gpkg_button):
            self.buttons.addButton(button, QDialogButtonBox.ActionRole)
        self.save_button.clicked.connect(self._save)
        self.measure_button.clicked.connect(self.measure)
        self.run_button.clicked.connect(self.run)
        self.solve_again_button.clicked.connect(self.solve_again)
        self.cancel_button.clicked.connect(self.controller.cancel)
        self.report_button.clicked.connect(self.open_report)
        self.gpkg_button.clicked.connect(lambda: self.save_layers_to_gpkg())
        self.buttons.rejected.connect(self.close)

        layout = QVBoxLayout(self)
        layout.addWidget(self.bar)
        scroll = QScrollArea()  # the assembly forms are taller than a 1000 px screen leaves for them
        scroll.setWidgetResizable(True)
        scroll.setFrameShape(QScrollArea.NoFrame)
        scroll.setWidget(source)
        layout.addWidget(scroll, 1)
        layout.addWidget(run_box)
        row = QHBoxLayout()
        row.addWidget(self.buttons)
        layout.addLayout(row)

    # --- state ------------------------------------------------------------------------
    def _mode_changed(self, *_args) -> None:
        assemble, scans = self.mode_assemble.isChecked(), self.mode_scans.isChecked()
        self.project_file.setEnabled(not (assemble or scans))
        self.assemble.setEnabled(assemble)
        self.assemble.setVisible(assemble)
        self.scans_form.setEnabled(scans)
        self.scans_form.setVisible(scans)
        self.save_button.setVisible(assemble or scans)

    def _link_changed(self, path: str) -> None:
        """The QGIS project's aerotri project: offered in the project field, unless the person typed
        another one meanwhile."""
        current = self.project_file.filePath().strip()
        if not current or current == self._linked:
            self.project_file.setFilePath(path)
            folder = self.link.run_folder() if self.link is not None else None
            if folder and not self.output_dir.filePath().strip():
                self.output_dir.setFilePath(folder)  # the last run's folder: Run writes there again
        self._linked = path or None

    def _remember(self, path: str) -> None:
        if self.link is not None and path:
            self.link.set_path(os.path.abspath(path))
            self._linked = self.link.path()

    def _set_running(self, running: bool) -> None:
        self.measure_button.setEnabled(not running)
        self.run_button.setEnabled(not running)
        self.solve_again_button.setEnabled(not running)
        self.save_button.setEnabled(not running)
        self.cancel_button.setEnabled(running)
        self.report_button.setEnabled(not running and self.controller.report_path is not None)
        self.gpkg_button.setEnabled(not running and self.controller.last_group is not None)

    def _progress(self, percent: float) -> None:
        self.progress.setValue(int(round(percent)))

    def _stage(self, text: str) -> None:
        self.status.setText(text)

    def _finished(self, added: bool) -> None:
        self._set_running(False)
        if added and self.link is not None and self.controller.last_out_dir:
            self.link.set_run_folder(self.controller.last_out_dir)
        if added:
            self.progress.setValue(100)
            self.status.setText(tr("done: layers of {gpkg} in the group {group!r}; outputs in {folder}").format(
                gpkg=self.controller.last_gpkg, group=self.controller.last_group.name(),
                folder=self.controller.last_out_dir))
            self.summary.setText(summary_html(self.controller.last_summary))
        elif self.controller.last_error:
            self.status.setText("<span style='color:#b00020'>{}</span>".format(
                tr("failed: {error}").format(error=self.controller.last_error)))
        else:
            self.status.setText(tr("cancelled"))

    def _warn(self, text: str) -> None:
        self.bar.pushMessage("aerotri", text, Qgis.Warning, 8)

    # --- actions ----------------------------------------------------------------------
    def _save(self) -> str | None:
        try:
            if self.mode_scans.isChecked():
                made = self.scans_form.save()
                path = str(made.project_path)
                note = tr("{n} photos in {s} strip(s); measure them in the comparator next").format(
                    n=len(made.photos), s=len(made.strips))
            else:
                path, note = self.assemble.save(), ""
        except (AssembleError, AerotriError, OSError) as exc:
            self._warn(str(exc))
            return None
        self.project_file.setFilePath(path)
        self._remember(path)
        self._saved = path
        self.bar.pushMessage("aerotri", " ".join([tr("project saved as {path}").format(path=path), note]).strip(),
                             Qgis.Success, 8)
        return path

    def measure(self) -> bool:
        """Open the project (saved first when assembled) in the comparator dock."""
        assembling = self.mode_assemble.isChecked() or self.mode_scans.isChecked()
        path = self.project_file.filePath().strip()
        if assembling and not (path and path == self._saved and os.path.isfile(path)):
            path = self._save()  # not saved yet (or changed since): save first
        if not path:
            if not self.mode_assemble.isChecked() and not self.mode_scans.isChecked():
                self._warn(tr("choose a project file first"))
            return False
        self._remember(path)
        self.measureRequested.emit(os.path.abspath(path))
        return True

    def open_report(self) -> bool:
        """Open report.html in the desktop's browser; when none starts, say where the report is."""
        path = self.controller.report_path
        if open_report(path):
            return True
        text = tr("no browser could be started for the report: open {path} yourself").format(path=path) if path \
            else tr("this run wrote no report")
        self.bar.pushMessage("aerotri", text, Qgis.Warning, 0)
        if self.iface is not None:
            self.iface.messageBar().pushMessage("aerotri", text, Qgis.Warning, 0)
        return False

    def selected_method(self) -> str | None:
        return self.method.currentData()

    def run(self) -> bool:
        """Start solving the chosen (or assembled and saved) project; False if not started."""
        if self.controller.is_running():
            return False
        if self.mode_scans.isChecked():
            self._warn(tr("a project of scans needs its measurements first: Save project, then Measure in the "
                          "comparator (fiducials, tie points, control); then Open it here and Run"))
            return False
        if self.mode_assemble.isChecked():
            path = self._save()
            if not path:
                return False
        else:
            path = self.project_file.filePath().strip()
            if not path:
                self._warn(tr("choose a project file first"))
                return False
        return self._start(path, again=False)

    def _start(self, path: str, again: bool) -> bool:
        self._remember(path)
        out_dir = self.output_dir.filePath().strip() or tempfile.mkdtemp(prefix="aerotri_")
        gpkg = self.gpkg_file.filePath().strip() or None
        if gpkg and not gpkg.lower().endswith(".gpkg"):
            gpkg += ".gpkg"
        self.progress.setValue(0)
        self.status.setText(tr("starting…"))
        self.summary.setText("")
        if again:
            started = self.controller.solve_again(path, self.selected_method(), out_dir, gpkg)
        else:
            started = self.controller.start(path, self.selected_method(), out_dir, gpkg)
        if not started and self.controller.last_error:
            self._finished(False)
            return False
        self._set_running(started)
        return started

    def solve_again(self) -> bool:
        """Write the edits of the project's result layers into its tables and run again."""
        if self.controller.is_running():
            return False
        path = self.project_file.filePath().strip()
        if self.mode_assemble.isChecked() or self.mode_scans.isChecked() or not path:
            self._warn(tr("choose the project file whose results you edited first"))
            return False
        return self._start(path, again=True)

    def open_import(self) -> ImportDialog:
        """Show the import form (window-modal; its fields are kept between openings)."""
        if self.import_form is None:
            self.import_form = ImportDialog(self.iface, self)
            self.import_form.imported.connect(self._imported)
        self.import_form.open()
        return self.import_form

    def _imported(self, result: ImportResult) -> None:
        if result.project_path is None:
            return
        self.mode_open.setChecked(True)
        self.project_file.setFilePath(str(result.project_path))
        self._remember(str(result.project_path))
        self.status.setText(tr("imported into {folder}: press Run").format(folder=result.out_dir))

    def save_layers_to_gpkg(self, path: str | None = None) -> bool:
        """Write every layer of the last result group into one GeoPackage with their styles (asked
        for when ``path`` is None) and let the group read it; the outcome goes to QGIS's message bar."""
        if path is None:
            start = os.path.join(self.controller.last_out_dir or os.path.expanduser("~"), "aerotri.gpkg")
            path, _filter = QFileDialog.getSaveFileName(self, tr("Save layers to GeoPackage"), start,
                                                        tr("GeoPackage (*.gpkg)"))
            if not path:
                return False
        if not path.lower().endswith(".gpkg"):
            path += ".gpkg"
        from qgis.PyQt import sip

        from .task import crs_of_project_file

        group = self.controller.last_group
        alive = group is not None and not sip.isdeleted(group)
        project_file = group.customProperty(PROJECT_PROPERTY) if alive else None
        crs = crs_of_project_file(project_file) if project_file else None
        if save_group(group, path, self.iface.messageBar(), crs=crs):
            self.controller.last_gpkg = path
            return True
        return False

    def shutdown(self) -> None:
        """Stop listening to a running task (plugin unload); the task is cancelled."""
        self.controller.shutdown()
        if self.link is not None:
            try:
                self.link.changed.disconnect(self._link_changed)
            except (TypeError, RuntimeError):
                pass
