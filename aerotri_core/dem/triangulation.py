"""Forward intersection of matched rectified pixels, with the standard deviation of each height.

In the rectified frame both rays of a match lie in one epipolar plane (they have the same row
by construction), so their intersection is exact (the normal case; Kraus, *Photogrammetry*
vol. 1, §4.4, the parallax equation): with the left image point (x_L, y) in mm, the parallax
P = x_L − x_R = Δ + d·p (``epipolar.Rectification``) and the base B,

    depth Z = f·B / P,   the point  C_L + R_rectᵀ (x_L·B/P, y·B/P, −f·B/P)

in the local frame, then E, N, H in the project CRS (``LocalFrame.crs_from_local``). The
point is proportional to 1/P, so a disparity error σ_d (px) moves it along its left ray by
σ_X = |X − C_L| · p·σ_d / P; its height by the vertical component of that,

    σ_H = |(R_rectᵀ q)_z| · p · σ_d / P      (q = the point in the rectified frame).
"""

from __future__ import annotations

import numpy as np

from ..geometry.frames import LocalFrame
from .epipolar import Rectification

FAST_MIN_POINTS = 20000  # below: every point through the exact transformation
FAST_SAMPLES = 7  # per axis of the box of the points: the exact transformation on 7³ points …
FAST_TOLERANCE_M = 1e-4  # … fitted by quadratics, used when they reproduce 7³ other points this well


def _quadratic_terms(x: np.ndarray) -> np.ndarray:
    a, b, c = x[:, 0], x[:, 1], x[:, 2]
    return np.column_stack([np.ones(len(x)), a, b, c, a * a, b * b, c * c, a * b, a * c, b * c])


def crs_from_local_fast(frame: LocalFrame, local: np.ndarray) -> np.ndarray:
    """``frame.crs_from_local`` for many points in a small box (one matching tile): the exact
    transformation on a 7³ lattice over the box, a quadratic in local x, y, z fitted to it per
    coordinate, checked on the lattice's cell centres (another 6³ points, exact) to
    ``FAST_TOLERANCE_M``, else the exact transformation for every point. Over a box of a few
    kilometres the projection and the earth's curvature are smooth to far better than that."""
    n = len(local)
    if n < FAST_MIN_POINTS or frame.is_local:
        return frame.crs_from_local(local)
    lo, hi = local.min(axis=0), local.max(axis=0)
    span = np.maximum(hi - lo, 1e-3)
    centre = 0.5 * (lo + hi)
    t = np.linspace(-0.5, 0.5, FAST_SAMPLES)
    grid = np.stack(np.meshgrid(t, t, t, indexing="ij"), -1).reshape(-1, 3)
    tc = 0.5 * (t[1:] + t[:-1])
    check = np.stack(np.meshgrid(tc, tc, tc, indexing="ij"), -1).reshape(-1, 3)
    fit_at = centre + grid * span
    exact = frame.crs_from_local(fit_at)
    base = exact.mean(axis=0)
    coef = np.linalg.lstsq(_quadratic_terms(grid), exact - base, rcond=None)[0]
    test = frame.crs_from_local(centre + check * span)
    if np.abs(_quadratic_terms(check) @ coef + base - test).max() > FAST_TOLERANCE_M:
        return frame.crs_from_local(local)
    return _quadratic_terms((local - centre) / span) @ coef + base


def intersect(rect: Rectification, frame: LocalFrame, u: np.ndarray, v: np.ndarray, disparity_px: np.ndarray,
              sigma_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ground points (N×3: E, N, H in the project CRS) and σ_H (N, m) of left pixel positions
    (u, v: continuous, centres at i + 0.5) matched with disparities (px at the rectification's
    resolution) of precision σ (px). Points behind the cameras (P ≤ 0) are NaN."""
    x_l, y = rect.xy_mm(u, v)
    par = rect.shift_mm + np.asarray(disparity_px, float) * rect.pixel_mm  # P = Δ + d·p
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(par > 0, rect.base_m / par, np.nan)
    q = np.column_stack([x_l * k, y * k, -rect.focal_mm * k])  # the point in the rectified frame, m
    offset = q @ rect.r_rect  # R_rectᵀ q, rows
    local = np.asarray(rect.left.oriented.centre_local, float) + offset
    enh = np.full((len(q), 3), np.nan)
    ok = np.isfinite(local).all(axis=1)
    if ok.any():
        enh[ok] = crs_from_local_fast(frame, local[ok])
    with np.errstate(invalid="ignore"):
        sigma_h = np.abs(offset[:, 2]) * rect.pixel_mm * np.asarray(sigma_px, float) / par
    return enh, np.where(ok, sigma_h, np.nan)
