"""Fiducials: detect the marks of every film scan (a task), check them as crops, accept (the table
written, the old one kept as a backup), or click one mark: the core learns the template of that
mark's kind from the click (``measure.learn_from_click``, shown here) and detects every scan's
marks with it (``FiducialRequest.template_from``, docs/format.md §10), both in one task."""

from __future__ import annotations

import math

from qgis.PyQt.QtCore import QCoreApplication, QSize, Qt
from qgis.PyQt.QtGui import QIcon, QImage, QPixmap
from qgis.PyQt.QtWidgets import (
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QPushButton,
    QVBoxLayout,
)

from ....core import AerotriError
from ..view import Marker
from . import ComparatorPanel

CROP_PX = 48  # a gallery crop, scan px
TEMPLATE_PX = 64  # the learned template as the panel shows it


def template_label(value) -> str:
    """The combo's text of one of the core's template choices (``measure_choices()["templates"]``)."""
    if value is None:
        return tr("automatic")
    if value == "learn":
        return tr("learned")
    return str(value)


def template_pixmap(image, side_px: int = TEMPLATE_PX) -> QPixmap:
    """A template's grey image (the core's ``MarkTemplate.image()``) stretched to 0–255, scaled up."""
    import numpy as np

    a = np.asarray(image, dtype=float)
    finite = np.isfinite(a)
    lo, hi = (float(a[finite].min()), float(a[finite].max())) if finite.any() else (0.0, 1.0)
    grey = np.where(finite, (a - lo) / (hi - lo or 1.0) * 255.0, 0.0).astype(np.uint8)
    grey = np.ascontiguousarray(grey)
    img = QImage(grey.data, grey.shape[1], grey.shape[0], grey.strides[0], QImage.Format_Grayscale8).copy()
    return QPixmap.fromImage(img).scaled(side_px, side_px, Qt.KeepAspectRatio, Qt.FastTransformation)


def tr(text: str) -> str:
    return QCoreApplication.translate("FiducialsPanel", text)


def _residual_um(mark) -> float:
    return math.hypot(float(mark.residual_um[0]), float(mark.residual_um[1]))


class FiducialsPanel(ComparatorPanel):
    KEY = "fiducials"

    def title(self) -> str:
        return tr("1 · Fiducials")

    def __init__(self, dock) -> None:
        super().__init__(dock)
        choices = self.session.choices
        lay = QVBoxLayout(self)
        form = QFormLayout()
        form.setFieldGrowthPolicy(QFormLayout.AllNonFixedFieldsGrow)
        self.template_combo = QComboBox()
        for value in choices["templates"]:  # the core's default (None) first
            self.template_combo.addItem(template_label(value), value)
        self.template_combo.setToolTip(tr("automatic (the core's default): the marks as the project describes them "
                                          "([camera.fiducial_mark]), else learned from the scans; or one of the drawn "
                                          "shapes with the mark size below; or click one mark (Learn from a click)"))
        form.addRow(tr("Template"), self.template_combo)
        self.mark_size = QDoubleSpinBox()
        self.mark_size.setRange(0.1, 30.0)
        self.mark_size.setDecimals(2)
        self.mark_size.setSuffix(" mm")
        self.mark_size.setValue(choices["mark_size_mm"])
        self.mark_size.setToolTip(tr("the size of the mark on the film (the camera's certificate)"))
        form.addRow(tr("Mark size"), self.mark_size)
        self.threshold = QDoubleSpinBox()
        self.threshold.setRange(0.1, 1000.0)
        self.threshold.setDecimals(1)
        self.threshold.setSuffix(" µm")
        self.threshold.setValue(choices["threshold_um"])
        self.threshold.valueChanged.connect(self._threshold_changed)
        form.addRow(tr("Flag above"), self.threshold)
        lay.addLayout(form)
        # the actions first: on screen in a dock 400 px wide beside the map
        actions = QHBoxLayout()
        self.detect_button = QPushButton(tr("Detect fiducials"))
        self.detect_button.clicked.connect(lambda: self.detect())
        self.accept_button = QPushButton(tr("Accept and write"))
        self.accept_button.clicked.connect(self.accept)
        actions.addWidget(self.detect_button, 1)
        actions.addWidget(self.accept_button, 1)
        lay.addLayout(actions)
        click = QHBoxLayout()
        self.reclick_button = QPushButton(tr("Learn from a click"))
        self.reclick_button.setObjectName("comparatorLearnFromClick")
        self.reclick_button.setToolTip(tr("then click the centre of that mark on its view: the core learns the "
                                          "template of its kind there and detects every scan's marks with it"))
        self.reclick_button.clicked.connect(self.start_reclick)
        self.mark_combo = QComboBox()
        self.mark_combo.setToolTip(tr("the mark you will click (a selected crop gives its own)"))
        click.addWidget(self.reclick_button, 1)
        click.addWidget(QLabel(tr("on mark")))
        click.addWidget(self.mark_combo)
        lay.addLayout(click)
        learned = QHBoxLayout()
        self.template_image = QLabel()
        self.template_image.setObjectName("comparatorLearnedTemplate")
        self.template_image.setFixedSize(TEMPLATE_PX, TEMPLATE_PX)
        self.template_image.setVisible(False)
        self.template_text = QLabel()
        self.template_text.setWordWrap(True)
        self.template_text.setVisible(False)
        learned.addWidget(self.template_image)
        learned.addWidget(self.template_text, 1)
        lay.addLayout(learned)
        self.gallery = QListWidget()
        self.gallery.setViewMode(QListWidget.IconMode)
        self.gallery.setIconSize(QSize(48, 48))
        self.gallery.setGridSize(QSize(62, 70))
        self.gallery.setResizeMode(QListWidget.Adjust)
        self.gallery.setMinimumHeight(150)
        self.gallery.itemDoubleClicked.connect(self.go_to)
        lay.addWidget(self.gallery, 1)
        self.explain = QLabel(tr(
            "Red crops are warnings only: the mark's residual of the interior-orientation fit exceeds the "
            "threshold above (µm on the film). The solve's own gate is [adjustment] interior_tolerance_um "
            "(30 µm by default). Check a red crop; re-click it if the mark was missed."))
        self.explain.setWordWrap(True)
        self.explain.setObjectName("fiducialsExplain")
        lay.addWidget(self.explain)
        self.reclick_mark: tuple[str, str] | None = None
        self.set_idle(False)

    # --- state ------------------------------------------------------------------------
    def summary(self) -> str:
        result = self.session.fiducial_result
        if result is None:
            return tr("not detected in this session")
        n = sum(len(p.marks) for p in result.photos)
        return tr("{n} marks on {p} photos, {f} flagged (> {t:g} µm)").format(
            n=n, p=len(result.photos), f=len(result.flagged), t=self.session.threshold_um)

    def set_idle(self, idle: bool) -> None:
        has = self.session.fiducial_result is not None
        opened = self.session.project_path is not None
        self.detect_button.setEnabled(idle and opened)
        self.accept_button.setEnabled(idle and has)
        self.reclick_button.setEnabled(idle and opened and self.mark_combo.count() > 0)

    def project_opened(self) -> None:
        self.gallery.clear()
        self.reclick_mark = None
        self.template_image.clear()
        self.template_text.clear()
        self.template_image.setVisible(False)
        self.template_text.setVisible(False)
        self.mark_combo.clear()
        photos = self.session.photos
        for mark in self.session.marks_of(photos[0]) if photos else []:
            self.mark_combo.addItem(mark, mark)

    def markers(self, photo: str) -> list:
        result = self.session.fiducial_result
        if result is None:
            return []
        return [Marker(m.x_px, m.y_px, "flagged" if m.flagged else "fiducial", m.mark)
                for pf in result.photos if pf.photo == photo for m in pf.marks]

    # --- detecting ----------------------------------------------------------------------
    def detect(self, template=None) -> bool:
        """Detect the marks (a task) with ``template`` (default: the combo's choice)."""
        style = template if template is not None else self.template_combo.currentData()
        size = self.mark_size.value()
        return self.dock.start_task(
            "fiducials", tr("fiducials"), self.dock.core_measure().measure_fiducials,
            lambda progress, cancel: self.session.fiducial_request(style, size, progress, cancel),
            self._found)

    def learn_from_click(self, photo: str, mark: str, x: float, y: float) -> bool:
        """One task: the core learns the template of ``mark``'s kind from the click (shown), then
        detects every scan's marks with it."""
        style = self.template_combo.currentData()
        size = self.mark_size.value()
        return self.dock.start_task(
            "fiducials", tr("template from mark {mark} on {photo}").format(mark=mark, photo=photo),
            self.session.learn_and_detect,
            lambda progress, cancel: self.session.learn_request(photo, mark, x, y, style, size, progress, cancel),
            self._learned)

    def _learned(self, result) -> None:
        self.session.learned(result)
        t = self.session.clicked_template
        self.template_image.setPixmap(template_pixmap(t.image()))
        self.template_image.setVisible(True)
        self.template_text.setVisible(True)
        self.template_text.setText(tr("{kind} marks {marks}: learned from your click on {photo} "
                                      "(agreement {score:.2f} with the other marks of its kind){note}").format(
            kind=t.kind, marks=", ".join(t.marks), photo=t.photo, score=t.score,
            note=f"; {t.note}" if t.note else ""))
        self._found(self.session.fiducial_result)

    def _found(self, result) -> None:
        if result is not self.session.fiducial_result:
            self.session.fiducials_found(result)
        self._fill_gallery()
        result = self.session.fiducial_result
        n = sum(len(p.marks) for p in result.photos)
        self.dock.say(tr("{n} marks on {p} photos, {f} flagged (warnings: residual above {t:g} µm); check the "
                         "crops, then accept.").format(n=n, p=len(result.photos), f=len(result.flagged),
                                                        t=self.session.threshold_um))

    def _fill_gallery(self) -> None:
        self.gallery.clear()
        result = self.session.fiducial_result
        if result is None:
            return
        for pf in result.photos:
            src = self.dock.sources.get(pf.photo)
            if src is None:
                continue
            for m in pf.marks:
                img = src.window(int(m.x_px) - CROP_PX // 2, int(m.y_px) - CROP_PX // 2, CROP_PX, CROP_PX)
                item = QListWidgetItem(QIcon(QPixmap.fromImage(img)), f"{pf.photo}/{m.mark}")
                item.setData(Qt.UserRole, (pf.photo, m.mark, m.x_px, m.y_px))
                item.setToolTip(tr("score {s:.2f}, residual {r:.1f} µm{flag}").format(
                    s=m.score, r=_residual_um(m),
                    flag=tr(" — above the threshold (a warning)") if m.flagged else ""))
                if m.flagged:
                    item.setForeground(Qt.red)
                self.gallery.addItem(item)

    def _threshold_changed(self, value: float) -> None:
        self.session.set_threshold(value)
        self._fill_gallery()
        self.dock.refresh_markers()

    def go_to(self, item) -> None:
        photo, _mark, x, y = item.data(Qt.UserRole)
        self.dock.centre_view(photo, x, y, 4.0)

    def accept(self) -> bool:
        """Write the fiducial table; the table it replaces is kept as a backup and named."""
        try:
            written = self.session.accept_fiducials()
        except AerotriError as exc:
            self.dock.say(str(exc))
            return False
        self.dock.say(self.dock.written_text(tr("Fiducial table written"), written))
        self.dock.refresh_menu()
        return True

    # --- a template from a click ----------------------------------------------------------
    def start_reclick(self) -> None:
        """Wait for a click on the mark: the selected crop's, else the mark chosen beside the button
        (on any photo)."""
        item = self.gallery.currentItem()
        if item is not None:
            photo, mark, _x, _y = item.data(Qt.UserRole)
            self.reclick_mark = (photo, mark)
            self.go_to(item)
            self.dock.say(tr("Click the centre of mark {mark} on photo {photo}: the core learns the template of "
                             "its kind there and detects the marks again.").format(mark=mark, photo=photo))
            return
        mark = self.mark_combo.currentData()
        if mark is None:
            self.dock.say(tr("This project's camera has no fiducial marks ([camera] fiducials_mm)."))
            return
        self.reclick_mark = ("", mark)
        self.dock.say(tr("Click the centre of mark {mark} on one of the views (zoom in with the wheel first): the "
                         "core learns the template of its kind there and detects every scan's marks.").format(
            mark=mark))

    def clicked(self, photo: str, x: float, y: float) -> bool:
        if self.reclick_mark is None:
            return False
        wanted, mark = self.reclick_mark
        if wanted and photo != wanted:
            self.dock.say(tr("That was photo {photo}; click mark {mark} on photo {wanted}.").format(
                photo=photo, mark=mark, wanted=wanted))
            return True
        self.reclick_mark = None
        self.learn_from_click(photo, mark, x, y)
        return True
