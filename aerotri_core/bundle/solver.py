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
(GNSS), attitudes (IMU), the level prior (ω = φ = 0 of photos without an attitude) and the
priors of calibrated camera parameters. Each kind of observation is defined once, in
``observations`` (its residual, Jacobian, weight, statistics and part of the result); the
passes here — cost, normal equations, statistics, result — iterate over the problem's kinds,
and this module holds what is common: the active sets, the Schur complement, the
factorisation and the iterations. Gauss-Newton with Levenberg-Marquardt damping when a step would increase
the cost; analytic Jacobians, vectorised over observations; sparse normal equations
reduced to the photo parameters by the Schur complement (3x3 point blocks inverted all at
once; the 6x6 photo blocks of the reduced system summed over the pairs of observations of a
common point, ``statistics.PhotoPairs``). The reduced camera system is factored as a band
(photos reordered to a small bandwidth: strip by strip for a regular block, reverse Cuthill-McKee otherwise; LAPACK's
banded Cholesky) while that is cheap, else by CHOLMOD (scikit-sparse, if importable) or
SuperLU with a minimum-degree ordering. The same band gives the needed blocks of its
inverse for the covariance (``statistics.BandedCholesky``).

After convergence (``statistics``): the cofactors needed for the precision of every photo
and point and for the redundancy numbers of every observation (``statistics.Statistics``),
each kind's Baarda w-tests, and, on request, data snooping (``snooping``): the largest |w|
above the critical value is removed and the block re-solved, one observation at a time.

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
from ..geometry.collinearity import collinearity  # noqa: F401  (bundle.solver.collinearity: the tests, bench)
from . import calibration, observations, snooping
from . import statistics as stats
from .observations import wrap
from .problem import (
    _EYE3,
    MAX_LISTED,
    PHOTO_PARAMS,
    POINT_PARAMS,
    BundleOptions,
    BundleProblem,
    BundleResult,
    BundleStart,
    CheckedProblem,
    _float_array,
)

try:  # optional, faster; SuperLU is used when it is missing or fails
    from sksparse.cholmod import cholesky as _cholmod_cholesky  # type: ignore
except Exception:  # pragma: no cover - depends on the environment
    _cholmod_cholesky = None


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
    """The normal equations N = [[U, W], [Wᵀ, V]] (photos, points) by their blocks, and Jᵀ r."""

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

    @classmethod
    def zeros(cls, n_p: int, n_n: int, n_k: int, obs_at: tuple[np.ndarray, np.ndarray, int, int]) -> _Linear:
        """Empty normal equations, for the observation kinds to add into (``_Model.normals``)."""
        lin = cls(np.zeros((n_p, 6, 6)), np.zeros((n_p, 6)), np.zeros((n_n, 3, 3)), np.zeros((n_n, 3)),
                  np.zeros((len(obs_at[0]), 6, 3)), obs_at)
        if n_k:
            lin.hk, lin.kk = np.zeros((n_p, 6, n_k)), np.zeros((n_k, n_k))
            lin.bk, lin.wk = np.zeros(n_k), np.zeros((n_n, n_k, 3))
        return lin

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
    """The observation equations of one problem: its kinds (``observations``), its active sets
    and the linear algebra of its normal equations.

    The active sets: image observations and control coordinates in the adjustment (``obs_on``,
    ``ctrl_on``: False once rejected), the points solved (``point_on``), control coordinates
    held fixed (σ 0: ``cfixed``, taken out of the unknowns with ``fixed``).
    """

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
        self.kinds = observations.kinds_of(prob, self.calib is not None)
        image = self.kinds[0]
        assert isinstance(image, observations.ImageObservations)  # kinds_of: the image observations first
        self.image = image
        self.cp = prob.ctrl_point
        self.cgiven = np.isfinite(prob.ctrl_xyz_m)
        # control coordinates with sigma 0 are held fixed: not unknowns, not observations
        self.cfixed = self.cgiven & (prob.ctrl_sigma_m == 0)
        self.fixed = np.zeros((self.n_n, 3), bool)
        self.fixed[self.cp] = self.cfixed
        self.any_fixed = bool(self.cfixed.any())
        self.obs_on = np.ones(len(self.ph), bool)  # False once rejected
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
        ph, pt = self.ph[self.ia], self.pt[self.ia]
        self.by_photo = stats.summing_matrix(ph, self.n_p)  # sums over the active observations
        self.by_point = stats.summing_matrix(pt, self.n_n)
        self.pairs = stats.photo_pairs(ph, pt, self.n_p, self.n_n)  # the blocks of S (``reduce``)
        self.n_obs = sum(kind.count(self) for kind in self.kinds)
        self.n_unknowns = 6 * self.n_p + 3 * int(self.point_on.sum()) - int(self.fixed[self.point_on].sum()) \
            + self.n_k
        self.fixed_on = self.fixed & self.point_on[:, None]

    def check_geometry(self) -> None:
        """Photos with too few observations and datum defects: SolutionError."""
        p = self.p
        pairs = np.unique(self.ph[self.ia] * self.n_n + self.pt[self.ia])
        n_pts = np.bincount(pairs // self.n_n, minlength=self.n_p)
        extra = np.zeros(self.n_p, int)
        for kind in self.kinds:
            support = kind.photo_support(self)
            if support is not None:
                extra += support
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
        sites = [d for d in (kind.datum_sites(self) for kind in self.kinds) if d is not None]
        xyz, xy, z_plan = (np.concatenate(a) for a in zip(*((d.xyz, d.xy, d.z_plan) for d in sites)))
        if _rank(xyz) >= 2 or (_rank(xy) >= 1 and _rank(z_plan) >= 2):
            return
        raise SolutionError(
            "datum defect: the block is not fixed in space. It has " + ", and ".join(d.description for d in sites)
            + "; at least 3 XYZ control points not on a line (or 2 XY points and 3 heights not on a "
            "line, or GNSS positions of 3 photos not on a line) are needed")

    # ---- the image model at a state ------------------------------------------------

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

    def linearise_all(self, s: _State, idx: np.ndarray | None = None):
        """The image observations' whitened residuals and Jacobians (``ImageObservations.linearise``)."""
        return self.image.linearise(self, s, idx)

    # ---- cost and normal equations: every kind's part --------------------------------

    def cost(self, s: _State) -> float:
        """½ Σ (v / σ)² over every kind; inf where the image model cannot be evaluated."""
        total = 0.0
        for kind in self.kinds:
            part = kind.cost(self, s)
            if not np.isfinite(part):
                return np.inf
            total += part
        return 0.5 * total

    def normals(self, s: _State) -> _Linear:
        """The normal equations' blocks at ``s``, every kind's Jᵀ J and Jᵀ r summed in."""
        lin = _Linear.zeros(self.n_p, self.n_n, self.n_k, (self.ph[self.ia], self.pt[self.ia], self.n_p, self.n_n))
        for kind in self.kinds:
            kind.add_normals(self, s, lin)
        v, bp = lin.v, lin.bp
        if self.any_fixed:
            jj, cc = np.nonzero(self.fixed_on)
            v[jj, cc, cc] += 1.0  # their rows and columns are zero: an identity, a zero step
        off_pts = ~self.point_on
        v[off_pts] = _EYE3
        bp[off_pts] = 0.0
        if lin.wk is not None:
            lin.wk[off_pts] = 0.0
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
        r, depth = model.image.residuals(model, state)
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
        st = None
        if opt.covariance or opt.reject_blunders:
            _check_cancel(cancel)
            st = statistics(model, state, opt)
        cov_s = time.perf_counter() - t0
        if st is not None:  # the critical value follows the number of tests
            lev = snooping.level(snooping.count_tests(st), opt.alpha, opt.alpha_block)
            crit = lev.critical_w
        if not opt.reject_blunders or st is None:
            break
        if len(rejections) >= opt.max_rejections:
            model.warnings.append(f"blunder rejection stopped after {opt.max_rejections} rejections "
                                  "(max_rejections)")
            break
        cand = snooping.worst(model, st, crit)
        if cand is None:
            break
        kind, index, comp, wval = cand
        entries = snooping.reject(model, st, snooping.decide(model, st, cand), cand, crit, rnd + 1)
        if entries is None:
            break
        rnd += 1
        entry = next(e for e in entries if e["largest"])
        rejections += entries
        if progress is not None:
            where = f"photo {entry['photo']}, point {entry['point']}" if kind == "image" else \
                f"control {entry['point']} {comp}"
            progress(0.0, f"rejected {where} (w = {wval:.2f}); re-solving")
    result = _result(model, state, iterations, total_it, cost, st, crit, rejections, timings, cov_s, opt)
    result.snooping = lev.as_dict() if lev is not None else {}
    if model.inner:
        from . import datum as inner_datum

        inner_datum.to_inner_result(model, state, x0, result, opt.correlation_warning)
    return result


# --------------------------------------------------------------------------------------
# Statistics and the result: every kind's part
# --------------------------------------------------------------------------------------


def statistics(model: _Model, state: _State, opt: BundleOptions) -> stats.Statistics:
    """Cofactors at the solution, and the redundancy numbers and w-tests of every kind."""
    lin = model.normals(state)
    red = model.reduce(lin, 0.0, 0)
    # every observation of a solved point, active or rejected
    every = np.flatnonzero(model.point_on[model.pt])
    r_all, jc_all, jp_all, jk_all, _ = model.image.linearise(model, state, every)
    try:
        inv = stats.BandedCholesky(red.blocks, model.order, model.bandwidth)
    except np.linalg.LinAlgError as exc:
        raise SolutionError(_singular_message(model, red.s, 0)) from exc
    if inv.min_pivot_ratio * opt.condition_limit < 1.0:
        raise SolutionError(_singular_message(model, red.s, 0))
    active = np.isin(every, model.ia)
    cof = stats.observation_cofactors(inv, red.vinv, lin.wb, model.pairs, model.ph[model.ia], model.pt[model.ia],
                                      model.ph[every], model.pt[every], jc_all, jp_all, active,
                                      model.n_p, model.n_n)
    q_cp0, q_point0 = cof.q_cp, cof.q_point
    camera = None
    if model.calib is not None:  # the camera parameters: Q = Q₀ + M Mᵀ
        x, sc = _camera_schur(inv, red)
        camera = calibration.camera_cofactors(x, sc, cof, every, model.ia, jc_all, jk_all, jp_all, model.ph,
                                              model.pt, red.vinv, model.n_p, model.n_n)
    q_point = cof.q_point
    if model.any_fixed:  # a fixed coordinate has no variance (its identity block is not one)
        jj, cc = np.nonzero(model.fixed_on)
        q_point, q_point0 = q_point.copy(), q_point0.copy()
        for q in (q_point, q_point0):
            q[jj, cc, :] = 0.0
            q[jj, :, cc] = 0.0
    st = stats.Statistics(inv, every, jc_all, jp_all, r_all, cof.q_obs, cof.q_photo, q_point, cof.q_cp,
                          q_point0, q_cp0, camera)
    for kind in model.kinds:
        ks = kind.statistics(model, state, st)
        if ks is not None:
            st.kinds[kind.name] = ks
    return st


def _result(model: _Model, state: _State, iterations: int, total_it: int, cost: float,
            st: stats.Statistics | None, crit: float, rejections: list[dict], timings: list[float],
            cov_s: float, opt: BundleOptions) -> BundleResult:
    p = model.p
    n_p, n_n = model.n_p, model.n_n
    redundancy = model.n_obs - model.n_unknowns
    sigma0 = float(np.sqrt(2 * cost / redundancy)) if redundancy > 0 else float("nan")
    warnings = list(model.warnings)
    if redundancy <= 0:
        warnings.append(f"no redundancy ({redundancy}): sigma0 and precisions cannot be estimated")
    parts: dict = {"observations": {}}
    for kind in model.kinds:  # each kind's residuals and tests
        part = kind.result(model, state, st, crit)
        parts["observations"].update(part.pop("observations", {}))
        parts.update(part)
    nan = np.nan
    s2 = sigma0**2 if np.isfinite(sigma0) else nan
    if st is not None:
        photo_cov = st.q_photo * s2
        point_cov = np.where(model.point_on[:, None, None], st.q_point, nan) * s2
        sigma_photo = np.sqrt(np.einsum("pii->pi", photo_cov))
        sigma_points = np.sqrt(np.einsum("nii->ni", point_cov))
        warnings += stats.correlation_warnings(photo_cov, point_cov, p.photo_ids, p.point_ids,
                                               model.point_on, opt.correlation_warning)
        groups = stats.variance_components(st.image, p.obs_group, p.group_names,
                                           {k: v for k, v in st.kinds.items() if k != "image"})
    else:
        photo_cov = np.full((n_p, 6, 6), nan)
        point_cov = np.full((n_n, 3, 3), nan)
        sigma_photo = np.full((n_p, 6), nan)
        sigma_points = np.full((n_n, 3), nan)
        groups = {}
    cameras = []
    if model.calib is not None:
        cameras = calibration.estimates(model.layout(), state.k, st.camera if st is not None else None, s2, n_p)
        if st is not None:
            warnings += calibration.camera_warnings(cameras, sigma_photo, opt.correlation_warning,
                                                    near_vertical=_near_vertical(state))
    return BundleResult(
        photo_xyz_m=state.c, photo_angles_rad=wrap(state.ang),
        points_m=np.where(model.point_on[:, None], state.x, np.nan), sigma_photo=sigma_photo,
        sigma_points=sigma_points, sigma0=sigma0, redundancy=int(redundancy), iterations=iterations,
        cost=float(cost), point_solved=model.point_on.copy(), photo_cov=photo_cov, point_cov=point_cov,
        critical_w=crit, rejections=rejections, variance_components=groups, warnings=warnings,
        timings_s=timings, covariance_s=cov_s, total_iterations=total_it, n_observations=model.n_obs,
        n_unknowns=model.n_unknowns, cameras=cameras, datum=p.datum, **parts)


def _near_vertical(state: _State, limit_deg: float = 10.0) -> bool:
    """Whether the photos look (nearly) straight down: every tilt below ``limit_deg``."""
    return bool(np.all(near_vertical_photos(state.ang, limit_deg)))


def near_vertical_photos(angles_rad: np.ndarray, limit_deg: float = 10.0) -> np.ndarray:
    """Per photo: is the camera axis within ``limit_deg`` of the vertical (looking down)?"""
    a = rotation.matrix(*np.asarray(angles_rad).T)
    # the camera axis (−z of the image frame) in the object frame: −(third row of A)
    axis_z = -a[:, 2, 2]
    return axis_z < -np.cos(np.radians(limit_deg))
