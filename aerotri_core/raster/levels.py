"""The overview levels of a raster, from its size and its overviews' sizes: the one piece every
reader behind ``RasterReader``'s interface shares (GDAL's, the in-memory scans, test renderers).

A class using it has ``width``, ``height`` (full-resolution pixels), ``overview_sizes`` ([(w, h)]
of levels 1, 2, …, finest first) and ``bands``.
"""

from __future__ import annotations


class OverviewLevels:
    width: int
    height: int
    overview_sizes: list[tuple[int, int]]
    bands: list[int]

    @property
    def n_bands(self) -> int:
        return len(self.bands)

    def level_factor(self, level: int) -> tuple[float, float]:
        """Full-resolution pixels per pixel of an overview level (0: full resolution)."""
        if level == 0:
            return 1.0, 1.0
        w, h = self.overview_sizes[level - 1]
        return self.width / w, self.height / h

    def level_for(self, factor: float) -> int:
        """The coarsest overview level whose pixels are no larger than ``factor`` full-resolution pixels."""
        best = 0
        for i, (w, _h) in enumerate(self.overview_sizes):
            if self.width / w <= factor * 1.0001:
                best = i + 1
        return best
