"""Plane transformations between two images of the ground, and RANSAC over them.

Points are N×2 arrays of (E, N) metres (or pixels); a transformation maps ``src`` to ``dst``:

* **similarity** (4 parameters): dst = s·R(θ)·src + t — the coarse alignment of an orthophoto;
* **affine** (6 parameters): dst = A·src + t — the per-photo "low-order transformation"
  between an orthophoto of the current solution and the reference, whose outliers are matches
  on changed ground (or false matches).

``ransac(src, dst, kind, threshold)`` is RANSAC (Fischler & Bolles 1981, "Random sample
consensus", CACM 24(6)) on minimal samples (2 points for a similarity, 3 for an affine), the
adaptive number of trials for a confidence of 0.999, the best consensus refitted by least
squares and its inliers re-selected until they do not change. Seeded: runs repeat.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KINDS = {"similarity": 2, "affine": 3}
CONFIDENCE = 0.999
MAX_TRIALS = 2000


@dataclass(frozen=True)
class Plane:
    """dst = A · src + t (A 2×2, t (2,))."""

    a: np.ndarray
    t: np.ndarray

    def apply(self, xy: np.ndarray) -> np.ndarray:
        return np.asarray(xy, float).reshape(-1, 2) @ self.a.T + self.t

    def inverse(self) -> Plane:
        ai = np.linalg.inv(self.a)
        return Plane(ai, -ai @ self.t)

    @classmethod
    def identity(cls) -> Plane:
        return cls(np.eye(2), np.zeros(2))

    @classmethod
    def rotation_about(cls, centre: np.ndarray, theta_rad: float, shift: np.ndarray) -> Plane:
        """dst = c + R(θ)(src − c) + shift (θ counter-clockwise, E east and N north)."""
        c, s = np.cos(theta_rad), np.sin(theta_rad)
        r = np.array([[c, -s], [s, c]])
        centre = np.asarray(centre, float)
        return cls(r, centre - r @ centre + np.asarray(shift, float))

    def rotation_deg(self) -> float:
        return float(np.degrees(np.arctan2(self.a[1, 0] - self.a[0, 1], self.a[0, 0] + self.a[1, 1])))

    def scale(self) -> float:
        return float(np.sqrt(abs(np.linalg.det(self.a))))


def fit(src: np.ndarray, dst: np.ndarray, kind: str) -> Plane | None:
    """The least-squares transformation of ``kind`` (None when the points do not determine it)."""
    src, dst = np.asarray(src, float), np.asarray(dst, float)
    if len(src) < KINDS[kind]:
        return None
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    u, v = src - cs, dst - cd
    if kind == "similarity":
        den = float((u * u).sum())
        if den <= 0:
            return None
        a = float((u * v).sum()) / den
        b = float((u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]).sum()) / den
        m = np.array([[a, -b], [b, a]])
    else:
        g = u.T @ u
        if abs(np.linalg.det(g)) < 1e-12 * max(float(np.trace(g)), 1e-300) ** 2:
            return None
        m = np.linalg.solve(g, u.T @ v).T
    return Plane(m, cd - m @ cs)


def residuals(plane: Plane, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    return np.hypot(*(plane.apply(src) - np.asarray(dst, float)).T)


def ransac(src: np.ndarray, dst: np.ndarray, kind: str, threshold: float,
           seed: int = 0) -> tuple[Plane | None, np.ndarray]:
    """(the transformation of the largest consensus, its inlier mask); (None, all False) when
    there are fewer than twice the minimal sample's points or no sample fits."""
    src, dst = np.asarray(src, float), np.asarray(dst, float)
    n, k = len(src), KINDS[kind]
    none = np.zeros(n, bool)
    if n < 2 * k:
        return None, none
    rng = np.random.default_rng(seed)
    best = none
    trials, t = MAX_TRIALS, 0
    while t < trials:
        t += 1
        idx = rng.choice(n, k, replace=False)
        model = fit(src[idx], dst[idx], kind)
        if model is None:
            continue
        inl = residuals(model, src, dst) < threshold
        if inl.sum() > best.sum():
            best = inl
            w = best.sum() / n
            den = np.log(max(1e-12, 1.0 - w**k))
            trials = min(MAX_TRIALS, int(np.ceil(np.log(1 - CONFIDENCE) / den)) if den < 0 else 1)
    if best.sum() < k + 1:
        return None, none
    model = None
    for _ in range(10):  # refit on the consensus, re-select, until it stays
        model = fit(src[best], dst[best], kind)
        if model is None:
            return None, none
        new = residuals(model, src, dst) < threshold
        if new.sum() < k + 1 or np.array_equal(new, best):
            break
        best = new
    return model, best
