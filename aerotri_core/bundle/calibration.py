"""Self-calibration: camera parameters as unknowns of the bundle (the parameter layout).

The camera parameters of the calibrated cameras (``problem.CameraUnknowns``) form one short
vector k appended to the photo parameters. Their observation equations are those of the
image points, through the forward image chain evaluated with the current cameras
(``imaging.forward.BlockImageModel.with_cameras``), with analytic derivatives
d measured / d k (``BlockImageModel.camera_jacobian``); optional a-priori standard deviations
make the nominal values weighted observations of them.

In the normal equations the camera parameters are a small dense block coupled to every photo
and point of its camera. The points are eliminated as before (Schur complement); the
reduced system of photos and cameras is solved by bordering: with S_pp the reduced photo
matrix (factored as before), X = S_pp⁻¹ S_pk, the camera step from the small dense
S_kk − S_kpX, then the photo step. Its inverse is the photo-only inverse plus a rank-n_k
term, Q = Q₀ + M Mᵀ (``low_rank``), which corrects every cofactor block the statistics need
(Triggs et al. 2000, "Bundle adjustment — a modern synthesis", §6.1, bordered systems).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..imaging.forward import camera_values, camera_with
from .problem import BundleProblem, CameraEstimate
from .statistics import CameraTerms, Cofactors, block_sum


class Layout:
    """Where the camera unknowns sit, and the image chain at given camera values."""

    def __init__(self, prob: BundleProblem):
        cal = prob.calibration
        # BundleProblem.checked: camera unknowns come with the image model they calibrate
        assert cal is not None and prob.image_model is not None
        self.base = prob.image_model
        self.cameras = list(self.base.cameras)
        self.cam = list(cal.camera)
        self.names = [tuple(n) for n in cal.names]
        self.labels = list(cal.labels)
        sizes = [len(n) for n in self.names]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self.n = int(self.offsets[-1])
        self.k0 = np.concatenate([camera_values(self.cameras[c], n) for c, n in zip(self.cam, self.names)])
        self.prior = self.k0.copy()
        self.prior_sigma = np.concatenate([np.asarray(s, float) for s in cal.prior_sigma])
        self.has_prior = np.isfinite(self.prior_sigma)
        self.photo_camera = np.asarray(self.base.camera_index, dtype=np.int64)
        self.base_focal = np.asarray(prob.focal_mm, dtype=float)
        self.focal_slot = np.full(len(self.photo_camera), -1)  # index of f in k per photo, -1 if fixed
        for b, (c, names) in enumerate(zip(self.cam, self.names)):
            if "focal_length_mm" in names:
                self.focal_slot[self.photo_camera == c] = self.offsets[b] + names.index("focal_length_mm")
        self._key: bytes | None = None
        self._chain = self.base

    def cameras_at(self, k: np.ndarray) -> list:
        cams = list(self.cameras)
        for b, (c, names) in enumerate(zip(self.cam, self.names)):
            cams[c] = camera_with(self.cameras[c], names, k[self.offsets[b]:self.offsets[b + 1]])
        return cams

    def chain(self, k: np.ndarray):
        """The block image model with the cameras at ``k`` (cached for the last k)."""
        key = np.asarray(k, float).tobytes()
        if key != self._key:
            self._chain = self.base.with_cameras(self.cameras_at(k))
            self._key = key
        return self._chain

    def focal(self, k: np.ndarray) -> np.ndarray:
        """The focal length of every photo (mm) at ``k``."""
        return np.where(self.focal_slot >= 0, k[np.maximum(self.focal_slot, 0)], self.base_focal)

    def jacobian(self, k: np.ndarray, xy_ideal: np.ndarray, photo: np.ndarray) -> np.ndarray:
        """d measured / d k (n, 2, n_k) of observations on ``photo`` at ideal ``xy_ideal``."""
        chain = self.chain(k)
        f = self.focal(k)[photo]
        out = np.zeros((len(photo), 2, self.n))
        cam_of_obs = self.photo_camera[photo]
        for b, (c, names) in enumerate(zip(self.cam, self.names)):
            sel = np.flatnonzero(cam_of_obs == c)
            if sel.size:
                out[sel, :, self.offsets[b]:self.offsets[b + 1]] = chain.camera_jacobian(
                    xy_ideal[sel], photo[sel], f[sel], names)
        return out

    def image_effect_mm(self, dk: np.ndarray, r_mm: float) -> np.ndarray:
        """The size of a change dk of each parameter at radius r_mm of the image (mm)."""
        out = np.empty(self.n)
        for b, names in enumerate(self.names):
            for q, name in enumerate(names):
                i = self.offsets[b] + q
                scale = {"focal_length_mm": r_mm / max(self.k0[i], 1e-9), "k1": r_mm**3, "k2": r_mm**5,
                         "k3": r_mm**7, "p1": 3 * r_mm**2, "p2": 3 * r_mm**2}.get(name, 1.0)
                out[i] = abs(dk[i]) * scale
        return out

    def param_name(self, i: int) -> str:
        b = int(np.searchsorted(self.offsets, i, side="right") - 1)
        return f"camera {self.labels[b]} {self.names[b][i - self.offsets[b]]}"


@dataclass
class LowRank:
    """The camera part of the inverse: Q = Q₀ + M Mᵀ over (photos, cameras, points).

    ``t_photo`` (P, 6, n_k) and ``t_cam`` (n_k, n_k) are M's photo and camera rows,
    ``m_point`` (N, 3, n_k) its point rows, ``q_kk`` the cofactors of the camera parameters."""

    t_photo: np.ndarray
    t_cam: np.ndarray
    m_point: np.ndarray
    q_kk: np.ndarray


def low_rank(x: np.ndarray, q_kk: np.ndarray, jc: np.ndarray, jk: np.ndarray, jp: np.ndarray,
             obs_photo: np.ndarray, obs_point: np.ndarray, vinv: np.ndarray, n_points: int) -> LowRank:
    """M of Q = Q₀ + M Mᵀ from X = S_pp⁻¹ S_pk (6P, n_k), Q_kk = (S_kk − S_kp X)⁻¹ and the
    whitened Jacobians of the active image observations.

    Q_zz = Q₀ + G Q_kk Gᵀ with G = [X; −I] over (photos, cameras): with L Lᵀ = Q_kk, T = G L.
    Eliminating the points (Q_xz = −V⁻¹ Wᵀ Q_zz) gives M's point rows −V⁻¹ Yᵀ with
    Y_j = Σ_b A_bᵀ J_p,b over the observations b of point j and A_b = J_c,b T_photo + J_k,b T_cam.
    """
    n_k = q_kk.shape[0]
    w, v = np.linalg.eigh(0.5 * (q_kk + q_kk.T))
    ell = v * np.sqrt(np.clip(w, 0.0, None))  # L Lᵀ = Q_kk (eigen-factor: robust to rounding)
    n_p = x.shape[0] // 6
    t_photo = (x @ ell).reshape(n_p, 6, n_k)
    t_cam = -ell
    a = jc @ t_photo[obs_photo] + jk @ t_cam  # (m, 2, n_k)
    y = block_sum(obs_point, np.swapaxes(a, 1, 2) @ jp, n_points)  # (N, n_k, 3)
    m_point = -vinv @ np.swapaxes(y, 1, 2)  # (N, 3, n_k)
    return LowRank(t_photo, t_cam, m_point, q_kk)


def observation_terms(lr: LowRank, jc: np.ndarray, jk: np.ndarray, jp: np.ndarray, obs_photo: np.ndarray,
                      obs_point: np.ndarray) -> np.ndarray:
    """(J M) (E, 2, n_k) of observations with whitened Jacobians jc, jk, jp: J Q Jᵀ gains (J M)(J M)ᵀ."""
    return jc @ lr.t_photo[obs_photo] + jk @ lr.t_cam + jp @ lr.m_point[obs_point]


def camera_cofactors(x: np.ndarray, sc: np.ndarray, cof: Cofactors, every: np.ndarray, ia: np.ndarray,
                     jc: np.ndarray, jk: np.ndarray, jp: np.ndarray, obs_photo: np.ndarray, obs_point: np.ndarray,
                     vinv: np.ndarray, n_photos: int, n_points: int) -> CameraTerms:
    """The photo-only cofactors ``cof`` of the image observations ``every`` (whitened Jacobians
    jc, jk, jp of each) corrected in place for the camera parameters, Q = Q₀ + M Mᵀ; the camera
    parameters' own cofactors and the terms data snooping needs. ``x`` = S_pp⁻¹ S_pk, ``sc`` the
    camera parameters' Schur complement (``solver._camera_schur``), ``ia`` the active observations
    (a subset of ``every``), ``obs_photo``, ``obs_point`` every observation's photo and point."""
    d = 1.0 / np.sqrt(np.maximum(np.diag(sc), 1e-300))
    q_kk = np.linalg.inv(sc * d[:, None] * d[None, :]) * d[:, None] * d[None, :]
    q_kk = 0.5 * (q_kk + q_kk.T)
    pos = np.searchsorted(every, ia)
    lr = low_rank(x, q_kk, jc[pos], jk[pos], jp[pos], obs_photo[ia], obs_point[ia], vinv, n_points)
    ph_e, pt_e = obs_photo[every], obs_point[every]
    cof.q_photo = cof.q_photo + lr.t_photo @ np.swapaxes(lr.t_photo, 1, 2)
    cof.q_point = cof.q_point + lr.m_point @ np.swapaxes(lr.m_point, 1, 2)
    cof.q_cp = cof.q_cp + lr.t_photo[ph_e] @ np.swapaxes(lr.m_point[pt_e], 1, 2)
    jm = observation_terms(lr, jc, jk, jp, ph_e, pt_e)
    cof.q_obs = cof.q_obs + np.einsum("eik,eik->ei", jm, jm)
    q_pk = -(x @ q_kk).reshape(n_photos, 6, -1)
    return CameraTerms(jm, lr.m_point, q_kk, q_pk)


def estimates(layout: Layout, k: np.ndarray, terms: CameraTerms | None, s2: float, n_photos: int
              ) -> list[CameraEstimate]:
    """The calibrated cameras at the camera parameters ``k``: values, start, and (with ``terms``)
    their covariance and that with the photos, scaled by ``s2`` = σ0²."""
    cams = layout.cameras_at(k)
    out = []
    for b, (ci, names) in enumerate(zip(layout.cam, layout.names)):
        sl = slice(layout.offsets[b], layout.offsets[b + 1])
        n = len(names)
        if terms is not None:
            cov = terms.q_kk[sl, sl] * s2
            pcov = terms.q_pk[:, :, sl] * s2
        else:
            cov = np.full((n, n), np.nan)
            pcov = np.full((n_photos, 6, n), np.nan)
        out.append(CameraEstimate(label=layout.labels[b], camera=cams[ci], names=names, values=k[sl].copy(),
                                  start=layout.k0[sl].copy(), cov=cov, photo_cov=pcov,
                                  photos=np.flatnonzero(layout.photo_camera == ci)))
    return out


def correlation_matrix(cov: np.ndarray) -> np.ndarray:
    s = np.sqrt(np.diag(cov))
    with np.errstate(invalid="ignore", divide="ignore"):
        return cov / s[:, None] / s[None, :]


def camera_warnings(estimates, photo_sigma: np.ndarray, limit: float = 0.95, eo_limit: float = 0.95,
                    near_vertical: bool = True) -> list[str]:
    """Warnings naming the camera parameters the block cannot determine, with advice.

    A parameter is undeterminable when it correlates above ``limit`` with another camera
    parameter or above ``eo_limit`` with the exterior orientation of most of its photos, or
    when its sigma exceeds its value (a term not significantly different from zero: a lens
    term, or a principal point near the centre, is said so, not "undetermined")."""
    out: list[str] = []
    for est in estimates:
        names, sig, val = est.names, est.sigma, est.values
        rho = correlation_matrix(est.cov)
        pairs = []
        for i in range(len(names)):
            for j in range(i + 1, len(names)):
                if abs(rho[i, j]) > limit:
                    pairs.append((names[i], names[j], rho[i, j]))
        for a, b, r in pairs:
            out.append(f"camera {est.label}: {a} and {b} are correlated ({r:+.2f}): the block cannot "
                       f"separate them; fix one of them (leave it out of [adjustment] calibrate or give it a "
                       "small [camera.calibration_sigma])")
        photos = est.photos
        if photos.size:
            with np.errstate(invalid="ignore", divide="ignore"):
                r_eo = est.photo_cov[photos] / photo_sigma[photos][:, :, None] / sig[None, None, :]
            r_eo = np.nan_to_num(r_eo)
            for q, name in enumerate(names):
                strong = np.abs(r_eo[:, :, q]).max(axis=0)  # per EO parameter, over photos
                share = np.mean(np.abs(r_eo[:, :, q]) > eo_limit, axis=0)
                e = int(np.argmax(share))
                if share[e] >= 0.5:
                    eo = ("X", "Y", "Z", "omega", "phi", "kappa")[e]
                    extra = ""
                    if name == "focal_length_mm" and near_vertical and eo == "Z":
                        extra = (" — the focal length cannot be separated from the flying height of "
                                 "near-vertical photos; fly a second strip at another height, add height "
                                 "control or GNSS camera positions, or fix the focal length")
                    elif name == "focal_length_mm":
                        extra = (" — the focal length cannot be separated from the distances of the cameras "
                                 "in this convergent network; add photos from other distances, photos rolled "
                                 "by 90°, or points at different depths, or fix the focal length")
                    elif name.startswith("principal_point") and near_vertical and eo in ("X", "Y", "omega", "phi"):
                        extra = (" — the principal point cannot be separated from the camera position and "
                                 "tilt of near-vertical photos; add cross strips or convergent photos, or fix it")
                    elif name.startswith("principal_point"):
                        extra = (" — the principal point cannot be separated from the tilts of the photos; "
                                 "add photos rolled by 90° about their axis, or fix it")
                    out.append(f"camera {est.label}: {name} is correlated with {eo} of "
                               f"{int(round(share[e] * photos.size))} of its {photos.size} photos "
                               f"(up to {strong[e]:.2f}){extra or '; fix it or add control'}")
        for q, name in enumerate(names):
            if name in ("k1", "k2", "k3", "p1", "p2") and sig[q] > abs(val[q]):
                out.append(f"camera {est.label}: {name} = {val[q]:.4g} ± {sig[q]:.2g} is not significant "
                           "(sigma larger than the value): the block does not determine it; leave it out of "
                           "[adjustment] calibrate")
            elif name == "focal_length_mm" and sig[q] > abs(val[q]):
                out.append(f"camera {est.label}: {name} is not determined (sigma {sig[q]:.3g} > value); fix it")
    return out



EO_NAMES = ("X", "Y", "Z", "omega", "phi", "kappa")


def distortion_curve(camera, estimate, r_max_mm: float, n: int = 41) -> dict:
    """The radial distortion dr(r) (µm) from 0 to ``r_max_mm`` and, for a calibrated polynomial,
    its standard deviation from the covariance of k1..k3 (σ² = g C gᵀ, g = (r³, r⁵, r⁷))."""
    from ..imaging.refine import radial_distortion_mm

    r = np.linspace(0.0, r_max_mm, n)
    dr = radial_distortion_mm(camera, r) * 1000.0 if (camera.radial_k is not None
                                                       or camera.radial_radius_mm is not None) else np.zeros(n)
    sigma = np.full(n, np.nan)
    if estimate is not None:
        ks = [i for i, name in enumerate(estimate.names) if name in ("k1", "k2", "k3")]
        if ks:
            g = np.column_stack([r ** (2 * int(estimate.names[i][1]) + 1) for i in ks])
            c = estimate.cov[np.ix_(ks, ks)]
            sigma = np.sqrt(np.maximum(np.einsum("ni,ij,nj->n", g, c, g), 0.0)) * 1000.0
    return {"radius_mm": r.tolist(), "dr_um": np.asarray(dr, float).tolist(), "sigma_um": sigma.tolist()}


def camera_report(project, prob, res, names: list[str]) -> list[dict]:
    """report.json ``cameras``: every camera of the block, its parameters (estimated: value, sigma,
    start, prior; fixed: value), the correlations of the estimated ones among themselves and
    with the exterior orientation, and the radial distortion curve with its uncertainty."""
    from ..imaging.forward import CAMERA_PARAMS, camera_values

    chain = prob.image_model
    if chain is None:
        return []
    est = {e.label: e for e in res.cameras}
    out = []
    for ci, name in enumerate(names):
        e = est.get(name)
        camera = e.camera if e is not None else chain.cameras[ci]
        values = camera_values(camera, CAMERA_PARAMS)
        photos = np.flatnonzero(chain.camera_index == ci)
        obs = np.isin(prob.obs_photo, photos)
        r_max = float(np.max(np.hypot(*prob.obs_xy_mm[obs].T), initial=0.0)) if obs.any() else 0.0
        params = []
        for n, v in zip(CAMERA_PARAMS, values):
            row = {"parameter": n, "value": float(v), "sigma": float("nan"), "estimated": False}
            if e is not None and n in e.names:
                q = e.names.index(n)
                row.update(sigma=float(e.sigma[q]), estimated=True, start=float(e.start[q]),
                           prior_sigma=float(camera_prior(prob, name, n)))
            params.append(row)
        entry = {"camera": name, "calibrated": e is not None, "photos": int(photos.size), "parameters": params,
                 "distortion": distortion_curve(camera, e, r_max)}
        if e is not None:
            entry["correlations"] = {"parameters": list(e.names),
                                     "matrix": np.round(correlation_matrix(e.cov), 4).tolist()}
            ps = res.sigma_photo[photos]
            with np.errstate(invalid="ignore", divide="ignore"):
                r_eo = np.abs(e.photo_cov[photos] / ps[:, :, None] / e.sigma[None, None, :])
            entry["eo_correlations"] = [
                {"parameter": n,
                 **{eo: float(np.nanmax(r_eo[:, a, q], initial=0.0)) for a, eo in enumerate(EO_NAMES)}}
                for q, n in enumerate(e.names)]
        out.append(entry)
    return out


def camera_prior(prob, label: str, name: str) -> float:
    cal = prob.calibration
    b = cal.labels.index(label)
    return float(cal.prior_sigma[b][list(cal.names[b]).index(name)])


def camera_rows(cameras: list[dict]) -> list[dict]:
    """cameras.csv: ``camera,parameter,value,sigma`` (sigma empty for a fixed parameter)."""
    return [{"camera": c["camera"], "parameter": p["parameter"], "value": p["value"], "sigma": p["sigma"]}
            for c in cameras for p in c["parameters"]]
