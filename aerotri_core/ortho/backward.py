"""Backward projection of ground positions into one photo's scan, and resampling there.

ground (E, N, H in the project CRS) → local frame (``LocalFrame.local_from_crs``) → the photo's
image chain (``imaging.photo.PhotoGeometry``: collinearity with the solved orientation, the
bundle's own function → ideal photo mm → ``ImageModel.measured_from_ideal`` (refraction, lens distortion, principal
point, the inverse interior orientation: film mm → scan px, or the pixel grid)) → scan pixels
→ bilinear or cubic resampling from windowed reads (``raster.sample``), from the overview whose
pixels are no larger than the output pixel.

Two ways through the same chain: ``pixels`` (exact, point by point: the gains, the seamlines, the
reference of the tests) and ``block`` (a block of the output grid, exact on a lattice and
interpolated between within ``lattice.TOLERANCE_PX``: ``lattice.LatticeProjector``).

A position is valid when it is in front of the camera, inside the format less ``edge_mask_mm``
(film: the box of the fiducial marks; digital: the sensor), farther than ``fiducial_mask_mm``
from every fiducial mark, and on the scan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.frames import LocalFrame
from ..imaging.photo import OrientedPhoto, PhotoGeometry
from ..project import CameraKind
from ..raster import RasterReader, SampleWindow, sample
from ..raster.gdal_raster import MAX_WINDOW_PX
from .lattice import CHUNK_PX, BlockProjection, LatticeProjector

__all__ = ["OrientedPhoto", "PhotoProjector"]


class PhotoProjector:
    """Ground → scan px for one photo (its ``imaging.photo.PhotoGeometry``), with its validity
    mask and resampling."""

    def __init__(self, geometry: PhotoGeometry, scan: RasterReader, fiducial_mask_mm: float, edge_mask_mm: float,
                 frame: LocalFrame | None = None, height_m: float = 0.0):
        self.geometry = geometry
        self.oriented, self.model, self.scan = geometry.oriented, geometry.model, scan
        cam = geometry.model.camera
        self.film = cam.kind == CameraKind.FILM
        if self.film:
            fid = np.array(list(cam.fiducials_mm.values()))
            box_lo, box_hi = fid.min(axis=0), fid.max(axis=0)
            self.marks_mm = fid
        else:
            half = np.array(cam.image_size_px, float) * cam.pixel_size_mm / 2
            box_lo, box_hi = -half, half
            self.marks_mm = np.zeros((0, 2))
        self.lo_mm, self.hi_mm = box_lo + edge_mask_mm, box_hi - edge_mask_mm
        self.fiducial_mask_mm = fiducial_mask_mm
        self.level = 0
        self._affine = self._fid_affine()
        self.lattice = (LatticeProjector(geometry, frame, box_lo, box_hi, self.pixel_mm(), height_m)
                        if frame is not None else None)

    def pixel_mm(self) -> float:
        """The size of a scan pixel on the photo, mm."""
        if self.film:
            return self.model.film_io().unit_mm()
        return self.model.camera.pixel_size_mm

    def format_corners_mm(self, n_per_side: int = 9) -> np.ndarray:
        """Points along the format edge in fiducial mm (K×2)."""
        (x0, y0), (x1, y1) = self.lo_mm, self.hi_mm
        t = np.linspace(0.0, 1.0, n_per_side)[:-1]
        return np.vstack([np.column_stack([x0 + (x1 - x0) * t, np.full_like(t, y0)]),
                          np.column_stack([np.full_like(t, x1), y0 + (y1 - y0) * t]),
                          np.column_stack([x1 - (x1 - x0) * t, np.full_like(t, y1)]),
                          np.column_stack([np.full_like(t, x0), y1 - (y1 - y0) * t])])

    def _fid_affine(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(M, t) with fiducial mm = M · scan px + t when the interior orientation is linear
        (affine, similarity, a digital camera's pixel grid); None for a projective one."""
        probe = np.array([[0.0, 0.0], [1000.0, 0.0], [0.0, 1000.0], [731.0, 377.0]])
        f = self.model.fiducial_mm_from_measured(probe)
        m = np.column_stack([(f[1] - f[0]) / 1000.0, (f[2] - f[0]) / 1000.0])
        if not np.allclose(m @ probe[3] + f[0], f[3], rtol=0, atol=1e-9):
            return None
        return m, f[0]

    def _valid_xy(self, col: np.ndarray, row: np.ndarray, ok: np.ndarray) -> np.ndarray:
        """``ok`` less the positions (scan px col, row; 1-D) off the format, on a mark or off the scan."""
        if self._affine is not None:
            m, t = self._affine
            fx = m[0, 0] * col + m[0, 1] * row + t[0]
            fy = m[1, 0] * col + m[1, 1] * row + t[1]
        else:
            fid = self.model.fiducial_mm_from_measured(np.column_stack([col, row]))
            fx, fy = fid[:, 0], fid[:, 1]
        with np.errstate(invalid="ignore"):
            ok &= (fx >= self.lo_mm[0]) & (fx <= self.hi_mm[0]) & (fy >= self.lo_mm[1]) & (fy <= self.hi_mm[1])
            if self.fiducial_mask_mm > 0 and ok.any():
                lo_x, hi_x = np.min(fx, where=ok, initial=np.inf), np.max(fx, where=ok, initial=-np.inf)
                lo_y, hi_y = np.min(fy, where=ok, initial=np.inf), np.max(fy, where=ok, initial=-np.inf)
                r = self.fiducial_mask_mm
                for mx, my in self.marks_mm:  # only the marks whose mask reaches these positions
                    if mx + r >= lo_x and mx - r <= hi_x and my + r >= lo_y and my - r <= hi_y:
                        ok &= (fx - mx) ** 2 + (fy - my) ** 2 > r * r
            ok &= (col >= 0) & (row >= 0) & (col <= self.scan.width) & (row <= self.scan.height)
        return ok

    def _valid(self, px: np.ndarray, ok: np.ndarray) -> np.ndarray:
        """``ok`` less the positions (N×2 scan px) off the format, on a mark or off the scan."""
        return self._valid_xy(px[:, 0], px[:, 1], ok)

    def pixels(self, local_xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scan px (N×2) of local-frame points (N×3) and whether each is valid (N,): the exact chain."""
        xy, ok = self.geometry.ideal_from_local(local_xyz)
        xy = np.where(ok[:, None], xy, 0.0)
        px = self.model.measured_from_ideal(xy)
        return px, self._valid(px, ok)

    def block(self, e_m: np.ndarray, n_m: np.ndarray, heights: np.ndarray, exact_heights) -> BlockPixels:
        """Scan px and validity (bh × bw) of the output pixels (E[j], N[i]) with their heights, by the
        lattice (``lattice.LatticeProjector.project``), and how it was computed."""
        assert self.lattice is not None, "PhotoProjector needs the frame for blocks"
        proj = self.lattice.project(e_m, n_m, heights, exact_heights)
        col, row = proj.col.ravel(), proj.row.ravel()
        valid = proj.front.ravel().copy()
        unseen = proj.no_height.ravel() if proj.no_height is not None else None
        if unseen is not None:  # tested like the rest, then taken out: which pixels the photo would show
            valid |= unseen
        box = [np.inf, -np.inf, np.inf, -np.inf]
        for s in range(0, valid.size, CHUNK_PX):
            sl = slice(s, s + CHUNK_PX)
            ok = self._valid_xy(col[sl], row[sl], valid[sl])
            if unseen is not None:
                unseen[sl] &= ok
                ok &= ~unseen[sl]
            valid[sl] = ok
            if ok.any():
                c, r = col[sl], row[sl]
                box = [min(box[0], np.min(c, where=ok, initial=np.inf)),
                       max(box[1], np.max(c, where=ok, initial=-np.inf)),
                       min(box[2], np.min(r, where=ok, initial=np.inf)),
                       max(box[3], np.max(r, where=ok, initial=-np.inf))]
        return BlockPixels(col, row, valid, proj, tuple(box) if np.isfinite(box).all() else None,
                           unseen if unseen is not None and unseen.any() else None)

    def values(self, px: np.ndarray, ok: np.ndarray, method: str) -> tuple[np.ndarray, np.ndarray]:
        """Resampled scan values (bands × N) at scan px (N×2) where ``ok``; returns (values, valid)."""
        vals = np.zeros((self.scan.n_bands, len(px)))
        valid = np.zeros(len(px), bool)
        idx = np.flatnonzero(ok)
        if idx.size:
            v, good = sample(self.scan, px[idx, 0], px[idx, 1], method, self.level)
            vals[:, idx] = v
            valid[idx] = good
        return vals, valid

    def block_values(self, b: BlockPixels, method: str, where: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
        """Resampled scan values (bands × N) and validity (N,) of a block's valid pixels (and
        ``where``, when given), from one window of the scan read once."""
        ok = b.valid if where is None else b.valid & where
        n = ok.size
        if b.box is None or not ok.any():
            return np.zeros((self.scan.n_bands, n)), np.zeros(n, bool)
        fx, fy = self.scan.level_factor(self.level)
        reach = (1, 3) if method == "cubic" else (0, 2)
        c0, r0 = int(np.floor(b.box[0] / fx - 0.5)) - reach[0], int(np.floor(b.box[2] / fy - 0.5)) - reach[0]
        c1, r1 = int(np.floor(b.box[1] / fx - 0.5)) + reach[1], int(np.floor(b.box[3] / fy - 0.5)) + reach[1]
        if (c1 - c0) * (r1 - r0) > MAX_WINDOW_PX:  # a coarse GSD on a scan without overviews: windows split
            idx = np.flatnonzero(ok)
            px = np.column_stack([b.col[idx], b.row[idx]])
            vals = np.zeros((self.scan.n_bands, n))
            valid = np.zeros(n, bool)
            vals[:, idx], valid[idx] = sample(self.scan, px[:, 0], px[:, 1], method, self.level)
            return vals, valid
        window = SampleWindow(self.scan, c0, r0, c1 - c0, r1 - r0, self.level, single=True)
        vals = np.empty((self.scan.n_bands, n), np.float32 if window.single else np.float64)
        valid = np.empty(n, bool)
        safe_c, safe_r = b.box[0], b.box[2]  # a position inside the window for the pixels left out
        for s in range(0, n, CHUNK_PX):
            sl = slice(s, s + CHUNK_PX)
            o = ok[sl]
            v, good = window.sample(np.where(o, b.col[sl], safe_c), np.where(o, b.row[sl], safe_r), method)
            vals[:, sl] = v
            valid[sl] = good & o
        return vals, valid


@dataclass
class BlockPixels:
    """Scan px of a block's pixels (flat, row by row), which are valid, how they were computed, and
    the box (col min, col max, row min, row max) of the valid ones (None: none)."""

    col: np.ndarray
    row: np.ndarray
    valid: np.ndarray
    projection: BlockProjection
    box: tuple[float, float, float, float] | None
    no_height: np.ndarray | None = None  # (flat) pixels on the photo's format whose ground has no height

    @property
    def no_height_px(self) -> int:
        return int(self.no_height.sum()) if self.no_height is not None else 0
