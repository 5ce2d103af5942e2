"""Solve: the method, the core's run of the project (a task), then σ0, redundancy and the check
points' RMSE, every observation's residual drawn on the views at a fixed exaggeration, and a
table of residuals and w-tests sorted by number."""

from __future__ import annotations

import math

from qgis.PyQt.QtCore import QCoreApplication, Qt
from qgis.PyQt.QtWidgets import (
    QAbstractItemView,
    QComboBox,
    QDoubleSpinBox,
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


def tr(text: str) -> str:
    return QCoreApplication.translate("SolutionPanel", text)


def _fmt(value: float, digits: int = 2) -> str:
    return "–" if value is None or math.isnan(value) else f"{value:.{digits}f}"


class NumberItem(QTableWidgetItem):
    """A cell sorted by its number (NaN last), shown with a few decimals (issue 27, defect 5: the
    table sorted "-0.02, -0.03, -0.07…" as text)."""

    def __init__(self, value: float, digits: int = 2) -> None:
        super().__init__(_fmt(value, digits))
        self.value = value
        self.setTextAlignment(int(Qt.AlignRight | Qt.AlignVCenter))

    def __lt__(self, other) -> bool:
        if not isinstance(other, NumberItem):
            return super().__lt__(other)
        a, b = self.value, other.value
        if math.isnan(a) or math.isnan(b):
            return not math.isnan(a) and math.isnan(b)
        return a < b


class TextItem(QTableWidgetItem):
    """An id cell sorted naturally ("998" before "1002")."""

    def __init__(self, text: str, key) -> None:
        super().__init__(text)
        self.key = key

    def __lt__(self, other) -> bool:
        if isinstance(other, TextItem):
            return self.key < other.key
        return super().__lt__(other)


COLUMNS = ["photo", "point", "|v| px", "vx", "vy", "|w|", "flag"]


class SolutionPanel(ComparatorPanel):
    KEY = "solution"
    METHODS = [(None, "as in the project"), ("strip", "strip"), ("bundle", "bundle")]

    def title(self) -> str:
        return tr("5 · Solve")

    def __init__(self, dock) -> None:
        super().__init__(dock)
        lay = QVBoxLayout(self)
        lay.setSpacing(4)
        row = QHBoxLayout()  # one row: the residual table needs the height of a dock beside the map
        self.method_combo = QComboBox()
        self.method_combo.setToolTip(tr("the method of this solve (the project's [project] method unless chosen)"))
        for key, label in self.METHODS:
            self.method_combo.addItem(tr(label), key)
        self.exaggeration = QDoubleSpinBox()
        self.exaggeration.setRange(0.0, 1e10)
        self.exaggeration.setDecimals(0)
        self.exaggeration.setPrefix("× ")
        self.exaggeration.setSpecialValueText(tr("× at the first solve"))
        self.exaggeration.setToolTip(tr("residual vectors on the views are drawn this many times longer; kept "
                                        "for every solve of the project, so two solves compare by eye"))
        self.exaggeration.valueChanged.connect(self._exaggeration_changed)
        self.solve_button = QPushButton(tr("Solve"))
        self.solve_button.setToolTip(tr("solve the project (the core's run, in the background)"))
        self.solve_button.clicked.connect(self.solve)
        row.addWidget(self.method_combo, 2)
        row.addWidget(self.exaggeration, 2)
        row.addWidget(self.solve_button, 1)
        lay.addLayout(row)
        self.summary_label = QLabel()
        self.summary_label.setObjectName("solutionSummary")
        self.summary_label.setWordWrap(True)
        self.summary_label.setTextInteractionFlags(Qt.TextSelectableByMouse)
        lay.addWidget(self.summary_label)
        self.points_table = QTableWidget(0, len(COLUMNS))
        self.points_table.setHorizontalHeaderLabels([tr(c) for c in COLUMNS])
        header = self.points_table.horizontalHeader()
        header.setMinimumSectionSize(24)
        header.setSectionResizeMode(QHeaderView.Stretch)  # every column on screen, docked or floated
        self.points_table.verticalHeader().setVisible(False)
        self.points_table.setEditTriggers(QAbstractItemView.NoEditTriggers)
        self.points_table.setSelectionBehavior(QAbstractItemView.SelectRows)
        self.points_table.setSortingEnabled(True)
        self.points_table.setToolTip(tr("v: measured − reprojected (scan px); |w|: the larger w-test of x and y "
                                        "(the bundle's); double-click a row to go to the point"))
        self.points_table.cellDoubleClicked.connect(
            lambda row, _c: self.dock.go_to_point(self.points_table.item(row, 1).text()))
        lay.addWidget(self.points_table, 1)
        self.residual_markers: dict[str, list[Marker]] = {}
        self.set_idle(False)

    # --- state ------------------------------------------------------------------------
    def summary(self) -> str:
        s = self.session.summary
        if s is None:
            return tr("not solved in this session")
        return self.summary_text()

    def summary_text(self) -> str:
        s = self.session.summary
        rmse = ", ".join(_fmt(v, 3) for v in s.check_rmse_m)
        text = tr("{method}: σ0 {sigma0}, redundancy {r}; {n} check points, RMSE E, N, H {rmse} m; {f} of {o} "
                  "observations flagged").format(method=s.method, sigma0=_fmt(s.sigma0, 3), r=s.redundancy,
                                                  n=s.check_n, rmse=rmse, f=s.flagged, o=s.observations)
        if not s.w_tests:
            text += "\n" + tr("The strip method computes no w-tests (–): solve with the bundle to test each "
                              "observation.")
        return text

    def set_idle(self, idle: bool) -> None:
        self.solve_button.setEnabled(idle and self.session.project_path is not None)

    def project_opened(self) -> None:
        self.residual_markers = {}
        self.points_table.setRowCount(0)
        self.summary_label.setText("")
        stored = self.dock.stored_exaggeration()
        self.session.exaggeration = stored
        self._show_exaggeration()

    def markers(self, photo: str) -> list:
        return self.residual_markers.get(photo, [])

    def _show_exaggeration(self) -> None:
        self.exaggeration.blockSignals(True)
        self.exaggeration.setValue(self.session.exaggeration or 0.0)
        self.exaggeration.blockSignals(False)
        for v in self.dock.views:
            v.vector_scale = self.session.exaggeration or 1.0
            v.viewport().update()

    def _exaggeration_changed(self, value: float) -> None:
        self.session.exaggeration = value or None
        self.dock.store_exaggeration(self.session.exaggeration)
        self._show_exaggeration()

    # --- solving ------------------------------------------------------------------------
    def solve(self) -> bool:
        method = self.method_combo.currentData()
        return self.dock.start_task(
            "solve", tr("solve"), self.session.solve,
            lambda progress, cancel: self.session.solve_request(method, progress, cancel), self.show_solution)

    def show_solution(self, result) -> None:
        """Each view: every observation's measured position, its reprojected one (measured −
        residual, the residual being measured − predicted in scan px) and the residual vector,
        flagged ones in red; the table; σ0, redundancy, check RMSE."""
        solution, block = result if isinstance(result, tuple) else (result, None)
        self.session.solved(solution, block)
        self.dock.store_exaggeration(self.session.exaggeration)
        self._show_exaggeration()
        self.residual_markers = {}
        rows = self.session.residuals
        table = self.points_table
        table.setSortingEnabled(False)
        table.setRowCount(len(rows))
        for i, r in enumerate(rows):
            if r.measured_px is not None:
                self.residual_markers.setdefault(r.photo, []).extend([
                    Marker(*r.measured_px, "flagged" if r.flagged else "measured", r.point, (-r.vx_px, -r.vy_px)),
                    Marker(*r.reprojected_px, "reprojected")])
            cells = [TextItem(r.photo, self.dock.natural(r.photo)), TextItem(r.point, self.dock.natural(r.point)),
                     NumberItem(r.v_px, 3), NumberItem(r.vx_px, 3), NumberItem(r.vy_px, 3), NumberItem(r.w_max),
                     QTableWidgetItem(tr("yes") if r.flagged else "")]
            for c, item in enumerate(cells):
                if r.flagged:
                    item.setForeground(Qt.red)
                table.setItem(i, c, item)
        table.setSortingEnabled(True)
        table.sortItems(2, Qt.DescendingOrder)  # the largest residual on top
        self.summary_label.setText(self.summary_text())
        self.dock.refresh_markers()
        self.dock.say(tr("Solved: {n} observations, {f} flagged; residual vectors × {k:g}.").format(
            n=len(rows), f=self.session.summary.flagged, k=self.session.exaggeration or 1))
        self.dock.show_panel(self.KEY)
