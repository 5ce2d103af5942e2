"""Robust re-weighting of the image observations (``[adjustment] robust = true``).

Iteratively re-weighted least squares with Huber's weight function (Huber 1981, *Robust
Statistics*, §7.8; as used in geodesy, Koch 1999, *Parameter Estimation and Hypothesis
Testing in Linear Models*, §3.8): an observation whose standardised residual
u = |v| / (σ √r) exceeds k = ``HUBER_K`` (1.5, 95 % efficiency at the normal distribution)
gets the weight k/u, i.e. its σ is multiplied by √(u/k); r is its redundancy number in the
current, weighted, adjustment. The influence of any one observation is bounded, so several
blunders do not hide each other as they can in one-at-a-time data snooping.

At convergence (largest change of a weight below ``WEIGHT_TOLERANCE``), the observations
with u above the critical value of the w-test are the blunders; the block is then solved
once more by plain least squares without them (so that sigma0, the precisions and the
w-tests are the usual ones), followed by data snooping when that is asked for too.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from .problem import BundleOptions, BundleProblem, BundleResult, BundleStart

HUBER_K = 1.5
WEIGHT_TOLERANCE = 1e-2
MAX_ROUNDS = 20


def huber_weight(u: np.ndarray, k: float = HUBER_K) -> np.ndarray:
    """Huber's IRLS weight of a standardised residual: 1 for |u| ≤ k, k/|u| beyond."""
    a = np.abs(np.nan_to_num(u))
    return np.where(a <= k, 1.0, k / np.maximum(a, 1e-300))


def adjust_robust(problem: BundleProblem, start: BundleStart, options: BundleOptions | None = None,
                  progress: Callable[[float, str], None] | None = None,
                  cancel: Callable[[], bool] | None = None) -> BundleResult:
    """Huber re-weighting, then least squares without the observations it found to be blunders."""
    from .solver import adjust

    opt = options if options is not None else BundleOptions()
    measured = problem.image_model is not None  # the bundle observes the measurements (issue 15)
    field = "obs_sigma_measured" if measured else "obs_sigma_mm"
    sigma = np.asarray(getattr(problem, field), dtype=float)
    weight = np.ones(len(sigma))
    ls = replace(opt, reject_blunders=False, covariance=True)
    current = start
    res = None
    for rnd in range(1, MAX_ROUNDS + 1):
        scaled = sigma / (np.sqrt(weight)[:, None] if sigma.ndim == 2 else np.sqrt(weight))
        prob_k = replace(problem, **{field: scaled})
        res = adjust(prob_k, current, ls, progress=None, cancel=cancel)
        u = standardised(res, sigma)
        new = np.where(res.active, huber_weight(u), weight)
        change = float(np.max(np.abs(new - weight), initial=0.0))
        weight = new
        current = BundleStart(res.photo_xyz_m, res.photo_angles_rad,
                              np.where(np.isfinite(res.points_m), res.points_m, start.points_m))
        if progress is not None:
            progress(min(rnd / MAX_ROUNDS, 1.0), f"robust re-weighting round {rnd}: "
                                                 f"{int(np.sum(weight < 1))} observation(s) down-weighted")
        if change < WEIGHT_TOLERANCE:
            break
    assert res is not None  # MAX_ROUNDS >= 1: the loop ran
    crit = res.critical_w
    u = standardised(res, sigma)
    off = np.flatnonzero(res.active & (np.nan_to_num(u) > crit))
    final = adjust(problem, current, opt, progress=progress, cancel=cancel, off=off)
    entries = []
    for o in off:
        w = final.w[o]
        c = int(np.nanargmax(np.abs(w))) if np.isfinite(w).any() else 0
        entries.append({"kind": "image", "photo": problem.photo_ids[problem.obs_photo[o]],
                        "point": problem.point_ids[problem.obs_point[o]], "component": "xy"[c],
                        "w": float(w[c]), "iteration": 0, "separable": True, "largest": True,
                        "method": "robust"})
        final.warnings.append(f"rejected as a blunder by robust re-weighting (Huber, k = {HUBER_K}): photo "
                              f"{entries[-1]['photo']}, point {entries[-1]['point']}, {'xy'[c]} "
                              f"(w = {w[c]:.2f} > {final.critical_w:.2f})")
    final.rejections = entries + final.rejections
    final.snooping = {**final.snooping, "robust": {"method": "Huber IRLS", "k": HUBER_K, "rounds": rnd,
                                                   "down_weighted": int(np.sum(weight < 1)),
                                                   "rejected": len(off)}}
    return final


def standardised(res: BundleResult, sigma: np.ndarray) -> np.ndarray:
    """u = |v| / (σ √r) per observation (the larger of x and y), σ the given a-priori sigma, v and
    σ in the space the bundle observes (the measurements, or the refined mm)."""
    v = res.residual_measured if getattr(res, "residual_measured", None) is not None else res.residual_mm
    s = sigma if sigma.ndim == 2 else sigma[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.clip(res.redundancy_number, 1e-6, 1.0)
        u = np.abs(v) / s / np.sqrt(r)
    return np.nanmax(np.where(np.isfinite(u), u, -np.inf), axis=1)
