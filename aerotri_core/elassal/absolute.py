"""Absolute orientation: the 3D orthogonal (7-parameter) transformation, eqs. 16–23.

    P = λ Aᵀ p + P₀            (eq. 16, with our convention: A is R_strip_from_local)

The paper eliminates P₀ by differencing against point 1 (eq. 17) and solves λ, κ, φ, ω
(eqs. 18–21), then P₀ (eq. 22; printed there as λAp₁ − P₁, a sign slip for P₁ − λAp₁).
That works for full control only. As the paper notes, the solution also holds when some
points are given in U, V only and others in W only: we keep eq. 18's linearisation and
carry P₀ among the unknowns, so each given coordinate of each point is one observation
equation. Start values: λ and κ from a 2D similarity of the points given in U, V; φ = ω = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SolutionError
from ..geometry import rotation

EPSILON_RAD = 1e-12
MAX_ITERATIONS = 50


@dataclass
class Similarity:
    """local = scale · Aᵀ · strip + shift; A = rotation.matrix(*angles_rad)."""

    scale: float
    angles_rad: np.ndarray  # omega, phi, kappa
    shift: np.ndarray  # P₀
    iterations: int = 0

    @property
    def a(self) -> np.ndarray:
        return rotation.matrix(*self.angles_rad)

    def apply(self, p: np.ndarray) -> np.ndarray:
        """Strip → local (eq. 16), N×3."""
        return self.scale * (p @ self.a) + self.shift

    def rotate(self, r_image_from_strip: np.ndarray) -> np.ndarray:
        """R_image_from_local of a camera, from its R_image_from_strip: R · A."""
        return r_image_from_strip @ self.a


@dataclass
class AbsoluteOrientation:
    transform: Similarity
    residual_m: np.ndarray  # (K, 3) given − computed, NaN where not given
    mse_m: float  # eq. 23, generalised to n_obs − 7 degrees of freedom
    n_points: int
    n_observations: int


def similarity_2d(src_xy: np.ndarray, dst_xy: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Least-squares dst = s R(κ) src + t in 2D (start values of λ and κ); returns s, κ, t."""
    zs = src_xy[:, 0] + 1j * src_xy[:, 1]
    zd = dst_xy[:, 0] + 1j * dst_xy[:, 1]
    ms, md = zs.mean(), zd.mean()
    a = np.vdot(zs - ms, zd - md) / np.vdot(zs - ms, zs - ms)
    t = md - a * ms
    return float(abs(a)), float(np.angle(a)), np.array([t.real, t.imag])


def orient(strip_xyz: np.ndarray, ground_xyz: np.ndarray, sigma_m: np.ndarray | None = None,
           label: str = "strip") -> AbsoluteOrientation:
    """Solve eq. 16 for λ, A, P₀ from control: strip (K×3) ↔ ground (K×3, NaN where not given).

    :param sigma_m: K×3 standard deviations (unequal weights); None for equal weights.
    """
    given = np.isfinite(ground_xyz)
    xy_pts = np.flatnonzero(given[:, 0] & given[:, 1])
    z_pts = np.flatnonzero(given[:, 2])
    n_obs = int(given.sum())
    if len(xy_pts) < 2 or len(z_pts) < 3 or n_obs < 7:
        raise SolutionError(
            f"{label}: too little control for absolute orientation: {len(xy_pts)} point(s) with E, N "
            f"and {len(z_pts)} with H; at least 2 with E, N and 3 with H are needed"
        )
    if _collinear(strip_xyz[z_pts, :2]):
        raise SolutionError(f"{label}: the height control points are collinear; the strip's roll is undetermined")
    w = np.ones_like(ground_xyz) if sigma_m is None else 1.0 / np.where(given, sigma_m, 1.0) ** 2
    s0, k0, t_xy = similarity_2d(strip_xyz[xy_pts, :2], ground_xyz[xy_pts, :2])
    shift = np.r_[t_xy, np.mean(ground_xyz[z_pts, 2] - s0 * strip_xyz[z_pts, 2])]
    x = np.r_[s0, 0.0, 0.0, k0, shift]  # λ, ω, φ, κ, U₀, V₀, W₀
    rows, cols = np.nonzero(given)
    obs = ground_xyz[rows, cols]
    wv = w[rows, cols]
    for iteration in range(1, MAX_ITERATIONS + 1):
        lam, ang, p0 = x[0], x[1:4], x[4:7]
        a = rotation.matrix(*ang)
        d_om, d_ph, d_ka = rotation.derivatives(*ang)
        ap = strip_xyz @ a  # rows of Aᵀ p
        computed = lam * ap + p0
        jac = np.zeros((len(obs), 7))  # eq. 18 (with the P₀ columns)
        jac[:, 0] = ap[rows, cols]
        jac[:, 1] = lam * (strip_xyz @ d_om)[rows, cols]
        jac[:, 2] = lam * (strip_xyz @ d_ph)[rows, cols]
        jac[:, 3] = lam * (strip_xyz @ d_ka)[rows, cols]
        jac[np.arange(len(obs)), 4 + cols] = 1.0
        resid = obs - computed[rows, cols]  # L of eq. 19
        n_mat = jac.T @ (wv[:, None] * jac)
        if not np.isfinite(n_mat).all() or np.linalg.cond(n_mat) > 1e14:
            raise SolutionError(f"{label}: absolute orientation is singular; the control does not fix the strip")
        delta = np.linalg.solve(n_mat, jac.T @ (wv * resid))  # eq. 21, weighted
        x += delta
        if np.abs(delta[1:4]).max() < EPSILON_RAD:
            break
    else:
        raise SolutionError(
            f"{label}: absolute orientation did not converge; last correction {np.abs(delta[1:4]).max():.1e} rad"
        )
    tr = Similarity(float(x[0]), x[1:4].copy(), x[4:7].copy(), iteration)
    res = np.where(given, ground_xyz - tr.apply(strip_xyz), np.nan)
    mse = float(np.sqrt(np.nansum(res**2) / (n_obs - 7))) if n_obs > 7 else float("nan")  # eq. 23
    return AbsoluteOrientation(tr, res, mse, len(ground_xyz), n_obs)


def _collinear(xy: np.ndarray) -> bool:
    c = xy - xy.mean(axis=0)
    s = np.linalg.svd(c, compute_uv=False)
    return len(s) < 2 or s[1] < 1e-3 * max(s[0], 1e-30)
