"""The reference orthophoto in the project CRS: opened, checked, reprojected where needed.

``ReferenceImage.open(path, project_crs, extent, work_dir)``:

* a reference without a CRS is refused (its E, N would be guesses), as is a LOCAL project
  (there is no reference for an engineering frame);
* a reference in another CRS, or with a rotated grid, is reprojected by GDAL (``gdal.Warp``,
  bilinear) into the project CRS over ``extent`` (the block with a margin), at the reference's
  own pixel size carried into the project CRS, into ``work_dir`` (a temporary folder);
* a reference much finer than the scans' pixel on the ground (``min_gsd_m``: a 20 cm national
  orthophoto for 1 m archive scans) is resampled to that pixel (``gdal.Warp``, average): the
  matching compares like with like, and the orthophotos of the rounds stay the scans' size;
* ``coverage(points)`` says which ground positions it has data for (the caller names the
  photos that are not covered).

Windows are read through ``grids.on_grid``; the reference is never read whole.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry.crs import is_local
from ..raster import GridSpec, open_raster
from .grids import GridImage, on_grid

FINER = 1.5  # a reference finer than the scans' ground pixel by more than this is resampled to it


class ReferenceImage:
    """A north-up reference raster in the project CRS (``grid``: its own, ``gsd_m``: its pixel)."""

    def __init__(self, path: Path, reader, grid: GridSpec, source: Path, reprojected: bool):
        self.path, self.reader, self.grid = path, reader, grid
        self.source = source  # the file the user gave
        self.reprojected = reprojected
        self.gsd_m = grid.gsd_m

    @classmethod
    def open(cls, path, project_crs: str, extent: tuple[float, float, float, float], work_dir: Path,
             what: str = "reference", min_gsd_m: float = 0.0) -> ReferenceImage:
        """:param extent: (E min, N min, E max, N max) in the project CRS that must be read.
        :param min_gsd_m: a reference finer than this by more than ``FINER`` is resampled to it."""
        import pyproj

        source = Path(path)
        reader = open_raster(source, what)
        try:
            if not reader.wkt:
                raise InputError(f"{what} {source} has no CRS; assign one (e.g. gdal_edit.py -a_srs EPSG:…) — its "
                                 "E, N would be guesses")
            if is_local(project_crs):
                raise InputError(f"{what} {source}: the project is LOCAL (an engineering frame); control from a "
                                 "reference needs a project in a CRS the reference can be transformed into")
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    ref_crs = pyproj.CRS.from_wkt(reader.wkt)
                    prj = pyproj.CRS.from_user_input(project_crs)
                except pyproj.exceptions.CRSError as exc:
                    raise InputError(f"{what} {source}: its CRS is not one pyproj knows: {exc}") from None
            grid = reader.grid()
            same = ref_crs.equals(prj, ignore_axis_order=True)
            gsd = grid.gsd_m if same and grid is not None else _gsd_in(reader, ref_crs, prj, extent)
            coarser = min_gsd_m > FINER * gsd
            if same and grid is not None and not coarser:
                return cls(source, reader, grid, source, False)
            gsd = max(gsd, min_gsd_m)
        except BaseException:
            reader.close()
            raise
        reader.close()
        warped = _warp(source, prj.to_wkt(), extent, gsd, Path(work_dir) / "reference_in_project_crs.tif", what,
                       "average" if coarser else "bilinear")
        reader = open_raster(warped, what)
        grid = reader.grid()
        assert grid is not None  # gdal.Warp writes a north-up grid
        return cls(warped, reader, grid, source, True)

    def on_grid(self, grid: GridSpec) -> GridImage:
        return on_grid(self.reader, self.grid, grid)

    def covered(self, e_m: np.ndarray, n_m: np.ndarray) -> np.ndarray:
        """Whether each position lies on the reference and has data there (a coarse look)."""
        e_m, n_m = np.atleast_1d(np.asarray(e_m, float)), np.atleast_1d(np.asarray(n_m, float))
        col, row = self.grid.pixel_of(e_m, n_m)
        inside = (col >= 0) & (row >= 0) & (col < self.grid.width) & (row < self.grid.height)
        out = np.zeros(e_m.shape, bool)
        idx = np.flatnonzero(inside)
        for i in idx:  # a few dozen positions: one 3 × 3 read each
            _, ok = self.reader.read(int(col[i]) - 1, int(row[i]) - 1, 3, 3)
            out[i] = bool(ok[1, 1])
        return out

    def close(self) -> None:
        self.reader.close()


def _gsd_in(reader, ref_crs, prj, extent) -> float:
    """The reference's pixel carried into the project CRS (m), at the middle of ``extent``."""
    import pyproj

    gt = reader.geotransform
    if gt is None:
        raise InputError(f"reference {reader.path} has a CRS but no geotransform")
    px = math.hypot(gt[1], gt[2]), math.hypot(gt[4], gt[5])
    size = math.sqrt(px[0] * px[1])
    to_ref = pyproj.Transformer.from_crs(prj, ref_crs, always_xy=True)
    to_prj = pyproj.Transformer.from_crs(ref_crs, prj, always_xy=True)
    e, n = 0.5 * (extent[0] + extent[2]), 0.5 * (extent[1] + extent[3])
    x, y = to_ref.transform(e, n)
    e1, n1 = to_prj.transform(x + size, y)
    e2, n2 = to_prj.transform(x, y + size)
    gsd = math.sqrt(math.hypot(e1 - e, n1 - n) * math.hypot(e2 - e, n2 - n))
    if not (math.isfinite(gsd) and gsd > 0):
        raise InputError(f"reference {reader.path}: its pixel cannot be carried into the project CRS (the block "
                         "lies outside the reference's CRS?)")
    return gsd


def _warp(source: Path, wkt: str, extent, gsd: float, out: Path, what: str, resampling: str) -> Path:
    from osgeo import gdal

    out.parent.mkdir(parents=True, exist_ok=True)
    x0, y0 = math.floor(extent[0] / gsd) * gsd, math.floor(extent[1] / gsd) * gsd
    x1, y1 = math.ceil(extent[2] / gsd) * gsd, math.ceil(extent[3] / gsd) * gsd
    gdal.PushErrorHandler("CPLQuietErrorHandler")
    try:
        ds = gdal.Warp(str(out), str(source), format="GTiff", dstSRS=wkt, outputBounds=(x0, y0, x1, y1),
                       xRes=gsd, yRes=gsd, resampleAlg=resampling, dstAlpha=True, multithread=False,
                       creationOptions=["TILED=YES", "COMPRESS=DEFLATE", "BIGTIFF=IF_SAFER"])
        err = gdal.GetLastErrorMsg()
    finally:
        gdal.PopErrorHandler()
    if ds is None:
        raise InputError(f"{what} {source} cannot be reprojected into the project CRS: {err or 'GDAL failed'}")
    ds.BuildOverviews("AVERAGE", [f for f in (2, 4, 8, 16, 32) if max(ds.RasterXSize, ds.RasterYSize) / f >= 128])
    ds = None
    return out
