"""Rigorous bundle block adjustment (pure math, no file I/O).

Unknowns: per photo the projection centre C (m) and omega, phi, kappa (rad) of
A = R_image_from_object (``rotation.matrix``); per point its local-frame coordinates X (m).
Observations: the image coordinates as measured (px, comparator units or mm), predicted by
the collinearity equations

    x = -f (A (X - C))_x / (A (X - C))_z,      y = -f (A (X - C))_y / (A (X - C))_z

(ideal photo mm) followed by the forward image model of the photo (refraction, earth
curvature, lens distortion, principal point, interior orientation:
``imaging.forward.BlockImageModel``), weighted by their sigma in the measured units; without
an image model, the refined photo coordinates (mm, principal point origin, x right, y up)
themselves. Further: weighted control coordinates (any of X, Y, Z; sigma 0 holds a
coordinate fixed: it is eliminated from the unknowns), and optionally camera positions
(GNSS) and attitudes (IMU). Gauss-Newton with Levenberg-Marquardt damping when a step would increase
the cost; analytic Jacobians, vectorised over observations; sparse normal equations
reduced to the photo parameters by the Schur complement (3x3 point blocks inverted all at
once; the 6x6 photo blocks of the reduced system summed over the pairs of observations of a
common point, ``statistics.PhotoPairs``). The reduced camera system is factored as a band (photos reordered to a small
bandwidth: strip by strip for a regular block, reverse Cuthill-McKee otherwise; LAPACK's
banded Cholesky) while that is cheap, else by CHOLMOD (scikit-sparse, if importable) or
SuperLU with a minimum-degree ordering. The same band gives the needed blocks of its
inverse for the covariance (``statistics.BandedCholesky``).

After convergence: the cofactors needed for the precision of every photo and point and
for the redundancy numbers of every observation (``statistics``), Baarda's w-tests, and,
on request, data snooping: the largest |w| above the critical value is removed and the
block re-solved, one observation at a time.

Everything is in whitened units inside: residuals and Jacobian rows are divided by the
a-priori standard deviation, so the a-priori variance of unit weight is 1.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..errors import Cancelled, InputError, SolutionError
from ..geometry import rotation
from ..geometry.collinearity import collinearity
from . import calibration, snooping
from . import statistics as stats
from .problem import (
    _EYE3,
    MAX_LISTED,
    PHOTO_PARAMS,
    POINT_PARAMS,
    BundleOptions,
    BundleProblem,
    BundleResult,
    BundleStart,
    CameraEstimate,
    CheckedProblem,
    _float_array,
)

try:  # optional, faster; SuperLU is used when it is missing or fails
    from sksparse.cholmod import cholesky as _cholmod_cholesky  # type: ignore
except Exception:  # pragma: no cover - depends on the environment
    _cholmod_cholesky = None




def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


# --------------------------------------------------------------------------------------
# Internal machinery
# --------------------------------------------------------------------------------------


@dataclass
class _State:
    c: np.ndarray  # (P,3)
    ang: np.ndarray  # (P,3)
    x: np.ndarray  # (N,3)
    k: np.ndarray = field(default_factory=lambda: np.zeros(0))  # camera parameters (self-calibration)

    def plus(self, d_photo: np.ndarray, d_point: np.ndarray, point_on: np.ndarray,
             d_cam: np.ndarray | None = None) -> _State:
        x = self.x.copy()
        x[point_on] += d_point[point_on]
        k = self.k + d_cam if d_cam is not None and len(d_cam) else self.k
        return _State(self.c + d_photo[:, :3], self.ang + d_photo[:, 3:], x, k)


@dataclass
class _Linear:
    u: np.ndarray  # (P,6,6)
    bc: np.ndarray  # (P,6)
    v: np.ndarray  # (N,3,3)
    bp: np.ndarray  # (N,3)
    wb: np.ndarray  # (m,6,3) per active observation
    obs_at: tuple[np.ndarray, np.ndarray, int, int]  # photo and point of each active observation; P, N
    # self-calibration (n_k camera parameters): photo-camera, camera-camera, camera-point blocks
    hk: np.ndarray | None = None  # (P,6,n_k)
    kk: np.ndarray | None = None  # (n_k,n_k)
    bk: np.ndarray | None = None  # (n_k,)
    wk: np.ndarray | None = None  # (N,n_k,3)

    @cached_property
    def w(self) -> sp.csr_matrix:
        """W (6P, 3N) as a sparse matrix, built on first use (the solver works on the blocks
        ``wb``; the inner datum's dense covariance reads it)."""
        ph, pt, n_p, n_n = self.obs_at
        rows = np.broadcast_to(6 * ph[:, None, None] + np.arange(6)[None, :, None], self.wb.shape)
        cols = np.broadcast_to(3 * pt[:, None, None] + np.arange(3)[None, None, :], self.wb.shape)
        return sp.coo_matrix((self.wb.ravel(), (rows.ravel(), cols.ravel())), shape=(6 * n_p, 3 * n_n)).tocsr()


@dataclass
class _Reduced:
    blocks: stats.PhotoBlocks  # reduced camera matrix, unscaled, by its 6×6 photo blocks
    rhs: np.ndarray
    vinv: np.ndarray
    s_pk: np.ndarray | None = None  # (6P, n_k) photo-camera block of the reduced system
    s_kk: np.ndarray | None = None  # (n_k, n_k)
    rhs_k: np.ndarray | None = None

    @property
    def s(self) -> sp.csr_matrix:
        """The reduced camera matrix as a sparse matrix, built on first use (the factorisations
        other than the band, the inner datum, the messages of a singular system)."""
        return self.blocks.tocsr()


BAND_FLOPS = 2e10  # above this n·b², CHOLMOD (when installed) instead of the band
BAND_FLOPS_NO_CHOLMOD = 4e11  # without CHOLMOD: the band up to this n·b² (SuperLU is ~5x slower at 1e11) ...
BAND_BYTES_MAX = 2 * 1024**3  # ... and while the band's storage stays below this; SuperLU beyond


def factorisation_kind(n: int, bandwidth: int, cholmod: bool | None = None) -> str:
    """Which factorisation ``_Factor`` uses for a reduced camera system of n unknowns whose photos,
    in their order, have ``bandwidth``: "band", "cholmod" or "superlu" (docs/benchmark.md)."""
    cholmod = _cholmod_cholesky is not None if cholmod is None else cholmod
    b = 6 * bandwidth + 5
    flops = n * float(b) ** 2
    if flops <= BAND_FLOPS:
        return "band"
    if cholmod:
        return "cholmod"
    if flops <= BAND_FLOPS_NO_CHOLMOD and 8.0 * (b + 1) * n <= BAND_BYTES_MAX:
        return "band"
    return "superlu"


class _Factor:
    """The reduced camera system's factorisation, chosen by size (``factorisation_kind``).

    Banded Cholesky (LAPACK, photos in a bandwidth-reducing order: strip by strip for a
    regular block) while n·b² is small; above, CHOLMOD's supernodal Cholesky (scikit-sparse,
    if importable; its own fill-reducing ordering, AMD or METIS) — else the band still while
    its cost and storage are bounded, then SuperLU in symmetric mode with a minimum-degree
    ordering, all on the Jacobi-scaled matrix.
    """

    def __init__(self, s: stats.PhotoBlocks | sp.spmatrix, order: np.ndarray, bandwidth: int):
        self.band: stats.BandedCholesky | None = None
        self.lu: Any = None  # scipy's SuperLU
        self.chol: Any = None  # CHOLMOD's factor
        n = s.shape[0]
        kind = factorisation_kind(n, bandwidth)
        if kind == "band":
            self.band = stats.BandedCholesky(s, order, bandwidth)
            return
        s = s.tocsr()
        self.d = 1.0 / np.sqrt(s.diagonal())
        ds = sp.diags(self.d)
        ss = (ds @ s @ ds).tocsc()
        if kind == "cholmod":
            try:
                self.chol = _cholmod_cholesky(ss)
                return
            except Exception:
                self.chol = None
        self.lu = splu(ss, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})

    def solve(self, b: np.ndarray) -> np.ndarray:
        if self.band is not None:
            return self.band.solve(b)
        if self.chol is not None:
            return self.d * np.asarray(self.chol(self.d * b)).ravel()
        return self.d * self.lu.solve(self.d * b)

    def smallest_pivot(self) -> tuple[float, int]:
        """(min/max pivot ratio, parameter of the smallest pivot); (1, -1) if unknown."""
        if self.band is not None:
            return self.band.min_pivot_ratio, self.band.smallest_pivot_param
        if self.lu is None:
            return 1.0, -1
        piv = np.abs(self.lu.U.diagonal())
        k = int(np.argmin(piv))
        col = int(np.flatnonzero(self.lu.perm_c == k)[0])
        return float(piv[k] / max(piv.max(), 1e-300)), col


class _Model:
    """The observation equations of one problem, with its active sets."""

    def __init__(self, prob: CheckedProblem, start_points_m: np.ndarray):
        self.p = prob
        self.plan_xy = np.nan_to_num(start_points_m[:, :2])
        self.n_p, self.n_n = prob.n_photos, prob.n_points
        self.ph, self.pt = prob.obs_photo, prob.obs_point
        self.chain = prob.image_model
        self.calib = calibration.Layout(prob) if prob.calibration is not None else None
        self.n_k = self.calib.n if self.calib is not None else 0
        self.r_max_mm = float(np.max(np.hypot(*prob.obs_xy_mm.T), initial=1.0))
        self.inner = False
        self.datum_points: list[tuple[int, int]] = []
        # the reduced camera system's photo order and its bandwidth (set by ``adjust``)
        self.order: np.ndarray
        self.bandwidth: int
        if self.chain is not None:  # the measurements as measured, through the image model
            # BundleProblem.checked: an image model comes with its measurements
            assert prob.obs_measured is not None and prob.obs_sigma_measured is not None
            self.obs, self.sig = prob.obs_measured, prob.obs_sigma_measured
        else:
            self.obs, self.sig = prob.obs_xy_mm, prob.obs_sigma_mm
        self.cp = prob.ctrl_point
        self.cgiven = np.isfinite(prob.ctrl_xyz_m)
        # control coordinates with sigma 0 are held fixed: not unknowns, not observations
        self.cfixed = self.cgiven & (prob.ctrl_sigma_m == 0)
        self.fixed = np.zeros((self.n_n, 3), bool)
        self.fixed[self.cp] = self.cfixed
        self.any_fixed = bool(self.cfixed.any())
        self.ggiven = np.isfinite(prob.gnss_xyz_m)
        self.igiven = np.isfinite(prob.imu_angles_rad)
        m = len(self.ph)
        self.obs_on = np.ones(m, bool)  # False once rejected
        self.ctrl_on = self.cgiven & ~self.cfixed  # weighted control, False once rejected
        self.point_excluded = np.zeros(self.n_n, bool)
        self.warnings: list[str] = []
        self.refresh()

    # ---- active sets ----------------------------------------------------------------

    def refresh(self) -> None:
        """Exclude points that cannot be determined; recompute the active index sets."""
        p = self.p
        while True:
            on = self.obs_on & ~self.point_excluded[self.pt]
            pairs = np.unique(self.pt[on] * self.n_p + self.ph[on])
            n_rays = np.bincount(pairs // self.n_p, minlength=self.n_n)
            n_ctrl = np.zeros(self.n_n, int)
            ctrl_on = (self.ctrl_on | self.cfixed) & ~self.point_excluded[self.cp][:, None]
            n_ctrl[self.cp] = ctrl_on.sum(axis=1)
            ok = (n_rays >= 2) | ((n_rays == 1) & (n_ctrl >= 1))
            observed = np.zeros(self.n_n, bool)
            observed[self.pt] = True
            observed[self.cp] = True
            new = observed & ~ok & ~self.point_excluded
            if not new.any():
                break
            photo_of = np.full(self.n_n, -1)
            photo_of[self.pt[on]] = self.ph[on]
            listed = np.flatnonzero(new)
            for j in listed[:MAX_LISTED]:
                pid = p.point_ids[j]
                if n_rays[j] == 0 and n_ctrl[j] > 0:
                    self.warnings.append(f"control point {pid} is not measured on any photo: not used")
                elif n_rays[j] == 0:
                    self.warnings.append(f"point {pid} has no active measurement left: excluded, "
                                         "coordinates left empty")
                else:
                    self.warnings.append(f"point {pid} is measured on only 1 photo "
                                         f"({p.photo_ids[photo_of[j]]}) and has no control: excluded, "
                                         "coordinates left empty")
            if len(listed) > MAX_LISTED:
                self.warnings.append(f"... and {len(listed) - MAX_LISTED} more points excluded (measured on "
                                     "fewer than 2 photos and not controlled)")
            self.point_excluded |= new
        self.point_on = observed & ~self.point_excluded
        self.ia = np.flatnonzero(self.obs_on & self.point_on[self.pt])
        self.ka = self.ctrl_on & self.point_on[self.cp][:, None]
        self.ga = self.ggiven
        self.imua = self.igiven
        ph, pt = self.ph[self.ia], self.pt[self.ia]
        self.by_photo = stats.summing_matrix(ph, self.n_p)  # sums over the active observations
        self.by_point = stats.summing_matrix(pt, self.n_n)
        self.pairs = stats.photo_pairs(ph, pt, self.n_p, self.n_n)  # the blocks of S (``reduce``)
        self.n_obs = (2 * len(self.ia) + int(self.ka.sum()) + int(self.ga.sum()) + int(self.imua.sum()))
        self.n_unknowns = 6 * self.n_p + 3 * int(self.point_on.sum()) - int(self.fixed[self.point_on].sum())
        if self.calib is not None:
            self.n_obs += int(self.calib.has_prior.sum())
            self.n_unknowns += self.n_k
        self.fixed_on = self.fixed & self.point_on[:, None]

    def check_geometry(self) -> None:
        """Photos with too few observations and datum defects: SolutionError."""
        p = self.p
        pairs = np.unique(self.ph[self.ia] * self.n_n + self.pt[self.ia])
        n_pts = np.bincount(pairs // self.n_n, minlength=self.n_p)
        extra = np.zeros(self.n_p, int)
        if len(p.gnss_photo):
            np.add.at(extra, p.gnss_photo, self.ga.sum(axis=1))
        if len(p.imu_photo):
            np.add.at(extra, p.imu_photo, self.imua.sum(axis=1))
        bad = np.flatnonzero(2 * n_pts + extra < 6)
        if bad.size:
            desc = ", ".join(f"{p.photo_ids[i]} ({n_pts[i]})" for i in bad[:10])
            more = f" and {bad.size - 10} more" if bad.size > 10 else ""
            raise SolutionError(f"photos with fewer than 3 measured points in the solution, which cannot "
                                f"be oriented: {desc}{more}")
        self._check_datum()

    def _check_datum(self) -> None:
        if self.inner:  # fixed by the minimal datum of datum.fix_minimal
            return
        p = self.p
        ka = self.ka | (self.cfixed & self.point_on[self.cp][:, None])
        cx = p.ctrl_xyz_m
        full = ka.all(axis=1)
        has_xy = ka[:, 0] & ka[:, 1]
        xyz = [cx[full]]
        xy = [cx[has_xy, :2]]
        # a height's plan position: its control XY if given, else the start position
        z_plan = [np.where(has_xy[:, None], cx[:, :2], self.plan_xy[self.cp])[ka[:, 2]]]
        n_gnss = 0
        if len(p.gnss_photo):
            ga, gx = self.ga, p.gnss_xyz_m
            n_gnss = int(ga.all(axis=1).sum())
            xyz.append(gx[ga.all(axis=1)])
            xy.append(gx[ga[:, 0] & ga[:, 1], :2])
            z_plan.append(gx[ga[:, 2], :2])
        xyz_a, xy_a, zp_a = (np.concatenate(a) for a in (xyz, xy, z_plan))
        if _rank(xyz_a) >= 2 or (_rank(xy_a) >= 1 and _rank(zp_a) >= 2):
            return
        n_full = int(full.sum())
        raise SolutionError(
            "datum defect: the block is not fixed in space. It has "
            f"{n_full} full (XYZ) control point{'s' if n_full != 1 else ''} in the solution, "
            f"{int(has_xy.sum())} with XY and {int(ka[:, 2].sum())} with a height"
            + (f", and GNSS positions on {n_gnss} photos" if len(p.gnss_photo) else "")
            + "; at least 3 XYZ control points not on a line (or 2 XY points and 3 heights not on a "
            "line, or GNSS positions of 3 photos not on a line) are needed")

    # ---- residuals and cost --------------------------------------------------------

    def predicted(self, s: _State, idx: np.ndarray):
        """Computed image observations ``idx`` (measured units with an image model) and depths."""
        xy, depth, _, _ = collinearity(self.focal(s), s.c, s.ang, s.x, self.ph[idx], self.pt[idx],
                                       jacobian=False)
        chain = self.chain_at(s)
        if chain is not None:
            with np.errstate(invalid="ignore", over="ignore"):
                xy, _ = chain.predict(xy, self.ph[idx], jacobian=False)
        return xy, depth

    def focal(self, s: _State) -> np.ndarray:
        """Every photo's focal length (mm) in state ``s``."""
        return self.calib.focal(s.k) if self.calib is not None else self.p.focal_mm

    def chain_at(self, s: _State):
        """The image model in state ``s`` (the estimated cameras when self-calibrating)."""
        return self.calib.chain(s.k) if self.calib is not None else self.chain

    def layout(self) -> calibration.Layout:
        """The camera unknowns of a self-calibrating bundle (only called when there are some)."""
        assert self.calib is not None
        return self.calib

    def prior_residual(self, s: _State) -> np.ndarray:
        """Whitened residuals (nominal − estimated) / sigma of the camera priors that are given."""
        c = self.layout()
        return ((c.prior - s.k) / c.prior_sigma)[c.has_prior]

    def residuals(self, s: _State, idx: np.ndarray | None = None):
        """Whitened residuals (observed - computed) / sigma of image observations ``idx``."""
        idx = self.ia if idx is None else idx
        xy, depth = self.predicted(s, idx)
        return (self.obs[idx] - xy) / self.sig[idx], depth

    def ctrl_residual(self, s: _State) -> np.ndarray:
        """Given - computed, (K,3) metres (NaN where not given)."""
        return self.p.ctrl_xyz_m - s.x[self.cp]

    def gnss_residual(self, s: _State) -> np.ndarray:
        return self.p.gnss_xyz_m - s.c[self.p.gnss_photo]

    def imu_residual(self, s: _State) -> np.ndarray:
        return _wrap(self.p.imu_angles_rad - s.ang[self.p.imu_photo])

    def cost(self, s: _State) -> float:
        r, depth = self.residuals(s)
        if not np.all(depth < 0) or not np.all(np.isfinite(r)):
            return np.inf
        total = float(np.sum(r * r))
        rc = self.ctrl_residual(s)[self.ka] / self.p.ctrl_sigma_m[self.ka]
        total += float(np.sum(rc * rc))
        if len(self.p.gnss_photo):
            rg = self.gnss_residual(s)[self.ga] / self.p.gnss_sigma_m[self.ga]
            total += float(np.sum(rg * rg))
        if len(self.p.imu_photo):
            ri = self.imu_residual(s)[self.imua] / self.p.imu_sigma_rad[self.imua]
            total += float(np.sum(ri * ri))
        if self.calib is not None:
            rk = self.prior_residual(s)
            total += float(np.sum(rk * rk))
        return 0.5 * total

    # ---- normal equations ----------------------------------------------------------

    def linearise(self, s: _State, idx: np.ndarray | None = None):
        """Whitened residuals and Jacobians of image observations ``idx`` (default active)."""
        r, jc, jp, _, depth = self.linearise_all(s, idx)
        return r, jc, jp, depth

    def linearise_all(self, s: _State, idx: np.ndarray | None = None):
        """``linearise`` with the camera Jacobian (M,2,n_k) too (None without self-calibration)."""
        idx = self.ia if idx is None else idx
        xy, depth, jc, jp = collinearity(self.focal(s), s.c, s.ang, s.x, self.ph[idx], self.pt[idx])
        jk = None
        if self.calib is not None:
            with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
                jk = self.calib.jacobian(s.k, xy, self.ph[idx])
        chain = self.chain_at(s)
        if chain is not None:  # through the image model: d measured / d ideal (2×2 each)
            with np.errstate(invalid="ignore", over="ignore"):
                xy, jm = chain.predict(xy, self.ph[idx])
            jc = jm @ jc
            jp = jm @ jp
        if self.any_fixed:  # fixed control coordinates are not unknowns
            jp = jp * ~self.fixed[self.pt[idx]][:, None, :]
        sig = self.sig[idx]
        r = (self.obs[idx] - xy) / sig
        jc = jc / sig[:, :, None]
        jp = jp / sig[:, :, None]
        if jk is not None:
            jk = jk / sig[:, :, None]
        return r, jc, jp, jk, depth

    def normals(self, s: _State) -> _Linear:
        p = self.p
        n_p, n_n = self.n_p, self.n_n
        r, jc, jp, jk, _ = self.linearise_all(s)
        ph, pt = self.ph[self.ia], self.pt[self.ia]
        jct = np.ascontiguousarray(np.swapaxes(jc, 1, 2))  # contiguous: the batched matmuls 3-5x faster
        jpt = np.ascontiguousarray(np.swapaxes(jp, 1, 2))
        u = stats.sum_by(self.by_photo, jct @ jc)
        bc = stats.sum_by(self.by_photo, np.einsum("mij,mj->mi", jct, r))
        v = stats.sum_by(self.by_point, jpt @ jp)
        bp = stats.sum_by(self.by_point, np.einsum("mij,mj->mi", jpt, r))
        wb = jct @ jp
        # control: X_given = X, weight 1/sigma^2
        kk, cc = np.nonzero(self.ka)
        if kk.size:
            j = self.cp[kk]
            sg = p.ctrl_sigma_m[kk, cc]
            res = self.ctrl_residual(s)[kk, cc]
            v.reshape(n_n, 9)[:, :] += np.bincount(j * 9 + 4 * cc, 1 / sg**2, n_n * 9).reshape(n_n, 9)
            bp += np.bincount(j * 3 + cc, res / sg**2, n_n * 3).reshape(n_n, 3)
        for photo, active, residual, sigma, off in (
                (p.gnss_photo, self.ga, self.gnss_residual, p.gnss_sigma_m, 0),
                (p.imu_photo, self.imua, self.imu_residual, p.imu_sigma_rad, 3)):
            if not len(photo):
                continue
            res = residual(s)
            gg, cc = np.nonzero(active)
            if not gg.size:
                continue
            i = photo[gg]
            sg = sigma[gg, cc]
            u.reshape(n_p, 36)[:, :] += np.bincount(i * 36 + 7 * (cc + off), 1 / sg**2,
                                                    n_p * 36).reshape(n_p, 36)
            bc += np.bincount(i * 6 + cc + off, res[gg, cc] / sg**2, n_p * 6).reshape(n_p, 6)
        if self.any_fixed:
            jj, cc = np.nonzero(self.fixed_on)
            v[jj, cc, cc] += 1.0  # their rows and columns are zero: an identity, a zero step
        off_pts = ~self.point_on
        v[off_pts] = _EYE3
        bp[off_pts] = 0.0
        lin = _Linear(u, bc, v, bp, wb, (ph, pt, n_p, n_n))
        if jk is not None:  # the camera block, coupled to every photo and point of its camera
            jkt = np.swapaxes(jk, 1, 2)
            lin.hk = stats.sum_by(self.by_photo, jct @ jk)
            lin.kk = np.einsum("mai,maj->ij", jk, jk)
            lin.bk = np.einsum("mai,ma->i", jk, r)
            lin.wk = stats.sum_by(self.by_point, jkt @ jp)
            lin.wk[off_pts] = 0.0
            c = self.layout()
            wp = np.where(c.has_prior, 1.0 / c.prior_sigma**2, 0.0)
            lin.kk = lin.kk + np.diag(wp)
            lin.bk = lin.bk + np.where(c.has_prior, (c.prior - s.k) * wp, 0.0)
        return lin

    def reduce(self, lin: _Linear, lam: float = 0.0, iteration: int = 0) -> _Reduced:
        """Schur complement on the point blocks; ``lam`` Marquardt damping."""
        u, v = lin.u, lin.v
        if lam > 0:
            u = u.copy()
            v = v.copy()
            i6, i3 = np.arange(6), np.arange(3)
            u[:, i6, i6] *= 1 + lam
            v[:, i3, i3] *= 1 + lam
        vinv = self.invert_points(v, iteration)
        pt = self.pt[self.ia]
        yb = lin.wb @ vinv[pt]  # Y = W V⁻¹, (m,6,3)
        n_p = self.n_p
        pairs = self.pairs
        # S = U − Y Wᵀ by its photo blocks: Σ Y_a W_bᵀ over the pairs of observations of a common
        # point (statistics.PhotoPairs), the lower half only; the diagonal blocks made symmetric
        sums = pairs.block_sums(yb, np.ascontiguousarray(np.swapaxes(lin.wb, 1, 2)))
        n_diag = len(pairs.diag_photos)
        diag = u.copy()
        diag[pairs.diag_photos] -= sums[:n_diag]
        diag = 0.5 * (diag + np.swapaxes(diag, 1, 2))
        rhs = (lin.bc - stats.sum_by(self.by_photo, np.einsum("mij,mj->mi", yb, lin.bp[pt]))).ravel()
        red = _Reduced(stats.PhotoBlocks(pairs, diag, np.negative(sums[n_diag:])), rhs, vinv)
        if lin.kk is not None:  # S_pk = H − W V⁻¹ W_kᵀ, S_kk = K − W_k V⁻¹ W_kᵀ
            assert lin.hk is not None and lin.bk is not None and lin.wk is not None  # set with kk (normals)
            kk = lin.kk.copy()
            if lam > 0:
                kk[np.diag_indices_from(kk)] *= 1 + lam
            wkv = lin.wk @ vinv  # (N, n_k, 3)
            red.s_pk = (lin.hk - stats.sum_by(self.by_photo, yb @ np.swapaxes(lin.wk[pt], 1, 2))
                        ).reshape(6 * n_p, -1)
            red.s_kk = kk - np.einsum("nia,nja->ij", wkv, lin.wk)
            red.s_kk = 0.5 * (red.s_kk + red.s_kk.T)
            red.rhs_k = lin.bk - np.einsum("nia,na->i", wkv, lin.bp)
        return red

    def invert_points(self, v: np.ndarray, iteration: int) -> np.ndarray:
        """Inverses of the 3×3 point blocks (adjugate / determinant of the scaled blocks)."""
        d = 1.0 / np.sqrt(np.einsum("nii->ni", v))
        vs = v * d[:, :, None] * d[:, None, :]
        adj = np.empty_like(vs)
        for i in range(3):
            for j in range(3):
                r = [k for k in range(3) if k != j]
                c = [k for k in range(3) if k != i]
                minor = vs[:, r[0], c[0]] * vs[:, r[1], c[1]] - vs[:, r[0], c[1]] * vs[:, r[1], c[0]]
                adj[:, i, j] = minor if (i + j) % 2 == 0 else -minor
        det = np.einsum("nj,nj->n", vs[:, 0, :], adj[:, :, 0])
        # unit diagonal: det <= 1 and cond <~ 27 / det
        bad = np.flatnonzero(self.point_on & ~(det * 1e14 > 27.0))
        if bad.size:
            names = ", ".join(self.p.point_ids[j] for j in bad[:10])
            raise SolutionError(f"geometry singular at iteration {iteration}: the rays of point(s) {names} "
                                "do not intersect (nearly parallel or coincident)")
        det = np.where(self.point_on, det, 1.0)
        return adj / det[:, None, None] * d[:, :, None] * d[:, None, :]

    def weak_points(self, v: np.ndarray, limit: float) -> np.ndarray:
        """Active points whose 3x3 normal block has a (Jacobi-scaled) condition above ``limit``."""
        on = np.flatnonzero(self.point_on)
        vv = v[on]
        d = 1.0 / np.sqrt(np.einsum("nii->ni", vv))
        ev = np.linalg.eigvalsh(vv * d[:, :, None] * d[:, None, :])
        return on[~(ev[:, 0] * limit > ev[:, 2])]

    # ---- names ---------------------------------------------------------------------

    def photo_param_name(self, q: int) -> str:
        return f"photo {self.p.photo_ids[q // 6]} {PHOTO_PARAMS[q % 6]}"

    def point_param_name(self, q: int) -> str:
        return f"point {self.p.point_ids[q // 3]} {POINT_PARAMS[q % 3]}"


def _rank(pts: np.ndarray) -> int:
    """0: no or one site, 1: sites along a line, 2: on a plane, 3: in space (1 mm tolerance)."""
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) < 2:
        return 0
    sv = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
    return int(np.sum(sv > max(1e-3 * sv[0], 1e-3)))


def _solve_reduced(model: _Model, red: _Reduced, lin: _Linear, condition_limit: float,
                   check: bool, iteration: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    s = red.blocks
    diag = s.diagonal()
    if np.any(~(diag > 0)):
        q = int(np.flatnonzero(~(diag > 0))[0])
        raise SolutionError(f"geometry singular at iteration {iteration}: {model.photo_param_name(q)} "
                            "is not determined by any observation")
    try:
        fac = _Factor(s, model.order, model.bandwidth)
    except (RuntimeError, np.linalg.LinAlgError) as exc:  # not positive definite / exactly singular
        raise SolutionError(_singular_message(model, red.s, iteration)) from exc
    if check:
        ratio, _ = fac.smallest_pivot()
        if ratio * condition_limit < 1.0:
            raise SolutionError(_singular_message(model, red.s, iteration))
    dk = None
    if red.s_kk is not None:  # bordered by the camera parameters: their step first
        assert red.s_pk is not None and red.rhs_k is not None and lin.wk is not None  # set with s_kk (reduce)
        x, sc = _camera_schur(fac, red)
        dk = _solve_camera(model, sc, red.rhs_k - red.s_pk.T @ fac.solve(red.rhs), iteration)
        dc = fac.solve(red.rhs - red.s_pk @ dk)
    else:
        dc = fac.solve(red.rhs)
    if not np.all(np.isfinite(dc)):
        raise SolutionError(_singular_message(model, red.s, iteration))
    ph = model.ph[model.ia]  # Wᵀ dc by the observations' blocks
    back = lin.bp - stats.sum_by(model.by_point, np.einsum("mji,mj->mi", lin.wb, dc.reshape(-1, 6)[ph]))
    if dk is not None:
        assert lin.wk is not None
        back = back - lin.wk.transpose(0, 2, 1) @ dk
    dx = np.einsum("nij,nj->ni", red.vinv, back)
    return dc.reshape(model.n_p, 6), dx, dk


def _camera_schur(fac, red: _Reduced) -> tuple[np.ndarray, np.ndarray]:
    """X = S_pp⁻¹ S_pk and the camera parameters' Schur complement S_kk − S_kpᵀ X."""
    assert red.s_pk is not None and red.s_kk is not None  # only called for a self-calibrating bundle
    x = np.column_stack([fac.solve(red.s_pk[:, i]) for i in range(red.s_pk.shape[1])])
    sc = red.s_kk - red.s_pk.T @ x
    return x, 0.5 * (sc + sc.T)


def _solve_camera(model: _Model, sc: np.ndarray, rhs: np.ndarray, iteration: int) -> np.ndarray:
    """The camera step from its Schur complement; SolutionError naming undeterminable parameters."""
    d = 1.0 / np.sqrt(np.maximum(np.diag(sc), 1e-300))
    ss = sc * d[:, None] * d[None, :]
    ev, vec = np.linalg.eigh(ss)
    if not ev[0] > 1e-13 * max(ev[-1], 1e-300):
        v = np.abs(vec[:, 0])
        names = [model.layout().param_name(int(q)) for q in np.argsort(-v)[:3] if v[q] > 0.2 * v.max()]
        raise SolutionError(f"geometry singular at iteration {iteration}: {', '.join(names)} cannot be "
                            "determined together by this block; fix some of them (leave them out of "
                            "[adjustment] calibrate) or give them a-priori sigmas ([camera.calibration_sigma])")
    return d * (vec @ ((vec.T @ (d * rhs)) / ev))


def _singular_message(model: _Model, s: sp.csr_matrix, iteration: int) -> str:
    """Name the parameters of the (near) null space of the reduced camera system."""
    n = s.shape[0]
    d = 1.0 / np.sqrt(np.maximum(s.diagonal(), 1e-300))
    ss = (sp.diags(d) @ s @ sp.diags(d)).tocsc()
    names: list[str] = []
    cond = np.inf
    if n <= 3000:
        ev, vec = np.linalg.eigh(ss.toarray())
        cond = ev[-1] / max(ev[0], 1e-300) if ev[0] > 0 else np.inf
        v = np.abs(vec[:, 0])
        order = np.argsort(-v)[:4]
        names = [model.photo_param_name(int(q)) for q in order if v[q] > 0.2 * v[order[0]]]
    else:
        try:
            lu = splu((ss + sp.identity(n, format="csc") * 1e-10).tocsc(), permc_spec="MMD_AT_PLUS_A",
                      diag_pivot_thresh=0.0, options={"SymmetricMode": True})
            piv = np.abs(lu.U.diagonal())
            ks = np.argsort(piv)[:3]
            inv = np.argsort(lu.perm_c)
            names = [model.photo_param_name(int(inv[k])) for k in ks]
            cond = piv.max() / max(piv.min(), 1e-300)
        except RuntimeError:
            pass
    what = ", ".join(names) if names else "unknown parameters"
    return (f"geometry singular or nearly so at iteration {iteration} (condition ~{cond:.1e}): "
            f"{what} cannot be determined; check the control (datum), the tie points between photos "
            "and their distribution")


def _check_cancel(cancel: Callable[[], bool] | None) -> None:
    if cancel is not None and cancel():
        raise Cancelled("bundle adjustment cancelled")


def _largest(model: _Model, d_photo: np.ndarray, d_point: np.ndarray,
             d_cam: np.ndarray | None = None) -> tuple[float, str]:
    if d_cam is not None and len(d_cam):  # a camera step by its effect at the image corner (mm)
        eff = model.layout().image_effect_mm(d_cam, model.r_max_mm)
        q = int(np.argmax(eff))
        va, where = _largest(model, d_photo, d_point)
        if not np.isfinite(eff[q]) or eff[q] > va:
            return float(eff[q]), (f"{d_cam[q]:.3g} at {model.layout().param_name(q)} "
                                   f"({eff[q]:.3g} mm at the image corner)")
        return va, where
    a = np.abs(d_photo).ravel()
    b = np.where(model.point_on[:, None], np.abs(d_point), 0.0).ravel()
    qa = int(np.argmax(a)) if a.size else 0
    qb = int(np.argmax(b)) if b.size else 0
    va = float(a[qa]) if a.size else 0.0
    vb = float(b[qb]) if b.size else 0.0
    if va >= vb:
        unit = "m" if qa % 6 < 3 else "rad"
        return va, f"{va:.3g} {unit} at {model.photo_param_name(qa)}"
    return vb, f"{vb:.3g} m at {model.point_param_name(qb)}"


def _iterate(model: _Model, state: _State, opt: BundleOptions, progress, cancel,
             timings: list[float], label: str) -> tuple[_State, int, float]:
    cost = model.cost(state)
    if not np.isfinite(cost):
        r, depth = model.residuals(state)
        bad = np.flatnonzero(~(depth < 0))
        if bad.size:
            k = model.ia[bad[0]]
            raise SolutionError(f"start values: point {model.p.point_ids[model.pt[k]]} is behind photo "
                                f"{model.p.photo_ids[model.ph[k]]} ({bad.size} such observations)")
        raise SolutionError("start values give non-finite residuals")
    lam = 0.0
    for it in range(1, opt.max_iterations + 1):
        t0 = time.perf_counter()
        _check_cancel(cancel)
        lin = model.normals(state)
        if it == 1:
            weak = model.weak_points(lin.v, opt.condition_limit)
            if weak.size:
                for j in weak:
                    model.warnings.append(f"point {model.p.point_ids[j]}: its rays are nearly parallel "
                                          "(no intersection): excluded, coordinates left empty")
                model.point_excluded[weak] = True
                model.refresh()
                model.check_geometry()
                cost = model.cost(state)
                lin = model.normals(state)
        first_try = True
        while True:
            red = model.reduce(lin, lam, it)
            d_photo, d_point, d_cam = _solve_reduced(model, red, lin, opt.condition_limit,
                                                     check=(it == 1 and first_try), iteration=it)
            largest, where = _largest(model, d_photo, d_point, d_cam)
            if first_try:
                gn_where = where
            first_try = False
            trial = state.plus(d_photo, d_point, model.point_on, d_cam)
            new_cost = model.cost(trial) if np.isfinite(largest) else np.inf
            small = largest < opt.step_tolerance
            if np.isfinite(new_cost) and (new_cost <= cost or small):
                break
            lam = 1e-4 if lam == 0.0 else lam * 10.0
            if lam > 1e8:
                raise SolutionError(f"bundle adjustment diverged at iteration {it}: no step decreases the "
                                    f"residuals (Gauss-Newton correction {gn_where})")
            _check_cancel(cancel)
        rel = abs(cost - new_cost) / max(new_cost, 1e-12)
        state, cost = trial, new_cost
        lam = lam / 10.0 if lam >= 1e-5 else 0.0
        timings.append(time.perf_counter() - t0)
        if progress is not None:
            progress(min(it / opt.max_iterations, 1.0),
                     f"{label}iteration {it}: cost {cost:.6g}, largest correction {where}")
        if small or (rel < opt.tolerance and largest < 100 * opt.step_tolerance):
            return state, it, cost
    raise SolutionError(f"bundle adjustment did not converge in {opt.max_iterations} iterations: the last "
                        f"correction was {where}")


# --------------------------------------------------------------------------------------
# The adjustment
# --------------------------------------------------------------------------------------


def adjust(problem: BundleProblem, start: BundleStart, options: BundleOptions | None = None,
           progress: Callable[[float, str], None] | None = None,
           cancel: Callable[[], bool] | None = None, off: np.ndarray | None = None) -> BundleResult:
    """Adjust the block; see the module docstring. SolutionError when it cannot be solved.

    ``off``: indices of image observations left out from the start (``robust.adjust_robust``)."""
    opt = options if options is not None else BundleOptions()
    prob = problem.checked()
    n_p, n_n = prob.n_photos, prob.n_points
    c0 = _float_array(start.photo_xyz_m, "start photo_xyz_m", (n_p, 3))
    a0 = _float_array(start.photo_angles_rad, "start photo_angles_rad", (n_p, 3))
    x0 = _float_array(start.points_m, "start points_m", (n_n, 3))
    for label, arr, ids in (("position", c0, prob.photo_ids), ("angles", a0, prob.photo_ids)):
        bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
        if bad.size:
            raise InputError(f"photo {ids[bad[0]]}: start {label} not finite")
    model = _Model(prob, x0)
    if off is not None and len(off):
        model.obs_on[np.asarray(off, dtype=np.int64)] = False
        model.refresh()
    adjacency = stats.photo_adjacency(n_p, prob.obs_photo, prob.obs_point, n_n)
    model.order, model.bandwidth = stats.photo_order(adjacency, c0[:, :2])
    missing = model.point_on & ~np.isfinite(x0).all(axis=1)
    if missing.any():  # start points the caller could not give: intersect them
        from .initial import complete_points

        x0 = complete_points(prob, c0, a0, x0)
        bad = np.flatnonzero(model.point_on & ~np.isfinite(x0).all(axis=1))
        if bad.size:
            raise SolutionError(f"no start value for point {prob.point_ids[bad[0]]} (its rays do not "
                                f"intersect in front of the photos); {bad.size} such points")
        model.plan_xy = np.nan_to_num(x0[:, :2])
    if prob.datum == "inner":  # a free network: a minimal datum now, the inner one at the end
        from . import datum as inner_datum

        model.inner = True
        model.datum_points = inner_datum.fix_minimal(model, x0)
    model.check_geometry()
    x0 = np.array(x0, dtype=float)
    if model.any_fixed:  # fixed coordinates start (and stay) at their given values
        kk, cc = np.nonzero(model.cfixed)
        x0[prob.ctrl_point[kk], cc] = prob.ctrl_xyz_m[kk, cc]
    k0 = model.calib.k0.copy() if model.calib is not None else np.zeros(0)
    state = _State(c0.copy(), a0.copy(), np.where(np.isfinite(x0), x0, 0.0), k0)
    crit = stats.critical_value(opt.alpha)
    lev = None
    timings: list[float] = []
    rejections: list[dict] = []
    total_it = 0
    rnd = 0
    while True:
        label = f"rejection round {rnd}: " if rnd else ""
        state, iterations, cost = _iterate(model, state, opt, progress, cancel, timings, label)
        total_it += iterations
        t0 = time.perf_counter()
        tests = None
        if opt.covariance or opt.reject_blunders:
            _check_cancel(cancel)
            tests = _statistics(model, state, opt)
        cov_s = time.perf_counter() - t0
        if tests is not None:  # the critical value follows the number of tests
            lev = snooping.level(snooping.count_tests(model, tests), opt.alpha, opt.alpha_block)
            crit = lev.critical_w
        if not opt.reject_blunders or tests is None:
            break
        if len(rejections) >= opt.max_rejections:
            model.warnings.append(f"blunder rejection stopped after {opt.max_rejections} rejections "
                                  "(max_rejections)")
            break
        cand = _worst(model, tests, crit)
        if cand is None:
            break
        kind, index, comp, wval = cand
        entries = snooping.reject(model, tests, snooping.decide(model, tests, cand), cand, crit, rnd + 1)
        if entries is None:
            break
        rnd += 1
        entry = next(e for e in entries if e["largest"])
        rejections += entries
        if progress is not None:
            where = f"photo {entry['photo']}, point {entry['point']}" if kind == "image" else \
                f"control {entry['point']} {comp}"
            progress(0.0, f"rejected {where} (w = {wval:.2f}); re-solving")
    result = _result(model, state, iterations, total_it, cost, tests, crit, rejections, timings, cov_s, opt)
    result.snooping = lev.as_dict() if lev is not None else {}
    if model.inner:
        _to_inner(model, state, x0, result, opt)
    return result


def _to_inner(model: _Model, state: _State, x_ref: np.ndarray, result: BundleResult, opt: BundleOptions) -> None:
    """The free network's results in the inner datum (``datum.to_inner``), in place."""
    from . import datum as inner_datum

    new, q, info = inner_datum.to_inner(model, state, x_ref, model.p.scale_distance)
    n_p, n_n, n_k = model.n_p, model.n_n, model.n_k
    nz = 6 * n_p + n_k
    s2 = result.sigma0**2 if np.isfinite(result.sigma0) else np.nan
    photo_cov = np.stack([q[6 * i:6 * i + 6, 6 * i:6 * i + 6] for i in range(n_p)]) * s2
    point_cov = np.stack([q[nz + 3 * j:nz + 3 * j + 3, nz + 3 * j:nz + 3 * j + 3] for j in range(n_n)]) * s2
    point_cov[~model.point_on] = np.nan
    result.photo_xyz_m, result.photo_angles_rad = new.c, _wrap(new.ang)
    result.points_m = np.where(model.point_on[:, None], new.x, np.nan)
    result.photo_cov, result.point_cov = photo_cov, point_cov
    result.sigma_photo = np.sqrt(np.einsum("pii->pi", photo_cov))
    result.sigma_points = np.sqrt(np.einsum("nii->ni", point_cov))
    for est in result.cameras:
        layout = model.layout()
        idx = np.arange(layout.offsets[layout.labels.index(est.label)],
                        layout.offsets[layout.labels.index(est.label) + 1])
        est.photo_cov = np.stack([q[6 * i:6 * i + 6][:, 6 * n_p + idx] for i in range(n_p)]) * s2
    result.warnings = [w for w in result.warnings if " ~ " not in w] + stats.correlation_warnings(
        photo_cov, point_cov, model.p.photo_ids, model.p.point_ids, model.point_on, opt.correlation_warning)
    info["datum_points"] = [f"{model.p.point_ids[j]} {'XYZ'[k]}" for j, k in model.datum_points]
    info["n_points"] = int(model.point_on.sum())
    result.datum = "inner"
    result.datum_info = info


def _worst(model: _Model, tests: dict, crit: float):
    """The active observation with the largest |w| above ``crit``: (kind, index, comp, w)."""
    best = None
    w = tests["w"]
    act = model.obs_on & model.point_on[model.pt]
    aw = np.where(act[:, None] & np.isfinite(w), np.abs(w), 0.0)
    if aw.size:
        q = int(np.argmax(aw.max(axis=1)))
        val = aw[q].max()
        if val > crit:
            comp = "xy"[int(np.argmax(aw[q]))]
            best = ("image", q, comp, float(w[q, "xy".index(comp)]))
    cw = tests["ctrl_w"]
    ac = np.where(model.ka & np.isfinite(cw), np.abs(cw), 0.0)
    if ac.size:
        k, c = np.unravel_index(int(np.argmax(ac)), ac.shape)
        if ac[k, c] > crit and (best is None or ac[k, c] > abs(best[3])):
            best = ("control", int(k), "XYZ"[c], float(cw[k, c]))
    return best


def _deactivate(model: _Model, kind: str, index: int, comp: str) -> bool:
    """Switch an observation off unless that would make the block unsolvable."""
    saved = (model.obs_on.copy(), model.ctrl_on.copy(), model.point_excluded.copy(), list(model.warnings))
    if kind == "image":
        model.obs_on[index] = False
        what = f"image observation of point {model.p.point_ids[model.pt[index]]} on photo " \
               f"{model.p.photo_ids[model.ph[index]]}"
    else:
        model.ctrl_on[index, "XYZ".index(comp)] = False
        what = f"control {comp} of point {model.p.point_ids[model.cp[index]]}"
    model.refresh()
    try:
        model.check_geometry()
    except SolutionError as exc:
        model.obs_on, model.ctrl_on, model.point_excluded, model.warnings = saved
        model.refresh()
        model.warnings.append(f"blunder rejection stopped: removing the {what} would leave the block "
                              f"unsolvable ({exc})")
        return False
    return True


def _statistics(model: _Model, state: _State, opt: BundleOptions) -> dict:
    """Cofactors at the solution, redundancy numbers and w-tests of every observation."""
    p = model.p
    n_p, n_n = model.n_p, model.n_n
    lin = model.normals(state)
    red = model.reduce(lin, 0.0, 0)
    # every observation of a solved point, active or rejected
    every = np.flatnonzero(model.point_on[model.pt])
    r_all, jc_all, jp_all, jk_all, _ = model.linearise_all(state, every)
    try:
        inv = stats.BandedCholesky(red.blocks, model.order, model.bandwidth)
    except np.linalg.LinAlgError as exc:
        raise SolutionError(_singular_message(model, red.s, 0)) from exc
    if inv.min_pivot_ratio * opt.condition_limit < 1.0:
        raise SolutionError(_singular_message(model, red.s, 0))
    cof = stats.observation_cofactors(inv, red.vinv, lin.wb, model.pairs, model.ph[model.ia], model.pt[model.ia],
                                      model.ph[every], model.pt[every], jc_all, jp_all,
                                      np.isin(every, model.ia), n_p, n_n)
    cam = None
    if model.calib is not None:  # the camera parameters: Q = Q₀ + M Mᵀ
        cam = _camera_cofactors(model, inv, red, cof, every, jc_all, jk_all, jp_all)
    if model.any_fixed:  # a fixed coordinate has no variance (its identity block is not one)
        q_point = cof.q_point.copy()
        jj, cc = np.nonzero(model.fixed_on)
        q_point[jj, cc, :] = 0.0
        q_point[jj, :, cc] = 0.0
        cof.q_point = q_point
    m = len(model.ph)
    q_img = np.full((m, 2), np.nan)
    q_img[every] = cof.q_obs
    res_w = np.full((m, 2), np.nan)
    res_w[every] = r_all
    act = np.zeros(m, bool)
    act[model.ia] = True
    with np.errstate(invalid="ignore", divide="ignore"):
        red_img = np.where(act[:, None], 1.0 - q_img, np.nan)
        w_img = np.where(act[:, None], res_w / np.sqrt(red_img), res_w / np.sqrt(1.0 + q_img))
        w_img = np.where(act[:, None] & ~(red_img > 1e-6), np.nan, w_img)
    # control
    k = len(model.cp)
    q_ctrl = np.full((k, 3), np.nan)
    on = model.point_on[model.cp]
    q_ctrl[on] = np.einsum("kii->ki", cof.q_point[model.cp[on]])
    csig = p.ctrl_sigma_m
    cres = model.ctrl_residual(state)
    with np.errstate(invalid="ignore", divide="ignore"):
        red_ctrl = np.where(model.ka, 1.0 - q_ctrl / csig**2, np.nan)
        w_ctrl = np.where(model.ka, cres / csig / np.sqrt(red_ctrl),
                          cres / np.sqrt(csig**2 + q_ctrl))
        w_ctrl = np.where(model.ka & ~(red_ctrl > 1e-6), np.nan, w_ctrl)
        w_ctrl = np.where(model.cgiven & on[:, None], w_ctrl, np.nan)
    out = {"q_photo": cof.q_photo, "q_point": cof.q_point, "r_img": red_img, "w": w_img,
           "r_ctrl": red_ctrl, "ctrl_w": w_ctrl, "res_w": res_w, "band": model.bandwidth,
           "inv": inv, "q_cp": cof.q_cp, "every": every, "jc": jc_all, "jp": jp_all}  # for snooping
    if cam is not None:
        out.update(cam)
    # GNSS and IMU
    for key, photo, active, residual, sigma, sl in (
            ("gnss", p.gnss_photo, model.ga, model.gnss_residual, p.gnss_sigma_m, slice(0, 3)),
            ("imu", p.imu_photo, model.imua, model.imu_residual, p.imu_sigma_rad, slice(3, 6))):
        if not len(photo):
            out[f"r_{key}"] = np.zeros((0, 3))
            out[f"{key}_w"] = np.zeros((0, 3))
            continue
        res = residual(state)
        qd = np.einsum("gii->gi", cof.q_photo[photo][:, sl, sl])
        with np.errstate(invalid="ignore", divide="ignore"):
            rr = np.where(active, 1.0 - qd / sigma**2, np.nan)
            ww = np.where(active & (rr > 1e-6), res / sigma / np.sqrt(rr), np.nan)
        out[f"r_{key}"] = rr
        out[f"{key}_w"] = ww
    return out


def _camera_cofactors(model: _Model, inv, red: _Reduced, cof, every: np.ndarray, jc_all: np.ndarray,
                      jk_all: np.ndarray, jp_all: np.ndarray) -> dict:
    """Correct the photo-only cofactors ``cof`` (in place) for the camera parameters; their own
    cofactors and the terms snooping needs (``calibration.low_rank``)."""
    x, sc = _camera_schur(inv, red)
    d = 1.0 / np.sqrt(np.maximum(np.diag(sc), 1e-300))
    q_kk = np.linalg.inv(sc * d[:, None] * d[None, :]) * d[:, None] * d[None, :]
    q_kk = 0.5 * (q_kk + q_kk.T)
    pos = np.searchsorted(every, model.ia)
    lr = calibration.low_rank(x, q_kk, jc_all[pos], jk_all[pos], jp_all[pos], model.ph[model.ia],
                              model.pt[model.ia], red.vinv, model.n_n)
    base = {"q_cp0": cof.q_cp.copy(), "q_point0": cof.q_point.copy()}
    ph_e, pt_e = model.ph[every], model.pt[every]
    cof.q_photo = cof.q_photo + lr.t_photo @ np.swapaxes(lr.t_photo, 1, 2)
    cof.q_point = cof.q_point + lr.m_point @ np.swapaxes(lr.m_point, 1, 2)
    cof.q_cp = cof.q_cp + lr.t_photo[ph_e] @ np.swapaxes(lr.m_point[pt_e], 1, 2)
    jm = calibration.observation_terms(lr, jc_all, jk_all, jp_all, ph_e, pt_e)
    cof.q_obs = cof.q_obs + np.einsum("eik,eik->ei", jm, jm)
    q_pk = -(x @ q_kk).reshape(model.n_p, 6, -1)
    return {**base, "jm": jm, "m_point": lr.m_point, "q_kk": q_kk, "q_pk": q_pk}


def _camera_estimates(model: _Model, state: _State, tests: dict | None, s2: float) -> list[CameraEstimate]:
    c = model.layout()
    cams = c.cameras_at(state.k)
    out = []
    for b, (ci, names) in enumerate(zip(c.cam, c.names)):
        sl = slice(c.offsets[b], c.offsets[b + 1])
        n = len(names)
        if tests is not None and "q_kk" in tests:
            cov = tests["q_kk"][sl, sl] * s2
            pcov = tests["q_pk"][:, :, sl] * s2
        else:
            cov = np.full((n, n), np.nan)
            pcov = np.full((model.n_p, 6, n), np.nan)
        out.append(CameraEstimate(label=c.labels[b], camera=cams[ci], names=names, values=state.k[sl].copy(),
                                  start=c.k0[sl].copy(), cov=cov, photo_cov=pcov,
                                  photos=np.flatnonzero(c.photo_camera == ci)))
    return out


def _result(model: _Model, state: _State, iterations: int, total_it: int, cost: float,
            tests: dict | None, crit: float, rejections: list[dict], timings: list[float],
            cov_s: float, opt: BundleOptions) -> BundleResult:
    p = model.p
    n_p, n_n, m = model.n_p, model.n_n, len(model.ph)
    redundancy = model.n_obs - model.n_unknowns
    sigma0 = float(np.sqrt(2 * cost / redundancy)) if redundancy > 0 else float("nan")
    warnings = list(model.warnings)
    if redundancy <= 0:
        warnings.append(f"no redundancy ({redundancy}): sigma0 and precisions cannot be estimated")
    points = np.where(model.point_on[:, None], state.x, np.nan)
    every = np.flatnonzero(model.point_on[model.pt])
    xy, _ = model.predicted(state, every)
    residual_measured = np.full((m, 2), np.nan)
    residual_measured[every] = model.obs[every] - xy
    residual = residual_measured.copy()
    if model.chain is not None:  # at image scale, in photo axes
        residual[every] = model.chain.image_mm_from_measured_delta(residual_measured[every], model.obs[every],
                                                                   model.ph[every])
    active = np.zeros(m, bool)
    active[model.ia] = True
    ctrl_res = np.where(model.point_on[model.cp][:, None], model.ctrl_residual(state), np.nan)
    gnss_res = model.gnss_residual(state) if len(p.gnss_photo) else np.zeros((0, 3))
    imu_res = model.imu_residual(state) if len(p.imu_photo) else np.zeros((0, 3))
    nan = np.nan
    s2 = sigma0**2 if np.isfinite(sigma0) else nan
    if tests is not None:
        photo_cov = tests["q_photo"] * s2
        point_cov = np.where(model.point_on[:, None, None], tests["q_point"], nan) * s2
        sigma_photo = np.sqrt(np.einsum("pii->pi", photo_cov))
        sigma_points = np.sqrt(np.einsum("nii->ni", point_cov))
        r_img, w_img, r_ctrl, w_ctrl = tests["r_img"], tests["w"], tests["r_ctrl"], tests["ctrl_w"]
        gnss_w, imu_w = tests["gnss_w"], tests["imu_w"]
        warnings += stats.correlation_warnings(photo_cov, point_cov, p.photo_ids, p.point_ids,
                                               model.point_on, opt.correlation_warning)
        with np.errstate(invalid="ignore", divide="ignore"):
            ctrl_w_res = np.where(model.ka, model.ctrl_residual(state) / np.where(model.ka, p.ctrl_sigma_m, 1.0),
                                  np.nan)
        groups = stats.variance_components(
            tests["res_w"], r_img, active, p.obs_group, p.group_names,
            ctrl=(ctrl_w_res, r_ctrl, model.ka),
            gnss=(gnss_res / p.gnss_sigma_m, tests["r_gnss"], model.ga) if len(p.gnss_photo) else None,
            imu=(imu_res / p.imu_sigma_rad, tests["r_imu"], model.imua) if len(p.imu_photo) else None)
    else:
        photo_cov = np.full((n_p, 6, 6), nan)
        point_cov = np.full((n_n, 3, 3), nan)
        sigma_photo = np.full((n_p, 6), nan)
        sigma_points = np.full((n_n, 3), nan)
        r_img = w_img = np.full((m, 2), nan)
        r_ctrl = w_ctrl = np.full((len(model.cp), 3), nan)
        gnss_w = np.full(gnss_res.shape, nan)
        imu_w = np.full(imu_res.shape, nan)
        groups = {}
    cameras = _camera_estimates(model, state, tests, s2) if model.calib is not None else []
    if cameras and tests is not None:
        warnings += calibration.camera_warnings(cameras, sigma_photo, opt.correlation_warning,
                                                near_vertical=_near_vertical(state))
    rejected_img = ~model.obs_on & model.point_on[model.pt]
    with np.errstate(invalid="ignore"):
        blunder = (np.abs(np.nan_to_num(w_img)) > crit).any(axis=1) & model.point_on[model.pt]
        blunder |= rejected_img
        ctrl_blunder = (np.abs(np.nan_to_num(w_ctrl)) > crit) | (model.cgiven & ~model.cfixed & ~model.ctrl_on)
    return BundleResult(
        photo_xyz_m=state.c, photo_angles_rad=_wrap(state.ang), points_m=points,
        sigma_photo=sigma_photo, sigma_points=sigma_points, sigma0=sigma0, redundancy=int(redundancy),
        iterations=iterations, cost=float(cost), residual_mm=residual, redundancy_number=r_img, w=w_img,
        blunder=blunder, active=active, point_solved=model.point_on.copy(), ctrl_residual_m=ctrl_res,
        ctrl_redundancy_number=r_ctrl, ctrl_w=w_ctrl, ctrl_blunder=ctrl_blunder, ctrl_active=model.ka.copy(),
        gnss_residual_m=gnss_res, gnss_w=gnss_w, imu_residual_rad=imu_res, imu_w=imu_w,
        photo_cov=photo_cov, point_cov=point_cov, critical_w=crit, rejections=rejections,
        variance_components=groups, warnings=warnings, timings_s=timings, covariance_s=cov_s,
        total_iterations=total_it, n_observations=model.n_obs, n_unknowns=model.n_unknowns,
        residual_measured=residual_measured, ctrl_fixed=model.cfixed.copy(), cameras=cameras,
        datum=p.datum)


def _near_vertical(state: _State, limit_deg: float = 10.0) -> bool:
    """Whether the photos look (nearly) straight down: every tilt below ``limit_deg``."""
    return bool(np.all(near_vertical_photos(state.ang, limit_deg)))


def near_vertical_photos(angles_rad: np.ndarray, limit_deg: float = 10.0) -> np.ndarray:
    """Per photo: is the camera axis within ``limit_deg`` of the vertical (looking down)?"""
    a = rotation.matrix(*np.asarray(angles_rad).T)
    # the camera axis (−z of the image frame) in the object frame: −(third row of A)
    axis_z = -a[:, 2, 2]
    return axis_z < -np.cos(np.radians(limit_deg))


# --------------------------------------------------------------------------------------
