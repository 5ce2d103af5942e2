"""Raster access in one place: GDAL (``osgeo.gdal``) windows and overviews, never a whole image.

``open_raster(path)`` opens a scan, a DEM or an orthophoto read-only (no ``.aux.xml`` is
written beside it); ``open_scan(path)`` also builds external overviews (``.ovr``) once for a
big scan that has none; ``RasterReader.read`` reads one window of one overview level;
``sample`` resamples (bilinear or cubic) at arbitrary pixel positions from the window that
covers them (``SampleWindow``: one window read once, resampled many times; ``sample_separable``:
bilinear on a grid of separate columns and rows). ``GeoTiffWriter`` writes tiled, compressed
GeoTIFF (``BIGTIFF=IF_SAFER``) block by block and builds its overviews. ``fill_nodata`` fills a
raster's holes in place (GDAL's FillNodata); ``png_bytes`` makes a PNG of a small 8-bit image (the
reports' pictures). Pixel convention (docs/CONVENTIONS.md): x = column, y = row, origin at the
top-left corner of the top-left pixel, so the centre of pixel (col, row) is at (col + 0.5, row + 0.5).
"""

from __future__ import annotations

from .gdal_raster import (
    COMPRESSIONS,
    GeoTiffWriter,
    GridSpec,
    RasterReader,
    SampleWindow,
    fill_nodata,
    have_gdal,
    open_raster,
    open_scan,
    png_bytes,
    polygonize_labels,
    sample,
    sample_separable,
)

__all__ = ["COMPRESSIONS", "GeoTiffWriter", "GridSpec", "RasterReader", "SampleWindow", "fill_nodata", "have_gdal",
           "open_raster", "open_scan", "png_bytes", "polygonize_labels", "sample", "sample_separable"]
