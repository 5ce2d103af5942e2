"""The terrain from the solved stereo models: ``make_dem(DemRequest(...)) -> DemResult``.

    from aerotri_core.dem import DemRequest, make_dem
    result = make_dem(DemRequest("project.toml", "run", "dem", gsd_m=2.0))

Modules, in the order of the work: ``pairs`` (which photos make models), ``masks`` (what of a
photo can be matched), ``epipolar`` (the rectification through the solved image chain),
``matching`` (SGM or correlation, left–right check, least-squares sub-pixel and its σ),
``triangulation`` (forward intersection with σ_H), ``fusion`` (median, MAD, count and σ per
cell), ``writing`` (the rasters, the fill), ``run`` (the driver). docs/format.md §11.
"""

from .request import FILL_CODES, DemRequest, DemResult, ModelReport
from .run import make_dem

__all__ = ["FILL_CODES", "DemRequest", "DemResult", "ModelReport", "make_dem"]
