"""The magnifier: the full-resolution pixels around the cursor, enlarged, with a cross-hair."""

from __future__ import annotations

import math

from qgis.PyQt.QtCore import QPointF, QRectF, Qt
from qgis.PyQt.QtGui import QColor, QPainter, QPen
from qgis.PyQt.QtWidgets import QWidget

WINDOW_PX = 33  # scan px shown
SIZE_PX = 198  # widget px


class Magnifier(QWidget):
    def __init__(self, parent=None):
        super().__init__(parent)
        self.setFixedSize(SIZE_PX, SIZE_PX)
        self.image = None
        self.centre = (0.0, 0.0)
        self.origin = (0, 0)
        self.photo = ""

    def show_at(self, photo: str, source, x: float, y: float) -> None:
        x0, y0 = int(math.floor(x)) - WINDOW_PX // 2, int(math.floor(y)) - WINDOW_PX // 2
        self.image = source.window(x0, y0, WINDOW_PX, WINDOW_PX)
        self.centre, self.origin, self.photo = (x, y), (x0, y0), photo
        self.update()

    def paintEvent(self, event):  # noqa: N802 - Qt API name
        p = QPainter(self)
        p.fillRect(self.rect(), QColor(30, 30, 30))
        if self.image is not None:
            s = SIZE_PX / WINDOW_PX
            p.drawImage(QRectF(0, 0, SIZE_PX, SIZE_PX), self.image)  # nearest neighbour: the pixels
            cx = (self.centre[0] - self.origin[0]) * s
            cy = (self.centre[1] - self.origin[1]) * s
            p.setPen(QPen(QColor(255, 0, 0), 1))
            p.drawLine(QPointF(cx, 0), QPointF(cx, cy - 4))
            p.drawLine(QPointF(cx, cy + 4), QPointF(cx, SIZE_PX))
            p.drawLine(QPointF(0, cy), QPointF(cx - 4, cy))
            p.drawLine(QPointF(cx + 4, cy), QPointF(SIZE_PX, cy))
            p.setPen(QColor(255, 255, 0))
            p.drawText(4, SIZE_PX - 6, f"{self.photo}  {self.centre[0]:.1f}, {self.centre[1]:.1f}")
        p.setPen(QPen(Qt.gray, 1))
        p.drawRect(0, 0, SIZE_PX - 1, SIZE_PX - 1)
        p.end()
