"""One photo in pixel space: a QGraphicsView whose background is drawn from the scan's tiles at
the overview level that fits the zoom (x = column, y = row, origin top-left; no CRS), with the
points drawn on top at a constant screen size."""

from __future__ import annotations

import math
from dataclasses import dataclass

from qgis.PyQt.QtCore import QPointF, QRectF, Qt, pyqtSignal
from qgis.PyQt.QtGui import QColor, QPainter, QPen
from qgis.PyQt.QtWidgets import QGraphicsScene, QGraphicsView

from ...core import colours
from .tiles import TILE_PX, TileSource

CLICK_TOLERANCE_PX = 3
ZOOM_STEP = 1.25
MAX_ZOOM = 16.0  # screen px per scan px


def _scheme() -> dict[str, QColor]:
    """Marker colours: the measuring kinds, and the project's control and check points in the one
    colour scheme of the report and the layer styles (``aerotri_core.report.colours``)."""
    scheme = colours()
    return {"measured": QColor(0, 200, 255), "predicted": QColor(255, 200, 0), "refined": QColor(0, 230, 0),
            "fiducial": QColor(255, 0, 255), "reprojected": QColor(255, 255, 255),
            "flagged": QColor(scheme.FLAGGED), "control": QColor(scheme.POINT_STYLES["XYZ"].fill).lighter(150),
            "check": QColor(scheme.POINT_STYLES["CHECK"].fill), "unused": QColor(scheme.POINT_STYLES["UNUSED"].edge)}


COLOURS = _scheme()
SQUARES = ("control", "check", "unused")  # the project's control points: a labelled square


@dataclass
class Marker:
    """A point drawn on a view: scan px, a kind (a key of COLOURS), a label, and optionally a
    residual vector (dx, dy scan px, drawn ``vector_scale`` times longer)."""

    x: float
    y: float
    kind: str
    label: str = ""
    vector: tuple[float, float] | None = None


class ScanView(QGraphicsView):
    clicked = pyqtSignal(str, float, float)  # photo, x, y (scan px)
    hovered = pyqtSignal(str, float, float)
    zoomChanged = pyqtSignal(float)  # noqa: N815 - Qt naming

    def __init__(self, photo: str, source: TileSource, parent=None):
        super().__init__(parent)
        self.photo = photo
        self.source = source
        self.markers: list[Marker] = []
        self.vector_scale = 100.0
        self.tiles_drawn = 0
        # the scene reaches half a scan beyond each edge, so that a point near the edge can be centred
        # and stays under the cursor when zooming in on it
        w, h = source.width, source.height
        self.setScene(QGraphicsScene(-w / 2, -h / 2, 2 * w, 2 * h, self))
        self.setDragMode(QGraphicsView.ScrollHandDrag)  # panned by dragging: no scroll bars taking room
        self.setHorizontalScrollBarPolicy(Qt.ScrollBarAlwaysOff)
        self.setVerticalScrollBarPolicy(Qt.ScrollBarAlwaysOff)
        self.setTransformationAnchor(QGraphicsView.AnchorUnderMouse)
        self.setViewportUpdateMode(QGraphicsView.FullViewportUpdate)
        self.setMouseTracking(True)
        self.setBackgroundBrush(QColor(40, 40, 40))
        self._press = None
        self.fitted = False  # shows the whole scan: refitted when the view is resized

    # --- zoom ---------------------------------------------------------------------------
    def zoom(self) -> float:
        return self.transform().m11()

    def set_zoom(self, zoom: float, emit: bool = True) -> None:
        self.fitted = False
        lowest = min(self.viewport().width() / self.source.width, self.viewport().height() / self.source.height) / 2
        zoom = min(max(zoom, lowest), MAX_ZOOM)
        f = zoom / self.zoom()
        if abs(f - 1.0) > 1e-9:
            self.scale(f, f)
            if emit:
                self.zoomChanged.emit(zoom)

    def scan_rect(self) -> QRectF:
        """The scan in scene coordinates (scan px)."""
        return QRectF(0, 0, self.source.width, self.source.height)

    def fit(self, emit: bool = True) -> None:
        self.fitInView(self.scan_rect(), Qt.KeepAspectRatio)
        self.fitted = True
        if emit:
            self.zoomChanged.emit(self.zoom())

    def centre_on(self, x: float, y: float) -> None:
        self.centerOn(QPointF(x, y))

    def resizeEvent(self, event):  # noqa: N802 - Qt API name
        super().resizeEvent(event)
        if self.fitted:  # a fitted view stays fitted when the dock is resized or the views re-laid out
            self.fit(emit=False)

    def wheelEvent(self, event):  # noqa: N802 - Qt API name
        """Zoom about the point under the cursor: it stays under the cursor."""
        steps = event.angleDelta().y() / 120.0
        pos = event.pos()
        before = self.mapToScene(pos)
        self.set_zoom(self.zoom() * ZOOM_STEP ** steps)
        after = self.mapToScene(pos)
        centre = self.mapToScene(self.viewport().rect().center())
        self.centerOn(centre + (before - after))

    # --- mouse --------------------------------------------------------------------------
    def mousePressEvent(self, event):  # noqa: N802 - Qt API name
        self._press = event.pos()
        super().mousePressEvent(event)

    def mouseReleaseEvent(self, event):  # noqa: N802 - Qt API name
        super().mouseReleaseEvent(event)
        if self._press is not None and event.button() == Qt.LeftButton:
            d = event.pos() - self._press
            if abs(d.x()) + abs(d.y()) <= CLICK_TOLERANCE_PX:
                p = self.mapToScene(event.pos())
                self.clicked.emit(self.photo, p.x(), p.y())
            else:
                self.fitted = False  # dragged: the person chose what to see
        self._press = None

    def mouseMoveEvent(self, event):  # noqa: N802 - Qt API name
        super().mouseMoveEvent(event)
        p = self.mapToScene(event.pos())
        self.hovered.emit(self.photo, p.x(), p.y())

    # --- drawing ------------------------------------------------------------------------
    def drawBackground(self, painter: QPainter, rect: QRectF):  # noqa: N802 - Qt API name
        super().drawBackground(painter, rect)
        src = self.source
        zoom = self.zoom()
        level = src.level_for(1.0 / zoom)
        fx, fy = src.factor(level)
        lw, lh = src.level_size(level)
        painter.setRenderHint(QPainter.SmoothPixmapTransform, zoom < 1.0 / fx)
        tx, ty = TILE_PX * fx, TILE_PX * fy
        ix0, iy0 = max(int(rect.left() // tx), 0), max(int(rect.top() // ty), 0)
        ix1 = min(int(math.ceil(rect.right() / tx)), math.ceil(lw / TILE_PX))
        iy1 = min(int(math.ceil(rect.bottom() / ty)), math.ceil(lh / TILE_PX))
        n = 0
        for iy in range(iy0, iy1):
            for ix in range(ix0, ix1):
                img = src.tile(level, ix, iy)
                painter.drawImage(QRectF(ix * tx, iy * ty, img.width() * fx, img.height() * fy), img)
                n += 1
        self.tiles_drawn = n

    def drawForeground(self, painter: QPainter, rect: QRectF):  # noqa: N802 - Qt API name
        if not self.markers:
            return
        painter.save()
        painter.resetTransform()
        painter.setRenderHint(QPainter.Antialiasing, True)
        zoom = self.zoom()
        for m in self.markers:
            colour = COLOURS.get(m.kind, QColor(255, 255, 255))
            c = self.mapFromScene(QPointF(m.x, m.y))
            pen = QPen(colour, 1.5)
            painter.setPen(pen)
            r = 7
            if m.kind in ("predicted", "reprojected"):
                painter.drawEllipse(c, r, r)
            elif m.kind in SQUARES:
                painter.drawRect(QRectF(c.x() - r, c.y() - r, 2 * r, 2 * r))
            else:
                painter.drawLine(c.x() - r, c.y(), c.x() + r, c.y())
                painter.drawLine(c.x(), c.y() - r, c.x(), c.y() + r)
            if m.vector is not None:
                end = QPointF(c.x() + m.vector[0] * self.vector_scale * zoom,
                              c.y() + m.vector[1] * self.vector_scale * zoom)
                painter.setPen(QPen(colour, 2.0))
                painter.drawLine(QPointF(c), end)
            if m.label:
                painter.drawText(c.x() + r + 2, c.y() - r, m.label)
        painter.restore()
