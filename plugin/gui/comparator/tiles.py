"""Scan tiles for the views: 256² windows of one overview level, read through the core's raster
reader, kept in a bounded LRU cache (memory stays bounded whatever the scan's size)."""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
from qgis.PyQt.QtGui import QImage

from ...core import open_scan

TILE_PX = 256
CACHE_TILES = 384  # per scan: 384 × 64 KiB = 24 MiB (grey), 72 MiB (RGB)


def to_qimage(data: np.ndarray, scale: float) -> QImage:
    """bands × h × w → an 8-bit QImage (grey or RGB), values × ``scale``; the array is copied."""
    if data.dtype != np.uint8:
        data = np.clip(data.astype(np.float32) * scale, 0, 255).astype(np.uint8)
    if data.shape[0] >= 3:
        rgb = np.ascontiguousarray(np.moveaxis(data[:3], 0, -1))
        h, w = rgb.shape[:2]
        return QImage(rgb.data, w, h, 3 * w, QImage.Format_RGB888).copy()
    grey = np.ascontiguousarray(data[0])
    h, w = grey.shape
    return QImage(grey.data, w, h, w, QImage.Format_Grayscale8).copy()


class TileSource:
    """One scan: its size, overview levels and cached tiles as QImages."""

    def __init__(self, path, what: str):
        self.reader = open_scan(path, what)
        self.width, self.height = self.reader.width, self.reader.height
        self._cache: OrderedDict[tuple[int, int, int], QImage] = OrderedDict()
        self.scale = 1.0
        if self.reader.dtype != np.uint8:  # stretch by the coarsest level's maximum
            level = len(self.reader.overview_sizes)
            w, h = self.reader.overview_sizes[-1] if level else (min(self.width, 512), min(self.height, 512))
            data, valid = self.reader.read(0, 0, w, h, level)
            top = float(np.percentile(data[:, valid], 99.5)) if valid.any() else 1.0
            self.scale = 255.0 / max(top, 1e-9)

    def level_for(self, scan_px_per_screen_px: float) -> int:
        return self.reader.level_for(max(scan_px_per_screen_px, 1.0))

    def level_size(self, level: int) -> tuple[int, int]:
        return (self.width, self.height) if level == 0 else self.reader.overview_sizes[level - 1]

    def factor(self, level: int) -> tuple[float, float]:
        return self.reader.level_factor(level)

    def tile(self, level: int, ix: int, iy: int) -> QImage:
        key = (level, ix, iy)
        img = self._cache.get(key)
        if img is not None:
            self._cache.move_to_end(key)
            return img
        lw, lh = self.level_size(level)
        w, h = min(TILE_PX, lw - ix * TILE_PX), min(TILE_PX, lh - iy * TILE_PX)
        data, _valid = self.reader.read(ix * TILE_PX, iy * TILE_PX, w, h, level)
        img = to_qimage(data, self.scale)
        self._cache[key] = img
        while len(self._cache) > CACHE_TILES:
            self._cache.popitem(last=False)
        return img

    def window(self, x0: int, y0: int, w: int, h: int) -> QImage:
        """A full-resolution window (the magnifier, the gallery's crops)."""
        data, _valid = self.reader.read(x0, y0, w, h, 0)
        return to_qimage(data, self.scale)

    def close(self) -> None:
        self._cache.clear()
        self.reader.close()
