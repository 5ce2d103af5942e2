"""GDAL windows, overviews, resampling and tiled GeoTIFF writing (the only module that calls GDAL).

Reading: every dataset is opened read-only with GDAL's PAM switched off for this thread
(``GDAL_PAM_ENABLED=NO``), so reading an archive scan never writes an ``.aux.xml`` beside
it. Reads are windows of one overview level; nothing reads a whole band.

Writing: tiled (256 × 256), DEFLATE-compressed GeoTIFF with ``BIGTIFF=IF_SAFER``, an alpha
band where asked, and internal overviews (AVERAGE, or NEAREST for classes) built when the
writer is closed. Blocks
should be written aligned to the tiles (offsets and sizes multiples of ``TILE_PX``) so that
every compressed tile is written once.

Resampling (``sample``): bilinear, or cubic convolution with a = −0.5 (Keys 1981, "Cubic
convolution interpolation for digital image processing", IEEE Trans. ASSP 29(6)), at
continuous pixel positions (pixel centres at i + 0.5).
"""

from __future__ import annotations

import math
import os
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

TILE_PX = 256
MAX_WINDOW_PX = 4096 * 4096  # a larger read is split into pieces


def have_gdal() -> bool:
    """True where ``osgeo.gdal`` imports (GDAL is needed for every raster operation)."""
    try:
        from osgeo import gdal  # noqa: F401
    except ImportError:
        return False
    return True


def _gdal():
    try:
        from osgeo import gdal
    except ImportError as exc:  # pragma: no cover - GDAL comes with QGIS and Debian's python3-gdal
        raise InputError("rasters need GDAL's Python bindings (osgeo.gdal, Debian: python3-gdal)") from exc
    return gdal


@contextmanager
def _quiet_no_pam():
    """GDAL errors into the last-error slot instead of stderr; no PAM (.aux.xml) for this thread."""
    gdal = _gdal()
    old = gdal.GetThreadLocalConfigOption("GDAL_PAM_ENABLED", None)
    gdal.SetThreadLocalConfigOption("GDAL_PAM_ENABLED", "NO")
    gdal.PushErrorHandler("CPLQuietErrorHandler")
    gdal.ErrorReset()
    try:
        yield gdal
    finally:
        gdal.PopErrorHandler()
        gdal.SetThreadLocalConfigOption("GDAL_PAM_ENABLED", old)


@dataclass(frozen=True)
class GridSpec:
    """A north-up grid in a CRS: the top-left corner (``x0_m``, ``y0_m``), the square pixel
    size ``gsd_m`` and the size in pixels. Pixel (col, row) covers
    [x0 + col·gsd, x0 + (col+1)·gsd] × [y0 − (row+1)·gsd, y0 − row·gsd]."""

    x0_m: float
    y0_m: float
    gsd_m: float
    width: int
    height: int

    def geotransform(self) -> tuple[float, float, float, float, float, float]:
        return (self.x0_m, self.gsd_m, 0.0, self.y0_m, 0.0, -self.gsd_m)

    def centres(self, col0: int, row0: int, w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
        """E, N (h × w, metres) of the centres of the pixels of a window."""
        e = self.x0_m + (col0 + np.arange(w) + 0.5) * self.gsd_m
        n = self.y0_m - (row0 + np.arange(h) + 0.5) * self.gsd_m
        return np.meshgrid(e, n)

    def pixel_of(self, e_m: np.ndarray, n_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Continuous (col, row) of positions (pixel centres at i + 0.5)."""
        return (np.asarray(e_m) - self.x0_m) / self.gsd_m, (self.y0_m - np.asarray(n_m)) / self.gsd_m

    def window(self, col0: int, row0: int, w: int, h: int) -> GridSpec:
        """The sub-grid of a window."""
        return GridSpec(self.x0_m + col0 * self.gsd_m, self.y0_m - row0 * self.gsd_m, self.gsd_m, w, h)


class RasterReader:
    """A raster opened read-only: size, bands, georeferencing, windows of any overview level.

    :param path: any raster GDAL reads (TIFF, BigTIFF, JPEG, …).
    :param what: how the raster is named in error messages ("scan of photo 1001", "DEM").
    """

    def __init__(self, path, what: str = "raster"):
        self.path = Path(path)
        self.what = what
        if not self.path.is_file():
            raise InputError(f"{what} {self.path} does not exist")
        with _quiet_no_pam() as gdal:
            ds = gdal.OpenEx(str(self.path), gdal.OF_RASTER | gdal.OF_READONLY)
            if ds is None:
                why = gdal.GetLastErrorMsg() or "unknown format"
                raise InputError(f"{what} {self.path} cannot be read by GDAL: {why}")
        self._ds = ds
        self.width, self.height = ds.RasterXSize, ds.RasterYSize
        alpha_index = None
        for b in range(1, ds.RasterCount + 1):
            if ds.GetRasterBand(b).GetColorInterpretation() == gdal.GCI_AlphaBand:
                alpha_index = b
        self.alpha_band = alpha_index
        self.bands = [b for b in range(1, ds.RasterCount + 1) if b != alpha_index]
        first = ds.GetRasterBand(1)
        from osgeo import gdal_array

        self.dtype = np.dtype(gdal_array.GDALTypeCodeToNumericTypeCode(first.DataType))
        self.nodata = [ds.GetRasterBand(b).GetNoDataValue() for b in self.bands]
        gt = ds.GetGeoTransform(can_return_null=True)
        self.geotransform = tuple(gt) if gt is not None else None
        self.wkt = ds.GetProjection() or ""
        self.overview_sizes = [(first.GetOverview(i).XSize, first.GetOverview(i).YSize)
                               for i in range(first.GetOverviewCount())]

    # -- metadata --------------------------------------------------------------------------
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

    def grid(self) -> GridSpec | None:
        """The grid of a north-up georeferenced raster (None without a geotransform or when rotated)."""
        gt = self.geotransform
        if gt is None or gt[2] != 0 or gt[4] != 0 or gt[1] <= 0 or gt[5] >= 0:
            return None
        if not math.isclose(gt[1], -gt[5], rel_tol=1e-9):
            return None
        return GridSpec(gt[0], gt[3], gt[1], self.width, self.height)

    # -- reading ---------------------------------------------------------------------------
    def read(self, col0: int, row0: int, w: int, h: int, level: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """One window of an overview level: (bands × h × w array in the raster's type, valid h × w).

        The window may reach beyond the raster: the part outside is 0 and not valid. Nodata
        values, a zero alpha and a zero mask (GDAL's per-dataset mask band) are not valid either.
        """
        if level == 0:
            width, height = self.width, self.height
        else:
            width, height = self.overview_sizes[level - 1]
        out = np.zeros((len(self.bands), h, w), dtype=self.dtype)
        valid = np.zeros((h, w), dtype=bool)
        c0, r0 = max(col0, 0), max(row0, 0)
        c1, r1 = min(col0 + w, width), min(row0 + h, height)
        if c1 <= c0 or r1 <= r0:
            return out, valid
        sl = (slice(r0 - row0, r1 - row0), slice(c0 - col0, c1 - col0))
        valid[sl] = True
        with _quiet_no_pam() as gdal:
            for k, b in enumerate(self.bands):
                band = self._band(b, level)
                arr = band.ReadAsArray(c0, r0, c1 - c0, r1 - r0)
                if arr is None:
                    raise InputError(f"{self.what} {self.path}: reading failed: {gdal.GetLastErrorMsg()}")
                out[k][sl] = arr
                nd = self.nodata[k]
                if nd is not None and not math.isnan(nd):
                    valid[sl] &= arr != nd
                elif nd is not None:
                    valid[sl] &= ~np.isnan(arr)
            first = self._band(self.bands[0], level)
            flags = first.GetMaskFlags()
            if self.alpha_band is not None:
                a = self._band(self.alpha_band, level).ReadAsArray(c0, r0, c1 - c0, r1 - r0)
                valid[sl] &= a > 0
            elif flags & gdal.GMF_PER_DATASET and not flags & (gdal.GMF_ALL_VALID | gdal.GMF_NODATA):
                m = first.GetMaskBand().ReadAsArray(c0, r0, c1 - c0, r1 - r0)  # an internal/external mask
                valid[sl] &= m > 0
        return out, valid

    def _band(self, b: int, level: int):
        band = self._ds.GetRasterBand(b)
        return band if level == 0 else band.GetOverview(level - 1)

    def close(self) -> None:
        if self._ds is not None:
            with _quiet_no_pam():
                self._ds = None

    def __enter__(self) -> RasterReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _keys_weights(t: np.ndarray) -> np.ndarray:
    """Cubic convolution weights (a = −0.5, Keys 1981) of the 4 neighbours at offsets −1, 0, 1, 2."""
    a = -0.5

    def near(x):
        return (a + 2) * x**3 - (a + 3) * x**2 + 1

    def far(x):
        return a * x**3 - 5 * a * x**2 + 8 * a * x - 4 * a

    return np.stack([far(1 + t), near(t), near(1 - t), far(2 - t)])


def sample(reader: RasterReader, cols: np.ndarray, rows: np.ndarray, method: str = "bilinear",
           level: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Resample at continuous full-resolution pixel positions (any shape S).

    Returns (values: bands × S float64, valid: S bool). A position is valid when it lies on
    the raster and every neighbour the interpolation uses is valid. Reads the window that
    covers the positions from overview ``level`` (split into pieces when it is large).
    """
    cols, rows = np.asarray(cols, dtype=float), np.asarray(rows, dtype=float)
    shape = cols.shape
    c, r = cols.ravel(), rows.ravel()
    values = np.zeros((reader.n_bands, c.size))
    valid = np.zeros(c.size, dtype=bool)
    fx, fy = reader.level_factor(level)
    width, height = (reader.width, reader.height) if level == 0 else reader.overview_sizes[level - 1]
    u, v = c / fx, r / fy
    inside = np.isfinite(u) & np.isfinite(v) & (u >= 0) & (v >= 0) & (u <= width) & (v <= height)
    idx = np.flatnonzero(inside)
    if idx.size:
        _sample_into(reader, u[idx], v[idx], method, level, width, height, values, valid, idx)
    return values.reshape((reader.n_bands, *shape)), valid.reshape(shape)


def _sample_into(reader, u, v, method, level, width, height, values, valid, idx) -> None:
    reach = (1, 3) if method == "cubic" else (0, 2)  # neighbours below / above the base index
    x, y = u - 0.5, v - 0.5  # continuous index: pixel centres at integers
    ix, iy = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    c0, r0 = int(ix.min()) - reach[0], int(iy.min()) - reach[0]
    c1, r1 = int(ix.max()) + reach[1], int(iy.max()) + reach[1]
    if (c1 - c0) * (r1 - r0) > MAX_WINDOW_PX and idx.size > 1:  # split along the longer side
        key = x if (c1 - c0) >= (r1 - r0) else y
        order = np.argsort(key, kind="stable")
        half = order.size // 2
        for part in (order[:half], order[half:]):
            _sample_into(reader, u[part], v[part], method, level, width, height, values, valid, idx[part])
        return
    data, ok = reader.read(c0, r0, c1 - c0, r1 - r0, level)
    # edge pixels: the raster's own border is replicated, so positions on the raster stay valid
    tx, ty = x - ix, y - iy
    if method == "cubic":
        wx, wy = _keys_weights(tx), _keys_weights(ty)
        offsets = range(-1, 3)
    elif method == "bilinear":
        wx, wy = np.stack([1 - tx, tx]), np.stack([1 - ty, ty])
        offsets = range(0, 2)
    else:
        raise InputError(f"resampling must be bilinear or cubic, got {method!r}")
    acc = np.zeros((data.shape[0], u.size))
    good = np.ones(u.size, dtype=bool)
    hw, hh = data.shape[2], data.shape[1]
    flat_data, flat_ok = data.reshape(data.shape[0], -1), ok.ravel()
    rows_at = [np.clip(np.clip(iy + oy, 0, height - 1) - r0, 0, hh - 1) * hw for oy in offsets]
    cols_at = [np.clip(np.clip(ix + ox, 0, width - 1) - c0, 0, hw - 1) for ox in offsets]
    for j, rr in enumerate(rows_at):
        for i, cc in enumerate(cols_at):
            flat = rr + cc
            w = wx[i] * wy[j]
            acc += flat_data[:, flat] * w
            good &= flat_ok[flat] | (w == 0)
    values[:, idx] = acc
    valid[idx] = good


class GeoTiffWriter:
    """A tiled, compressed GeoTIFF written block by block; overviews built on ``close``.

    :param path: the file to write (replaced if it exists).
    :param width, height: size in pixels.
    :param n_bands: bands of data (an alpha band comes in addition with ``alpha=True``).
    :param dtype: numpy type of the data (uint8, uint16, float32, …).
    :param grid: georeferencing (None: a plain image in pixel space, e.g. a scan).
    :param wkt: the CRS (empty: none).
    :param nodata: the nodata value of the data bands (None: none).
    :param overview_resampling: how the overviews are made (GDAL's names): ``AVERAGE``, or
        ``NEAREST`` / ``MODE`` for classes (codes must not be averaged).
    """

    def __init__(self, path, width: int, height: int, n_bands: int = 1, dtype=np.uint8,
                 grid: GridSpec | None = None, wkt: str = "", nodata: float | None = None,
                 alpha: bool = False, compress: str = "DEFLATE", overview_resampling: str = "AVERAGE"):
        gdal = _gdal()
        from osgeo import gdal_array

        self.path = Path(path)
        self.dtype = np.dtype(dtype)
        self.n_bands, self.alpha = n_bands, alpha
        self.overview_resampling = overview_resampling
        self.width, self.height = int(width), int(height)
        integer = np.issubdtype(self.dtype, np.integer)
        opts = ["TILED=YES", f"BLOCKXSIZE={TILE_PX}", f"BLOCKYSIZE={TILE_PX}", f"COMPRESS={compress}",
                "BIGTIFF=IF_SAFER", f"PREDICTOR={2 if integer else 3}"]
        total = n_bands + (1 if alpha else 0)
        if alpha:
            opts.append("ALPHA=YES")
        if n_bands == 3 and self.dtype == np.uint8:
            opts.append("PHOTOMETRIC=RGB")
        elif total > 1:
            opts += ["PHOTOMETRIC=MINISBLACK", "INTERLEAVE=PIXEL"]
        gtype = gdal_array.NumericTypeCodeToGDALTypeCode(self.dtype.type)
        with _quiet_no_pam():
            drv = gdal.GetDriverByName("GTiff")
            if self.path.exists():
                drv.Delete(str(self.path))
            ds = drv.Create(str(self.path), self.width, self.height, total, gtype, options=opts)
            if ds is None:
                raise InputError(f"{self.path} cannot be created: {gdal.GetLastErrorMsg()}")
            if grid is not None:
                ds.SetGeoTransform(grid.geotransform())
            if wkt:
                ds.SetProjection(wkt)
            if alpha:
                ds.GetRasterBand(total).SetColorInterpretation(gdal.GCI_AlphaBand)
            if nodata is not None:
                for b in range(1, n_bands + 1):
                    ds.GetRasterBand(b).SetNoDataValue(float(nodata))
        self._ds = ds

    def write(self, col0: int, row0: int, data: np.ndarray, alpha: np.ndarray | None = None) -> None:
        """Write a block: ``data`` bands × h × w (or h × w for one band); ``alpha`` h × w (0 or 255)."""
        data = np.asarray(data)
        if data.ndim == 2:
            data = data[None]
        with _quiet_no_pam() as gdal:
            for k in range(self.n_bands):
                if self._ds.GetRasterBand(k + 1).WriteArray(data[k].astype(self.dtype, copy=False), col0, row0):
                    raise InputError(f"{self.path}: writing failed: {gdal.GetLastErrorMsg()}")
            if self.alpha:
                a = np.full(data.shape[1:], 255, np.uint8) if alpha is None else alpha
                if self._ds.GetRasterBand(self.n_bands + 1).WriteArray(a.astype(self.dtype, copy=False), col0, row0):
                    raise InputError(f"{self.path}: writing failed: {gdal.GetLastErrorMsg()}")

    def close(self, overviews: bool = True) -> None:
        """Build the overviews (factors 2, 4, … down to one tile), flush and close."""
        if self._ds is None:
            return
        with _quiet_no_pam() as gdal:
            if overviews:
                factors, f = [], 2
                while max(self.width, self.height) / f >= TILE_PX / 2:
                    factors.append(f)
                    f *= 2
                if factors:
                    self._ds.FlushCache()
                    if self._ds.BuildOverviews(self.overview_resampling, factors) != 0:
                        raise InputError(f"{self.path}: overviews failed: {gdal.GetLastErrorMsg()}")
            self._ds.FlushCache()
            self._ds = None

    def abort(self) -> None:
        """Close and delete the unfinished file."""
        with _quiet_no_pam():
            self._ds = None
        try:
            os.remove(self.path)
        except OSError:
            pass

    def __enter__(self) -> GeoTiffWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def open_raster(path, what: str = "raster") -> RasterReader:
    """Open a raster read-only (no ``.aux.xml`` is written beside it)."""
    return RasterReader(path, what)


OVERVIEW_MIN_PX = 2048  # scans larger than this on their longer side get overviews when they have none


def open_scan(path, what: str = "scan") -> RasterReader:
    """Open a scan read-only; a scan without overviews that is larger than OVERVIEW_MIN_PX gets
    external overviews built once (``<scan>.ovr`` beside it, averaged, DEFLATE; the scan itself
    is not changed, no ``.aux.xml`` is written). Where the folder cannot be written, the scan is
    read without overviews (full-resolution windows: slower, the same results)."""
    reader = RasterReader(path, what)
    if reader.overview_sizes or max(reader.width, reader.height) <= OVERVIEW_MIN_PX:
        return reader
    factors, f = [], 2
    while max(reader.width, reader.height) / f >= 256:
        factors.append(f)
        f *= 2
    reader.close()
    built = False
    with _quiet_no_pam() as gdal:
        old = {k: gdal.GetConfigOption(k) for k in ("COMPRESS_OVERVIEW", "GDAL_TIFF_OVR_BLOCKSIZE")}
        gdal.SetConfigOption("COMPRESS_OVERVIEW", "DEFLATE")
        gdal.SetConfigOption("GDAL_TIFF_OVR_BLOCKSIZE", "256")
        try:
            ds = gdal.OpenEx(str(reader.path), gdal.OF_RASTER | gdal.OF_READONLY)
            if ds is not None:
                built = ds.BuildOverviews("AVERAGE", factors) == 0
                ds = None
        finally:
            for k, v in old.items():
                gdal.SetConfigOption(k, v)
    if not built:  # a read-only folder: no overviews, still correct
        ovr = Path(str(reader.path) + ".ovr")
        if ovr.exists() and ovr.stat().st_size == 0:
            ovr.unlink(missing_ok=True)
    return RasterReader(path, what)


def polygonize_labels(labels: np.ndarray, grid: GridSpec, wkt: str, names: list[str], path,
                      layer_name: str = "seamlines") -> int:
    """Polygons of the regions of equal label (h × w int; −1: none) as GeoJSON with a ``photo``
    attribute (``names[label]``), in the grid's CRS. Returns the number of polygons written."""
    gdal = _gdal()
    from osgeo import ogr, osr

    h, w = labels.shape
    with _quiet_no_pam():
        mem = gdal.GetDriverByName("MEM").Create("", w, h, 1, gdal.GDT_Int32)
        mem.SetGeoTransform(grid.geotransform())
        band = mem.GetRasterBand(1)
        band.WriteArray(labels.astype(np.int32))
        band.SetNoDataValue(-1)
        srs = None
        if wkt:
            srs = osr.SpatialReference()
            srs.ImportFromWkt(wkt)
            srs.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
        tmp = ogr.GetDriverByName("Memory").CreateDataSource("labels")
        lyr = tmp.CreateLayer("labels", srs, ogr.wkbPolygon)
        lyr.CreateField(ogr.FieldDefn("label", ogr.OFTInteger))
        if gdal.Polygonize(band, band.GetMaskBand(), lyr, 0, [], callback=None) != 0:
            raise InputError(f"{path}: polygonizing the seamlines failed: {gdal.GetLastErrorMsg()}")
        drv = ogr.GetDriverByName("GeoJSON")
        if Path(path).exists():
            drv.DeleteDataSource(str(path))
        out = drv.CreateDataSource(str(path))
        if out is None:
            raise InputError(f"{path} cannot be created: {gdal.GetLastErrorMsg()}")
        olyr = out.CreateLayer(layer_name, srs, ogr.wkbMultiPolygon)
        olyr.CreateField(ogr.FieldDefn("photo", ogr.OFTString))
        merged: dict[int, Any] = {}  # ogr.Geometry
        for feat in lyr:
            k = feat.GetField("label")
            g = feat.GetGeometryRef().Clone()
            merged[k] = g if k not in merged else merged[k].Union(g)
        for k in sorted(merged):
            f = ogr.Feature(olyr.GetLayerDefn())
            f.SetField("photo", names[k])
            f.SetGeometry(ogr.ForceToMultiPolygon(merged[k]))
            olyr.CreateFeature(f)
        out = None
        tmp = None
        mem = None
    return len(merged)


def fill_nodata(path, max_distance_px: float) -> None:
    """Fill the nodata cells of band 1 of a GeoTIFF in place from their valid surroundings: GDAL's
    FillNodata (inverse-distance weighting from the four quadrants up to ``max_distance_px``,
    no smoothing), which works by lines and keeps memory bounded for any raster size."""
    with _quiet_no_pam() as gdal:
        ds = gdal.OpenEx(str(path), gdal.OF_RASTER | gdal.OF_UPDATE)
        if ds is None:
            raise InputError(f"{path} cannot be opened to fill its holes: {gdal.GetLastErrorMsg()}")
        band = ds.GetRasterBand(1)
        if gdal.FillNodata(band, None, float(max_distance_px), 0) != 0:
            raise InputError(f"{path}: filling the holes failed: {gdal.GetLastErrorMsg()}")
        ds.FlushCache()
        ds = None


def png_bytes(image: np.ndarray) -> bytes:
    """An 8-bit image (h × w grey, or h × w × 3 RGB, or h × w × 4 RGBA) as PNG bytes (GDAL's PNG driver)."""
    gdal = _gdal()
    a = np.asarray(image)
    if a.ndim == 2:
        a = a[:, :, None]
    h, w, n = a.shape
    name = f"/vsimem/aerotri_png_{os.getpid()}_{id(a)}.png"
    with _quiet_no_pam():
        mem = gdal.GetDriverByName("MEM").Create("", w, h, n, gdal.GDT_Byte)
        for k in range(n):
            mem.GetRasterBand(k + 1).WriteArray(np.ascontiguousarray(a[:, :, k], dtype=np.uint8))
        if n == 4:
            mem.GetRasterBand(4).SetColorInterpretation(gdal.GCI_AlphaBand)
        out = gdal.GetDriverByName("PNG").CreateCopy(name, mem)
        if out is None:
            raise InputError(f"a PNG could not be made: {gdal.GetLastErrorMsg()}")
        out = None
        mem = None
        f = gdal.VSIFOpenL(name, "rb")
        gdal.VSIFSeekL(f, 0, 2)
        size = gdal.VSIFTellL(f)
        gdal.VSIFSeekL(f, 0, 0)
        data = gdal.VSIFReadL(1, size, f)
        gdal.VSIFCloseL(f)
        gdal.Unlink(name)
    return bytes(data)
