"""Model coordinates: the midpoint of the shortest segment between two rays (eqs. 11–15)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SolutionError


@dataclass
class Intersection:
    xyz: np.ndarray  # (N, 3) midpoints, from O' (eq. 15's ½(λp' + μp'' + b))
    gap: np.ndarray  # (N, 3) the shortest segment b + μp'' − λp' (eq. 11)
    lam: np.ndarray  # (N,) λ
    mu: np.ndarray  # (N,) μ


def midpoints(b: np.ndarray, p_left: np.ndarray, p_right: np.ndarray, label: str = "model") -> Intersection:
    """Solve eqs. 14–15 for λ, μ of every point, N×3 ray vectors from O' and O'' = O' + b.

    :param b: the base, (3,) for all rays, or (N, 3) one per ray (rays of many models at once).
    :raises SolutionError: naming ``label`` if rays are parallel (no intersection).
    """
    inter, parallel = intersect_rays(b, p_left, p_right)
    if parallel.any():
        raise parallel_error(label, int(parallel.sum()))
    return inter


def parallel_error(label: str, n_parallel: int) -> SolutionError:
    return SolutionError(f"{label}: {n_parallel} ray pair(s) are parallel; no intersection")


def intersect_rays(b: np.ndarray, p_left: np.ndarray, p_right: np.ndarray) -> tuple[Intersection, np.ndarray]:
    """``midpoints`` without the check: the intersection and the mask (N,) of parallel ray pairs
    (their λ, μ and midpoints are not finite)."""
    a11 = np.einsum("ij,ij->i", p_left, p_left)  # p'·p'
    a12 = np.einsum("ij,ij->i", p_right, p_left)  # p''·p'
    a22 = np.einsum("ij,ij->i", p_right, p_right)  # p''·p''
    if np.ndim(b) == 1:
        r1 = p_left @ b  # b·p'
        r2 = p_right @ b  # b·p''
    else:
        r1 = np.einsum("ij,ij->i", p_left, b)
        r2 = np.einsum("ij,ij->i", p_right, b)
    # eq. 14: λ p'·p' − μ p''·p' = b·p';  eq. 15: λ p'·p'' − μ p''·p'' = b·p''
    det = -a11 * a22 + a12 * a12
    parallel = np.abs(det) <= 1e-12 * a11 * a22
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (-r1 * a22 + a12 * r2) / det
        mu = (a11 * r2 - a12 * r1) / det
    gap = b + mu[:, None] * p_right - lam[:, None] * p_left  # eq. 11
    xyz = 0.5 * (lam[:, None] * p_left + mu[:, None] * p_right + b)
    return Intersection(xyz, gap, lam, mu), parallel
