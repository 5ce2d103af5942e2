"""The raster module: windows, overviews, resampling exactness, what it writes and does not write."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("osgeo.gdal")

from aerotri_core.errors import InputError  # noqa: E402
from aerotri_core.raster import GeoTiffWriter, GridSpec, open_raster, sample  # noqa: E402


def _ramp(path, w=700, h=530, alpha=False, dtype=np.float32):
    g = GridSpec(1000.0, 2000.0, 2.0, w, h)
    with GeoTiffWriter(path, w, h, 1, dtype, grid=g, alpha=alpha) as out:
        for r0 in range(0, h, 256):
            for c0 in range(0, w, 256):
                bw, bh = min(256, w - c0), min(256, h - r0)
                cc, rr = np.meshgrid(c0 + np.arange(bw) + 0.5, r0 + np.arange(bh) + 0.5)
                a = None
                if alpha:
                    a = np.where(cc < 100, 0, 255).astype(np.uint8)
                out.write(c0, r0, (3 * cc + 7 * rr).astype(dtype), alpha=a)
    return g


def test_write_read_window_overviews_and_tiles(tmp_path):
    g = _ramp(tmp_path / "r.tif")
    with open_raster(tmp_path / "r.tif") as r:
        assert (r.width, r.height, r.n_bands) == (700, 530, 1)
        assert r.grid() == g
        assert r.overview_sizes == [(350, 265), (175, 133)]  # down to about a tile
        data, ok = r.read(-5, 520, 20, 20)  # a window over the corner: outside is not valid
        assert ok[:10, 5:].all() and not ok[10:].any() and not ok[:, :5].any()
        assert data[0, 0, 5] == pytest.approx(3 * 0.5 + 7 * 520.5)
    from osgeo import gdal

    ds = gdal.Open(str(tmp_path / "r.tif"))
    assert ds.GetRasterBand(1).GetBlockSize() == [256, 256]
    assert ds.GetMetadata("IMAGE_STRUCTURE")["COMPRESSION"] == "DEFLATE"
    ds = None
    assert not list(tmp_path.glob("*.aux.xml"))


def test_bilinear_and_cubic_reproduce_a_plane_at_any_position(tmp_path):
    _ramp(tmp_path / "r.tif")
    rng = np.random.default_rng(1)
    c, rr = rng.uniform(0, 700, 5000), rng.uniform(0, 530, 5000)
    inner = (c > 2) & (c < 698) & (rr > 2) & (rr < 528)
    with open_raster(tmp_path / "r.tif") as r:
        for method in ("bilinear", "cubic"):
            v, ok = sample(r, c, rr, method)
            assert ok.all()
            assert np.abs(v[0] - (3 * c + 7 * rr))[inner].max() < 1e-3
        v, ok = sample(r, c, rr, level=r.level_for(4.0))  # overview 2: a plane averages to itself
        assert r.level_for(4.0) == 2
        assert np.abs(v[0] - (3 * c + 7 * rr))[(c > 8) & (c < 692) & (rr > 8) & (rr < 522)].max() < 0.05  # 0.01 px
        v, ok = sample(r, np.array([-0.1, 700.1, 5.0]), np.array([5.0, 5.0, np.nan]))
        assert not ok.any()


def test_alpha_masks_samples_and_large_requests_split(tmp_path, monkeypatch):
    _ramp(tmp_path / "a.tif", alpha=True, dtype=np.uint16)
    import aerotri_core.raster.gdal_raster as gr

    with open_raster(tmp_path / "a.tif") as r:
        assert r.n_bands == 1 and r.alpha_band == 2
        c, rr = np.array([50.0, 99.2, 100.6, 600.0]), np.array([10.0, 10.0, 10.0, 500.0])
        v, ok = sample(r, c, rr)
        assert ok.tolist() == [False, False, True, True]
        monkeypatch.setattr(gr, "MAX_WINDOW_PX", 64 * 64)  # many small windows, the same values
        v2, ok2 = sample(r, c, rr)
        assert np.array_equal(ok, ok2) and np.allclose(v[:, ok], v2[:, ok2])


def test_errors_name_the_raster(tmp_path):
    with pytest.raises(InputError, match="DEM .*does not exist"):
        open_raster(tmp_path / "none.tif", "DEM")
    (tmp_path / "junk.tif").write_text("not a raster")
    with pytest.raises(InputError, match="scan of photo 7 .*cannot be read"):
        open_raster(tmp_path / "junk.tif", "scan of photo 7")


def test_a_big_scan_without_overviews_gets_external_ones_once_and_is_not_changed(tmp_path):
    from aerotri_core.raster import open_scan

    gdal = pytest.importorskip("osgeo.gdal")
    path = tmp_path / "scan.tif"
    ds = gdal.GetDriverByName("GTiff").Create(str(path), 3000, 2100, 1, gdal.GDT_Byte, ["TILED=YES"])
    img = (np.add.outer(np.arange(2100), np.arange(3000)) % 251).astype(np.uint8)
    ds.GetRasterBand(1).WriteArray(img)
    ds = None
    before = path.read_bytes()
    reader = open_scan(path, "scan of photo 1")
    assert reader.overview_sizes and reader.overview_sizes[0] == (1500, 1050)
    assert (tmp_path / "scan.tif.ovr").is_file() and not (tmp_path / "scan.tif.aux.xml").exists()
    assert path.read_bytes() == before  # the archive scan itself is untouched
    data, valid = reader.read(0, 0, 64, 64)
    assert valid.all() and np.array_equal(data[0], img[:64, :64])
    reader.close()
    stamp = (tmp_path / "scan.tif.ovr").stat().st_mtime_ns
    open_scan(path, "scan of photo 1").close()  # built once
    assert (tmp_path / "scan.tif.ovr").stat().st_mtime_ns == stamp


def test_a_small_scan_gets_no_overviews(tmp_path):
    from aerotri_core.raster import open_scan

    gdal = pytest.importorskip("osgeo.gdal")
    path = tmp_path / "small.tif"
    gdal.GetDriverByName("GTiff").Create(str(path), 500, 400, 1, gdal.GDT_Byte).FlushCache()
    open_scan(path).close()
    assert not (tmp_path / "small.tif.ovr").exists()


def test_bilinear_of_8_bit_data_is_the_formula(tmp_path):
    """Integer data are interpolated as numbers (a difference of two uint8 values must not wrap)."""
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (300, 400)).astype(np.uint8)
    with GeoTiffWriter(tmp_path / "u8.tif", 400, 300, 1, np.uint8) as w:
        w.write(0, 0, img)
    c, r = rng.uniform(1, 399, 4000), rng.uniform(1, 299, 4000)
    x, y = c - 0.5, r - 0.5
    i, j = np.floor(x).astype(int), np.floor(y).astype(int)
    tx, ty = x - i, y - j
    a = img.astype(float)
    want = (a[j, i] * (1 - tx) * (1 - ty) + a[j, i + 1] * tx * (1 - ty) + a[j + 1, i] * (1 - tx) * ty
            + a[j + 1, i + 1] * tx * ty)
    with open_raster(tmp_path / "u8.tif") as rd:
        v, ok = sample(rd, c, r)
    assert ok.all() and np.abs(v[0] - want).max() < 1e-9


def test_separable_sampling_is_sampling_on_the_mesh(tmp_path):
    """sample_separable (a DEM under a north-up grid) gives what sample gives on the mesh of its columns
    and rows: values, the border replicated, NaN and nodata not valid, positions off the raster."""
    from osgeo import gdal

    from aerotri_core.raster import sample_separable

    rng = np.random.default_rng(4)
    dem = (200 + 30 * rng.random((60, 80))).astype(np.float32)
    dem[20:23, 30:34] = np.nan  # no nodata declared: NaN is no height
    dem[40, 10] = -9999.0
    ds = gdal.GetDriverByName("GTiff").Create(str(tmp_path / "d.tif"), 80, 60, 1, gdal.GDT_Float32)
    ds.GetRasterBand(1).WriteArray(dem)
    ds.GetRasterBand(1).SetNoDataValue(-9999.0)
    ds = None
    cols = np.linspace(-2.0, 82.0, 97)
    rows = np.linspace(-1.0, 61.0, 53)
    with open_raster(tmp_path / "d.tif") as rd:
        v, ok = sample_separable(rd, cols, rows)
        gc, gr = np.meshgrid(cols, rows)
        w, ok2 = sample(rd, gc.ravel(), gr.ravel())
    assert np.array_equal(ok, ok2.reshape(ok.shape)) and not ok.all() and ok.sum() > 3000
    assert np.abs(v[ok] - w[0].reshape(ok.shape)[ok]).max() < 1e-9


def test_band_scale_offset_and_unit_are_read(tmp_path):
    from osgeo import gdal

    ds = gdal.GetDriverByName("GTiff").Create(str(tmp_path / "s.tif"), 10, 10, 1, gdal.GDT_Int16)
    b = ds.GetRasterBand(1)
    b.WriteArray(np.full((10, 10), 2200, np.int16))
    b.SetScale(0.1)
    b.SetOffset(5.0)
    b.SetUnitType("ft")
    ds = None
    with open_raster(tmp_path / "s.tif") as rd:
        assert (rd.scales, rd.offsets, rd.units) == ([0.1], [5.0], ["ft"])


def test_jpeg_in_tiff_rgb_is_ycbcr_with_an_internal_mask(tmp_path):
    from osgeo import gdal

    yy, xx = np.mgrid[0:512, 0:512]
    rgb = np.stack([100 + 60 * np.sin(xx / 40.0), 120 + 50 * np.cos(yy / 55.0), 90 + 0.2 * (xx + yy) / 2]
                   ).astype(np.uint8)  # smooth: what JPEG keeps
    alpha = np.full((512, 512), 255, np.uint8)
    alpha[:, :100] = 0
    with GeoTiffWriter(tmp_path / "j.tif", 512, 512, 3, np.uint8, alpha=True, compress="jpeg", jpeg_quality=85,
                       num_threads=2) as w:
        w.write(0, 0, rgb, alpha=alpha)
    ds = gdal.Open(str(tmp_path / "j.tif"))
    meta = ds.GetMetadata("IMAGE_STRUCTURE")
    assert meta["COMPRESSION"] == "YCbCr JPEG" and meta.get("SOURCE_COLOR_SPACE") == "YCbCr"
    assert ds.RasterCount == 3 and ds.GetRasterBand(1).GetMaskFlags() == gdal.GMF_PER_DATASET
    assert ds.GetRasterBand(1).GetOverviewCount() == 2
    ds = None
    with open_raster(tmp_path / "j.tif") as rd:
        data, ok = rd.read(0, 0, 512, 512)
    assert np.array_equal(ok, alpha > 0)
    assert np.abs(data.astype(float) - rgb)[:, ok].mean() < 3  # lossy, close
    with pytest.raises(InputError, match="JPEG compression needs 8-bit data"):
        GeoTiffWriter(tmp_path / "j16.tif", 10, 10, 1, np.uint16, compress="jpeg")


def test_a_write_beyond_the_file_size_limit_is_named_and_the_file_removed(tmp_path):
    """``ulimit -f``: the write fails (EFBIG: Python ignores SIGXFSZ), GDAL says so through the
    collected errors, the writer names the fault and deletes what it wrote."""
    import subprocess
    import sys

    code = f"""
import resource, numpy as np
from aerotri_core.raster import GeoTiffWriter
from aerotri_core.errors import AerotriError
resource.setrlimit(resource.RLIMIT_FSIZE, (200 * 1024, resource.RLIM_INFINITY))
rng = np.random.default_rng(0)
try:
    with GeoTiffWriter({str(tmp_path / 'big.tif')!r}, 1024, 1024, 1, np.uint8, alpha=True, num_threads=2) as w:
        for r in range(0, 1024, 512):
            for c in range(0, 1024, 512):
                w.write(c, r, rng.integers(0, 255, (512, 512)).astype(np.uint8))
except AerotriError as e:
    print(e)
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert "big.tif" in r.stdout and "the file size limit is reached" in r.stdout, r.stdout
    assert not (tmp_path / "big.tif").exists() and not r.stderr.strip(), r.stderr
