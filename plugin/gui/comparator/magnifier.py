"""The magnifier: the full-resolution pixels around the cursor, enlarged, with a cross-hair."""

from __future__ import annotations

import math

from qgis.PyQt.QtCore import QPointF, QRectF, Qt
from qgis.PyQt.QtGui import QColor, QPainter, QPen
from qgis.PyQt.QtWidgets import QWidget

WINDOW_PX = 33  # scan px shown
SIZE_PX = 198  # widget px (6 screen px per scan px); 132 when the dock is narrow (4 per scan px)


class Magnifier(QWidget):
    def __init__(self, parent=None):
        super().__init__(parent)
        self.size_px = SIZE_PX
        self.setFixedSize(SIZE_PX, SIZE_PX)
        self.image = None
        self.centre = (0.0, 0.0)
        self.origin = (0, 0)
        self.photo = ""

    def set_size(self, size_px: int) -> None:
        self.size_px = int(size_px)
        self.setFixedSize(self.size_px, self.size_px)
        self.update()

    def show_at(self, photo: str, source, x: float, y: float) -> None:
        x0, y0 = int(math.floor(x)) - WINDOW_PX // 2, int(math.floor(y)) - WINDOW_PX // 2
        self.image = source.window(x0, y0, WINDOW_PX, WINDOW_PX)
        self.centre, self.origin, self.photo = (x, y), (x0, y0), photo
        self.update()

    def paintEvent(self, event):  # noqa: N802 - Qt API name
        p = QPainter(self)
        p.fillRect(self.rect(), QColor(30, 30, 30))
        size = self.size_px
        if self.image is not None:
            s = size / WINDOW_PX
            p.drawImage(QRectF(0, 0, size, size), self.image)  # nearest neighbour: the pixels
            cx = (self.centre[0] - self.origin[0]) * s
            cy = (self.centre[1] - self.origin[1]) * s
            p.setPen(QPen(QColor(255, 0, 0), 1))
            p.drawLine(QPointF(cx, 0), QPointF(cx, cy - 4))
            p.drawLine(QPointF(cx, cy + 4), QPointF(cx, size))
            p.drawLine(QPointF(0, cy), QPointF(cx - 4, cy))
            p.drawLine(QPointF(cx + 4, cy), QPointF(size, cy))
            p.setPen(QColor(255, 255, 0))
            p.drawText(4, size - 6, f"{self.photo}  {self.centre[0]:.1f}, {self.centre[1]:.1f}")
        p.setPen(QPen(Qt.gray, 1))
        p.drawRect(0, 0, size - 1, size - 1)
        p.end()
