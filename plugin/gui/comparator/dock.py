"""The comparator dock: a project's scans in 1–4 linked pixel-space views, the magnifier, and the
tasks of measuring as panels of a ``QgsPanelWidgetStack`` (``panels/``: fiducials, tie points,
control, solve), over a Qt-free session (``session.ComparatorSession``) that holds the project,
the measurements and which task runs.

Layout: docked narrow (below ``WIDE_PX``, e.g. 400 px beside the map) the views are stacked in one
column above the magnifier and the task panels; floated or wide, the views are a grid of two
columns beside them. A view that shows its whole scan stays fitted when the dock is resized or
the number of views changes.

Linking: the views share the zoom (screen px per scan px); "go to point" centres every view on
the point's position on its photo (measured, else predicted). Every edit of the session's
measurements is a step of the undo stack (a click and the matches it produced are one).

Every core call — fiducials, tie points, a point's prediction, a solve — is a ``QgsTask``
(:meth:`ComparatorDock.start_task`); while one runs, *Open project* and the tasks' buttons are
disabled and its result is applied only to the project it was started for. Writes of the tables
(accept the fiducials, save a point, the tie points) keep a backup of each table they replace
and say where. Nothing here computes.
"""

from __future__ import annotations

from qgis.core import QgsApplication
from qgis.gui import QgsDockWidget, QgsPanelWidgetStack
from qgis.PyQt.QtCore import QCoreApplication, QSize, Qt
from qgis.PyQt.QtGui import QKeySequence
from qgis.PyQt.QtWidgets import (
    QAction,
    QBoxLayout,
    QComboBox,
    QFileDialog,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QShortcut,
    QSizePolicy,
    QSpinBox,
    QSplitter,
    QToolBar,
    QUndoStack,
    QVBoxLayout,
    QWidget,
)

from ... import core
from ...core import AerotriError
from ...qgis_io import project_link
from .magnifier import Magnifier
from .panels import PANELS, MenuPanel
from .session import Busy, ComparatorSession
from .tasks import MeasureTask
from .tiles import TileSource
from .view import ScanView

WIDE_PX = 760  # below this width the views are stacked in one column (docked beside the map)
SIDE_PX = 400  # the magnifier and the task panels beside the views when the dock is wide


def tr(text: str) -> str:
    return QCoreApplication.translate("ComparatorDock", text)


def _icon(name: str):
    return QgsApplication.getThemeIcon(name)


class ComparatorDock(QgsDockWidget):
    def __init__(self, iface=None, parent=None, link: project_link.ProjectLink | None = None):
        super().__init__(tr("aerotri comparator"), parent)
        self.setObjectName("aerotriComparatorDock")
        self.iface = iface
        self.link = link
        self.session = ComparatorSession()
        self.sources: dict[str, TileSource] = {}
        self.views: list[ScanView] = []
        self.task: MeasureTask | None = None
        self.undo_stack = QUndoStack(self)
        self._syncing = False
        self._narrow: bool | None = None
        self._build()
        if link is not None:
            link.changed.connect(self._link_changed)

    # --- layout ------------------------------------------------------------------------
    def _build(self) -> None:
        body = QWidget()
        outer = QVBoxLayout(body)
        outer.setContentsMargins(2, 2, 2, 2)
        bar = QToolBar()
        bar.setIconSize(QSize(16, 16))
        self.open_action = QAction(_icon("/mActionFileOpen.svg"), tr("Open project…"), self)
        self.open_action.setObjectName("comparatorOpenProject")
        self.open_action.triggered.connect(self._choose_project)
        bar.addAction(self.open_action)
        bar.addWidget(QLabel(tr(" views ")))
        self.n_views = QSpinBox()
        self.n_views.setRange(1, 4)
        self.n_views.setValue(2)
        self.n_views.valueChanged.connect(self._make_views)
        bar.addWidget(self.n_views)
        self.fit_action = QAction(_icon("/mActionZoomFullExtent.svg"), tr("Fit (F)"), self)
        self.fit_action.setShortcut(QKeySequence("F"))
        self.fit_action.triggered.connect(self.fit_all)
        self.zoom_in_action = QAction(_icon("/mActionZoomIn.svg"), tr("Zoom in (+)"), self)
        self.zoom_in_action.setShortcut(QKeySequence("+"))
        self.zoom_in_action.triggered.connect(lambda: self.zoom_all(1.25))
        self.zoom_out_action = QAction(_icon("/mActionZoomOut.svg"), tr("Zoom out (−)"), self)
        self.zoom_out_action.setShortcut(QKeySequence("-"))
        self.zoom_out_action.triggered.connect(lambda: self.zoom_all(0.8))
        self.undo_action = self.undo_stack.createUndoAction(self, tr("Undo"))
        self.undo_action.setIcon(_icon("/mActionUndo.svg"))
        self.undo_action.setShortcut(QKeySequence.Undo)
        self.redo_action = self.undo_stack.createRedoAction(self, tr("Redo"))
        self.redo_action.setIcon(_icon("/mActionRedo.svg"))
        self.redo_action.setShortcut(QKeySequence.Redo)
        for a in (self.fit_action, self.zoom_in_action, self.zoom_out_action, self.undo_action, self.redo_action):
            bar.addAction(a)
            a.setShortcutContext(Qt.WidgetWithChildrenShortcut)
            self.addAction(a)
        outer.addWidget(bar)

        self.split = QSplitter(Qt.Vertical)
        self.view_area = QWidget()
        self.view_grid = QGridLayout(self.view_area)
        self.view_grid.setContentsMargins(0, 0, 0, 0)
        self.view_grid.setSpacing(2)
        self.split.addWidget(self.view_area)
        self.side = QWidget()
        side = QVBoxLayout(self.side)
        side.setContentsMargins(0, 0, 0, 0)
        top = self.top_row = QBoxLayout(QBoxLayout.LeftToRight)
        self.magnifier = Magnifier()
        top.addWidget(self.magnifier, 0, Qt.AlignTop | Qt.AlignHCenter)
        self.status = QLabel()
        self.status.setObjectName("comparatorStatus")
        self.status.setWordWrap(True)
        self.status.setAlignment(Qt.AlignTop | Qt.AlignLeft)
        self.status.setTextInteractionFlags(Qt.TextSelectableByMouse)
        self.status.setSizePolicy(QSizePolicy.Ignored, QSizePolicy.Preferred)
        # at most as high as the magnifier beside it: a long message (the full paths of written tables and
        # their backups) must not push the task panel off a narrow dock; the whole text is its tooltip
        self.status.setMaximumHeight(132)
        top.addWidget(self.status, 1)
        side.addLayout(top)
        self.stack = QgsPanelWidgetStack()
        self.panels = [cls(self) for cls in PANELS]
        self.menu = MenuPanel(self, self.panels)
        self.stack.setMainPanel(self.menu)
        side.addWidget(self.stack, 1)
        self.progress = QProgressBar()
        self.progress.setRange(0, 100)
        self.cancel_button = QPushButton(tr("Cancel"))
        self.cancel_button.setEnabled(False)
        self.cancel_button.clicked.connect(self.cancel_task)
        row = QHBoxLayout()
        row.addWidget(self.progress)
        row.addWidget(self.cancel_button)
        side.addLayout(row)
        self.split.addWidget(self.side)
        self.split.setStretchFactor(0, 3)
        self.split.setStretchFactor(1, 2)
        outer.addWidget(self.split)
        QShortcut(QKeySequence("G"), body, self.go_to_point, context=Qt.WidgetWithChildrenShortcut)
        self.setWidget(body)
        self._alias_widgets()
        self._set_idle(True)
        self.refresh_menu()

    def _alias_widgets(self) -> None:
        """The panels' widgets by the names the dock had before the panels (tests, scripts)."""
        for panel in self.panels:
            for name, value in vars(panel).items():
                if isinstance(value, QWidget) and name != "dock" and not hasattr(self, name):
                    setattr(self, name, value)

    def panel(self, key: str):
        return next(p for p in self.panels if p.KEY == key)

    def show_panel(self, key: str) -> None:
        """Open a task's panel (the menu stays one back arrow away)."""
        panel = self.panel(key)
        if self.stack.currentPanel() is panel:
            return
        self.stack.acceptAllPanels()
        self.stack.showPanel(panel)

    def refresh_menu(self) -> None:
        self.menu.refresh(self.panels)

    def resizeEvent(self, event):  # noqa: N802 - Qt API name
        super().resizeEvent(event)
        self._relayout()

    def _relayout(self, force: bool = False) -> None:
        narrow = self.width() < WIDE_PX
        if narrow == self._narrow and not force:
            return
        self._narrow = narrow
        self.split.setOrientation(Qt.Vertical if narrow else Qt.Horizontal)
        self.side.setMaximumWidth(16777215 if narrow else SIDE_PX)
        self.magnifier.set_size(132 if narrow else 198)
        # narrow: the magnifier beside the status line; wide: above it
        self.top_row.setDirection(QBoxLayout.LeftToRight if narrow else QBoxLayout.TopToBottom)
        self._place_views()
        total = self.split.height() if narrow else self.split.width()
        if total > 0:
            side = min(int(0.5 * total), 440) if narrow else SIDE_PX  # the panels' tables need room too
            self.split.setSizes([max(total - side, 100), side])

    def _place_views(self) -> None:
        while self.view_grid.count():
            self.view_grid.takeAt(0)
        cols = 1 if self._narrow or len(self.views) < 2 else 2
        for i, v in enumerate(self.views):
            self.view_grid.addWidget(v.parentWidget(), i // cols, i % cols)

    def _set_idle(self, idle: bool) -> None:
        self.open_action.setEnabled(idle)  # issue 29: never another project while a task runs
        self.cancel_button.setEnabled(not idle)
        for panel in self.panels:
            panel.set_idle(idle)

    def say(self, text: str) -> None:
        self.status.setText(text)
        self.status.setToolTip(text)

    _say = say

    # --- project and views -------------------------------------------------------------
    def _choose_project(self) -> None:
        start = self.session.project_path or (self.link.path() if self.link is not None else "") or ""
        path, _ = QFileDialog.getOpenFileName(self, tr("aerotri project"), start, tr("Project (*.toml)"))
        if path:
            self.open_project(path)

    def _link_changed(self, path: str) -> None:
        """The QGIS project's aerotri project changed (another one opened elsewhere, a QGIS project
        read): follow it when idle and visible."""
        if path and path != self.session.project_path and self.task is None and self.isVisible():
            self.open_project(path)

    def open_project(self, path: str) -> bool:
        """Open the project's scans; False (and the core's message as it is) when they cannot be
        read, or when a task runs."""
        if self.session.busy:
            self.say(tr("{task} is running: cancel it before opening another project.").format(
                task=self.session.ticket.kind))
            return False
        try:
            self.session.open(path)
            sources = {p: TileSource(self.session.scans.image_path(p), tr("scan of photo {p}").format(p=p))
                       for p in self.session.photos}
        except (AerotriError, Busy) as exc:
            self.say(str(exc))
            return False
        self.close_sources()
        self.sources = sources
        self.undo_stack.clear()
        for panel in self.panels:
            panel.project_opened()
        self._make_views()
        if self.link is not None:
            self.link.set_path(self.session.project_path)
        self._set_idle(True)
        self.refresh_menu()
        self.say(tr("{n} photos: {photos}").format(n=len(self.session.photos), photos=", ".join(self.session.photos)))
        return True

    @property
    def project_path(self) -> str | None:
        return self.session.project_path

    @property
    def photos(self) -> list[str]:
        return self.session.photos

    @property
    def observations(self):
        return self.session.observations

    @property
    def predictions(self):
        return self.session.predictions

    @property
    def fiducial_result(self):
        return self.session.fiducial_result

    @property
    def solution(self):
        return self.session.solution

    @property
    def residual_markers(self):
        return self.panel("solution").residual_markers

    @property
    def solved_block(self):
        """The last solve in memory (the core's ``RunFolder``), from which clicks are predicted."""
        return self.session.solved_block

    @property
    def reclick_mark(self):
        return self.panel("fiducials").reclick_mark

    def _make_views(self) -> None:
        for v in self.views:
            box = v.parentWidget()
            box.hide()
            box.deleteLater()
        self.views = []
        while self.view_grid.count():
            self.view_grid.takeAt(0)
        photos = self.session.photos
        if not photos:
            return
        for i in range(min(self.n_views.value(), len(photos))):
            box = QWidget(self.view_area)
            lay = QVBoxLayout(box)
            lay.setContentsMargins(1, 1, 1, 1)
            lay.setSpacing(1)
            combo = QComboBox()
            for p in photos:
                combo.addItem(p, p)
            combo.setCurrentIndex(i)
            view = self._new_view(photos[i])
            combo.currentIndexChanged.connect(lambda _i, c=combo, k=i: self.set_view_photo(k, c.currentData()))
            lay.addWidget(combo)
            lay.addWidget(view, 1)
            self.views.append(view)
        self._relayout(force=True)
        self.refresh_markers()
        self.fit_all()

    def _new_view(self, photo: str) -> ScanView:
        view = ScanView(photo, self.sources[photo])
        view.clicked.connect(self._clicked)
        view.hovered.connect(self._hovered)
        view.zoomChanged.connect(self._zoom_linked)
        view.vector_scale = self.session.exaggeration or 1.0
        return view

    def set_view_photo(self, index: int, photo: str) -> None:
        old = self.views[index]
        view = self._new_view(photo)
        old.parentWidget().layout().replaceWidget(old, view)
        old.deleteLater()
        self.views[index] = view
        self.refresh_markers()
        if old.fitted:
            view.fit(emit=False)
        else:
            view.set_zoom(self.views[0].zoom() if index else old.zoom(), emit=False)

    def view_of(self, photo: str) -> ScanView | None:
        return next((v for v in self.views if v.photo == photo), None)

    def fit_all(self) -> None:
        self._syncing = True
        for v in self.views:
            v.fit(emit=False)
        self._syncing = False

    def zoom_all(self, factor: float) -> None:
        if self.views:
            self.views[0].set_zoom(self.views[0].zoom() * factor)

    def _zoom_linked(self, zoom: float) -> None:
        if self._syncing:
            return
        self._syncing = True
        for v in self.views:
            v.set_zoom(zoom, emit=False)
        self._syncing = False

    def centre_view(self, photo: str, x: float, y: float, zoom: float | None = None) -> None:
        v = self.view_of(photo)
        if v is not None:
            if zoom is not None:
                v.set_zoom(zoom, emit=False)
            v.centre_on(x, y)

    def go_to_point(self, point: str | None = None, zoom: float | None = None) -> None:
        """Centre every view on the point (measured in the session, else in the table, else predicted)."""
        point = point or self.panel("control").point_edit.text().strip()
        if zoom is not None:
            self._zoom_linked(zoom)
        table = {r["photo"]: (float(r["x"]), float(r["y"])) for r in self.session.image_rows
                 if r.get("point") == point}
        for v in self.views:
            xy = (self.session.observations.get(point, {}).get(v.photo) or table.get(v.photo)
                  or self.session.predictions.get(point, {}).get(v.photo))
            if xy is not None:
                v.centre_on(*xy)

    def _hovered(self, photo: str, x: float, y: float) -> None:
        self.magnifier.show_at(photo, self.sources[photo], x, y)

    def refresh_markers(self) -> None:
        for v in self.views:
            v.markers = [m for panel in self.panels for m in panel.markers(v.photo)]
            v.viewport().update()

    def close_sources(self) -> None:
        for s in self.sources.values():
            s.close()
        self.sources = {}

    # --- clicks ------------------------------------------------------------------------
    def _clicked(self, photo: str, x: float, y: float) -> None:
        for panel in self.panels:
            if panel.clicked(photo, x, y):
                return

    def measure_at(self, photo: str, x: float, y: float) -> None:
        self.panel("control").measure_at(photo, x, y)

    # --- the core, off the GUI thread ---------------------------------------------------
    @staticmethod
    def core_measure():
        return core.measure_api()

    @staticmethod
    def natural(text: str):
        return core.natural_key(text)

    def start_task(self, kind: str, description: str, call, make_request, on_result, on_end=None) -> bool:
        """Run ``call(make_request(progress, cancel))`` as a task for the project open now; then
        ``on_result(result)`` if it is still that project's (GUI thread) and ``on_end(task)``.
        False (and a message) when another task runs."""
        try:
            ticket = self.session.begin(kind)
        except Busy as exc:
            self.say(tr("{task} is running: wait or cancel it.").format(task=str(exc)))
            return False
        try:
            task = MeasureTask(description, call, make_request, ticket)
        except AerotriError as exc:  # a request the core refuses at once (the core's message)
            self.session.finish(ticket)
            self.say(str(exc))
            return False
        task.on_result, task.on_end = on_result, on_end
        self.task = task
        task.progressChanged.connect(lambda v: self.progress.setValue(int(v)))
        task.message.connect(self.say)
        task.done.connect(self._task_done)
        self.progress.setValue(0)
        self._set_idle(False)
        QgsApplication.taskManager().addTask(task)
        return True

    def cancel_task(self) -> None:
        if self.task is not None:
            self.task.cancel()

    def _task_done(self, task: MeasureTask) -> None:
        if task is self.task:
            self.task = None
        current = self.session.finish(task.ticket)
        if task.cancelled or task.error:  # a bar left at the step where it stopped reads as work still going on
            self.progress.setValue(0)
        if task.cancelled:
            self.say(tr("{what}: cancelled, nothing written.").format(what=task.description()))
        elif task.error:
            self.say(task.error)
        elif not current:
            self.say(tr("{what}: the result belongs to a project no longer open; dropped.").format(
                what=task.description()))
        elif task.on_result is not None:
            task.on_result(task.result)
        if task.on_end is not None:
            task.on_end(task)
        self._set_idle(True)
        self.refresh_markers()
        self.refresh_menu()

    # --- what the panels share ------------------------------------------------------------
    @staticmethod
    def written(path, backups) -> object:
        from pathlib import Path

        from .session import Written

        return Written([Path(path)] if path else [], list(backups or []))

    @staticmethod
    def written_text(what: str, written) -> str:
        """"what: file, …; backup of the replaced table: file.bak-…" (the full paths)."""
        text = tr("{what}: {files}").format(what=what, files=", ".join(str(p) for p in written.written))
        if written.backups:
            text += "\n" + tr("backup of the replaced table(s): {files}").format(
                files=", ".join(str(p) for p in written.backups))
        return text

    def stored_exaggeration(self) -> float | None:
        if self.link is None or self.link.path() != self.session.project_path:
            return None
        return project_link.exaggeration(self.link.project)

    def store_exaggeration(self, value: float | None) -> None:
        if self.link is not None and self.link.path() == self.session.project_path:
            project_link.set_exaggeration(value, self.link.project)

    # --- what the tests and the menu of the plugin call ---------------------------------
    def detect_fiducials(self, template=None) -> bool:
        return self.panel("fiducials").detect(template)

    def accept_fiducials(self) -> bool:
        return self.panel("fiducials").accept()

    def start_reclick(self) -> None:
        self.panel("fiducials").start_reclick()

    def match_ties(self) -> bool:
        return self.panel("ties").match()

    def ground_from_layer(self) -> bool:
        return self.panel("control").ground_from_layer()

    def height_from_dem(self) -> bool:
        return self.panel("control").height_from_dem()

    def save_point(self) -> bool:
        return self.panel("control").save_point()

    def solve_project(self) -> bool:
        return self.panel("solution").solve()

    def show_solution(self, solution) -> None:
        self.panel("solution").show_solution(solution)

    def closeEvent(self, event):  # noqa: N802 - Qt API name
        self.cancel_task()
        super().closeEvent(event)

    def shutdown(self) -> None:
        """Plugin unload: cancel a task, close the scans."""
        self.cancel_task()
        if self.link is not None:
            try:
                self.link.changed.disconnect(self._link_changed)
            except (TypeError, RuntimeError):
                pass
        self.close_sources()
