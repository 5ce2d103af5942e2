"""Starting a triangulation task and turning its result into layers and messages (GUI thread).

A run's layers are read from its GeoPackage (beside the project file, named after it, or a
chosen file), styled from the file's ``layer_styles``; they replace the layers of an earlier run
of the same project, each in its place (after a confirmation when they were edited), and
nothing else: a layer the user added to the result group (QGIS puts new layers into the group of
the selected layer) stays where it is (``qgis_io.results.replace_results``). "Solve again" writes
the edits of the group's attribute tables (a control point's type, an observation's ``use``)
into the project's tables first (the core's ``project.edit``: atomic, with a backup).
"""

from __future__ import annotations

import math
import os

from qgis.core import Qgis, QgsApplication, QgsCoordinateReferenceSystem, QgsLayerTreeGroup, QgsMessageLog, QgsProject
from qgis.gui import QgsMessageBar
from qgis.PyQt.QtCore import QCoreApplication, QObject, QUrl, pyqtSignal
from qgis.PyQt.QtGui import QDesktopServices
from qgis.PyQt.QtWidgets import QMessageBox, QPushButton, QTextBrowser

from ..core import AerotriError, apply_edits, control_types
from ..qgis_io.gpkg import GpkgError, commit_staged, discard_staged, load_gpkg_layers
from ..qgis_io.layers import MADE_PROPERTY, is_local, solution_crs
from ..qgis_io.results import (
    GPKG_PROPERTY,
    METHOD_PROPERTY,
    PROJECT_PROPERTY,
    find_group,
    group_layers,
    place_local,
    read_edits,
    relate,
    replace_results,
    set_project_crs,
    summary,
    unreference,
)
from .task import TriangulationTask, default_gpkg

TITLE = "aerotri"
MAX_BAR_WARNINGS = 3


def tr(text: str) -> str:
    return QCoreApplication.translate("RunController", text)


def open_report(path: str | None) -> bool:
    """Open ``report.html`` in the desktop's browser; False when there is none."""
    if not path or not os.path.isfile(path):
        return False
    return QDesktopServices.openUrl(QUrl.fromLocalFile(path))


def wrap_in_full(widget, bar) -> None:
    """A message bar item's text wrapped and tall enough to show all of it (QGIS 3.22 shows a
    long message in a one-line box, cut off)."""
    width = max(300, (bar.window().width() if bar.window() is not None else bar.width()) - 200)
    for browser in widget.findChildren(QTextBrowser):
        browser.setLineWrapMode(QTextBrowser.WidgetWidth)
        doc = browser.document().clone(browser)
        doc.setTextWidth(width)
        height = min(400, int(doc.size().height()) + 10)
        browser.setMinimumHeight(height)
        browser.setMaximumHeight(max(height, browser.maximumHeight() if browser.maximumHeight() < 16777215
                                     else height))


def push_message(bar, text: str, level: int, duration: int = 0, report: str | None = None) -> None:
    """Show ``text`` in ``bar`` in full (wrapped); with an "Open report" button when ``report`` exists."""
    if isinstance(bar, QgsMessageBar):
        widget = bar.createMessage(TITLE, text)
        if report:
            button = QPushButton(tr("Open report"), widget)
            button.clicked.connect(lambda: open_report(report))
            widget.layout().addWidget(button)
        bar.pushWidget(widget, level, duration)
        wrap_in_full(widget, bar)  # after pushWidget, which sets the item's own (one-line) height
    else:
        bar.pushMessage(TITLE, text, level, duration)


def ask_replace(parent, group_name: str, edited: list[str]) -> bool:
    """Ask before replacing a result group whose layers were edited (True: replace)."""
    answer = QMessageBox.question(
        parent, tr("aerotri: replace the results?"),
        tr("The layers of {group!r} were edited ({what}). Running again replaces them and the edits are lost; "
           "use \"Solve again\" to write the edits into the project's tables first. Replace them?").format(
            group=group_name, what=", ".join(edited)),
        QMessageBox.Yes | QMessageBox.No, QMessageBox.No)
    return answer == QMessageBox.Yes


def _summary(solution) -> str:
    text = tr("{name}: {method} solution, {points} points, {photos} photos").format(
        name=solution.name, method=solution.method, points=len(solution.points), photos=len(solution.photos))
    sigma0 = solution.report.get("sigma0") if isinstance(solution.report, dict) else None
    if isinstance(sigma0, (int, float)) and not math.isnan(sigma0):
        text += tr(", sigma0 = {sigma0}").format(sigma0=f"{sigma0:.3g}")
    return text + "."


class RunController(QObject):
    """Owns at most one running :class:`TriangulationTask` and what comes of it."""

    progressChanged = pyqtSignal(float)  # noqa: N815 - percent
    stageChanged = pyqtSignal(str)  # noqa: N815
    runFinished = pyqtSignal(bool)  # noqa: N815 - True when layers were added

    def __init__(self, iface, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.iface = iface
        self.task: TriangulationTask | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the last run (a new run starts: no report, group or error of an earlier one)."""
        self.last_layers = None
        self.last_group = None
        self.last_out_dir: str | None = None
        self.last_error: str | None = None
        self.last_summary: dict | None = None
        self.last_gpkg: str | None = None
        self.last_edits = None

    @property
    def report_path(self) -> str | None:
        """``report.html`` of the last successful run, if the core wrote one."""
        if not self.last_out_dir or self.last_layers is None:
            return None
        path = os.path.join(self.last_out_dir, "report.html")
        return path if os.path.isfile(path) else None

    def is_running(self) -> bool:
        return self.task is not None

    def start(self, project_path: str, method: str | None, out_dir: str | None, gpkg_path: str | None = None,
              confirmed: bool = False) -> bool:
        """Queue a task; False (and nothing started) when one is already running."""
        if self.task is not None:
            return False
        self.reset()
        project_path = os.path.abspath(project_path)
        task = TriangulationTask(project_path, method, out_dir, on_finished=self._finished,
                                 gpkg_path=gpkg_path or default_gpkg(project_path),
                                 transform_context=QgsProject.instance().transformContext())
        task.confirmed = confirmed
        task.progressChanged.connect(self.progressChanged)
        task.stageChanged.connect(self.stageChanged)
        self.task = task
        QgsApplication.taskManager().addTask(task)
        return True

    def solve_again(self, project_path: str, method: str | None, out_dir: str | None,
                    gpkg_path: str | None = None) -> bool:
        """Write the edits of the project's result group into its tables, then run again.
        False (nothing written, nothing started) on an error, which goes to the message bar."""
        if self.task is not None:
            return False
        project_path = os.path.abspath(project_path)
        group = find_group(QgsProject.instance(), project_path, "")
        try:
            edits = read_edits(group, control_types(project_path)) if group is not None else None
            written = apply_edits(project_path, edits.point_types, edits.switched_off) if edits else None
        except AerotriError as exc:
            self.last_error = str(exc)
            push_message(self._message_bar(), self.last_error, Qgis.Critical, 0)
            return False
        if written is not None and written.changed:
            QgsMessageLog.logMessage(
                tr("written into {tables} (backups: {backups}): {changes}").format(
                    tables=", ".join(map(str, written.written)), backups=", ".join(map(str, written.backups)),
                    changes=", ".join([f"{p}: {a} → {b}" for p, (a, b) in written.control_changes.items()]
                                      + [f"{ph}/{pt}: use {a} → {b}" for (ph, pt), (a, b) in
                                         written.use_changes.items()])), TITLE, Qgis.Info)
        if group is not None:
            method = method or group.customProperty(METHOD_PROPERTY) or None
            gpkg_path = gpkg_path or group.customProperty(GPKG_PROPERTY) or None
        started = self.start(project_path, method, out_dir, gpkg_path, confirmed=True)
        if started:
            self.last_edits = written
        return started

    def cancel(self) -> None:
        if self.task is not None:
            self.task.cancel()

    def shutdown(self) -> None:
        """Cancel a running task and forget it: its result is dropped (plugin unload)."""
        if self.task is not None:
            self.task.on_finished = None
            self.task.cancel()
            self.task = None

    def _message_bar(self):
        return self.iface.messageBar() if self.iface is not None else None

    @staticmethod
    def _warnings(bar, warnings: list) -> None:
        """All warnings to the log; the first few (and how many there are) to the bar."""
        if not warnings:
            return
        for warning in warnings:
            QgsMessageLog.logMessage(str(warning), TITLE, Qgis.Warning)
        shown = "; ".join(str(w) for w in warnings[:MAX_BAR_WARNINGS])
        more = len(warnings) - MAX_BAR_WARNINGS
        if more > 0:
            shown += tr("; and {more} more (see the log panel, aerotri tab, and the report)").format(more=more)
        push_message(bar, tr("{count} warning(s): {warnings}").format(count=len(warnings), warnings=shown),
                     Qgis.Warning, 0)

    def _add_layers(self, task: TriangulationTask):
        """The run's GeoPackage into place and its layers into the project, replacing the group of
        an earlier run of the project; None (nothing changed) when the user keeps the old group."""
        project = QgsProject.instance()
        solution = task.solution
        old = find_group(project, task.project_path, solution.name)
        if old is not None:
            edits = read_edits(old, control_types(task.project_path))
            if edits.any and not getattr(task, "confirmed", False):
                parent = self.parent() if self.parent() is not None else None
                if not ask_replace(parent, old.name(), edits.uncommitted or [tr("types or use flags changed")]):
                    discard_staged(task.staged_gpkg)
                    return None
        commit_staged(task.staged_gpkg, task.gpkg_path)
        task.staged_gpkg = None
        layers = load_gpkg_layers(task.gpkg_path, task.gpkg_names, task.layers.all())
        unreference(layers)  # LOCAL: no CRS in QGIS (qgis_io.results.unreference)
        # the CRS as the GeoPackage gives it back; none for LOCAL
        crs = QgsCoordinateReferenceSystem() if is_local(solution.crs) else next(
            (layer.crs() for layer in layers if layer.isSpatial() and layer.crs().isValid()),
            solution_crs(solution.crs, solution.crs_wkt))
        only_results = all(isinstance(node, QgsLayerTreeGroup) and node.customProperty(PROJECT_PROPERTY)
                           for node in project.layerTreeRoot().children())
        if not project.mapLayers():
            set_project_crs(project, crs)  # an empty project takes the result's CRS (as QGIS does for a first layer)
        group = old if old is not None else project.layerTreeRoot().insertGroup(0, solution.name)
        if group.name() != solution.name:
            group.setName(solution.name)
        group.setCustomProperty(PROJECT_PROPERTY, str(task.project_path))
        group.setCustomProperty(GPKG_PROPERTY, str(task.gpkg_path))
        group.setCustomProperty(METHOD_PROPERTY, task.method or "")
        group.setCustomProperty(MADE_PROPERTY, "results")
        replace_results(project, group, layers, str(task.project_path))
        relate(project, layers)
        note = None
        if is_local(solution.crs) or not project.crs().isValid():
            note = place_local(project, group, layers, crs, only_results)
        return group, layers, note

    def _finished(self, task: TriangulationTask) -> None:
        self.task = None
        added = False
        bar = self._message_bar()
        if task.solution is not None:
            try:
                made = self._add_layers(task)
            except (GpkgError, AerotriError) as exc:
                self.last_error = str(exc)
                discard_staged(task.staged_gpkg)
            except Exception as exc:  # noqa: BLE001 - report, add nothing, keep QGIS alive
                self.last_error = tr("could not make the result layers: {error}").format(error=exc)
                discard_staged(task.staged_gpkg)
            else:
                if made is None:
                    if bar is not None:
                        push_message(bar, tr("the earlier results were kept; nothing was added."), Qgis.Info, 5)
                else:
                    added = True
                    group, layers, note = made
                    self.last_layers, self.last_group, self.last_out_dir = layers, group, task.out_dir
                    self.last_gpkg = task.gpkg_path
                    self.last_summary = summary(task.solution)
                    if bar is not None:
                        push_message(bar, _summary(task.solution), Qgis.Success, 10, self.report_path)
                        if note:
                            push_message(bar, note, Qgis.Info, 0)
                        self._warnings(bar, task.solution.warnings)
        elif task.cancelled:
            if bar is not None:
                push_message(bar, tr("run cancelled; nothing was added."), Qgis.Info, 5)
        else:
            self.last_error = task.error or tr("the run failed without a message")
        if self.last_error:
            if task.details:
                QgsMessageLog.logMessage(task.details, TITLE, Qgis.Critical)
            if bar is not None:
                push_message(bar, self.last_error, Qgis.Critical, 0)
        self.runFinished.emit(added)


def result_group_layers(group):
    """The vector layers of a result group (empty when it was removed)."""
    return group_layers(group)
