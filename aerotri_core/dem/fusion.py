"""Fusion of the triangulated points of every model onto the output grid, with each cell's σ.

Points go to disk as they come (``Spill``: one small binary file per 256 × 256-cell block of
the output grid, the GeoTIFF's tile), so memory holds one matching tile's points or one block's,
whatever the size of the scans or of the DEM. Each block is then fused on its own
(``fuse_block``):

1. the **median** of the heights in a cell;
2. **outliers by the MAD** rejected: |H − median| > ``MAD_K`` · max(1.4826 · MAD, σ of the
   points), the median absolute deviation scaled to a standard deviation (Hampel 1974, "The
   influence curve and its role in robust estimation", JASA 69), floored by the points' own σ
   so that a few nearly equal heights do not reject a good one;
3. the median of what is left is the cell's height, the number left its **count**;
4. its **σ**: per model present in the cell, the points' mean variance σ_i² reduced by
   averaging over the model's n points in the cell. Neighbouring matches share most of their
   matching window, so their errors are not independent: for errors that are a mean over a
   W × W window, the mean over a c × c block (c = √n) has the standard deviation
   σ·k(c, W), k² = Σw² / (c² W) per axis (w the number of points whose window covers each
   pixel: a trapezoid, ``window_factor``). Models are independent: 1/σ² = Σ 1/σ_m².
   The orientation's own uncertainty (``orientation_sigma_m``: how well the solution
   determines a ground height, from its points' σ_H) is added in quadrature.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..raster import GridSpec
from ..raster.gdal_raster import TILE_PX

BLOCK = TILE_PX  # cells per side of a fusion block (one GeoTIFF tile)
MAD_K = 3.0
NMAD = 1.4826
RECORD = np.dtype([("cell", "<u2"), ("model", "u1"), ("h", "<f4"), ("s", "<f4")])


def window_factor(c: np.ndarray, window_px: int) -> np.ndarray:
    """k(c, W): the standard deviation of the mean over c × c points of errors that are W × W
    window means, relative to one point's (1 at c = 1, → W/c for c ≫ W).

    Per axis the variance ratio is Σw² / (c² W); the errors being separable means over both
    axes, the ratio of the standard deviations is that same number."""
    c = np.maximum(np.asarray(c, float), 1.0)
    w = float(window_px)
    a, b = np.minimum(c, w), np.maximum(c, w)
    # Σ w_k² of the trapezoid 1, 2, …, a, …, a, …, 2, 1 (b − a + 1 terms of a), for real a
    sum_w2 = 2.0 * (a - 1.0) * a * (2.0 * a - 1.0) / 6.0 + (b - a + 1.0) * a * a
    return sum_w2 / (c * c * w)


@dataclass
class Spill:
    """Points of all models binned by output block, on disk."""

    folder: Path
    grid: GridSpec

    def __post_init__(self) -> None:
        self.folder = Path(self.folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.n_points = 0

    def blocks(self) -> tuple[int, int]:
        return math.ceil(self.grid.width / BLOCK), math.ceil(self.grid.height / BLOCK)

    def _path(self, bc: int, br: int) -> Path:
        return self.folder / f"b{br}_{bc}.bin"

    def add(self, e_m: np.ndarray, n_m: np.ndarray, h_m: np.ndarray, sigma_m: np.ndarray, model: int) -> int:
        """Append points (E, N, H, σ_H) of one model; those off the grid or not finite are left
        out. Returns how many were kept."""
        g = self.grid
        col, row = g.pixel_of(e_m, n_m)
        ok = np.isfinite(col) & np.isfinite(row) & np.isfinite(h_m) & np.isfinite(sigma_m) & (sigma_m > 0)
        ok &= (col >= 0) & (row >= 0) & (col < g.width) & (row < g.height)
        if not ok.any():
            return 0
        c, r = col[ok].astype(np.int64), row[ok].astype(np.int64)
        block = (r // BLOCK) * (1 << 20) + (c // BLOCK)
        rec = np.empty(c.size, RECORD)
        rec["cell"] = (r % BLOCK) * BLOCK + (c % BLOCK)
        rec["model"] = model
        rec["h"] = h_m[ok]
        rec["s"] = sigma_m[ok]
        order = np.argsort(block, kind="stable")
        block, rec = block[order], rec[order]
        starts = np.flatnonzero(np.r_[True, block[1:] != block[:-1]])
        ends = np.r_[starts[1:], block.size]
        for s, t in zip(starts, ends):
            br, bc = divmod(int(block[s]), 1 << 20)
            with open(self._path(bc, br), "ab") as fh:
                rec[s:t].tofile(fh)
        self.n_points += int(c.size)
        return int(c.size)

    def read(self, bc: int, br: int) -> np.ndarray:
        p = self._path(bc, br)
        return np.fromfile(p, RECORD) if p.exists() else np.zeros(0, RECORD)

    def remove(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


def _group_median(key: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per distinct key (sorted): the key, the median of its values, the count."""
    order = np.lexsort((values, key))
    k, v = key[order], values[order]
    starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
    counts = np.diff(np.r_[starts, k.size])
    lo = starts + (counts - 1) // 2
    hi = starts + counts // 2
    return k[starts], 0.5 * (v[lo] + v[hi]), counts


def fuse_block(records: np.ndarray, shape: tuple[int, int], window_px: int, orientation_sigma_m: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Height, σ (float32, NaN where none) and count (int32) of a block's cells (shape h × w)."""
    h, w = shape
    height = np.full(h * w, np.nan, np.float32)
    sigma = np.full(h * w, np.nan, np.float32)
    count = np.zeros(h * w, np.int32)
    if not records.size:
        return height.reshape(shape), sigma.reshape(shape), count.reshape(shape)
    row, col = np.divmod(records["cell"].astype(np.int64), BLOCK)
    inside = (row < h) & (col < w)
    rec = records[inside]
    cell = row[inside] * w + col[inside]
    hv, sv = rec["h"].astype(np.float64), rec["s"].astype(np.float64)
    # 1. median per cell; 2. MAD per cell, floored by the points' σ
    cells, med, _ = _group_median(cell, hv)
    at = np.searchsorted(cells, cell)
    dev = np.abs(hv - med[at])
    _, mad, _ = _group_median(cell, dev)
    _, s_med, _ = _group_median(cell, sv)
    limit = MAD_K * np.maximum(NMAD * mad, s_med)
    keep = dev <= limit[at]
    cell, hv, sv, model = cell[keep], hv[keep], sv[keep], rec["model"][keep].astype(np.int64)
    # 3. the height and the count of what is left
    cells, med, counts = _group_median(cell, hv)
    height[cells] = med
    count[cells] = counts
    # 4. σ: per model in the cell, the mean variance reduced by averaging over correlated windows
    key = cell * 256 + model
    order = np.argsort(key, kind="stable")
    key_s, var_s = key[order], (sv * sv)[order]
    starts = np.flatnonzero(np.r_[True, key_s[1:] != key_s[:-1]])
    n_m = np.diff(np.r_[starts, key_s.size])
    mean_var = np.add.reduceat(var_s, starts) / n_m
    var_m = mean_var * window_factor(np.sqrt(n_m), window_px) ** 2
    info = np.zeros(h * w)
    np.add.at(info, key_s[starts] // 256, 1.0 / var_m)
    have = info > 0
    sigma[have] = np.sqrt(1.0 / info[have] + orientation_sigma_m ** 2)
    return height.reshape(shape), sigma.reshape(shape), count.reshape(shape)
