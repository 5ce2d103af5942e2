"""Rasters on north-up grids in memory: a window of an orthophoto or of the reference, resampled.

``GridImage`` is a window (grey values, valid mask, its ``GridSpec``); ``on_grid(reader, grid)``
resamples a georeferenced raster (in the same CRS) onto any grid: read from the overview level
whose pixel is at most the grid's, box-filtered down to the grid's pixel, then bilinear at the
grid's pixel centres. Multi-band rasters become grey (the mean of the bands). Only the window
that covers the grid is read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..raster import GridSpec, RasterReader


@dataclass
class GridImage:
    """Grey values (h × w float) and where they are valid, on ``grid``."""

    data: np.ndarray
    valid: np.ndarray
    grid: GridSpec

    def sample(self, e_m: np.ndarray, n_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bilinear values at positions (any shape) and whether all four neighbours are valid."""
        col, row = self.grid.pixel_of(e_m, n_m)
        ci, ri = np.asarray(col, float) - 0.5, np.asarray(row, float) - 0.5
        h, w = self.data.shape
        inside = np.isfinite(ci) & np.isfinite(ri) & (ci >= 0) & (ri >= 0) & (ci <= w - 1) & (ri <= h - 1)
        ci0, ri0 = np.where(inside, ci, 0.0), np.where(inside, ri, 0.0)
        v = ndimage.map_coordinates(self.data, [ri0, ci0], order=1, mode="nearest")
        bad = ndimage.map_coordinates((~self.valid).astype(float), [ri0, ci0], order=1, mode="nearest")
        ok = inside & (bad < 1e-6)
        return np.where(ok, v, np.nan), ok

    def crop_about(self, e_m: float, n_m: float, size_px: int) -> GridImage:
        """At most ``size_px`` × ``size_px`` pixels of the image about (E, N) (the whole where smaller)."""
        h, w = self.data.shape
        col, row = self.grid.pixel_of(e_m, n_m)
        c0 = int(np.clip(round(float(col) - size_px / 2), 0, max(w - size_px, 0)))
        r0 = int(np.clip(round(float(row) - size_px / 2), 0, max(h - size_px, 0)))
        c1, r1 = min(w, c0 + size_px), min(h, r0 + size_px)
        return GridImage(self.data[r0:r1, c0:c1], self.valid[r0:r1, c0:c1], self.grid.window(c0, r0, c1 - c0, r1 - r0))

    def block_mean(self, k: int) -> GridImage:
        """The k × k block means (a coarser grid, its pixels k times larger); a block is valid when
        all its pixels are."""
        h, w = self.data.shape
        hh, ww = h // k, w // k
        d = np.where(self.valid, self.data, 0.0)[:hh * k, :ww * k].reshape(hh, k, ww, k).mean(axis=(1, 3))
        v = self.valid[:hh * k, :ww * k].reshape(hh, k, ww, k).all(axis=(1, 3))
        g = self.grid
        return GridImage(d, v, GridSpec(g.x0_m, g.y0_m, g.gsd_m * k, ww, hh))


def grey(data: np.ndarray) -> np.ndarray:
    """bands × h × w → h × w float (the mean of the bands)."""
    data = np.asarray(data, float)
    return data[0] if data.shape[0] == 1 else data.mean(axis=0)


def on_grid(reader: RasterReader, raster_grid: GridSpec, grid: GridSpec) -> GridImage:
    """The raster (its own ``raster_grid``, the same CRS as ``grid``) resampled onto ``grid``."""
    factor = grid.gsd_m / raster_grid.gsd_m
    level = reader.level_for(factor) if factor >= 2 else 0
    fx, fy = reader.level_factor(level)
    lgsd = raster_grid.gsd_m * fx  # the level's pixel (square: fx ≈ fy)
    e, n = grid.centres(0, 0, grid.width, grid.height)
    col = (e - raster_grid.x0_m) / lgsd
    row = (raster_grid.y0_m - n) / (raster_grid.gsd_m * fy)
    box = max(1, int(round(grid.gsd_m / lgsd)))
    pad = box + 2
    c0, r0 = int(math.floor(col.min())) - pad, int(math.floor(row.min())) - pad
    c1, r1 = int(math.ceil(col.max())) + pad, int(math.ceil(row.max())) + pad
    data, ok = reader.read(c0, r0, c1 - c0, r1 - r0, level)
    img = grey(data)
    if box > 1:
        filled = np.where(ok, img, 0.0)
        cnt = ndimage.uniform_filter(ok.astype(float), box, mode="nearest")
        img = ndimage.uniform_filter(filled, box, mode="nearest") / np.maximum(cnt, 1e-9)
        ok = cnt > 0.999
        off = (box // 2) - (box - 1) / 2.0  # the box's centre lies half a pixel before index i for even boxes
    else:
        off = 0.0
    ci, ri = col - c0 - 0.5 + off, row - r0 - 0.5 + off
    v = ndimage.map_coordinates(img, [ri, ci], order=1, mode="nearest")
    bad = ndimage.map_coordinates((~ok).astype(float), [ri, ci], order=1, mode="nearest")
    return GridImage(v, bad < 1e-6, grid)


def snapped_grid(e_lo: float, n_lo: float, e_hi: float, n_hi: float, gsd_m: float) -> GridSpec:
    """A grid over the box, its corners on multiples of ``gsd_m``."""
    x0, y0 = math.floor(e_lo / gsd_m) * gsd_m, math.ceil(n_hi / gsd_m) * gsd_m
    return GridSpec(x0, y0, gsd_m, max(1, int(math.ceil((e_hi - x0) / gsd_m))),
                    max(1, int(math.ceil((y0 - n_lo) / gsd_m))))
