"""The typed request and result of an orthophoto run."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..raster import COMPRESSIONS, GridSpec
from ..raster.gdal_raster import DEFLATE_LEVEL, JPEG_QUALITY

RESAMPLING = ("bilinear", "cubic")
COMPRESSION = COMPRESSIONS  # "deflate" (lossless), "jpeg" (8-bit data; YCbCr for RGB)


@dataclass
class OrthoRequest:
    """What to orthorectify.

    :param project: the project file (its ``[photos] images`` gives the scans).
    :param solution: a run folder (``python -m aerotri_core run --out`` or the OUTPUT_FOLDER of
        ``aerotri:triangulate``) with photos.csv (and report.json for the project origin,
        points.csv for a surface from the ground points).
    :param out_dir: where the rasters go.
    :param dem: a DEM raster in any CRS GDAL and pyproj know; ``height_m`` a constant height;
        neither: a TIN through the triangulated points of the solution.
    :param gsd_m: output pixel size; None: a scan pixel on the ground at the photos' median
        scale (rounded to 3 significant digits).
    :param photos: the photos to orthorectify (None: every photo of the solution).
    :param per_photo: write ``ortho_{photo}.tif`` for each photo.
    :param mosaic: write ``mosaic.tif`` (each pixel from the photo whose nadir is nearest)
        and ``seamlines.geojson``.
    :param balance: gain balancing between the photos of the mosaic.
    :param resampling: ``bilinear`` or ``cubic``.
    :param fiducial_mask_mm: radius masked around each fiducial mark (film); 0: none.
    :param edge_mask_mm: width masked inside the format edge (data strip, film edge); 0: the
        fiducial marks' box (film) or the sensor (digital) itself.
    :param block_px: the side of the blocks computed at a time (a multiple of 256).
    :param threads: worker threads computing blocks, and GDAL's threads compressing them; 0: one
        per core.
    :param compress: ``deflate`` (lossless) or ``jpeg`` (lossy, 8-bit scans only; YCbCr for RGB;
        the alpha becomes an internal mask); ``jpeg_quality`` 1–100; ``deflate_level`` 1–12
        (1, the default, the fastest: a few per cent larger files than GDAL's default 6 in a
        tenth of the time).
    :param max_pixels: the most pixels the rasters may hold together (all photo rasters and the
        mosaic); None: 16 × the scans' pixels, at least 10⁹ (``run.size_limit_px``).
    """

    project: Path
    solution: Path
    out_dir: Path
    dem: Path | None = None
    height_m: float | None = None
    gsd_m: float | None = None
    photos: list[str] | None = None
    per_photo: bool = True
    mosaic: bool = False
    balance: bool = False
    resampling: str = "bilinear"
    fiducial_mask_mm: float = 4.0
    edge_mask_mm: float = 1.0
    block_px: int = 512
    threads: int = 0
    compress: str = "deflate"
    jpeg_quality: int = JPEG_QUALITY
    deflate_level: int = DEFLATE_LEVEL
    max_pixels: float | None = None


@dataclass
class OrthoResult:
    """What an orthophoto run wrote and how."""

    photo_rasters: dict[str, Path]
    mosaic: Path | None
    seamlines: Path | None
    report: Path
    gsd_m: float
    grid: GridSpec  # the mosaic's grid (the union of the photos' grids)
    surface: str  # how the terrain was taken, in words
    coverage: dict[str, float] = field(default_factory=dict)  # photo → fraction of its grid with data
    gains: dict[str, float] = field(default_factory=dict)  # mosaic gain per photo (1 without balancing)
    warnings: list[str] = field(default_factory=list)
    interpolation_error_px: float = float("nan")  # the largest difference from the exact projection measured
    pixels: int = 0  # pixels written, all rasters together
    files: list[str] = field(default_factory=list)  # the names of the files of this result in out_dir
    no_height_px: int = 0  # pixels on a photo whose ground has no height (no data): the mosaic's, else the photos'
