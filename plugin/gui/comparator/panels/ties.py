"""Tie points: matched on the scans (a task) and added to the image-point table, whose earlier
version is kept as a backup."""

from __future__ import annotations

from qgis.PyQt.QtCore import QCoreApplication
from qgis.PyQt.QtWidgets import QFormLayout, QLabel, QPushButton, QSpinBox, QVBoxLayout

from ..session import discard_backups
from ..view import Marker
from . import ComparatorPanel


def tr(text: str) -> str:
    return QCoreApplication.translate("TiesPanel", text)


class TiesPanel(ComparatorPanel):
    KEY = "ties"

    def title(self) -> str:
        return tr("2 · Tie points")

    def __init__(self, dock) -> None:
        super().__init__(dock)
        lay = QVBoxLayout(self)
        form = QFormLayout()
        self.per_model = QSpinBox()
        default = self.session.choices["per_model"]
        self.per_model.setRange(default, 60)
        self.per_model.setValue(default)
        form.addRow(tr("Points per model"), self.per_model)
        lay.addLayout(form)
        note = QLabel(tr("Automatic tie points (source = auto) are added to the image points; rows a person "
                         "measured are kept. Film photos need their fiducials first."))
        note.setWordWrap(True)
        lay.addWidget(note)
        self.match_button = QPushButton(tr("Match tie points"))
        self.match_button.clicked.connect(self.match)
        lay.addWidget(self.match_button)
        lay.addStretch(1)
        self.markers_by_photo: dict[str, list[Marker]] = {}
        self.set_idle(False)

    def summary(self) -> str:
        result = self.session.tie_result
        if result is None:
            auto = {r["point"] for r in self.session.image_rows if r.get("source") == "auto"}
            return tr("{n} automatic tie points in the table").format(n=len(auto)) if auto else \
                tr("not matched yet")
        low = min(result.per_model.values(), default=0)
        return tr("{n} tie points matched, at least {k} per model").format(n=len(result.points), k=low)

    def set_idle(self, idle: bool) -> None:
        self.match_button.setEnabled(idle and self.session.project_path is not None)

    def project_opened(self) -> None:
        self.markers_by_photo = {}

    def solved(self) -> None:
        self.markers_by_photo = {}  # every observation is drawn with its residual now

    def markers(self, photo: str) -> list:
        return self.markers_by_photo.get(photo, [])

    def match(self) -> bool:
        backups = self.session.backup_image_points()

        def ended(task) -> None:
            if task.cancelled or task.error:
                discard_backups(backups)  # the table was not replaced

        def found(result) -> None:
            self.session.ties_found(result)
            self.markers_by_photo = {}
            for tp in result.points:
                for photo, xy in tp.xy_px.items():
                    self.markers_by_photo.setdefault(photo, []).append(
                        Marker(float(xy[0]), float(xy[1]), "refined", tp.point))
            self.dock.say(self.dock.written_text(
                tr("{n} tie points written").format(n=len(result.points)),
                self.dock.written(result.table_path, backups)))

        started = self.dock.start_task("ties", tr("tie points"), self.dock.core_measure().match_tie_points,
                                       lambda progress, cancel: self.session.tie_request(
                                           self.per_model.value(), progress, cancel), found, ended)
        if not started:
            discard_backups(backups)
        return started
