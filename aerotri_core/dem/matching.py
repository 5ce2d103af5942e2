"""Dense matching of a rectified pair: disparities with a left–right check and their precision.

In the coordinates of one block (a tile of the left rectified image with its margins, and the
right image's block shifted by the tile's smallest disparity), left pixel (r, c) is right pixel
(r, c − δ), δ in [0, D]. Three steps:

1. **Integer disparities**, on locally contrast-normalised images (``normalise``), by either
   - ``sgm``: OpenCV's semi-global block matching (Hirschmüller 2008, "Stereo processing by
     semiglobal matching and mutual information", IEEE PAMI 30(2); ``cv2.StereoSGBM`` through
     ``measure.matching_backend.stereo_sgbm``), or
   - ``ncc``: coarse-to-fine correlation in numpy: an image pyramid (2 × 2 means) down to
     where the range is at most ``NCC_COARSE_RANGE_PX`` pixels, a full search there by the
     zero-mean normalised cross-correlation of ``NCC_WINDOW_PX``² windows (box sums), then at
     each finer level a search of ±``NCC_REFINE_PX`` about the coarser disparity (median-
     filtered, holes filled from their neighbours), parabola through the peak;
   both run the other way too (the images mirrored), and a disparity is kept where the two
   agree within ``LR_TOLERANCE_PX`` (the left–right consistency check).
2. **Sub-pixel refinement** of every kept disparity by least-squares matching along the
   epipolar line (Grün 1985, "Adaptive least squares correlation", South African Journal of
   Photogrammetry 14(3), restricted to a shift and a linear radiometric model
   f = r0 + r1·g(x − δ)): dense Gauss–Newton steps on ``LSM_WINDOW_PX``² windows (the
   Lucas–Kanade form, Lucas & Kanade 1981), the right image warped by the current disparities
   along its rows (cubic convolution, Keys 1981). The same refinement follows both matchers.
3. **Precision**: the a-posteriori standard deviation of δ = ref + a/r1 from the last step's
   normal equations, σ_δ² = σ0² J (AᵀA)⁻¹ Jᵀ with σ0² = vᵀv / (n − 3) — the precision of
   least-squares matching (Förstner 1982, "On the geometric precision of digital correlation",
   ISPRS Archives 24(3)) —, inflated for the residuals' correlation between neighbouring pixels
   (``variance_inflation``: the images are resampled, so their noise is not independent from pixel
   to pixel), and the interpolation's error, which σ0 cannot show (it is systematic over a window
   and changes with the sub-pixel phase: up to 0.05 px on texture as sharp as the pixel): the shift
   s_int that the difference between the cubic warp and a Lanczos-3 warp (``lanczos_rows``) of the
   window implies, counted for each of the ``CUBIC_RESAMPLINGS`` cubic resamplings between the
   scans and the window (the two rectifications and the warp): σ² = VIF σ_δ² + 3 s_int².
   Disparities that moved more than ``LSM_MAX_MOVE_PX``, correlate below ``MIN_CORRELATION`` or
   whose normal equations are singular are dropped.

Both matchers give the same record (``Disparities``); the tests run both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..measure.matching_backend import Backend, stereo_sgbm

SGM_BLOCK_PX = 7
SGM_UNIQUENESS = 5  # % by which the best cost must beat the second best
NCC_WINDOW_PX = 7
NCC_COARSE_RANGE_PX = 12  # the coarsest level of the numpy pyramid searches at most this many pixels
NCC_REFINE_PX = 2
NCC_MIN_PEAK = 0.3
NCC_MAX_LEVELS = 6
LR_TOLERANCE_PX = 1.0
LSM_WINDOW_PX = 9
LSM_ITERATIONS = 2  # the step is linear about the integer matcher's field: one already converges (tested)
LSM_MAX_MOVE_PX = 1.0
MIN_CORRELATION = 0.5
MIN_WINDOW_SHARE = 0.75  # a window needs this share of valid pixels
LSM_SLAB_ROWS = 256  # the refinement works on slabs of this many rows (its memory)
CUBIC_RESAMPLINGS = 3  # cubic convolutions between the scans and a matched window: both rectifications and the warp
NORMALISE_WINDOW_PX = 31


@dataclass
class Disparities:
    """The left block's disparities: δ (h × w float32, px, NaN where none), their σ (px) and the
    correlation of the matched windows."""

    delta: np.ndarray
    sigma: np.ndarray
    correlation: np.ndarray


# ---------------------------------------------------------------- helpers


def normalise(img: np.ndarray, valid: np.ndarray, window_px: int = NORMALISE_WINDOW_PX) -> np.ndarray:
    """Local contrast normalisation (a Wallis filter: Baltsavias 1991, *Multiphoto geometrically
    constrained matching*, ETH Zürich, §3.2): (g − local mean) / local standard deviation over
    ``window_px``² windows of the valid pixels, mapped to 128 ± 40 per standard deviation (0…255).
    Photos of one ground from different strips differ in brightness and contrast (the sun's
    reflection, film and scanning); the integer matchers compare grey values as they are."""
    w = valid.astype(np.float64)
    g = np.where(valid, img, 0.0).astype(np.float64)
    s = _box(w, window_px)
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = np.where(s > 0, _box(g, window_px) / s, 0.0)
        var = np.where(s > 0, _box(g * g, window_px) / s - mean * mean, 1.0)
        z = np.clip((g - mean) / np.sqrt(np.maximum(var, 1.0)), -3.2, 3.2)
    out = np.clip(128.0 + 40.0 * z, 0.0, 255.0)
    return np.where(valid, out, 128.0).astype(np.float32)


def _fill_invalid(img: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """The image with its invalid pixels set to the mean of the valid ones (no false edges)."""
    out = img.astype(np.float32, copy=True)
    out[~valid] = float(img[valid].mean()) if valid.any() else 0.0
    return out


def _shift_cols(a: np.ndarray, k: int, fill=0.0) -> np.ndarray:
    """b[:, c] = a[:, c − k] (zero / ``fill`` where that is off the array)."""
    out = np.full_like(a, fill)
    w = a.shape[1]
    if k >= 0:
        if k < w:
            out[:, k:] = a[:, :w - k]
    elif -k < w:
        out[:, :w + k] = a[:, -k:]
    return out


def _keys(t: np.ndarray) -> tuple[np.ndarray, ...]:
    """Cubic convolution weights (a = −0.5, Keys 1981) of the neighbours at −1, 0, 1, 2."""
    a = -0.5
    t2, t3 = t * t, t * t * t
    w0 = a * (t3 - 2 * t2 + t)
    w1 = (a + 2) * t3 - (a + 3) * t2 + 1
    w2 = -(a + 2) * t3 + (2 * a + 3) * t2 - a * t
    w3 = -a * (t3 - t2)
    return w0, w1, w2, w3


def lanczos_rows(img: np.ndarray, x: np.ndarray, a: int = 3) -> np.ndarray:
    """``img`` sampled along its rows at column positions ``x`` by Lanczos-``a`` interpolation
    (the windowed sinc, 2a taps, normalised; Duchon 1979, "Lanczos filtering in one and two
    dimensions", J. Applied Meteorology 18): much closer to the ideal interpolator than cubic
    convolution, so the two differ by about cubic convolution's own error."""
    h, w = img.shape
    i0 = np.floor(x).astype(np.int64)
    t = x - i0
    rows = np.arange(h)[:, None] * w
    flat = img.ravel().astype(np.float64)
    out = np.zeros(x.shape)
    total = np.zeros(x.shape)
    for k in range(-a + 1, a + 1):
        dx = t - k
        wk = np.sinc(dx) * np.sinc(dx / a)
        out += wk * flat[rows + np.clip(i0 + k, 0, w - 1)]
        total += wk
    return out / total


def variance_inflation(residuals: np.ndarray) -> float:
    """The factor by which correlated residuals inflate the variance of a least-squares estimate
    over a window, against independent ones: (1 + ρx)/(1 − ρx) · (1 + ρy)/(1 − ρy) with ρ the
    residuals' lag-one correlation along the rows and the columns (NaN: not used), each in
    [0, 0.9] — the variance of a mean of a first-order autoregressive sequence for a window much
    longer than its correlation (Bartlett 1946, "On the theoretical specification and sampling
    properties of autocorrelated time-series", JRSS Suppl. 8(1); the effective number of
    observations n (1 − ρ)/(1 + ρ))."""
    factor = 1.0
    v = np.asarray(residuals, float)
    for p, q in ((v[:, :-1], v[:, 1:]), (v[:-1, :], v[1:, :])):
        both = np.isfinite(p) & np.isfinite(q)
        if both.sum() < 100:
            continue
        a, b = p[both] - p[both].mean(), q[both] - q[both].mean()
        den = math.sqrt(float((a * a).sum() * (b * b).sum()))
        rho = min(max(float((a * b).sum()) / den, 0.0), 0.9) if den > 0 else 0.0
        factor *= (1 + rho) / (1 - rho)
    return factor


def warp_rows(img: np.ndarray, valid: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``img`` sampled along its rows at column positions ``x`` (index units, h × w), cubic; and
    whether the nearest pixel there is valid and on the image."""
    h, w = img.shape
    i0 = np.floor(x)
    t = (x - i0).astype(np.float32)
    i0 = i0.astype(np.int64)
    rows = np.arange(h)[:, None] * w
    flat = img.ravel()
    out = np.zeros(x.shape, np.float32)
    for k, wk in zip(range(-1, 3), _keys(t)):
        out += wk * flat[rows + np.clip(i0 + k, 0, w - 1)]
    near = np.clip(np.rint(x).astype(np.int64), 0, w - 1)
    ok = (x >= 0) & (x <= w - 1) & valid.ravel()[rows + near]
    return out, ok


def _box(a: np.ndarray, size: int) -> np.ndarray:
    return ndimage.uniform_filter(a, size, mode="constant")


def _zncc(f: np.ndarray, g: np.ndarray, mf: np.ndarray, vf: np.ndarray, size: int) -> np.ndarray:
    mg = _box(g, size)
    vg = _box(g * g, size) - mg * mg
    c = _box(f * g, size) - mf * mg
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where((vf > 1e-6) & (vg > 1e-6), c / np.sqrt(vf * vg), -1.0)


def _window_share(valid: np.ndarray, size: int) -> np.ndarray:
    return _box(valid.astype(np.float32), size)


# ---------------------------------------------------------------- numpy coarse-to-fine correlation


def _down(img: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    h, w = img.shape[0] // 2 * 2, img.shape[1] // 2 * 2
    if h == 0 or w == 0:
        return img, valid
    a = img[:h, :w].reshape(h // 2, 2, w // 2, 2)
    v = valid[:h, :w].reshape(h // 2, 2, w // 2, 2)
    n = v.sum(axis=(1, 3))
    s = (a * v).sum(axis=(1, 3))
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(n > 0, s / np.maximum(n, 1), 0.0).astype(np.float32)
    return out, n >= 3


def _nearest_fill(d: np.ndarray) -> np.ndarray:
    bad = ~np.isfinite(d)
    if not bad.any():
        return d
    if bad.all():
        return np.zeros_like(d)
    idx = ndimage.distance_transform_edt(bad, return_distances=False, return_indices=True)
    return d[tuple(idx)]


def _search(left: np.ndarray, right: np.ndarray, prior: np.ndarray | None, lo: int, hi: int,
            size: int) -> tuple[np.ndarray, np.ndarray]:
    """Best δ (integer + parabola) and its NCC: candidates lo…hi (prior None) or prior + lo…hi."""
    f = left
    mf = _box(f, size)
    vf = _box(f * f, size) - mf * mf
    best = np.full(f.shape, -2.0, np.float32)
    arg = np.zeros(f.shape, np.int32)
    scores = []
    cols = np.arange(f.shape[1])[None, :]
    for k in range(lo, hi + 1):
        if prior is None:
            g = _shift_cols(right, k, fill=float(right.mean()))
        else:
            src = np.clip(cols - (prior + k), 0, f.shape[1] - 1)
            g = np.take_along_axis(right, src, axis=1)
        s = _zncc(f, g, mf, vf, size).astype(np.float32)
        scores.append(s)
        better = s > best
        best = np.where(better, s, best)
        arg = np.where(better, k - lo, arg)
    stack = np.stack(scores)
    n = len(scores)
    ia = np.clip(arg - 1, 0, n - 1)
    ib = np.clip(arg + 1, 0, n - 1)
    a = np.take_along_axis(stack, ia[None], 0)[0]
    b = np.take_along_axis(stack, ib[None], 0)[0]
    den = a - 2 * best + b
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where((arg > 0) & (arg < n - 1) & (den < 0), 0.5 * (a - b) / den, 0.0)
    delta = (arg + lo).astype(np.float32) + np.clip(frac, -0.5, 0.5)
    if prior is not None:
        delta += prior
    return delta, best


def ncc_disparity(left: np.ndarray, right: np.ndarray, valid_l: np.ndarray, valid_r: np.ndarray,
                  max_disparity: int, window_px: int = NCC_WINDOW_PX) -> np.ndarray:
    """Coarse-to-fine correlation: δ in [0, max_disparity] for every left pixel (NaN where none)."""
    pyr = [(_fill_invalid(left, valid_l), valid_l, _fill_invalid(right, valid_r), valid_r)]
    levels = 0
    while max_disparity / 2 ** levels > NCC_COARSE_RANGE_PX and levels < NCC_MAX_LEVELS \
            and min(pyr[-1][0].shape) >= 4 * window_px:
        lf, lv, rf, rv = pyr[-1]
        lf2, lv2 = _down(lf, lv)
        rf2, rv2 = _down(rf, rv)
        pyr.append((lf2, lv2, rf2, rv2))
        levels += 1
    delta = None
    for lvl in range(levels, -1, -1):
        lf, lv, rf, rv = pyr[lvl]
        top = int(np.ceil(max_disparity / 2 ** lvl))
        if delta is None:
            d, peak = _search(lf, rf, None, 0, top, window_px)
        else:
            prior = np.zeros(lf.shape, np.float32)
            up = np.repeat(np.repeat(delta * 2.0, 2, axis=0), 2, axis=1)
            h, w = min(up.shape[0], lf.shape[0]), min(up.shape[1], lf.shape[1])
            prior[:h, :w] = up[:h, :w]
            if h < lf.shape[0]:
                prior[h:, :] = prior[h - 1:h, :]
            if w < lf.shape[1]:
                prior[:, w:] = prior[:, w - 1:w]
            p_int = np.clip(np.rint(prior), 0, top).astype(np.int64)
            d, peak = _search(lf, rf, p_int, -NCC_REFINE_PX, NCC_REFINE_PX, window_px)
        d = np.where((peak >= NCC_MIN_PEAK) & lv, d, np.nan).astype(np.float32)
        if lvl > 0:  # the prior for the next level: outliers out, holes filled from their neighbours
            d = ndimage.median_filter(_nearest_fill(d), size=5)
        delta = d
    assert delta is not None
    share = _window_share(valid_l, window_px)
    return np.where(share >= MIN_WINDOW_SHARE, np.clip(delta, 0, max_disparity), np.nan).astype(np.float32)


# ---------------------------------------------------------------- the checks and the refinement


def left_right_check(d_left: np.ndarray, d_right: np.ndarray, tolerance_px: float = LR_TOLERANCE_PX) -> np.ndarray:
    """Where the left disparities agree with the right image's (right pixel c − δ has δ too)."""
    h, w = d_left.shape
    cols = np.arange(w)[None, :] - np.nan_to_num(d_left, nan=-1e9)
    c = np.clip(np.rint(cols).astype(np.int64), 0, w - 1)
    back = np.take_along_axis(d_right, c, axis=1)
    with np.errstate(invalid="ignore"):
        return np.isfinite(d_left) & (cols >= 0) & (np.abs(back - d_left) <= tolerance_px)


def refine_lsm(left: np.ndarray, right: np.ndarray, valid_l: np.ndarray, valid_r: np.ndarray, delta: np.ndarray,
               window_px: int = LSM_WINDOW_PX, iterations: int = LSM_ITERATIONS) -> Disparities:
    """Least-squares matching along the rows (shift, offset and gain per window) from ``delta``."""
    f = left.astype(np.float64)
    grad = np.zeros_like(right, dtype=np.float32)
    grad[:, 1:-1] = 0.5 * (right[:, 2:] - right[:, :-2])
    cols = np.arange(f.shape[1], dtype=np.float64)[None, :]
    have = np.isfinite(delta)
    start = np.where(have, delta, 0.0).astype(np.float64)
    ref = float(np.median(start[have])) if have.any() else 0.0  # an offset for the numbers' sake
    d = start.copy()
    n_win = float(window_px * window_px)
    sigma = corr = None
    keep = np.zeros(f.shape, bool)
    for it in range(iterations + 1):
        g, ok = warp_rows(right, valid_r, cols - d)
        gx, _ok = warp_rows(grad, valid_r, cols - d)
        g, gx = g.astype(np.float64), gx.astype(np.float64)
        # g(q − δ_p) ≈ g(q − d(q)) − (δ_p − d(q)) g'(q − d(q)): with h = g + (d − ref)·g' the window's
        # model is f = r0 + r1·h − a·g', a = r1·(δ_p − ref) — linear in (r0, r1, a), box sums only
        h = g + (d - ref) * gx
        w = (valid_l & ok & have).astype(np.float64)
        s = _box(w, window_px)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(s > 0, 1.0 / s, 0.0)

        def mean(a, w=w, inv=inv):
            return _box(w * a, window_px) * inv

        mf, mh, mx = mean(f), mean(h), mean(gx)
        vf = mean(f * f) - mf * mf
        vh = mean(h * h) - mh * mh
        vx = mean(gx * gx) - mx * mx
        cfh = mean(f * h) - mf * mh
        cfx = mean(f * gx) - mf * mx
        chx = mean(h * gx) - mh * mx
        det = vh * vx - chx * chx
        with np.errstate(divide="ignore", invalid="ignore"):
            r1 = (vx * cfh - chx * cfx) / det
            a = (chx * cfh - vh * cfx) / det
            new = ref + a / r1
        good = np.isfinite(new) & (det > 1e-9) & (r1 > 0) & (np.abs(new - d) < 2.0)
        if it == iterations:  # the precision at the final disparities
            n = s * n_win
            with np.errstate(divide="ignore", invalid="ignore"):
                res = np.maximum(vf - r1 * cfh + a * cfx, 0.0)
                s0sq = res * n / np.maximum(n - 3.0, 1.0)
                # δ_p = ref + a/r1: its variance from Cov(r1, a) = σ0²/n · [[vx, chx], [chx, vh]] / det,
                # var(δ) = σ0² var(h − e·g') / (n det r1²) with e = a/r1 — the image at δ_p, whatever ref
                e = a / r1
                sigma = np.sqrt(s0sq / n * np.maximum(vh - 2 * e * chx + e * e * vx, 0.0) / det) / np.abs(r1)
                mg = mean(g)
                corr = (mean(f * g) - mf * mg) / np.sqrt(vf * (mean(g * g) - mg * mg))  # of the warped windows
                # the residuals of neighbouring pixels are correlated (the images are resampled): the
                # variance of a window's shift grows by the factor of their lag-one correlations
                r0 = mf - r1 * mh + a * mx
                resid = np.where((w > 0) & good, f - r0 - r1 * h + a * gx, np.nan)
                sigma = sigma * math.sqrt(variance_inflation(resid))
                # the interpolation's own error: the shift that the difference between cubic convolution
                # and Lanczos-3 resampling of the window implies, once per cubic resampling on the way
                dg = g - lanczos_rows(right, cols - d)
                s_int = (mean(dg * gx) - mean(dg) * mx) / vx
                sigma = np.sqrt(sigma * sigma + CUBIC_RESAMPLINGS * s_int * s_int)
            keep = good & (s >= MIN_WINDOW_SHARE) & (np.abs(d - start) <= LSM_MAX_MOVE_PX) & \
                np.isfinite(sigma) & (corr >= MIN_CORRELATION)
            d = np.where(good, new, d)
            break
        d = np.where(good, new, d)
    assert sigma is not None and corr is not None
    keep &= have
    nan = np.float32(np.nan)
    return Disparities(np.where(keep, d, nan).astype(np.float32), np.where(keep, sigma, nan).astype(np.float32),
                       np.where(keep, corr, nan).astype(np.float32))


def erode(valid: np.ndarray, radius_px: int) -> np.ndarray:
    """``valid`` less a rim of ``radius_px`` (so that a window around a kept pixel is all valid)."""
    if radius_px <= 0:
        return valid
    return ndimage.binary_erosion(valid, np.ones((2 * radius_px + 1, 2 * radius_px + 1), bool), border_value=0)


def match_pair(left: np.ndarray, right: np.ndarray, valid_l: np.ndarray, valid_r: np.ndarray, max_disparity: int,
               method: str, backend: Backend) -> Disparities:
    """δ for every left pixel of a block (NaN where none): integer matching both ways, the
    left–right check, the least-squares refinement and its precision."""
    lf, rf = _fill_invalid(left, valid_l), _fill_invalid(right, valid_r)
    ln, rn = normalise(left, valid_l), normalise(right, valid_r)
    d_l = d_r = None
    if method == "sgm":
        n16 = int(np.ceil((max_disparity + 1) / 16.0)) * 16
        d_l = stereo_sgbm(backend, ln, rn, n16, SGM_BLOCK_PX, SGM_UNIQUENESS)
        if d_l is not None:
            d_r = stereo_sgbm(backend, rn[:, ::-1], ln[:, ::-1], n16, SGM_BLOCK_PX, SGM_UNIQUENESS)
            assert d_r is not None
            d_r = d_r[:, ::-1]
    if d_l is None or d_r is None:
        d_l = ncc_disparity(ln, rn, valid_l, valid_r, max_disparity)
        d_r = ncc_disparity(rn[:, ::-1], ln[:, ::-1], valid_r[:, ::-1], valid_l[:, ::-1], max_disparity)[:, ::-1]
    with np.errstate(invalid="ignore"):
        d_l = np.where((d_l >= 0) & (d_l <= max_disparity), d_l, np.nan)
    ok = left_right_check(d_l, d_r) & erode(valid_l, SGM_BLOCK_PX // 2 + 1)
    start = np.where(ok, d_l, np.nan).astype(np.float32)
    return refine_by_slabs(lf, rf, valid_l, valid_r, start)


def refine_by_slabs(left: np.ndarray, right: np.ndarray, valid_l: np.ndarray, valid_r: np.ndarray,
                    delta: np.ndarray, rows: int = LSM_SLAB_ROWS) -> Disparities:
    """``refine_lsm`` on slabs of ``rows`` rows (with the window's margin above and below): the same
    result as on the whole block — every step is row by row but for the windows' box sums —, with
    the memory of a slab."""
    h = left.shape[0]
    if h <= rows:
        return refine_lsm(left, right, valid_l, valid_r, delta)
    m = LSM_WINDOW_PX // 2 + 1
    parts = []
    for r0 in range(0, h, rows):
        a, b = max(0, r0 - m), min(h, r0 + rows + m)
        res = refine_lsm(left[a:b], right[a:b], valid_l[a:b], valid_r[a:b], delta[a:b])
        keep = slice(r0 - a, r0 - a + min(rows, h - r0))
        parts.append((res.delta[keep], res.sigma[keep], res.correlation[keep]))
    return Disparities(*(np.vstack([p[k] for p in parts]) for k in range(3)))
