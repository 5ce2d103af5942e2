"""The bundle's observation kinds, each defined once: its residual, Jacobian and weight, its
share of the cost and of the normal equations, its statistics and its part of the result.

The solver's passes iterate over the kinds of a problem (``kinds_of``), in this order:

- ``ImageObservations``: the image coordinates, predicted by the collinearity equations and
  the photo's forward image model (the structure of the normal equations: photo and point
  blocks, the camera border of a self-calibration);
- ``ControlObservations``: weighted control coordinates (X, Y, Z given; fixed ones, σ = 0,
  are not observations but coordinates taken out of the unknowns, ``solver._Model``);
- ``PhotoObservations``: observed parameters of photos — GNSS camera positions, IMU attitudes,
  and the level prior (ω = φ = 0 of photos without an IMU attitude: issue 24's near-vertical
  prior, which fixes the roll of a strip whose camera positions lie on a line);
- ``CameraPriors``: the nominal camera values of a self-calibration, weighted by their σ.

A kind knows nothing of the others: the solver's model holds the active sets (which image
and control observations are in, which points are solved) and the linear algebra; a kind
adds its whitened rows, r = (observed − computed) / σ and J / σ, so the a-priori variance of
unit weight is 1. Adding a kind is writing one class here and listing it in ``kinds_of``.

Redundancy numbers r = 1 − J Q Jᵀ (whitened) and Baarda's w = v / (σ √r); for an observation
that is not in the adjustment (rejected), w = v / √(σ² + J Q Jᵀ σ²), the test of an
observation left out (Baarda 1968; Förstner 1987).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.collinearity import collinearity
from . import statistics as stats
from .problem import CheckedProblem, ObservationResult
from .statistics import KindStatistics


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles into [−π, π)."""
    return (angle + np.pi) % (2 * np.pi) - np.pi


@dataclass
class DatumSites:
    """Where a kind fixes the block in space (``solver._Model.check_datum``): sites with X, Y, Z;
    sites with X, Y; the plan positions of heights; and how it is said in the message."""

    xyz: np.ndarray
    xy: np.ndarray
    z_plan: np.ndarray
    description: str


class Kind:
    """One kind of observation; ``model`` is the solver's ``_Model``, ``s`` its ``_State``."""

    name = ""
    tested = True  # its w-tests count in the block-wise level of the tests (snooping)

    def count(self, model) -> int:
        """The number of its observations in the adjustment."""
        raise NotImplementedError

    def cost(self, model, s) -> float:
        """Σ (v / σ)² of its observations in the adjustment (inf where the model cannot be evaluated)."""
        raise NotImplementedError

    def add_normals(self, model, s, lin) -> None:
        """Add Jᵀ J and Jᵀ r of its observations to the normal equations ``lin`` (``solver._Linear``)."""
        raise NotImplementedError

    def photo_support(self, model) -> np.ndarray | None:
        """Per photo, the number of its observations of that photo's parameters (or None)."""
        return None

    def datum_sites(self, model) -> DatumSites | None:
        return None

    def statistics(self, model, s, st) -> KindStatistics | None:
        """Its tests from the block's cofactors ``st`` (``statistics.Statistics``), or None."""
        return None

    def result(self, model, s, st, crit: float) -> dict:
        """Its fields of the BundleResult (``st`` None: no statistics were computed); photo kinds
        give ``{"observations": {name: ObservationResult}}``."""
        return {}


# --------------------------------------------------------------------------------------
# image observations


class ImageObservations(Kind):
    """The image coordinates as measured (px, comparator units or mm), predicted by the
    collinearity equations (ideal photo mm) and the photo's forward image model
    (``imaging.forward.BlockImageModel``), weighted by their σ in the measured units; without an
    image model, the refined photo coordinates (mm) themselves."""

    name = "image"

    def __init__(self, prob: CheckedProblem):
        self.ph, self.pt = prob.obs_photo, prob.obs_point
        if prob.image_model is not None:  # BundleProblem.checked: an image model comes with its measurements
            assert prob.obs_measured is not None and prob.obs_sigma_measured is not None
            self.obs, self.sig = prob.obs_measured, prob.obs_sigma_measured
        else:
            self.obs, self.sig = prob.obs_xy_mm, prob.obs_sigma_mm

    def count(self, model) -> int:
        return 2 * len(model.ia)

    def predicted(self, model, s, idx: np.ndarray):
        """Computed observations ``idx`` (measured units with an image model) and their depths."""
        xy, depth, _, _ = collinearity(model.focal(s), s.c, s.ang, s.x, self.ph[idx], self.pt[idx], jacobian=False)
        chain = model.chain_at(s)
        if chain is not None:
            with np.errstate(invalid="ignore", over="ignore"):
                xy, _ = chain.predict(xy, self.ph[idx], jacobian=False)
        return xy, depth

    def residuals(self, model, s, idx: np.ndarray | None = None):
        """Whitened residuals (observed − computed) / σ of observations ``idx`` (default: active), depths."""
        idx = model.ia if idx is None else idx
        xy, depth = self.predicted(model, s, idx)
        return (self.obs[idx] - xy) / self.sig[idx], depth

    def linearise(self, model, s, idx: np.ndarray | None = None):
        """Whitened residuals (M,2) and Jacobians: photo (M,2,6), point (M,2,3), camera (M,2,n_k) or
        None without self-calibration; depths. Columns of fixed coordinates are zero."""
        idx = model.ia if idx is None else idx
        xy, depth, jc, jp = collinearity(model.focal(s), s.c, s.ang, s.x, self.ph[idx], self.pt[idx])
        jk = None
        if model.calib is not None:
            with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
                jk = model.calib.jacobian(s.k, xy, self.ph[idx])
        chain = model.chain_at(s)
        if chain is not None:  # through the image model: d measured / d ideal (2×2 each)
            with np.errstate(invalid="ignore", over="ignore"):
                xy, jm = chain.predict(xy, self.ph[idx])
            jc = jm @ jc
            jp = jm @ jp
        if model.any_fixed:  # fixed control coordinates are not unknowns
            jp = jp * ~model.fixed[self.pt[idx]][:, None, :]
        sig = self.sig[idx]
        r = (self.obs[idx] - xy) / sig
        jc = jc / sig[:, :, None]
        jp = jp / sig[:, :, None]
        if jk is not None:
            jk = jk / sig[:, :, None]
        return r, jc, jp, jk, depth

    def cost(self, model, s) -> float:
        r, depth = self.residuals(model, s)
        if not np.all(depth < 0) or not np.all(np.isfinite(r)):
            return np.inf
        return float(np.sum(r * r))

    def add_normals(self, model, s, lin) -> None:
        r, jc, jp, jk, _ = self.linearise(model, s)
        jct = np.ascontiguousarray(np.swapaxes(jc, 1, 2))  # contiguous: the batched matmuls 3-5x faster
        jpt = np.ascontiguousarray(np.swapaxes(jp, 1, 2))
        lin.u += stats.sum_by(model.by_photo, jct @ jc)
        lin.bc += stats.sum_by(model.by_photo, np.einsum("mij,mj->mi", jct, r))
        lin.v += stats.sum_by(model.by_point, jpt @ jp)
        lin.bp += stats.sum_by(model.by_point, np.einsum("mij,mj->mi", jpt, r))
        lin.wb = jct @ jp
        if jk is not None:  # the camera block, coupled to every photo and point of its camera
            jkt = np.swapaxes(jk, 1, 2)
            lin.hk += stats.sum_by(model.by_photo, jct @ jk)
            lin.kk += np.einsum("mai,maj->ij", jk, jk)
            lin.bk += np.einsum("mai,ma->i", jk, r)
            lin.wk += stats.sum_by(model.by_point, jkt @ jp)

    def statistics(self, model, s, st) -> KindStatistics:
        m = len(self.ph)
        q_img = np.full((m, 2), np.nan)
        q_img[st.every] = st.q_obs
        res_w = np.full((m, 2), np.nan)
        res_w[st.every] = st.residual_w
        act = np.zeros(m, bool)
        act[model.ia] = True
        with np.errstate(invalid="ignore", divide="ignore"):
            red = np.where(act[:, None], 1.0 - q_img, np.nan)
            w = np.where(act[:, None], res_w / np.sqrt(red), res_w / np.sqrt(1.0 + q_img))
            w = np.where(act[:, None] & ~(red > 1e-6), np.nan, w)
        return KindStatistics(red, w, res_w, np.repeat(act[:, None], 2, axis=1))

    def result(self, model, s, st, crit: float) -> dict:
        m = len(self.ph)
        every = np.flatnonzero(model.point_on[self.pt])
        xy, _ = self.predicted(model, s, every)
        residual_measured = np.full((m, 2), np.nan)
        residual_measured[every] = self.obs[every] - xy
        residual = residual_measured.copy()
        if model.chain is not None:  # at image scale, in photo axes
            residual[every] = model.chain.image_mm_from_measured_delta(residual_measured[every], self.obs[every],
                                                                       self.ph[every])
        active = np.zeros(m, bool)
        active[model.ia] = True
        if st is not None:
            r, w = st.image.redundancy, st.image.w
        else:
            r = w = np.full((m, 2), np.nan)
        with np.errstate(invalid="ignore"):
            blunder = (np.abs(np.nan_to_num(w)) > crit).any(axis=1) & model.point_on[self.pt]
            blunder |= ~model.obs_on & model.point_on[self.pt]  # rejected
        return {"residual_mm": residual, "residual_measured": residual_measured, "redundancy_number": r, "w": w,
                "blunder": blunder, "active": active}


# --------------------------------------------------------------------------------------
# control


class ControlObservations(Kind):
    """Weighted control coordinates: X_given = X, weight 1/σ² (any of X, Y, Z; NaN: not given)."""

    name = "control"

    def residual(self, model, s) -> np.ndarray:
        """Given − computed, (K,3) metres (NaN where not given)."""
        return model.p.ctrl_xyz_m - s.x[model.cp]

    def count(self, model) -> int:
        return int(model.ka.sum())

    def cost(self, model, s) -> float:
        rc = self.residual(model, s)[model.ka] / model.p.ctrl_sigma_m[model.ka]
        return float(np.sum(rc * rc))

    def add_normals(self, model, s, lin) -> None:
        kk, cc = np.nonzero(model.ka)
        if not kk.size:
            return
        n_n = model.n_n
        j = model.cp[kk]
        sg = model.p.ctrl_sigma_m[kk, cc]
        res = self.residual(model, s)[kk, cc]
        lin.v.reshape(n_n, 9)[:, :] += np.bincount(j * 9 + 4 * cc, 1 / sg**2, n_n * 9).reshape(n_n, 9)
        lin.bp += np.bincount(j * 3 + cc, res / sg**2, n_n * 3).reshape(n_n, 3)

    def datum_sites(self, model) -> DatumSites:
        ka = model.ka | (model.cfixed & model.point_on[model.cp][:, None])
        cx = model.p.ctrl_xyz_m
        full = ka.all(axis=1)
        has_xy = ka[:, 0] & ka[:, 1]
        # a height's plan position: its control XY if given, else the start position
        z_plan = np.where(has_xy[:, None], cx[:, :2], model.plan_xy[model.cp])[ka[:, 2]]
        n_full = int(full.sum())
        text = (f"{n_full} full (XYZ) control point{'s' if n_full != 1 else ''} in the solution, "
                f"{int(has_xy.sum())} with XY and {int(ka[:, 2].sum())} with a height")
        return DatumSites(cx[full], cx[has_xy, :2], z_plan, text)

    def statistics(self, model, s, st) -> KindStatistics:
        k = len(model.cp)
        q_ctrl = np.full((k, 3), np.nan)
        on = model.point_on[model.cp]
        q_ctrl[on] = np.einsum("kii->ki", st.q_point[model.cp[on]])
        csig = model.p.ctrl_sigma_m
        cres = self.residual(model, s)
        ka = model.ka
        with np.errstate(invalid="ignore", divide="ignore"):
            red = np.where(ka, 1.0 - q_ctrl / csig**2, np.nan)
            w = np.where(ka, cres / csig / np.sqrt(red), cres / np.sqrt(csig**2 + q_ctrl))
            w = np.where(ka & ~(red > 1e-6), np.nan, w)
            w = np.where(model.cgiven & on[:, None], w, np.nan)
            res_w = np.where(ka, cres / np.where(ka, csig, 1.0), np.nan)
        return KindStatistics(red, w, res_w, ka.copy())

    def result(self, model, s, st, crit: float) -> dict:
        k = len(model.cp)
        if st is not None:
            r, w = st.control.redundancy, st.control.w
        else:
            r = w = np.full((k, 3), np.nan)
        with np.errstate(invalid="ignore"):
            blunder = (np.abs(np.nan_to_num(w)) > crit) | (model.cgiven & ~model.cfixed & ~model.ctrl_on)
        return {"ctrl_residual_m": np.where(model.point_on[model.cp][:, None], self.residual(model, s), np.nan),
                "ctrl_redundancy_number": r, "ctrl_w": w, "ctrl_blunder": blunder, "ctrl_active": model.ka.copy(),
                "ctrl_fixed": model.cfixed.copy()}


# --------------------------------------------------------------------------------------
# observed photo parameters: GNSS positions, IMU attitudes, the level prior


class PhotoObservations(Kind):
    """Weighted observations of some of the six parameters of photos (X, Y, Z, ω, φ, κ).

    ``photo`` (G,) the photos, ``values`` (G, c) the observed values of the parameters ``params``
    (indices into (X, Y, Z, ω, φ, κ), all positions or all angles), ``sigma`` (G, c) their σ;
    NaN: not given. Angles are compared modulo a turn. ``components`` name them in reports,
    ``unit`` is theirs (m or rad); ``locates``: positions that fix the block in space (GNSS);
    ``tested``: false for a prior (its w-tests are reported, not counted, never rejected).
    """

    def __init__(self, name: str, photo: np.ndarray, values: np.ndarray, sigma: np.ndarray,
                 params: tuple[int, ...], components: tuple[str, ...], unit: str, tested: bool = True,
                 locates: bool = False):
        self.name, self.photo, self.values, self.sigma = name, photo, values, sigma
        self.params, self.components, self.unit = params, components, unit
        self.tested, self.locates = tested, locates
        self.angles = params[0] >= 3
        assert all((q >= 3) == self.angles for q in params)
        self.given = np.isfinite(values)  # no rejection: every given component is in

    def residual(self, model, s) -> np.ndarray:
        """Observed − computed, (G, c) in m or rad."""
        if self.angles:
            return wrap(self.values - s.ang[self.photo][:, [q - 3 for q in self.params]])
        return self.values - s.c[self.photo][:, list(self.params)]

    def count(self, model) -> int:
        return int(self.given.sum())

    def cost(self, model, s) -> float:
        r = self.residual(model, s)[self.given] / self.sigma[self.given]
        return float(np.sum(r * r))

    def add_normals(self, model, s, lin) -> None:
        gg, cc = np.nonzero(self.given)
        if not gg.size:
            return
        n_p = model.n_p
        res = self.residual(model, s)
        i = self.photo[gg]
        q = np.asarray(self.params)[cc]
        sg = self.sigma[gg, cc]
        lin.u.reshape(n_p, 36)[:, :] += np.bincount(i * 36 + 7 * q, 1 / sg**2, n_p * 36).reshape(n_p, 36)
        lin.bc += np.bincount(i * 6 + q, res[gg, cc] / sg**2, n_p * 6).reshape(n_p, 6)

    def photo_support(self, model) -> np.ndarray:
        extra = np.zeros(model.n_p, int)
        np.add.at(extra, self.photo, self.given.sum(axis=1))
        return extra

    def datum_sites(self, model) -> DatumSites | None:
        if not self.locates:
            return None
        g, x = self.given, self.values
        full = g.all(axis=1)
        return DatumSites(x[full], x[g[:, 0] & g[:, 1], :2], x[g[:, 2], :2],
                          f"GNSS positions on {int(full.sum())} photos")

    def statistics(self, model, s, st) -> KindStatistics:
        res = self.residual(model, s)
        p = list(self.params)
        qd = st.q_photo[self.photo][:, p, p]
        sig = self.sigma
        with np.errstate(invalid="ignore", divide="ignore"):
            red = np.where(self.given, 1.0 - qd / sig**2, np.nan)
            w = np.where(self.given & (red > 1e-6), res / sig / np.sqrt(red), np.nan)
        return KindStatistics(red, w, res / sig, self.given.copy(), self.tested)

    def result(self, model, s, st, crit: float) -> dict:
        res = self.residual(model, s)
        ks = st.kinds[self.name] if st is not None else None
        nan = np.full(res.shape, np.nan)
        out = ObservationResult(self.name, self.photo.copy(), self.components, self.unit, res,
                                ks.redundancy if ks is not None else nan, ks.w if ks is not None else nan.copy(),
                                self.given.copy())
        return {"observations": {self.name: out}}


# --------------------------------------------------------------------------------------
# camera priors (self-calibration)


class CameraPriors(Kind):
    """The nominal values of the calibrated camera parameters, weighted by their a-priori σ
    (``[camera.calibration_sigma]``; parameters without one are free)."""

    name = "camera priors"
    tested = False

    def residual(self, model, s) -> np.ndarray:
        """Whitened (nominal − estimated) / σ of the parameters that have a prior."""
        c = model.calib
        return ((c.prior - s.k) / c.prior_sigma)[c.has_prior]

    def count(self, model) -> int:
        return int(model.calib.has_prior.sum())

    def cost(self, model, s) -> float:
        rk = self.residual(model, s)
        return float(np.sum(rk * rk))

    def add_normals(self, model, s, lin) -> None:
        c = model.calib
        wp = np.where(c.has_prior, 1.0 / c.prior_sigma**2, 0.0)
        lin.kk += np.diag(wp)
        lin.bk += np.where(c.has_prior, (c.prior - s.k) * wp, 0.0)


# --------------------------------------------------------------------------------------


def kinds_of(prob: CheckedProblem, calibrated: bool) -> list[Kind]:
    """The observation kinds of a problem, in the order of the passes."""
    kinds: list[Kind] = [ImageObservations(prob), ControlObservations()]
    if len(prob.gnss_photo):
        kinds.append(PhotoObservations("gnss", prob.gnss_photo, prob.gnss_xyz_m, prob.gnss_sigma_m, (0, 1, 2),
                                       ("E", "N", "H"), "m", locates=True))
    if len(prob.imu_photo):
        kinds.append(PhotoObservations("imu", prob.imu_photo, prob.imu_angles_rad, prob.imu_sigma_rad, (3, 4, 5),
                                       ("omega", "phi", "kappa"), "rad"))
    if calibrated:
        kinds.append(CameraPriors())
    if len(prob.level_photo):  # a prior, not a measurement: not tested, never rejected
        kinds.append(PhotoObservations("level prior", prob.level_photo, np.zeros((len(prob.level_photo), 2)),
                                       prob.level_sigma_rad, (3, 4), ("omega", "phi"), "rad", tested=False))
    return kinds
