"""The typed request and result of a DEM run (``make_dem``), and the record of one stereo model."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..raster import GridSpec

METHODS = ("sgm", "ncc")
FILL_INTERPOLATE = "interpolate"
#: dem_fill.tif: how each cell got its height
FILL_CODES = {"measured": 0, "interpolated": 1, "from_dem": 2, "extrapolated": 3, "none": 255}


@dataclass
class DemRequest:
    """What to make a DEM from.

    :param project: the project file (its ``[photos] images`` gives the scans).
    :param solution: a run folder (``aerotri run --out``, or ``OUTPUT_FOLDER`` of
        ``aerotri:triangulate``) with photos.csv and report.json.
    :param out_dir: where ``dem.tif``, ``dem_sigma.tif``, ``dem_count.tif``, ``dem.json`` and
        ``dem.html`` go.
    :param gsd_m: the DEM's cell size; None: twice a scan pixel on the ground at the photos' median
        scale (three significant digits).
    :param models: ``"auto"`` (successive photos of each strip, and across strips each photo
        with the photo of the next strip it overlaps most), or a list of ``(left, right)`` photo
        pairs, or the text ``"ID-ID,ID-ID"``.
    :param method: ``"sgm"``: OpenCV's semi-global matching (Hirschmüller 2008; with a warning,
        ``"ncc"`` where OpenCV does not import); ``"ncc"``: coarse-to-fine correlation in numpy.
    :param fill: None (holes stay nodata), ``"interpolate"`` (every cell without a height inside
        the footprints of the models' photos interpolated from the measured ones, GDAL's
        FillNodata: holes in the stereo area, and beyond it extrapolated up to the photos' edges)
        or the path of a DEM whose heights fill those cells (any CRS; vertical datums transformed
        where the CRSs say so). ``dem_fill.tif`` says which cells were filled and how.
    :param fiducial_mask_mm: radius left out around each fiducial mark (film).
    :param edge_mask_mm: width left out inside the format edge (the data strip and the film edge
        lie outside it).
    :param backend: the matching backend for ``"sgm"`` (``matching_backend.get_backend``).
    :param tile_px: the side of a matching tile at the matching resolution (memory ∝ its square).
    :param progress: ``progress(fraction, message)``; ``cancel()`` → True stops the run
        (``Cancelled``, nothing written). The arguments of ``make_dem`` take precedence.
    """

    project: Path | str
    solution: Path | str
    out_dir: Path | str
    gsd_m: float | None = None
    models: str | list[tuple[str, str]] = "auto"
    method: str = "sgm"
    fill: str | Path | None = None
    fiducial_mask_mm: float = 4.0
    edge_mask_mm: float = 1.0
    backend: str = "auto"
    tile_px: int = 1024
    progress: Callable[[float, str], None] | None = None
    cancel: Callable[[], bool] | None = None


@dataclass
class ModelReport:
    """One stereo model as it was matched."""

    left: str
    right: str
    kind: str  # "strip" (successive photos of a strip) or "cross-strip"
    base_m: float
    height_m: float  # of the cameras above the terrain
    base_height: float
    overlap: float  # the overlap's share of the left photo's footprint
    match_level: int  # overview level of the matching (0: full resolution; k: 2^k scan pixels)
    match_gsd_m: float  # a matching pixel on the ground
    disparity_px: tuple[float, float]  # the searched disparity range, matching pixels
    pixels: int  # rectified pixels of the overlap (valid in both photos)
    matched: int  # pixels matched, checked and triangulated
    sigma_disparity_px: float  # median a-posteriori σ of the matched disparities
    sigma_h_m: float  # median σ of a matched pixel's height
    backend: str  # "cv2 StereoSGBM" or "numpy correlation"


@dataclass
class DemResult:
    """What a DEM run wrote and what it found."""

    dem: Path
    sigma: Path
    count: Path
    fill: Path | None  # dem_fill.tif, with ``fill``
    report: Path  # dem.json
    html: Path  # dem.html
    gsd_m: float
    grid: GridSpec
    models: list[ModelReport]
    coverage: float  # share of the stereo area's cells with a measured height
    filled: float  # share of the stereo area's cells filled (0 without ``fill``)
    filled_outside: int  # cells filled outside the stereo area (within the photos' footprints)
    height_range_m: tuple[float, float]
    sigma_median_m: float
    method: str  # what matched: "sgm" or "ncc"
    warnings: list[str] = field(default_factory=list)
