"""The project's typed records: cameras, strips, tables, options (docs/format.md §2–3).

Everything here is plain data with its ids resolved; ``reader.read_project`` builds it and
checks it. Nothing here reads a file.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

import numpy as np


class ControlType(str, Enum):
    XYZ = "XYZ"
    XY = "XY"
    Z = "Z"
    CHECK = "CHECK"


class CameraKind(str, Enum):
    FILM = "film"  # fiducials: measurements in comparator units, interior orientation
    DIGITAL = "digital"  # pixels
    PHOTO_MM = "mm"  # photo coordinates in mm, already free of film deformation


IO_MODELS = {"affine": 3, "similarity": 2, "projective": 4}  # model -> fewest fiducial marks


MARK_SHAPES = ("cross", "cross_in_circle", "dot", "ring", "v_notch", "square_notch", "image", "learn")
# the dimensions each built-in shape needs (docs/format.md §2.3): no defaults, they come from the certificate
MARK_DIMENSIONS: dict[str, tuple[str, ...]] = {
    "cross": ("arm_mm", "line_mm"),
    "cross_in_circle": ("arm_mm", "line_mm", "ring_diameter_mm"),
    "dot": ("diameter_mm",),
    "ring": ("ring_diameter_mm", "line_mm"),
    "v_notch": ("depth_mm", "width_mm"),
    "square_notch": ("depth_mm", "width_mm"),
    "image": (),
    "learn": (),
}
POLARITIES = ("bright", "dark", "auto")


@dataclass(frozen=True)
class MarkShape:
    """One kind of fiducial mark as the camera has it (``[camera.fiducial_mark]``), lengths on the film.

    ``shape``: a built-in shape with its dimensions, ``image`` (a picture of one mark, ``image``
    the path as written, relative to the project file), or ``learn`` (learned from the scans).
    """

    shape: str = "learn"
    arm_mm: float = math.nan  # cross arms, tip to tip
    line_mm: float = math.nan  # line width of the arms and the ring
    ring_diameter_mm: float = math.nan  # the ring's centre line
    ring_line_mm: float = math.nan  # cross_in_circle: the ring's line where it differs from the arms' (nan: line_mm)
    diameter_mm: float = math.nan  # dot
    depth_mm: float = math.nan  # notch: from the format edge inward
    width_mm: float = math.nan  # notch: across, at the format edge
    image: str | None = None
    image_mark: str | None = None  # the mark the image shows (its outward direction); None: alike everywhere
    polarity: str = "auto"  # "bright", "dark" or "auto"


@dataclass(frozen=True)
class MarkTable:
    """The fiducial marks of a camera: the default kind and named groups of marks of another kind."""

    default: MarkShape = MarkShape()
    groups: dict[str, tuple[tuple[str, ...], MarkShape]] = field(default_factory=dict)

    def group_of(self, mark: str) -> tuple[str | None, MarkShape]:
        """(group name or None for the camera's own table, the mark's shape)."""
        for name, (marks, shape) in self.groups.items():
            if mark in marks:
                return name, shape
        return None, self.default


@dataclass
class Camera:
    name: str
    focal_length_mm: float
    principal_point_mm: np.ndarray  # (2,)
    kind: CameraKind
    interior_orientation: str = "affine"
    fiducials_mm: dict[str, np.ndarray] = field(default_factory=dict)
    pixel_size_mm: float = math.nan
    image_size_px: tuple[int, int] = (0, 0)
    radial_radius_mm: np.ndarray | None = None  # calibration table
    radial_dr_um: np.ndarray | None = None
    radial_k: np.ndarray | None = None  # dr = k0 r + k1 r^3 + k2 r^5 + k3 r^7 (mm)
    decentering_p: np.ndarray | None = None  # (p1, p2)
    # a-priori sigmas of the nominal values for self-calibration ([camera.calibration_sigma]),
    # by parameter (imaging.forward.CAMERA_PARAMS); a calibrated parameter not listed is free
    calibration_sigma: dict[str, float] = field(default_factory=dict)
    # film: the marks' look ([camera.fiducial_mark]); None: not given (learned from the scans)
    fiducial_mark: MarkTable | None = None


@dataclass
class Strip:
    name: str
    photos: list[str]
    flying_height_m: float
    ground_height_m: float


def group_rows(keys: np.ndarray) -> dict[str, np.ndarray]:
    """Row indices of each distinct key, in file order, in one O(M log M) pass."""
    if len(keys) == 0:
        return {}
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    cuts = np.flatnonzero(np.r_[True, sorted_keys[1:] != sorted_keys[:-1], True])
    return {str(sorted_keys[a]): order[a:b] for a, b in zip(cuts[:-1], cuts[1:])}


@dataclass
class ImagePoints:
    """Image measurements, one row per point per photo, in the measurement unit."""

    photo: np.ndarray  # (M,) str
    point: np.ndarray  # (M,) str
    xy: np.ndarray  # (M, 2)
    sigma: np.ndarray  # (M,) NaN where not given
    where: Sequence[str]  # "file, line n" per row, for messages (tables.Where: made on demand)
    _by_photo: dict | None = field(default=None, repr=False)

    def rows_of(self, photo: str) -> np.ndarray:
        """Row indices of one photo's measurements (empty if none)."""
        if self._by_photo is None:
            self._by_photo = group_rows(self.photo)
        return self._by_photo.get(photo, np.zeros(0, dtype=int))


@dataclass
class FiducialMarks:
    photo: np.ndarray
    mark: np.ndarray
    xy: np.ndarray
    where: list[str]


@dataclass
class Control:
    point: np.ndarray  # (K,) str
    enh: np.ndarray  # (K, 3) NaN where not given (XY: H, Z: E and N)
    type: np.ndarray  # (K,) ControlType values as str
    sigma: np.ndarray  # (K, 3) NaN where not given (defaults from [weights])
    where: list[str]


@dataclass
class PhotoInfo:
    """The optional photos file: camera per photo and GNSS/IMU observations (NaN where absent)."""

    camera: dict[str, str] = field(default_factory=dict)
    enh: dict[str, np.ndarray] = field(default_factory=dict)
    angles_deg: dict[str, np.ndarray] = field(default_factory=dict)
    sigma_xy_m: dict[str, float] = field(default_factory=dict)
    sigma_h_m: dict[str, float] = field(default_factory=dict)


@dataclass
class Weights:
    image_um: float = 5.0
    control_xy_m: float = 0.02
    control_h_m: float = 0.04
    gnss_xy_m: float = 0.10
    gnss_h_m: float = 0.15
    imu_deg: float = 0.01


@dataclass
class Options:
    refraction: bool = True
    earth_curvature: bool = True
    polynomial_degree: int | None = None  # None: chosen from the control available; 0: none
    reject_blunders: bool = False
    max_iterations: int = 20
    robust: bool = False  # [adjustment] robust: Huber re-weighting before the tests (bundle)
    interior_tolerance_um: float = 30.0  # [adjustment] interior_tolerance_um: the fiducial gate
    alpha: float = 0.05  # [adjustment] alpha: block-wise level of the blunder tests
    # [adjustment] calibrate: camera name → parameters the bundle estimates (project.selfcal)
    calibrate: dict[str, tuple[str, ...]] = field(default_factory=dict)
    datum: str = "control"  # [adjustment] datum: "control" or "inner" (free network)
    scale_points: tuple[str, str] | None = None  # [adjustment] scale_points (inner datum)
    scale_distance_m: float = math.nan  # [adjustment] scale_distance_m
    # [adjustment] level_prior_deg: σ of ω = φ = 0 observed for photos without an IMU attitude (None: off)
    level_prior_deg: float | None = None


@dataclass
class Project:
    path: Path
    name: str
    crs: str
    method: str
    cameras: dict[str, Camera]
    photo_camera: dict[str, str]
    strips: list[Strip]
    image_points: ImagePoints
    fiducials: FiducialMarks | None
    control: Control
    photo_info: PhotoInfo
    weights: Weights
    options: Options
    warnings: list[str] = field(default_factory=list)
    images: str = ""  # [photos] images: the scan of each photo, a path pattern with {photo}, relative to path

    def image_path(self, photo: str) -> Path | None:
        """The scan (image file) of a photo from ``[photos] images``; None when the key is not given."""
        if not self.images:
            return None
        return self.path.parent / self.images.replace("{photo}", photo)

    @property
    def photos(self) -> list[str]:
        return [p for s in self.strips for p in s.photos]

    def camera_of(self, photo: str) -> Camera:
        return self.cameras[self.photo_camera[photo]]
