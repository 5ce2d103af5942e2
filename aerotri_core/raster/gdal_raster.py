"""GDAL windows, overviews, resampling and tiled GeoTIFF writing (the only module that calls GDAL).

Reading: every dataset is opened read-only with GDAL's PAM switched off for this thread
(``GDAL_PAM_ENABLED=NO``), so reading an archive scan never writes an ``.aux.xml`` beside
it. Reads are windows of one overview level; nothing reads a whole band.

Values are read as GDAL describes them: a float band's NaN is never a valid value (whether or
not a nodata value is declared); a band's scale, offset and unit are exposed
(``RasterReader.scales``, ``offsets``, ``units``) for the callers that need physical values (a
DEM). A reader may be shared by threads: its reads are serialised by a lock.

Writing: tiled (256 × 256) GeoTIFF with ``BIGTIFF=IF_SAFER``, DEFLATE (default) or JPEG
(YCbCr for 3-band RGB), compressed by ``num_threads`` GDAL threads, an alpha band where asked
(with JPEG: an internal mask instead, which JPEG cannot hold in a band), and internal overviews
(AVERAGE, or NEAREST for classes) built once when the writer is closed. A block writes every band
in one call, aligned to the tiles (offsets and sizes multiples of ``TILE_PX``) so that every tile
is compressed once.

Faults: GDAL's errors while writing are collected per call (a Python error handler for this
thread, nothing on stderr) and raised as one ``AerotriError`` naming the file and the fault of
the file system when there is one (disk full, quota, file size limit, permission denied:
``atomic.FAULTS``); the unfinished file is deleted.

Resampling (``sample``): bilinear, or cubic convolution with a = −0.5 (Keys 1981, "Cubic
convolution interpolation for digital image processing", IEEE Trans. ASSP 29(6)), at
continuous pixel positions (pixel centres at i + 0.5); ``sample_separable`` is the same bilinear
interpolation on a grid of positions whose columns and rows are separate (a DEM under a
north-up output grid in its own CRS), as two small matrix products.
"""

from __future__ import annotations

import math
import os
import threading
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import fault_of
from ..errors import AerotriError, InputError
from .levels import OverviewLevels

TILE_PX = 256
MAX_WINDOW_PX = 4096 * 4096  # a larger read is split into pieces
CHUNK_PX = 32768  # positions resampled at a time: the temporaries (≤ 256 KiB each) stay in the cache (and
# below glibc's trim threshold: larger ones are returned to the system and page-faulted in again, each time)
COMPRESSIONS = ("deflate", "jpeg")
JPEG_QUALITY = 90  # GDAL's default is 75; 90 keeps the texture of a scan (a third of DEFLATE's size at 15 µm)
DEFLATE_LEVEL = 1  # GDAL's default is 6; with libdeflate, level 1 writes a 15 600² px orthophoto (and its
# alpha) 10× faster (2.3 s against 25 s, one thread) for a file 4 % larger (249 against 239 MB); 1–12
DEFLATE_LEVELS = (1, 12)  # libdeflate's range (zlib's is 1–9: GDAL clamps)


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


class _Failures:
    """GDAL's failures (CE_Failure, CE_Fatal) of this thread, collected instead of printed."""

    def __init__(self):
        self.messages: list[str] = []

    def __call__(self, err_class, err_no, message) -> None:
        if err_class >= 3 and len(self.messages) < 20:  # CE_Failure = 3, CE_Fatal = 4
            self.messages.append(str(message).strip())


@contextmanager
def _collecting(config: dict[str, str] | None = None):
    """Like ``_quiet_no_pam``, collecting the failures (yields (gdal, failures)); ``config``: thread-local
    configuration options for the duration."""
    gdal = _gdal()
    options = {"GDAL_PAM_ENABLED": "NO", **(config or {})}
    old = {k: gdal.GetThreadLocalConfigOption(k, None) for k in options}
    for k, v in options.items():
        gdal.SetThreadLocalConfigOption(k, v)
    failures = _Failures()
    gdal.PushErrorHandler(failures)
    gdal.ErrorReset()
    try:
        yield gdal, failures
    finally:
        gdal.PopErrorHandler()
        for k, v in old.items():
            gdal.SetThreadLocalConfigOption(k, v)


def write_fault(path, messages: list[str]) -> str:
    """Why writing ``path`` failed, in words: the file system's fault when GDAL's messages (which
    carry the system's ``strerror``), the file-size limit (``ulimit -f``) or the free space tell it
    (with GDAL's first message), else GDAL's own messages."""
    unique = list(dict.fromkeys(m for m in messages if m))
    text = "; ".join(unique)[:400] or "GDAL gave no reason"
    fault = fault_of(None, text) or _limit_or_space(Path(path))
    if fault is None:
        return text
    if fault.startswith("the file size limit"):
        limit = _file_size_limit()
        if limit is not None:
            fault = f"{fault[:-1]}; ulimit -f: {limit} bytes)" if fault.endswith(")") else f"{fault} ({limit} bytes)"
    return f"{fault} (GDAL: {unique[0][:200]})" if unique else fault


def _file_size_limit() -> int | None:
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_FSIZE)
        return None if soft == resource.RLIM_INFINITY else int(soft)
    except (ImportError, OSError, ValueError):
        return None


def _limit_or_space(path: Path) -> str | None:
    soft = _file_size_limit()
    try:
        if soft is not None and path.exists() and path.stat().st_size >= soft - (1 << 20):
            return "the file size limit is reached"
    except OSError:
        pass
    try:
        st = os.statvfs(path.parent)
        if st.f_bavail * st.f_frsize < (1 << 20):
            return "the disk is full (No space left on device)"
    except (AttributeError, OSError):
        pass
    return None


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


class RasterReader(OverviewLevels):
    """A raster opened read-only: size, bands, georeferencing, windows of any overview level.

    :param path: any raster GDAL reads (TIFF, BigTIFF, JPEG, …).
    :param what: how the raster is named in error messages ("scan of photo 1001", "DEM").
    """

    def __init__(self, path, what: str = "raster"):
        self.path = Path(path)
        self.what = what
        self._lock = threading.RLock()
        self._ds: Any = None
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
        self.scales = [ds.GetRasterBand(b).GetScale() for b in self.bands]  # None: not set (1)
        self.offsets = [ds.GetRasterBand(b).GetOffset() for b in self.bands]  # None: not set (0)
        self.units = [ds.GetRasterBand(b).GetUnitType() or "" for b in self.bands]  # "" : not set
        gt = ds.GetGeoTransform(can_return_null=True)
        self.geotransform = tuple(gt) if gt is not None else None
        self.wkt = ds.GetProjection() or ""
        self.overview_sizes = [(first.GetOverview(i).XSize, first.GetOverview(i).YSize)
                               for i in range(first.GetOverviewCount())]

    # -- metadata (n_bands, level_factor, level_for: OverviewLevels) ------------------------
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
        values, NaN (of a float band, declared nodata or not), a zero alpha and a zero mask (GDAL's
        per-dataset mask band) are not valid either. Safe to call from several threads.
        """
        with self._lock:
            return self._read(col0, row0, w, h, level)

    def _read(self, col0: int, row0: int, w: int, h: int, level: int) -> tuple[np.ndarray, np.ndarray]:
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
                if arr.dtype.kind in "fc":  # NaN is no value, declared nodata or not
                    valid[sl] &= np.isfinite(arr)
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
        with self._lock:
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
    window = SampleWindow(reader, c0, r0, c1 - c0, r1 - r0, level)
    for s in range(0, u.size, CHUNK_PX):  # in chunks: the temporaries stay small (no page faults)
        part = slice(s, s + CHUNK_PX)
        acc, good = window.interpolate(x[part], y[part], ix[part], iy[part], method)
        values[:, idx[part]] = acc
        valid[idx[part]] = good


class SampleWindow:
    """One window of one overview level, read once and resampled at many positions (``sample``'s
    interpolation: the raster's border replicated, valid where every neighbour with a non-zero
    weight is). ``col0``, ``row0``, ``w``, ``h`` in the level's pixels.

    :param single: bilinear values in single precision (float32) for data that float32 holds
        exactly (integers of up to 16 bits, float32): half the memory traffic, a value within
        1e-7 relative of the double-precision one (an orthophoto's; ``sample`` stays double).
    """

    def __init__(self, reader: RasterReader, col0: int, row0: int, w: int, h: int, level: int = 0,
                 single: bool = False):
        self.level = level
        self.fx, self.fy = reader.level_factor(level)
        self.width, self.height = (reader.width, reader.height) if level == 0 else reader.overview_sizes[level - 1]
        self.c0, self.r0 = col0, row0
        data, ok = reader.read(col0, row0, w, h, level)
        self.hw, self.hh = data.shape[2], data.shape[1]
        self.all_ok = bool(ok.all())
        if not self.all_ok and data.dtype.kind == "f":  # a NaN with weight 0 would still make the value NaN
            data = np.where(ok[None], data, 0)
        self.single = single and (data.dtype == np.float32 or (data.dtype.kind in "ui" and data.dtype.itemsize <= 2))
        if self.single:
            data = data.astype(np.float32, copy=False)  # once per window, not per neighbour
        self.flat_data, self.flat_ok = data.reshape(data.shape[0], -1), ok.ravel()

    @classmethod
    def covering(cls, reader: RasterReader, cols: np.ndarray, rows: np.ndarray, method: str = "bilinear",
                 level: int = 0) -> SampleWindow | None:
        """The window that covers full-resolution positions (finite ones; None: none is finite)."""
        fx, fy = reader.level_factor(level)
        ok = np.isfinite(cols) & np.isfinite(rows)
        if not ok.any():
            return None
        reach = (1, 3) if method == "cubic" else (0, 2)
        lo_c, hi_c = np.floor(np.nanmin(cols[ok]) / fx - 0.5), np.floor(np.nanmax(cols[ok]) / fx - 0.5)
        lo_r, hi_r = np.floor(np.nanmin(rows[ok]) / fy - 0.5), np.floor(np.nanmax(rows[ok]) / fy - 0.5)
        c0, r0 = int(lo_c) - reach[0], int(lo_r) - reach[0]
        return cls(reader, c0, r0, int(hi_c) + reach[1] - c0, int(hi_r) + reach[1] - r0, level)

    def sample(self, cols: np.ndarray, rows: np.ndarray, method: str = "bilinear") -> tuple[np.ndarray, np.ndarray]:
        """Values (bands × n) and validity (n,) at full-resolution positions (1-D, within the window
        or off the raster: those are not valid)."""
        u, v = np.asarray(cols, float), np.asarray(rows, float)
        if self.fx != 1.0 or self.fy != 1.0:
            u, v = u / self.fx, v / self.fy
        with np.errstate(invalid="ignore"):
            inside = (u >= 0) & (v >= 0) & (u <= self.width) & (v <= self.height)  # False for NaN
        every = bool(inside.all())
        x, y = (u - 0.5, v - 0.5) if every else (np.where(inside, u, 0.5) - 0.5, np.where(inside, v, 0.5) - 0.5)
        ix, iy = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
        acc, good = self.interpolate(x, y, ix, iy, method)
        return acc, (good if every else good & inside)

    def interpolate(self, x, y, ix, iy, method):
        """Values and validity at continuous indices x, y of the level (pixel centres at integers;
        ix, iy = floor)."""
        if method == "cubic":
            offsets = range(-1, 3)
        elif method == "bilinear":
            offsets = range(0, 2)
        else:
            raise InputError(f"resampling must be bilinear or cubic, got {method!r}")
        return _interpolate(self.flat_data, self.flat_ok, self.all_ok, x, y, ix, iy, self.c0, self.r0, self.hw,
                            self.hh, self.width, self.height, offsets, method, self.single)


def _interpolate(flat_data, flat_ok, all_ok, x, y, ix, iy, c0, r0, hw, hh, width, height, offsets, method,
                 single=False):
    """Bilinear or cubic values (bands × n) and validity (n,) at continuous indices x, y of a window."""
    # edge pixels: the raster's own border is replicated, so positions on the raster stay valid
    tx, ty = x - ix, y - iy
    if method == "bilinear":
        if single:
            tx, ty = tx.astype(np.float32), ty.astype(np.float32)
        return _bilinear(flat_data, flat_ok, all_ok, tx, ty, ix, iy, c0, r0, hw, hh, width, height)
    if method == "cubic":
        wx, wy = _keys_weights(tx), _keys_weights(ty)
    else:
        wx, wy = np.stack([1 - tx, tx]), np.stack([1 - ty, ty])
    acc = np.zeros((flat_data.shape[0], x.size))
    good = np.ones(x.size, dtype=bool)
    rows_at = [np.clip(np.clip(iy + oy, 0, height - 1) - r0, 0, hh - 1) * hw for oy in offsets]
    cols_at = [np.clip(np.clip(ix + ox, 0, width - 1) - c0, 0, hw - 1) for ox in offsets]
    one_band = flat_data.shape[0] == 1
    for j, rr in enumerate(rows_at):
        for i, cc in enumerate(cols_at):
            flat = rr + cc
            w = wx[i] * wy[j]
            if one_band:
                acc[0] += flat_data[0].take(flat) * w
            else:
                acc += flat_data[:, flat] * w
            if not all_ok:
                good &= flat_ok.take(flat) | (w == 0)
    return acc, good


def _bilinear(flat_data, flat_ok, all_ok, tx, ty, ix, iy, c0, r0, hw, hh, width, height):
    """``_interpolate``'s bilinear case with the fewest operations: the neighbours (ix, ix + 1) ×
    (iy, iy + 1) clamped to the raster (its border replicated: ix = −1 or width − 1 at the edges
    only) and to the window, the values interpolated along x, then y."""
    ci0, ci1 = np.maximum(ix, 0), np.minimum(ix + 1, width - 1)
    ri0, ri1 = np.maximum(iy, 0), np.minimum(iy + 1, height - 1)
    ci0 -= c0
    ci1 -= c0
    ri0 -= r0
    ri1 -= r0
    if ci0.size and (ci0.min() < 0 or ci1.max() >= hw or ri0.min() < 0 or ri1.max() >= hh):
        for a, n in ((ci0, hw), (ci1, hw), (ri0, hh), (ri1, hh)):
            np.clip(a, 0, n - 1, out=a)
    k00 = ri0 * hw
    k10 = ri1 * hw
    k01 = k00 + ci1
    k11 = k10 + ci1
    k00 += ci0
    k10 += ci0
    single = tx.dtype == np.float32  # SampleWindow(single=True): float32 data and weights
    acc = np.empty((flat_data.shape[0], tx.size), np.float32 if single else np.float64)
    as_float = flat_data.dtype.kind != "f"  # integers (double precision): the differences must not wrap around
    for b in range(flat_data.shape[0]):
        d = flat_data[b]
        v00, v01, v10, v11 = d.take(k00), d.take(k01), d.take(k10), d.take(k11)
        if as_float:
            v00, v01, v10, v11 = (v.astype(np.float64) for v in (v00, v01, v10, v11))
        top = v00 + tx * (v01 - v00)
        acc[b] = top + ty * (v10 + tx * (v11 - v10) - top)
    if all_ok:
        return acc, np.ones(tx.size, dtype=bool)
    x0, y0 = tx == 0, ty == 0  # a neighbour with weight 0 does not count
    good = flat_ok.take(k00) & (flat_ok.take(k01) | x0) & (flat_ok.take(k10) | y0) & (flat_ok.take(k11) | x0 | y0)
    return acc, good


def sample_separable(reader: RasterReader, cols: np.ndarray, rows: np.ndarray, band: int = 0
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear values (len(rows) × len(cols), float64) and validity of one band at the positions
    (cols[j], rows[i]) of a grid whose columns and rows are separate (full resolution).

    The same interpolation and validity as ``sample(reader, cols, rows)`` on the mesh of the two
    (the border replicated; valid where on the raster and every neighbour with a non-zero
    weight is valid), computed along the columns, then along the rows, of the window read once.
    """
    cols, rows = np.asarray(cols, dtype=float), np.asarray(rows, dtype=float)
    width, height = reader.width, reader.height
    out = np.full((rows.size, cols.size), np.nan)
    with np.errstate(invalid="ignore"):
        in_c = (cols >= 0) & (cols <= width)
        in_r = (rows >= 0) & (rows <= height)
    if not (in_c.any() and in_r.any()):
        return out, np.zeros(out.shape, dtype=bool)
    c_lo, c_hi, tc, c0, nc = _axis_neighbours(np.where(in_c, cols, 0.5), width)
    r_lo, r_hi, tr, r0, nr = _axis_neighbours(np.where(in_r, rows, 0.5), height)
    data, ok = reader.read(c0, r0, nc, nr)
    d = np.where(ok, data[band].astype(float), 0.0)
    across = d[:, c_lo] + tc * (d[:, c_hi] - d[:, c_lo])  # (nr × len(cols))
    step = across[1:] - across[:-1] if nr > 1 else np.zeros((0, cols.size))
    valid = in_r[:, None] & in_c[None, :]
    bad_c = None
    if not ok.all():  # a neighbour with a non-zero weight that is not valid: no value
        bad = ~ok
        bad_c = (bad[:, c_lo] & (tc < 1)) | (bad[:, c_hi] & (tc > 0))
    rows_per = max(1, CHUNK_PX // max(cols.size, 1))
    for i0 in range(0, rows.size, rows_per):  # in chunks of rows: no temporary of the whole grid
        sl = slice(i0, i0 + rows_per)
        lo, hi, t = r_lo[sl], r_hi[sl], tr[sl, None]
        v = across[lo] + t * np.where((hi > lo)[:, None], step[np.minimum(lo, max(nr - 2, 0))], 0.0) \
            if nr > 1 else across[lo].copy()
        if bad_c is not None:
            valid[sl] &= ~((bad_c[lo] & (t < 1)) | (bad_c[hi] & (t > 0)))
        out[sl] = np.where(valid[sl], v, np.nan)
    return out, valid


def _axis_neighbours(pos: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
    """Bilinear neighbours along one raster axis of ``size`` pixels (pixel centres at i + 0.5, the
    border replicated): the two indices into the window, the weight of the second, the window's
    first index and length."""
    x = pos - 0.5
    i = np.floor(x).astype(np.int64)
    t = x - i
    lo = np.clip(i, 0, size - 1)
    hi = np.clip(i + 1, 0, size - 1)
    first = int(lo.min())
    n = int(hi.max()) - first + 1
    return lo - first, hi - first, t, first, n


class GeoTiffWriter:
    """A tiled, compressed GeoTIFF written block by block; overviews built once, on ``close``.

    :param path: the file to write (replaced if it exists).
    :param width, height: size in pixels.
    :param n_bands: bands of data (an alpha band comes in addition with ``alpha=True``).
    :param dtype: numpy type of the data (uint8, uint16, float32, …).
    :param grid: georeferencing (None: a plain image in pixel space, e.g. a scan).
    :param wkt: the CRS (empty: none).
    :param nodata: the nodata value of the data bands (None: none).
    :param alpha: an alpha band (0: no data, 255: data); with JPEG an internal mask instead.
    :param compress: ``deflate`` (lossless, with a predictor; ``deflate_level`` 1–12, default 1,
        the fastest; the overviews inherit it) or ``jpeg`` (8-bit data only; YCbCr for 3 bands;
        ``jpeg_quality`` 1–100).
    :param num_threads: GDAL threads compressing tiles (GTiff ``NUM_THREADS``) and overviews.
    :param display: how the file is named in messages (default ``path``; e.g. its final place
        when ``path`` is in a staging folder).
    :raises AerotriError: the file cannot be created or written (the fault named: disk full,
        quota, file size limit, permission); the unfinished file is deleted.
    :param overview_resampling: how the overviews are made (GDAL's names): ``AVERAGE``, or
        ``NEAREST`` / ``MODE`` for classes (codes must not be averaged).
    """

    def __init__(self, path, width: int, height: int, n_bands: int = 1, dtype=np.uint8,
                 grid: GridSpec | None = None, wkt: str = "", nodata: float | None = None,
                 alpha: bool = False, compress: str = "deflate", jpeg_quality: int = JPEG_QUALITY,
                 num_threads: int = 1, display=None, overview_resampling: str = "AVERAGE",
                 deflate_level: int = DEFLATE_LEVEL):
        _gdal()  # a clear error where GDAL is missing, before gdal_array's ImportError
        from osgeo import gdal_array

        self.path = Path(path)
        self.display = Path(display) if display is not None else self.path
        self.dtype = np.dtype(dtype)
        self.n_bands = n_bands
        self.overview_resampling = overview_resampling
        self.width, self.height = int(width), int(height)
        self.compress = str(compress).lower()
        if self.compress not in COMPRESSIONS:
            raise InputError(f"compress must be one of {', '.join(COMPRESSIONS)}, got {compress!r}")
        jpeg = self.compress == "jpeg"
        if jpeg and self.dtype != np.uint8:
            raise InputError(f"{self.display}: JPEG compression needs 8-bit data; the data are {self.dtype} "
                             "(use compress = deflate)")
        self.mask = alpha and jpeg  # JPEG cannot hold an alpha band: an internal mask instead
        self.alpha = alpha and not jpeg
        self.num_threads = max(1, int(num_threads))
        opts = ["TILED=YES", f"BLOCKXSIZE={TILE_PX}", f"BLOCKYSIZE={TILE_PX}", "BIGTIFF=IF_SAFER",
                f"NUM_THREADS={self.num_threads}"]
        if jpeg:
            opts += ["COMPRESS=JPEG", f"JPEG_QUALITY={int(jpeg_quality)}"]
        else:
            integer = np.issubdtype(self.dtype, np.integer)
            lo, hi = DEFLATE_LEVELS
            if isinstance(deflate_level, bool) or not isinstance(deflate_level, (int, np.integer)) \
                    or not lo <= deflate_level <= hi:
                raise InputError(f"{self.display}: deflate_level must be a whole number {lo}-{hi}, "
                                 f"got {deflate_level!r}")
            opts += ["COMPRESS=DEFLATE", f"PREDICTOR={2 if integer else 3}", f"ZLEVEL={int(deflate_level)}"]
        self._overview_config = {"GDAL_NUM_THREADS": str(self.num_threads)}
        if not jpeg:
            self._overview_config["ZLEVEL_OVERVIEW"] = str(int(deflate_level))
        if jpeg:
            self._overview_config.update(JPEG_QUALITY_OVERVIEW=str(int(jpeg_quality)))
        total = n_bands + (1 if self.alpha else 0)
        if self.alpha:
            opts.append("ALPHA=YES")
        if n_bands == 3 and self.dtype == np.uint8:
            opts.append("PHOTOMETRIC=YCBCR" if jpeg else "PHOTOMETRIC=RGB")
            if jpeg:
                self._overview_config["PHOTOMETRIC_OVERVIEW"] = "YCBCR"
        elif total > 1:
            opts += ["PHOTOMETRIC=MINISBLACK", "INTERLEAVE=PIXEL"]
        gtype = gdal_array.NumericTypeCodeToGDALTypeCode(self.dtype.type)
        self._ds: Any = None
        with _collecting({"GDAL_TIFF_INTERNAL_MASK": "YES"}) as (gdal, failures):
            drv = gdal.GetDriverByName("GTiff")
            if self.path.exists():
                drv.Delete(str(self.path))
            ds = drv.Create(str(self.path), self.width, self.height, total, gtype, options=opts)
            if ds is None:
                raise AerotriError(f"{self.display} cannot be created: {write_fault(self.path, failures.messages)}")
            self._ds = ds
            if grid is not None:
                ds.SetGeoTransform(grid.geotransform())
            if wkt:
                ds.SetProjection(wkt)
            if self.alpha:
                ds.GetRasterBand(total).SetColorInterpretation(gdal.GCI_AlphaBand)
            if self.mask:
                ds.CreateMaskBand(gdal.GMF_PER_DATASET)
            if nodata is not None:
                for b in range(1, n_bands + 1):
                    ds.GetRasterBand(b).SetNoDataValue(float(nodata))
        self._check(failures, "creating")

    def _check(self, failures: _Failures, doing: str) -> None:
        if failures.messages:
            msg = write_fault(self.path, failures.messages)
            self.abort()
            raise AerotriError(f"{self.display}: {doing} failed: {msg}")

    def write(self, col0: int, row0: int, data: np.ndarray, alpha: np.ndarray | None = None) -> None:
        """Write a block: ``data`` bands × h × w (or h × w for one band); ``alpha`` h × w (0 or 255;
        None: all 255). Every band (and the alpha) in one call, so that a tile is compressed once."""
        data = np.asarray(data)
        if data.ndim == 2:
            data = data[None]
        h, w = data.shape[1:]
        a = np.full((h, w), 255, np.uint8) if alpha is None else np.asarray(alpha)
        with _collecting() as (_gdal_mod, failures):
            if self.alpha:
                block = np.empty((self.n_bands + 1, h, w), self.dtype)
                block[:self.n_bands] = data
                block[self.n_bands] = a
            else:
                block = np.ascontiguousarray(data, dtype=self.dtype)
            err = self._ds.WriteArray(block, col0, row0)
            if self.mask and not err:
                err = self._ds.GetRasterBand(1).GetMaskBand().WriteArray(a.astype(np.uint8, copy=False), col0, row0)
            if err and not failures.messages:
                failures.messages.append(f"writing the block at column {col0}, row {row0} returned {err}")
        self._check(failures, "writing")

    def close(self, overviews: bool = True) -> None:
        """Build the overviews (factors 2, 4, … down to one tile) once, flush and close."""
        if self._ds is None:
            return
        with _collecting(self._overview_config) as (_gdal_mod, failures):
            self._ds.FlushCache()
            if overviews and not failures.messages:
                factors = overview_factors(self.width, self.height)
                built = not factors or self._ds.BuildOverviews(self.overview_resampling, factors) == 0
                if not built and not failures.messages:
                    failures.messages.append("building the overviews failed")
            if not failures.messages:
                self._ds.FlushCache()
                self._ds = None  # the last write (the directory) happens here
        self._check(failures, "writing" if self._ds is not None else "closing")

    def abort(self) -> None:
        """Close and delete the unfinished file (nothing is reported: the file is gone)."""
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


def overview_factors(width: int, height: int) -> list[int]:
    """2, 4, 8, … while the overview is at least half a tile on its longer side."""
    factors, f = [], 2
    while max(width, height) / f >= TILE_PX / 2:
        factors.append(f)
        f *= 2
    return factors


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
