"""Typed records passed between the stages of a run, at the bottom of the import graph.

``ControlLocal`` (control in the local frame), ``Ground`` (a solution in the local frame),
``StripOrientation``/``AbsoluteSummary`` (the absolute orientation of the strips, eqs. 16–23)
and ``Adjustment`` (what an adjustment reports: σ0, redundancy, its own report section).
They hold numbers only; nothing here imports another module of the package.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

NAN = math.nan


@dataclass
class ControlLocal:
    """Control in the local frame. ``xyz`` has NaN where a coordinate is not given."""

    ids: np.ndarray
    types: np.ndarray
    enh: np.ndarray  # (K, 3) as given, project CRS
    xyz: np.ndarray  # (K, 3) local frame, m
    sigma: np.ndarray  # (K, 3) m
    used: np.ndarray  # bool: not CHECK

    def index(self) -> dict[str, int]:
        return {p: i for i, p in enumerate(self.ids.tolist())}


@dataclass
class Ground:
    """A solution in the local frame."""

    photo_ids: list[str]
    photo_strip: list[str]
    centres: np.ndarray  # (P, 3) m
    rotations: np.ndarray  # (P, 3, 3) R_image_from_local
    point_ids: np.ndarray  # (N,)
    points: np.ndarray  # (N, 3) m
    n_photos: np.ndarray  # (N,)
    sigma_points: np.ndarray | None = None  # (N, 3) m
    sigma_photos: np.ndarray | None = None  # (P, 6) m and rad
    transforms: dict = field(default_factory=dict)  # strip name -> elassal.absolute.Similarity


@dataclass
class StripOrientation:
    """The absolute orientation of one strip (eqs. 16–23): its 7 parameters and fit."""

    strip: str
    n_points: int
    n_observations: int
    tie_points_used: int
    mse_m: float
    scale: float
    omega_deg: float
    phi_deg: float
    kappa_deg: float
    shift_m: list[float]
    iterations: int
    vpv: float  # weighted sum of squared residuals
    redundancy: int

    def as_report(self) -> dict:
        return asdict(self)


@dataclass
class AbsoluteSummary:
    """The absolute orientation of all strips of a run."""

    per_strip: list[StripOrientation] = field(default_factory=list)
    mse_m: float = NAN
    sigma0: float = NAN
    redundancy: int = 0
    iterations: int = 0

    def scale_of(self) -> dict[str, float]:
        return {s.strip: s.scale for s in self.per_strip}


@dataclass
class Adjustment:
    """What the final adjustment of a run reports (absolute orientation, polynomial or bundle)."""

    sigma0: float
    redundancy: int
    iterations: int
    sigma0_source: str = "absolute orientation (weighted control residuals)"
    warnings: list[str] = field(default_factory=list)
    bundle: dict | None = None  # report.json "bundle"
    polynomial: dict | None = None  # report.json "polynomial"
