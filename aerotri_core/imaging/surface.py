"""The terrain under the photos: a DEM in any CRS, a constant height, or a TIN of the ground points.

Used wherever a ray meets the ground (``imaging.photo.PhotoGeometry.local_on_surface``): the
orthophoto, the prediction of a clicked point, control from a reference, the DEM's fill.

Every surface answers ``heights(e_m, n_m)`` → H in the project CRS's vertical reference (NaN
where it has none), for a block of output pixels at a time.

DEM: the output positions go into the DEM's CRS (pyproj, ``always_xy``), the DEM is sampled
bilinearly from the window that covers them, and when either CRS is compound (has a vertical
datum) the heights go through the 3-D transformation into the project's reference. A DEM
whose CRS is 2-D is taken to be in the project's vertical reference (ellipsoidal heights for a
2-D project CRS, docs/CONVENTIONS.md).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..raster import open_raster, sample


class ConstantSurface:
    def __init__(self, height_m: float):
        if not np.isfinite(height_m):
            raise InputError(f"the constant terrain height must be a finite number of metres, got {height_m!r}")
        self.height_m = float(height_m)
        self.description = f"a constant height of {self.height_m:g} m"

    def heights(self, e_m: np.ndarray, n_m: np.ndarray) -> np.ndarray:
        return np.full(np.shape(e_m), self.height_m)

    def range_m(self) -> tuple[float, float]:
        return self.height_m, self.height_m

    def close(self) -> None:
        pass


class TinSurface:
    """Linear interpolation on the Delaunay triangulation of the ground points; outside their
    convex hull the height of the nearest point."""

    def __init__(self, enh: np.ndarray, source: str):
        from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator

        enh = np.asarray(enh, float)
        enh = enh[np.isfinite(enh).all(axis=1)]
        if len(enh) < 3:
            raise InputError(f"{source}: a surface from the ground points needs at least 3 points with E, N, H; "
                             f"got {len(enh)} (give a DEM or a constant height)")
        self._lin = LinearNDInterpolator(enh[:, :2], enh[:, 2])
        self._near = NearestNDInterpolator(enh[:, :2], enh[:, 2])
        self._range = (float(enh[:, 2].min()), float(enh[:, 2].max()))
        self.description = (f"a TIN through the {len(enh)} triangulated ground points of {source} "
                            "(outside their hull: the nearest point's height)")

    def heights(self, e_m: np.ndarray, n_m: np.ndarray) -> np.ndarray:
        h = self._lin(e_m, n_m)
        out = np.isnan(h)
        if out.any():
            h[out] = self._near(np.asarray(e_m)[out], np.asarray(n_m)[out])
        return h

    def range_m(self) -> tuple[float, float]:
        return self._range

    def close(self) -> None:
        pass


class DemSurface:
    """A DEM raster (any CRS pyproj reads; north-up grid), bilinear."""

    def __init__(self, path, project_crs: str):
        self.path = Path(path)
        self.reader = open_raster(self.path, "DEM")
        try:
            self._set_up(project_crs)
        except BaseException:
            self.reader.close()  # a refused DEM is not left open (a locked file on Windows)
            raise

    def _set_up(self, project_crs: str) -> None:
        import pyproj

        grid = self.reader.grid()
        if grid is None:
            raise InputError(f"DEM {self.path}: a north-up grid with square pixels is needed (no geotransform, "
                             "or a rotated one)")
        self.grid = grid
        local = project_crs.strip().upper() == "LOCAL"
        self._to_dem = self._vertical = None
        if not self.reader.wkt:
            if not local:
                raise InputError(f"DEM {self.path} has no CRS; assign one (e.g. gdal_edit.py -a_srs) — the project "
                                 f"is in {project_crs}")
        else:
            if local:
                raise InputError(f"DEM {self.path} has a CRS but the project is LOCAL; give a DEM in the project's "
                                 "own coordinates without CRS, or a constant height")
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    dem_crs = pyproj.CRS.from_wkt(self.reader.wkt)
                    prj = pyproj.CRS.from_user_input(project_crs)
                    if not dem_crs.equals(prj, ignore_axis_order=True):
                        self._to_dem = pyproj.Transformer.from_crs(prj, dem_crs, always_xy=True)
                    if (dem_crs.is_compound or prj.is_compound) and not dem_crs.equals(prj, ignore_axis_order=True):
                        self._vertical = pyproj.Transformer.from_crs(dem_crs, prj, always_xy=True)
            except pyproj.exceptions.CRSError as exc:
                raise InputError(f"DEM {self.path}: its CRS is not one pyproj knows: {exc}") from None
        self.description = f"the DEM {self.path.name}"
        self._range: tuple[float, float] | None = None

    def heights(self, e_m: np.ndarray, n_m: np.ndarray) -> np.ndarray:
        e_m, n_m = np.asarray(e_m, float), np.asarray(n_m, float)
        if self._to_dem is not None:
            with np.errstate(invalid="ignore"):
                x, y = self._to_dem.transform(e_m, n_m)
            x, y = np.asarray(x), np.asarray(y)
        else:
            x, y = e_m, n_m
        col, row = self.grid.pixel_of(x, y)
        v, ok = sample(self.reader, col, row)
        h = np.where(ok, v[0], np.nan)
        if self._vertical is not None:
            with np.errstate(invalid="ignore"):
                _, _, h = self._vertical.transform(x, y, h)
            h = np.asarray(h, float)
        return h

    def range_m(self) -> tuple[float, float]:
        """The DEM's lowest and highest height (from its coarsest overview: cheap)."""
        if self._range is None:
            level = len(self.reader.overview_sizes)
            w, h = (self.reader.width, self.reader.height) if level == 0 else self.reader.overview_sizes[-1]
            data, ok = self.reader.read(0, 0, w, h, level)
            vals = data[0][ok].astype(float)
            if not vals.size:
                raise InputError(f"DEM {self.path} has no valid heights")
            self._range = (float(vals.min()), float(vals.max()))
        return self._range

    def close(self) -> None:
        self.reader.close()


def surface_for(dem, height_m, project_crs: str, ground_enh: np.ndarray | None, source: str):
    """The surface a request asks for: DEM, constant height, or a TIN of the ground points."""
    if dem is not None and height_m is not None:
        raise InputError("give a DEM or a constant height, not both")
    if dem is not None:
        return DemSurface(dem, project_crs)
    if height_m is not None:
        return ConstantSurface(height_m)
    if ground_enh is None:
        raise InputError(f"{source}: no points.csv for a surface from the ground points; give a DEM or a constant "
                         "height")
    return TinSurface(ground_enh, source)
