"""Analytical relative orientation of a dependent pair by the coplanarity condition (eqs. 1–10).

The left camera's rotation A' and b_x are held; κ'', φ'', ω'' of the right camera and the
base components b_y, b_z are solved by iterated least squares (eqs. 5–6) until every
angular correction is below ε. Vectors are in model axes: with our rotation convention
(docs/CONVENTIONS.md) the model vector of an image vector q = (x, y, −f) is Aᵀ q; the
paper's eq. 9 writes A q for the same thing with the transposed matrix.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SolutionError
from ..geometry import rotation

EPSILON_RAD = 1e-10  # ε of the paper: corrections to κ'', φ'', ω'' below this stop the iteration
MAX_ITERATIONS = 30
COLLINEAR_FRACTION = 0.02  # points spread across their line by less than this part of f: no model


@dataclass
class RelativeOrientation:
    """The right camera relative to the model frame: rotation A'' (R_image_from_model) and base."""

    angles_rad: np.ndarray  # omega'', phi'', kappa''
    b: np.ndarray  # (b_x, b_y, b_z), b_x as held
    iterations: int
    rms_f: float  # RMS of the coplanarity residuals F after convergence (mm² · base)
    corrections: list[float]  # largest |angular correction| per iteration

    @property
    def a_right(self) -> np.ndarray:
        return rotation.matrix(*self.angles_rad)


def image_vectors(xy_mm: np.ndarray, focal_length_mm: float) -> np.ndarray:
    """q = (x, y, −f) for each point (N×3): diapositive sign of f (the paper's 'negative')."""
    return np.column_stack([xy_mm, np.full(len(xy_mm), -focal_length_mm)])


def _cross(b: np.ndarray, p: np.ndarray) -> np.ndarray:
    """b × p for one vector b and rows p (N×3): ``np.cross``'s arithmetic without its overhead."""
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    return np.column_stack([b[1] * z - b[2] * y, b[2] * x - b[0] * z, b[0] * y - b[1] * x])


def coplanarity(b: np.ndarray, p_left: np.ndarray, p_right: np.ndarray) -> np.ndarray:
    """F_i of eq. 3 for each point: X'' D¹ + Y'' D² + Z'' D³ with D = b × p' (eq. 2 expanded)."""
    d = _cross(b, p_left)  # (D¹, D², D³) of the paper
    return np.einsum("ij,ij->i", p_right, d)


def design(b, p_left, q_right, angles_right) -> tuple[np.ndarray, np.ndarray]:
    """The rows of B (eq. 5) and L = −F₀ (eq. 10.6) for every point.

    Columns: ∂F/∂κ'', ∂F/∂φ'', ∂F/∂ω'', ∂F/∂b_y, ∂F/∂b_z (eqs. 10.1–10.5).
    """
    a2 = rotation.matrix(*angles_right)
    d_om, d_ph, d_ka = rotation.derivatives(*angles_right)  # eqs. 8.2–8.4
    p_right = q_right @ a2  # eq. 9.2: rows of (A''ᵀ q'')ᵀ = q''ᵀ A''
    d = _cross(b, p_left)  # D¹, D², D³
    dk, dp, do = q_right @ d_ka, q_right @ d_ph, q_right @ d_om  # eqs. 9.3–9.5 (transposed)
    xl, yl, zl = p_left.T
    xr, yr, zr = p_right.T
    bmat = np.column_stack([
        np.einsum("ij,ij->i", dk, d),  # eq. 10.1
        np.einsum("ij,ij->i", dp, d),  # eq. 10.2
        np.einsum("ij,ij->i", do, d),  # eq. 10.3
        xr * zl - zr * xl,  # eq. 10.4
        yr * xl - xr * yl,  # eq. 10.5
    ])
    lvec = -np.einsum("ij,ij->i", p_right, d)  # eq. 10.6
    return bmat, lvec


def orient(q_left: np.ndarray, q_right: np.ndarray, a_left: np.ndarray, b_x: float = 1.0,
           start_angles_rad=(0.0, 0.0, 0.0), start_by: float = 0.0, start_bz: float = 0.0,
           label: str = "model") -> RelativeOrientation:
    """Dependent-pair relative orientation (eqs. 4–10) for n ≥ 5 corresponding image vectors.

    :param q_left, q_right: image vectors (x, y, −f), N×3, mm, of the same points.
    :param a_left: the left camera's rotation A' (R_image_from_model), held.
    :param start_angles_rad: omega'', phi'', kappa'' to start from.
    """
    n = len(q_left)
    if n < 5:
        raise SolutionError(f"{label}: {n} common points; relative orientation needs at least 5")
    if not (np.isfinite(q_left).all() and np.isfinite(q_right).all()):
        raise SolutionError(f"{label}: image coordinates are not finite after the refinement; check the camera "
                            "parameters (distortion, principal point) and the image points")
    across_mm = np.linalg.svd(q_left[:, :2] - q_left[:, :2].mean(axis=0), compute_uv=False)[1] / np.sqrt(n)
    if across_mm < COLLINEAR_FRACTION * abs(q_left[0, 2]):
        raise SolutionError(
            f"{label}: the {n} common points lie nearly on one line (standard deviation across it "
            f"{across_mm:.1f} mm on the photo); relative orientation needs points spread over the overlap "
            "(six or more in the von Gruber positions)"
        )
    p_left = q_left @ a_left  # eq. 9.1 (rows of A'ᵀ q')
    angles = np.array(start_angles_rad, dtype=float)
    b = np.array([b_x, start_by, start_bz], dtype=float)
    history: list[float] = []
    for iteration in range(1, MAX_ITERATIONS + 1):
        bmat, lvec = design(b, p_left, q_right, angles)
        if not (np.isfinite(bmat).all() and np.isfinite(lvec).all()):
            raise SolutionError(f"{label}: relative orientation diverged (iteration {iteration}); check the points")
        try:
            delta, _, _, sv = np.linalg.lstsq(bmat, lvec, rcond=None)  # eq. 6
        except np.linalg.LinAlgError:
            raise SolutionError(f"{label}: relative orientation is singular (points nearly collinear?)") from None
        with np.errstate(divide="ignore", invalid="ignore"):
            cond = sv[0] / sv[-1]  # 2-norm condition from lstsq's own singular values (no second SVD)
        if not np.isfinite(cond) or cond > 1e12:
            raise SolutionError(
                f"{label}: relative orientation is singular (condition {cond:.1e}); the {n} points are "
                "too few or nearly collinear"
            )
        angles += delta[[2, 1, 0]]  # Δκ'', Δφ'', Δω'' → (ω, φ, κ) order
        b[1:] += delta[3:]
        history.append(float(np.abs(delta[:3]).max()))
        if history[-1] < EPSILON_RAD:
            break
    else:
        raise SolutionError(
            f"{label}: relative orientation did not converge in {MAX_ITERATIONS} iterations; "
            f"last angular correction {history[-1]:.2e} rad"
        )
    f_res = coplanarity(b, p_left, q_right @ rotation.matrix(*angles))
    return RelativeOrientation(angles, b, iteration, float(np.sqrt(np.mean(f_res**2))), history)
