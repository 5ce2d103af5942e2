"""Residual vectors to draw on a map: ground errors of control and check points, and image
residuals placed on the photo footprints (docs/format.md §5.4).

The plugin draws these records as line layers; the geometry is computed here so that the
plugin does no photogrammetry.

- **Ground vectors**: from each control or check point's computed position in the direction
  of its error ``res = given − computed`` (points.csv ``res_E``, ``res_N``), exaggerated.
  A Z-only point (no horizontal error) gets a vector along grid north of length ``|res_H|``
  (up for a positive ``res_H``), ``component = "H"``.
- **Image vectors**: each observation of image_residuals.csv, from where its image point
  lies on the ground (on the photo's footprint) in the direction and exaggerated size of its
  image residual ``(vx, vy)`` carried onto the ground. Image → ground is the plane
  homography that maps the format's corners onto the footprint's corners: a central
  projection of one plane onto another is a homography (Hartley & Zisserman, *Multiple View
  Geometry*, 2nd ed., §2.3, and the 4-point DLT of §4.1), exact for the footprint's level
  plane at the photo's mean point height.

Exaggeration factors are "nice" numbers (1, 2 or 5 × 10^k) chosen so that the 90th
percentile of the vectors is drawn at :data:`GROUND_FRACTION` of the points' extent
(ground) or :data:`IMAGE_FRACTION` of the format's diagonal (image); both are given in
every record so a legend can say "×2000".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..imaging.refine import refine
from ..project import CameraKind, Project
from ..solution import Solution
from .assemble import format_corners_mm

GROUND_FRACTION = 0.04
IMAGE_FRACTION = 0.06
CONTROL_TYPES = ("XYZ", "XY", "Z", "CHECK")


@dataclass(frozen=True)
class GroundVector:
    """The error of one control or check point as a line from its computed position."""

    point: str
    type: str
    start_en_m: tuple[float, float]  # computed E, N
    end_en_m: tuple[float, float]  # start + exaggeration × error
    height_m: float  # computed H
    res_e_m: float  # given − computed (NaN where not given)
    res_n_m: float
    res_h_m: float
    size_m: float  # the error drawn: horizontal length, or |res_H| for a Z-only point
    component: str  # "EN" (horizontal error) or "H" (a Z-only point: along grid north)
    exaggeration: float
    flagged: bool  # the bundle's w-test flagged this control point


@dataclass(frozen=True)
class ImageVector:
    """One image residual drawn on the photo's footprint."""

    photo: str
    point: str
    start_en_m: tuple[float, float]  # the image point on the ground
    end_en_m: tuple[float, float]
    vx_um: float
    vy_um: float
    size_um: float
    w_x: float
    w_y: float
    redundancy: float
    blunder: str  # "", "yes" (flagged) or "rejected"
    exaggeration: float


def nice_factor(value: float) -> float:
    """The largest of 1, 2, 5 × 10^k not above ``value`` (≥ 1e-12); 1 for a non-finite value."""
    if not math.isfinite(value) or value <= 0:
        return 1.0
    k = math.floor(math.log10(value))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0**k <= value * (1 + 1e-12):
            return m * 10.0**k
    return 10.0 ** (k - 1) * 5.0  # value a rounding step below 10^k


def _exaggeration(target: float, sizes: np.ndarray) -> float:
    sizes = sizes[np.isfinite(sizes) & (sizes > 0)]
    if not len(sizes) or not math.isfinite(target) or target <= 0:
        return 1.0
    return nice_factor(target / float(np.percentile(sizes, 90)))


def _num(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def control_flags(solution: Solution) -> set[str]:
    """Control points the bundle's w-test flagged (report.json bundle.blunders, kind control)."""
    bundle = solution.report.get("bundle") if isinstance(solution.report, dict) else None
    blunders = bundle.get("blunders", []) if isinstance(bundle, dict) else []
    return {str(b.get("point")) for b in blunders if isinstance(b, dict) and b.get("kind") == "control"}


def ground_vectors(solution: Solution, exaggeration: float | None = None) -> list[GroundVector]:
    """A vector for every control and check point with a residual (see the module docstring)."""
    rows = [p for p in solution.points if p.get("type") in CONTROL_TYPES]
    res = np.array([[_num(p.get("res_E")), _num(p.get("res_N")), _num(p.get("res_H"))] for p in rows]).reshape(-1, 3)
    horizontal = np.isfinite(res[:, :2]).all(axis=1)
    size = np.where(horizontal, np.hypot(res[:, 0], res[:, 1]), np.abs(res[:, 2]))
    if exaggeration is None:
        en = np.array([[_num(p.get("E")), _num(p.get("N"))] for p in solution.points]).reshape(-1, 2)
        en = en[np.isfinite(en).all(axis=1)]
        extent = float(np.hypot(*(en.max(axis=0) - en.min(axis=0)))) if len(en) > 1 else math.nan
        exaggeration = _exaggeration(GROUND_FRACTION * extent, size)
    flagged = control_flags(solution)
    out = []
    for p, r, h, s in zip(rows, res, horizontal, size):
        if not math.isfinite(s):
            continue
        e0, n0 = _num(p["E"]), _num(p["N"])
        de, dn = (r[0], r[1]) if h else (0.0, r[2])
        out.append(GroundVector(
            point=str(p["point"]), type=str(p["type"]), start_en_m=(e0, n0),
            end_en_m=(e0 + exaggeration * de, n0 + exaggeration * dn), height_m=_num(p.get("H")),
            res_e_m=float(r[0]), res_n_m=float(r[1]), res_h_m=float(r[2]), size_m=float(s),
            component="EN" if h else "H", exaggeration=exaggeration, flagged=str(p["point"]) in flagged))
    return out


def homography(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """The 3×3 homography H (h33 = 1) with dst ~ H·src for 4 point pairs (4-point DLT,
    Hartley & Zisserman §4.1). :raises ValueError: degenerate corners."""
    a = []
    b = []
    for (x, y), (u, v) in zip(src, dst):
        a.append([x, y, 1, 0, 0, 0, -u * x, -u * y])
        b.append(u)
        a.append([0, 0, 0, x, y, 1, -v * x, -v * y])
        b.append(v)
    h = np.linalg.solve(np.array(a, dtype=float), np.array(b, dtype=float))
    return np.append(h, 1.0).reshape(3, 3)


def apply_homography(h: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(N, 2) points mapped by ``h``."""
    p = np.column_stack([xy, np.ones(len(xy))]) @ h.T
    return p[:, :2] / p[:, 2:3]


def photo_corners_mm(project: Project, photos: Sequence[str]) -> dict[str, np.ndarray]:
    """The format corners (4×2 mm) of ``photos`` as the footprints use them."""
    refined = refine(project) if any(project.camera_of(p).kind == CameraKind.PHOTO_MM for p in photos) else None
    return {p: format_corners_mm(project, p, refined) for p in photos if p in project.photo_camera}


def image_vectors(solution: Solution, corners_mm: dict[str, np.ndarray],
                  exaggeration: float | None = None) -> list[ImageVector]:
    """Every image residual of ``solution`` on its photo's footprint (see the module docstring).

    :param corners_mm: photo → its format's 4 corners in photo mm, in the order of the
        footprint's ring (:func:`photo_corners_mm`).
    """
    maps = {}
    diag = []
    for fp in solution.footprints:
        corners = corners_mm.get(fp["photo"])
        if corners is None:
            continue
        ring = np.asarray(fp["ring"], dtype=float)[:4, :2]
        try:
            maps[fp["photo"]] = homography(np.asarray(corners, dtype=float), ring)
        except np.linalg.LinAlgError:
            continue
        diag.append(float(np.hypot(*(np.ptp(np.asarray(corners, dtype=float), axis=0)))))
    rows = [r for r in solution.image_residuals if r.get("photo") in maps]
    v_mm = np.array([[_num(r.get("vx_um")), _num(r.get("vy_um"))] for r in rows]).reshape(-1, 2) / 1000.0
    xy = np.array([[_num(r.get("x_mm")), _num(r.get("y_mm"))] for r in rows]).reshape(-1, 2)
    size_mm = np.hypot(v_mm[:, 0], v_mm[:, 1])
    if exaggeration is None:
        exaggeration = _exaggeration(IMAGE_FRACTION * (float(np.median(diag)) if diag else math.nan), size_mm)
    out = []
    by_photo: dict[str, list[int]] = {}
    for k, r in enumerate(rows):
        by_photo.setdefault(r["photo"], []).append(k)
    for photo, ks in by_photo.items():
        ks = [k for k in ks if np.isfinite(xy[k]).all() and np.isfinite(v_mm[k]).all()]
        if not ks:
            continue
        start = apply_homography(maps[photo], xy[ks])
        end = apply_homography(maps[photo], xy[ks] + exaggeration * v_mm[ks])
        for k, s, e in zip(ks, start, end):
            r = rows[k]
            out.append(ImageVector(
                photo=str(r["photo"]), point=str(r["point"]), start_en_m=(float(s[0]), float(s[1])),
                end_en_m=(float(e[0]), float(e[1])), vx_um=_num(r.get("vx_um")), vy_um=_num(r.get("vy_um")),
                size_um=float(size_mm[k] * 1000.0), w_x=_num(r.get("w_x")), w_y=_num(r.get("w_y")),
                redundancy=_num(r.get("redundancy")), blunder=str(r.get("blunder") or ""),
                exaggeration=exaggeration))
    return out


def residual_vectors(project: Project, solution: Solution) -> tuple[list[GroundVector], list[ImageVector]]:
    """Both kinds of vectors for a solved project."""
    photos = [fp["photo"] for fp in solution.footprints]
    return ground_vectors(solution), image_vectors(solution, photo_corners_mm(project, photos))
