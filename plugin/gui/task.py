"""Solving a project off the GUI thread: a :class:`QgsTask` around the core's ``run``."""

from __future__ import annotations

import traceback
from typing import Callable

from qgis.core import Qgis, QgsMessageLog, QgsTask
from qgis.PyQt.QtCore import QCoreApplication, pyqtSignal

from ..core import AerotriError, Cancelled, missing_dependency, run, write_outputs


def tr(text: str) -> str:
    return QCoreApplication.translate("TriangulationTask", text)


class TriangulationTask(QgsTask):
    """Runs the core on a worker thread, then writes its outputs into ``out_dir``.

    ``run()`` never raises: it leaves either ``solution`` (success), ``cancelled`` or
    ``error`` (the core's own message) behind. ``finished()`` runs on the GUI thread and
    hands the task to ``on_finished``; layers are made there, never here.
    """

    stageChanged = pyqtSignal(str)  # noqa: N815 - Qt naming

    def __init__(
        self,
        project_path: str,
        method: str | None,
        out_dir: str | None,
        on_finished: Callable[[TriangulationTask], None] | None = None,
    ) -> None:
        super().__init__(tr("aerotri: {project}").format(project=project_path), QgsTask.CanCancel)
        self.project_path = project_path
        self.method = method
        self.out_dir = out_dir
        self.on_finished = on_finished
        self.solution = None
        self.written: list = []
        self.error: str | None = None
        self.details: str | None = None  # a traceback, for unexpected errors only
        self.cancelled = False
        self._stage = ""

    def _progress(self, fraction: float, message: str | None = None) -> None:
        try:
            self.setProgress(max(0.0, min(100.0, 100.0 * float(fraction))))
        except (TypeError, ValueError):
            pass
        if message and message != self._stage:
            self._stage = str(message)
            self.stageChanged.emit(self._stage)

    def run(self) -> bool:  # worker thread
        writing = False
        try:
            solution = run(
                self.project_path, method=self.method, progress=self._progress, cancel=self.isCanceled
            )
            if self.isCanceled():
                self.cancelled = True
                return False
            if self.out_dir:
                self._progress(1.0, tr("writing outputs"))
                writing = True
                self.written = list(write_outputs(solution, self.out_dir) or [])
            self.solution = solution
            return True
        except Cancelled:
            self.cancelled = True
        except AerotriError as exc:
            self.error = str(exc)
        except ImportError as exc:
            self.error = missing_dependency(exc)
        except OSError as exc:
            where = tr("could not write the outputs to {folder}").format(folder=self.out_dir) if writing \
                else tr("could not read")
            self.error = f"{where}: {exc}"
        except Exception as exc:  # noqa: BLE001 - a task must never raise
            self.error = tr("unexpected error in aerotri: {error}").format(error=f"{type(exc).__name__}: {exc}")
            self.details = traceback.format_exc()
        return False

    def finished(self, result: bool) -> None:  # GUI thread
        if not result and self.isCanceled():
            self.cancelled = True
        if self.on_finished is None:
            return
        try:
            self.on_finished(self)
        except Exception:  # noqa: BLE001 - never let an exception escape into QGIS
            QgsMessageLog.logMessage(traceback.format_exc(), "aerotri", Qgis.Critical)
