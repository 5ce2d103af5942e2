"""Strip formation: relative orientation of each successive pair, model coordinates, and the
cantilever assembly of section 3 of the paper.

The first photo's ω, φ are zero; its κ is the multiple of 90° nearest the flight direction
(the paper takes κ = 0 for a strip flown along photo x; taking the flight direction from
the image motion lets any flight direction work, κ ≈ 90° included): the strip's x axis is
the first photo's x, y or −x, −y axis, whichever is nearest the flight, and ``models.csv``
shows a textbook dependent relative orientation. b_x of the first
model is set from the flying height so that strip units are close to metres. Each later
model holds the left camera's rotation from the model before (rotations chained), and its
scale (b_x) is chosen so that the elevations of the points common to both models agree.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import Cancelled, SolutionError
from ..geometry import rotation
from . import relative
from .intersect import midpoints


@dataclass
class PhotoObs:
    """Refined observations of one photo: point id → row in ``xy_mm``."""

    photo: str
    focal_length_mm: float
    points: np.ndarray  # (n,) str, sorted
    xy_mm: np.ndarray  # (n, 2)


@dataclass
class Model:
    left: str
    right: str
    points: np.ndarray  # (n,) ids
    ro: relative.RelativeOrientation
    scale: float  # the b_x of this model in strip units
    xyz_strip: np.ndarray  # (n, 3) model points in strip coordinates
    parallax_um: np.ndarray  # (n,) the shortest distance between the rays, at photo scale
    scale_discrepancy_m: float  # RMS elevation difference of the common points after scaling
    n_common: int  # points shared with the model before (scale transfer)
    xy_discrepancy_m: float  # RMS planimetric difference of those points


@dataclass
class StripSolution:
    """An assembled strip in strip coordinates: cameras, rotations and points."""

    name: str
    photos: list[str]
    centres: np.ndarray  # (P, 3) projection centres
    rotations: np.ndarray  # (P, 3, 3) R_image_from_strip
    models: list[Model]
    point_ids: np.ndarray  # (N,)
    points: np.ndarray  # (N, 3) mean of the models' determinations
    n_photos: np.ndarray  # (N,) photos in which each point was measured
    warnings: list[str] = field(default_factory=list)


def _common(a: PhotoObs, b: PhotoObs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ids, ia, ib = np.intersect1d(a.points, b.points, assume_unique=True, return_indices=True)
    return ids, ia, ib


def flight_kappa(left: PhotoObs, right: PhotoObs) -> float:
    """κ of the first photo that puts the strip x axis along the flight.

    Images move against the flight: the flight direction in photo axes is −mean(x'' − x').
    With A' = A_κ, the model x axis is A'ᵀ(1, 0, 0) = (cos κ, −sin κ, 0) in photo axes.
    """
    ids, ia, ib = _common(left, right)
    if len(ids) == 0:
        raise SolutionError(f"photos {left.photo!r} and {right.photo!r} share no points")
    d = -(right.xy_mm[ib] - left.xy_mm[ia]).mean(axis=0)
    return float(np.arctan2(-d[1], d[0]))


def strip_kappa(flight_kappa_rad: float) -> float:
    """κ of the first photo: the multiple of 90° nearest the flight direction (0 for a strip flown
    along photo x, as in the paper's examples), so that the first model is a textbook dependent
    relative orientation (left photo ω = φ = 0, κ = 0 when flown along x)."""
    return float(np.round(flight_kappa_rad / (np.pi / 2)) * (np.pi / 2))


def assemble(name: str, obs: list[PhotoObs], flying_above_ground_m: float,
             cancel=None, progress=None) -> StripSolution:
    """Form and assemble a strip from the refined observations of its photos in flight order."""
    if len(obs) < 2:
        raise SolutionError(f"strip {name!r}: {len(obs)} photo(s); a strip needs at least 2")
    kappa0 = strip_kappa(flight_kappa(obs[0], obs[1]))
    a_left = rotation.matrix(0.0, 0.0, kappa0)
    centres = [np.zeros(3)]
    rotations = [a_left]
    models: list[Model] = []
    prev: Model | None = None
    start = np.array([0.0, 0.0, kappa0])
    for k in range(len(obs) - 1):
        if cancel is not None and cancel():
            raise Cancelled("cancelled during relative orientation")
        left, right = obs[k], obs[k + 1]
        label = f"strip {name!r}, model {left.photo}-{right.photo}"
        ids, ia, ib = _common(left, right)
        q_l = relative.image_vectors(left.xy_mm[ia], left.focal_length_mm)
        q_r = relative.image_vectors(right.xy_mm[ib], right.focal_length_mm)
        ro = relative.orient(q_l, q_r, a_left, 1.0, start_angles_rad=start, label=label)
        p_l = q_l @ a_left
        p_r = q_r @ ro.a_right
        inter = midpoints(ro.b, p_l, p_r, label=label)  # eqs. 11–15, with b_x = 1
        depth = 0.5 * (inter.lam * np.linalg.norm(p_l, axis=1) + inter.mu * np.linalg.norm(p_r, axis=1))
        _check_rays(inter, depth, ids, label)
        parallax_um = np.linalg.norm(inter.gap, axis=1) / depth * left.focal_length_mm * 1000.0
        origin = centres[-1]
        n_common, disc, xy_disc = 0, float("nan"), float("nan")
        if prev is None:
            # b_x from the flying height: the mean model depth should be the height above ground
            scale = flying_above_ground_m / float(np.median(-inter.xyz[:, 2]))
        else:
            common, ic, ip = np.intersect1d(ids, prev.points, return_indices=True)
            n_common = len(common)
            if n_common == 0:
                raise SolutionError(
                    f"{label}: no point is common with the previous model ({prev.left}-{prev.right}); "
                    "the scale cannot be carried (points in the triple overlap are needed)"
                )
            z_model = inter.xyz[ic, 2]
            z_prev = prev.xyz_strip[ip, 2] - origin[2]
            scale = float(z_prev @ z_model / (z_model @ z_model))  # elevations agree (least squares)
            disc = float(np.sqrt(np.mean((z_prev - scale * z_model) ** 2)))
            xy_disc = float(np.sqrt(np.mean(np.sum(
                (prev.xyz_strip[ip, :2] - origin[:2] - scale * inter.xyz[ic, :2]) ** 2, axis=1))))
        if not np.isfinite(scale) or scale <= 0:
            raise SolutionError(f"{label}: the model scale cannot be determined (got {scale})")
        model = Model(left.photo, right.photo, ids, ro, scale, origin + scale * inter.xyz, parallax_um,
                      disc, n_common, xy_disc)
        models.append(model)
        centres.append(origin + scale * ro.b)
        rotations.append(ro.a_right)
        a_left = ro.a_right  # rotations chained: camera O' of the next model is O'' of this one
        start = ro.angles_rad.copy()
        prev = model
        if progress is not None:
            progress((k + 1) / (len(obs) - 1), f"strip {name}: model {left.photo}-{right.photo}")
    point_ids, points = _mean_points(models)
    counts = _photo_counts(obs, point_ids)
    return StripSolution(name, [o.photo for o in obs], np.array(centres), np.array(rotations), models,
                         point_ids, points, counts)


def _check_rays(inter, depth: np.ndarray, ids: np.ndarray, label: str) -> None:
    """Rays must meet in front of both cameras and nearly intersect; else the geometry is wrong."""
    behind = (inter.lam <= 0) | (inter.mu <= 0)
    if behind.any():
        raise SolutionError(
            f"{label}: the rays of point(s) {', '.join(ids[behind][:5].tolist())} meet behind the cameras; "
            "check the focal length, the photo order and the image coordinate units"
        )
    miss = np.linalg.norm(inter.gap, axis=1) / depth  # the shortest segment over the ray length
    if np.median(miss) > 0.01:  # rays miss by more than 1 % of their length: not a stereo model
        raise SolutionError(
            f"{label}: the rays miss each other by {np.median(miss) * 100:.1f} % of their length after relative "
            "orientation; the focal length, the tilts or the point ids are wrong"
        )


def _mean_points(models: list[Model]) -> tuple[np.ndarray, np.ndarray]:
    ids = np.concatenate([m.points for m in models])
    xyz = np.concatenate([m.xyz_strip for m in models])
    uniq, inv = np.unique(ids, return_inverse=True)
    sums = np.zeros((len(uniq), 3))
    np.add.at(sums, inv, xyz)
    counts = np.bincount(inv, minlength=len(uniq))
    return uniq, sums / counts[:, None]


def _photo_counts(obs: list[PhotoObs], ids: np.ndarray) -> np.ndarray:
    allp = np.concatenate([o.points for o in obs])
    uniq, counts = np.unique(allp, return_counts=True)
    return counts[np.searchsorted(uniq, ids)]
