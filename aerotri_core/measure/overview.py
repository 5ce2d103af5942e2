"""Photo-aligned overviews: a scan resampled into its own fiducial (film) or sensor (digital) mm.

Scans of one flight can be turned by 90°/180°/270° or mirrored on the scanner; in fiducial mm
every photo looks the same way up, so correlation and features compare like with like. The
overview is sampled (bilinear) from the scan's coarsest overview level whose pixels are no
larger than the overview's (``raster.sample``), so it costs a few hundred kB whatever the
scan size. Pixel (c, r) of an overview covers mm x ∈ [x0 + c·s, x0 + (c+1)·s],
y ∈ [y0 − (r+1)·s, y0 − r·s] (north-up like a map: x right, y up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..raster import RasterReader, sample
from .scans import PhotoFrame


@dataclass
class AlignedOverview:
    """A photo in its own mm frame: ``data`` (h × w, NaN off the scan) with pixel size ``mm_per_px``."""

    photo: str
    data: np.ndarray
    x0_mm: float
    y0_mm: float
    mm_per_px: float

    def mm_from_pix(self, cr: np.ndarray) -> np.ndarray:
        cr = np.asarray(cr, float).reshape(-1, 2)
        return np.column_stack([self.x0_mm + cr[:, 0] * self.mm_per_px, self.y0_mm - cr[:, 1] * self.mm_per_px])

    def pix_from_mm(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, float).reshape(-1, 2)
        return np.column_stack([(xy[:, 0] - self.x0_mm) / self.mm_per_px, (self.y0_mm - xy[:, 1]) / self.mm_per_px])

    def filled(self) -> np.ndarray:
        """The data with NaN replaced by the mean (for FFTs and detectors)."""
        d = self.data
        m = float(np.nanmean(d)) if np.isfinite(d).any() else 0.0
        return np.where(np.isfinite(d), d, m)


def aligned_overview(reader: RasterReader, frame: PhotoFrame, half_extent_mm: tuple[float, float],
                     mm_per_px: float, rows_per_block: int = 256) -> AlignedOverview:
    """Resample a scan into the photo's mm frame over ±half_extent_mm (block-wise rows)."""
    hx, hy = half_extent_mm
    w = int(math.ceil(2 * hx / mm_per_px))
    h = int(math.ceil(2 * hy / mm_per_px))
    x0, y0 = -w * mm_per_px / 2.0, h * mm_per_px / 2.0
    jac = frame.linear_mm_per_px()
    px_mm = math.sqrt(abs(np.linalg.det(jac)))  # mm per scan pixel
    level = reader.level_for(mm_per_px / px_mm)
    out = np.full((h, w), np.nan)
    cols = x0 + (np.arange(w) + 0.5) * mm_per_px
    for r0 in range(0, h, rows_per_block):
        rows = y0 - (np.arange(r0, min(h, r0 + rows_per_block)) + 0.5) * mm_per_px
        gx, gy = np.meshgrid(cols, rows)
        px = frame.px_from_mm(np.column_stack([gx.ravel(), gy.ravel()]))
        val, ok = sample(reader, px[:, 0], px[:, 1], level=level)
        out[r0:r0 + len(rows)] = np.where(ok, val[0], np.nan).reshape(gx.shape)
    return AlignedOverview(frame.photo, out, x0, y0, mm_per_px)


def phase_correlation(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    """Shift (dx, dy) px with b(x) ≈ a(x − d), and the peak height of the phase-only correlation
    (Kuglin & Hines 1975) — near 1 for the same scene, near 0 for unrelated images."""
    h, w = a.shape
    win = np.outer(np.hanning(h), np.hanning(w))
    fa = np.fft.fft2((a - a.mean()) * win)
    fb = np.fft.fft2((b - b.mean()) * win)
    cross = fb * np.conj(fa)
    cross /= np.abs(cross) + 1e-12
    cc = np.real(np.fft.ifft2(cross))
    r, c = np.unravel_index(np.argmax(cc), cc.shape)
    peak = float(cc[r, c])
    dy = r if r <= h // 2 else r - h
    dx = c if c <= w // 2 else c - w
    return float(dx), float(dy), peak
