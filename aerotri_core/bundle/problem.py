"""The bundle adjustment's typed inputs and outputs: problem, options, start, result.

Checked on construction (shapes, indices, finiteness); no solving here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError

if TYPE_CHECKING:
    from ..imaging.forward import BlockImageModel

PHOTO_PARAMS = ("X", "Y", "Z", "omega", "phi", "kappa")
POINT_PARAMS = ("X", "Y", "Z")
_EYE3 = np.eye(3)
MAX_LISTED = 50  # warnings that list points one by one stop after this many


# --------------------------------------------------------------------------------------
# Public data classes
# --------------------------------------------------------------------------------------


@dataclass
class CameraUnknowns:
    """Camera parameters estimated by the bundle (self-calibration).

    ``camera[c]`` is the index of a camera of ``BundleProblem.image_model.cameras``;
    ``names[c]`` its parameters to estimate (of ``imaging.forward.CAMERA_PARAMS``), started at
    the camera's values; ``prior_sigma[c]`` their a-priori standard deviations (same order, inf:
    no prior), which make the nominal values weighted observations of them; ``labels[c]`` the
    camera's name for messages and outputs.
    """

    camera: list[int]
    names: list[tuple[str, ...]]
    prior_sigma: list[np.ndarray]
    labels: list[str]

    @property
    def size(self) -> int:
        return sum(len(n) for n in self.names)


@dataclass
class BundleProblem:
    """The observations of a block, all in the local frame (metres, radians, mm).

    ``obs_*`` are the M image observations (one per measured point per photo), ``ctrl_*``
    the K control points (check points are *not* passed), ``gnss_*``/``imu_*`` optional
    camera position / attitude observations, ``level_*`` the optional level prior: ω and φ of
    the photos ``level_photo`` observed as 0 with the σ ``level_sigma_rad`` ((L,) or (L, 2);
    near-vertical photos without an IMU attitude). A NaN control component is not given; a
    control sigma of 0 holds that coordinate fixed (eliminated from the unknowns, not
    weighted).

    ``obs_xy_mm`` / ``obs_sigma_mm`` are the refined (ideal) photo coordinates; they give the
    start values, and the observations when ``image_model`` is None. With an
    ``image_model`` (``imaging.forward.BlockImageModel``, or anything with its ``predict``
    and ``image_mm_from_measured_delta``) the bundle observes ``obs_measured`` — the
    coordinates as measured (px, comparator units or mm), weighted by
    ``obs_sigma_measured`` in those units — through the forward image chain.
    """

    photo_ids: list[str]
    point_ids: list[str]
    focal_mm: np.ndarray
    obs_photo: np.ndarray
    obs_point: np.ndarray
    obs_xy_mm: np.ndarray
    obs_sigma_mm: np.ndarray
    obs_group: np.ndarray
    group_names: list[str]
    ctrl_point: np.ndarray
    ctrl_xyz_m: np.ndarray
    ctrl_sigma_m: np.ndarray
    gnss_photo: np.ndarray | None = None
    gnss_xyz_m: np.ndarray | None = None
    gnss_sigma_m: np.ndarray | None = None
    imu_photo: np.ndarray | None = None
    imu_angles_rad: np.ndarray | None = None
    imu_sigma_rad: np.ndarray | None = None
    level_photo: np.ndarray | None = None
    level_sigma_rad: np.ndarray | None = None
    image_model: BlockImageModel | None = None
    obs_measured: np.ndarray | None = None
    obs_sigma_measured: np.ndarray | None = None
    calibration: CameraUnknowns | None = None
    datum: str = "control"  # "inner": a free network (minimum-trace inner constraints)
    scale_distance: tuple[int, int, float] | None = None  # inner datum: points i, j at this distance (m)

    @property
    def n_photos(self) -> int:
        return len(self.photo_ids)

    @property
    def n_points(self) -> int:
        return len(self.point_ids)

    def checked(self) -> CheckedProblem:
        """A copy with arrays of the right dtype and shape; InputError naming what is wrong."""
        n_p, n_n = len(self.photo_ids), len(self.point_ids)
        if n_p == 0:
            raise InputError("bundle: no photos")
        focal = _float_array(self.focal_mm, "focal_mm", (n_p,))
        if np.any(~np.isfinite(focal)) or np.any(focal <= 0):
            bad = int(np.flatnonzero(~(focal > 0))[0])
            raise InputError(f"photo {self.photo_ids[bad]}: focal length must be positive, got {focal[bad]}")
        ph = _index_array(self.obs_photo, "obs_photo", n_p)
        m = len(ph)
        pt = _index_array(self.obs_point, "obs_point", n_n, (m,))
        xy = _float_array(self.obs_xy_mm, "obs_xy_mm", (m, 2))
        sig = np.asarray(self.obs_sigma_mm, dtype=float)
        if sig.shape == (m,):
            sig = np.repeat(sig[:, None], 2, axis=1)
        sig = _float_array(sig, "obs_sigma_mm", (m, 2))
        for name, arr in (("coordinates", xy), ("sigma", sig)):
            bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
            if bad.size:
                i = bad[0]
                raise InputError(
                    f"photo {self.photo_ids[ph[i]]}, point {self.point_ids[pt[i]]}: image {name} not finite")
        bad = np.flatnonzero(~(sig > 0).all(axis=1))
        if bad.size:
            i = bad[0]
            raise InputError(
                f"photo {self.photo_ids[ph[i]]}, point {self.point_ids[pt[i]]}: image sigma must be positive")
        names = list(self.group_names) if self.group_names else ["image"]
        grp = _index_array(self.obs_group if self.obs_group is not None else np.zeros(m, int),
                           "obs_group", len(names), (m,))
        cp = _index_array(self.ctrl_point, "ctrl_point", n_n)
        k = len(cp)
        if len(np.unique(cp)) != k:
            dup = cp[np.flatnonzero(np.bincount(cp, minlength=n_n)[cp] > 1)[0]]
            raise InputError(f"point {self.point_ids[dup]}: given twice as control")
        cxyz = _float_array(self.ctrl_xyz_m, "ctrl_xyz_m", (k, 3))
        csig = _float_array(self.ctrl_sigma_m, "ctrl_sigma_m", (k, 3))
        bad = np.flatnonzero((np.isfinite(cxyz) & ~(csig >= 0)).any(axis=1))
        if bad.size:
            raise InputError(f"control point {self.point_ids[cp[bad[0]]]}: sigma must be positive "
                             "(or 0: held fixed)")
        meas = msig = None
        if self.image_model is not None:
            if self.obs_measured is None or self.obs_sigma_measured is None:
                raise InputError("bundle: an image_model needs obs_measured and obs_sigma_measured")
            meas = _float_array(self.obs_measured, "obs_measured", (m, 2))
            msig = np.asarray(self.obs_sigma_measured, dtype=float)
            if msig.shape == (m,):
                msig = np.repeat(msig[:, None], 2, axis=1)
            msig = _float_array(msig, "obs_sigma_measured", (m, 2))
            bad = np.flatnonzero(~(np.isfinite(meas).all(axis=1) & (msig > 0).all(axis=1)))
            if bad.size:
                i = bad[0]
                raise InputError(f"photo {self.photo_ids[ph[i]]}, point {self.point_ids[pt[i]]}: measured "
                                 "coordinates not finite or sigma not positive")
        gph, gxyz, gsig = _optional_obs(self.gnss_photo, self.gnss_xyz_m, self.gnss_sigma_m, n_p, "gnss")
        iph, iang, isig = _optional_obs(self.imu_photo, self.imu_angles_rad, self.imu_sigma_rad, n_p, "imu")
        lph, lsig = _level_prior(self.level_photo, self.level_sigma_rad, n_p)
        for label, p_idx, val, s in (("GNSS", gph, gxyz, gsig), ("IMU", iph, iang, isig)):
            bad = np.flatnonzero((np.isfinite(val) & ~(s > 0)).any(axis=1))
            if bad.size:
                raise InputError(f"photo {self.photo_ids[p_idx[bad[0]]]}: {label} sigma must be positive")
        calib = self.calibration
        if calib is not None and calib.size:
            if self.image_model is None:
                raise InputError("bundle: self-calibration needs an image_model (the measurements observed)")
            from ..imaging.forward import CAMERA_PARAMS
            for c, params, psig in zip(calib.camera, calib.names, calib.prior_sigma):
                if not 0 <= c < len(self.image_model.cameras):
                    raise InputError(f"bundle: calibration camera index {c} outside the image model's cameras")
                unknown = [n for n in params if n not in CAMERA_PARAMS]
                if unknown:
                    raise InputError(f"bundle: unknown camera parameter {unknown[0]!r}")
                if len(np.asarray(psig)) != len(params) or np.any(~(np.asarray(psig, float) > 0)):
                    raise InputError("bundle: calibration prior sigmas must be positive, one per parameter")
        elif calib is not None:
            calib = None
        if self.datum not in ("control", "inner"):
            raise InputError(f"bundle: datum must be 'control' or 'inner', got {self.datum!r}")
        if self.scale_distance is not None:
            i, j, dist = self.scale_distance
            if not (0 <= int(i) < n_n and 0 <= int(j) < n_n and int(i) != int(j)) or not dist > 0:
                raise InputError("bundle: scale_distance needs two different points and a positive distance")
        return CheckedProblem(
            photo_ids=[str(p) for p in self.photo_ids], point_ids=[str(p) for p in self.point_ids],
            focal_mm=focal, obs_photo=ph, obs_point=pt, obs_xy_mm=xy, obs_sigma_mm=sig, obs_group=grp,
            group_names=names, ctrl_point=cp, ctrl_xyz_m=cxyz, ctrl_sigma_m=csig,
            gnss_photo=gph, gnss_xyz_m=gxyz, gnss_sigma_m=gsig,
            imu_photo=iph, imu_angles_rad=iang, imu_sigma_rad=isig, level_photo=lph, level_sigma_rad=lsig,
            image_model=self.image_model, obs_measured=meas, obs_sigma_measured=msig,
            calibration=calib, datum=self.datum, scale_distance=self.scale_distance)


@dataclass
class CheckedProblem(BundleProblem):
    """A ``BundleProblem`` as ``BundleProblem.checked`` returns it: the optional GNSS, IMU and
    level-prior observations are arrays (empty when not given), the image observations' sigmas
    (M, 2), the level prior's (L, 2)."""

    gnss_photo: np.ndarray
    gnss_xyz_m: np.ndarray
    gnss_sigma_m: np.ndarray
    imu_photo: np.ndarray
    imu_angles_rad: np.ndarray
    imu_sigma_rad: np.ndarray
    level_photo: np.ndarray
    level_sigma_rad: np.ndarray


@dataclass
class BundleOptions:
    """Iteration, testing and output options.

    Convergence: the largest correction (m or rad) is below ``step_tolerance``, or the
    relative change of the cost is below ``tolerance`` while the largest correction is
    below 100 x ``step_tolerance``.
    """

    max_iterations: int = 20
    tolerance: float = 1e-6
    step_tolerance: float = 1e-6
    reject_blunders: bool = False
    alpha: float = 0.001  # test-wise level of the w-tests, used when alpha_block is None
    alpha_block: float | None = None  # block-wise level: the test-wise one follows the number of tests
    max_rejections: int = 50
    covariance: bool = True
    correlation_warning: float = 0.95
    condition_limit: float = 1e12


@dataclass
class BundleStart:
    """Start values: photo_xyz_m (P,3), photo_angles_rad (P,3) omega, phi, kappa; points_m (N,3)."""

    photo_xyz_m: np.ndarray
    photo_angles_rad: np.ndarray
    points_m: np.ndarray


@dataclass
class BundleResult:
    """The adjusted block. Sigmas are a-posteriori (scaled by sigma0); NaN where not estimated.

    Residuals are observed (given) minus computed. With an image model the image
    observations are the measurements: ``residual_measured`` in the measured units (px,
    comparator units, mm) and ``residual_mm`` the same at image scale, in photo axes
    (through the interior orientation only); without, both are the residuals of the
    refined coordinates (mm). ``w`` is Baarda's normalised residual
    v / (sigma sqrt(r)) with the a-priori sigma; for an observation that is not active
    (rejected), v / sqrt(sigma^2 + q_computed), the test of an observation left out.
    """

    photo_xyz_m: np.ndarray
    photo_angles_rad: np.ndarray
    points_m: np.ndarray
    sigma_photo: np.ndarray
    sigma_points: np.ndarray
    sigma0: float
    redundancy: int
    iterations: int
    cost: float
    residual_mm: np.ndarray
    redundancy_number: np.ndarray
    w: np.ndarray
    blunder: np.ndarray
    active: np.ndarray
    point_solved: np.ndarray
    ctrl_residual_m: np.ndarray
    ctrl_redundancy_number: np.ndarray
    ctrl_w: np.ndarray
    ctrl_blunder: np.ndarray
    ctrl_active: np.ndarray
    photo_cov: np.ndarray
    point_cov: np.ndarray
    critical_w: float
    rejections: list[dict] = field(default_factory=list)
    snooping: dict = field(default_factory=dict)  # snooping.Level: tests, levels, critical value, chance flags
    variance_components: dict[str, dict] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    timings_s: list[float] = field(default_factory=list)
    covariance_s: float = 0.0
    total_iterations: int = 0
    n_observations: int = 0
    n_unknowns: int = 0
    residual_measured: np.ndarray | None = None
    ctrl_fixed: np.ndarray | None = None  # (K, 3) control coordinates held fixed (sigma 0)
    cameras: list = field(default_factory=list)  # CameraEstimate per calibrated camera
    datum: str = "control"
    datum_info: dict = field(default_factory=dict)  # inner datum: centroid, scale, the minimal datum used
    observations: dict[str, ObservationResult] = field(default_factory=dict)

    def _observed(self, kind: str, what: str) -> np.ndarray:
        obs = self.observations.get(kind)
        return getattr(obs, what) if obs is not None else np.zeros((0, 3))

    @property
    def gnss_residual_m(self) -> np.ndarray:
        """(G, 3) given − computed GNSS positions, m."""
        return self._observed("gnss", "residual")

    @property
    def gnss_w(self) -> np.ndarray:
        return self._observed("gnss", "w")

    @property
    def imu_residual_rad(self) -> np.ndarray:
        """(I, 3) given − computed IMU angles, rad (within ±π)."""
        return self._observed("imu", "residual")

    @property
    def imu_w(self) -> np.ndarray:
        return self._observed("imu", "w")


@dataclass
class ObservationResult:
    """One kind of observed photo parameters at the solution (GNSS positions, IMU attitudes, the
    level prior): per observation row the photo (index), and per component (``components``, e.g.
    E, N, H or omega, phi) the residual observed − computed (``unit``: m or rad), its redundancy
    number and Baarda's w (NaN without statistics) and whether it is given (``active``)."""

    kind: str
    photo: np.ndarray  # (G,)
    components: tuple[str, ...]
    unit: str
    residual: np.ndarray  # (G, c)
    redundancy_number: np.ndarray  # (G, c)
    w: np.ndarray  # (G, c)
    active: np.ndarray  # (G, c)


@dataclass
class CameraEstimate:
    """A camera estimated by a self-calibrating bundle: its parameters, their a-posteriori
    covariance (scaled by sigma0) and their covariance with every photo's exterior orientation."""

    label: str
    camera: object  # project.Camera with the estimated values
    names: tuple[str, ...]
    values: np.ndarray
    start: np.ndarray
    cov: np.ndarray  # (n, n)
    photo_cov: np.ndarray  # (P, 6, n): cov(photo parameters, camera parameters)
    photos: np.ndarray  # indices of the photos taken with this camera

    @property
    def sigma(self) -> np.ndarray:
        return np.sqrt(np.diag(self.cov))


# --------------------------------------------------------------------------------------
# Collinearity and its analytic Jacobian
# --------------------------------------------------------------------------------------



# Small helpers
# --------------------------------------------------------------------------------------


def _float_array(a, name: str, shape: tuple[int, ...]) -> np.ndarray:
    try:
        out = np.asarray(a, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"bundle: {name} is not numeric") from exc
    if out.shape != shape:
        raise InputError(f"bundle: {name} has shape {out.shape}, expected {shape}")
    return out


def _index_array(a, name: str, n: int, shape: tuple[int, ...] | None = None) -> np.ndarray:
    out = np.asarray(a)
    if out.size == 0:
        out = out.astype(int).reshape(0)
    if out.ndim != 1 or (shape is not None and out.shape != shape):
        raise InputError(f"bundle: {name} has shape {out.shape}, expected {shape or '(n,)'}")
    if not np.issubdtype(out.dtype, np.integer):
        raise InputError(f"bundle: {name} must be integer indices")
    if out.size and (out.min() < 0 or out.max() >= n):
        raise InputError(f"bundle: {name} has indices outside 0..{n - 1}")
    return out.astype(np.int64)


def _level_prior(photo, sig, n_p: int) -> tuple[np.ndarray, np.ndarray]:
    """The level prior's photos and σ (L, 2), checked: each photo once, σ positive."""
    if photo is None or len(photo) == 0:
        return np.zeros(0, np.int64), np.ones((0, 2))
    ph = _index_array(photo, "level_photo", n_p)
    if len(np.unique(ph)) != len(ph):
        raise InputError("bundle: level_photo lists a photo twice")
    s = np.asarray(sig, dtype=float)
    if s.shape in ((), (len(ph),)):
        s = np.broadcast_to(s.reshape(-1, 1) if s.ndim else s, (len(ph), 2)).copy()
    s = _float_array(s, "level_sigma_rad", (len(ph), 2))
    if not (np.isfinite(s) & (s > 0)).all():
        raise InputError("bundle: the level prior's sigma must be positive and finite")
    return ph, s


def _optional_obs(photo, val, sig, n_p: int, name: str):
    if photo is None or len(photo) == 0:
        return np.zeros(0, np.int64), np.zeros((0, 3)), np.ones((0, 3))
    ph = _index_array(photo, f"{name}_photo", n_p)
    g = len(ph)
    if len(np.unique(ph)) != g:
        raise InputError(f"bundle: {name}_photo lists a photo twice")
    v = _float_array(val, f"{name} values", (g, 3))
    s = np.asarray(sig, dtype=float)
    if s.shape == (g,):
        s = np.repeat(s[:, None], 3, axis=1)
    s = _float_array(s, f"{name}_sigma", (g, 3))
    return ph, v, s
