"""The typed request and result of control from a reference (docs/format.md §10.7)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import options as opt
from ..errors import InputError
from ..solution import Solution

AUTO = "auto"  # the ``source`` of the rows this step writes (docs/format.md §3.2, §3.4)
DEFAULT_DEM_SIGMA_M = 2.0  # a national DEM or Copernicus GLO-30 over open ground (LE68 of a few metres)


@dataclass
class ControlRequest:
    """What to match, against what.

    :param project: the project file; its photos file gives the approximate camera positions
        (E, N, H with their sigmas: a flight index), its image-point table the tie points.
    :param reference: an orthophoto of today (a GeoTIFF or any raster GDAL reads, any CRS).
    :param dem: a DEM (any CRS GDAL and pyproj read): H of the control, the orthophotos' surface.
    :param per_photo: candidate points sought per photo.
    :param reference_sigma_m: the reference's own accuracy (E and N, m); None: one of its pixels.
    :param dem_sigma_m: the DEM's accuracy (m); None: ``DEFAULT_DEM_SIGMA_M``.
    :param out_control: the control table to write (None: the project's ``[control] file``).
    :param out_table: the image-point table to write (None: the project's).
    :param template_px: the side of the matching patch, reference pixels (odd).
    :param min_correlation: the least correlation of the least-squares match in the scan.
    :param max_rounds: matching and solving rounds at most (the loop stops when nothing changes).
    :param min_per_photo: the fewest points a photo must keep (fewer: an error naming it).
    :param id_prefix: the new points are ``{prefix}1``, ``{prefix}2``, … (ids of the tables skipped).
    :param backend: ``auto``, ``cv2`` or ``numpy`` (SIFT as the second opinion needs cv2).
    :param write: write the tables (False: only the result).
    """

    project: str | Path
    reference: str | Path
    dem: str | Path
    per_photo: int = 30
    reference_sigma_m: float | None = None
    dem_sigma_m: float | None = None
    out_control: str | Path | None = None
    out_table: str | Path | None = None
    template_px: int = 41
    min_correlation: float = 0.6
    max_rounds: int = 5
    min_per_photo: int = 4
    id_prefix: str = "R"
    backend: str = "auto"
    write: bool = True
    progress: Callable[[float, str], None] | None = None
    cancel: Callable[[], bool] | None = None

    def check(self) -> None:
        """The options' values (messages name them as ``--per-photo`` / ``PER_PHOTO`` do)."""
        opt.integer("per_photo", self.per_photo, 4, 10000)
        if self.reference_sigma_m is not None:
            opt.positive("reference_sigma", self.reference_sigma_m, "m")
        if self.dem_sigma_m is not None:
            opt.positive("dem_sigma", self.dem_sigma_m, "m")
        size = opt.integer("template_px", self.template_px, 15, 201)
        if size % 2 == 0:
            raise InputError(f"template_px must be odd (the patch's centre is a pixel), got {size}")
        opt.in_range("min_correlation", self.min_correlation, 0.0, 1.0, open_low=True, open_high=True)
        opt.integer("max_rounds", self.max_rounds, 1, 50)
        opt.integer("min_per_photo", self.min_per_photo, 3, 10000)
        prefix = str(self.id_prefix)
        if not prefix or not prefix.isprintable() or "," in prefix:
            raise InputError(f"id_prefix must be printable text without commas, got {self.id_prefix!r}")
        opt.one_of("backend", self.backend, ("auto", "cv2", "numpy"))


@dataclass
class AutoObservation:
    """A point on one photo: its scan position (None: not found there), whether it is used,
    why not, and how well it matched."""

    photo: str
    xy_px: tuple[float, float] | None
    use: bool
    reason: str = ""
    score: float = math.nan  # gradient-direction correlation in the orthophoto
    correlation: float = math.nan  # least-squares matching in the scan
    sigma_px: float = math.nan


@dataclass
class AutoControlPoint:
    """One automatic control point (a row of the control table with ``source = auto``).

    ``enh``: E, N from the reference, H from the DEM (project CRS); ``sigma_m``: their standard
    deviations; ``use``: kept (True) or rejected (False, with ``reason``); ``observations``:
    photo → its measurement (the rows of the image-point table, used or switched off)."""

    point: str
    enh: np.ndarray
    sigma_m: np.ndarray
    use: bool
    reason: str = ""
    observations: dict[str, AutoObservation] = field(default_factory=dict)

    @property
    def image_positions(self) -> dict[str, tuple[float, float]]:
        """photo → scan px of every observation that has a position (used or not)."""
        return {p: o.xy_px for p, o in self.observations.items() if o.xy_px is not None}


@dataclass
class PhotoSummary:
    """Per photo: the candidates inside its orthophoto, those found there, kept and rejected."""

    photo: str
    candidates: int = 0
    found: int = 0
    kept: int = 0
    rejected: int = 0
    alignment: str = ""  # how the first round aligned the orthophoto (method, rotation, shift)


@dataclass
class ControlResult:
    points: list[AutoControlPoint]
    per_photo: dict[str, PhotoSummary]
    rounds: int
    levelling: str  # how the first solution stood without control, in words
    solution: Solution | None  # the last solve (in memory), on the automatic control
    control_path: Path | None = None
    table_path: Path | None = None
    backend: str = "numpy"
    warnings: list[str] = field(default_factory=list)

    @property
    def kept(self) -> list[AutoControlPoint]:
        return [p for p in self.points if p.use]
