"""Analytical relative orientation of a dependent pair by the coplanarity condition (eqs. 1–10).

The left camera's rotation A' and b_x are held; κ'', φ'', ω'' of the right camera and the
base components b_y, b_z are solved by iterated least squares (eqs. 5–6) until every
angular correction is below ε. Vectors are in model axes: with our rotation convention
(docs/CONVENTIONS.md) the model vector of an image vector q = (x, y, −f) is Aᵀ q; the
paper's eq. 9 writes A q for the same thing with the transposed matrix.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import SolutionError
from ..geometry import rotation

EPSILON_RAD = 1e-10  # ε of the paper: corrections to κ'', φ'', ω'' below this stop the iteration
MAX_ITERATIONS = 30
COLLINEAR_FRACTION = 0.02  # points spread across their line by less than this part of f: no model
MAX_CONDITION = 1e12  # a 2-norm condition of B above this: the points do not determine the model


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
    """b × p for a vector b (3,) and rows p (N×3), or per model: b (M, 3) and p (M, N, 3).

    ``np.cross``'s arithmetic without its overhead.
    """
    b = np.asarray(b)[..., None, :]
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    return np.stack([b[..., 1] * z - b[..., 2] * y, b[..., 2] * x - b[..., 0] * z, b[..., 0] * y - b[..., 1] * x],
                    axis=-1)


def _matrices(angles_rad: np.ndarray) -> np.ndarray:
    """rotation.matrix of angles (..., 3) (ω, φ, κ last): (3, 3) or (M, 3, 3)."""
    return rotation.matrix(*np.moveaxis(np.asarray(angles_rad, dtype=float), -1, 0))


def coplanarity(b: np.ndarray, p_left: np.ndarray, p_right: np.ndarray) -> np.ndarray:
    """F_i of eq. 3 for each point: X'' D¹ + Y'' D² + Z'' D³ with D = b × p' (eq. 2 expanded).

    One model (b (3,), p N×3) or M models at once (b (M, 3), p (M, N, 3)).
    """
    d = _cross(b, p_left)  # (D¹, D², D³) of the paper
    return np.einsum("...ij,...ij->...i", p_right, d)


def design(b, p_left, q_right, angles_right) -> tuple[np.ndarray, np.ndarray]:
    """The rows of B (eq. 5) and L = −F₀ (eq. 10.6) for every point.

    Columns: ∂F/∂κ'', ∂F/∂φ'', ∂F/∂ω'', ∂F/∂b_y, ∂F/∂b_z (eqs. 10.1–10.5). One model (b (3,),
    p_left, q_right N×3, angles (3,)) → (N×5, N), or M models at once (b (M, 3), p_left,
    q_right (M, N, 3), angles (M, 3)) → ((M, N, 5), (M, N)).
    """
    angles_right = np.asarray(angles_right, dtype=float)
    a2 = _matrices(angles_right)
    d_om, d_ph, d_ka = rotation.derivatives(*np.moveaxis(angles_right, -1, 0))  # eqs. 8.2–8.4
    p_right = q_right @ a2  # eq. 9.2: rows of (A''ᵀ q'')ᵀ = q''ᵀ A''
    d = _cross(b, p_left)  # D¹, D², D³
    dk, dp, do = q_right @ d_ka, q_right @ d_ph, q_right @ d_om  # eqs. 9.3–9.5 (transposed)
    xl, yl, zl = p_left[..., 0], p_left[..., 1], p_left[..., 2]
    xr, yr, zr = p_right[..., 0], p_right[..., 1], p_right[..., 2]
    bmat = np.stack([
        np.einsum("...ij,...ij->...i", dk, d),  # eq. 10.1
        np.einsum("...ij,...ij->...i", dp, d),  # eq. 10.2
        np.einsum("...ij,...ij->...i", do, d),  # eq. 10.3
        xr * zl - zr * xl,  # eq. 10.4
        yr * xl - xr * yl,  # eq. 10.5
    ], axis=-1)
    lvec = -np.einsum("...ij,...ij->...i", p_right, d)  # eq. 10.6
    return bmat, lvec


def orient(q_left: np.ndarray, q_right: np.ndarray, a_left: np.ndarray, b_x: float = 1.0,
           start_angles_rad=(0.0, 0.0, 0.0), start_by: float = 0.0, start_bz: float = 0.0,
           label: str = "model") -> RelativeOrientation:
    """Dependent-pair relative orientation (eqs. 4–10) for n ≥ 5 corresponding image vectors.

    One model, eq. 6 by ``np.linalg.lstsq``: the reference that ``orient_models`` (all the
    models of a block at once) is tested against.

    :param q_left, q_right: image vectors (x, y, −f), N×3, mm, of the same points.
    :param a_left: the left camera's rotation A' (R_image_from_model), held.
    :param start_angles_rad: omega'', phi'', kappa'' to start from.
    """
    n = len(q_left)
    if n < 5:
        raise _too_few(label, n)
    if not (np.isfinite(q_left).all() and np.isfinite(q_right).all()):
        raise _not_finite(label)
    across_mm = np.linalg.svd(q_left[:, :2] - q_left[:, :2].mean(axis=0), compute_uv=False)[1] / np.sqrt(n)
    if across_mm < COLLINEAR_FRACTION * abs(q_left[0, 2]):
        raise _collinear(label, n, across_mm)
    p_left = q_left @ a_left  # eq. 9.1 (rows of A'ᵀ q')
    angles = np.array(start_angles_rad, dtype=float)
    b = np.array([b_x, start_by, start_bz], dtype=float)
    history: list[float] = []
    for iteration in range(1, MAX_ITERATIONS + 1):
        bmat, lvec = design(b, p_left, q_right, angles)
        if not (np.isfinite(bmat).all() and np.isfinite(lvec).all()):
            raise _diverged(label, iteration)
        try:
            delta, _, _, sv = np.linalg.lstsq(bmat, lvec, rcond=None)  # eq. 6
        except np.linalg.LinAlgError:
            raise _singular(label, n, None) from None
        with np.errstate(divide="ignore", invalid="ignore"):
            cond = sv[0] / sv[-1]  # 2-norm condition from lstsq's own singular values (no second SVD)
        if not np.isfinite(cond) or cond > MAX_CONDITION:
            raise _singular(label, n, cond)
        angles += delta[[2, 1, 0]]  # Δκ'', Δφ'', Δω'' → (ω, φ, κ) order
        b[1:] += delta[3:]
        history.append(float(np.abs(delta[:3]).max()))
        if history[-1] < EPSILON_RAD:
            break
    else:
        raise _not_converged(label, history[-1])
    f_res = coplanarity(b, p_left, q_right @ rotation.matrix(*angles))
    return RelativeOrientation(angles, b, iteration, float(np.sqrt(np.mean(f_res**2))), history)


@dataclass
class Orientations:
    """The relative orientations of M models solved together (``orient_models``), model by model."""

    angles_rad: np.ndarray  # (M, 3) omega'', phi'', kappa''; NaN where the model failed
    b: np.ndarray  # (M, 3) (b_x, b_y, b_z), b_x as held; NaN where the model failed
    iterations: np.ndarray  # (M,) iterations to convergence
    rms_f: np.ndarray  # (M,) RMS of the coplanarity residuals F after convergence (mm² · base)
    corrections: list[list[float]]  # per model: largest |angular correction| per iteration
    errors: list[SolutionError | None]  # per model: why it has no orientation (naming it), else None

    def get(self, i: int) -> RelativeOrientation:
        """Model i's orientation; its SolutionError is raised if it has none."""
        error = self.errors[i]
        if error is not None:
            raise error
        return RelativeOrientation(self.angles_rad[i].copy(), self.b[i].copy(), int(self.iterations[i]),
                                   float(self.rms_f[i]), self.corrections[i])


def orient_models(q_left: np.ndarray, q_right: np.ndarray, n_points: np.ndarray, a_left: np.ndarray,
                  labels: Sequence[str], b_x=1.0, start_angles_rad=None, start_by=0.0, start_bz=0.0
                  ) -> Orientations:
    """``orient`` for M models at once: Gauss–Newton on the stacked coplanarity conditions.

    Each model has its own rows of B (eqs. 10.1–10.5, stacked M × N × 5), is solved by its
    own eq. 6 and stops on its own convergence test; the iteration limit, tolerance, checks
    and messages are ``orient``'s, and so are the results (to rounding). Models have
    different point counts: rows past a model's ``n_points`` are padding (set to zero, so
    their rows of B and L are zero and carry no weight).

    :param q_left, q_right: image vectors (x, y, −f), (M, N, 3), mm; model i's first
        ``n_points[i]`` rows are its common points.
    :param a_left: (M, 3, 3) the left cameras' rotations A' (R_image_from_model), held.
    :param labels: per model, the name its errors carry ("strip 'S1', model 1001-1002").
    :param b_x, start_by, start_bz: scalars or (M,); ``start_angles_rad`` (M, 3) or (3,),
        ω'', φ'', κ'' to start from (zero if None).
    :return: per model its orientation or its SolutionError (``Orientations.get`` raises it).
    """
    m, n_max = q_left.shape[:2]
    n_points = np.asarray(n_points, dtype=int)
    valid = np.arange(n_max)[None, :] < n_points[:, None]
    q_left = np.where(valid[..., None], q_left, 0.0)
    q_right = np.where(valid[..., None], q_right, 0.0)
    start = np.zeros(3) if start_angles_rad is None else np.asarray(start_angles_rad, dtype=float)
    angles = np.array(np.broadcast_to(start, (m, 3)), dtype=float)
    b = np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), (m,)) for v in (b_x, start_by, start_bz)])
    iterations = np.zeros(m, dtype=int)
    history: list[list[float]] = [[] for _ in range(m)]
    errors: list[SolutionError | None] = [None] * m
    # the checks of ``orient``, in its order
    for i in np.flatnonzero(n_points < 5):
        errors[i] = _too_few(labels[i], int(n_points[i]))
    finite = np.isfinite(q_left).all(axis=(1, 2)) & np.isfinite(q_right).all(axis=(1, 2))
    for i in np.flatnonzero(~finite & (n_points >= 5)):
        errors[i] = _not_finite(labels[i])
    active = np.array([e is None for e in errors], dtype=bool)
    _check_spread(q_left, valid, n_points, active, labels, errors)
    p_left = q_left @ a_left  # eq. 9.1 (rows of A'ᵀ q')
    for iteration in range(1, MAX_ITERATIONS + 1):
        idx = np.flatnonzero(active)
        if not idx.size:
            break
        bmat, lvec = design(b[idx], p_left[idx], q_right[idx], angles[idx])
        finite = np.isfinite(bmat).all(axis=(1, 2)) & np.isfinite(lvec).all(axis=1)
        for i in idx[~finite]:
            errors[i] = _diverged(labels[i], iteration)
        idx, bmat, lvec = idx[finite], bmat[finite], lvec[finite]
        delta, ok = _solve_eq6(bmat, lvec, idx, n_points, labels, errors)
        idx = idx[ok]
        angles[idx] += delta[:, [2, 1, 0]]  # Δκ'', Δφ'', Δω'' → (ω, φ, κ) order
        b[idx, 1:] += delta[:, 3:]
        largest = np.abs(delta[:, :3]).max(axis=1)
        for i, c in zip(idx.tolist(), largest.tolist()):
            history[i].append(c)
        iterations[idx] = iteration
        active[:] = False
        active[idx[~(largest < EPSILON_RAD)]] = True  # NaN: not converged, as in ``orient``
    for i in np.flatnonzero(active):
        errors[i] = _not_converged(labels[i], history[i][-1])
    done = np.array([e is None for e in errors], dtype=bool)
    rms_f = np.full(m, np.nan)
    if done.any():
        f_res = coplanarity(b[done], p_left[done], q_right[done] @ _matrices(angles[done]))
        rms_f[done] = np.sqrt(np.sum(f_res**2, axis=1) / n_points[done])
    angles[~done] = np.nan
    b[~done] = np.nan
    return Orientations(angles, b, iterations, rms_f, history, errors)


def _check_spread(q_left: np.ndarray, valid: np.ndarray, n_points: np.ndarray, active: np.ndarray,
                  labels: Sequence[str], errors: list[SolutionError | None]) -> None:
    """``orient``'s test of points nearly on one line, for the active models (marked failed here)."""
    idx = np.flatnonzero(active)
    if not idx.size:
        return
    n = n_points[idx]
    xy = q_left[idx, :, :2]
    centred = np.where(valid[idx][..., None], xy - (xy.sum(axis=1) / n[:, None])[:, None, :], 0.0)
    across_mm = np.linalg.svd(centred, compute_uv=False)[:, 1] / np.sqrt(n)
    for j in np.flatnonzero(across_mm < COLLINEAR_FRACTION * np.abs(q_left[idx, 0, 2])):
        i = idx[j]
        errors[i] = _collinear(labels[i], int(n_points[i]), float(across_mm[j]))
        active[i] = False


def _solve_eq6(bmat: np.ndarray, lvec: np.ndarray, idx: np.ndarray, n_points: np.ndarray, labels: Sequence[str],
               errors: list[SolutionError | None]) -> tuple[np.ndarray, np.ndarray]:
    """Δ of eq. 6 for each model (K, N, 5): the least-squares solution by QR of [B | L].

    R Δ = Qᵀ L is eq. 6's (BᵀB)⁻¹ BᵀL without squaring the condition, and the singular values
    of R are B's: the same condition test as ``orient``'s. Returns Δ of the models that
    passed it (K', 5) and the mask of those; the others get their error.
    """
    r = np.linalg.qr(np.concatenate([bmat, lvec[..., None]], axis=-1), mode="r")
    r5, qt_l = r[:, :5, :5], r[:, :5, 5]
    try:
        sv = np.linalg.svd(r5, compute_uv=False)
    except np.linalg.LinAlgError:  # one of them: find it
        sv = np.array([_singular_values_or_nan(x) for x in r5])
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = sv[:, 0] / sv[:, -1]
    ok = np.isfinite(cond) & (cond <= MAX_CONDITION)
    for j in np.flatnonzero(~ok):
        i = idx[j]
        errors[i] = _singular(labels[i], int(n_points[i]), None if np.isnan(sv[j]).any() else float(cond[j]))
    delta = np.linalg.solve(r5[ok], qt_l[ok][..., None])[..., 0] if ok.any() else np.zeros((0, 5))
    return delta, ok


def _singular_values_or_nan(r: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.svd(r, compute_uv=False)
    except np.linalg.LinAlgError:
        return np.full(5, np.nan)


# -- the errors, one wording for ``orient`` and ``orient_models`` ------------------------------


def _too_few(label: str, n: int) -> SolutionError:
    return SolutionError(f"{label}: {n} common points; relative orientation needs at least 5")


def _not_finite(label: str) -> SolutionError:
    return SolutionError(f"{label}: image coordinates are not finite after the refinement; check the camera "
                         "parameters (distortion, principal point) and the image points")


def _collinear(label: str, n: int, across_mm: float) -> SolutionError:
    return SolutionError(
        f"{label}: the {n} common points lie nearly on one line (standard deviation across it "
        f"{across_mm:.1f} mm on the photo); relative orientation needs points spread over the overlap "
        "(six or more in the von Gruber positions)"
    )


def _diverged(label: str, iteration: int) -> SolutionError:
    return SolutionError(f"{label}: relative orientation diverged (iteration {iteration}); check the points")


def _singular(label: str, n: int, cond: float | None) -> SolutionError:
    if cond is None:
        return SolutionError(f"{label}: relative orientation is singular (points nearly collinear?)")
    return SolutionError(
        f"{label}: relative orientation is singular (condition {cond:.1e}); the {n} points are "
        "too few or nearly collinear"
    )


def _not_converged(label: str, last_rad: float) -> SolutionError:
    return SolutionError(
        f"{label}: relative orientation did not converge in {MAX_ITERATIONS} iterations; "
        f"last angular correction {last_rad:.2e} rad"
    )
