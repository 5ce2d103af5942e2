"""What of a photo can be matched: the format less its edge, away from the fiducial marks, on the scan.

Film: the format is the box of the calibrated fiducial marks, less ``edge_mask_mm`` (the film
edge, and the data strip — clock, altimeter, frame number — which lies outside the marks'
box); a round patch of ``fiducial_mask_mm`` around every mark is left out too. Digital: the
sensor less the edge. A position must also lie on the scan. These are the rules of the
orthophoto (docs/format.md §8.1), applied here to the scan positions of rectified pixels.
"""

from __future__ import annotations

import numpy as np

from ..imaging.photo import PhotoGeometry
from ..project import CameraKind


class FormatMask:
    """The matchable part of one photo, tested at measured (scan px) positions."""

    def __init__(self, geometry: PhotoGeometry, scan_size_px: tuple[int, int], fiducial_mask_mm: float,
                 edge_mask_mm: float):
        self.geometry = geometry
        self.model = geometry.model
        cam = geometry.model.camera
        self.film = cam.kind == CameraKind.FILM
        if self.film:
            fid = np.array(list(cam.fiducials_mm.values()), float)
            self.lo_mm, self.hi_mm = fid.min(axis=0) + edge_mask_mm, fid.max(axis=0) - edge_mask_mm
            self.marks_mm = fid
        else:
            half = np.array(cam.image_size_px, float) * cam.pixel_size_mm / 2
            self.lo_mm, self.hi_mm = -half + edge_mask_mm, half - edge_mask_mm
            self.marks_mm = np.zeros((0, 2))
        self.fiducial_mask_mm = float(fiducial_mask_mm)
        self.width, self.height = scan_size_px

    def pixel_mm(self) -> float:
        """A scan pixel on the photo, mm."""
        if self.film:
            return float(self.model.film_io().unit_mm())
        return float(self.model.camera.pixel_size_mm)

    def edge_mm(self, n_per_side: int = 16) -> np.ndarray:
        """Points along the edge of the matchable format, fiducial (or sensor) mm (K×2), in order."""
        (x0, y0), (x1, y1) = self.lo_mm, self.hi_mm
        t = np.linspace(0.0, 1.0, n_per_side + 1)[:-1]
        return np.vstack([np.column_stack([x0 + (x1 - x0) * t, np.full_like(t, y0)]),
                          np.column_stack([np.full_like(t, x1), y0 + (y1 - y0) * t]),
                          np.column_stack([x1 - (x1 - x0) * t, np.full_like(t, y1)]),
                          np.column_stack([np.full_like(t, x0), y1 - (y1 - y0) * t])])

    def valid(self, px: np.ndarray) -> np.ndarray:
        """Whether each measured position (N×2, scan px) is matchable."""
        px = np.asarray(px, float).reshape(-1, 2)
        ok = np.isfinite(px).all(axis=1)
        fid = self.model.fiducial_mm_from_measured(np.where(ok[:, None], px, 0.0))
        with np.errstate(invalid="ignore"):
            ok &= (fid >= self.lo_mm).all(axis=1) & (fid <= self.hi_mm).all(axis=1)
            if ok.any():
                f_lo, f_hi = fid[ok].min(axis=0), fid[ok].max(axis=0)
                r = self.fiducial_mask_mm
                for m in self.marks_mm:
                    if (m + r < f_lo).any() or (m - r > f_hi).any():
                        continue  # no position near this mark
                    ok &= (fid[:, 0] - m[0]) ** 2 + (fid[:, 1] - m[1]) ** 2 > r * r
            ok &= (px[:, 0] >= 0) & (px[:, 1] >= 0) & (px[:, 0] <= self.width) & (px[:, 1] <= self.height)
        return ok
