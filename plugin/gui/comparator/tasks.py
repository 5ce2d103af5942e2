"""A core call of the comparator (fiducials, tie points, a prediction, a solve) off the GUI thread,
with progress and Cancel."""

from __future__ import annotations

import traceback

from qgis.core import QgsTask
from qgis.PyQt.QtCore import QCoreApplication, pyqtSignal

from ...core import AerotriError, Cancelled, missing_dependency


def tr(text: str) -> str:
    return QCoreApplication.translate("MeasureTask", text)


class MeasureTask(QgsTask):
    """Runs ``call(request)``; ``make_request(progress, cancel)`` builds the core's typed request
    here, on the GUI thread, when the task is made (so the worker never reads the dock's state: a
    project opened meanwhile cannot change what is measured). ``run()`` never raises: ``result``,
    ``cancelled`` or ``error`` (the core's message as it is) is left behind and ``done`` is emitted
    on the GUI thread. ``ticket`` is the session's (``session.Ticket``)."""

    done = pyqtSignal(object)
    message = pyqtSignal(str)

    def __init__(self, description: str, call, make_request, ticket=None):
        super().__init__(description, QgsTask.CanCancel)
        self.call = call
        self.request = make_request(self._progress, self.isCanceled)
        self.ticket = ticket
        self.result = None
        self.error: str | None = None
        self.cancelled = False
        self.on_result = None  # (result) -> None, on the GUI thread
        self.on_end = None  # (task) -> None, on the GUI thread, whatever the outcome

    def _progress(self, fraction: float, text: str = "") -> None:
        self.setProgress(100.0 * min(max(fraction, 0.0), 1.0))
        if text:
            self.message.emit(text)

    def run(self) -> bool:
        try:
            self.result = self.call(self.request)
            return True
        except Cancelled:
            self.cancelled = True
        except AerotriError as exc:
            self.error = str(exc)
        except ImportError as exc:
            self.error = missing_dependency(exc)
        except Exception:  # noqa: BLE001 - shown to the user, never a crash of QGIS
            self.error = tr("unexpected error:\n{tb}").format(tb=traceback.format_exc())
        return False

    def finished(self, ok: bool) -> None:
        if not ok and self.isCanceled():
            self.cancelled = True
        self.done.emit(self)
