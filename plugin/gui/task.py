"""Solving a project off the GUI thread: a :class:`QgsTask` around the core.

Stages and the share of the progress bar each gets (the bar never reads 100 % before the end):

=========================  =======  ==========================================================
read, solve (the core)     0–60 %   the core's own stage-weighted progress, scaled
residual vectors           60–62 %  ``results.residual_vectors`` (core geometry)
output files               62–85 %  ``write_outputs`` into a private folder, ``commit_outputs``
GeoPackage                 85–99 %  every result layer with its style, staged beside the target
layers                     100 %    on the GUI thread (``finished``): the group replaced
=========================  =======  ==========================================================

Cancel is honoured in every stage: the core checks it; the output files are written by a helper
thread into a private folder while the task polls the cancel flag (on cancel the task ends at once
and the helper's files are thrown away when it is done); the GeoPackage writer checks it per
feature. A cancelled run writes nothing into the output folder and adds nothing to the project.
"""

from __future__ import annotations

import shutil
import tempfile
import threading
import traceback
from pathlib import Path
from typing import Callable

from qgis.core import Qgis, QgsCoordinateTransformContext, QgsFeedback, QgsMessageLog, QgsTask
from qgis.PyQt.QtCore import QCoreApplication, pyqtSignal

from ..core import (
    AerotriError,
    Cancelled,
    commit_outputs,
    control_types,
    crs_wkt,
    load_document,
    missing_dependency,
    read_project,
    residual_vectors,
    solve,
    write_outputs,
)
from ..qgis_io.crs import project_crs
from ..qgis_io.gpkg import GpkgCancelled, GpkgError, discard_staged, stage_gpkg
from ..qgis_io.layers import is_local, solution_layers

#: (start, end) of each stage on the progress bar, in percent
SHARES = {"solve": (0.0, 60.0), "vectors": (60.0, 62.0), "outputs": (62.0, 85.0), "gpkg": (85.0, 99.0)}
POLL_S = 0.05


def tr(text: str) -> str:
    return QCoreApplication.translate("TriangulationTask", text)


def crs_of_project_file(project_path: str):
    """The QGIS CRS of a project file's ``[project] crs``, made on the GUI thread
    (``qgis_io.crs``); None when the file cannot be read (the run then reports why)."""
    try:
        text = str(load_document(project_path).get("project", {}).get("crs", "")).strip()
    except AerotriError:
        return None
    if not text:
        return None
    crs = project_crs(text)
    if not crs.isValid() and not is_local(text):
        try:
            crs = project_crs(text, crs_wkt(text))
        except (AerotriError, ImportError):
            return None
    return crs if crs.isValid() else None


def default_gpkg(project_path: str) -> str:
    """``<project folder>/<project file stem>.gpkg``: the results beside the project, named after it."""
    path = Path(project_path)
    return str(path.with_suffix(".gpkg"))


class _Feedback(QgsFeedback):
    """The GeoPackage writer's feedback: cancelled with the task, progress into the task's share."""

    def __init__(self, task: TriangulationTask) -> None:
        super().__init__()
        self.task = task


class TriangulationTask(QgsTask):
    """Runs the core on a worker thread, writes its outputs into ``out_dir`` and its layers into a
    staged GeoPackage; ``finished()`` (GUI thread) hands the task to ``on_finished``, which makes
    the layers from the file. ``run()`` never raises: it leaves ``solution`` (success),
    ``cancelled`` or ``error`` (the core's own message) behind.
    """

    stageChanged = pyqtSignal(str)  # noqa: N815 - Qt naming

    def __init__(
        self,
        project_path: str,
        method: str | None,
        out_dir: str | None,
        on_finished: Callable[[TriangulationTask], None] | None = None,
        gpkg_path: str | None = None,
        transform_context: QgsCoordinateTransformContext | None = None,
        crs=None,
    ) -> None:
        super().__init__(tr("aerotri: {project}").format(project=project_path), QgsTask.CanCancel)
        self.project_path = project_path
        self.method = method
        self.out_dir = out_dir
        self.on_finished = on_finished
        self.gpkg_path = gpkg_path or default_gpkg(project_path)
        self.transform_context = QgsCoordinateTransformContext(transform_context) if transform_context is not None \
            else QgsCoordinateTransformContext()
        # the project CRS, made here on the GUI thread: never first on the worker (qgis_io/crs.py)
        self.crs = crs if crs is not None else crs_of_project_file(project_path)
        self.solution = None
        self.project = None
        self.layers = None  # the memory layers the GeoPackage was written from (never added anywhere)
        self.staged_gpkg: Path | None = None
        self.gpkg_names: list[str] = []
        self.written: list = []
        self.error: str | None = None
        self.details: str | None = None  # a traceback, for unexpected errors only
        self.cancelled = False
        self._stage = ""
        self._share = SHARES["solve"]

    # --- progress ---------------------------------------------------------------------------
    def _enter(self, share: str, message: str) -> None:
        self._share = SHARES[share]
        self._progress(0.0, message)

    def _progress(self, fraction: float, message: str | None = None) -> None:
        lo, hi = self._share
        try:
            self.setProgress(lo + (hi - lo) * max(0.0, min(1.0, float(fraction))))
        except (TypeError, ValueError):
            pass
        if message and message != self._stage:
            self._stage = str(message)
            self.stageChanged.emit(self._stage)

    def _check(self) -> None:
        if self.isCanceled():
            raise Cancelled("the run was cancelled")

    # --- stages -----------------------------------------------------------------------------
    def _write_outputs(self, solution) -> list:
        """``write_outputs`` into a private folder on a helper thread, polled for cancel; then the
        files moved into ``out_dir`` by the core's ``commit_outputs`` (one step under the folder's lock;
        the output files of an earlier run that this one does not write are removed)."""
        out = Path(self.out_dir)
        out.mkdir(parents=True, exist_ok=True)
        private = Path(tempfile.mkdtemp(prefix=".aerotri-plugin-", dir=out))
        box: dict = {}
        abandoned = threading.Event()

        def work() -> None:
            try:
                box["written"] = write_outputs(solution, private)
            except BaseException as exc:  # noqa: BLE001 - handed to the task thread
                box["error"] = exc
            finally:
                if abandoned.is_set():
                    shutil.rmtree(private, ignore_errors=True)
                box["done"] = True

        helper = threading.Thread(target=work, name="aerotri-write-outputs", daemon=True)
        helper.start()
        waited = 0.0
        while not helper.join(POLL_S) and helper.is_alive():
            waited += POLL_S
            if self.isCanceled():
                abandoned.set()
                if box.get("done"):
                    shutil.rmtree(private, ignore_errors=True)
                raise Cancelled("the run was cancelled")
            self._progress(min(0.95, waited / (waited + 10.0)))  # moves, never reaches the end
        if "error" in box:
            shutil.rmtree(private, ignore_errors=True)
            raise box["error"]
        self._check_or_discard(private)
        try:  # one solution per folder, under the folder's lock (the core's commit, as the command line's)
            return commit_outputs(private, out)
        finally:
            shutil.rmtree(private, ignore_errors=True)

    def _check_or_discard(self, folder: Path) -> None:
        if self.isCanceled():
            shutil.rmtree(folder, ignore_errors=True)
            raise Cancelled("the run was cancelled")

    def run(self) -> bool:  # worker thread
        writing = False
        try:
            self._enter("solve", tr("read"))
            project = read_project(self.project_path, self.method)
            self._check()
            solution = solve(project, progress=self._progress, cancel=self.isCanceled)
            self._check()
            self._enter("vectors", tr("residual vectors"))
            vectors = residual_vectors(project, solution)
            unused = frozenset(p for p, t in control_types(self.project_path).items() if t == "UNUSED")
            self._check()
            if self.out_dir:
                self._enter("outputs", tr("writing the output files (tables, report)"))
                writing = True
                self.written = self._write_outputs(solution)
                writing = False
            self._enter("gpkg", tr("writing the results GeoPackage {path}").format(path=self.gpkg_path))
            if self.crs is None:
                raise GpkgError(tr("QGIS cannot read the project CRS {crs!r}; no results GeoPackage was written")
                                .format(crs=solution.crs))
            layers = solution_layers(solution, vectors, unused, styled=False, crs=self.crs)
            feedback = _Feedback(self)
            watcher = _CancelRelay(self, feedback)
            try:
                self.staged_gpkg, self.gpkg_names = stage_gpkg(layers.all(), self.gpkg_path, self.transform_context,
                                                               feedback, crs=self.crs)
            finally:
                watcher.stop()
            if self.isCanceled():
                discard_staged(self.staged_gpkg)
                self.staged_gpkg = None
                raise Cancelled("the run was cancelled")
            self._progress(1.0, tr("adding the layers"))
            self.project, self.solution, self.layers = project, solution, layers
            return True
        except (Cancelled, GpkgCancelled):
            self.cancelled = True
        except GpkgError as exc:
            self.error = str(exc)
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
            discard_staged(self.staged_gpkg)
            return
        try:
            self.on_finished(self)
        except Exception:  # noqa: BLE001 - never let an exception escape into QGIS
            QgsMessageLog.logMessage(traceback.format_exc(), "aerotri", Qgis.Critical)
            discard_staged(self.staged_gpkg)


class _CancelRelay:
    """Cancels the GeoPackage writer's feedback as soon as the task is cancelled (a watcher thread:
    the writer runs on the task's thread and only looks at its feedback)."""

    def __init__(self, task: QgsTask, feedback: QgsFeedback) -> None:
        self._stop = threading.Event()

        def watch() -> None:
            while not self._stop.wait(POLL_S):
                if task.isCanceled():
                    feedback.cancel()
                    return

        self._thread = threading.Thread(target=watch, name="aerotri-cancel-relay", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(1.0)
