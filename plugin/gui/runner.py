"""Starting a triangulation task and turning its result into layers and messages (GUI thread)."""

from __future__ import annotations

import math
import os

from qgis.core import Qgis, QgsApplication, QgsMessageLog, QgsProject
from qgis.gui import QgsMessageBar
from qgis.PyQt.QtCore import QCoreApplication, QObject, QUrl, pyqtSignal
from qgis.PyQt.QtGui import QDesktopServices
from qgis.PyQt.QtWidgets import QPushButton

from ..qgis_io.layers import add_to_project, solution_layers
from .task import TriangulationTask

TITLE = "aerotri"
MAX_BAR_WARNINGS = 3


def tr(text: str) -> str:
    return QCoreApplication.translate("RunController", text)


def open_report(path: str | None) -> bool:
    """Open ``report.html`` in the desktop's browser; False when there is none."""
    if not path or not os.path.isfile(path):
        return False
    return QDesktopServices.openUrl(QUrl.fromLocalFile(path))


def push_message(bar, text: str, level: int, duration: int = 0, report: str | None = None) -> None:
    """Show ``text`` in ``bar``; with an "Open report" button when ``report`` exists."""
    if report and isinstance(bar, QgsMessageBar):
        widget = bar.createMessage(TITLE, text)
        button = QPushButton(tr("Open report"), widget)
        button.clicked.connect(lambda: open_report(report))
        widget.layout().addWidget(button)
        bar.pushWidget(widget, level, duration)
    else:
        bar.pushMessage(TITLE, text, level, duration)


def _summary(solution) -> str:
    text = tr("{name}: {method} solution, {points} points, {photos} photos").format(
        name=solution.name, method=solution.method, points=len(solution.points), photos=len(solution.photos))
    sigma0 = solution.report.get("sigma0") if isinstance(solution.report, dict) else None
    if isinstance(sigma0, (int, float)) and not math.isnan(sigma0):
        text += tr(", sigma0 = {sigma0}").format(sigma0=f"{sigma0:.3g}")
    return text + "."


class RunController(QObject):
    """Owns at most one running :class:`TriangulationTask` and what comes of it.

    On success the four result layers go into a new group named after the project; on a
    core error the core's message goes to the message bar (Critical) and nothing is added.
    """

    progressChanged = pyqtSignal(float)  # noqa: N815 - percent
    stageChanged = pyqtSignal(str)  # noqa: N815
    runFinished = pyqtSignal(bool)  # noqa: N815 - True when layers were added

    def __init__(self, iface, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.iface = iface
        self.task: TriangulationTask | None = None
        self.last_layers = None
        self.last_group = None
        self.last_out_dir: str | None = None
        self.last_error: str | None = None

    @property
    def report_path(self) -> str | None:
        """``report.html`` of the last successful run, if the core wrote one."""
        if not self.last_out_dir:
            return None
        path = os.path.join(self.last_out_dir, "report.html")
        return path if os.path.isfile(path) else None

    def is_running(self) -> bool:
        return self.task is not None

    def start(self, project_path: str, method: str | None, out_dir: str | None) -> bool:
        """Queue a task; False (and nothing started) when one is already running."""
        if self.task is not None:
            return False
        task = TriangulationTask(project_path, method, out_dir, on_finished=self._finished)
        task.progressChanged.connect(self.progressChanged)
        task.stageChanged.connect(self.stageChanged)
        self.task = task
        self.last_error = None
        QgsApplication.taskManager().addTask(task)
        return True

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

    def _finished(self, task: TriangulationTask) -> None:
        self.task = None
        added = False
        bar = self._message_bar()
        if task.solution is not None:
            try:
                layers = solution_layers(task.solution)
                group = add_to_project(layers, task.solution.name, QgsProject.instance())
            except Exception as exc:  # noqa: BLE001 - report, add nothing, keep QGIS alive
                self.last_error = tr("could not make the result layers: {error}").format(error=exc)
            else:
                added = True
                self.last_layers, self.last_group, self.last_out_dir = layers, group, task.out_dir
                if bar is not None:
                    push_message(bar, _summary(task.solution), Qgis.Success, 10, self.report_path)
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
