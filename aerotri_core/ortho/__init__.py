"""Orthophotos from a solved block: ``orthorectify(OrthoRequest(...)) -> OrthoResult``.

DEM (any CRS) → the solver's collinearity and image corrections → film mm → the inverse
interior orientation → scan pixels → resampling from windowed GDAL reads; per photo rasters
and a mosaic with Voronoi seamlines. See ``run.py``.
"""

from __future__ import annotations

from .request import RESAMPLING, OrthoRequest, OrthoResult
from .run import orthorectify, read_solution

__all__ = ["RESAMPLING", "OrthoRequest", "OrthoResult", "orthorectify", "read_solution"]
