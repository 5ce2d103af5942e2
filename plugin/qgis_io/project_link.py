"""One aerotri project per QGIS project: which project file the dock, the dialog and every aerotri
Processing dialog work on, remembered in the QGIS project file.

Opened once — in the comparator dock, the dialog (open, assemble, run) or as a Processing
algorithm's ``PROJECT`` — the absolute path is written into the QGIS project (``writeEntry`` in
the scope ``aerotri``), so saving the QGIS project keeps it and reopening it brings it back:
the dialog's project field, the dock and the Processing dialogs are filled with it. The last run
folder (``OUTPUT_FOLDER`` of a run, the dialog's output folder) is remembered the same way for
``aerotri:orthorectify``'s ``SOLUTION``.

:class:`ProjectLink` is the one object of the plugin that says when it changes (``changed``),
including when a QGIS project is read or cleared. The functions read and write the entries
directly (the Processing algorithms, which have no plugin object, use them on the GUI thread).
"""

from __future__ import annotations

import os

from qgis.core import QgsProject
from qgis.PyQt.QtCore import QObject, pyqtSignal

SCOPE = "aerotri"
PROJECT_KEY = "/project"
RUN_KEY = "/run_folder"
EXAGGERATION_KEY = "/comparator/exaggeration"


def _resolved(project: QgsProject, key: str) -> str | None:
    value, ok = project.readEntry(SCOPE, key, "")
    return value if ok and value else None


def _store(project: QgsProject, key: str, path: str | None) -> bool:
    """Write ``path`` under ``key``; True when it changed."""
    old = _resolved(project, key)
    new = os.path.abspath(path) if path else None
    if (old and os.path.abspath(old)) == new:
        return False
    if new is None:
        project.removeEntry(SCOPE, key)
    else:
        project.writeEntry(SCOPE, key, new)
    return True


def current_project(project: QgsProject | None = None) -> str | None:
    """The aerotri project file of the QGIS project (absolute), or None."""
    return _resolved(project or QgsProject.instance(), PROJECT_KEY)


def run_folder(project: QgsProject | None = None) -> str | None:
    """The last run folder of the QGIS project's aerotri project (absolute), or None."""
    return _resolved(project or QgsProject.instance(), RUN_KEY)


def set_current_project(path: str | None, project: QgsProject | None = None) -> bool:
    """Remember ``path`` as the QGIS project's aerotri project; True when it changed (then the run
    folder of the earlier one is forgotten)."""
    project = project or QgsProject.instance()
    changed = _store(project, PROJECT_KEY, path)
    if changed:
        _store(project, RUN_KEY, None)
        project.removeEntry(SCOPE, EXAGGERATION_KEY)
        for link in list(ProjectLink.instances):
            if link.project is project:
                link.changed.emit(current_project(project) or "")
    return changed


def set_run_folder(path: str | None, project: QgsProject | None = None) -> bool:
    return _store(project or QgsProject.instance(), RUN_KEY, path)


def exaggeration(project: QgsProject | None = None) -> float | None:
    """The comparator's residual exaggeration chosen for the aerotri project, or None."""
    value, ok = (project or QgsProject.instance()).readDoubleEntry(SCOPE, EXAGGERATION_KEY, 0.0)
    return float(value) if ok and value > 0 else None


def set_exaggeration(value: float | None, project: QgsProject | None = None) -> None:
    project = project or QgsProject.instance()
    if value and value > 0:
        project.writeEntryDouble(SCOPE, EXAGGERATION_KEY, float(value))
    else:
        project.removeEntry(SCOPE, EXAGGERATION_KEY)


def _on_gui_thread() -> bool:
    from qgis.PyQt.QtCore import QCoreApplication, QThread

    app = QCoreApplication.instance()
    return app is not None and QThread.currentThread() == app.thread()


def current_project_here() -> str | None:
    """:func:`current_project` of the open QGIS project, read only on the GUI thread (a Processing
    dialog being made); None elsewhere (``qgis_process``, a worker thread)."""
    return current_project() if _on_gui_thread() else None


def run_folder_here() -> str | None:
    """:func:`run_folder`, read only on the GUI thread (see :func:`current_project_here`)."""
    return run_folder() if _on_gui_thread() else None


def remember_here(project, path: str | None, folder: str | None = None) -> None:
    """A Processing run's project (and run folder) as the QGIS project's aerotri project, on the
    GUI thread only (``postProcessAlgorithm``)."""
    if project is None or not path or not _on_gui_thread():
        return
    set_current_project(path, project)
    if folder:
        set_run_folder(folder, project)


class ProjectLink(QObject):
    """The QGIS project's aerotri project for the plugin's widgets: ``changed(path)`` ("" for none)
    when it is set to another file, or when a QGIS project is read or cleared."""

    changed = pyqtSignal(str)
    instances: list[ProjectLink] = []  # told of a change made through the functions (a Processing run)

    def __init__(self, project: QgsProject | None = None, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.project = project or QgsProject.instance()
        ProjectLink.instances.append(self)
        self.project.readProject.connect(self._reread)
        self.project.cleared.connect(self._reread)

    def path(self) -> str | None:
        return current_project(self.project)

    def run_folder(self) -> str | None:
        return run_folder(self.project)

    def set_path(self, path: str | None) -> None:
        set_current_project(path, self.project)  # emits changed when it changed

    def set_run_folder(self, path: str | None) -> None:
        set_run_folder(path, self.project)

    def _reread(self, *_args) -> None:
        self.changed.emit(self.path() or "")

    def disconnect_project(self) -> None:
        """Stop listening to the QGIS project (plugin unload)."""
        if self in ProjectLink.instances:
            ProjectLink.instances.remove(self)
        for signal in (self.project.readProject, self.project.cleared):
            try:
                signal.disconnect(self._reread)
            except (TypeError, RuntimeError):
                pass
