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


def _block_mean(a: np.ndarray, k: int) -> np.ndarray:
    h, w = (a.shape[0] // k) * k, (a.shape[1] // k) * k
    return a[:h, :w].reshape(h // k, k, w // k, k).mean(axis=(1, 3))


def overlap_shift(a: np.ndarray, b: np.ndarray, side_px: int = 192, min_overlap: float = 0.12
                  ) -> tuple[float, float, float]:
    """The shift (dx, dy) in px of ``a``'s pixels with b(x + d) ≈ a(x), and the NCC over the
    overlap at that shift: masked normalised cross-correlation for every shift at once by FFTs
    (Padfield 2012, "Masked object registration in the Fourier domain", IEEE TIP 21(5)),
    on copies reduced to about ``side_px`` (NaN = no data). Shifts whose overlap is below
    ``min_overlap`` of the image do not count. Suits photos that overlap in part, by any amount."""
    k = max(1, int(round(max(a.shape) / side_px)))
    ma, mb = np.isfinite(a), np.isfinite(b)
    fa = _block_mean(np.where(ma, a, 0.0), k)
    fb = _block_mean(np.where(mb, b, 0.0), k)
    wa = _block_mean(ma.astype(float), k)
    wb = _block_mean(mb.astype(float), k)
    ma2, mb2 = wa > 0.99, wb > 0.99
    fa = np.where(ma2, fa / np.maximum(wa, 1e-9), 0.0)
    fb = np.where(mb2, fb / np.maximum(wb, 1e-9), 0.0)
    ma2, mb2 = ma2.astype(float), mb2.astype(float)
    shape = (fa.shape[0] + fb.shape[0], fa.shape[1] + fb.shape[1])

    def corr(f, g):  # Σ_x f(x) g(x + d) for every d (wrapped into the padded array)
        return np.real(np.fft.ifft2(np.conj(np.fft.fft2(f, shape)) * np.fft.fft2(g, shape)))

    n = corr(ma2, mb2)
    sa, sb = corr(fa * ma2, mb2), corr(ma2, fb * mb2)
    sab = corr(fa * ma2, fb * mb2)
    saa, sbb = corr(fa * fa * ma2, mb2), corr(ma2, fb * fb * mb2)
    with np.errstate(divide="ignore", invalid="ignore"):
        num = sab - sa * sb / n
        den = np.sqrt(np.maximum(saa - sa * sa / n, 0) * np.maximum(sbb - sb * sb / n, 0))
        ncc = np.where((n >= min_overlap * fa.size) & (den > 0), num / den, -1.0)
    r, c = np.unravel_index(np.argmax(ncc), ncc.shape)
    dy = r if r < shape[0] // 2 else r - shape[0]
    dx = c if c < shape[1] // 2 else c - shape[1]
    return float(dx * k), float(dy * k), float(ncc[r, c])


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
