"""Automatic control: the points ``aerotri measure control`` (``aerotri:control_from_reference``)
matched to a reference — each with its state (in use, or rejected by the core with its reason),
the photos it was measured on, its σ — for a person to accept, reject or move (one click on a
photo). Every call is the core's, as a task: ``georef.read_auto_control``,
``georef.decide_auto_control`` and, for a move, ``measure.record.record_point`` first.

A point a person decided is a person's (``source = manual``): the core no longer lists it as
automatic; the list keeps it below, with the verdict of this session.
"""

from __future__ import annotations

import math

from qgis.PyQt.QtCore import QCoreApplication, Qt
from qgis.PyQt.QtWidgets import (
    QAbstractItemView,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
)

from ..view import Marker
from . import ComparatorPanel

COLUMNS = ("point", "state", "photos", "σ E, N, H (m)", "reason")


def tr(text: str) -> str:
    return QCoreApplication.translate("AutoControlPanel", text)


def _sigma(values) -> str:
    return ", ".join("–" if math.isnan(v) else f"{v:.2f}" for v in values)


class AutoControlPanel(ComparatorPanel):
    KEY = "auto_control"

    def title(self) -> str:
        return tr("4 · Automatic control")

    def __init__(self, dock) -> None:
        super().__init__(dock)
        lay = QVBoxLayout(self)
        lay.setSpacing(4)
        # the actions first: on screen in a dock 400 px wide beside the map, whatever the status says
        self.auto_read_button = QPushButton(tr("Read the automatic control"))
        self.auto_read_button.clicked.connect(lambda: self.read())
        lay.addWidget(self.auto_read_button)
        row = QHBoxLayout()
        self.auto_accept_button = QPushButton(tr("Accept"))
        self.auto_accept_button.clicked.connect(lambda: self.decide(accept=True))
        self.auto_reject_button = QPushButton(tr("Reject"))
        self.auto_reject_button.clicked.connect(lambda: self.decide(accept=False))
        self.auto_move_button = QPushButton(tr("Move (click)"))
        self.auto_move_button.setCheckable(True)
        self.auto_move_button.setToolTip(tr("select one point, then click where it really is on one of the views: "
                                            "its position there is yours and the point is accepted"))
        for b in (self.auto_accept_button, self.auto_reject_button, self.auto_move_button):
            row.addWidget(b)
        lay.addLayout(row)
        self.auto_table = QTableWidget(0, len(COLUMNS))
        self.auto_table.setObjectName("comparatorAutoControl")
        self.auto_table.setHorizontalHeaderLabels([tr(c) for c in COLUMNS])
        self.auto_table.setSelectionBehavior(QAbstractItemView.SelectRows)
        self.auto_table.setSelectionMode(QAbstractItemView.ExtendedSelection)
        self.auto_table.setEditTriggers(QAbstractItemView.NoEditTriggers)
        self.auto_table.verticalHeader().setVisible(False)
        self.auto_table.verticalHeader().setDefaultSectionSize(22)
        self.auto_table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeToContents)
        self.auto_table.horizontalHeader().setStretchLastSection(True)
        self.auto_table.itemSelectionChanged.connect(self._selection_changed)
        self.auto_table.setMinimumHeight(120)
        lay.addWidget(self.auto_table, 1)
        note = QLabel(tr("The control points aerotri measure control (or 'Control points from a reference') "
                         "matched to a reference orthophoto. Select points, then Accept or Reject; Move: click "
                         "where the point really is. Decided points are yours: a later automatic run keeps them."))
        note.setWordWrap(True)
        lay.addWidget(note)
        self.set_idle(False)

    # --- state ------------------------------------------------------------------------
    def summary(self) -> str:
        rows = self.session.auto_rows()
        if not rows:
            return tr("none read (aerotri measure control writes them)")
        pending = [r for r in rows if r.pending]
        return tr("{n} automatic, {u} in use, {r} rejected by the core; {d} decided by you").format(
            n=len(pending), u=sum(r.state == "in use" for r in pending), r=sum(r.state == "rejected" for r in pending),
            d=len(rows) - len(pending))

    def selected(self) -> list[str]:
        """The selected points that are still automatic."""
        rows = sorted({i.row() for i in self.auto_table.selectedIndexes()})
        pending = {r.point for r in self.session.auto_rows() if r.pending}
        out = []
        for row in rows:
            item = self.auto_table.item(row, 0)
            if item is not None and item.text() in pending:
                out.append(item.text())
        return out

    def set_idle(self, idle: bool) -> None:
        opened = self.session.project_path is not None
        chosen = bool(self.selected()) if opened else False
        self.auto_read_button.setEnabled(idle and opened)
        self.auto_accept_button.setEnabled(idle and chosen)
        self.auto_reject_button.setEnabled(idle and chosen)
        self.auto_move_button.setEnabled(idle and len(self.selected()) == 1 if opened else False)
        if not idle:
            self.auto_move_button.setChecked(False)

    def project_opened(self) -> None:
        self.auto_move_button.setChecked(False)
        self.fill()

    def fill(self) -> None:
        rows = self.session.auto_rows()
        self.auto_table.blockSignals(True)
        self.auto_table.setRowCount(len(rows))
        for i, r in enumerate(rows):
            cells = (r.point, tr(r.state), ", ".join(r.photos), _sigma(r.sigma_m), r.reason)
            for j, text in enumerate(cells):
                item = QTableWidgetItem(text)
                if not r.pending:
                    item.setForeground(Qt.darkGray)
                elif r.state == "rejected":
                    item.setForeground(Qt.red)
                self.auto_table.setItem(i, j, item)
        self.auto_table.blockSignals(False)
        self.set_idle(not self.session.busy)

    def _selection_changed(self) -> None:
        self.set_idle(not self.session.busy)
        chosen = self.selected()
        if len(chosen) == 1:
            self.dock.go_to_point(chosen[0])
        self.dock.refresh_markers()

    def markers(self, photo: str) -> list:
        """The selected points on ``photo``: where the core measured them (its rejected positions in grey)."""
        chosen = set(self.selected())
        out = []
        for p in self.session.auto_control:
            if p.point in chosen and photo in p.observations and p.observations[photo].xy_px is not None:
                o = p.observations[photo]
                out.append(Marker(*o.xy_px, "measured" if o.use else "unused", p.point))
        return out

    # --- the core's calls ---------------------------------------------------------------
    def read(self) -> bool:
        """Read the project's automatic control (a task)."""
        project = self.session.project_path
        return self.dock.start_task("auto control", tr("reading the automatic control"), self.session.read_auto,
                                    lambda _p, _c: project, self._read)

    def _read(self, points) -> None:
        self.session.auto_read(points)
        self.fill()
        self.dock.refresh_markers()
        self.dock.refresh_menu()
        self.dock.say(self.summary())

    def decide(self, accept: bool) -> bool:
        """Accept or reject the selected points (a task): the tables written, each kept as a backup."""
        chosen = self.selected()
        if not chosen:
            self.dock.say(tr("Select one or more automatic points first."))
            return False
        holder: dict = {}

        def request(_p, _c):
            holder["request"] = self.session.decide_request(accept=chosen if accept else [],
                                                            reject=[] if accept else chosen)
            return holder["request"]

        what = tr("accepting {points}") if accept else tr("rejecting {points}")
        return self.dock.start_task("auto control", what.format(points=", ".join(chosen)), self.session.decide,
                                    request, lambda result: self._decided(holder["request"], result))

    def clicked(self, photo: str, x: float, y: float) -> bool:
        if not self.auto_move_button.isChecked():
            return False
        self.auto_move_button.setChecked(False)
        chosen = self.selected()
        if len(chosen) != 1:
            self.dock.say(tr("Select the one point to move first."))
            return True
        self.move(chosen[0], photo, x, y)
        return True

    def move(self, point: str, photo: str, x: float, y: float) -> bool:
        """The point's position on ``photo`` is the click (a person's row), the point accepted (a task)."""
        holder: dict = {}

        def request(_p, _c):
            holder["request"] = self.session.move_request(point, photo, (x, y))
            return holder["request"]

        return self.dock.start_task("auto control", tr("moving {point} on {photo}").format(point=point, photo=photo),
                                    self.session.decide, request,
                                    lambda result: self._decided(holder["request"], result))

    def _decided(self, request: dict, result) -> None:
        written = self.session.decided(request, result)
        self.fill()
        self.dock.refresh_markers()
        self.dock.refresh_menu()
        self.dock.say(self.dock.written_text(tr("Automatic control decided"), written))
