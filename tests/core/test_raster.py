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
